"""Run one survey variant and measure it: the row of metrics a result store keeps.

:func:`run_variant` is what every backend calls, in this process, a pool worker or a
Dask worker: it runs the variant's spec (with its weight noise), never raises for a
failed run (the row says ``status`` and ``error``) and returns the row and, when asked,
the full result Dataset.
"""

from __future__ import annotations

import json
import math
import socket
import time
import traceback
from typing import Any, NamedTuple

import xarray as xr

from modworm import __version__
from modworm._errors import SimulationBlowUpError
from modworm._jax import ensure_x64
from modworm.analysis import locomotion_direction, mean_signed_speed, net_displacement, reversals
from modworm.experiments.runner import run
from modworm.surveys.variants import Variant
from modworm.units import BODY_LENGTH_UM

__all__ = ["METRIC_COLUMNS", "MIN_BOUT_S", "Outcome", "measure", "run_variant", "window_start_s"]

#: Start of the metrics' window (s): the paper's velocities are from 2 s on, after the
#: touch transient; runs of 4 s or less use their second half.
WINDOW_START_S = 2.0

#: Metric columns of a row (besides the variant's description and the run's facts).
METRIC_COLUMNS = (
    "mean_speed_bl_s",
    "mean_speed_um_s",
    "direction",
    "distance_bl",
    "net_displacement_bl",
    "backward_bouts",
    "backward_s",
    "t0_s",
    "t1_s",
)

#: Shortest backward movement that counts as a backward bout (s): the paper counts a
#: trial as backward when the worm moves backward for at least 1 s (Section 3.6.1).
MIN_BOUT_S = 1.0


class Outcome(NamedTuple):
    """What :func:`run_variant` returns."""

    #: The store's row (:func:`result_row`; the store checks its columns, ``_ROW_COLUMNS``).
    row: dict[str, Any]
    #: The run's Dataset when traces were asked for and the run finished, else None.
    dataset: xr.Dataset | None


def window_start_s(duration_s: float) -> float:
    """2 s, or half the run for runs of 4 s or less."""
    return WINDOW_START_S if duration_s > 2 * WINDOW_START_S else duration_s / 2


def measure(ds: xr.Dataset) -> dict[str, Any]:
    """The metrics of a closed-loop result over ``window_start_s`` → the end.

    ``mean_speed_bl_s``: :func:`modworm.analysis.mean_signed_speed` (body lengths/s,
    forward > 0); ``mean_speed_um_s`` the same in µm/s; ``direction``:
    :func:`~modworm.analysis.locomotion_direction`; ``distance_bl``: the signed distance
    along the heading over the window, the mean signed speed × its length (the
    directional distance of SM §IV); ``net_displacement_bl``: the straight-line
    displacement of the centre of mass; ``backward_bouts`` the number of bouts of
    backward locomotion lasting at least :data:`MIN_BOUT_S` in the window and
    ``backward_s`` their total duration (:func:`modworm.analysis.reversals` with its
    defaults: smoothed speed, ±0.02 body lengths/s hysteresis), so a trial "moves
    backward for at least 1 s" when ``backward_bouts >= 1`` even if its mean speed is
    forward. Results without a body (kind neural) give NaN.
    """
    nan = float("nan")
    if "x" not in ds or ds.sizes.get("time", 0) < 3:
        return {
            "mean_speed_bl_s": nan,
            "mean_speed_um_s": nan,
            "direction": "",
            "distance_bl": nan,
            "net_displacement_bl": nan,
            "backward_bouts": nan,
            "backward_s": nan,
            "t0_s": nan,
            "t1_s": nan,
        }
    t1 = float(ds.time[-1])
    t0 = window_start_s(t1)
    v = float(mean_signed_speed(ds, t0_s=t0))
    rev = reversals(ds, t0_s=t0, min_duration_s=MIN_BOUT_S)
    bouts = [b - a for a, b in rev.backward_bouts if b - a >= MIN_BOUT_S - 1e-9]
    return {
        "mean_speed_bl_s": v,
        "mean_speed_um_s": v * BODY_LENGTH_UM,
        "direction": locomotion_direction(ds, t0_s=t0),
        "distance_bl": v * (t1 - t0),
        "net_displacement_bl": float(net_displacement(ds, t0_s=t0)),
        "backward_bouts": float(len(bouts)),
        "backward_s": float(sum(bouts)),
        "t0_s": t0,
        "t1_s": t1,
    }


def _describe_error(e: BaseException) -> str:
    tb = traceback.extract_tb(e.__traceback__)
    where = f" (at {tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno})" if tb else ""
    return f"{type(e).__name__}: {e}{where}"


def run_variant(
    variant: Variant,
    *,
    traces: bool = False,
    jax_cache: str | None = None,
    backend: str = "",
) -> Outcome:
    """Run a variant and measure it; never raises for a failed run.

    Parameters
    ----------
    variant:
        What to run.
    traces:
        Also return the result Dataset (the store writes it beside the row).
    jax_cache:
        A folder for JAX's persistent compilation cache (set once per process), so that
        new worker processes and resumed surveys skip most of the compilation.
    backend:
        Name of the backend, recorded in the row.
    """
    _setup(jax_cache)
    t_start = time.time()
    t0 = time.perf_counter()
    ds = None
    status, error = "ok", ""
    try:
        ds = run(variant.spec, write=False, transform=variant.transform())
        metrics = measure(ds)
    except Exception as e:  # noqa: BLE001 - a survey records every failure as a row
        status = "blowup" if isinstance(e, SimulationBlowUpError) else "error"
        error = _describe_error(e)
        metrics = measure(xr.Dataset())
        ds = None
    wall = time.perf_counter() - t0
    row = result_row(
        variant, metrics, wall_s=wall, status=status, error=error, t_start=t_start, backend=backend
    )
    return Outcome(row, ds if (traces and ds is not None) else None)


def result_row(
    variant,
    metrics: dict[str, Any],
    *,
    wall_s: float,
    status: str,
    error: str,
    t_start: float,
    backend: str,
) -> dict[str, Any]:
    """One store row: the variant's description, its metrics and how the run went.

    Shared by :func:`run_variant` and the batched ensemble, so both write the same
    columns in the same order.
    """
    spec = variant.spec
    row: dict[str, Any] = {
        "variant_id": variant.id,
        "label": variant.label,
        "kind": variant.kind,
        "group": variant.group,
        "ablated": ",".join(variant.ablated),
        "varied": json.dumps([[k, v] for k, v in variant.varied]),
        "noise_relative": variant.noise.relative if variant.noise else math.nan,
        "noise_trial": variant.noise.trial if variant.noise else -1,
        "seed": int(spec.seeds[0]),
        "duration_s": float(spec.duration_s),
        **metrics,
        "wall_s": wall_s,
        "status": status,
        "error": error,
        "modworm_version": __version__,
        "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(t_start)),
        "host": socket.gethostname(),
        "backend": backend,
        "spec_toml": variant.spec_toml,
    }
    for k, v in variant.varied:
        row[f"vary:{k}"] = v
    return row


_CACHE_SET: list[str] = []


def _setup(jax_cache: str | None) -> None:
    """float64 JAX, and the persistent compilation cache once per process."""
    import jax

    ensure_x64()
    if jax_cache and not _CACHE_SET:
        jax.config.update("jax_compilation_cache_dir", str(jax_cache))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
        _CACHE_SET.append(str(jax_cache))
