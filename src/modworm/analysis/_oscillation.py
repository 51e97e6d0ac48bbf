"""Oscillation period and propagation direction of motor-neuron activity (docs/equations.md §9).

The paper reads two things off the ventral-cord motor neurons (Fig. 3C, 3G, 6A):
the period of their membrane-potential oscillation (about 1.8 s for the constant
forward stimulus, 3.4 s for the backward one) and the direction in which the
activity travels along the body when the neurons are ordered by soma position
(anterior → posterior during forward locomotion, posterior → anterior backward).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from modworm._errors import ModwormError
from modworm.analysis._inputs import check_time, delta_v
from modworm.analysis._motor_phase import (
    _class_members,
    _class_phases,
    _fit_phase,
    _motor_columns,
)

__all__ = [
    "MotorWave",
    "Oscillation",
    "motor_wave",
    "motor_wave_windows",
    "oscillation_period",
]

#: Transient dropped from the start of a run by default (s, docs/equations.md §2).
DEFAULT_TRANSIENT_S = 1.0

#: Candidate class pairs of :func:`motor_wave` with ``classes="auto"``: the B type
#: (forward) and the A type (backward) of the ventral nerve cord.
AUTO_CLASSES = (("DB", "VB"), ("DA", "VA"))

#: Least power of a spectral peak, as a fraction of the largest power in the band.
MIN_SPECTRAL_PEAK = 0.05

PeriodMethod = Literal["auto", "autocorrelation", "spectrum"]
WaveDirection = Literal["A->P", "P->A", "none"]


@dataclasses.dataclass(frozen=True)
class Oscillation:
    """Result of :func:`oscillation_period`.

    Attributes
    ----------
    period_s:
        The period (s): :attr:`period_autocorrelation_s` when the autocorrelation has
        a peak, else :attr:`period_spectrum_s` (``method="auto"``).
    frequency_hz:
        1 / :attr:`period_s` (Hz).
    method:
        ``"autocorrelation"`` or ``"spectrum"``: which estimate :attr:`period_s` is.
    period_autocorrelation_s:
        Lag of the highest autocorrelation peak (s), NaN if there is none above
        ``min_autocorrelation``.
    period_spectrum_s:
        1 / the frequency of the power-spectrum peak (s), NaN if the band is empty.
    autocorrelation:
        Normalised autocorrelation at :attr:`period_autocorrelation_s` (≤ 1; about
        1 − period/window for a clean sine), NaN without a peak.
    rms:
        Root mean square of the (mean-removed) signal over the window, in the
        signal's unit (mV for ΔV).
    decay_ratio:
        rms of the second half of the window over that of the first half: ≈ 1 for a
        sustained oscillation, ≪ 1 for one dying out.
    t0_s, t1_s:
        The window analysed (s).
    """

    period_s: float
    frequency_hz: float
    method: str
    period_autocorrelation_s: float
    period_spectrum_s: float
    autocorrelation: float
    rms: float
    decay_ratio: float
    t0_s: float
    t1_s: float

    def summary(self) -> dict:
        """JSON-ready numbers."""
        return {k: _jsonable(v) for k, v in dataclasses.asdict(self).items()}


@dataclasses.dataclass(frozen=True)
class MotorWave:
    """Result of :func:`motor_wave`.

    Attributes
    ----------
    direction:
        ``"A->P"`` (activity travels head → tail: forward locomotion), ``"P->A"``
        (tail → head: backward) or ``"none"`` (no consistent phase gradient: the fit's
        :attr:`r_squared` is below ``min_r_squared``).
    oscillation:
        Period of the analysed neurons (:class:`Oscillation`).
    classes:
        The neuron classes analysed (e.g. ``("DB", "VB")``).
    neurons, neuron_class, position_um:
        The neurons, head first by soma position (µm, head ≈ −270), and each one's
        class.
    amplitude_mV:
        |Fourier coefficient| of each neuron's ΔV at the oscillation frequency, as an
        amplitude (mV).
    phase_rad:
        Phase of each neuron at that frequency (rad), unwrapped along the body within
        its class; NaN for neurons left out of the fit (amplitude below
        ``min_amplitude_fraction`` of their class's largest).
    phase_slope_rad_per_mm:
        Slope of phase against soma position shared by the classes (each class has
        its own offset; least squares weighted by amplitude). Negative: the posterior
        neurons lag, A→P.
    lag_s:
        Time by which the activity at the most posterior analysed soma lags that at the
        most anterior one: −slope · span / (2π f). > 0 for A→P.
    wave_speed_mm_per_s:
        Speed of the activity wave along the body, 2π f / |slope| (mm/s).
    r_squared:
        Weighted R² of the phase fit about the class means: how much of the phase
        differences within a class the travelling wave explains (1 = a perfect wave).
    time_s, delta_v_mV:
        The window's times (s) and ΔV of :attr:`neurons` (time × neuron, mV), for
        plots.
    """

    direction: WaveDirection
    oscillation: Oscillation
    classes: tuple[str, ...]
    neurons: tuple[str, ...]
    neuron_class: tuple[str, ...]
    position_um: np.ndarray
    amplitude_mV: np.ndarray
    phase_rad: np.ndarray
    phase_slope_rad_per_mm: float
    lag_s: float
    wave_speed_mm_per_s: float
    r_squared: float
    time_s: np.ndarray
    delta_v_mV: np.ndarray

    @property
    def period_s(self) -> float:
        """The oscillation period (s)."""
        return self.oscillation.period_s

    def summary(self) -> dict:
        """JSON-ready numbers (without the traces)."""
        return {
            "direction": self.direction,
            "classes": list(self.classes),
            "period_s": _jsonable(self.period_s),
            "frequency_hz": _jsonable(self.oscillation.frequency_hz),
            "lag_s": _jsonable(self.lag_s),
            "phase_slope_rad_per_mm": _jsonable(self.phase_slope_rad_per_mm),
            "wave_speed_mm_per_s": _jsonable(self.wave_speed_mm_per_s),
            "r_squared": _jsonable(self.r_squared),
            "oscillation": self.oscillation.summary(),
            "neurons": list(self.neurons),
            "position_um": [_jsonable(p) for p in self.position_um],
            "amplitude_mV": [_jsonable(a) for a in self.amplitude_mV],
            "phase_rad": [_jsonable(p) for p in self.phase_rad],
        }


def _jsonable(v):
    if isinstance(v, (np.floating, float)):
        return None if not np.isfinite(v) else float(v)
    if isinstance(v, np.integer):
        return int(v)
    return v


def _window(owner, t, t0_s, t1_s):
    lo = t[0] + DEFAULT_TRANSIENT_S if t0_s is None else float(t0_s)
    hi = t[-1] if t1_s is None else float(t1_s)
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo >= hi:
        raise ModwormError(f"`{owner}`: the window needs t0_s < t1_s; got [{lo}, {hi}] s.")
    keep = (t >= lo - 1e-9) & (t <= hi + 1e-9)
    if keep.sum() < 8:
        raise ModwormError(
            f"`{owner}`: the window [{lo:g}, {hi:g}] s holds {int(keep.sum())} frames (the run "
            f"covers [{t[0]:g}, {t[-1]:g}] s); give a longer run or window."
        )
    tw = t[keep]
    dt = np.diff(tw)
    if np.ptp(dt) > 1e-6 * dt.mean():
        raise ModwormError(f"`{owner}` needs frames on a regular time grid; the steps vary.")
    return keep, float(dt.mean())


def _detrend(x):
    """Remove each column's least-squares line (mean and drift)."""
    n = x.shape[0]
    s = np.linspace(-1.0, 1.0, n)
    x = x - x.mean(axis=0)
    return x - np.outer(s, (s @ x) / (s @ s))


def _autocorrelation_period(x, dt, band_hz, min_ac):
    """(lag of the highest autocorrelation peak, its height); NaNs without one."""
    n = x.shape[0]
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    spec = np.fft.rfft(x, n=nfft, axis=0)
    ac = np.fft.irfft((np.abs(spec) ** 2).sum(axis=1), n=nfft)[:n]  # biased, summed
    if ac[0] <= 0:
        return np.nan, np.nan
    ac = ac / ac[0]
    lo_lag = max(1, int(np.floor(1.0 / (band_hz[1] * dt))))
    hi_lag = min(n // 2, int(np.ceil(1.0 / (band_hz[0] * dt))) if band_hz[0] > 0 else n // 2)
    best, best_i = -np.inf, -1
    for i in range(max(lo_lag, 1), min(hi_lag, n - 2) + 1):
        if ac[i] > ac[i - 1] and ac[i] >= ac[i + 1] and ac[i] > best:
            best, best_i = ac[i], i
    if best_i < 0 or best < min_ac:
        return np.nan, np.nan
    a, b, c = ac[best_i - 1 : best_i + 2]
    den = a - 2 * b + c
    shift = float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) if den != 0 else 0.0
    return (best_i + shift) * dt, float(b - 0.25 * (a - c) * shift)


def _spectral_period(x, dt, band_hz):
    """1 / the frequency of the highest local maximum of the power spectrum in the band."""
    n = x.shape[0]
    w = np.hanning(n)
    nfft = max((1 << int(np.ceil(np.log2(n)))) * 16, 4096)
    power = (np.abs(np.fft.rfft(x * w[:, None], n=nfft, axis=0)) ** 2).sum(axis=1)
    f = np.fft.rfftfreq(nfft, dt)
    sel = np.flatnonzero((f >= band_hz[0]) & (f <= band_hz[1]))
    sel = sel[(sel > 0) & (sel < f.size - 1)]
    peaks = sel[(power[sel] > power[sel - 1]) & (power[sel] >= power[sel + 1])]
    # a peak must stand out of the window's side lobes (Hann: -31 dB) of what lies in
    # the band: at least 5 % of the band's largest power
    if sel.size:
        peaks = peaks[power[peaks] >= MIN_SPECTRAL_PEAK * power[sel].max()]
    if peaks.size == 0 or power[peaks].max() <= 0:
        return np.nan
    i = peaks[np.argmax(power[peaks])]
    a, b, c = np.log(power[i - 1 : i + 2] + 1e-300)
    den = a - 2 * b + c
    shift = float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) if den != 0 else 0.0
    return float(1.0 / (f[i] + shift * (f[1] - f[0])))


def _oscillation(owner, x, tw, dt, band_hz, method, min_autocorrelation):
    lo, hi = (float(b) for b in band_hz)
    if not (0 <= lo < hi):
        raise ModwormError(
            f"`{owner}.band_hz` must be (low, high) with 0 <= low < high; got {band_hz!r}."
        )
    if method not in ("auto", "autocorrelation", "spectrum"):
        raise ModwormError(
            f"`{owner}.method` must be 'auto', 'autocorrelation' or 'spectrum'; got {method!r}."
        )
    xd = _detrend(x)
    rms = float(np.sqrt(np.mean(xd**2)))
    if rms == 0:
        raise ModwormError(f"`{owner}`: the signal is constant over the window; no oscillation.")
    half = xd.shape[0] // 2
    decay = float(np.sqrt(np.mean(xd[half:] ** 2)) / max(np.sqrt(np.mean(xd[:half] ** 2)), 1e-300))
    p_ac, ac = _autocorrelation_period(xd, dt, (lo, hi), float(min_autocorrelation))
    p_sp = _spectral_period(xd, dt, (lo, hi))
    if method == "spectrum" or (method == "auto" and not np.isfinite(p_ac)):
        period, used = p_sp, "spectrum"
    else:
        period, used = p_ac, "autocorrelation"
    if not np.isfinite(period):
        raise ModwormError(
            f"`{owner}`: no oscillation found in the band {band_hz} Hz over "
            f"[{tw[0]:g}, {tw[-1]:g}] s (no autocorrelation peak above {min_autocorrelation} "
            "and no spectral peak); the window may hold fewer than two periods."
        )
    return Oscillation(
        period_s=float(period),
        frequency_hz=float(1.0 / period),
        method=used,
        period_autocorrelation_s=float(p_ac),
        period_spectrum_s=float(p_sp),
        autocorrelation=float(ac),
        rms=rms,
        decay_ratio=decay,
        t0_s=float(tw[0]),
        t1_s=float(tw[-1]),
    )


def oscillation_period(
    x: ArrayLike,
    t_s: ArrayLike,
    *,
    t0_s: float | None = None,
    t1_s: float | None = None,
    band_hz: tuple[float, float] = (0.1, 5.0),
    method: PeriodMethod = "auto",
    min_autocorrelation: float = 0.2,
) -> Oscillation:
    r"""Period of an oscillating signal (or of several channels together).

    Parameters
    ----------
    x:
        Samples (T,) or (T, n) (time first; channels are pooled), any unit.
    t_s:
        Frame times (s), a regular grid.
    t0_s, t1_s:
        Window (s, ends included); default from 1 s after the first frame (the
        transient of docs/equations.md §2) to the end.
    band_hz:
        Frequencies considered (Hz), default (0.1, 5): periods of 0.2–10 s; the
        autocorrelation is searched up to half the window.
    method:
        ``"auto"`` (default): the autocorrelation estimate, or the spectral one when
        the autocorrelation has no peak; or force one of them.
    min_autocorrelation:
        Least normalised autocorrelation a peak must reach (default 0.2).

    Returns
    -------
    Oscillation

    Notes
    -----
    Each channel's mean and linear drift are removed. *Autocorrelation*: the biased
    estimate :math:`r(\tau) = \sum_c\sum_t x_c(t)x_c(t+\tau) / \sum_c\sum_t x_c(t)^2`,
    whose highest local maximum at lags :math:`1/f_{hi} \le \tau \le
    \min(1/f_{lo}, T_w/2)` (refined by a parabola) is the period. The bias (a factor
    :math:`1-\tau/T_w`) makes the fundamental beat its multiples, and a cusp-shaped
    wave whose harmonics dominate the spectrum still gives the right period.
    *Spectrum*: the highest local maximum of the summed Hann-windowed, zero-padded
    power spectrum inside the band (a spectrum falling across the whole band has no
    peak), refined by a parabola through the log power (as :func:`undulation`).
    """
    owner = "oscillation_period"
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ModwormError(f"`{owner}`: x must have shape (T,) or (T, n); got {a.shape}.")
    if not np.all(np.isfinite(a)):
        raise ModwormError(f"`{owner}`: x has non-finite values; analyse the finite part.")
    t = check_time(owner, t_s, a.shape[0])
    keep, dt = _window(owner, t, t0_s, t1_s)
    return _oscillation(owner, a[keep], t[keep], dt, band_hz, method, min_autocorrelation)


def _resolve_classes(owner, classes, dv, names):
    if isinstance(classes, str) and classes != "auto":
        classes = [c.strip() for c in classes.split(",") if c.strip()]
    if classes == "auto":
        best, best_var = None, -1.0
        for pair in AUTO_CLASSES:
            cols = [i for c in pair for i in _class_members(names, c)]
            if cols:
                var = float(np.var(dv[:, cols], axis=0).sum())
                if var > best_var:
                    best, best_var = pair, var
        if best is None:
            raise ModwormError(
                f"`{owner}`: the run has none of the DB/VB/DA/VA motor neurons; give `classes`."
            )
        return tuple(best)
    classes = tuple(str(c) for c in classes)
    if not classes:
        raise ModwormError(f"`{owner}.classes` is empty; give e.g. ('DB', 'VB').")
    return classes


def motor_wave(
    V: ArrayLike | xr.Dataset,
    Vth: ArrayLike | None = None,
    t_s: ArrayLike | None = None,
    *,
    neuron_names: Sequence[str] | None = None,
    classes: str | Sequence[str] = "auto",
    t0_s: float | None = None,
    t1_s: float | None = None,
    band_hz: tuple[float, float] = (0.1, 5.0),
    frequency_hz: float | None = None,
    method: PeriodMethod = "auto",
    positions_um: Mapping[str, float] | None = None,
    min_amplitude_fraction: float = 0.1,
    min_r_squared: float = 0.5,
) -> MotorWave:
    r"""Period and direction of the activity wave along a motor-neuron class.

    Parameters
    ----------
    V, Vth, t_s:
        Voltages and resting potentials (time × neurons, mV) and frame times (s,
        regular grid), or a result Dataset with ``V``, ``Vth`` (neuron names from its
        ``neuron`` coordinate). ``Vth=None`` means ``V`` is already ΔV.
    neuron_names:
        Names of the columns of ``V`` (arrays only).
    classes:
        Neuron classes whose numbered members are analysed together (``"DB"`` →
        ``DB01 … DB07``), e.g. ``("DB", "VB")`` or ``"DA,VA"``. ``"auto"`` (default)
        takes whichever of (DB, VB) and (DA, VA) has the larger ΔV variance in the
        window: the B type leads forward locomotion, the A type backward (Fig. 3B/F).
    t0_s, t1_s:
        Window (s); default from 1 s after the start to the end.
    band_hz, method:
        As in :func:`oscillation_period`.
    frequency_hz:
        Use this frequency for the phases instead of the measured one.
    positions_um:
        Soma position of each neuron (name → µm, head negative); default the
        catalogue's (``modworm.data.catalogue().position_um``).
    min_amplitude_fraction:
        Neurons whose amplitude is below this fraction of their class's largest are
        left out of the phase fit (their phase is noise), default 0.1.
    min_r_squared:
        Below this fit quality the direction is ``"none"`` (default 0.5).

    Returns
    -------
    MotorWave

    Notes
    -----
    The period is :func:`oscillation_period` of the neurons' ΔV pooled. At its
    frequency :math:`f` each neuron has the complex amplitude
    :math:`c_i = \sum_n w_n \Delta V_i(t_n) e^{-2\pi i f t_n}` (Hann window
    :math:`w`, mean and drift removed). For activity that reaches neuron i a delay
    :math:`\tau_i` later, :math:`\arg c_i = -2\pi f\tau_i + \text{const}`, so a phase
    falling with the soma position :math:`p_i` is a wave travelling head → tail
    (A→P). Within each class the phases are unwrapped in position order and fitted
    as :math:`\arg c_i = a_{\text{class}} + b\,p_i` (weights :math:`|c_i|`); dorsal and
    ventral classes oscillate in antiphase, hence one offset per class and one shared
    slope :math:`b`. Direction: A→P if :math:`b<0`, P→A if :math:`b>0`.
    """
    owner = "motor_wave"
    dv, t, names, _ = delta_v(owner, V, Vth, t_s, neuron_names)
    if names is None:
        raise ModwormError(f"`{owner}` needs the neuron names (`neuron_names` or a Dataset).")
    keep, dt = _window(owner, t, t0_s, t1_s)
    dv, tw = dv[keep], t[keep]
    cls = _resolve_classes(owner, classes, dv, names)
    cols, cls_of, pos = _motor_columns(owner, cls, names, positions_um)
    x = dv[:, cols]
    osc = _oscillation(owner, x, tw, dt, band_hz, method, 0.2)
    f = osc.frequency_hz if frequency_hz is None else float(frequency_hz)
    if not np.isfinite(f) or f <= 0:
        raise ModwormError(f"`{owner}.frequency_hz` must be > 0; got {frequency_hz!r}.")
    xd = _detrend(x)
    w = np.hanning(xd.shape[0])
    c = (w[:, None] * xd * np.exp(-2j * np.pi * f * tw)[:, None]).sum(axis=0)
    amp = 2.0 * np.abs(c) / w.sum()
    phase, used = _class_phases(c, amp, cls, cls_of, min_amplitude_fraction)
    slope, r2, lag, speed = np.nan, 0.0, np.nan, np.nan
    n_cls_used = len({cls_of[i] for i in np.flatnonzero(used)})
    if used.sum() >= n_cls_used + 2:
        ci = np.array([cls.index(cls_of[i]) for i in np.flatnonzero(used)])
        slope, r2 = _fit_phase(phase[used], pos[used] / 1000.0, amp[used], ci, len(cls))
        span_mm = (pos[used].max() - pos[used].min()) / 1000.0
        lag = -slope * span_mm / (2 * np.pi * f)
        speed = 2 * np.pi * f / abs(slope) if slope != 0 else np.inf
    if not np.isfinite(slope) or r2 < min_r_squared or slope == 0:
        direction: WaveDirection = "none"
    else:
        direction = "A->P" if slope < 0 else "P->A"
    return MotorWave(
        direction=direction,
        oscillation=osc,
        classes=cls,
        neurons=tuple(names[i] for i in cols),
        neuron_class=tuple(cls_of),
        position_um=pos,
        amplitude_mV=amp,
        phase_rad=phase,
        phase_slope_rad_per_mm=float(slope),
        lag_s=float(lag),
        wave_speed_mm_per_s=float(speed),
        r_squared=float(r2),
        time_s=tw,
        delta_v_mV=x,
    )


def motor_wave_windows(
    V: ArrayLike | xr.Dataset,
    Vth: ArrayLike | None = None,
    t_s: ArrayLike | None = None,
    *,
    window_s: float = 4.0,
    step_s: float = 1.0,
    t0_s: float | None = None,
    t1_s: float | None = None,
    **kwargs,
) -> tuple[MotorWave, ...]:
    """:func:`motor_wave` over sliding windows, e.g. to see the wave turn at a reversal.

    Parameters
    ----------
    V, Vth, t_s:
        As in :func:`motor_wave`.
    window_s, step_s:
        Window length and step (s), default 4 and 1.
    t0_s, t1_s:
        Span covered (s); default from 1 s after the start to the end.
    **kwargs:
        Passed to :func:`motor_wave` (``classes``, ``band_hz``, …). Give fixed
        ``classes`` (e.g. ``("DB",)``) to follow one class through a reversal.

    Returns
    -------
    tuple of MotorWave
        One per window ``[t0_s + k·step_s, t0_s + k·step_s + window_s]``; windows in
        which no oscillation is found are skipped.
    """
    owner = "motor_wave_windows"
    if isinstance(V, xr.Dataset):
        t = np.asarray(V["time"].values, dtype=np.float64)
    else:
        t = np.asarray(t_s, dtype=np.float64)
    if not (np.isfinite(window_s) and window_s > 0 and np.isfinite(step_s) and step_s > 0):
        raise ModwormError(f"`{owner}`: window_s and step_s must be > 0 (s).")
    lo = t[0] + DEFAULT_TRANSIENT_S if t0_s is None else float(t0_s)
    hi = t[-1] if t1_s is None else float(t1_s)
    out = []
    start = lo
    while start + window_s <= hi + 1e-9:
        try:
            out.append(motor_wave(V, Vth, t_s, t0_s=start, t1_s=start + window_s, **kwargs))
        except ModwormError as e:
            if "no oscillation" not in str(e):
                raise
        start += step_s
    return tuple(out)
