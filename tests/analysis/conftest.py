"""Synthetic bodies and result Datasets whose measurements are known analytically."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

H = np.array([1.0] * 20 + [0.1] * 4)  # base-body segment lengths (docs/equations.md §5)
N_SEG = 24


def _wave_body(speed, t, *, m_waves=2, amp=0.8, f_hz=0.5, angle=0.3, offset=(2.0, -1.0)):
    """Points of a body whose shape is a sine wave travelling head → tail while the
    whole body slides along its axis at ``speed`` (body units/s, > 0 head first).

    The head (point 0) leads along +axis; the head–tail chord stays along the axis
    (a whole number of waves between head and tail), so the signed speed is exactly
    ``speed``.
    """
    s = np.arange(N_SEG) * (20.4 / (N_SEG - 1))  # arc position from the head
    lam = s[-1] / m_waves
    along = speed * t[:, None] - s[None, :]
    across = amp * np.sin(2 * np.pi * (s[None, :] / lam - f_hz * t[:, None]))
    c, sn = np.cos(angle), np.sin(angle)
    x = offset[0] + c * along - sn * across
    y = offset[1] + sn * along + c * across
    return x, y


def _result_dataset(t, x, y, phi=None, V=None, Vth=None, names=None, groups=None):
    """A Dataset laid out like the engine's closed-loop result."""
    data = {
        "x": (("time", "segment"), x, {"units": "body units"}),
        "y": (("time", "segment"), y, {"units": "body units"}),
    }
    coords = {"time": ("time", t, {"units": "s"}), "segment": np.arange(1, x.shape[1] + 1)}
    if phi is not None:
        data["phi"] = (("time", "segment"), phi, {"units": "rad"})
    if V is not None:
        data["V"] = (("time", "neuron"), V, {"units": "mV"})
        data["Vth"] = (("time", "neuron"), Vth, {"units": "mV"})
        coords["neuron"] = names
        if groups is not None:
            coords["group"] = ("neuron", groups)
    return xr.Dataset(data, coords=coords)


@pytest.fixture
def t_grid():
    return np.arange(0.0, 14.0, 0.01)


@pytest.fixture
def wave_body():
    """The function :func:`_wave_body`."""
    return _wave_body


@pytest.fixture
def result_dataset():
    """The function :func:`_result_dataset`."""
    return _result_dataset
