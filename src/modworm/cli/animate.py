"""``modworm animate``: a video of the crawling worm."""

from __future__ import annotations

import argparse

from modworm.cli._flags import FORMATTER, check_out, positive_float, progress

EXAMPLES = """examples:
  modworm animate forward.nc --out forward.mp4
  modworm animate forward.nc --out forward.gif --fps 15"""


def add_parser(subparsers) -> None:
    """Add ``modworm animate`` to the command line's subparsers."""
    an = subparsers.add_parser(
        "animate",
        help="video of the crawling worm",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
    )
    an.add_argument("file", metavar="FILE.nc")
    an.add_argument("--out", required=True, metavar="FILE.mp4", help=".mp4 (H.264) or .gif")
    an.add_argument("--fps", type=positive_float, default=25.0, help="frames per second")
    an.add_argument(
        "--speed", type=positive_float, default=1.0, help="playback speed (2 = twice real time)"
    )
    an.add_argument("--quiet", action="store_true")
    an.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # heavy: loaded when the command runs
    from modworm.engine import load_dataset
    from modworm.plot import animate

    out = check_out(args.out, (".mp4", ".gif"))
    ds = load_dataset(args.file)
    written = animate(
        ds,
        out,
        fps=args.fps,
        speed=args.speed,
        progress=progress(args, "frames", unit="frames") if not args.quiet else None,
    )
    print(f"wrote {written}")
    return 0
