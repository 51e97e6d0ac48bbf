"""``modworm report``: one self-contained HTML file of the validation and figures."""

from __future__ import annotations

import argparse
import sys

from modworm.cli._flags import FORMATTER

EXAMPLES = """examples:
  modworm report --out report.html                 # validates (quick) the base model and
                                                   # the raw public data, then writes it
  modworm report --full --work val --out report.html      # the full suites
  modworm report --validation val --validation val_raw --out report.html   # reuse folders
  modworm report --no-animations --out small.html"""


def add_parser(subparsers) -> None:
    """Add ``modworm report`` to the command line's subparsers."""
    p = subparsers.add_parser(
        "report",
        help="one self-contained HTML report: validation tables, figures, animations",
        description="Write one HTML file (opens with no network) with the validation "
        "table of the base model and of the raw public data (varshney2011 + wormatlas), "
        "every failing claim explained, the figures (rasters, PC trajectories, "
        "kymographs, trajectories, ablation velocity bars, the variation comparison) "
        "and short animations of the main scenarios, each captioned with the runs and "
        "exact specs that made it. Runs `modworm validate` where needed; every run is "
        "cached in --work.",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
    )
    p.add_argument("--out", default="report.html", metavar="FILE", help="the HTML file "
                   "(default report.html)")  # fmt: skip
    p.add_argument("--work", default="modworm-validation", metavar="DIR", help="validate "
                   "folders and cached runs: DIR/default, DIR/varshney2011+wormatlas "
                   "(default modworm-validation)")  # fmt: skip
    p.add_argument("--full", action="store_true", help="the full validation suites "
                   "(default: --quick)")  # fmt: skip
    p.add_argument("--validation", action="append", metavar="DIR", help="use this validate "
                   "folder instead (repeatable; the first gives the figures)")  # fmt: skip
    p.add_argument("--rerun", action="store_true", help="measure the claims again (cached "
                   "runs are still reused)")  # fmt: skip
    p.add_argument("--no-animations", action="store_true", help="leave the videos out")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # heavy: loaded when the command runs
    from modworm.report import build_report, validate_models
    from modworm.validate import load_report

    log = None if args.quiet else sys.stderr
    if args.validation:
        dirs = {}
        for d in args.validation:
            m = load_report(d)["meta"]
            dirs[f"{m['connectome']} + {m['muscle_map']} ({d})"] = d
    else:
        dirs = validate_models(args.work, quick=not args.full, rerun=args.rerun, log=log)
    build_report(dirs, args.out, animations=not args.no_animations, log=log)
    print(f"wrote {args.out}")
    return 0
