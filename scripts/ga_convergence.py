"""Plot a GA fit's convergence from its store: best and median loss per generation
against simulated worm-seconds.

    python scripts/ga_convergence.py STORE OUT.png
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    recs = [np.load(p) for p in sorted(Path(argv[0]).glob("generation_*.npz"))]
    if not recs:
        print(f"no generation_*.npz in {argv[0]}", file=sys.stderr)
        return 1
    ws = np.array([float(r["worm_seconds"]) for r in recs])
    best = np.array([float(r["best_loss"]) for r in recs])
    med = np.array([float(np.median(r["losses"][np.isfinite(r["losses"])])) for r in recs])
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(ws, 100 * best, label="best so far")
    ax.plot(ws, 100 * med, lw=0.8, alpha=0.7, label="population median")
    ax.axhline(100 * float(recs[0]["losses"][0]), color="k", ls="--", lw=0.8,
               label="α = 1 (unfitted)")  # fmt: skip
    ax.set_xlabel("simulated worm-seconds")
    ax.set_ylabel("eigenworm error (%)")
    ax.set_title(f"GA, {len(recs)} generations", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(argv[1], dpi=120)
    print(f"generations {len(recs)}, worm-s {ws[-1]:g}, α=1 {recs[0]['losses'][0]:.5f}, "
          f"best {best[-1]:.5f}, wall {float(recs[-1]['wall_s']):.0f} s (cumulative)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
