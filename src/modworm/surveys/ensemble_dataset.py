"""An ensemble's result: one Dataset with a ``variant`` dimension, and one member of it.

:func:`ensemble_dataset` assembles the batched engine's arrays with each variant's
description and metrics (:func:`modworm.surveys.measure.measure`); :func:`member` turns
variant ``i`` back into a single-run Dataset for the plots and analyses of one run.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import xarray as xr

from modworm._errors import ModwormError
from modworm.body import midline, segment_points
from modworm.experiments.spec import RunSpec
from modworm.surveys.measure import METRIC_COLUMNS, measure
from modworm.surveys.variants import Variant

__all__ = ["ensemble_dataset", "member"]

_NEURAL = ("V", "s", "Vth", "V_E")
_UNITS = {
    "V": ("mV", "membrane voltage"),
    "s": ("1", "synaptic activity"),
    "Vth": ("mV", "resting potential of the network (Vth)"),
    "V_E": ("mV", "superposed voltage (feedback + external)"),
    "muscle_force": ("body force units", "muscle force"),
}
_BODY_UNITS = {"units": "body units (segment length 1; body length 20.4)"}


def ensemble_dataset(
    result, variants: Sequence[Variant], specs: Sequence[RunSpec], neurons
) -> xr.Dataset:
    """The Dataset of a batched run (dims ``variant``, ``time``, …) with per-variant
    descriptions and metrics."""

    N, t = len(variants), result.t
    a = result.arrays
    coords: dict[str, Any] = {
        "variant": ("variant", np.arange(N)),
        "time": ("time", t, {"units": "s", "long_name": "time"}),
        "label": ("variant", np.array([v.label for v in variants], dtype=str)),
        "kind": ("variant", np.array([v.kind for v in variants], dtype=str)),
        "group": ("variant", np.array([v.group for v in variants], dtype=str)),
        "ablated": ("variant", np.array([",".join(v.ablated) for v in variants], dtype=str)),
        "varied": (
            "variant",
            np.array(
                [json.dumps([[k, x] for k, x in v.varied], default=str) for v in variants],
                dtype=str,
            ),
        ),  # fmt: skip
        "noise_relative": (
            "variant",
            np.array([float(v.noise.relative) if v.noise else math.nan for v in variants]),
        ),
        "noise_trial": (
            "variant",
            np.array([int(v.noise.trial) if v.noise else -1 for v in variants]),
        ),
        "seed": ("variant", np.array([int(s.seeds[0]) for s in specs])),
        "variant_id": ("variant", np.array([v.id for v in variants], dtype=str)),
        "status": ("variant", np.array(result.status, dtype=str)),
        "spec": ("variant", np.array([s.to_toml() for s in specs], dtype=str)),
    }
    data: dict[str, Any] = {}
    if any(k in a for k in _NEURAL):
        coords["neuron"] = ("neuron", np.array(list(neurons), dtype=str))
    for k in _NEURAL:
        if k in a:
            u, ln = _UNITS[k]
            data[k] = (("variant", "time", "neuron"), a[k], {"units": u, "long_name": ln})
    if "muscle_force" in a:
        coords["muscle"] = (
            "muscle",
            np.array([f"D{k:02d}" for k in range(1, 25)] + [f"V{k:02d}" for k in range(1, 25)]),
        )
        coords["side"] = ("muscle", np.array(["dorsal"] * 24 + ["ventral"] * 24))
        u, ln = _UNITS["muscle_force"]
        data["muscle_force"] = (("variant", "time", "muscle"), a["muscle_force"],
                                {"units": u, "long_name": ln})  # fmt: skip
    metrics: dict[str, list] = {c: [] for c in METRIC_COLUMNS}
    if "body" in a:
        Y = a["body"]
        px, py = segment_points(Y[..., 2:26], Y[..., 0], Y[..., 1])
        px, py = np.asarray(px), np.asarray(py)
        coords["segment"] = ("segment", np.arange(1, 25))
        data["x"] = (
            ("variant", "time", "segment"),
            px,
            {**_BODY_UNITS, "long_name": "body point x"},
        )
        data["y"] = (
            ("variant", "time", "segment"),
            py,
            {**_BODY_UNITS, "long_name": "body point y"},
        )
        data["phi"] = (("variant", "time", "segment"), Y[..., 2:26],
                       {"units": "rad", "long_name": "segment angle"})  # fmt: skip
        data["body_state"] = (
            ("variant", "time", "body_variable"),
            Y,
            {"long_name": "body state (x1, y1, 24 angles, their 26 velocities)"},
        )
        for i in range(N):
            one = xr.Dataset(
                {"x": (("time", "segment"), px[i]), "y": (("time", "segment"), py[i])},
                coords={"time": t},
            )
            row = measure(one if result.status[i] == "success" else xr.Dataset())
            for c in METRIC_COLUMNS:
                metrics[c].append(row[c])
        for c in METRIC_COLUMNS:
            vals = np.array(metrics[c], dtype=str if c == "direction" else float)
            data[c] = ("variant", vals, _METRIC_ATTRS.get(c, {}))
    return xr.Dataset(
        data,
        coords=coords,
        attrs={
            "title": "modworm ensemble (batched closed-loop runs)",
            "kind": "ensemble",
            "n_variants": N,
            "batch_size": result.batch_size,
            "n_batches": result.n_batches,
            "engine_wall_s": result.wall_s,
            "compile_s": result.compile_s,
            **{f"memory_{k}": int(v) for k, v in result.memory.items()},
        },
    )


_METRIC_ATTRS = {
    "mean_speed_bl_s": {"units": "body lengths/s", "long_name": "mean signed speed (forward > 0)"},
    "mean_speed_um_s": {"units": "um/s", "long_name": "mean signed speed (forward > 0)"},
    "distance_bl": {"units": "body lengths", "long_name": "signed distance along the heading"},
    "net_displacement_bl": {
        "units": "body lengths",
        "long_name": "net centre-of-mass displacement",
    },
    "backward_bouts": {"long_name": "backward bouts of at least 1 s in the window"},
    "backward_s": {"units": "s", "long_name": "time in backward bouts of at least 1 s"},
    "t0_s": {"units": "s", "long_name": "start of the metrics' window"},
    "t1_s": {"units": "s", "long_name": "end of the metrics' window"},
}


def member(ds: xr.Dataset, i: int) -> xr.Dataset:
    """Variant ``i`` of an ensemble result as a single-run Dataset (dims ``time``, …),
    with the smoothed midline, for the plots and analyses of one run."""

    if "variant" not in ds.dims:
        raise ModwormError("member: not an ensemble result (it has no `variant` dimension).")
    n = ds.sizes["variant"]
    if not isinstance(i, int | np.integer) or not -n <= i < n:
        raise ModwormError(f"member: variant index must be an integer in [0, {n}); got {i!r}.")
    one = ds.isel(variant=int(i))
    per = [k for k, c in one.coords.items() if c.dims == ()]
    attrs = {**ds.attrs, "title": "modworm closed-loop simulation (ensemble member)"}
    for k in per:
        v = one.coords[k].values
        attrs[f"variant_{k}" if k != "status" else "status"] = v.item() if v.shape == () else v
    metric = [k for k, v in one.data_vars.items() if v.dims == ()]
    for k in metric:
        attrs[k] = one[k].values.item()
    one = one.drop_vars(per + metric)
    if "x" in one:
        mx, my = midline(one["x"].values, one["y"].values)
        one = one.assign_coords(midline_point=("midline_point", np.arange(np.shape(mx)[1])))
        one["midline_x"] = (("time", "midline_point"), np.asarray(mx),
                            {**_BODY_UNITS, "long_name": "smoothed midline x"})  # fmt: skip
        one["midline_y"] = (("time", "midline_point"), np.asarray(my),
                            {**_BODY_UNITS, "long_name": "smoothed midline y"})  # fmt: skip
    one.attrs = attrs
    return one
