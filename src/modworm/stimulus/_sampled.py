"""A current given on a regular time grid (e.g. read from a file)."""

from __future__ import annotations

import os
from collections.abc import Sequence

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

from modworm._errors import NEURON_LISTING, ModwormError, UnknownNameError, name_hint
from modworm.io import load_npz, save_npz_atomic
from modworm.stimulus._base import AbstractStimulus, times_column
from modworm.stimulus._names import normalise_name
from modworm.stimulus._validate import check_float, check_names, concrete, to_float, to_names

__all__ = ["Sampled"]

_FILE_ARRAYS = ("neurons", "current", "dt")


class Sampled(AbstractStimulus):
    r"""Currents sampled every ``dt_s`` from ``t0_s``, interpolated linearly in between.

    Parameters
    ----------
    neurons:
        The k stimulated neuron names (columns of ``current_pA``).
    current_pA:
        Samples :math:`I_{n,i}` (pA), shape ``(T, k)``: row n is time
        :math:`t_0 + n\,\Delta t` (stored as :attr:`samples_pA`).
    dt_s:
        Sampling step :math:`\Delta t` (s), > 0.
    t0_s:
        Time of the first sample (s); default 0.

    Notes
    -----
    For :math:`t_0 + n\Delta t \le t \le t_0 + (n+1)\Delta t`,

    .. math::

        I(t) = (1 - w) I_n + w I_{n+1}, \qquad w = (t - t_0)/\Delta t - n,

    as docs/equations.md §3 prescribes for inputs between grid times. Before the first and
    after the last sample the end values are held.
    """

    neurons: tuple[str, ...] = eqx.field(static=True, converter=to_names)
    samples_pA: ArrayLike = eqx.field(converter=to_float)
    dt_s: ArrayLike = eqx.field(converter=to_float)
    t0_s: ArrayLike = eqx.field(default=0.0, converter=to_float)

    def __init__(
        self,
        neurons: str | Sequence[str],
        current_pA: ArrayLike,
        dt_s: float | ArrayLike,
        t0_s: float | ArrayLike = 0.0,
    ) -> None:
        self.neurons = to_names(neurons)
        self.samples_pA = to_float(current_pA)
        self.dt_s = to_float(dt_s)
        self.t0_s = to_float(t0_s)

    def __check_init__(self) -> None:
        check_names("Sampled", self.neurons)
        k = len(self.neurons)
        cur = concrete(self.samples_pA)
        if cur is not None:
            if cur.ndim != 2 or cur.shape[1] != k or cur.shape[0] < 1:
                raise ModwormError(
                    f"`Sampled.current_pA` must have shape (T, {k}) (time × the {k} neurons "
                    f"{list(self.neurons)}); got shape {cur.shape}."
                    + (" Transpose it (current.T)." if cur.ndim == 2 and cur.shape[0] == k else "")
                )
            bad = ~np.isfinite(cur)
            if bad.any():
                n, j = np.argwhere(bad)[0]
                raise ModwormError(
                    f"`Sampled.current_pA` has {int(bad.sum())} non-finite value(s) (NaN/inf), "
                    f"first at row {n} (neuron {self.neurons[j]!r}): {cur[n, j]!r}. "
                    "Replace them with finite currents in pA."
                )
        check_float("Sampled", "dt_s", self.dt_s, positive=True)
        check_float("Sampled", "t0_s", self.t0_s)

    def current_pA(self, t_s: ArrayLike) -> Array:
        t = times_column(t_s)[..., 0]
        cur = jnp.asarray(self.samples_pA, dtype=float)
        n_samples = cur.shape[0]
        if n_samples == 1:
            return jnp.broadcast_to(cur[0], t.shape + cur.shape[1:])
        pos = (t - self.t0_s) / self.dt_s
        i0 = jnp.clip(jnp.floor(pos), 0, n_samples - 2).astype(int)
        w = jnp.clip(pos - i0, 0.0, 1.0)[..., None]
        return (1.0 - w) * cur[i0] + w * cur[i0 + 1]

    @classmethod
    def from_npz(
        cls, path: str | os.PathLike, *, valid_names: Sequence[str] | None = None
    ) -> Sampled:
        """Read a stimulus file: ``neurons`` (k names), ``current`` (T × k, pA), ``dt`` (s).

        Parameters
        ----------
        path:
            A ``.npz`` archive (read with ``allow_pickle=False``). An optional scalar
            array ``t0`` gives the time (s) of the first row; default 0.
        valid_names:
            If given (e.g. the model's neuron names), every stimulated neuron must be one
            of them (compared after normalising numbering: ``VB1`` ≡ ``VB01``).

        Raises
        ------
        ModwormError
            A missing array, wrong shapes, non-finite currents, ``dt <= 0``, or an
            unknown neuron (:class:`~modworm.UnknownNameError`, with the closest names).
        """
        what = "stimulus file"
        z = load_npz(path, what=what, required=_FILE_ARRAYS)
        names = np.asarray(z["neurons"])
        if names.dtype.kind not in "US" or names.ndim != 1:
            raise ModwormError(
                f"{what} {str(path)!r}: `neurons` must be a 1-D array of names "
                f"(numpy.array(['PLML', 'PLMR'])); got dtype {names.dtype} shape {names.shape}."
            )
        neurons = tuple(str(n) for n in names.tolist())
        current = np.asarray(z["current"])
        if current.dtype.kind not in "iuf":
            raise ModwormError(
                f"{what} {str(path)!r}: `current` must be numeric (pA); got dtype {current.dtype}."
            )
        k = len(neurons)
        if current.ndim == 1 and k == 1:
            current = current[:, None]
        if current.ndim != 2 or current.shape[1] != k:
            hint = (
                " It looks transposed: save current.T."
                if current.ndim == 2 and current.shape[0] == k
                else ""
            )
            raise ModwormError(
                f"{what} {str(path)!r}: `current` must have shape (T, {k}) for the {k} "
                f"neurons {list(neurons)}; got shape {current.shape}.{hint}"
            )
        dt = np.asarray(z["dt"])
        if dt.size != 1 or dt.dtype.kind not in "iuf":
            raise ModwormError(f"{what} {str(path)!r}: `dt` must be one number (s); got {dt!r}.")
        dt_s = float(dt.reshape(()))
        if not np.isfinite(dt_s) or dt_s <= 0:
            raise ModwormError(
                f"{what} {str(path)!r}: `dt` must be a positive time step in seconds; got {dt_s!r}."
            )
        t0_s = 0.0
        if "t0" in z:
            t0 = np.asarray(z["t0"])
            if t0.size != 1 or t0.dtype.kind not in "iuf" or not np.isfinite(t0).all():
                raise ModwormError(
                    f"{what} {str(path)!r}: `t0` must be one finite number (s); got {t0!r}."
                )
            t0_s = float(t0.reshape(()))
        if valid_names is not None:
            valid = {normalise_name(str(v)) for v in valid_names}
            for n in neurons:
                if normalise_name(n) not in valid:
                    raise UnknownNameError(
                        f"{what} {str(path)!r} stimulates the unknown neuron {n!r}; "
                        + name_hint(
                            n,
                            [str(v) for v in valid_names],
                            what="neuron name",
                            listing=NEURON_LISTING,
                        )
                    )
        try:
            return cls(neurons, current.astype(np.float64), dt_s, t0_s)
        except ModwormError as e:
            raise ModwormError(f"{what} {str(path)!r}: {e}") from None

    def to_npz(self, path: str | os.PathLike) -> None:
        """Write this stimulus as a stimulus file readable by :meth:`from_npz`."""
        save_npz_atomic(
            path,
            neurons=np.array(self.neurons, dtype=str),
            current=np.asarray(self.samples_pA, dtype=np.float64),
            dt=np.float64(self.dt_s),
            t0=np.float64(self.t0_s),
        )
