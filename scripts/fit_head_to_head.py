"""GA vs gradient on the eigenworm-matching task (docs/fitting.md, "Head to head").

Usage: python scripts/fit_head_to_head.py OUT_DIR [DURATION_S] [BUDGET_WORM_S] [LR] [TASK]
TASK: ``eigenworm`` (default: match the coefficients of a run with random α, seed 1),
``speed`` (maximise the forward speed) or ``wave`` (match the constructed reference: the
coefficients of an ideal travelling sine wave of 0.65 body lengths, as in Table 1).
Needs the N2 basis ../shared/reference/eigenworms_48x7.npy (or MODWORM_EIGENWORM_BASIS).
"""

import os
import sys
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from modworm import experiments as ex  # noqa: E402
from modworm.fitting import (  # noqa: E402
    ConnectionScales,
    FitProblem,
    GAConfig,
    GradientConfig,
    make_loss,
)
from modworm.fitting.compare import head_to_head, target_task  # noqa: E402

out = sys.argv[1]
duration = float(sys.argv[2]) if len(sys.argv) > 2 else 2.0
budget = float(sys.argv[3]) if len(sys.argv) > 3 else 100.0
lr = float(sys.argv[4]) if len(sys.argv) > 4 else 0.02
task = sys.argv[5] if len(sys.argv) > 5 else "eigenworm"
here = os.path.dirname(os.path.abspath(__file__))
basis = np.load(
    os.environ.get(
        "MODWORM_EIGENWORM_BASIS",
        os.path.join(here, "..", "..", "shared", "reference", "eigenworms_48x7.npy"),
    )
)
spec = ex.scenario("forward").with_overrides({"model.feedback.enabled": True})
t = time.perf_counter()
if task == "speed":
    model, stim, _ = spec.build()
    loss = make_loss("speed", dt_s=0.01, t0_s=0.5)
    problem = FitProblem(model, ConnectionScales.of(model), loss, duration_s=duration,
                         stimulus=stim)  # fmt: skip
    print(f"task: maximise forward speed, {problem.scales.size} factors", flush=True)
elif task == "wave":
    from modworm.analysis import travelling_wave_coefficients

    model, stim, _ = spec.build()
    target = travelling_wave_coefficients(basis, wavelength_bl=0.65)
    loss = make_loss("eigenworm", dt_s=0.01, t0_s=0.5, basis=basis, target=target)
    problem = FitProblem(model, ConnectionScales.of(model), loss, duration_s=duration,
                         stimulus=stim)  # fmt: skip
    print(f"task: travelling wave 0.65 BL, target {np.round(target, 4).tolist()}", flush=True)
else:
    problem, a_star, target = target_task(spec, basis, duration_s=duration, t0_s=0.5)
    print(f"task: {problem.scales.size} factors, target {np.round(target, 4).tolist()} "
          f"({time.perf_counter() - t:.0f} s)", flush=True)  # fmt: skip
head_to_head(
    problem,
    budget_worm_s=budget,
    out_dir=out,
    ga=GAConfig(generations=10_000, seed=0),
    gradient=GradientConfig(steps=10_000, learning_rate=lr),
    log=lambda s: print(s, flush=True),
)
