"""``modworm bench neural|loop|ensemble|parts|explore``: speed benchmarks."""

from __future__ import annotations

import argparse

from modworm._errors import ModwormError
from modworm.cli._flags import FORMATTER, positive_float

EXAMPLES = """examples:
  modworm bench neural
  modworm bench neural --durations 10,60 --json bench.json
  modworm bench loop --json loop.json
  modworm bench ensemble                            # N = 1, 8, 64, 256 × 10 s, ±10 % weights
  modworm bench ensemble --sizes 1,8 --duration 2 --what stimulus --json ens.json
  modworm bench ensemble --device gpu               # on a GPU (exits with a message if none)
  modworm bench parts                               # µs per worm-step of neural, muscles,
                                                    # body vs N = 1, 8, 64, 256 (≈ 2 min)
  taskset -c 1 modworm bench parts --sizes 1,64     # pinned to one core
  modworm bench explore                             # the live page in headless Chromium:
                                                    # fps, × real time, click latency (≈ 1 min)"""


def add_parser(subparsers) -> None:
    """Add ``modworm bench`` to the command line's subparsers."""
    b = subparsers.add_parser(
        "bench",
        help="speed benchmarks (ratios against SciPy in the same run)",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
    )
    b.add_argument("which", choices=["neural", "loop", "ensemble", "parts", "explore"])
    b.add_argument("--durations", metavar="S,S", help="simulated durations (s), comma-separated")
    b.add_argument("--no-scipy", action="store_true", help="skip the SciPy reference solve")
    b.add_argument("--json", metavar="FILE.json", help="write the numbers as JSON")
    e = b.add_argument_group("ensemble")
    e.add_argument("--sizes", metavar="N,N", help="ensemble sizes (default 1,8,64,256); "
                   "also for parts")  # fmt: skip
    e.add_argument("--device", choices=["cpu", "gpu"], default="cpu", help="where the "
                   "ensemble runs (gpu: JAX's first GPU; exits with a message when JAX "
                   "sees none)")  # fmt: skip
    e.add_argument("--workers", type=int, default=1, metavar="W", help="ensemble: also "
                   "time each N split over W processes (half the batch each for 2)")  # fmt: skip
    e.add_argument("--duration", type=positive_float, metavar="S", help="simulated time per "
                   "run in s (default 10)")  # fmt: skip
    e.add_argument("--noise", type=float, default=0.1, metavar="R", help="relative noise "
                   "(default 0.10 = ±10 %%)")  # fmt: skip
    e.add_argument("--what", default="weights", help="what the noise perturbs: weights "
                   "(default), params or stimulus")  # fmt: skip
    e.add_argument("--batch-size", type=int, metavar="B", help="variants per batch (default: "
                   "the memory budget's)")  # fmt: skip
    e.add_argument(
        "--shared-preconditioner",
        action="store_true",
        help="the base model's "
        "neural matrices for every variant (Ensemble.run(shared_preconditioner=True))",
    )
    x = b.add_argument_group("explore")
    x.add_argument("--source", default="gentle-posterior", help="explore: the scenario or "
                   "spec (.toml) played live (default gentle-posterior)")  # fmt: skip
    x.add_argument("--seconds", type=positive_float, default=10.0, metavar="S", help="explore: "
                   "wall seconds measured at each speed (default 10)")  # fmt: skip
    x.add_argument("--chunk-s", type=positive_float, metavar="S", help="explore: the live "
                   "chunk (default: modworm explore's, 0.05 s)")  # fmt: skip
    x.add_argument("--chromium", metavar="PATH", help="explore: the Chromium to drive "
                   "(default: the one on PATH)")  # fmt: skip
    b.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # heavy: loaded when the command runs
    from modworm.bench import bench_ensemble, bench_loop, bench_neural

    durations = [float(x) for x in args.durations.split(",")] if args.durations else None
    sizes = [int(x) for x in args.sizes.split(",")] if args.sizes else [1, 8, 64, 256]
    if any(n < 1 for n in sizes):
        raise ModwormError(f"--sizes must be whole numbers >= 1; got {args.sizes!r}.")
    if args.which == "ensemble":
        if args.workers < 1:
            raise ModwormError(f"--workers must be a whole number >= 1; got {args.workers}.")
        report = bench_ensemble(
            sizes, duration_s=args.duration or 10.0, noise=args.noise, what=args.what,
            batch_size=args.batch_size, shared_preconditioner=args.shared_preconditioner,
            device=args.device, workers=args.workers,
        )  # fmt: skip
    elif args.which == "explore":
        from modworm.explore.bench import bench_explore  # heavy: loaded when the command runs

        report = bench_explore(args.source, seconds=args.seconds, chromium=args.chromium,
                               chunk_s=args.chunk_s)  # fmt: skip
    elif args.which == "parts":
        from modworm.bench import bench_parts  # heavy: loaded when the command runs

        report = bench_parts(sizes, noise=args.noise, what=args.what)
    elif args.which == "neural":
        report = bench_neural(durations_s=durations or [10.0, 60.0], scipy=not args.no_scipy)
    else:
        report = bench_loop(durations_s=durations or [10.0], scipy=not args.no_scipy)
    print(report.text())
    if args.json:
        report.save_json(args.json)
        print(f"wrote {args.json}")
    return 0
