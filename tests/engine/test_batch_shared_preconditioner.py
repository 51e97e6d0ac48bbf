"""Batched runs with a shared preconditioner (``shared_preconditioner=True``).

The variants' voltages are solved with the first model's dense matrices plus a sparse
per-variant correction. The solve converges to the same tolerance, so for ±10 % weight
noise the result agrees with the exact batched run to about what the solve tolerance
itself changes (measured over 1 s: 3–4e-7 relative in V; exact runs at rtol 1e-4 and
1e-6 differ by 1.3e-6), not to rounding. A batch with a variant too far from the first
model for a fast fixed point (an AVA ablation: contraction 0.93) runs exact.
"""

from __future__ import annotations

import numpy as np
import pytest

from modworm.experiments import scenario
from modworm.surveys.ensemble import Ensemble
from modworm.surveys.variant_lists import ablation_variants, noise_variants

OUT = ("V", "s", "muscle_force")


def _rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


def _base():
    return scenario("gentle-posterior").with_overrides(
        {"duration_s": 1.0, "model.feedback.delay_s": 0.2, "model.feedback.start_s": 0.4}
    )


@pytest.fixture(scope="module")
def noisy():
    variants = noise_variants(_base(), 3, 0.1)
    exact = Ensemble(_base(), variants).run(outputs=OUT)
    shared = Ensemble(_base(), variants).run(outputs=OUT, shared_preconditioner=True)
    return exact, shared


def test_shared_preconditioner_agrees_to_the_solve_tolerance(noisy):
    exact, shared = noisy
    assert list(shared.status.values) == ["success"] * 3
    for i in range(3):
        assert _rel(shared.V.values[i], exact.V.values[i]) < 1e-5
        assert _rel(shared.s.values[i], exact.s.values[i]) < 1e-4
    assert _rel(shared.V.values, exact.V.values) > 0.0  # shared: not the same arithmetic


def test_shared_preconditioner_holds_the_dense_matrices_once(noisy):
    exact, shared = noisy
    assert (
        shared.attrs["memory_device_bytes_per_batch"]
        < 0.85 * exact.attrs["memory_device_bytes_per_batch"]  # measured 8.5 vs 11.0 MB
    )


def test_a_batch_too_far_from_the_reference_runs_exact():
    variants = ablation_variants(_base(), "AVAL,AVAR")
    exact = Ensemble(_base(), variants).run(outputs=("V",))
    shared = Ensemble(_base(), variants).run(outputs=("V",), shared_preconditioner=True)
    np.testing.assert_array_equal(shared.V.values, exact.V.values)
