"""Batched ensembles: batched = one by one, ablation masks, seeds, chunking, bad input.

Tolerances (measured, see docs/experiments.md "Ensembles"): the nervous system, the
feedback and the muscle forces of a batched variant agree with its single run to
~1e-11 relative (vectorised products sum in another order). The body integrates those
forces: the undamped elastic buzz of the rod amplifies rounding-level differences
about tenfold per 0.1 s, so body states agree to 1e-9 over the first 0.4 s and to
~1e-6 after 1 s — the size of the difference between two compilations of the same
single run (XLA's CPU fusion emitters on or off: 6.7e-7 at 1 s, measured).
"""

from __future__ import annotations

import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.experiments import run, scenario
from modworm.surveys.ensemble import Ensemble
from modworm.surveys.ensemble_dataset import member
from modworm.surveys.variant_lists import ablation_variants, cross, noise_variants, seed_variants

NEURAL_RTOL = 1e-9
BODY_RTOL = 1e-9
BODY_EARLY_S = 0.4
BODY_RTOL_1S = 1e-5


def _base(duration_s=1.0):
    # feedback from 0.4 s with a 0.2 s delay, so a 1 s run exercises it
    return scenario("gentle-posterior").with_overrides(
        {
            "duration_s": duration_s,
            "model.feedback.delay_s": 0.2,
            "model.feedback.start_s": 0.4,
        }
    )


def _rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


@pytest.fixture(scope="module")
def mixed():
    """One batch of 4: the control, an AVA ablation, a weight-noise trial and a trial with
    noise on the neuron parameters and the stimulus amplitude, each beside its run one
    by one (``experiments.run``, i.e. ``simulate_model``)."""
    base = _base()
    variants = (
        ablation_variants(base, "AVAL,AVAR")
        + noise_variants(base, 1, 0.1, what="weights")
        + noise_variants(base, 1, 0.1, what="params,stimulus", seed=7)
    )
    ds = Ensemble(base, variants).run(outputs=("V", "s", "Vth", "V_E", "muscle_force", "body"))
    singles = [run(v.spec, write=False, transform=v.transform()) for v in variants]
    return variants, ds, singles


def test_batched_equals_one_by_one(mixed):
    variants, ds, singles = mixed
    assert ds.attrs["n_batches"] == 1 and ds.attrs["batch_size"] == len(variants)
    assert list(ds.status.values) == ["success"] * len(variants)
    t = ds.time.values
    early = t <= BODY_EARLY_S
    for i, single in enumerate(singles):
        np.testing.assert_array_equal(single.time.values, t)
        for k in ("V", "s", "Vth", "V_E", "muscle_force"):
            err = _rel(ds[k].values[i], single[k].values)
            assert err < NEURAL_RTOL, f"variant {i} ({variants[i].label}) {k}: {err:.2e}"
        b, s = ds.body_state.values[i], single.body_state.values
        err = _rel(b[early], s[early])
        assert err < BODY_RTOL, f"variant {i} body state to {BODY_EARLY_S} s: {err:.2e}"
        err = _rel(b, s)
        assert err < BODY_RTOL_1S, f"variant {i} body state to 1 s: {err:.2e}"
        v_batch = float(ds.mean_speed_bl_s.values[i])
        from modworm.surveys.measure import measure

        v_single = measure(single)["mean_speed_bl_s"]
        assert abs(v_batch - v_single) < 1e-6 * abs(v_single), (v_batch, v_single)


def test_ablation_mask_in_a_batch_equals_the_ablated_single_run(mixed):
    variants, ds, singles = mixed
    i = [v.label for v in variants].index("AVA")
    assert ds.ablated.values[i] == "AVAL,AVAR"
    # the ablated run differs from the control, and the batch reproduces that run
    assert _rel(singles[i].V.values, singles[0].V.values) > 1e-3
    assert _rel(ds.V.values[i], singles[i].V.values) < NEURAL_RTOL
    # the weights of the ablated variant are masked, the structure is the control's
    models = Ensemble(_base(), variants).models()
    import jax

    a, c = models[i].nervous_system, models[0].nervous_system
    assert jax.tree_util.tree_structure(a) == jax.tree_util.tree_structure(c)
    k = a.index("AVAL")
    assert not np.any(np.asarray(a.synapse.weights_nS)[k]) and np.any(
        np.asarray(c.synapse.weights_nS)[k]
    )


def test_member_is_a_single_run_dataset(mixed):
    variants, ds, singles = mixed
    one = member(ds, 1)
    assert one.attrs["variant_label"] == "AVA" and one.attrs["status"] == "success"
    for k in ("x", "y", "midline_x", "V", "muscle_force"):
        assert one[k].dims[0] == "time", k
    assert _rel(one.V.values, singles[1].V.values) < NEURAL_RTOL
    with pytest.raises(ModwormError, match=r"variant index must be an integer in \[0, 4\)"):
        member(ds, 4)


@pytest.fixture(scope="module")
def seeds():
    base = _base(0.5)
    return base, seed_variants(base, 3, seed=11)


@pytest.mark.slow  # long: moved to -m slow to keep the default suite short
def test_seed_ensemble_is_reproducible_and_chunking_does_not_change_it(seeds):
    base, variants = seeds
    assert [v.label for v in variants] == ["seed 11", "seed 12", "seed 13"]
    a = Ensemble(base, variants).run(outputs=("V", "body"))
    b = Ensemble(base, variants).run(outputs=("V", "body"))
    np.testing.assert_array_equal(a.V.values, b.V.values)
    np.testing.assert_array_equal(a.body_state.values, b.body_state.values)
    assert len({float(v) for v in a.V.values[:, 0, 0]}) == 3  # different initial states
    # batches of 2 (the second padded): the neural part is identical, the body within
    # the rounding amplification of the rod (module docstring)
    c = Ensemble(base, variants).run(outputs=("V", "body"), batch_size=2)
    assert c.attrs["n_batches"] == 2 and c.attrs["batch_size"] == 2
    np.testing.assert_array_equal(c.V.values, a.V.values)
    early = a.time.values <= BODY_EARLY_S
    err = _rel(c.body_state.values[:, early], a.body_state.values[:, early])
    assert err < BODY_RTOL, f"body state, batches of 2 vs one batch: {err:.2e}"


def test_cross_pairs_ablations_with_noisy_trials():
    base = _base()
    grid = cross(ablation_variants(base, "AVAL,AVAR"), noise_variants(base, 2, 0.1))
    assert [v.label for v in grid] == [
        "control / trial 0",
        "control / trial 1",
        "AVA / trial 0",
        "AVA / trial 1",
    ]
    assert grid[2].spec.model.ablate.neurons == ("AVAL", "AVAR")
    assert grid[3].noise.trial == 1 and len({v.id for v in grid}) == 4


# ------------------------------------------------------------------------------ bad input
def test_bad_input_names_the_problem_and_the_fix():
    base = _base()
    with pytest.raises(ModwormError, match=r"noise must be .*\[0, 1\).*got -0.1.*--noise 0.10"):
        noise_variants(base, 4, -0.1)
    with pytest.raises(ModwormError, match=r"N >= 1.*got 0.*n=64"):
        noise_variants(base, 0, 0.1)
    with pytest.raises(ModwormError, match=r"N >= 1.*seed_variants|N >= 1.*Ensemble"):
        Ensemble(base, [])
    with pytest.raises(ModwormError, match=r"one or more of weights, params, stimulus"):
        noise_variants(base, 2, 0.1, what="synapses")
    other = noise_variants(base.with_overrides({"duration_s": 2.0}), 1, 0.1)
    with pytest.raises(ModwormError, match=r"duration_s = 2.0.*share the time grid"):
        Ensemble(base, noise_variants(base, 1, 0.1) + other)


def test_static_differences_are_refused_before_compiling():
    base = _base()
    delays = [
        *seed_variants(base, 1),
        *seed_variants(base.with_overrides({"model.feedback.delay_s": 0.3}), 1),
    ]
    with pytest.raises(ModwormError, match=r"feedback timing of variant 1.*Run one ensemble per"):
        Ensemble(base, delays).run()
    calcium = seed_variants(base.with_overrides({"model.muscles": "calcium"}), 1)
    with pytest.raises(ModwormError, match=r"muscles of variant 1 differs in structure"):
        Ensemble(base, seed_variants(base, 1) + calcium).run()


def test_engine_shapes_and_sizes_are_checked():
    from modworm.engine.batch import simulate_batch
    from modworm.model import default_model

    m = default_model()
    with pytest.raises(ModwormError, match=r"at least one variant \(N >= 1\)"):
        simulate_batch([], duration_s=1.0)
    with pytest.raises(ModwormError, match=r"V0 must have shape \(2, 279\).*got \(2, 5\)"):
        simulate_batch([m, m], duration_s=1.0, V0=np.zeros((2, 5)), s0=np.zeros((2, 279)))
    with pytest.raises(ModwormError, match=r"body0 must have shape \(2, 52\).*or \(52,\)"):
        simulate_batch([m, m], duration_s=1.0, body0=np.zeros(50))
    with pytest.raises(ModwormError, match=r"stimuli must hold one stimulus per variant \(2\)"):
        simulate_batch([m, m], duration_s=1.0, stimuli=[None])
    with pytest.raises(ModwormError, match=r"seeds must hold one seed per variant \(2\); got 3"):
        simulate_batch([m, m], duration_s=1.0, seeds=[0, 1, 2])
    with pytest.raises(ModwormError, match=r"batch_size must be an integer >= 1; got 0"):
        simulate_batch([m, m], duration_s=1.0, batch_size=0)
    with pytest.raises(ModwormError, match=r"outputs must be a non-empty selection"):
        simulate_batch([m], duration_s=1.0, outputs=("forces",))


# ------------------------------------------------------------------------------ CLI
def test_cli_ensemble_writes_the_result_and_the_table(seeds, tmp_path, capsys):
    import pandas as pd

    from modworm.cli import main
    from modworm.engine import load_dataset

    out, csv = tmp_path / "seeds.nc", tmp_path / "seeds.csv"
    # the variants of the `seeds` fixture (same batch structure: compiled once)
    argv = ["ensemble", "gentle-posterior", "--n", "3", "--seed", "11", "--duration", "0.5",
            "--set", "model.feedback.delay_s=0.2", "--set", "model.feedback.start_s=0.4",
            "--out", str(out), "--csv", str(csv), "--quiet"]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    assert "3 variants × 0.5 s" in capsys.readouterr().out
    ds = load_dataset(out)
    assert list(ds.label.values) == ["seed 11", "seed 12", "seed 13"]
    assert ds.attrs["kind"] == "ensemble" and "x" in ds and "V" not in ds
    t = pd.read_csv(csv)
    assert list(t["label"]) == ["seed 11", "seed 12", "seed 13"]
    np.testing.assert_allclose(t["mean_speed_bl_s"], ds.mean_speed_bl_s.values)


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--noise", "0.1"], r"--noise needs --n N"),
        (["--n", "2", "--noise", "-0.1"], r"noise must be .*\[0, 1\).*--noise 0.10"),
        (["--n", "0"], r"N >= 1"),
        (["--n", "2", "--noise", "0.1", "--what", "axons"], r"weights, params, stimulus"),
        ([], r"say what varies: --n N"),
        (["--n", "2", "--batch-size", "0"], r"--batch-size must be a whole number >= 1"),
    ],
)
def test_cli_ensemble_bad_input(flags, message, tmp_path, capsys):
    import re

    from modworm.cli import main

    rc = main(["ensemble", "gentle-posterior", *flags, "--out", str(tmp_path / "x.nc")])
    assert rc == 2
    assert re.search(message, capsys.readouterr().err), message


def test_ensemble_without_flags_runs_the_specs_meta_ensemble(capsys):
    """`modworm ensemble pulse-forward` with no variation flag: the scenario's own
    [meta.ensemble] (Fig. 7B: 10 trials, ±10 % on the stimulus amplitude)."""
    import argparse

    from modworm.cli.ensemble import variants_from_args
    from modworm.experiments import scenario

    base = scenario("pulse-forward")
    args = argparse.Namespace(noise=None, n=None, ablate_each=None, vary=None, scales=None,
                              seed=None, what="weights")  # fmt: skip
    vs = variants_from_args(args, base)
    assert len(vs) == 10
    assert "10 trials, ±10% on stimulus" in capsys.readouterr().err
    amps = [v.spec.stimulus[0].amplitude_pA for v in vs]
    nominal = base.resolve().stimulus[0].amplitude_pA
    assert all(0.9 * nominal <= a <= 1.1 * nominal for a in amps) and len(set(amps)) == 10
    assert all(v.noise is None for v in vs)  # the stimulus noise lives in each trial's spec
