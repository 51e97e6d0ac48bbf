"""``modworm muscle-map export``: a neuron-to-muscle map as .npz."""

from __future__ import annotations

import argparse

from modworm._names import MUSCLE_MAPS
from modworm.cli._flags import FORMATTER, check_out

#: Names the CLI offers: the muscle-map registry, which imports nothing (``--help`` needs none).
MUSCLE_MAP_NAMES = MUSCLE_MAPS

EXAMPLES = """examples:
  modworm muscle-map export --out reference_map.npz      # the default map
  modworm muscle-map export cook2019 --out cook_map.npz"""


def add_parser(subparsers) -> None:
    """Add ``modworm muscle-map export`` to the command line's subparsers."""
    mm = subparsers.add_parser(
        "muscle-map",
        help="neuron-to-muscle maps",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
    )
    mmsub = mm.add_subparsers(dest="action", metavar="ACTION")
    mmsub.required = True
    mexp = mmsub.add_parser(
        "export",
        help="write a muscle map to .npz (neurons, muscles, map 96 × n, provenance)",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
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
    mexp.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from modworm.muscle import load_muscle_map  # heavy: loaded when the command runs

    out = check_out(args.out, (".npz",))
    m = load_muscle_map(args.name)
    m.to_npz(out)
    print(f"wrote {out}: {m!r}")
    return 0
