"""Summaries of a survey store: one row per variant, velocities normalised to the control.

:func:`summarize` reads a store's rows into a ``pandas.DataFrame`` with the columns of
:data:`SUMMARY_COLUMNS`; :func:`group_summary` gives mean ± sd over the groups (random
pairs, noise trials) as in Fig. 5A's "Control (Rand)"; :func:`summary_text` prints both.
"""

from __future__ import annotations

import math
import os

from modworm._errors import ModwormError
from modworm.surveys.store import ResultStore

__all__ = ["SUMMARY_COLUMNS", "group_summary", "summarize", "summary_text"]

#: Columns of :func:`summarize`, in order (then one ``vary:KEY`` column per varied key).
SUMMARY_COLUMNS = (
    "variant",
    "kind",
    "group",
    "ablated",
    "mean_speed_bl_s",
    "normalised_velocity",
    "mean_speed_um_s",
    "direction",
    "distance_bl",
    "net_displacement_bl",
    "backward_bouts",
    "backward_s",
    "t0_s",
    "t1_s",
    "seed",
    "noise_trial",
    "status",
    "error",
    "wall_s",
    "variant_id",
)


def summarize(store: str | os.PathLike | ResultStore):
    """One row per finished variant (the control first), as a ``pandas.DataFrame``.

    ``variant`` is the label, ``mean_speed_bl_s`` the mean signed speed from 2 s to
    the end (body lengths/s, forward > 0), ``normalised_velocity`` that speed divided
    by the control's absolute speed (so the sign is the direction: +1 is the control
    going forward at its speed, −1 the same speed backward; NaN without a finished
    control or when the control does not move). Variants not yet run are left out.
    """
    st = store if isinstance(store, ResultStore) else ResultStore(store)
    st.manifest  # noqa: B018 - raises a clear error for a folder that is no store
    table = st.table()
    if table is None:
        raise ModwormError(
            f"the store {str(st.path)!r} has no finished run yet; run (or resume) its survey first."
        )
    df = table.to_pandas()
    df = df.rename(columns={"label": "variant"})
    control = df[df["kind"] == "control"]
    ref = math.nan
    if len(control) and control["status"].iloc[0] == "ok":
        ref = abs(float(control["mean_speed_bl_s"].iloc[0]))
    df["normalised_velocity"] = df["mean_speed_bl_s"] / ref if ref > 0 else math.nan
    vary = [c for c in df.columns if c.startswith("vary:")]
    cols = [c for c in SUMMARY_COLUMNS if c in df.columns] + vary
    return df[cols].reset_index(drop=True)


def group_summary(df):
    """Mean ± sd (and n) of ``mean_speed_bl_s`` and ``normalised_velocity`` per non-empty
    ``group`` over the rows with status ``ok``; a ``pandas.DataFrame``.

    ``forward``/``backward``/``none`` count the rows by the direction of their mean
    speed; ``backward_1s`` counts the rows with a backward bout of at least 1 s
    (``backward_bouts >= 1``; −1 for a store written before that column existed)."""
    import pandas as pd

    ok = df[(df["status"] == "ok") & (df["group"] != "")]
    if ok.empty:
        return pd.DataFrame(
            columns=["group", "n", "mean_speed_bl_s", "sd_speed_bl_s", "normalised_velocity",
                     "sd_normalised_velocity", "forward", "backward", "none", "backward_1s"]
        )  # fmt: skip
    g = ok.groupby("group", sort=False)
    out = pd.DataFrame(
        {
            "n": g.size(),
            "mean_speed_bl_s": g["mean_speed_bl_s"].mean(),
            "sd_speed_bl_s": g["mean_speed_bl_s"].std(ddof=1),
            "normalised_velocity": g["normalised_velocity"].mean(),
            "sd_normalised_velocity": g["normalised_velocity"].std(ddof=1),
            "forward": g["direction"].apply(lambda s: int((s == "forward").sum())),
            "backward": g["direction"].apply(lambda s: int((s == "backward").sum())),
            "none": g["direction"].apply(lambda s: int((s == "none").sum())),
        }
    )
    # trials that move backward for at least 1 s (the paper's count, Section 3.6.1);
    # stores written before the column existed have none
    if "backward_bouts" in ok.columns:
        out["backward_1s"] = g["backward_bouts"].apply(lambda s: int((s >= 1).sum()))
    else:
        out["backward_1s"] = -1
    return out.reset_index()


def summary_text(df, groups=None) -> str:
    """The table as aligned text, then the groups' mean ± sd."""
    lines = []
    w = max([len("variant")] + [len(str(v)) for v in df["variant"]])
    lines.append(
        f"{'variant':<{w}}  {'mean_speed_bl_s':>15}  {'normalised':>10}  {'µm/s':>7}  "
        f"{'direction':<9}  {'distance_bl':>11}  status"
    )
    for r in df.itertuples(index=False):
        lines.append(
            f"{r.variant:<{w}}  {r.mean_speed_bl_s:>+15.4f}  {r.normalised_velocity:>+10.3f}  "
            f"{r.mean_speed_um_s:>+7.1f}  {r.direction:<9}  {r.distance_bl:>+11.4f}  {r.status}"
            + (f" ({r.error})" if r.status != "ok" else "")
        )
    groups = group_summary(df) if groups is None else groups
    for g in groups.itertuples(index=False):
        lines.append(
            f"{g.group}: n = {g.n}, mean speed {g.mean_speed_bl_s:+.4f} ± "
            f"{_sd(g.sd_speed_bl_s)} body lengths/s, normalised {g.normalised_velocity:+.3f} "
            f"± {_sd(g.sd_normalised_velocity)}; forward {g.forward}, backward {g.backward}, "
            f"none {g.none}"
            + (f"; backward for >= 1 s in {g.backward_1s}" if g.backward_1s >= 0 else "")
        )
    return "\n".join(lines)


def _sd(x) -> str:
    return "nan" if x is None or not math.isfinite(x) else f"{x:.4f}"
