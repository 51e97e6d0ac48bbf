"""Running a spec: build → simulate (the engine's loops) → a result that stores its spec.

:func:`run` is the one entry point the command line and Python share. Every result
it returns carries ``attrs["spec"]`` (the fully resolved spec as TOML text),
``attrs["modworm_version"]`` and ``attrs["scenario"]``, so that :func:`rerun`
regenerates it from the file alone.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

import xarray as xr

from modworm import __version__
from modworm._errors import ModwormError
from modworm.analysis import locomotion_direction, mean_signed_speed
from modworm.engine import inverse_integration, load_dataset, simulate_model, simulate_neural
from modworm.engine.live import simulate_segments
from modworm.experiments._outputs import OutputWriteError, check_output_path, write_outputs
from modworm.experiments._validate import SpecError
from modworm.experiments.build import build, build_segments
from modworm.experiments.scenarios import SCENARIOS, scenario
from modworm.experiments.spec import RunSpec

__all__ = ["OutputWriteError", "load_spec", "rerun", "run", "spec_of", "stamp_result", "summary"]

log = logging.getLogger(__name__)

#: Name of the result attribute holding the resolved spec (TOML text).
SPEC_ATTR = "spec"


def run(
    spec: RunSpec,
    *,
    progress: Callable[[float, float], None] | None = None,
    write: bool = True,
    frame_progress: Callable[[float, float], None] | None = None,
    transform: Callable[[object], object] | None = None,
) -> xr.Dataset:
    """Run a spec and return its result (an ``xarray.Dataset``).

    Parameters
    ----------
    spec:
        A :class:`RunSpec` (resolved here) with exactly one seed (use
        :meth:`RunSpec.with_seed`; an ensemble runs many seeds, ``seed_variants``).
    progress:
        ``progress(done_s, total_s)`` after each simulated chunk.
    write:
        Write the outputs of ``[output]`` (result file, video, plots); False only
        returns the result.
    frame_progress:
        Progress of the video's frames.
    transform:
        ``transform(model) -> model``, applied to the built model before the run (the
        weight noise of a survey variant, :class:`~modworm.surveys.variants.WeightNoise`);
        what it does is not in the stored spec, so the caller records it.

    Raises
    ------
    SpecError
        A bad spec (the message names the key).
    SimulationBlowUpError
        The run blew up; the partial result is saved next to ``output.file``.
    SimulationInterrupted
        Ctrl-C (or SIGTERM, on the command line) stopped the run; the partial result,
        marked ``status = "interrupted …"``, is saved next to ``output.file``
        (``NAME.partial.nc``).
    OutputWriteError
        An output could not be written at the end although its folder was checked
        before the run; the result was saved in the working directory instead (the
        message and ``saved_to`` say where; ``result`` holds it).

    Every output path is checked before anything is built or simulated (its folder
    exists and can be written, it is not a folder), and the run's memory is estimated
    before its grid is allocated (:func:`modworm.engine.simulate_neural`).
    """
    if not isinstance(spec, RunSpec):
        raise ModwormError(f"run: spec must be a RunSpec; got {type(spec).__name__}.")
    r = spec.resolve()
    if len(r.seeds) != 1:
        raise SpecError(
            "seeds",
            f"spec key `seeds`: a single run takes one seed; got {list(r.seeds)}. Run each "
            "with spec.with_seed(s) (`--seed S` on the command line), or all of them as "
            "an ensemble (`modworm ensemble NAME --n N`, surveys.seed_variants).",
        )
    out = Path(r.output.file) if r.output.file else None
    if write:
        _check_folders(r)
    model, stimulus, initial = build(r)
    if transform is not None:
        model = transform(model)
    every = r.output.save_every or 1
    common = dict(
        duration_s=r.duration_s,
        dt_s=r.dt_s,
        stimulus=stimulus,
        seed=r.seeds[0],
        progress=progress,
        blowup_path=_blowup_path(out) if (out is not None and write) else None,
        save_every=every,
    )
    if r.kind == "neural":
        ds = simulate_neural(model, **common, **initial)
    elif r.kind == "closed-loop" and r.events:
        if every != 1:
            raise SpecError(
                "output.save_every",
                "spec key `output.save_every`: a run with [[events]] saves every grid step; "
                "remove save_every or the events.",
            )
        common.pop("save_every")
        ds = simulate_segments(build_segments(r), **common, **initial)
    elif r.kind == "closed-loop":
        ds = simulate_model(model, **common, **initial)
    else:
        inv = r.inverse
        body_only = inv.on == "body"  # the body alone: no chunks, decimated afterwards
        ds = inverse_integration(
            model,
            direction=inv.direction,
            period_s=inv.period_s,
            wavelength_body=inv.wavelength_body,
            amplitude=inv.amplitude,
            turn_bias=inv.turn_bias,
            on=inv.on.replace("-", "_"),
            **({"duration_s": r.duration_s, "dt_s": r.dt_s} if body_only else common),
            **initial,
        )
        if body_only and every > 1:
            ds = ds.isel(time=slice(None, None, every))
    stamp_result(ds, r)
    if write:
        write_outputs(ds, r, frame_progress)
    return ds


def stamp_result(ds, r: RunSpec):
    """``ds`` with the attributes a result of the resolved spec ``r`` carries (its spec
    as TOML, the version, the scenario and the kind: what :func:`rerun` reads); returns
    ``ds``."""
    ds.attrs[SPEC_ATTR] = r.to_toml()
    ds.attrs["modworm_version"] = __version__
    ds.attrs["scenario"] = r.meta.name or ""
    ds.attrs["kind"] = r.kind
    return ds


def _check_folders(r: RunSpec) -> None:
    """Every output of ``r`` can be written (checked before the run, by a probe file)."""
    paths = [("output.file", r.output.file), ("output.video", r.output.video)]
    paths += [(f"output.plots.{k}", v) for k, v in r.output.plots]
    seen: dict[Path, str] = {}
    for key, p in paths:
        if p is None:
            continue
        try:
            check_output_path(p, what=f"spec key `{key}`")
        except ModwormError as e:
            raise SpecError(key, str(e)) from None
        same = seen.get(Path(p).resolve())
        if same is not None:
            raise SpecError(
                key, f"spec keys `{same}` and `{key}` name the same file {p!r}; give each its own."
            )
        seen[Path(p).resolve()] = key


def _blowup_path(out: Path) -> Path:
    return out.with_name(out.stem + ".partial" + out.suffix)


def spec_of(result: xr.Dataset | str | Path) -> RunSpec:
    """The resolved spec stored in a result (a Dataset or a result file)."""
    ds = result if isinstance(result, xr.Dataset) else load_dataset(result)
    text = ds.attrs.get(SPEC_ATTR)
    where = "" if isinstance(result, xr.Dataset) else f" {str(result)!r}"
    if not text:
        raise ModwormError(
            f"the result{where} stores no run spec (attrs['spec']); only results written by "
            "modworm.experiments.run (`modworm run`, modworm >= 0.1) can be rerun."
        )
    stored = ds.attrs.get("modworm_version", "?")
    if stored != __version__:
        log.warning(
            "the result%s was made by modworm %s; this is %s: the rerun may differ",
            where,
            stored,
            __version__,
        )
    return RunSpec.from_toml_text(str(text), source=f"attrs['spec'] of{where or ' a result'}")


def rerun(
    result: xr.Dataset | str | Path,
    *,
    out: str | Path | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> xr.Dataset:
    """Run a result's stored spec again (its outputs replaced by ``out`` alone)."""
    spec = spec_of(result)
    data = spec.to_dict()
    data.pop("output", None)
    if out is not None:
        data["output"] = {"file": str(out)}
    return run(RunSpec.from_dict(data), progress=progress)


def load_spec(source: str | Path) -> RunSpec:
    """A spec from a scenario name, a ``.toml`` file, or a result file (``.nc``)."""
    text = str(source)
    if text.lower().endswith(".toml"):
        return RunSpec.from_toml(text)
    if text.lower().endswith(".nc"):
        return spec_of(text)
    if text in SCENARIOS or not Path(text).exists():
        return scenario(text)
    raise ModwormError(
        f"{text!r} is neither a scenario name, a spec file (.toml) nor a result (.nc); "
        "list the scenarios with `modworm scenario list`."
    )


def summary(ds: xr.Dataset) -> str:
    """One line about a result: direction and mean speed, or its size."""
    if "x" in ds and ds.sizes.get("time", 0) > 2:
        t_end = float(ds.time[-1])
        t0 = min(2.0, t_end / 2)
        v = float(mean_signed_speed(ds, t0_s=t0))
        direction = locomotion_direction(ds, t0_s=t0)
        return (
            f"{direction}, mean signed speed {v:+.3f} body lengths/s ({v * 1000:+.0f} µm/s) "
            f"over {t0:g}–{t_end:.2f} s"
        )
    n = ds.sizes.get("neuron")
    return f"{ds.sizes.get('time', 0)} time points" + (f" × {n} neurons" if n else "")
