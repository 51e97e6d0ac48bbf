"""``modworm plot KIND``: pictures of a result file."""

from __future__ import annotations

import argparse

from modworm.cli._flags import FORMATTER, PLOT_KINDS, check_out

EXAMPLES = """examples:
  modworm plot raster plm.nc --out plm.png
  modworm plot trajectory run.nc --out path.png
  modworm plot kymograph run.nc --out kymo.png
  modworm plot muscles run.nc --out forces.png
  modworm plot filmstrip run.nc --out frames.png"""


def add_parser(subparsers) -> None:
    """Add ``modworm plot`` to the command line's subparsers."""
    pl = subparsers.add_parser(
        "plot", help="pictures of a result file", epilog=EXAMPLES, formatter_class=FORMATTER
    )
    pl.add_argument("kind", choices=list(PLOT_KINDS))
    pl.add_argument("file", metavar="FILE.nc")
    pl.add_argument("--out", required=True, metavar="FILE.png")
    pl.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # heavy: loaded when the command runs
    from modworm import plot
    from modworm.engine import load_dataset

    out = check_out(args.out, (".png", ".pdf", ".svg"))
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
