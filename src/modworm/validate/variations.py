"""Model variations (Table 1, Section 3.8): each variation's movement direction under
posterior and anterior touch.

Each row runs the `gentle-posterior` and `gentle-anterior` scenarios for 8 s (quick and
full suite alike: the duration docs/variations.md measured them at) on the chosen
model with the variation of :mod:`modworm.variations` applied (``model.variations``
of the run spec), cached as ``runs/<touch>+<variation>.nc``, and measures each run's
direction as the touch claims do (:func:`modworm.surveys.measure.measure`: mean
signed speed 2 s → end, ±0.02 body lengths/s). The base model's row uses the plain
touch runs (the quick suite's, or 8 s runs of its own in the full suite). Directions
are exact.

Not measured:

* ``optimized-connectome`` — the paper's GA-optimised synapse scalings (§3.8.2, SM
  §XIII: 5146 factors fitted to in-vivo forward eigenworm coefficients) are not
  published with the paper and not in modworm's data;
* ``updated-connectome`` and ``all`` (which contains it) on a model whose connectome is
  not the base model's: the variation *replaces* the connectome by cook2019-adjusted,
  so it measures no change of that model.

``static-nonlinear-synapses`` runs at 8 substeps per 10 ms (``StaticSynapses.max_step_s``)
and is the slowest row (full suite only: :data:`QUICK`).
"""

from __future__ import annotations

import dataclasses
import importlib.util

from modworm.validate.claims import Claim, Measurement, claim

#: Table 1: variation → (posterior, anterior) directions.
TABLE_1 = {
    "static-nonlinear-synapses": ("forward", "forward"),
    "optimized-connectome": ("forward", "forward"),
    "nonlinear-channels": ("forward", "backward"),
    "base": ("forward", "backward"),
    "lgc-55": ("forward", "backward"),
    "all-variations": ("forward", "backward"),
    "updated-connectome": ("forward", "backward"),
}

#: Table 1 row → the :mod:`modworm.variations` registry name it applies.
VARIATION_OF = {
    "static-nonlinear-synapses": "static-synapses",
    "nonlinear-channels": "channels",
    "lgc-55": "lgc55",
    "all-variations": "all",
    "updated-connectome": "updated-connectome",
}

#: The two touches of Table 1 (posterior, anterior) and their duration.
TOUCHES = ("gentle-posterior", "gentle-anterior")
DURATION_S = 8.0

#: Rows the quick suite runs as well (the static synapses only in the full suite).
QUICK = {name: name != "static-nonlinear-synapses" for name in TABLE_1}

#: The connectome of the base model (the variations are defined on it).
BASE_CONNECTOME = "varshney2011-adjusted"

OPTIMIZED_NOT_AVAILABLE = (
    "not available: the paper's GA-optimised connectome (§3.8.2, SM §XIII: 5146 synapse "
    "scalings fitted to in-vivo forward eigenworm coefficients) is not published with the "
    "paper and not in modworm's data"
)


def available() -> bool:
    return importlib.util.find_spec("modworm.variations") is not None


def _connectome(ctx) -> str:
    return ctx.connectome or BASE_CONNECTOME


def not_applicable(ctx, variation: str) -> str | None:
    """Why ``variation`` (a registry name) does not apply to ``ctx``'s model, or None."""
    from modworm.variations import get_variation

    wanted = get_variation(variation).spec_overrides().get("model.connectome")
    conn = _connectome(ctx)
    if wanted is None or conn == BASE_CONNECTOME:
        return None
    if conn == wanted:
        return (
            f"not applicable: the chosen model is on {wanted} already, so the variation "
            "changes nothing of it; see variation.base"
        )
    return (
        f"not applicable on this model: the variation replaces its connectome ({conn}) by "
        f"{wanted}, so it measures no change of this model; see variation.base"
    )


def run_name(touch: str, variation: str | None) -> str:
    """The cached run's name: the touch run itself for the base model."""
    return touch if variation is None else f"{touch}+{variation}"


def _run(ctx, touch: str, variation: str | None):
    if variation is None:
        from modworm.validate.touch import touch_run

        if ctx.touch_duration_s == DURATION_S:
            return run_name(touch, None), touch_run(ctx, touch)
        name = f"{touch}-{DURATION_S:g}s"
        return name, ctx.run(name, touch, {"duration_s": DURATION_S})
    from modworm.variations import get_variation

    run_ctx = ctx
    if ctx.connectome and get_variation(variation).spec_overrides().get("model.connectome"):
        # the base connectome named explicitly: the variation sets the connectome itself
        run_ctx = dataclasses.replace(ctx, connectome=None)
    name = run_name(touch, variation)
    over = {"duration_s": DURATION_S, "model.variations": [variation]}
    return name, run_ctx.run(name, touch, over)


def directions(ctx, variation: str | None) -> dict:
    """Run (or reuse) both touches with ``variation`` (None: the base model) and
    measure them: ``{"directions", "speeds_bl_s", "runs"}``."""
    from modworm.surveys.measure import measure

    dirs, speeds, runs = [], [], []
    for touch in TOUCHES:
        name, ds = _run(ctx, touch, variation)
        m = measure(ds)
        dirs.append(str(m["direction"]))
        speeds.append(float(m["mean_speed_bl_s"]))
        runs.append(name)
    return {"directions": tuple(dirs), "speeds_bl_s": tuple(speeds), "runs": tuple(runs)}


def measurement(expected: tuple[str, str], got: dict, variation: str | None) -> Measurement:
    """The row from measured directions and speeds (``got`` as :func:`directions`)."""
    d, v = got["directions"], got["speeds_bl_s"]
    note = (
        f"{'base model' if variation is None else variation}, {DURATION_S:g} s, mean signed "
        f"speed 2 s → end: posterior {v[0]:+.3f}, anterior {v[1]:+.3f} body lengths/s"
    )
    return Measurement(
        f"({d[0]}, {d[1]})",
        tuple(d) == tuple(expected),
        {"directions": list(d), "speeds_bl_s": list(v), "variation": variation or "base"},
        runs=tuple(got["runs"]),
        note=note,
    )


def _measure(ctx, name: str, expected: tuple[str, str]) -> Measurement:
    if name == "optimized-connectome":
        return Measurement(OPTIMIZED_NOT_AVAILABLE, None)
    if name == "base":
        return measurement(expected, directions(ctx, None), None)
    if not available():
        return Measurement("not available: modworm.variations is not installed", None)
    variation = VARIATION_OF[name]
    why = not_applicable(ctx, variation)
    if why:
        return Measurement(why, None)
    return measurement(expected, directions(ctx, variation), variation)


_HOW = (
    "`gentle-posterior` and `gentle-anterior`, {d:g} s (quick and full), on the chosen "
    "model with {what}: direction of each (mean signed speed 2 s → end, ±0.02 body "
    "lengths/s){only}"
)

_FINDINGS = {
    "optimized-connectome": "The paper's GA-optimised connectome (§3.8.2) is not available "
    "to modworm, so this row is not measured (docs/validation.md).",
}


def _how(name: str) -> str:
    if name == "optimized-connectome":
        return "— (the optimised connectome is not available)"
    what = "no variation" if name == "base" else f'`model.variations = ["{VARIATION_OF[name]}"]`'
    only = "; full suite only (8 substeps per 10 ms)" if not QUICK[name] else ""
    return _HOW.format(d=DURATION_S, what=what, only=only)


for _name, _dirs in TABLE_1.items():
    claim(
        Claim(
            id=f"variation.{_name}",
            family="variations",
            text=f"Table 1 variation '{_name}': directions under (posterior, anterior) touch",
            paper=f"({_dirs[0]}, {_dirs[1]})",
            source="Section 3.8; Table 1",
            how=_how(_name),
            tolerance="exact (both directions)",
            required=False,
            measure=lambda ctx, n=_name, d=_dirs: _measure(ctx, n, d),
            quick=QUICK[_name],
            finding=_FINDINGS.get(_name, ""),
        )
    )
