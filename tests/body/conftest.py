"""Fixtures of the body tests: the posterior reference run and the parity metrics.

Parity metrics follow ``shared/reference/README.md`` ("after the first second"):

* segment angles after a Gaussian smoothing in time (σ = 5 samples), relative rms;
* centre-of-mass path (mean of the 24 body points), largest distance, in body lengths
  (20.4 units);
* mean signed speed: centre-of-mass velocity (central differences) projected on the
  head direction (head point minus centre of mass), body lengths/s. With this
  definition the reference arrays give +0.282 BL/s over 2–14 s, the README's +0.28.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

BODY_LENGTH = 20.4


def smoothed_phi_relrms(phi, phi_ref, t, t_from=1.0):
    """Relative rms of the σ = 5 samples time-smoothed angles for ``t >= t_from``."""
    sel = t >= t_from
    a = gaussian_filter1d(np.asarray(phi), 5, axis=0)[sel]
    b = gaussian_filter1d(np.asarray(phi_ref), 5, axis=0)[sel]
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def com_max_distance_bl(x, y, x_ref, y_ref, t, t_from=1.0):
    """Largest centre-of-mass distance (body lengths) for ``t >= t_from``."""
    sel = t >= t_from
    d = np.hypot(x.mean(1) - x_ref.mean(1), y.mean(1) - y_ref.mean(1))[sel]
    return float(d.max() / BODY_LENGTH)


def signed_speed_bl_s(x, y, t, t0, t1):
    """Mean centre-of-mass speed along the head direction over ``[t0, t1]`` (BL/s)."""
    cx, cy = x.mean(1), y.mean(1)
    vx, vy = np.gradient(cx, t), np.gradient(cy, t)
    hx, hy = x[:, 0] - cx, y[:, 0] - cy
    s = (vx * hx + vy * hy) / np.hypot(hx, hy)
    sel = (t >= t0) & (t <= t1)
    return float(s[sel].mean() / BODY_LENGTH)


@pytest.fixture(scope="session")
def posterior_run(reference_dir):
    """The arrays of ``run_closed_loop_gentle_posterior_14s.npz`` (a dict of arrays)."""
    from modworm.io import load_npz

    data = load_npz(
        reference_dir / "run_closed_loop_gentle_posterior_14s.npz", what="reference run"
    )
    return {k: np.asarray(v) for k, v in data.items()}


@pytest.fixture(scope="session")
def metrics():
    """The parity metric functions of this module, as attributes."""
    import types

    return types.SimpleNamespace(
        smoothed_phi_relrms=smoothed_phi_relrms,
        com_max_distance_bl=com_max_distance_bl,
        signed_speed_bl_s=signed_speed_bl_s,
        body_length=BODY_LENGTH,
    )
