"""``modworm run``: a scenario, a spec file (.toml), or a result's spec again (--rerun)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from modworm._errors import ModwormError
from modworm.cli._flags import FORMATTER, add_run_options, progress, spec_from_args

EXAMPLES = """examples:
  modworm run gentle-posterior --out forward.nc --video forward.mp4
  modworm run avoidance --set model.feedback.delay_s=0.5 --out avoid.nc
  modworm run my_run.toml --seed 3 --out run3.nc
  modworm run --stimulus PLML=700 --stimulus PLMR=700 --no-feedback --out plm.nc
  modworm run forward --kind neural --out forward_neural.nc
  modworm run gentle-posterior --print-spec > gp.toml     # the resolved spec, no run
  modworm run forward.nc --rerun --out again.nc           # regenerate a result"""


def add_parser(subparsers) -> None:
    """Add ``modworm run`` to the command line's subparsers."""
    p = subparsers.add_parser(
        "run",
        help="run a scenario, a spec file (.toml), or a result's spec again (.nc --rerun)",
        description="Run a named scenario (modworm scenario list), a run spec file "
        "(docs/experiments.md) or nothing (an empty spec: the base model, no stimulus), "
        "changed by the flags below and --set KEY=VALUE. The result stores its fully "
        "resolved spec; `modworm run RESULT.nc --rerun` regenerates it.",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
    )
    p.add_argument(
        "source",
        nargs="?",
        metavar="NAME|SPEC.toml|RESULT.nc",
        help="a scenario name, a spec file, or (with --rerun) a result file",
    )
    p.add_argument("--rerun", action="store_true", help="run the spec stored in RESULT.nc again")
    add_run_options(p)
    p.set_defaults(func=run)


def run_spec(args: argparse.Namespace, base) -> int:
    """Run ``base`` changed by the flags of :func:`~modworm.cli._flags.add_run_options`
    (or print it: --print-spec); also ``modworm scenario run``'s."""
    # heavy: loaded when the command runs
    from modworm.experiments import run as run_experiment
    from modworm.experiments import summary

    spec = spec_from_args(args, base)
    if args.print_spec:
        sys.stdout.write(spec.resolve().to_toml())
        return 0
    if not spec.output.file:
        raise ModwormError(
            "no result file: give --out FILE.nc (or output.file in the spec); "
            "--print-spec shows the spec without running it."
        )
    label = spec.meta.name or spec.resolved_kind
    frames = progress(args, "frames", unit="frames") if not args.quiet else None
    ds = run_experiment(spec, progress=progress(args, label), frame_progress=frames)
    print(f"wrote {spec.output.file}: {summary(ds)}")
    if spec.output.video:
        print(f"wrote {spec.output.video}")
    for _, path in spec.output.plots:
        print(f"wrote {path}")
    return 0


def run(args: argparse.Namespace) -> int:
    # heavy: loaded when the command runs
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
    return run_spec(args, base)
