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

import numpy as np

from pfsurvey.steps.accel_grid import AccelGrid, accel_grid
from pfsurvey.steps.grid import lowpass, uniform_grid

__all__ = ["uniform_grid", "lowpass", "step_signal", "detect_steps", "STANDARD_GRAVITY"]


STANDARD_GRAVITY = 9.80665  # m/s^2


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
