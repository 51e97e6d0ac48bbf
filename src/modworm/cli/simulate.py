"""``modworm simulate neural``: the nervous system alone."""

from __future__ import annotations

import argparse

from modworm.cli._flags import (
    FORMATTER,
    add_model_options,
    add_save_every,
    progress,
    spec_from_args,
)

EXAMPLES = """examples:
  modworm simulate neural --stimulus PLML=2000 --stimulus PLMR=2000 --duration 5 --out plm.nc
  modworm simulate neural --preset gentle-posterior --ablate AVBL,AVBR --out abl.nc --raster abl.png
  modworm simulate neural --connectome cook2019 --stimulus-file stim.npz --out cook.nc"""


def add_parser(subparsers) -> None:
    """Add ``modworm simulate SYSTEM`` to the command line's subparsers."""
    sim = subparsers.add_parser(
        "simulate", help="simulate a system", epilog=EXAMPLES, formatter_class=FORMATTER
    )
    simsub = sim.add_subparsers(dest="system", metavar="SYSTEM")
    simsub.required = True
    neu = simsub.add_parser(
        "neural",
        help="the nervous system alone (docs/equations.md §2)",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
    )
    add_model_options(neu, preset=True)
    neu.add_argument("--out", required=True, metavar="FILE.nc", help="result file (NetCDF)")
    neu.add_argument("--raster", metavar="FILE.png", help="also write a ΔV raster plot")
    add_save_every(neu)
    neu.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # heavy: loaded when the command runs
    from modworm.experiments import RunSpec
    from modworm.experiments import run as run_experiment

    spec = spec_from_args(args, RunSpec(kind="neural"))
    ds = run_experiment(spec, progress=progress(args, "neural"))
    print(
        f"wrote {spec.output.file} ({ds.sizes['time']} time points × {ds.sizes['neuron']} neurons)"
    )
    if args.raster:
        print(f"wrote {args.raster}")
    return 0
