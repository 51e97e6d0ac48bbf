"""Initial posture and output geometry of the body (docs/equations.md §5, "Initial shape",
"Output").

* Initial shape: one sine period, ``x = linspace(0, 2π, 25)``, ``y = sin x``,
  ``φ = arcsin(diff(y))``, ``(x1, y1) = (x_0, y_0)``, velocities 0; an offset and an
  orientation angle may be given.
* Body points (the reference convention): ``X_1 = x1``,
  ``X_k = X_{k-1} + (h_k/2)(cos φ_{k-1} + cos φ_k)``, point ``k`` at
  ``X_k - (h_k/2) cos φ_k`` (likewise ``y`` with ``sin``); point 1 is the head.
* Midline: linear interpolation of the 24 points over the index range
  ``linspace(0, 24, 192)`` (extrapolating past the last point), then a Gaussian filter
  with σ = 5 samples over time for each of the 192 points (SciPy's
  ``gaussian_filter1d`` with its default ``mode="reflect"``, which reproduces the
  reference ``midline_x/y`` arrays to float32 precision).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from modworm._errors import ModwormError
from modworm.body._dynamics import STATE_SIZE
from modworm.body._params import _DEFAULT_LENGTHS, N_SEGMENTS, Body

__all__ = [
    "MIDLINE_POINTS",
    "initial_posture",
    "initial_state",
    "midline",
    "segment_points",
    "state_from_body0",
]

#: Number of midline samples of the reference display.
MIDLINE_POINTS = 192


def initial_posture(
    *, offset_bu: tuple[float, float] = (0.0, 0.0), orientation_rad: float = 0.0
) -> tuple[float, float, np.ndarray]:
    """One sine period as in the reference: ``(x1, y1, φ)``.

    Parameters
    ----------
    offset_bu:
        Position ``(x1, y1)`` of the first segment (body units), default ``(0, 0)``.
    orientation_rad:
        Angle added to every segment angle (rad, counter-clockwise), default 0.

    Returns
    -------
    tuple
        ``x1``, ``y1`` and the 24 angles ``φ = arcsin(diff(sin(linspace(0, 2π, 25))))
        + orientation_rad``.
    """
    for name, v in (("offset_bu", offset_bu), ("orientation_rad", orientation_rad)):
        if not np.all(np.isfinite(np.asarray(v, dtype=float))):
            raise ModwormError(f"`initial_posture({name}=...)` must be finite; got {v!r}.")
    off = np.asarray(offset_bu, dtype=float)
    if off.shape != (2,):
        raise ModwormError(
            f"`initial_posture(offset_bu=...)` must be a pair (x1, y1); got {offset_bu!r}."
        )
    x = np.linspace(0.0, 2.0 * np.pi, N_SEGMENTS + 1)
    y = np.sin(x)
    phi = np.arcsin(np.diff(y)) + float(orientation_rad)
    return float(x[0] + off[0]), float(y[0] + off[1]), phi


def initial_state(
    body: Body | None = None,
    *,
    offset_bu: tuple[float, float] = (0.0, 0.0),
    orientation_rad: float = 0.0,
) -> np.ndarray:
    """The reference initial state (52): sine posture at rest.

    Parameters
    ----------
    body:
        Unused for the reference posture (the sine shape does not depend on the
        segment lengths); accepted so calls read ``initial_state(body)``.
    offset_bu, orientation_rad:
        See :func:`initial_posture`.

    Returns
    -------
    numpy.ndarray
        ``(x1, y1, φ_1..φ_24, 0 ×26)``.
    """
    if body is not None and not isinstance(body, Body):
        raise ModwormError(
            f"`initial_state(body=...)` must be a modworm.body.Body; got {type(body).__name__}."
        )
    x1, y1, phi = initial_posture(offset_bu=offset_bu, orientation_rad=orientation_rad)
    y = np.zeros(STATE_SIZE)
    y[0], y[1] = x1, y1
    y[2 : N_SEGMENTS + 2] = phi
    return y


def state_from_body0(body0) -> np.ndarray:
    """A state from a reference ``body0`` array (52: x1, y1, 24 angles, 26 velocities).

    Raises
    ------
    ModwormError
        If ``body0`` does not have 52 finite values.
    """
    y = np.asarray(body0, dtype=np.float64).reshape(-1)
    if y.shape != (STATE_SIZE,):
        raise ModwormError(
            f"`body0` must have {STATE_SIZE} values (x1, y1, 24 angles, 26 velocities); "
            f"got {y.size}."
        )
    if not np.all(np.isfinite(y)):
        raise ModwormError("`body0` must be finite; it contains NaN or inf values.")
    return y.copy()


def segment_points(
    phi: Float[Array, "... 24"],
    x1: Float[Array, " ..."],
    y1: Float[Array, " ..."],
    *,
    segment_lengths_bu=None,
) -> tuple[Float[Array, "... 24"], Float[Array, "... 24"]]:
    """The 24 body points (head first) in the reference convention (docs/equations.md §5).

    .. math::

        X_1 = x_1,\\quad X_k = X_{k-1} + \\tfrac{h_k}{2}(\\cos φ_{k-1} + \\cos φ_k),
        \\quad \\text{point}_k = X_k - \\tfrac{h_k}{2}\\cos φ_k

    (``y`` likewise with ``sin``). Works on single states or time series (leading axes)
    and on NumPy or JAX arrays (JAX in, JAX out).

    Parameters
    ----------
    phi:
        Segment angles (rad), shape ``(..., 24)``.
    x1, y1:
        First-segment position (body units), shape ``(...)``.
    segment_lengths_bu:
        Segment lengths (24); default the reference ``(1 ×20, 0.1 ×4)``.

    Returns
    -------
    tuple of arrays
        ``x``, ``y`` of shape ``(..., 24)`` (body units).
    """
    is_jax = any(isinstance(v, jax.Array | jax.core.Tracer) for v in (phi, x1, y1))
    xp = jnp if is_jax else np
    h = xp.asarray(
        _DEFAULT_LENGTHS if segment_lengths_bu is None else segment_lengths_bu, dtype=float
    )
    phi = xp.asarray(phi, dtype=float)
    if phi.shape[-1:] != (N_SEGMENTS,):
        raise ModwormError(
            f"`segment_points(phi=...)` must have {N_SEGMENTS} angles on its last axis; "
            f"got shape {phi.shape}."
        )
    c, s = xp.cos(phi), xp.sin(phi)
    zeros = xp.zeros(phi.shape[:-1] + (1,))
    dx = xp.concatenate(
        [zeros, xp.cumsum(h[1:] / 2 * (c[..., :-1] + c[..., 1:]), axis=-1)], axis=-1
    )
    dy = xp.concatenate(
        [zeros, xp.cumsum(h[1:] / 2 * (s[..., :-1] + s[..., 1:]), axis=-1)], axis=-1
    )
    x1 = xp.asarray(x1, dtype=float)[..., None]
    y1 = xp.asarray(y1, dtype=float)[..., None]
    return x1 + dx - h / 2 * c, y1 + dy - h / 2 * s


def midline(
    x_points, y_points, *, n_points: int = MIDLINE_POINTS, sigma_samples: float = 5.0
) -> tuple[np.ndarray, np.ndarray]:
    """The smoothed display midline of the reference (docs/equations.md §5), NumPy/SciPy.

    Parameters
    ----------
    x_points, y_points:
        Body points over time, shape ``(n_times, 24)`` (:func:`segment_points`).
    n_points:
        Midline samples over the index range ``[0, 24]``, default 192.
    sigma_samples:
        Width of the Gaussian filter over time (samples), default 5; 0 disables it.

    Returns
    -------
    tuple of numpy.ndarray
        ``midline_x``, ``midline_y`` of shape ``(n_times, n_points)``.

    Notes
    -----
    Linear interpolation of the points ``p_0..p_23`` at ``s = linspace(0, 24, n_points)``
    with ``p(s) = p_i + (s - i)(p_{i+1} - p_i)``, ``i = min(floor(s), 22)`` (so the range
    past the last point is extrapolated from the last two), then
    ``scipy.ndimage.gaussian_filter1d(·, sigma_samples, axis=0)`` (mode ``"reflect"``).
    """
    from scipy.ndimage import gaussian_filter1d

    px = np.asarray(x_points, dtype=float)
    py = np.asarray(y_points, dtype=float)
    if px.ndim != 2 or px.shape != py.shape or px.shape[1] < 2:
        raise ModwormError(
            "`midline(x_points, y_points)` needs two arrays of shape (n_times, n_body_points); "
            f"got {px.shape} and {py.shape}."
        )
    n = px.shape[1]
    s = np.linspace(0.0, float(n), int(n_points))
    i = np.clip(np.floor(s).astype(int), 0, n - 2)
    frac = s - i
    mx = px[:, i] + frac * (px[:, i + 1] - px[:, i])
    my = py[:, i] + frac * (py[:, i + 1] - py[:, i])
    if sigma_samples > 0:
        mx = gaussian_filter1d(mx, sigma_samples, axis=0)
        my = gaussian_filter1d(my, sigma_samples, axis=0)
    return mx, my
