"""Synthetic result Datasets shaped like the engine's output, for the plotting tests."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

DT_S = 0.01
SEGMENT_LENGTHS = np.r_[np.ones(20), np.full(4, 0.1)]


def neural_dataset(duration_s: float = 3.0, *, groups: bool = True) -> xr.Dataset:
    """A neural run: 12 neurons (groups interleaved), ΔV waves plus a big first-second transient."""
    t = np.arange(round(duration_s / DT_S)) * DT_S
    names = [f"N{i:02d}" for i in range(12)]
    group = ["motor", "sensory", "inter"] * 4
    rng = np.random.default_rng(0)
    vth = -30.0 + rng.normal(0, 2, size=(t.size, 12))
    phase = np.arange(12)[None, :] * 0.5
    dv = 2.0 * np.sin(2 * np.pi * t[:, None] / 1.8 + phase)
    dv[t < 0.5] += 3000.0  # the initial transient the colour scale must ignore
    coords = {"time": ("time", t, {"units": "s"}), "neuron": names}
    if groups:
        coords["group"] = ("neuron", group)
    return xr.Dataset(
        {
            "V": (("time", "neuron"), vth + dv, {"units": "mV"}),
            "Vth": (("time", "neuron"), vth, {"units": "mV"}),
            "s": (("time", "neuron"), np.full((t.size, 12), 0.09), {"units": "1"}),
        },
        coords=coords,
        attrs={"title": "synthetic neural run"},
    )


def closed_loop_dataset(duration_s: float = 2.0, *, stimulus: bool = True) -> xr.Dataset:
    """A closed-loop run: a body crawling along −x with a travelling wave, muscles, stimulus."""
    t = np.arange(round(duration_s / DT_S)) * DT_S
    k = np.arange(24)
    phi = np.pi + 0.6 * np.sin(2 * np.pi * (k[None, :] / 16 - t[:, None] / 1.6))
    h = SEGMENT_LENGTHS
    x1 = -0.3 * 20.4 * t / 14 * 4  # about 0.3 body lengths/s
    # body points as the reference computes them (docs/equations.md §5)
    cx = np.cumsum(
        np.c_[np.zeros(t.size), (h[1:] / 2) * (np.cos(phi[:, :-1]) + np.cos(phi[:, 1:]))], axis=1
    )
    cy = np.cumsum(
        np.c_[np.zeros(t.size), (h[1:] / 2) * (np.sin(phi[:, :-1]) + np.sin(phi[:, 1:]))], axis=1
    )
    x = x1[:, None] + cx - (h / 2) * np.cos(phi)
    y = cy - (h / 2) * np.sin(phi)
    q = np.linspace(0, 23, 192)
    mx = np.stack([np.interp(q, k, row) for row in x])
    my = np.stack([np.interp(q, k, row) for row in y])
    kap = np.diff(phi, axis=1)
    dorsal = 6000 * np.clip(np.c_[kap, kap[:, -1:]], 0, None) / 1.2
    ventral = 6000 * np.clip(-np.c_[kap, kap[:, -1:]], 0, None) / 1.2
    ds = neural_dataset(duration_s)
    ds = ds.assign(
        x=(("time", "segment"), x),
        y=(("time", "segment"), y),
        phi=(("time", "segment"), phi, {"units": "rad"}),
        midline_x=(("time", "midline_point"), mx),
        midline_y=(("time", "midline_point"), my),
        muscle_force=(("time", "muscle"), np.c_[dorsal, ventral]),
    )
    ds = ds.assign_coords(
        muscle=[f"D{i:02d}" for i in range(1, 25)] + [f"V{i:02d}" for i in range(1, 25)],
        side=("muscle", ["dorsal"] * 24 + ["ventral"] * 24),
    )
    if stimulus:
        ramp = 3000.0 * (0.5 - np.tanh((t - 0.8) / 0.2) / 2)
        ds = ds.assign(
            stimulus=(("time", "stimulated_neuron"), np.c_[ramp, ramp], {"units": "pA"})
        ).assign_coords(stimulated_neuron=["PLML", "PLMR"])
    ds.attrs = {"preset": "gentle_posterior"}
    return ds


@pytest.fixture
def neural_ds() -> xr.Dataset:
    return neural_dataset()


@pytest.fixture
def closed_ds() -> xr.Dataset:
    return closed_loop_dataset()


@pytest.fixture
def make_closed():
    """The factory ``closed_loop_dataset(duration_s, *, stimulus=True)``."""
    return closed_loop_dataset


@pytest.fixture
def make_neural():
    """The factory ``neural_dataset(duration_s, *, groups=True)``."""
    return neural_dataset
