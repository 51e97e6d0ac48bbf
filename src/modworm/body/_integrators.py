"""Fixed-step integrators for one coupling interval of the body (docs/equations.md §5, §6).

In the closed loop the muscle forces are held constant over each grid interval
``[t_k, t_k + dt]`` (docs/equations.md §6), so on each interval the body is an autonomous ODE
and an integrator only has to advance ``y`` by ``dt`` with fixed ``F``.

Why explicit, and why this method (measurements in ``docs/body.md``): the rod has no
internal damping, and the piecewise-constant forcing keeps a large-amplitude elastic
"buzz" alive (joint angles oscillate by ~0.1 rad at 50–200 Hz along the body and at
200–800 Hz in the four 0.1-long tail segments; ~99 % of ``φ̇²`` lies above 5 Hz).
Through the ``|v|v`` and ``sqrt(|v|) v`` drag this buzz sets the effective damping of
the slow undulation, so the posture, centre-of-mass path and speed of the reference
run depend on it: damping it (internal damping ``δ = 3``, or an L-stable implicit
method) moves the centre of mass 0.4 body lengths off. The linearisation also has
non-elastic rates up to ~800 s⁻¹ (gyroscopic terms of the buzzing tail), so
linearly implicit methods with the elastic Jacobian, implicit midpoint and
Störmer–Verlet all need steps as small as explicit methods (or diverge). What works
cheapest is an explicit method whose stability polynomial neither damps nor
amplifies oscillations up to ``|hλ| ≈ 2.5``: :class:`LowDissipationRK64` (6 stages,
order 4, see :mod:`._tableaux`) with 16 substeps of 0.625 ms per 10 ms, 96 right-hand
sides — about 5× fewer than SciPy's RK45 at the reference tolerance and 8× fewer than
the tight reference solve.

Integrators are small :class:`equinox.Module` classes in diffrax style:
``state = integrator.init(body)`` forms the per-body constant operators once, and
``y_next, state = integrator.step(state, y, forces, dt_s)`` advances one interval, cheap
inside :func:`jax.lax.scan`.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from modworm._errors import ModwormError
from modworm._jax import ensure_x64
from modworm.body._dynamics import rhs_from_operators
from modworm.body._operators import RodOperators, rod_operators
from modworm.body._params import Body, check_fluid_range
from modworm.body._tableaux import LDRK64_TABLEAU, RK4_TABLEAU, ButcherTableau

_rod_operators_jit = eqx.filter_jit(rod_operators)

__all__ = [
    "RK4",
    "AbstractBodyIntegrator",
    "AbstractExplicitRungeKutta",
    "IntegratorState",
    "LowDissipationRK64",
    "default_integrator",
]


#: The longest substep (s) the explicit body integrators are measured to be stable and
#: accurate on, and for which the fluid range holds (docs/body.md: the default's 16
#: substeps of 0.625 ms per 10 ms grid step). Twice as long (8 substeps per 10 ms, or a
#: 20 ms grid step with 16) is the elastic tail modes' own stability limit: the closed
#: loop then blows up within a second.
MAX_SUBSTEP_S = 6.25e-4


class IntegratorState(eqx.Module):
    """What a body integrator carries through a scan: the body's constant operators."""

    ops: RodOperators


class AbstractBodyIntegrator(eqx.Module):
    """Interface of a body integrator over one coupling interval (forces constant).

    ``state = integrator.init(body)`` once, then
    ``y_next, state = integrator.step(state, y, forces, dt_s)`` per grid step.
    """

    def init(self, body: Body) -> IntegratorState:
        """Precompute what does not change during a run (the rod operators).

        Refuses (:class:`~modworm.ModwormError`) a fluid whose drag is outside the
        range the explicit integration handles (:func:`~modworm.body.check_fluid_range`;
        also checked when a :class:`Body` is built, but ``eqx.tree_at`` skips that).
        """
        ensure_x64()
        check_fluid_range(body.fluid)
        # one compiled program instead of some 50 eager operations (start-up time)
        return IntegratorState(ops=_rod_operators_jit(body))

    @abc.abstractmethod
    def step(
        self,
        state: IntegratorState,
        y: Float[Array, " 52"],
        forces: Float[Array, " 48"],
        dt_s: float | Float[Array, ""],
    ) -> tuple[Float[Array, " 52"], IntegratorState]:
        """Advance ``y`` by ``dt_s`` seconds with ``forces`` held constant."""

    @abc.abstractmethod
    def rhs_evaluations_per_step(self) -> int:
        """Right-hand-side evaluations per call of :meth:`step`."""


class AbstractExplicitRungeKutta(AbstractBodyIntegrator):
    """An explicit Runge–Kutta method on ``n_substeps`` equal substeps per interval.

    Subclasses set only the class variable ``tableau`` (methods as data).

    Parameters
    ----------
    n_substeps:
        Equal substeps per call of :meth:`step` (per coupling interval).

    Notes
    -----
    One substep of size ``h = dt / n_substeps``:

    .. math::

        k_i = f\\Big(y_0 + h \\sum_{j<i} a_{ij} k_j, F\\Big), \\qquad
        y_1 = y_0 + h \\sum_i b_i k_i,

    with ``f`` the body right-hand side (:func:`modworm.body.rhs`) and the muscle forces
    ``F`` constant.
    """

    tableau: ClassVar[ButcherTableau]
    n_substeps: int = eqx.field(static=True, default=16)

    def __check_init__(self) -> None:
        if (
            not isinstance(self.n_substeps, int)
            or isinstance(self.n_substeps, bool)
            or self.n_substeps < 1
        ):
            raise ModwormError(
                f"`{type(self).__name__}.n_substeps` must be a positive integer; got "
                f"{self.n_substeps!r}. Use e.g. {type(self)._default_substeps()} for a "
                "10 ms grid."
            )

    @classmethod
    def _default_substeps(cls) -> int:
        return 16

    def rhs_evaluations_per_step(self) -> int:
        """``stages × n_substeps``."""
        return self.tableau.stages * self.n_substeps

    def max_grid_step_s(self) -> float:
        """The longest grid step (s) for this integrator: ``n_substeps`` substeps of
        :data:`MAX_SUBSTEP_S` (0.01 s for the default's 16)."""
        return self.n_substeps * MAX_SUBSTEP_S

    def substep_s(self, dt_s: float) -> float:
        """Length of one substep (s) for a grid step ``dt_s``."""
        return dt_s / self.n_substeps

    def step(self, state, y, forces, dt_s):
        """Advance ``y`` by ``dt_s`` with ``forces`` constant (``n_substeps`` substeps).

        The stages are a ``fori_loop`` over the rows of the tableau, so the right-hand
        side is traced (and compiled) once instead of once per stage: 4-5 times less
        compile time and, with the command line's XLA options, a little less run time
        (``docs/body.md``, "Cost").
        """
        stages = self.tableau.stages
        ops = state.ops
        h = jnp.asarray(dt_s, dtype=y.dtype) / self.n_substeps
        a = h * jnp.asarray(self.tableau.matrix, dtype=y.dtype)
        b = h * jnp.asarray(self.tableau.b, dtype=y.dtype)

        def one(yc, _):
            def stage(i, ks):
                # explicit method: a[i, j] = 0 for j >= i, and rows >= i of ks are 0
                yi = yc + a[i] @ ks
                return ks.at[i].set(rhs_from_operators(ops, yi, forces))

            ks = jax.lax.fori_loop(0, stages, stage, jnp.zeros((stages, y.shape[0]), y.dtype))
            return yc + b @ ks, None

        y, _ = jax.lax.scan(one, y, None, length=self.n_substeps)
        return y, state


class LowDissipationRK64(AbstractExplicitRungeKutta):
    """6-stage, 4th-order explicit Runge–Kutta method with low dissipation (default).

    Designed for this rod (:data:`~modworm.body._tableaux.LDRK64_TABLEAU`): order 4,
    stability polynomial with ``|R(iy)|² = 1 - 1.13e-5 y¹⁰ + …`` (stable on the
    imaginary axis up to 3.9; under 0.5 % amplitude loss per step for ``|hλ| ≤ 2``).

    Parameters
    ----------
    n_substeps:
        Substeps per coupling interval, default 16 (0.625 ms on the 10 ms grid,
        96 right-hand sides): matches a tight SciPy solve as closely as two tight
        solves match each other (``docs/body.md``). 14 is about 12 % cheaper and still
        within the parity tolerances; 12 or fewer is not.
    """

    tableau: ClassVar[ButcherTableau] = LDRK64_TABLEAU


class RK4(AbstractExplicitRungeKutta):
    """Classical 4th-order Runge–Kutta (a baseline; dissipates the tail buzz more).

    Parameters
    ----------
    n_substeps:
        Substeps per coupling interval; 35 (140 right-hand sides per 10 ms) or more
        for parity with the reference run.
    """

    tableau: ClassVar[ButcherTableau] = RK4_TABLEAU
    n_substeps: int = eqx.field(static=True, default=35)

    @classmethod
    def _default_substeps(cls) -> int:
        return 35


def default_integrator() -> LowDissipationRK64:
    """The default body integrator, ``LowDissipationRK64(n_substeps=16)``."""
    return LowDissipationRK64(n_substeps=16)
