"""Reversals, heading change per impulse and the ventral/dorsal force balance on
synthetic runs whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from modworm._errors import ModwormError
from modworm.analysis import (
    force_balance,
    heading_changes,
    impulse_windows,
    reversals,
)

DT = 0.01
BL = 20.4  # body units per body length
N = 24


def _straight_body(t, speed_bl_s, theta_rad):
    """A straight body (24 points, head first) heading along θ(t) whose head moves along
    θ at the given signed speed (body lengths/s): its signed speed is exactly that."""
    v = np.asarray(speed_bl_s, dtype=float) * BL
    th = np.asarray(theta_rad, dtype=float)
    hx = np.cumsum(v * np.cos(th)) * DT
    hy = np.cumsum(v * np.sin(th)) * DT
    s = np.linspace(0, BL, N)
    x = hx[:, None] - s[None, :] * np.cos(th)[:, None]
    y = hy[:, None] - s[None, :] * np.sin(th)[:, None]
    return x, y


def _ds(t, x, y, stimulus=None, names=None):
    ds = xr.Dataset(
        {"x": (("time", "segment"), x), "y": (("time", "segment"), y)},
        coords={"time": t, "segment": np.arange(1, N + 1)},
    )
    if stimulus is not None:
        ds["stimulus"] = (("time", "stimulated_neuron"), stimulus)
        ds = ds.assign_coords(stimulated_neuron=names)
    return ds


def _reversal_run():
    t = np.arange(0, 14, DT)
    v = np.where(t < 5, 0.3, np.where(t < 9, -0.2, 0.3))
    v = np.where((t > 11) & (t < 11.3), -0.2, v)  # a 0.3 s slip: not a reversal
    return t, v


def test_reversals_count_bouts_and_fraction():
    t, v = _reversal_run()
    x, y = _straight_body(t, v, np.full_like(t, 0.4))
    r = reversals(x, y, t)
    assert r.count == 1
    assert len(r.backward_bouts) == 1
    b0, b1 = r.backward_bouts[0]
    assert b0 == pytest.approx(5.0, abs=0.3) and b1 == pytest.approx(9.0, abs=0.3)
    assert [c for _, c in r.transitions] == ["forward->backward", "backward->forward"]
    assert r.backward_fraction == pytest.approx(4.0 / 13.0, abs=0.03)  # window 1–14 s
    assert r.state[0] == 1 and r.time_s[0] == pytest.approx(1.0)
    np.testing.assert_allclose(r.velocity_body_lengths_per_s[r.time_s < 3], 0.3, atol=1e-3)
    # without the minimum duration the 0.3 s slip is a second reversal
    assert reversals(x, y, t, min_duration_s=0.1, smooth_s=0.05).count == 2
    s = r.summary()
    assert s["reversals"] == 1 and s["backward_bouts_s"][0][0] == pytest.approx(b0)


def test_hysteresis_ignores_noise_in_the_dead_band():
    t = np.arange(0, 10, DT)
    rng = np.random.default_rng(0)
    v = (
        np.where(t < 5, 0.3, 0.0)
        + 0.015 * np.sin(2 * np.pi * 3 * t)
        + 0.002 * rng.normal(size=t.size)
    )  # stops at 5 s and jitters inside ±0.02
    x, y = _straight_body(t, v, np.zeros_like(t))
    r = reversals(x, y, t, smooth_s=0.0, min_duration_s=0.0)
    assert r.count == 0 and r.backward_fraction == 0.0
    assert set(np.unique(r.state)) == {1}  # holds forward through the dead band


def test_reversals_of_a_dataset_and_errors():
    t, v = _reversal_run()
    x, y = _straight_body(t, v, np.zeros_like(t))
    ds = _ds(t, x, y)
    assert reversals(ds).count == 1
    assert reversals(ds, t0_s=6.0).count == 0  # starts inside the backward bout
    with pytest.raises(ModwormError, match="min_duration_s"):
        reversals(ds, min_duration_s=-1)


def test_heading_change_of_a_90_degree_turn():
    t = np.arange(0, 14, DT)
    th = np.deg2rad(30 + 90 * np.clip((t - 6) / 3, 0, 1))  # turns +90° during 6–9 s
    x, y = _straight_body(t, np.full_like(t, 0.3), th)
    (hc,) = heading_changes(x, y, t, windows=[(6, 12)])
    assert hc.change_deg == pytest.approx(90.0, abs=1e-6)
    assert hc.heading_before_deg == pytest.approx(30.0, abs=1e-6)
    assert hc.path_change_deg == pytest.approx(90.0, abs=1e-3)
    # a clockwise loop and a half: the body heading is unwrapped, the path wrapped
    th2 = np.deg2rad(-540 * np.clip((t - 6) / 6, 0, 1))
    x2, y2 = _straight_body(t, np.full_like(t, 0.3), th2)
    (hc2,) = heading_changes(x2, y2, t, windows=[(5, 14)], average_s=0.5)
    assert hc2.change_deg == pytest.approx(-540.0, abs=1e-6)
    assert hc2.path_change_deg == pytest.approx(180.0, abs=1e-3)


def test_reversal_keeps_the_body_heading_and_turns_the_path():
    t = np.arange(0, 14, DT)
    v = np.where(t < 6, 0.3, -0.2)
    x, y = _straight_body(t, v, np.full_like(t, 1.0))
    (hc,) = heading_changes(x, y, t, windows=[(6, 13)])
    assert hc.change_deg == pytest.approx(0.0, abs=1e-6)
    assert abs(hc.path_change_deg) == pytest.approx(180.0, abs=1e-3)


def test_impulse_windows_from_the_stimulus():
    t = np.arange(0, 30, DT)
    touch = 3000 * (0.5 - np.tanh((t - 0.8) / 0.2) / 2)  # on at the start, ramps off
    pulses = np.where((t >= 6) & ((t - 6) % 6 < 3), 2700.0, 0.0)  # 6–9, 12–15, …
    constant = np.full_like(t, 700.0)
    stim = np.stack([touch, touch, pulses, pulses, constant], axis=1)
    names = ["PLML", "PLMR", "RIVL", "RIVR", "AVBL"]
    th = np.deg2rad(np.where(t < 7, 0.0, np.where(t < 13, 45.0, 100.0)))
    x, y = _straight_body(t, np.full_like(t, 0.3), th)
    ds = _ds(t, x, y, stim, names)
    w = impulse_windows(ds)
    assert [a for a, _ in w] == pytest.approx([6.0, 12.0, 18.0, 24.0])
    assert w[-1][1] == pytest.approx(t[-1])
    assert impulse_windows(ds, neurons=["PLML"]) == ((0.0, t[-1]),)
    changes = heading_changes(ds)
    assert [round(c.change_deg) for c in changes] == [45, 55, 0, 0]
    with pytest.raises(ModwormError, match="not stimulated"):
        impulse_windows(ds, neurons=["ALML"])
    with pytest.raises(ModwormError, match="stimulus"):
        impulse_windows(_ds(t, x, y))


def _forces(t):
    """Dorsal 1000 everywhere; ventral 3000 on segments 1–6 during [2, 4) s, else 1000;
    then during [6, 8) the dorsal side alone pulls (2000) on segment 10."""
    d = np.full((t.size, 24), 1000.0)
    v = np.full((t.size, 24), 1000.0)
    v[(t >= 2) & (t < 4), :6] = 3000.0
    on = (t >= 6) & (t < 8)
    d[on, 9], v[on, 9] = 2000.0, 0.0
    return np.concatenate([d, v], axis=1)


def test_force_balance_known_windows():
    t = np.arange(0, 10, DT)
    f = _forces(t)
    neck = force_balance(f, t, t0_s=2, t1_s=3.99, segments=range(1, 7))
    assert neck.segments == (1, 2, 3, 4, 5, 6)
    assert neck.mean_dorsal == pytest.approx(6000.0) and neck.mean_ventral == pytest.approx(18000)
    assert neck.balance_index == pytest.approx(0.5)
    assert neck.mean_abs_net_fraction == pytest.approx(2000 / 4000)
    np.testing.assert_allclose(neck.net_by_segment, 2000.0)
    quiet = force_balance(f, t, t0_s=4.5, t1_s=5.5)
    assert quiet.balance_index == pytest.approx(0.0) and quiet.mean_abs_net_fraction == 0.0
    seg10 = force_balance(f, t, t0_s=6, t1_s=7.99, segments=[10])
    assert seg10.balance_index == pytest.approx(-1.0)
    assert seg10.mean_net == pytest.approx(-2000.0)
    assert seg10.net.shape == (200, 1)


def test_force_balance_of_a_dataset_uses_the_side_coordinate():
    t = np.arange(0, 10, DT)
    f = _forces(t)
    # muscles stored ventral first: the side coordinate says which is which
    order = np.r_[24:48, 0:24]
    ds = xr.Dataset(
        {"muscle_force": (("time", "muscle"), f[:, order])},
        coords={
            "time": t,
            "muscle": [f"V{i:02d}" for i in range(1, 25)] + [f"D{i:02d}" for i in range(1, 25)],
            "side": ("muscle", ["ventral"] * 24 + ["dorsal"] * 24),
        },
    )
    a = force_balance(ds, t0_s=2, t1_s=3.99, segments=range(1, 7))
    assert a.balance_index == pytest.approx(0.5)
    assert a.summary()["segments"] == [1, 2, 3, 4, 5, 6]
    with pytest.raises(ModwormError, match="segments"):
        force_balance(ds, segments=[0, 1])
    with pytest.raises(ModwormError, match="muscle_force"):
        force_balance(xr.Dataset(coords={"time": t}))
    with pytest.raises(ModwormError, match=r"\(T, 48\)"):
        force_balance(np.zeros((5, 47)), np.arange(5.0))


def test_survey_metrics_count_backward_bouts_of_one_second():
    """The store's ``backward_bouts``/``backward_s``: a trial whose mean speed over the
    window is forward still counts as moving backward for >= 1 s (Section 3.6.1)."""
    from modworm.surveys.measure import measure

    t = np.arange(0, 14, DT)
    v = np.where((t > 6) & (t < 8), -0.1, 0.2)  # 2 s backward inside 2–14 s
    v = np.where((t > 10) & (t < 10.4), -0.1, v)  # 0.4 s slip: not a bout
    x, y = _straight_body(t, v, np.zeros_like(t))
    m = measure(_ds(t, x, y))
    assert m["direction"] == "forward" and m["mean_speed_bl_s"] > 0
    assert m["backward_bouts"] == 1.0
    # the 0.5 s smoothing and the ±0.02 dead band shorten the measured bout a little
    assert 1.3 < m["backward_s"] <= 2.0
    x, y = _straight_body(t, np.full_like(t, 0.2), np.zeros_like(t))
    m = measure(_ds(t, x, y))
    assert m["backward_bouts"] == 0.0 and m["backward_s"] == 0.0
    assert np.isnan(measure(xr.Dataset())["backward_bouts"])
