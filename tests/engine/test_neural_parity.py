"""Parity of the nervous-system engine with the reference run and with a SciPy BDF oracle.

* ``run_neural_plm2000_5s.npz`` (the authors' implementation, tight BDF; docs/equations.md §2,
  reference/README.md): the engine's ΔV = V − Vth after the first second within 2 %
  (relative rms), Vth to 1e-6.
* Cases the reference never saw (another connectome, ablations, time-varying input into
  other neurons, the raw cect connectome, a custom polarity matrix) against
  :func:`~modworm.engine.scipy_reference.scipy_reference_neural` on the same system,
  within the same 2 % after the first second.
* The SciPy oracle itself reproduces the reference run (~1e-6), which is what entitles
  it to judge the other cases.

Neurons are always mapped by name, never by position (docs/equations.md §1).
"""

from __future__ import annotations

import numpy as np
import pytest

from modworm.engine._grid import random_initial_state, stimulus_grid, time_grid
from modworm.engine.scipy_reference import scipy_reference_neural
from modworm.engine.simulate import simulate_neural
from modworm.neural.system import NervousSystem
from modworm.stimulus import Constant, Periodic, SmoothStep

#: Relative rms of ΔV after the first second (reference/README.md: a correct
#: implementation agrees to 0.02 %; the authors' default tolerances are 0.6 % off).
DV_TOL = 0.02
PLM = Constant(("PLML", "PLMR"), 2000.0)


def rel_rms(a, b) -> float:
    """sqrt(mean((a − b)²)) / sqrt(mean(b²))."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def _reference_stimulus(run):
    names = [str(x) for x in np.atleast_1d(run["stimulus_neurons"])]
    amps = np.atleast_1d(run["stimulus_pA"]).astype(float)
    return Constant(tuple(names), amps)


def _reference_state(run, system):
    """V0, s0 of the reference, placed in ``system``'s neuron order by name."""
    idx = system.indices([str(x) for x in run["neurons"]])
    V0, s0 = np.full(system.n, np.nan), np.full(system.n, np.nan)
    V0[idx], s0[idx] = run["V0"], run["s0"]
    assert np.isfinite(V0).all() and np.isfinite(s0).all(), "reference lacks some neurons"
    return V0, s0


# ----------------------------------------------------------------------------- reference


@pytest.mark.regression
@pytest.mark.parametrize("which", ["authors-file", "default-model"])
def test_engine_matches_reference_run(which, base_system, default_system, plm_run):
    """PLML+PLMR 2000 pA, 5 s, adjusted Varshney: ΔV ≤ 2 % rel rms after 1 s, Vth 1e-6.

    Run on the authors' connectome file and on the default model's packaged
    ``varshney2011-adjusted``, which equals it.
    """
    system = base_system if which == "authors-file" else default_system
    run = plm_run
    V0, s0 = _reference_state(run, system)
    ds = simulate_neural(
        system, duration_s=5.0, dt_s=0.01, stimulus=_reference_stimulus(run), V0=V0, s0=s0
    )
    names = [str(x) for x in run["neurons"]]
    np.testing.assert_allclose(ds["time"].values, run["t"], rtol=0, atol=1e-12)
    sel = ds.sel(neuron=names)
    V, Vth, s = sel["V"].values, sel["Vth"].values, sel["s"].values
    assert V.shape == run["V"].shape == (500, 279)
    np.testing.assert_array_equal(V[0], run["V0"])
    np.testing.assert_array_equal(s[0], run["s0"])

    vth_err = float(np.max(np.abs(Vth - run["Vth"])) / np.max(np.abs(run["Vth"])))
    assert vth_err <= 1e-6, f"Vth differs from the reference by {vth_err:.2e} (relative max)"
    np.testing.assert_allclose(Vth, run["Vth"], rtol=1e-6, atol=1e-9)

    late = run["t"] >= 1.0 - 1e-9
    err = rel_rms((V - Vth)[late], (run["V"] - run["Vth"])[late])
    assert err <= DV_TOL, f"ΔV relative rms error after 1 s = {err:.3%} (limit {DV_TOL:.0%})"
    err_s = rel_rms(s[late], run["s"][late])
    assert err_s <= DV_TOL, f"s relative rms error after 1 s = {err_s:.3%}"


@pytest.mark.slow
@pytest.mark.regression
def test_engine_matches_reference_with_permuted_neuron_order(varshney, plm_run):
    """A system built in another neuron order gives the same traces, mapped by name."""
    rng = np.random.default_rng(7)
    order = [varshney.neurons[i] for i in rng.permutation(varshney.n)]
    system = NervousSystem.from_connectome(varshney.reorder(order))
    assert system.neurons == tuple(order)
    V0, s0 = _reference_state(plm_run, system)
    stim = _reference_stimulus(plm_run)
    ds = simulate_neural(system, duration_s=2.0, stimulus=stim, V0=V0, s0=s0)
    names = [str(x) for x in plm_run["neurons"]]
    sel = ds.sel(neuron=names)
    k = ds.sizes["time"]
    late = plm_run["t"][:k] >= 1.0 - 1e-9
    ref_dv = (plm_run["V"] - plm_run["Vth"])[:k][late]
    err = rel_rms((sel["V"] - sel["Vth"]).values[late], ref_dv)
    assert err <= DV_TOL, f"ΔV relative rms error (permuted order, 1–2 s) = {err:.3%}"
    np.testing.assert_allclose(sel["Vth"].values, plm_run["Vth"][:k], rtol=1e-6, atol=1e-9)


@pytest.mark.regression
def test_scipy_oracle_reproduces_reference_first_second(base_system, plm_run, single_thread_blas):
    """The oracle (same tolerances as the reference) agrees with it to ~1e-6 over 0–1 s."""
    run = plm_run
    V0, s0 = _reference_state(run, base_system)
    t = time_grid(1.0, 0.01)
    I = stimulus_grid(_reference_stimulus(run), base_system.neurons, t)
    ref = scipy_reference_neural(base_system, I, 0.01, V0, s0)
    idx = base_system.indices([str(x) for x in run["neurons"]])
    k = len(t)
    for name in ("V", "s", "Vth"):
        a, b = ref[name][:, idx], run[name][:k]
        err = float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
        assert err <= 1e-6, f"oracle {name} differs from the reference by {err:.2e} (rel. max)"
    err = rel_rms(ref["V"][:, idx] - ref["Vth"][:, idx], run["V"][:k] - run["Vth"][:k])
    assert err <= 1e-6, f"oracle ΔV relative rms error over 0–1 s = {err:.2e}"


@pytest.mark.slow
@pytest.mark.regression
def test_scipy_oracle_reproduces_reference_full_run(base_system, plm_run, single_thread_blas):
    run = plm_run
    V0, s0 = _reference_state(run, base_system)
    t = time_grid(5.0, 0.01)
    I = stimulus_grid(_reference_stimulus(run), base_system.neurons, t)
    ref = scipy_reference_neural(base_system, I, 0.01, V0, s0)
    idx = base_system.indices([str(x) for x in run["neurons"]])
    for name in ("V", "s", "Vth"):
        a, b = ref[name][:, idx], run[name]
        err = float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
        assert err <= 1e-6, f"oracle {name} differs from the reference by {err:.2e} (rel. max)"


# ----------------------------------------------------------------------------- unseen cases


def _random_polarity(n: int, seed: int = 3) -> np.ndarray:
    """Reversal potentials E[post, pre] drawn uniformly in [-48, 0] mV per connection."""
    return np.random.default_rng(seed).uniform(-48.0, 0.0, (n, n))


def _build(case: str, varshney, cook):
    """(system, stimulus) of one case."""
    if case == "cook2019_adjusted_plm":
        return NervousSystem.from_connectome(cook), PLM
    if case == "ablate_AVB_plm":
        return NervousSystem.from_connectome(varshney).ablate(["AVBL", "AVBR"]), PLM
    if case == "ablate_AVA_plm":
        return NervousSystem.from_connectome(varshney, ablate=["AVAL", "AVAR"]), PLM
    if case == "smoothstep_AVA_constant_ASH":
        stim = SmoothStep(("AVAL", "AVAR"), 0.0, 1500.0, 0.4, 0.05) + Constant(
            ("ASHL", "ASHR"), 800.0
        )
        return NervousSystem.from_connectome(varshney), stim
    if case == "periodic_ASH_smoothstep_AVA":
        stim = Periodic(("ASHL", "ASHR"), 800.0, 1.0, 1.0) + SmoothStep(
            ("AVAL", "AVAR"), 0.0, 1500.0, 1.2, 0.2
        )
        return NervousSystem.from_connectome(varshney), stim
    if case == "custom_polarity_plm":
        return NervousSystem.from_connectome(varshney, polarity=_random_polarity(varshney.n)), PLM
    raise AssertionError(case)


def _against_oracle(system, stimulus, duration_s, seed=11):
    """(error of ΔV after 1 s, rms of the oracle's ΔV there)."""
    t = time_grid(duration_s, 0.01)
    I = stimulus_grid(stimulus, system.neurons, t)
    V0, s0 = random_initial_state(system.n, seed)
    ds = simulate_neural(system, duration_s=duration_s, stimulus=stimulus, V0=V0, s0=s0)
    assert ds.attrs["status"] == "success"
    np.testing.assert_allclose(ds["V"].values[0], V0, rtol=0, atol=0)
    ref = scipy_reference_neural(system, I, 0.01, V0, s0)
    late = t >= 1.0 - 1e-9
    dv = (ds["V"] - ds["Vth"]).values[late]
    dv_ref = (ref["V"] - ref["Vth"])[late]
    np.testing.assert_allclose(ds["Vth"].values, ref["Vth"], rtol=1e-9, atol=1e-9)
    return rel_rms(dv, dv_ref), float(np.sqrt(np.mean(dv_ref**2)))


FAST_CASES = [
    "cook2019_adjusted_plm",
    "ablate_AVB_plm",
    "smoothstep_AVA_constant_ASH",
    "custom_polarity_plm",
]
SLOW_CASES = ["ablate_AVA_plm", "periodic_ASH_smoothstep_AVA"]


@pytest.mark.regression
@pytest.mark.parametrize(
    "case", FAST_CASES + [pytest.param(c, marks=pytest.mark.slow) for c in SLOW_CASES]
)
def test_engine_matches_scipy_oracle(case, varshney, cook, single_thread_blas):
    """2 s runs (≲ 10 s of SciPy): ΔV within 2 % relative rms over 1–2 s."""
    system, stimulus = _build(case, varshney, cook)
    err, scale = _against_oracle(system, stimulus, 2.0)
    assert scale > 1e-3, f"{case}: the oracle's ΔV is ~0 (rms {scale:.2e} mV): a void test"
    assert err <= DV_TOL, (
        f"{case}: ΔV relative rms error after 1 s = {err:.3%} (rms ΔV {scale:.3g} mV)"
    )


@pytest.mark.slow
@pytest.mark.regression
@pytest.mark.parametrize("case", FAST_CASES + SLOW_CASES)
def test_engine_matches_scipy_oracle_5s(case, varshney, cook, single_thread_blas):
    system, stimulus = _build(case, varshney, cook)
    err, scale = _against_oracle(system, stimulus, 5.0)
    assert err <= DV_TOL, (
        f"{case}: ΔV relative rms error over 1–5 s = {err:.3%} (rms ΔV {scale:.3g} mV)"
    )


@pytest.fixture(scope="module")
def varshney_cect():
    """Varshney 2011 as published, read from cect's data (no author adjustments)."""
    from modworm._errors import ModwormError
    from modworm.data import load_connectome

    try:
        return load_connectome("varshney2011")
    except (ModwormError, ImportError) as e:  # cect data not installed
        pytest.skip(f"cect's Varshney data unavailable: {e}")


def test_engine_matches_scipy_oracle_raw_varshney_from_cect(varshney_cect, single_thread_blas):
    """Raw cect connectome (own neuron order, self-gap junctions kept): ΔV within 2 %."""
    system = NervousSystem.from_connectome(varshney_cect)
    assert np.trace(varshney_cect.gap) > 0  # the case exercises self-junctions
    err, scale = _against_oracle(system, PLM, 2.0)
    assert scale > 1e-3
    assert err <= DV_TOL, f"raw varshney2011: ΔV relative rms error after 1 s = {err:.3%}"
