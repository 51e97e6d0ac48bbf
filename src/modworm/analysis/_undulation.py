"""Undulation frequency and wavelength from the curvature of the body."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Literal

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.analysis._curvature import joint_angles
from modworm.analysis._inputs import angles, check_segment_lengths
from modworm.units import BODY_LENGTH_UNITS

__all__ = ["Undulation", "undulation", "undulation_frequency", "undulation_wavelength"]


@dataclasses.dataclass(frozen=True)
class Undulation:
    """Frequency, wavelength and direction of the body wave.

    Attributes
    ----------
    frequency_hz:
        Dominant frequency of the curvature (Hz).
    wavelength_body_lengths:
        Wavelength along the body (body lengths), > 0.
    wave_speed_body_lengths_per_s:
        Speed of the wave along the body, frequency × wavelength (body lengths/s).
    direction:
        ``"head_to_tail"`` (forward locomotion) or ``"tail_to_head"`` (backward).
    """

    frequency_hz: float
    wavelength_body_lengths: float
    wave_speed_body_lengths_per_s: float
    direction: Literal["head_to_tail", "tail_to_head"]


def _joint_selection(owner, joints, h):
    n_joints = h.size - 1
    if joints is None:
        full = np.isclose(h, h.max())
        sel = np.flatnonzero(full[:-1] & full[1:])
        return sel if sel.size >= 2 else np.arange(n_joints)
    sel = np.asarray(joints)
    if sel.ndim != 1 or sel.size < 2 or sel.dtype.kind not in "iu":
        raise ModwormError(
            f"`{owner}.joints` must be at least two joint indices (0-based); got {joints!r}."
        )
    if sel.min() < -n_joints or sel.max() >= n_joints:
        raise ModwormError(
            f"`{owner}.joints` must lie in 0..{n_joints - 1} (the body has {n_joints} joints); "
            f"got {joints!r}."
        )
    return np.unique(sel % n_joints)


def _prepare(owner, phi, t_s, discard_s, segment_lengths, joints):
    p, t, _ = angles(owner, phi, t_s, need_t=True)
    if not np.isfinite(discard_s) or discard_s < 0:
        raise ModwormError(f"`{owner}.discard_s` must be >= 0 (s); got {discard_s!r}.")
    keep = t >= t[0] + discard_s - 1e-9
    if keep.sum() < 8:
        raise ModwormError(
            f"`{owner}`: after discarding the first {discard_s} s only {int(keep.sum())} frames "
            "remain; give a longer run or a smaller `discard_s`."
        )
    t = t[keep]
    dt = np.diff(t)
    if np.ptp(dt) > 1e-6 * dt.mean():
        raise ModwormError(f"`{owner}` needs frames on a regular time grid; the steps vary.")
    h = check_segment_lengths(owner, segment_lengths, p.shape[1])
    sel = _joint_selection(owner, joints, h)
    kappa = joint_angles(p[keep])[:, sel]
    centres = np.cumsum(h) - h / 2  # arc length from the head to each segment centre
    s_joint = 0.5 * (centres[:-1] + centres[1:])[sel]  # where joint angle k is centred
    return kappa - kappa.mean(axis=0), s_joint, t, float(dt.mean())


def _peak_frequency(owner, kappa, dt, band_hz):
    lo, hi = (float(b) for b in band_hz)
    if not (0 <= lo < hi):
        raise ModwormError(
            f"`{owner}.band_hz` must be (low, high) with 0 <= low < high; got {band_hz!r}."
        )
    n = kappa.shape[0]
    w = np.hanning(n)
    nfft = max((1 << int(np.ceil(np.log2(n)))) * 16, 4096)
    power = (np.abs(np.fft.rfft(kappa * w[:, None], n=nfft, axis=0)) ** 2).sum(axis=1)
    f = np.fft.rfftfreq(nfft, dt)
    sel = np.flatnonzero((f >= lo) & (f <= hi))
    if sel.size < 3 or power[sel].max() <= 0:
        raise ModwormError(
            f"`{owner}`: no body wave in the band {band_hz} Hz (the curvature is flat or the "
            "run too short for that band)."
        )
    i = sel[np.argmax(power[sel])]
    if 0 < i < f.size - 1:  # parabolic refinement of the peak
        a, b, c = np.log(power[i - 1 : i + 2] + 1e-300)
        den = a - 2 * b + c
        shift = 0.5 * (a - c) / den if den != 0 else 0.0
        return float(f[i] + shift * (f[1] - f[0]))
    return float(f[i])


def undulation(
    phi: ArrayLike | xr.Dataset,
    t_s: ArrayLike | None = None,
    *,
    discard_s: float = 1.0,
    band_hz: tuple[float, float] = (0.1, 5.0),
    frequency_hz: float | None = None,
    joints: Sequence[int] | None = None,
    segment_lengths: ArrayLike | None = None,
    body_length_units: float = BODY_LENGTH_UNITS,
) -> Undulation:
    r"""Frequency and wavelength of the body wave from the curvature kymograph.

    Parameters
    ----------
    phi, t_s:
        Segment angles (time × segments, rad, head first) and frame times (s, regular
        grid), or a result Dataset with ``phi``.
    discard_s:
        Transient dropped from the start (s), default 1.
    band_hz:
        Frequencies searched for the peak (Hz), default (0.1, 5): excludes drift and
        the 10–13 Hz elastic jitter of the undamped rod (see the reference README).
    frequency_hz:
        Use this frequency instead of detecting it.
    joints:
        0-based indices of the joints used (joint k is between segments k and k+1).
        Default: the joints between full-length segments (the base body's 19 joints of
        its 20 unit segments); the short tail segments flap with the elastic jitter
        and would bias the phase gradient.
    segment_lengths:
        :math:`h_k` (body units) to place the joints along the body; default the base
        body's.
    body_length_units:
        Body length in body units (default 20.4).

    Returns
    -------
    Undulation

    Notes
    -----
    *Frequency.* The joint angles :math:`\kappa_k(t)` (mean removed) are Hann-windowed
    and Fourier transformed with zero padding; the peak of :math:`\sum_k |\hat\kappa_k(f)|^2`
    in ``band_hz``, refined by a parabola through the log power, is :math:`f`.

    *Wavelength.* At :math:`f` each joint has a complex amplitude
    :math:`c_k = \sum_n w_n \kappa_k(t_n) e^{-2\pi i f t_n}`. For a wave
    :math:`\kappa = A \sin(2\pi (s/\lambda - f t))` travelling from head to tail its
    phase falls along the body, :math:`\arg c_k = -2\pi s_k/\lambda + \text{const}`,
    with :math:`s_k` the arc length from the head to joint k (midway between the two
    segment centres). The slope of the phase (unwrapped along the body; least squares
    weighted by :math:`|c_k|`) gives :math:`\lambda = 2\pi/|\text{slope}|`; a negative
    slope is a head-to-tail wave (forward locomotion), a positive one tail-to-head.
    """
    owner = "undulation"
    kappa, s_joint, t, dt = _prepare(owner, phi, t_s, discard_s, segment_lengths, joints)
    if frequency_hz is None:
        f = _peak_frequency(owner, kappa, dt, band_hz)
    else:
        f = float(frequency_hz)
        if not np.isfinite(f) or f <= 0:
            raise ModwormError(f"`{owner}.frequency_hz` must be > 0; got {frequency_hz!r}.")
    w = np.hanning(kappa.shape[0])
    c = (w[:, None] * kappa * np.exp(-2j * np.pi * f * t)[:, None]).sum(axis=0)
    amp = np.abs(c)
    if amp.max() <= 0:
        raise ModwormError(f"`{owner}`: the body does not bend at {f} Hz.")
    phase = np.unwrap(np.angle(c))
    wts = amp / amp.max()
    sw = wts.sum()
    sm, pm = (wts * s_joint).sum() / sw, (wts * phase).sum() / sw
    slope = (wts * (s_joint - sm) * (phase - pm)).sum() / (wts * (s_joint - sm) ** 2).sum()
    if slope == 0:
        raise ModwormError(f"`{owner}`: the curvature is a standing wave; no wavelength.")
    lam = 2 * np.pi / abs(slope) / body_length_units
    return Undulation(
        frequency_hz=f,
        wavelength_body_lengths=float(lam),
        wave_speed_body_lengths_per_s=float(f * lam),
        direction="head_to_tail" if slope < 0 else "tail_to_head",
    )


def undulation_frequency(
    phi: ArrayLike | xr.Dataset,
    t_s: ArrayLike | None = None,
    *,
    discard_s: float = 1.0,
    band_hz: tuple[float, float] = (0.1, 5.0),
    joints: Sequence[int] | None = None,
    segment_lengths: ArrayLike | None = None,
) -> float:
    """Dominant frequency (Hz) of the body curvature; see :func:`undulation`."""
    kappa, _, t, dt = _prepare("undulation_frequency", phi, t_s, discard_s, segment_lengths, joints)
    return _peak_frequency("undulation_frequency", kappa, dt, band_hz)


def undulation_wavelength(
    phi: ArrayLike | xr.Dataset,
    t_s: ArrayLike | None = None,
    *,
    discard_s: float = 1.0,
    band_hz: tuple[float, float] = (0.1, 5.0),
    frequency_hz: float | None = None,
    joints: Sequence[int] | None = None,
    segment_lengths: ArrayLike | None = None,
    body_length_units: float = BODY_LENGTH_UNITS,
) -> float:
    """Wavelength of the body wave (body lengths) from the phase gradient of curvature.

    See :func:`undulation` for the method and parameters.
    """
    return undulation(
        phi, t_s, discard_s=discard_s, band_hz=band_hz, frequency_hz=frequency_hz,
        joints=joints, segment_lengths=segment_lengths, body_length_units=body_length_units,
    ).wavelength_body_lengths  # fmt: skip
