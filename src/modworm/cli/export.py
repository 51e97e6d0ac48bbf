"""``modworm export wcon|csv``: a closed-loop result for the field's tools."""

from __future__ import annotations

import argparse

from modworm._errors import ModwormError
from modworm.cli._flags import FORMATTER

EXAMPLES = """examples:
  modworm export wcon run.nc --out run.wcon              # the midline for tracker tools
  modworm export wcon ens.nc --variant 0,3 --every 5 --out two.wcon
  modworm export csv run.nc --out path.csv                # centre-of-mass path, speeds"""


def _variants(text: str | None) -> list[int] | None:
    if not text:
        return None
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ModwormError(
            f"--variant takes variant indices separated by commas, e.g. 0,3; got {text!r}."
        ) from None


def add_parser(subparsers) -> None:
    """Add ``modworm export`` to the command line's subparsers."""
    ex = subparsers.add_parser(
        "export",
        help="write a result for other tools: wcon (midline), csv (path and speeds)",
        description="Write a closed-loop result (modworm run) or an ensemble (modworm "
        "ensemble; one worm per variant) in a format other tools read.",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
    )
    ex.add_argument("format", choices=["wcon", "csv"], help="wcon: Worm tracker Commons "
                    "Object Notation (JSON); csv: centre of mass, heading and speeds per "
                    "frame")  # fmt: skip
    ex.add_argument("file", metavar="RESULT.nc")
    ex.add_argument("--out", required=True, metavar="FILE", help="output file")
    ex.add_argument("--variant", metavar="I,J", help="ensemble variants (default all)")
    ex.add_argument("--body-length-um", type=float, default=1000.0, metavar="UM",
                    help="physical body length for the units (default 1000)")  # fmt: skip
    ex.add_argument("--every", type=int, default=1, metavar="K",
                    help="wcon: keep every K-th frame (default 1)")  # fmt: skip
    ex.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # heavy: loaded when the command runs
    from modworm.engine import load_dataset
    from modworm.export import write_path_csv, write_wcon

    ds = load_dataset(args.file)
    variants = _variants(args.variant)
    if args.format == "wcon":
        out = write_wcon(
            ds, args.out, variants=variants, body_length_um=args.body_length_um, every=args.every
        )
    else:
        out = write_path_csv(ds, args.out, variants=variants, body_length_um=args.body_length_um)
    print(f"wrote {out}")
    return 0
