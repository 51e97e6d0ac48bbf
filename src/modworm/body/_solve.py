"""Driving the body over a time grid and detecting blow-ups (docs/equations.md §5, §6).

The closed loop holds the muscle forces constant over each grid interval: row ``k`` of
a ``forces_on_grid`` array (dorsal 24 then ventral 24, as ``muscle_force`` in the
reference files) acts over ``[t_k, t_k + dt]``, so ``y[k + 1] = advance(y[k], F[k])``.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from modworm._errors import ModwormError, SimulationBlowUpError
from modworm._jax import ensure_x64
from modworm.body._dynamics import N_FORCES, STATE_SIZE
from modworm.body._integrators import AbstractBodyIntegrator, default_integrator
from modworm.body._params import N_JOINTS, N_SEGMENTS, Body

__all__ = [
    "BodySolution",
    "advance",
    "check_forces",
    "first_nonfinite_step",
    "raise_if_nonfinite",
    "solve_body",
    "state_labels",
]


def state_labels() -> list[str]:
    """Names of the 52 state entries: ``x1, y1, phi[0..23], dx1, dy1, dphi[0..23]``."""
    n = N_SEGMENTS
    return (
        ["x1", "y1"]
        + [f"phi[{i}]" for i in range(n)]
        + ["dx1", "dy1"]
        + [f"dphi[{i}]" for i in range(n)]
    )


def _check_integrator(integrator) -> AbstractBodyIntegrator:
    if integrator is None:
        return default_integrator()
    if not isinstance(integrator, AbstractBodyIntegrator):
        raise ModwormError(
            f"`integrator` must be a modworm.body integrator (e.g. LowDissipationRK64()); "
            f"got {type(integrator).__name__}."
        )
    return integrator


def _check_state_and_forces(owner: str, y0, forces_on_grid) -> tuple[np.ndarray, np.ndarray]:
    """``y0`` (``(STATE_SIZE,)``) and ``forces_on_grid`` (``(n_steps, N_FORCES)``) as float64.

    ``owner`` is the public function named in the messages.
    """
    y = np.asarray(y0, dtype=np.float64)
    if y.shape != (STATE_SIZE,):
        raise ModwormError(
            f"`{owner}(y0=...)` must have shape ({STATE_SIZE},); got {y.shape}. "
            "Use modworm.body.initial_state() or state_from_body0()."
        )
    forces = np.asarray(forces_on_grid, dtype=np.float64)
    if forces.ndim != 2 or forces.shape[1] != N_FORCES:
        raise ModwormError(
            f"`{owner}(forces_on_grid=...)` must have shape (n_steps, {N_FORCES}) "
            f"(dorsal 24 then ventral 24); got {forces.shape}."
        )
    return y, forces


def _check_dt(dt_s) -> None:
    if isinstance(dt_s, jax.core.Tracer):
        return
    v = float(np.asarray(dt_s))
    if not (np.isfinite(v) and v > 0):
        raise ModwormError(f"`dt_s` must be a positive time step in seconds; got {dt_s!r}.")


def check_forces(body: Body, forces) -> None:
    """Validate concrete muscle forces for ``body``; raise :class:`ModwormError` if bad.

    Forces must have 48 entries per row (dorsal 24 then ventral 24), be finite, and
    keep the muscle-to-curvature map regular:
    ``(f_R,i + f_L,i) h_i² < 8 v_i w_i²`` at every joint (docs/equations.md §5; 21 030 for a
    unit segment — the reference muscles saturate at 6000 per side).

    Parameters
    ----------
    body:
        The body model.
    forces:
        Shape ``(48,)`` or ``(n_steps, 48)``.
    """
    f = np.asarray(forces, dtype=np.float64)
    if f.shape[-1:] != (N_FORCES,) or f.ndim not in (1, 2):
        raise ModwormError(
            f"muscle forces must have shape ({N_FORCES},) or (n_steps, {N_FORCES}) "
            f"(dorsal 24 then ventral 24); got {f.shape}."
        )
    if not np.all(np.isfinite(f)):
        bad = np.argwhere(~np.isfinite(f))[0]
        raise ModwormError(
            f"muscle forces must be finite; got {f[tuple(bad)]!r} at index {tuple(bad)}."
        )
    from modworm.body._operators import rod_operators

    ops = rod_operators(body)
    limit = np.asarray(ops.kappa_den0) / np.asarray(ops.h2)
    total = f[..., :N_JOINTS] + f[..., N_SEGMENTS : N_SEGMENTS + N_JOINTS]
    if np.any(total >= limit):
        where = np.argwhere(total >= limit)[0]
        raise ModwormError(
            f"muscle forces make the curvature map singular: dorsal + ventral = "
            f"{total[tuple(where)]:.6g} at {tuple(where)} (row, joint) must stay below "
            f"8 v w² / h² = {limit[where[-1]]:.6g}. Check the force units/scaling."
        )


def advance(
    body: Body,
    y: Float[Array, " 52"],
    forces: Float[Array, " 48"],
    dt_s: float | Float[Array, ""],
    *,
    integrator: AbstractBodyIntegrator | None = None,
) -> Float[Array, " 52"]:
    """Advance the body state by one coupling interval with constant muscle forces.

    Parameters
    ----------
    body:
        The body model.
    y:
        State (52), see :func:`modworm.body.rhs`.
    forces:
        Muscle forces (48), dorsal then ventral, held constant over the interval.
    dt_s:
        Interval length (s), e.g. 0.01.
    integrator:
        A body integrator; default :func:`default_integrator`.

    Returns
    -------
    Array
        The state at the end of the interval.

    Notes
    -----
    Jittable, vmappable and differentiable. It forms the rod operators on every call;
    inside a jitted ``lax.scan`` XLA hoists that loop-invariant work (measured: the same
    cost per step as ``integrator.step`` with ``state = integrator.init(body)`` formed
    once, which is the explicit form).
    """
    ensure_x64()
    integ = _check_integrator(integrator)
    _check_dt(dt_s)
    state = integ.init(body)
    y_next, _ = integ.step(
        state, jnp.asarray(y, dtype=float), jnp.asarray(forces, dtype=float), dt_s
    )
    return y_next


@dataclasses.dataclass(frozen=True)
class BodySolution:
    """States of the body on a grid (:func:`solve_body`).

    Attributes
    ----------
    y:
        States, shape ``(n_steps + 1, 52)``; ``y[0]`` is the initial state.
    t_s:
        Grid times (s), shape ``(n_steps + 1,)``.
    first_nonfinite:
        Index of the first non-finite state row, or ``None`` if all are finite.
    """

    y: np.ndarray
    t_s: np.ndarray
    first_nonfinite: int | None

    @property
    def phi(self) -> np.ndarray:
        """Segment angles (rad), shape ``(n_steps + 1, 24)``."""
        return self.y[:, 2 : N_SEGMENTS + 2]

    @property
    def x1(self) -> np.ndarray:
        """``x1`` (body units), shape ``(n_steps + 1,)``."""
        return self.y[:, 0]

    @property
    def y1(self) -> np.ndarray:
        """``y1`` (body units), shape ``(n_steps + 1,)``."""
        return self.y[:, 1]


def _scan_states(integ, state, y0, forces, dt_s):
    def one(y, fk):
        y_next, _ = integ.step(state, y, fk, dt_s)
        return y_next, y_next

    _, ys = jax.lax.scan(one, y0, forces)
    return jnp.concatenate([y0[None], ys], axis=0)


_scan_states_jit = jax.jit(_scan_states, static_argnums=0)


def solve_body(
    body: Body,
    y0: Float[Array, " 52"],
    forces_on_grid: Float[Array, "n_steps 48"],
    dt_s: float,
    *,
    integrator: AbstractBodyIntegrator | None = None,
    throw: bool = True,
    validate_forces: bool = True,
) -> BodySolution:
    """Integrate the body over a grid, forces constant on each interval.

    Parameters
    ----------
    body:
        The body model.
    y0:
        Initial state (52).
    forces_on_grid:
        Muscle forces, shape ``(n_steps, 48)``; row ``k`` acts over
        ``[t_k, t_k + dt_s]``.
    dt_s:
        Grid step (s).
    integrator:
        A body integrator; default :func:`default_integrator`.
    throw:
        Raise :class:`~modworm._errors.SimulationBlowUpError` if the state becomes
        non-finite (default); with ``False`` the result reports it in
        ``first_nonfinite``.
    validate_forces:
        Check the forces with :func:`check_forces` first (default).

    Returns
    -------
    BodySolution
        States on the grid (NumPy arrays).
    """
    ensure_x64()
    integ = _check_integrator(integrator)
    _check_dt(dt_s)
    y0, forces = _check_state_and_forces("solve_body", y0, forces_on_grid)
    if validate_forces:
        check_forces(body, forces)
    state = integ.init(body)
    ys = np.asarray(
        _scan_states_jit(integ, state, jnp.asarray(y0), jnp.asarray(forces), float(dt_s))
    )
    t = np.arange(ys.shape[0]) * float(dt_s)
    bad = first_nonfinite_step(ys)
    sol = BodySolution(y=ys, t_s=t, first_nonfinite=bad)
    if throw:
        raise_if_nonfinite(ys, float(dt_s), partial=sol)
    return sol


def first_nonfinite_step(states) -> int | None:
    """Index of the first row of ``states`` (time × 52) with a non-finite value.

    Parameters
    ----------
    states:
        States on a grid, shape ``(n_times, 52)``.

    Returns
    -------
    int or None
        The first grid index whose state contains NaN or ±inf, or ``None``.
    """
    s = np.asarray(states)
    ok = np.isfinite(s).reshape(s.shape[0], -1).all(axis=1)
    if ok.all():
        return None
    return int(np.argmin(ok))


def raise_if_nonfinite(states, dt_s: float, *, partial=None) -> None:
    """Raise :class:`SimulationBlowUpError` if ``states`` (time × 52) blew up.

    The error's ``time_s`` is the grid time of the first non-finite state and ``where``
    names the state entries that are non-finite there (e.g. ``"phi[23], dphi[23]"``).
    """
    s = np.asarray(states)
    k = first_nonfinite_step(s)
    if k is None:
        return
    labels = state_labels()
    bad = [labels[i] for i in np.flatnonzero(~np.isfinite(s[k]))]
    where = ", ".join(bad[:6]) + (" …" if len(bad) > 6 else "")
    raise SimulationBlowUpError(
        f"the body state became non-finite at grid step {k} (t = {k * dt_s:.4g} s) in "
        f"{where}. Check the muscle forces for absurd values, or use more integrator "
        "substeps (n_substeps).",
        time_s=k * dt_s,
        where=where,
        partial=partial,
    )
