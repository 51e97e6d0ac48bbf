"""The ``modworm`` command line: a thin layer that turns strings into modworm objects.

Run ``modworm --help`` or ``modworm COMMAND --help`` for the commands and examples.
Every command exits 0 on success, 2 on bad input (the message says what to fix), 3
when a simulation blew up (the partial result is saved next to ``--out``), 130 on
Ctrl-C and 143 on SIGTERM (a run keeps what it computed: ``NAME.partial.nc``).
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from modworm import __version__
from modworm._compile_setup import CLI_XLA_OPTIONS, enable_compile_cache, with_cli_xla_flags
from modworm._errors import ModwormError, SimulationBlowUpError
from modworm._progress import end_line

__all__ = ["main"]

log = logging.getLogger("modworm")

#: Names the CLI offers (kept here so that ``--help`` needs no data import; a test
#: checks them against modworm.data.CONNECTOMES and modworm.muscle.MUSCLE_MAPS).
CONNECTOME_NAMES = ("varshney2011-adjusted", "cook2019-adjusted", "varshney2011", "cook2019")
MUSCLE_MAP_NAMES = ("reference", "cook2019", "wormatlas")

EXAMPLES = {
    "simulate": """examples:
  modworm simulate neural --stimulus PLML=2000 --stimulus PLMR=2000 --duration 5 --out plm.nc
  modworm simulate neural --preset gentle-posterior --ablate AVBL,AVBR --out abl.nc --raster abl.png
  modworm simulate neural --connectome cook2019 --stimulus-file stim.npz --out cook.nc""",
    "connectome": """examples:
  modworm connectome export varshney2011-adjusted --out base_model.npz
  modworm connectome export varshney2011 --out varshney_raw.npz
  modworm connectome export cook2019-adjusted --out cook_adjusted.npz""",
    "muscle-map": """examples:
  modworm muscle-map export --out reference_map.npz      # the default map
  modworm muscle-map export cook2019 --out cook_map.npz""",
    "plot": """examples:
  modworm plot raster plm.nc --out plm.png
  modworm plot trajectory run.nc --out path.png
  modworm plot kymograph run.nc --out kymo.png
  modworm plot muscles run.nc --out forces.png
  modworm plot filmstrip run.nc --out frames.png""",
    "run": """examples:
  modworm run gentle-posterior --out forward.nc --video forward.mp4
  modworm run avoidance --set model.feedback.delay_s=0.5 --out avoid.nc
  modworm run my_run.toml --seed 3 --out run3.nc
  modworm run --stimulus PLML=700 --stimulus PLMR=700 --no-feedback --out plm.nc
  modworm run forward --kind neural --out forward_neural.nc
  modworm run gentle-posterior --print-spec > gp.toml     # the resolved spec, no run
  modworm run forward.nc --rerun --out again.nc           # regenerate a result""",
    "scenario": """examples:
  modworm scenario list
  modworm scenario show riv-turns > riv.toml
  modworm scenario show avoidance --resolved
  modworm scenario run wave-forward --duration 4 --out wave.nc""",
    "animate": """examples:
  modworm animate forward.nc --out forward.mp4
  modworm animate forward.nc --out forward.gif --fps 15""",
    "neurons": """examples:
  modworm neurons                      # the 279 neurons of the model, one per line
  modworm neurons --group motor        # sensory, inter or motor
  modworm neurons | grep '^AV'""",
    "bench": """examples:
  modworm bench neural
  modworm bench neural --durations 10,60 --json bench.json
  modworm bench loop --json loop.json
  modworm bench ensemble                            # N = 1, 8, 64, 256 × 10 s, ±10 % weights
  modworm bench ensemble --sizes 1,8 --duration 2 --what stimulus --json ens.json""",
    "analyze": """examples:
  modworm analyze svd forward.nc --t0 2 --json svd.json --plot svd.png
  modworm analyze svd forward.nc --neurons motor
  modworm analyze period forward.nc --classes DB,VB --plot wave.png
  modworm analyze period avoidance.nc --classes DB --window-s 4 --step-s 1
  modworm analyze eigenworms run.nc --basis eigenworms.npy --reference-coefficients ref.csv
  modworm analyze eigenworms run.nc --basis worms.mat:eigenWorms --along midline
  modworm analyze turns riv.nc --plot turns.png        # windows from the stimulus impulses
  modworm analyze forces riv.nc --segments 1-6 --windows 6:7.5,7.5:9""",
}


# ---------------------------------------------------------------------------- parsing helpers
def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return v


def _nonneg_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return v


def _parse_current(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise ModwormError(f"--stimulus expects NAME=pA (e.g. --stimulus PLML=2000); got {text!r}.")
    try:
        pA = float(value)
    except ValueError:
        raise ModwormError(
            f"--stimulus {text!r}: {value!r} is not a current in pA; write e.g. PLML=2000."
        ) from None
    if not math.isfinite(pA):
        raise ModwormError(f"--stimulus {text!r}: the current must be finite.")
    return name.strip(), pA


def _split_names(values: Sequence[str] | None) -> list[str]:
    out: list[str] = []
    for v in values or []:
        out.extend(x.strip() for x in v.split(",") if x.strip())
    return out


def _add_model_options(p: argparse.ArgumentParser, *, preset: bool) -> None:
    """Today's model and input flags; each sets a key of the run spec (None: unset)."""
    g = p.add_argument_group("model and input (each flag sets a spec key, see --print-spec)")
    g.add_argument(
        "--connectome",
        metavar="NAME|FILE.npz",
        help="varshney2011-adjusted (default: the paper's base model), cook2019-adjusted, "
        "varshney2011 or cook2019 (the raw published data), or a connectome FILE.npz "
        "[model.connectome]",
    )
    g.add_argument(
        "--stimulus",
        action="append",
        metavar="NAME=pA",
        help="constant current (pA) into a neuron, added to the stimulus; repeatable "
        "[a [[stimulus]] table]",
    )
    g.add_argument(
        "--stimulus-file",
        metavar="FILE.npz",
        help="sampled currents: arrays neurons (k), current (T×k, pA), dt (s), added to "
        "the stimulus",
    )
    if preset:
        g.add_argument(
            "--preset",
            metavar="NAME",
            help="touch preset added to the stimulus: gentle-posterior, gentle-anterior, "
            "harsh-posterior, harsh-anterior",
        )
    g.add_argument(
        "--ablate",
        action="append",
        metavar="NAME,NAME",
        help="neurons to ablate (all their connections removed); repeatable [model.ablate.neurons]",
    )
    g.add_argument(
        "--initial", metavar="FILE.npz", help="initial state: neurons, V0, s0 [initial.neural]"
    )
    g.add_argument(
        "--duration",
        type=_positive_float,
        help="simulated time in s (default: the scenario's, else 14 closed loop, 5 neural, "
        "8 inverse) [duration_s]",
    )
    g.add_argument("--dt", type=_positive_float, help="grid step in s (default 0.01) [dt_s]")
    g.add_argument("--seed", type=int, help="seed of the random initial state (default 0) [seeds]")
    g.add_argument("--quiet", action="store_true", help="no progress line")


def _add_loop_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("muscles, body, environment, feedback")
    g.add_argument(
        "--muscle-map",
        metavar="NAME|FILE.npz",
        help="reference (default: the paper's base-model map, rebuilt from public data), "
        "cook2019, wormatlas, or a FILE.npz with neurons, muscles, map (96 × n) "
        "[model.muscle_map]",
    )
    g.add_argument(
        "--muscles",
        choices=["static", "calcium"],
        help="muscle module: static (default, the reference) or calcium (Eqs. 17-19) "
        "[model.muscles]",
    )
    g.add_argument(
        "--environment",
        choices=["agar", "water"],
        help="fluid preset (default agar); replaces the fluid's values [model.environment]",
    )
    g.add_argument(
        "--viscosity",
        type=_positive_float,
        help="fluid viscosity, model units ≙ Pa·s (overrides the environment's: agar 0.01, "
        "water 0.001; at most 9.8e4 on agar, 1.4e5 on water, see docs/body.md) "
        "[model.environment.viscosity]",
    )
    g.add_argument(
        "--feedback-delay",
        type=_nonneg_float,
        metavar="S",
        help="proprioceptive delay in s (default 0.6) [model.feedback.delay_s]",
    )
    g.add_argument(
        "--feedback-start",
        type=_nonneg_float,
        metavar="S",
        help="time feedback starts, s (default 1.18) [model.feedback.start_s]",
    )
    g.add_argument(
        "--feedback-gain", type=float, metavar="ALPHA", help="[model.feedback.gain] (default 1)"
    )
    g.add_argument(
        "--no-feedback",
        action="store_true",
        help="switch proprioception off [model.feedback.enabled = false]",
    )
    g.add_argument(
        "--body-initial",
        metavar="FILE.npz",
        help="initial body: body0 = x1, y1, 24 angles, their 26 velocities [initial.body]",
    )


#: The spec key each flag sets (named in error messages about that key).
FLAG_KEYS = {
    "--connectome": "model.connectome",
    "--muscle-map": "model.muscle_map",
    "--muscles": "model.muscles",
    "--environment": "model.environment.fluid",
    "--viscosity": "model.environment.viscosity",
    "--feedback-delay": "model.feedback.delay_s",
    "--feedback-start": "model.feedback.start_s",
    "--feedback-gain": "model.feedback.gain",
    "--no-feedback": "model.feedback.enabled",
    "--ablate": "model.ablate.neurons",
    "--initial": "initial.neural",
    "--body-initial": "initial.body",
    "--duration": "duration_s",
    "--dt": "dt_s",
    "--seed": "seeds",
    "--out": "output.file",
    "--video": "output.video",
    "--raster": "output.plots.raster",
    "--save-every": "output.save_every",
}


def _spec_from_args(args, base):
    """The run spec of ``base`` (a RunSpec) changed by the command's flags, then by
    ``--set KEY=VALUE`` (in that order; each validated with the key named)."""
    from modworm.experiments import RunSpec
    from modworm.experiments.overrides import parse_assignment, set_key

    if getattr(args, "kind", None):
        base = base.with_kind(args.kind)
    data = base.to_dict()
    model = data.setdefault("model", {})

    def put(key, value):
        nonlocal data
        data = set_key(data, key, value)

    for flag, key in FLAG_KEYS.items():
        attr = flag[2:].replace("-", "_")
        value = getattr(args, attr, None)
        if value is None or value is False:
            continue
        if flag == "--environment":
            model["environment"] = {"fluid": value}  # the preset's values, not the old ones
            data["model"] = model
        elif flag == "--no-feedback":
            put(key, False)
        elif flag == "--ablate":
            have = list(data.get("model", {}).get("ablate", {}).get("neurons", []))
            have += [n for n in _split_names(value) if n not in have]
            put(key, have)
        elif flag == "--seed":
            put(key, [value])
        else:
            put(key, value)
        model = data.setdefault("model", {})
    parts = data.setdefault("stimulus", [])
    if getattr(args, "preset", None):
        parts.append({"protocol": "touch", "preset": args.preset})
    for text in args.stimulus or []:
        name, pA = _parse_current(text)
        parts.append({"protocol": "constant", "neurons": [name], "amplitude_pA": pA})
    if args.stimulus_file:
        parts.append({"protocol": "sampled", "file": args.stimulus_file})
    if not parts:
        data.pop("stimulus")
    for name, path in getattr(args, "plot", None) or []:
        put(f"output.plots.{name}", path)
    for text in getattr(args, "set", None) or []:
        key, value = parse_assignment(text)
        put(key, value)
    return RunSpec.from_dict(data)


def _flag_note(error: Exception, args) -> str:
    """`` (set by --flag)`` when a spec error's key came from a flag the user gave."""
    key = getattr(error, "key", None)
    if not key:
        return ""
    for flag, k in FLAG_KEYS.items():
        given = getattr(args, flag[2:].replace("-", "_"), None) not in (None, False)
        if given and (key == k or key.startswith(k + ".") or key.startswith(k + "[")):
            return f" (set by {flag})"
    return ""


def _parse_plot(text: str) -> tuple[str, str]:
    kind, sep, path = text.partition("=")
    kinds = ("raster", "trajectory", "kymograph", "muscles", "filmstrip")
    if not sep or kind not in kinds or not path:
        raise argparse.ArgumentTypeError(
            f"expected KIND=FILE.png with KIND one of {', '.join(kinds)}; got {text!r}"
        )
    return kind, path


def _progress(args, label, unit="s"):
    from modworm._progress import TextProgress

    return TextProgress(label, enabled=not args.quiet, unit=unit)


def _check_out(path: str, suffixes: tuple[str, ...], flag: str = "--out") -> Path:
    """``path`` if a file can be written there (checked before any work), else an error
    naming the flag, the path and why."""
    from modworm.experiments._outputs import check_output_path

    return check_output_path(path, what=flag, suffixes=suffixes)


def _blowup_path(out: Path) -> Path:
    return out.with_name(out.stem + ".partial" + out.suffix)


# ---------------------------------------------------------------------------- commands
def _cmd_simulate_neural(args) -> int:
    from modworm.experiments import RunSpec, run

    spec = _spec_from_args(args, RunSpec(kind="neural"))
    ds = run(spec, progress=_progress(args, "neural"))
    print(
        f"wrote {spec.output.file} ({ds.sizes['time']} time points × {ds.sizes['neuron']} neurons)"
    )
    if args.raster:
        print(f"wrote {args.raster}")
    return 0


def _cmd_connectome_export(args) -> int:
    from modworm.data import load_connectome

    out = _check_out(args.out, (".npz",))
    c = load_connectome(args.name)
    c.to_npz(out)
    print(f"wrote {out}: {c.summary()}")
    return 0


def _cmd_muscle_map_export(args) -> int:
    from modworm.muscle import load_muscle_map

    out = _check_out(args.out, (".npz",))
    m = load_muscle_map(args.name)
    m.to_npz(out)
    print(f"wrote {out}: {m!r}")
    return 0


def _cmd_plot(args) -> int:
    from modworm import plot
    from modworm.engine import load_dataset

    out = _check_out(args.out, (".png", ".pdf", ".svg"))
    ds = load_dataset(args.file)
    fn = {
        "raster": plot.raster,
        "trajectory": plot.trajectory,
        "kymograph": plot.kymograph,
        "muscles": plot.muscle_raster,
        "filmstrip": plot.filmstrip,
    }[args.kind]
    fn(ds, out)
    print(f"wrote {out}")
    return 0


def _cmd_neurons(args) -> int:
    from modworm.data import catalogue

    cat = catalogue()
    names = [n for n, g in zip(cat.names, cat.group, strict=True) if args.group in (None, g)]
    try:
        sys.stdout.write("".join(f"{n}\n" for n in names))
        sys.stdout.flush()
    except BrokenPipeError:  # `modworm neurons | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


def _cmd_animate(args) -> int:
    from modworm.engine import load_dataset
    from modworm.plot import animate

    out = _check_out(args.out, (".mp4", ".gif"))
    ds = load_dataset(args.file)
    written = animate(
        ds,
        out,
        fps=args.fps,
        speed=args.speed,
        progress=_progress(args, "frames", unit="frames") if not args.quiet else None,
    )
    print(f"wrote {written}")
    return 0


def _run_spec(args, base) -> int:
    from modworm.experiments import run, summary

    spec = _spec_from_args(args, base)
    if args.print_spec:
        sys.stdout.write(spec.resolve().to_toml())
        return 0
    if not spec.output.file:
        raise ModwormError(
            "no result file: give --out FILE.nc (or output.file in the spec); "
            "--print-spec shows the spec without running it."
        )
    label = spec.meta.name or spec.resolved_kind
    frames = _progress(args, "frames", unit="frames") if not args.quiet else None
    ds = run(spec, progress=_progress(args, label), frame_progress=frames)
    print(f"wrote {spec.output.file}: {summary(ds)}")
    if spec.output.video:
        print(f"wrote {spec.output.video}")
    for _, path in spec.output.plots:
        print(f"wrote {path}")
    return 0


def _cmd_run(args) -> int:
    from modworm.experiments import RunSpec, load_spec, spec_of

    source = args.source
    if source is not None and source.lower().endswith(".nc"):
        if not args.rerun:
            raise ModwormError(
                f"{source!r} is a result file: add --rerun to run its stored spec again "
                f"(modworm run {source} --rerun --out AGAIN.nc)."
            )
        base = spec_of(source)
        data = base.to_dict()
        data.pop("output", None)
        base = RunSpec.from_dict(data)
        if args.out is None:
            p = Path(source)
            args.out = str(p.with_name(p.stem + ".rerun" + p.suffix))
    elif args.rerun:
        raise ModwormError("--rerun needs a result file: modworm run RESULT.nc --rerun.")
    else:
        base = RunSpec() if source is None else load_spec(source)
    return _run_spec(args, base)


def _cmd_scenario(args) -> int:
    from modworm.experiments import scenario, scenario_table

    if args.action == "list":
        rows = scenario_table()
        w = max(len(r.name) for r in rows)
        try:
            for r in rows:
                sys.stdout.write(f"{r.name:<{w}}  {r.description}  [{r.source}]\n")
            sys.stdout.flush()
        except BrokenPipeError:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    spec = scenario(args.name)
    if args.action == "show":
        sys.stdout.write((spec.resolve() if args.resolved else spec).to_toml())
        return 0
    return _run_spec(args, spec)


def _cmd_analyze(args) -> int:
    import json

    from modworm import plot
    from modworm.analysis import analyze
    from modworm.analysis._analyze import parse_segments, parse_windows
    from modworm.engine import load_dataset

    plot_out = _check_out(args.plot, (".png", ".pdf", ".svg")) if args.plot else None
    json_out = _check_out(args.json, (".json",)) if args.json else None
    ds = load_dataset(args.file)
    windows = parse_windows(args.windows) if args.windows else None
    a = analyze(
        args.kind, ds, t0_s=args.t0, t1_s=args.t1, neurons=_split_names(args.neurons) or None,
        center=args.center, n_modes=args.n_modes, classes=args.classes, window_s=args.window_s,
        step_s=args.step_s, basis=args.basis, reference=args.reference_coefficients,
        along=args.along, windows=windows, min_duration_s=args.min_duration,
        segments=parse_segments(args.segments) if args.segments else None,
    )  # fmt: skip
    lines = [a.text]
    if json_out is not None:
        doc = {"analysis": a.kind, "file": str(args.file), **a.summary}
        json_out.write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n")
        lines.append(f"wrote {json_out}")
    if plot_out is not None:
        if a.kind == "turns":
            w = [(c.t0_s, c.t1_s) for c in a.extra] or None
            md = a.result.min_duration_s
            plot.turns(ds, plot_out, windows=w, t0_s=args.t0, min_duration_s=md)
        else:
            draw = {"svd": plot.pca, "period": plot.motor_wave, "eigenworms": plot.eigenworms,
                    "forces": plot.force_balance}[a.kind]  # fmt: skip
            draw(a.result, plot_out)
        lines.append(f"wrote {plot_out}")
    try:
        print("\n".join(lines), flush=True)
    except BrokenPipeError:  # `modworm analyze … | head`: the files are written already
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


def _cmd_bench(args) -> int:
    from modworm.bench import bench_loop, bench_neural

    durations = [float(x) for x in args.durations.split(",")] if args.durations else None
    if args.which == "ensemble":
        from modworm.bench import bench_ensemble

        sizes = [int(x) for x in args.sizes.split(",")] if args.sizes else [1, 8, 64, 256]
        if any(n < 1 for n in sizes):
            raise ModwormError(f"--sizes must be whole numbers >= 1; got {args.sizes!r}.")
        report = bench_ensemble(
            sizes, duration_s=args.duration or 10.0, noise=args.noise, what=args.what,
            batch_size=args.batch_size, shared_preconditioner=args.shared_preconditioner,
        )  # fmt: skip
    elif args.which == "neural":
        report = bench_neural(durations_s=durations or [10.0, 60.0], scipy=not args.no_scipy)
    else:
        report = bench_loop(durations_s=durations or [10.0], scipy=not args.no_scipy)
    print(report.text())
    if args.json:
        report.save_json(args.json)
        print(f"wrote {args.json}")
    return 0


# ---------------------------------------------------------------------------- parser
def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1; got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1; got {text!r}")
    return v


def _add_save_every(p) -> None:
    p.add_argument(
        "--save-every",
        type=_positive_int,
        metavar="K",
        help="keep every K-th grid step in the result (default 1: all); the run still "
        "steps at --dt. For long runs whose outputs would not fit in memory "
        "[output.save_every]",
    )


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--kind",
        choices=["closed-loop", "neural", "inverse"],
        help="closed-loop (default), neural (the nervous system alone: drops muscles, body "
        "and feedback) or inverse (inverse integration of [inverse]'s force wave) [kind]",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="set any spec key, e.g. --set model.feedback.delay_s=0.5 or --set "
        "stimulus[1].amplitude_pA=3000 (VALUE is TOML; bare text is a string); "
        "repeatable, applied after the other flags",
    )
    p.add_argument(
        "--print-spec",
        action="store_true",
        help="print the fully resolved spec (TOML) and exit without running",
    )
    _add_model_options(p, preset=False)
    _add_loop_options(p)
    o = p.add_argument_group("outputs")
    o.add_argument("--out", metavar="FILE.nc", help="result file (NetCDF) [output.file]")
    _add_save_every(o)
    o.add_argument("--video", metavar="FILE.mp4", help="also render an animation [output.video]")
    o.add_argument(
        "--plot",
        action="append",
        type=_parse_plot,
        metavar="KIND=FILE.png",
        help="also draw a plot: raster, trajectory, kymograph, muscles or filmstrip; "
        "repeatable [output.plots]",
    )


def _parser() -> argparse.ArgumentParser:
    fmt = argparse.RawDescriptionHelpFormatter
    p = argparse.ArgumentParser(
        prog="modworm",
        description="Modular whole-animal simulation of C. elegans (modWorm base model).",
        epilog="examples:\n  modworm run gentle-posterior --out run.nc --video run.mp4\n"
        "  modworm simulate neural --preset gentle-posterior --out n.nc --raster n.png\n"
        "  modworm COMMAND --help",
        formatter_class=fmt,
    )
    p.add_argument("--version", action="version", version=f"modworm {__version__}")
    p.add_argument(
        "--log-level",
        default="WARNING",
        choices=["DEBUG", "INFO", "WARNING", "ERROR"],
        help="logging level",
    )
    p.add_argument(
        "--no-compile-cache",
        action="store_true",
        help="do not keep compiled programs between runs (default: kept in the user cache "
        "directory, e.g. ~/.cache/modworm/jax, so that a repeated run starts in about a "
        "second; also off with MODWORM_NO_COMPILE_CACHE=1)",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    sim = sub.add_parser(
        "simulate", help="simulate a system", epilog=EXAMPLES["simulate"], formatter_class=fmt
    )
    simsub = sim.add_subparsers(dest="system", metavar="SYSTEM")
    simsub.required = True
    neu = simsub.add_parser(
        "neural",
        help="the nervous system alone (MODEL.md §2)",
        epilog=EXAMPLES["simulate"],
        formatter_class=fmt,
    )
    _add_model_options(neu, preset=True)
    neu.add_argument("--out", required=True, metavar="FILE.nc", help="result file (NetCDF)")
    neu.add_argument("--raster", metavar="FILE.png", help="also write a ΔV raster plot")
    _add_save_every(neu)
    neu.set_defaults(func=_cmd_simulate_neural)

    con = sub.add_parser(
        "connectome", help="connectome data", epilog=EXAMPLES["connectome"], formatter_class=fmt
    )
    consub = con.add_subparsers(dest="action", metavar="ACTION")
    consub.required = True
    exp = consub.add_parser(
        "export",
        help="write a connectome to .npz (neurons, gap, syn, inhibitory)",
        epilog=EXAMPLES["connectome"],
        formatter_class=fmt,
    )
    exp.add_argument(
        "name",
        metavar="NAME",
        choices=list(CONNECTOME_NAMES),
        help=", ".join(CONNECTOME_NAMES),
    )
    exp.add_argument("--out", required=True, metavar="FILE.npz")
    exp.set_defaults(func=_cmd_connectome_export)

    mm = sub.add_parser(
        "muscle-map",
        help="neuron-to-muscle maps",
        epilog=EXAMPLES["muscle-map"],
        formatter_class=fmt,
    )
    mmsub = mm.add_subparsers(dest="action", metavar="ACTION")
    mmsub.required = True
    mexp = mmsub.add_parser(
        "export",
        help="write a muscle map to .npz (neurons, muscles, map 96 × n, provenance)",
        epilog=EXAMPLES["muscle-map"],
        formatter_class=fmt,
    )
    mexp.add_argument(
        "name",
        nargs="?",
        default=MUSCLE_MAP_NAMES[0],
        metavar="NAME",
        choices=list(MUSCLE_MAP_NAMES),
        help=f"{', '.join(MUSCLE_MAP_NAMES)} (default {MUSCLE_MAP_NAMES[0]})",
    )
    mexp.add_argument("--out", required=True, metavar="FILE.npz")
    mexp.set_defaults(func=_cmd_muscle_map_export)

    pl = sub.add_parser(
        "plot", help="pictures of a result file", epilog=EXAMPLES["plot"], formatter_class=fmt
    )
    pl.add_argument("kind", choices=["raster", "trajectory", "kymograph", "muscles", "filmstrip"])
    pl.add_argument("file", metavar="FILE.nc")
    pl.add_argument("--out", required=True, metavar="FILE.png")
    pl.set_defaults(func=_cmd_plot)

    ne = sub.add_parser(
        "neurons",
        help="list the model's neuron names",
        description="Print the names of the model's 279 neurons, one per line, in the "
        "catalogue's order (sensory, inter, motor; the spelling modworm uses, e.g. VB01).",
        epilog=EXAMPLES["neurons"],
        formatter_class=fmt,
    )
    ne.add_argument(
        "--group", choices=["sensory", "inter", "motor"], help="only the neurons of one group"
    )
    ne.set_defaults(func=_cmd_neurons)

    an = sub.add_parser(
        "animate",
        help="video of the crawling worm",
        epilog=EXAMPLES["animate"],
        formatter_class=fmt,
    )
    an.add_argument("file", metavar="FILE.nc")
    an.add_argument("--out", required=True, metavar="FILE.mp4", help=".mp4 (H.264) or .gif")
    an.add_argument("--fps", type=_positive_float, default=25.0, help="frames per second")
    an.add_argument(
        "--speed", type=_positive_float, default=1.0, help="playback speed (2 = twice real time)"
    )
    an.add_argument("--quiet", action="store_true")
    an.set_defaults(func=_cmd_animate)

    run = sub.add_parser(
        "run",
        help="run a scenario, a spec file (.toml), or a result's spec again (.nc --rerun)",
        description="Run a named scenario (modworm scenario list), a run spec file "
        "(docs/experiments.md) or nothing (an empty spec: the base model, no stimulus), "
        "changed by the flags below and --set KEY=VALUE. The result stores its fully "
        "resolved spec; `modworm run RESULT.nc --rerun` regenerates it.",
        epilog=EXAMPLES["run"],
        formatter_class=fmt,
    )
    run.add_argument(
        "source",
        nargs="?",
        metavar="NAME|SPEC.toml|RESULT.nc",
        help="a scenario name, a spec file, or (with --rerun) a result file",
    )
    run.add_argument("--rerun", action="store_true", help="run the spec stored in RESULT.nc again")
    _add_run_options(run)
    run.set_defaults(func=_cmd_run)

    sc = sub.add_parser(
        "scenario",
        help="the paper's protocols by name (list, show, run)",
        epilog=EXAMPLES["scenario"],
        formatter_class=fmt,
    )
    scsub = sc.add_subparsers(dest="action", metavar="ACTION")
    scsub.required = True
    sl = scsub.add_parser("list", help="name, description and source of every scenario")
    sl.set_defaults(func=_cmd_scenario)
    ss = scsub.add_parser("show", help="a scenario's spec as TOML")
    ss.add_argument("name", metavar="NAME")
    ss.add_argument("--resolved", action="store_true", help="with every default filled in")
    ss.set_defaults(func=_cmd_scenario)
    sr = scsub.add_parser(
        "run",
        help="run a scenario (same as modworm run NAME)",
        epilog=EXAMPLES["run"],
        formatter_class=fmt,
    )
    sr.add_argument("name", metavar="NAME")
    _add_run_options(sr)
    sr.set_defaults(func=_cmd_scenario)

    b = sub.add_parser(
        "bench",
        help="speed benchmarks (ratios against SciPy in the same run)",
        epilog=EXAMPLES["bench"],
        formatter_class=fmt,
    )
    b.add_argument("which", choices=["neural", "loop", "ensemble"])
    b.add_argument("--durations", metavar="S,S", help="simulated durations (s), comma-separated")
    b.add_argument("--no-scipy", action="store_true", help="skip the SciPy reference solve")
    b.add_argument("--json", metavar="FILE.json", help="write the numbers as JSON")
    e = b.add_argument_group("ensemble")
    e.add_argument("--sizes", metavar="N,N", help="ensemble sizes (default 1,8,64,256)")
    e.add_argument("--duration", type=_positive_float, metavar="S", help="simulated time per "
                   "run in s (default 10)")  # fmt: skip
    e.add_argument("--noise", type=float, default=0.1, metavar="R", help="relative noise "
                   "(default 0.10 = ±10 %%)")  # fmt: skip
    e.add_argument("--what", default="weights", help="what the noise perturbs: weights "
                   "(default), params or stimulus")  # fmt: skip
    e.add_argument("--batch-size", type=int, metavar="B", help="variants per batch (default: "
                   "the memory budget's)")  # fmt: skip
    e.add_argument("--shared-preconditioner", action="store_true", help="the base model's "
                   "neural matrices for every variant (Ensemble.run(shared_preconditioner=True))")
    b.set_defaults(func=_cmd_bench)

    az = sub.add_parser(
        "analyze",
        help="measure a result: svd, period, eigenworms, turns, forces (docs/analysis.md)",
        description="Print the numbers of one analysis of a result file (modworm.analysis); "
        "windows start 1 s after the start (the transient) unless --t0 is given.",
        epilog=EXAMPLES["analyze"],
        formatter_class=fmt,
    )
    az.add_argument("kind", choices=["svd", "period", "eigenworms", "turns", "forces"])
    az.add_argument("file", metavar="FILE.nc")
    az.add_argument("--t0", type=float, metavar="S", help="window start (s)")
    az.add_argument("--t1", type=float, metavar="S", help="window end (s)")
    az.add_argument("--json", metavar="FILE.json", help="also write the numbers as JSON")
    az.add_argument("--plot", metavar="FILE.png", help="also draw the analysis (.png/.pdf/.svg)")
    g = az.add_argument_group("svd")
    g.add_argument("--neurons", action="append", metavar="NAME,GROUP", help="only these "
                   "neurons or groups, e.g. motor (repeatable)")  # fmt: skip
    g.add_argument("--center", action="store_true", help="remove each neuron's mean first")
    g.add_argument("--n-modes", type=int, metavar="K", help="modes kept (svd 3, eigenworms 7)")
    g = az.add_argument_group("period")
    g.add_argument("--classes", metavar="DB,VB", help="neuron classes (default auto: DB,VB "
                   "or DA,VA, whichever is more active)")  # fmt: skip
    g.add_argument("--window-s", type=_positive_float, metavar="S", help="also sliding windows")
    g.add_argument("--step-s", type=_positive_float, metavar="S", help="their step (default 1)")
    g = az.add_argument_group("eigenworms")
    g.add_argument("--basis", metavar="FILE[:VAR]", help="48 x K basis (.npy, .mat, .csv, "
                   ".txt, .json); default a PCA of the run's postures")  # fmt: skip
    g.add_argument("--reference-coefficients", metavar="FILE[:VAR]", help="K reference "
                   "coefficients: prints the error of SM Eq. 34")  # fmt: skip
    g.add_argument("--along", choices=["index", "arc_length", "midline"], help="how the 48 "
                   "body angles are made (default index, the paper's)")  # fmt: skip
    g = az.add_argument_group("turns and forces")
    g.add_argument("--windows", metavar="T0:T1,...", help="windows (s); turns: default the "
                   "stimulus impulses")  # fmt: skip
    g.add_argument("--min-duration", type=_nonneg_float, metavar="S", help="shortest bout "
                   "counted (turns, default 1 s)")  # fmt: skip
    g.add_argument("--segments", metavar="1-6,10", help="muscle segments (forces, default all)")
    az.set_defaults(func=_cmd_analyze)

    from modworm._cli_survey import add_results_parser, add_survey_parser

    add_survey_parser(sub, fmt)  # modworm survey ablation|noise|grid|line-search
    add_results_parser(sub, fmt)  # modworm results summarize
    from modworm._cli_ensemble import add_ensemble_parser

    add_ensemble_parser(sub, fmt)  # modworm ensemble
    from modworm._cli_export import add_export_parser

    add_export_parser(sub, fmt)  # modworm export wcon|csv
    from modworm._cli_fit import add_fit_parser

    add_fit_parser(sub, fmt)  # modworm fit ga|gradient
    from modworm._cli_report import add_report_parser
    from modworm._cli_validate import add_validate_parser

    add_validate_parser(sub, fmt)  # modworm validate
    add_report_parser(sub, fmt)  # modworm report
    from modworm._cli_variations import add_variations_parser

    add_variations_parser(sub, fmt)  # modworm variations list|compare
    return p


#: Thread-count variables of the BLAS libraries NumPy, SciPy and jaxlib's LAPACK use,
#: set to 1 by the command line unless the user set them: with several threads their
#: reductions round differently on different core counts, and the loop amplifies it.
_SINGLE_THREAD_BLAS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


#: XLA CPU options set by the command line (each unless XLA_FLAGS sets that flag
#: already): the fusion emitters off and small native while loops (docs/integrator.md,
#: "Cost"; modworm._compile_setup.CLI_XLA_OPTIONS).
CLI_XLA_FLAGS = " ".join(CLI_XLA_OPTIONS)


def _on_sigterm(signum, frame) -> None:
    from modworm._errors import Terminated

    raise Terminated()


def _interrupted(e: BaseException) -> int:
    """Say that the command was stopped (on its own line) and what was kept; 130 or 143."""
    from modworm._errors import SimulationInterrupted, Terminated

    end_line()  # the message starts on its own line, not after a progress line
    term = isinstance(e, Terminated) or getattr(e, "signal_name", "") == "SIGTERM"
    how = "terminated (SIGTERM)" if term else "interrupted (Ctrl-C)"
    if isinstance(e, SimulationInterrupted):
        if e.saved_to is not None:
            print(f"modworm: {how} at t = {e.time_s:.4f} s; the partial result (status "
                  f"\"interrupted\") was saved to:\n{e.saved_to}", file=sys.stderr)  # fmt: skip
        else:
            print(f"modworm: {how} at t = {e.time_s:.4f} s; nothing was saved (no --out).",
                  file=sys.stderr)  # fmt: skip
    else:
        print(f"modworm: {how}", file=sys.stderr)
    sys.stderr.flush()
    return 143 if term else 130


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``modworm`` command; returns the exit code.

    SIGTERM is turned into an exception (:class:`~modworm._errors.Terminated`) so that a
    run stops between two chunks and keeps its partial result, as on Ctrl-C.
    """
    if "jax" not in sys.modules:  # only effective before JAX starts
        os.environ["XLA_FLAGS"] = with_cli_xla_flags(os.environ.get("XLA_FLAGS"))
    # the same result on any number of cores: BLAS (LAPACK's solves of the engine's
    # start-up) single-threaded; batches parallelise over worms (docs/engine.md)
    for var in _SINGLE_THREAD_BLAS:
        os.environ.setdefault(var, "1")
    import signal

    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except (ValueError, OSError, AttributeError):  # not the main thread, or no SIGTERM
        previous = None
    try:
        return _main(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _main(argv: Sequence[str] | None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not args.no_compile_cache:
        enable_compile_cache()
    args.argv = list(sys.argv[1:] if argv is None else argv)  # recorded by survey stores
    logging.basicConfig(level=getattr(logging, args.log_level), format="%(levelname)s %(message)s")
    try:
        return int(args.func(args) or 0)
    except SimulationBlowUpError as e:
        end_line()  # the message starts on its own line, not after a progress line
        print(f"modworm: simulation blew up: {e}", file=sys.stderr)
        return 3
    except ModwormError as e:
        end_line()
        print(f"modworm: error: {e}{_flag_note(e, args)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:  # Ctrl-C, SIGTERM (Terminated), SimulationInterrupted
        return _interrupted(e)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
