"""``modworm validate``: the paper's claims measured on a model, as a table."""

from __future__ import annotations

import argparse
import sys

from modworm._errors import ModwormError
from modworm.cli._flags import FORMATTER

EXAMPLES = """examples:
  modworm validate --quick                               # the base model, a few minutes
  modworm validate --out val_full                        # the full suite (about 10 min)
  modworm validate --quick --connectome varshney2011 --muscle-map wormatlas --out val_raw
  modworm validate --quick --claim touch.gentle-posterior --claim avoidance.reversal
  modworm validate --list                                # every claim, no run"""


def add_parser(subparsers) -> None:
    """Add ``modworm validate`` to the command line's subparsers."""
    p = subparsers.add_parser(
        "validate",
        help="measure the paper's claims on a model: claim, paper, measured, tolerance, verdict",
        description="Run the paper's claims (touch responses, ablations, avoidance, RIV "
        "turns, fluids, feedback, neural SVD and periods, wave forces, Table 1) on the "
        "chosen model and print a table; writes DIR/validation.csv and "
        "DIR/validation.json and caches every run in DIR (modworm report reuses them). "
        "Exits 1 when a required claim fails; a claim the base model is known not to "
        "reproduce is a 'finding' (docs/validation.md).",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
    )
    p.add_argument("--quick", action="store_true", help="the reduced suite: 8 s touch runs, "
                   "fewer random pairs, noise trials and delays (a few minutes)")  # fmt: skip
    p.add_argument("--connectome", metavar="NAME|FILE", help="connectome (default the base "
                   "model's varshney2011-adjusted; the raw public data: varshney2011)")  # fmt: skip
    p.add_argument("--muscle-map", metavar="NAME|FILE", help="muscle map (default reference; "
                   "the raw public data: wormatlas or cook2019)")  # fmt: skip
    p.add_argument("--out", metavar="DIR", help="output and cache folder (default "
                   "modworm-validation/default, or modworm-validation/CONNECTOME+MAP for "
                   "another model: where modworm report looks)")  # fmt: skip
    p.add_argument("--claim", action="append", metavar="ID", help="only this claim "
                   "(repeatable; --list shows the ids)")  # fmt: skip
    p.add_argument("--basis", metavar="FILE[:VAR]", help="48 x K eigenworm basis for the "
                   "wave-force claims (Fig. 2)")  # fmt: skip
    p.add_argument("--reference-coefficients", metavar="FWD[,BWD]", help="in-vivo eigenworm "
                   "coefficients of forward and backward crawling (one file: both); with "
                   "--basis the wave-force claims run, else they are not available")  # fmt: skip
    p.add_argument("--list", action="store_true", help="list the claims and exit")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # heavy: loaded when the command runs
    from modworm.validate import Context, default_dir, registry, run_suite, select

    if args.list:
        for c in registry():
            flags = ("required" if c.required else "") + ("" if c.quick else " full-only")
            print(f"{c.id:42s} {c.paper:34s} {c.tolerance:30s} {flags.strip()}")
        return 0
    claims = select(args.quick, args.claim)
    basis, fwd, bwd = _eigenworm_inputs(args.basis, args.reference_coefficients)
    out = args.out or str(default_dir(args.connectome, args.muscle_map))
    ctx = Context(
        out,
        quick=args.quick,
        connectome=args.connectome,
        muscle_map=args.muscle_map,
        log=None if args.quiet else sys.stderr,
        basis=basis,
        reference_forward=fwd,
        reference_backward=bwd,
    )
    report = run_suite(ctx, claims)
    print(report.table())
    print(f"wrote {out}/validation.csv and validation.json ({report.meta['wall_s']} s)")
    if report.exit_code:
        ids = ", ".join(r.claim.id for r in report.failed_required)
        print(f"required claims failed: {ids}", file=sys.stderr)
    return report.exit_code


def _eigenworm_inputs(basis_arg: str | None, refs_arg: str | None):
    """The basis and forward/backward reference coefficients (None when not given)."""
    # heavy: loaded when the command runs
    from modworm.analysis import load_coefficients, load_eigenworm_basis

    if not refs_arg:
        if basis_arg:
            raise ModwormError("--basis is used with --reference-coefficients FWD[,BWD].")
        return None, None, None
    if not basis_arg:
        raise ModwormError("--reference-coefficients needs --basis (the eigenworm modes).")
    parts = [p for p in refs_arg.split(",") if p.strip()]
    if len(parts) > 2:
        raise ModwormError(
            f"--reference-coefficients takes FWD or FWD,BWD (one or two files); got {refs_arg!r}."
        )

    def split(arg):  # FILE or FILE:VARIABLE (a .mat/.npz variable)
        path, _, var = arg.partition(":")
        return path, (var or None)

    bpath, bvar = split(basis_arg)
    basis = load_eigenworm_basis(bpath, variable=bvar)
    fwd = load_coefficients(split(parts[0])[0], variable=split(parts[0])[1])
    bwd = load_coefficients(split(parts[-1])[0], variable=split(parts[-1])[1])
    return basis, fwd, bwd
