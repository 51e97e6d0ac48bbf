"""Record the behaviour goldens of issue 16 ("Behaviour unchanged") into tests/golden/.

    python scripts/record_goldens.py                 # all goldens and their envelopes
    python scripts/record_goldens.py --out DIR       # elsewhere (default tests/golden)

It runs against whatever ``modworm`` is importable (``PYTHONPATH=/path/to/src`` picks a
frozen tree) and uses only names exported by the packages' ``__init__`` files, so the
same computations run on the restructured code: ``tests/test_goldens.py`` imports
:func:`compute` from this file and compares. What each golden holds, the envelope and
how to re-record: ``docs/goldens.md``.

Written: ``goldens.json`` (hashes, scalars, texts, envelopes, calibration, provenance)
and ``goldens.npz`` (the stored arrays: the first second of every time series, every
second grid step, 40 neurons, every 8th midline point; the final state of the neural
run; the GA population).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "tests" / "golden"

#: Length (s) of the stored prefix of every time series: the closed loop is chaotic,
#: so it is compared over its first second only (issue 16).
PREFIX_S = 1.0
#: Stored grid steps: every STRIDE-th (0.02 s at dt = 0.01 s).
STRIDE = 2
#: Every MIDLINE_STRIDE-th midline point is stored (24 of 192).
MIDLINE_STRIDE = 8
#: Time-prefix windows (s) of the envelope; the test checks those <= PREFIX_S, the longer
#: ones show how fast the difference grows.
WINDOWS_S = (0.25, 0.5, 1.0, 2.0, 3.0)
#: Scalar windows (t0, t1) of the closed-loop runs: [0.5, 1] is a 1 s run's metric window
#: (the survey row, the GA loss), [1, 2] a 2 s run's (the ensemble), [1.5, 3] a 3 s run's.
SCALAR_WINDOWS = ((0.5, 1.0), (1.0, 2.0), (1.5, 3.0))
#: The neurons whose traces are stored (40, motor neurons of every class among them).
NEURONS = (
    # sensory
    "PLML", "PLMR", "ALML", "ALMR", "AVM", "AWAL",
    # command and head interneurons
    "AVAL", "AVAR", "AVBL", "AVBR", "AVDL", "AVDR", "AVEL", "AVER", "PVCL", "PVCR",
    "RIML", "RIMR", "SMDVL", "SMDVR",
    # motor neurons
    "DA01", "DA05", "DA09", "DB01", "DB04", "DB07", "VA01", "VA06", "VA12", "VB01",
    "VB06", "VB11", "DD01", "DD03", "DD06", "VD01", "VD07", "VD13", "AS01", "AS11",
)  # fmt: skip
#: The two validation claims (both measured on one 15 s run of the nervous system).
CLAIMS = ("neural.svd-pc1.forward", "neural.period.forward")
#: Time (s) of the operating state that the second envelope run restarts from.
OPERATING_S = 1.0

GOLDENS = (
    "a_neural_plm",
    "b_gentle_posterior",
    "c_water",
    "d_ava_ablated",
    "e_ensemble",
    "f_survey_row",
    "g_ga_generation",
    "h_validate",
)
#: Goldens with an envelope of their own (the others borrow one, see ENVELOPE_OF).
OWN_ENVELOPE = ("a_neural_plm", "b_gentle_posterior", "c_water", "d_ava_ablated", "h_validate")


# ============================================================================ runs
def _ex():
    from modworm import experiments as ex

    return ex


def _sv():
    """Surveys and ensembles: :mod:`modworm.surveys` (in ``modworm.experiments`` in the
    trees from before the restructuring of issue 16)."""
    try:
        from modworm import surveys as sv
    except ImportError:
        from modworm import experiments as sv
    return sv


def _plm_stimulus() -> dict[str, float]:
    return {"PLML": 2000.0, "PLMR": 2000.0}


def _neural_spec():
    return _ex().RunSpec.from_dict(
        {
            "kind": "neural",
            "duration_s": 5.0,
            "seeds": [0],
            "stimulus": [
                {"protocol": "constant", "neurons": ["PLML", "PLMR"], "amplitude_pA": 2000.0}
            ],
        }
    )


def _nervous_system():
    """The default model's nervous system (what ``default_model()`` composes)."""
    from modworm.data import DEFAULT_CONNECTOME, load_connectome
    from modworm.neural import NervousSystem

    return NervousSystem.from_connectome(load_connectome(DEFAULT_CONNECTOME))


def neural_plm(V0=None, s0=None):
    """(a) The nervous system alone, 5 s, PLML/PLMR 2000 pA, seed 0, by simulate_neural."""
    from modworm.engine import simulate_neural

    return simulate_neural(
        _nervous_system(), duration_s=5.0, stimulus=_plm_stimulus(), seed=0, V0=V0, s0=s0
    )


def loop_spec(name: str):
    """The 3 s gentle-posterior closed loops: (b) agar, (c) water, (d) AVA ablated."""
    spec = _ex().scenario("gentle-posterior").with_overrides({"duration_s": 3.0, "seeds": [0]})
    if name == "c_water":
        spec = spec.with_overrides({"model.environment.fluid": "water"})
    elif name == "d_ava_ablated":
        spec = spec.with_overrides({"model.ablate.neurons": ["AVAL", "AVAR"]})
    return spec


def run_loop(name: str, initial: dict | None = None, workdir: Path | None = None):
    """A closed loop of :func:`loop_spec`, optionally from ``initial`` (V0, s0, body0,
    given to the spec as ``initial.neural`` and ``initial.body`` files)."""
    spec = loop_spec(name)
    if initial is not None:
        spec = spec.with_overrides(_initial_files(initial, workdir))
    return _ex().run(spec, write=False)


def _initial_files(initial: dict, workdir: Path) -> dict[str, str]:
    tag = hashlib.sha256(
        b"".join(np.ascontiguousarray(initial[k]).tobytes() for k in sorted(initial))
    ).hexdigest()[:16]
    over = {}
    neural = workdir / f"neural_{tag}.npz"
    np.savez(neural, neurons=np.asarray(initial["neurons"]), V0=initial["V0"], s0=initial["s0"])
    over["initial.neural"] = str(neural)
    if "body0" in initial:
        body = workdir / f"body_{tag}.npz"
        np.savez(body, body0=initial["body0"])
        over["initial.body"] = str(body)
    return over


def ensemble():
    """(e) 4 seeds (0-3) of gentle-posterior, 2 s, one vectorised ensemble."""
    sv = _sv()
    base = _ex().scenario("gentle-posterior").with_overrides({"duration_s": 2.0, "seeds": [0]})
    return sv.Ensemble(base, sv.seed_variants(base, 4)).run()


def survey_rows(workdir: Path):
    """(f) A 1 s ablation survey of gentle-posterior with one variant (AVAL+AVAR): its
    control row and the ablation row, with their traces."""
    sv = _sv()
    base = _ex().scenario("gentle-posterior").with_overrides({"duration_s": 1.0, "seeds": [0]})
    survey = sv.ablation_survey(base, targets=[["AVAL", "AVAR"]])
    store = workdir / "survey_store"
    sv.run_survey(survey, store, traces=True)
    st = sv.ResultStore(store)
    rows = st.rows()
    out = []
    for v in survey.variants:
        row = rows[v.id]
        out.append((v, row, st.load_trace(v.id)))
    return out


def ga_generation():
    """(g) Generation 0 of the GA (population 2, the smallest accepted): the base model
    and one random member, speed loss of 1 s gentle-posterior runs from 0.5 s."""
    from modworm.fitting import FitProblem, GAConfig, run_ga

    spec = _ex().scenario("gentle-posterior").with_overrides({"duration_s": 1.0, "seeds": [0]})
    problem = FitProblem.from_spec(spec, "speed", duration_s=1.0, dt_s=0.01, t0_s=0.5)
    cfg = GAConfig(population=2, generations=0, seed=0)
    return run_ga(problem.evaluate_population, problem.scales.size, cfg)


def _validate_context(out_dir: Path, initial_file: str | None = None):
    from modworm.validate import Context

    if initial_file is None:
        return Context(out_dir, quick=True, log=None)

    class _FromState(Context):  # the same claims, their runs started from a given state
        def model_overrides(self, kind: str = "closed-loop"):
            return {**super().model_overrides(kind), "initial.neural": initial_file}

    return _FromState(out_dir, quick=True, log=None)


def validate_claims(out_dir: Path, initial_file: str | None = None):
    """(h) ``modworm validate --quick --claim neural.svd-pc1.forward --claim
    neural.period.forward`` (both measure one 15 s run of the nervous system)."""
    from modworm.validate import run_suite, select

    ctx = _validate_context(out_dir, initial_file)
    return run_suite(ctx, select(True, list(CLAIMS)), write=False), ctx


# ============================================================================ records
def array_hash(a) -> dict:
    """sha256 of the exact bytes: floats as float64, integers as int64, C order; text as
    the UTF-8 of its items joined by NUL."""
    a = np.asarray(a)
    if a.dtype.kind in "fc":
        data = np.ascontiguousarray(a, dtype=np.float64).tobytes()
    elif a.dtype.kind in "iub":
        data = np.ascontiguousarray(a, dtype=np.int64).tobytes()
    else:
        data = "\x00".join(str(x) for x in a.ravel()).encode("utf-8")
    return {
        "sha256": hashlib.sha256(data).hexdigest(),
        "dtype": str(a.dtype),
        "shape": list(a.shape),
    }


def dataset_hashes(ds, prefix: str = "") -> dict:
    """A hash of every data variable and coordinate of a Dataset."""
    out = {}
    for name in ds.data_vars:
        out[f"{prefix}{name}"] = array_hash(ds[name].values)
    for name in ds.coords:
        out[f"{prefix}coord:{name}"] = array_hash(ds[name].values)
    return out


def series_of(ds, prefix: str = "") -> dict[str, np.ndarray]:
    """The stored prefix of every time series of ``ds``: t <= PREFIX_S, every STRIDE-th
    step, time first; NEURONS only, every MIDLINE_STRIDE-th midline point."""
    t = np.asarray(ds["time"].values, dtype=float)
    rows = np.flatnonzero(t <= PREFIX_S + 1e-9)[::STRIDE]
    out = {f"{prefix}time": t[rows]}
    names = [str(n) for n in ds["neuron"].values] if "neuron" in ds.coords else []
    cols = [names.index(n) for n in NEURONS] if names else []
    for name, da in ds.data_vars.items():
        if "time" not in da.dims or da.dtype.kind not in "fc":
            continue
        sel: dict = {"time": rows}
        if "neuron" in da.dims:
            sel["neuron"] = cols
        if "midline_point" in da.dims:
            sel["midline_point"] = slice(None, None, MIDLINE_STRIDE)
        part = da.isel(sel)
        dims = ["time"] + [d for d in part.dims if d != "time"]
        out[f"{prefix}{name}"] = np.ascontiguousarray(part.transpose(*dims).values)
    return out


def loop_scalars(ds, prefix: str = "") -> tuple[dict, dict]:
    """Speeds, displacements and the GA's speed loss of a closed loop over
    SCALAR_WINDOWS that fit in it; the locomotion direction over each (texts)."""
    from modworm.analysis import locomotion_direction, mean_signed_speed, net_displacement
    from modworm.fitting import make_loss

    t = np.asarray(ds["time"].values, dtype=float)
    dt = float(t[1] - t[0])
    scalars, texts = {}, {}
    for t0, t1 in SCALAR_WINDOWS:
        if t1 > t[-1] + dt + 1e-9:  # a 3 s run ends at 2.99 s: [1.5, 3] is its last half
            continue
        w = f"[{t0:g}-{t1:g}]"
        scalars[f"{prefix}mean_speed_bl_s{w}"] = float(mean_signed_speed(ds, t0_s=t0, t1_s=t1))
        scalars[f"{prefix}net_displacement_bl{w}"] = float(net_displacement(ds, t0_s=t0, t1_s=t1))
        body = np.asarray(ds["body_state"].values)[: int(round(t1 / dt)) + 1]
        scalars[f"{prefix}speed_loss{w}"] = float(make_loss("speed", dt_s=dt, t0_s=t0).numpy(body))
        texts[f"{prefix}direction{w}"] = str(locomotion_direction(ds, t0_s=t0, t1_s=t1))
    return scalars, texts


def _record(description: str, api: str) -> dict:
    return {"description": description, "api": api, "hashes": {}, "scalars": {}, "texts": {},
            "series": {}, "envelope": {}}  # fmt: skip


def _row_numbers(row: dict, prefix: str, skip: tuple[str, ...]) -> tuple[dict, dict]:
    scalars, texts = {}, {}
    for k, v in row.items():
        if k in skip:
            continue
        if isinstance(v, bool) or isinstance(v, str) or v is None:
            texts[prefix + k] = str(v)
        elif isinstance(v, int | float | np.integer | np.floating):
            scalars[prefix + k] = float(v)
    return scalars, texts


#: Row columns of a survey that describe the machine or the moment, not the result
#: (the variant id and spec text are compared as information: they hash the spec's text,
#: which a renamed spec key changes).
SURVEY_INFO = ("variant_id", "spec_toml")
ENSEMBLE_INFO = SURVEY_INFO + ("spec",)
SURVEY_SKIP = ("wall_s", "started_at", "host", "backend", "modworm_version", *SURVEY_INFO)


def compute(name: str, workdir: Path) -> dict:
    """Golden ``name`` computed by the importable modworm: hashes, stored series (arrays),
    scalars, texts and which envelope the test compares them with."""
    workdir.mkdir(parents=True, exist_ok=True)
    if name == "a_neural_plm":
        ds = neural_plm()
        rec = _record(
            "nervous system alone (default connectome), 5 s, PLML/PLMR 2000 pA constant, seed 0",
            "modworm.engine.simulate_neural(NervousSystem.from_connectome(load_connectome("
            "DEFAULT_CONNECTOME)), duration_s=5, stimulus={PLML: 2000, PLMR: 2000}, seed=0)",
        )
        rec["hashes"] = dataset_hashes(ds)
        rec["series"] = series_of(ds)
        for v in ("V", "s", "Vth"):  # the whole run: the nervous system alone is not chaotic
            rec["series"][f"{v}_final"] = np.asarray(ds[v].values[-1:], dtype=float)
        # the same run through the spec path (experiments.run, kind neural): the test
        # compares it with the same golden
        via_run = _ex().run(_neural_spec(), write=False)
        rec["hashes_via_run"] = dataset_hashes(via_run)
        rec["series_via_run"] = series_of(via_run)
        for v in ("V", "s", "Vth"):
            rec["series_via_run"][f"{v}_final"] = np.asarray(via_run[v].values[-1:], dtype=float)
        rec["_ds"] = ds
        return rec
    if name in ("b_gentle_posterior", "c_water", "d_ava_ablated"):
        ds = run_loop(name)
        what = {
            "b_gentle_posterior": "agar",
            "c_water": "water (model.environment.fluid)",
            "d_ava_ablated": "agar, AVAL and AVAR ablated (model.ablate.neurons)",
        }[name]
        rec = _record(
            f"closed loop, gentle-posterior scenario, 3 s, seed 0, {what}",
            "modworm.experiments.run(scenario('gentle-posterior').with_overrides(...), "
            "write=False)",
        )
        rec["hashes"] = dataset_hashes(ds)
        rec["series"] = series_of(ds)
        rec["scalars"], rec["texts"] = loop_scalars(ds)
        rec["_ds"] = ds
        return rec
    if name == "e_ensemble":
        ds = ensemble()
        rec = _record(
            "4-variant ensemble: gentle-posterior, 2 s, seeds 0-3 (default outputs: muscle "
            "forces and body), per-variant metrics over 1-2 s",
            "modworm.experiments.Ensemble(base, seed_variants(base, 4)).run()",
        )
        rec["hashes"] = dataset_hashes(ds)
        rec["series"] = series_of(ds)
        for k in [*ds.data_vars, *ds.coords]:
            da = ds[k]
            if da.dims != ("variant",) or k == "variant":
                continue
            for i, v in enumerate(da.values.tolist()):
                if da.dtype.kind in "fciub":
                    rec["scalars"][f"{k}[{i}]"] = float(v)
                elif k in ENSEMBLE_INFO:
                    rec.setdefault("info", {})[f"{k}[{i}]"] = str(v)
                else:
                    rec["texts"][f"{k}[{i}]"] = str(v)
        return rec
    if name == "f_survey_row":
        rec = _record(
            "1 s ablation survey of gentle-posterior with one variant (AVAL+AVAR): the control "
            "row and the ablation row (metrics over 0.5-1 s) and their traces",
            "modworm.experiments.run_survey(ablation_survey(base, targets=[['AVAL','AVAR']]), "
            "store, traces=True); ResultStore(store).rows(), .load_trace(id)",
        )
        for k, (_v, row, trace) in enumerate(survey_rows(workdir)):
            p = f"row{k}."
            s, t = _row_numbers(row, p, SURVEY_SKIP)
            rec["scalars"].update(s)
            rec["texts"].update(t)
            rec.setdefault("info", {}).update({p + c: str(row.get(c, "")) for c in SURVEY_INFO})
            rec["hashes"].update(dataset_hashes(trace, prefix=p))
            rec["series"].update(series_of(trace, prefix=p))
        return rec
    if name == "g_ga_generation":
        res = ga_generation()
        rec = _record(
            "GA generation 0, population 2 (base model + one random member, GAConfig seed 0), "
            "speed loss of 1 s gentle-posterior runs over 0.5-1 s",
            "modworm.fitting.run_ga(FitProblem.from_spec(spec, 'speed', duration_s=1, "
            "dt_s=0.01, t0_s=0.5).evaluate_population, n, GAConfig(population=2, "
            "generations=0))",
        )
        rec["hashes"] = {"population": array_hash(res.population),
                         "losses": array_hash(res.losses),
                         "best_alpha": array_hash(res.best_alpha)}  # fmt: skip
        rec["series"] = {"population": np.asarray(res.population, dtype=float)}
        for i, v in enumerate(res.losses.tolist()):
            rec["scalars"][f"losses[{i}]"] = float(v)
        rec["scalars"]["best_loss"] = float(res.best_loss)
        for g, h in enumerate(res.history):
            for k in ("generation", "best_loss", "evaluations", "worm_seconds"):
                rec["scalars"][f"history[{g}].{k}"] = float(h[k])
        return rec
    if name == "h_validate":
        report, _ = validate_claims(workdir / "validate")
        rec = _record(
            "modworm validate --quick --claim neural.svd-pc1.forward --claim "
            "neural.period.forward: verdicts, measured values",
            "modworm.validate.run_suite(Context(dir, quick=True), select(True, ids), write=False)",
        )
        rec["scalars"], rec["texts"] = claim_values(report)
        rec["info"] = {f"{r.claim.id}.measured": r.measurement.measured for r in report.results}
        return rec
    raise ValueError(f"unknown golden {name!r}; one of {', '.join(GOLDENS)}")


def claim_values(report) -> tuple[dict, dict]:
    scalars, texts = {}, {}
    for r in report.results:
        p = r.claim.id + "."
        texts[p + "verdict"] = str(r.verdict)
        texts[p + "ok"] = str(r.measurement.ok)
        for k, v in r.measurement.values.items():
            if isinstance(v, bool) or not isinstance(v, int | float):
                texts[p + k] = str(v)
            else:
                scalars[p + k] = float(v)
    return scalars, texts


# ============================================================================ envelopes
#: Which envelope each golden's series and scalars are compared with (goldens without
#: their own: the matching single run; see tests/test_goldens.py).
def envelope_map(name: str, rec: dict) -> dict:
    """``{"series": {key: [golden, variable, windows]}, "scalars": {key: [golden, scalar,
    factor]}}``; ``golden`` None: no envelope (exact to K ulp of the value)."""
    prefix_windows = [str(w) for w in WINDOWS_S if w <= PREFIX_S]
    series, scalars = {}, {}
    for key in rec["series"]:
        if key.endswith("time") or key == "population":
            series[key] = [None, None, prefix_windows]
            continue
        if name == "a_neural_plm" and key.endswith("_final"):
            series[key] = [name, key.removesuffix("_final"), ["full"]]
            continue
        src = name
        var = key
        if name == "e_ensemble":
            src = "b_gentle_posterior"
        elif name == "f_survey_row":
            row, var = key.split(".", 1)
            src = "b_gentle_posterior" if row == "row0" else "d_ava_ablated"
        series[key] = [src, var, prefix_windows]
    for key in rec["scalars"]:
        if name in OWN_ENVELOPE:
            scalars[key] = [name, key, 1.0]
            continue
        base = key.split("[")[0].split(".")[-1]
        if name == "e_ensemble":  # a 2 s run: metrics over [1, 2]
            src, w, length = "b_gentle_posterior", "[1-2]", 1.0
        elif name == "f_survey_row":  # 1 s runs: metrics over [0.5, 1]
            src = "b_gentle_posterior" if key.startswith("row0.") else "d_ava_ablated"
            w, length = "[0.5-1]", 0.5
        else:  # the GA: speed loss over [0.5, 1] of 1 s runs
            src, w, length = "b_gentle_posterior", "[0.5-1]", 0.5
        scalars[key] = {
            "mean_speed_bl_s": [src, f"mean_speed_bl_s{w}", 1.0],
            # 1 body length = 1000 µm (modworm.units.BODY_LENGTH_UM)
            "mean_speed_um_s": [src, f"mean_speed_bl_s{w}", 1000.0],
            "distance_bl": [src, f"mean_speed_bl_s{w}", length],  # speed × window length
            "net_displacement_bl": [src, f"net_displacement_bl{w}", 1.0],
            "losses": [src, f"speed_loss{w}", 1.0],
            "best_loss": [src, f"speed_loss{w}", 1.0],
        }.get(base, [None, None, 1.0])
        if name == "g_ga_generation" and key.endswith(".best_loss"):
            scalars[key] = [src, f"speed_loss{w}", 1.0]
    return {"series": series, "scalars": scalars}


def _nextafter(a) -> np.ndarray:
    return np.nextafter(np.asarray(a, dtype=float), np.inf)


def _window_max(d: np.ndarray, t: np.ndarray) -> dict[str, float]:
    out = {}
    for w in WINDOWS_S:
        m = t <= w + 1e-9
        if w <= t[-1] + 1e-9 and m.any():
            out[str(w)] = float(np.nanmax(d[m])) if np.isfinite(d[m]).any() else float("nan")
    out["full"] = float(np.nanmax(d))
    return out


def dataset_diff(a, b) -> dict[str, dict[str, float]]:
    """Per time-series variable: max |a − b| over every time prefix of WINDOWS_S (and
    the whole run, "full")."""
    t = np.asarray(a["time"].values, dtype=float)
    out = {}
    for name, da in a.data_vars.items():
        if "time" not in da.dims or da.dtype.kind not in "fc" or name not in b:
            continue
        x = np.asarray(da.transpose("time", ...).values, dtype=float)
        y = np.asarray(b[name].transpose("time", ...).values, dtype=float)
        d = np.abs(x - y).reshape(len(t), -1).max(axis=1)
        out[name] = _window_max(d, t)
    return out


def scalar_diff(a: dict, b: dict) -> dict[str, float]:
    return {k: abs(a[k] - b[k]) for k in a if k in b}


def _merge_max(*parts: dict) -> dict:
    out: dict = {}
    for p in parts:
        for k, v in p.items():
            if isinstance(v, dict):
                out[k] = _merge_max(out.get(k, {}), v)
            else:
                out[k] = max(out.get(k, 0.0), float(v))
    return out


def initial_state(ds, row: int) -> dict:
    """The state at grid row ``row`` of a result (row 0: its initial state)."""
    out = {
        "neurons": np.asarray([str(n) for n in ds["neuron"].values]),
        "V0": np.asarray(ds["V"].values[row], dtype=float),
        "s0": np.asarray(ds["s"].values[row], dtype=float),
    }
    if "body_state" in ds:
        out["body0"] = np.asarray(ds["body_state"].values[row], dtype=float)
    return out


def perturbed(state: dict) -> dict:
    """Every component of the state moved by 1 ulp (towards +inf)."""
    return {k: (v if k == "neurons" else _nextafter(v)) for k, v in state.items()}


def envelope(name: str, rec: dict, workdir: Path, say: Callable[[str], None]) -> dict:
    """The envelope that rounding alone produces, from two pairs of runs whose initial
    states differ by 1 ulp in every component:

    * ``p1`` — the golden run itself, from its initial state (V0, s0 of the seed; body0
      at rest) and from that state + 1 ulp. The start-up washes a 1-ulp change of V0
      (~1e-4 mV, ulp ~1e-20) out completely, so this gives 0 for every neural variable.
    * ``p2`` — the same run restarted from its operating state (the state at
      OPERATING_S) and from that state + 1 ulp: 1 ulp of values at their working
      magnitude (V ~1e4 mV, ulp ~2e-12) is the size of a rounding change of the
      compiled program.

    The envelope is the larger of the two, per variable and window (and scalar).
    """
    workdir.mkdir(parents=True, exist_ok=True)
    if name == "a_neural_plm":
        ds = rec["_ds"]
        s0 = initial_state(ds, 0)
        p1 = dataset_diff(ds, neural_plm(**_vs(perturbed(s0))))
        op = initial_state(ds, _row(ds, OPERATING_S))
        r0, r1 = neural_plm(**_vs(op)), neural_plm(**_vs(perturbed(op)))
        p2 = dataset_diff(r0, r1)
        return {"p1": {"arrays": p1}, "p2": {"arrays": p2},
                "arrays": _merge_max(p1, p2), "scalars": {}}  # fmt: skip
    if name in ("b_gentle_posterior", "c_water", "d_ava_ablated"):
        ds = rec["_ds"]
        d1 = run_loop(name, perturbed(initial_state(ds, 0)), workdir)
        p1 = dataset_diff(ds, d1)
        s1 = scalar_diff(rec["scalars"], loop_scalars(d1)[0])
        op = initial_state(ds, _row(ds, OPERATING_S))
        r0, r1 = run_loop(name, op, workdir), run_loop(name, perturbed(op), workdir)
        p2 = dataset_diff(r0, r1)
        (a0, ta0), (a1, ta1), (_b1, tb1) = loop_scalars(r0), loop_scalars(r1), loop_scalars(d1)
        s2 = scalar_diff(a0, a1)
        same = {"p1": tb1 == rec["texts"], "p2": ta1 == ta0}
        say(f"    {name}: the 1-ulp runs have the same directions: {same}")
        return {"p1": {"arrays": p1, "scalars": s1}, "p2": {"arrays": p2, "scalars": s2},
                "arrays": _merge_max(p1, p2), "scalars": _merge_max(s1, s2),
                "same_texts": same}  # fmt: skip
    if name == "h_validate":
        from modworm.engine import load_dataset

        _, ctx = validate_claims(workdir / "validate")
        run_path = Path(ctx.used["forward-neural"]["path"])
        ds = load_dataset(run_path)
        parts = {}
        for tag, row in (("p1", 0), ("p2", _row(ds, OPERATING_S))):
            st = initial_state(ds, row)
            files = []
            for k, state in enumerate((st, perturbed(st))):
                f = workdir / f"validate_{tag}_{k}.npz"
                np.savez(f, neurons=state["neurons"], V0=state["V0"], s0=state["s0"])
                files.append(f)
            if tag == "p1":  # the golden itself and its initial state + 1 ulp
                a = rec["scalars"]
            else:
                a = claim_values(validate_claims(workdir / "v_p2_0", str(files[0]))[0])[0]
            b = claim_values(validate_claims(workdir / f"v_{tag}_1", str(files[1]))[0])[0]
            parts[tag] = scalar_diff(a, b)
        return {"p1": {"scalars": parts["p1"]}, "p2": {"scalars": parts["p2"]},
                "arrays": {}, "scalars": _merge_max(parts["p1"], parts["p2"])}  # fmt: skip
    raise ValueError(f"{name} has no envelope of its own")


def _vs(state: dict) -> dict:
    return {"V0": state["V0"], "s0": state["s0"]}


def _row(ds, t_s: float) -> int:
    t = np.asarray(ds["time"].values, dtype=float)
    return int(np.argmin(np.abs(t - t_s)))


def calibration(rec_b: dict, env_b: dict) -> dict:
    """A rounding-level change of the compiled program, measured: run (b) as a 1-variant
    ensemble (``simulate_batch``: dense synapse products under ``vmap``) instead of the
    single run (sparse products), the same computation compiled differently. Its
    difference from (b) per variable and window, and the ratio to (b)'s envelope."""
    spec = loop_spec("b_gentle_posterior")
    sv = _sv()
    outputs = ("V", "s", "Vth", "V_E", "muscle_force", "body")
    ens = sv.Ensemble(spec, [sv.Variant(spec, "seed 0")]).run(outputs=outputs)
    one = sv.member(ens, 0)
    diff = dataset_diff(rec_b["_ds"], one)
    ratio = {}
    for var, ws in diff.items():
        env = env_b["arrays"].get(var, {})
        ratio[var] = {
            w: (d / env[w] if env.get(w) else (0.0 if d == 0 else float("inf")))
            for w, d in ws.items()
            if w in env
        }
    return {"what": calibration.__doc__.split("\n\n")[0].replace("\n", " ").strip(),
            "diff": diff, "ratio_to_envelope": ratio}  # fmt: skip


# ============================================================================ main
def _provenance() -> dict:
    import jax

    import modworm

    src = Path(modworm.__file__).resolve().parent
    meta = {
        "modworm_file": str(src / "__init__.py"),
        "modworm_version": modworm.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "jax": jax.__version__,
        "machine": platform.machine(),
        "XLA_FLAGS": os.environ.get("XLA_FLAGS", ""),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    try:
        git = ["git", "-C", str(src)]
        meta["commit"] = subprocess.run(git + ["rev-parse", "HEAD"], capture_output=True,
                                        text=True, check=True).stdout.strip()  # fmt: skip
        dirty = subprocess.run(git + ["status", "--porcelain", "--", "."], capture_output=True,
                               text=True, check=True).stdout.strip()  # fmt: skip
        meta["source_tree_clean"] = not dirty
    except (OSError, subprocess.CalledProcessError):
        meta["commit"] = "unknown"
    return meta


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items() if not k.startswith("_")}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, float) and not np.isfinite(x):
        return repr(x)  # "nan", "inf": JSON has neither
    return x


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=str(DEFAULT_OUT), help="folder (default tests/golden)")
    args = p.parse_args(argv)
    import modworm

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    say = lambda s: print(s, flush=True)  # noqa: E731
    say(f"modworm from {modworm.__file__}")
    t_all = time.perf_counter()
    doc: dict = {"meta": _provenance(), "goldens": {}, "envelopes": {}}
    doc["meta"].update(
        prefix_s=PREFIX_S, stride=STRIDE, midline_stride=MIDLINE_STRIDE, windows_s=WINDOWS_S,
        neurons=NEURONS, claims=CLAIMS, operating_s=OPERATING_S,
        perturbation="every component of the initial state (V0, s0 and, closed loop, body0) "
        "moved by 1 ulp with numpy.nextafter(x, inf); p1 from the run's own initial state, "
        "p2 from its state at operating_s; envelope = max(p1, p2)",
    )  # fmt: skip
    arrays: dict[str, np.ndarray] = {}
    with tempfile.TemporaryDirectory(prefix="modworm-goldens-") as tmp:
        work = Path(tmp)
        recs = {}
        for name in GOLDENS:
            t = time.perf_counter()
            rec = compute(name, work / name)
            recs[name] = rec
            say(f"{name}: {time.perf_counter() - t:.1f} s")
            if name in OWN_ENVELOPE:
                t = time.perf_counter()
                doc["envelopes"][name] = envelope(name, rec, work / f"{name}_env", say)
                say(f"  envelope: {time.perf_counter() - t:.1f} s")
            rec["envelope"] = envelope_map(name, rec)
            for k, v in rec["series"].items():
                arrays[f"{name}__{k}"] = v
            rec["series"] = sorted(rec["series"])
            rec.pop("series_via_run", None)  # the test computes it and compares it with "series"
            doc["goldens"][name] = rec
        if "a_neural_plm" in recs:
            same = recs["a_neural_plm"]["hashes_via_run"] == recs["a_neural_plm"]["hashes"]
            say(f"a_neural_plm: experiments.run gives the same bits as simulate_neural: {same}")
        t = time.perf_counter()
        doc["calibration"] = calibration(recs["b_gentle_posterior"],
                                         doc["envelopes"]["b_gentle_posterior"])  # fmt: skip
        say(f"calibration: {time.perf_counter() - t:.1f} s")
    doc["meta"]["wall_s"] = round(time.perf_counter() - t_all, 1)
    np.savez_compressed(out / "goldens.npz", **arrays)
    (out / "goldens.json").write_text(
        json.dumps(_jsonable(doc), indent=1, sort_keys=False) + "\n", encoding="utf-8"
    )
    size = sum(f.stat().st_size for f in out.iterdir() if f.is_file())
    wall = doc["meta"]["wall_s"]
    say(f"wrote {out}/goldens.json and goldens.npz ({size / 1e6:.2f} MB) in {wall} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
