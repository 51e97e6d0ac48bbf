"""The same spec and seed give the same bits whatever the number of cores.

A multi-threaded BLAS splits its reductions by the cores a process may use, so rounding
(and, amplified by the closed loop, the trajectory) used to depend on the machine: a
1 s riv-turns run pinned to one core and free on two differed from the first grid
step on (V by ~1e-13 mV, growing to body units within seconds). The engine runs BLAS on
one thread (``modworm._jax.single_threaded_blas``), the command line also sets
``OPENBLAS_NUM_THREADS=1``. Each run here is a fresh process whose CPU affinity is set
before NumPy, SciPy or JAX load; the comparison is exact because the claim is
bit-identity.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

CHILD = textwrap.dedent(
    """
    import os, sys
    cpus = [int(c) for c in sys.argv[1].split(",")]
    os.sched_setaffinity(0, cpus)
    import numpy as np
    from modworm.experiments import run, scenario

    spec = scenario("riv-turns").with_overrides({"duration_s": 1.0})
    ds = run(spec, write=False)
    np.savez(sys.argv[2], V=ds.V.values, body=ds.body_state.values)
    """
)


def _run(cpus: list[int], out) -> dict[str, np.ndarray]:
    env = {k: v for k, v in os.environ.items()}
    for var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
        env.pop(var, None)  # the engine itself must give the same bits, not the environment
    r = subprocess.run(
        [sys.executable, "-c", CHILD, ",".join(map(str, cpus)), str(out)],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="needs os.sched_setaffinity")
def test_one_core_and_all_cores_give_the_same_bits(tmp_path):
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        pytest.skip(f"this process may use {len(cores)} core; the test needs 2")
    one = _run(cores[:1], tmp_path / "one.npz")
    many = _run(cores, tmp_path / "many.npz")
    for k in one:
        np.testing.assert_array_equal(one[k], many[k], err_msg=f"{k}: 1 vs {len(cores)} cores")
