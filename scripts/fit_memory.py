"""Peak memory of a closed-loop gradient (docs/fitting.md, "Memory").

Usage: python scripts/fit_memory.py DURATION_S CHUNK_STEPS|none|forward
(``forward``: the loss alone, no gradient, for the baseline memory)
Run under ``/usr/bin/time -v``; prints the loss, the gradient's norm and the wall times.
"""

import sys
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from modworm import experiments as ex  # noqa: E402
from modworm.fitting.losses import make_loss  # noqa: E402
from modworm.fitting.problem import FitProblem  # noqa: E402
from modworm.variations.scales import ConnectionScales  # noqa: E402

dur = float(sys.argv[1])
chunk = sys.argv[2]
model, stim, _ = ex.scenario("forward").with_overrides({"model.feedback.enabled": True}).build()
sc = ConnectionScales.of(model)
loss = make_loss("speed", dt_s=0.01, t0_s=1.0)
pb = FitProblem(
    model, sc, loss, duration_s=dur, stimulus=stim,
    chunk_steps=int(chunk) if chunk.isdigit() else 10, checkpoint=chunk != "none",
)  # fmt: skip
if chunk == "forward":
    t = time.perf_counter()
    v = pb.value(sc.ones())
    t1 = time.perf_counter()
    v = pb.value(sc.ones())
    print(f"duration {dur} s forward only: loss {v:.6g} first call {t1 - t:.1f} s, "
          f"second {time.perf_counter() - t1:.1f} s")  # fmt: skip
    sys.exit(0)
t = time.perf_counter()
v, g = pb.value_and_grad(sc.ones())
t1 = time.perf_counter()
v, g = pb.value_and_grad(sc.ones())
t2 = time.perf_counter()
print(
    f"duration {dur} s chunk {chunk}: loss {v:.6g} |g| {np.linalg.norm(g):.4g} "
    f"first call {t1 - t:.1f} s, second {t2 - t1:.1f} s"
)
