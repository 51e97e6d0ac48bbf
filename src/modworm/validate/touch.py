"""Touch responses (Fig. 5A, Control (Wild); Section 3.6.1): the direction of each.

Each touch scenario runs on the chosen model (8 s quick, 14 s full) and is measured as
the survey rows are (:func:`modworm.surveys.measure.measure`: the mean signed
speed of the centre of mass along the head direction from 2 s to the end, direction
forward/backward/none at ±0.02 body lengths/s). Direction claims are exact.
"""

from __future__ import annotations

from modworm.validate.claims import Claim, Measurement, claim

TOUCHES = {
    "gentle-posterior": "forward",
    "harsh-posterior": "forward",
    "gentle-anterior": "backward",
    "harsh-anterior": "backward",
}


def touch_run(ctx, touch: str):
    """The touch scenario's run on ``ctx``'s model (cached as ``runs/<touch>.nc``)."""
    return ctx.run(touch, touch, {"duration_s": ctx.touch_duration_s})


def direction_measurement(ctx, touch: str, expected: str) -> Measurement:
    from modworm.surveys.measure import measure

    m = measure(touch_run(ctx, touch))
    text = f"{m['direction']} ({m['mean_speed_um_s']:+.0f} µm/s, {m['t0_s']:g}–{m['t1_s']:g} s)"
    return Measurement(text, m["direction"] == expected, dict(m), runs=(touch,))


def _make(touch: str, expected: str, required: bool, finding: str = "") -> Claim:
    neurons = {
        "gentle-posterior": "PLM",
        "harsh-posterior": "PVD+PDE",
        "gentle-anterior": "ALM+AVM",
        "harsh-anterior": "FLP+ADE+BDU+SDQR",
    }[touch]
    return claim(
        Claim(
            id=f"touch.{touch}",
            family="touch",
            text=f"{touch.replace('-', ' ')} touch ({neurons}) → {expected} locomotion",
            paper=expected,
            source="Section 3.6.1; Fig. 5A Control (Wild)",
            how=f"`{touch}` scenario, 8 s (quick) / 14 s; mean signed speed 2 s → end, "
            "direction at ±0.02 body lengths/s",
            tolerance="exact (direction)",
            required=required,
            measure=lambda ctx: direction_measurement(ctx, touch, expected),
            finding=finding,
        )
    )


_make("gentle-posterior", "forward", True)
_make("harsh-posterior", "forward", True)
_make("gentle-anterior", "backward", True)
_make(
    "harsh-anterior",
    "backward",
    False,
    finding="On the default model the harsh anterior stimulus (FLP, ADE 1.7 nA; BDU, SDQR "
    "4 nA, off at 3.7 s) gives forward crawling after the stimulus has gone "
    "(docs/validation.md).",
)
