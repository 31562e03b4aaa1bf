"""Step detection from the raw accelerometer of a hand-held phone.

A step is a peak of the low-pass-filtered acceleration magnitude (gravity removed)
that is high and prominent enough and at least a minimum interval after the previous
step. The signal is first put on a uniform time grid at its median sample rate, so
the same parameters work at 50 Hz and 100 Hz and on logs with jittery timestamps.

Example
-------
>>> import numpy as np
>>> t = np.arange(0, 10_000, 20, dtype=np.int64)            # 10 s at 50 Hz
>>> a = np.zeros((t.size, 3)); a[:, 2] = 9.81 + 2.0 * np.sin(2 * np.pi * 1.8 * t / 1000)
>>> int(detect_steps(t, a).size) in (17, 18)
True
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pfsurvey.steps.accel_grid import AccelGrid

__all__ = ["uniform_grid", "lowpass", "step_signal", "detect_steps", "STANDARD_GRAVITY"]

STANDARD_GRAVITY = 9.80665  # m/s^2


def uniform_grid(t_ms: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Resample a sensor stream onto a uniform grid at its median sample rate.

    Parameters
    ----------
    t_ms : (n,) int64, ms, strictly increasing
    values : (n,) or (n, d) float

    Returns
    -------
    tg : (m,) float64, ms
        Grid times from ``t_ms[0]`` to ``t_ms[-1]``.
    vg : (m,) or (m, d) float64
        Linearly interpolated values.
    fs : float
        Sample rate of the grid, Hz.
    """
    t = np.asarray(t_ms, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if t.size < 2:
        return t.copy(), v.copy(), 1.0
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        raise ValueError("timestamps must be strictly increasing")
    m = int(np.floor((t[-1] - t[0]) / dt)) + 1
    tg = t[0] + dt * np.arange(m)
    if v.ndim == 1:
        vg = np.interp(tg, t, v)
    else:
        vg = np.column_stack([np.interp(tg, t, v[:, j]) for j in range(v.shape[1])])
    return tg, vg, 1000.0 / dt


def lowpass(x: np.ndarray, fs: float, cutoff_hz: float, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth low-pass along axis 0.

    Parameters
    ----------
    x : (m,) or (m, d) float, uniformly sampled at ``fs`` Hz
    fs, cutoff_hz : float, Hz

    Returns
    -------
    (m,) or (m, d) float64. A cut-off at or above Nyquist, or a signal too short to
    pad, returns the input unchanged.
    """
    x = np.asarray(x, dtype=np.float64)
    if cutoff_hz >= 0.5 * fs or x.shape[0] < 4:
        return x.copy()
    from scipy.signal import butter, sosfiltfilt  # lazy: scipy.signal costs ~0.7 s to import

    sos = butter(order, cutoff_hz, btype="low", fs=fs, output="sos")
    padlen = min(x.shape[0] - 1, 3 * (2 * sos.shape[0] + 1) * 4)
    return sosfiltfilt(sos, x, axis=0, padlen=padlen)


def step_signal(
    t_ms: np.ndarray,
    acc: np.ndarray,
    *,
    lowpass_hz: float = 3.0,
    gravity_tau_s: float = 1.0,
    grid: AccelGrid | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """The signal whose peaks are steps: filtered magnitude minus its slow baseline.

    Parameters
    ----------
    t_ms : (n,) int64, ms
    acc : (n, 3) float, m/s^2, phone frame
    lowpass_hz : float, Hz
        Cut-off of the low-pass applied to the magnitude.
    gravity_tau_s : float, s
        Time constant of the baseline (gravity plus slow drift) removed from it;
        the baseline is a low-pass at ``1 / (2 pi tau)`` Hz.
    grid : AccelGrid, optional
        This accelerometer's grid (`pfsurvey.steps.accel_grid`), to share its signals.

    Returns
    -------
    tg : (m,) float64, ms, uniform grid
    sig : (m,) float64, m/s^2
    fs : float, Hz
    """
    from pfsurvey.steps.accel_grid import accel_grid  # it imports this module

    g = accel_grid(t_ms, acc, grid)
    smooth = g.magnitude_lowpass(lowpass_hz)
    base = g.magnitude_lowpass(1.0 / (2.0 * np.pi * gravity_tau_s))
    return g.tg, smooth - base, g.fs


def detect_steps(
    t_ms: np.ndarray,
    acc: np.ndarray,
    *,
    lowpass_hz: float = 3.0,
    min_step_interval_s: float = 0.3,
    min_peak_height_ms2: float = 0.6,
    min_prominence_ms2: float = 0.5,
    gravity_tau_s: float = 1.0,
    grid: AccelGrid | None = None,
) -> np.ndarray:
    """Detect steps in a hand-held phone's accelerometer stream.

    Parameters
    ----------
    t_ms : (n,) int64, ms, strictly increasing
    acc : (n, 3) float, m/s^2, phone frame
    lowpass_hz : float, Hz
        Low-pass cut-off of the acceleration magnitude.
    min_step_interval_s : float, s
        Minimum time between two steps.
    min_peak_height_ms2 : float, m/s^2
        Minimum height of a peak above the slow baseline (about gravity).
    min_prominence_ms2 : float, m/s^2
        Minimum prominence of a peak.
    gravity_tau_s : float, s
        Time constant of the baseline.
    grid : AccelGrid, optional
        This accelerometer's grid (`pfsurvey.steps.accel_grid`), to share its signals.

    Returns
    -------
    (k,) int64, ms
        Step times (on the input clock), increasing.
    """
    t_ms = np.asarray(t_ms)
    if t_ms.size < 4:
        return np.zeros(0, dtype=np.int64)
    tg, sig, fs = step_signal(
        t_ms, acc, lowpass_hz=lowpass_hz, gravity_tau_s=gravity_tau_s, grid=grid
    )
    distance = max(1, int(round(min_step_interval_s * fs)))
    from scipy.signal import find_peaks

    peaks, _ = find_peaks(
        sig, height=min_peak_height_ms2, distance=distance, prominence=min_prominence_ms2
    )
    return np.round(tg[peaks]).astype(np.int64)
