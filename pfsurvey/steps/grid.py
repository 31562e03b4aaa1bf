"""A sensor stream on a uniform time grid, and the zero-phase low-pass filter on it.

Step detection (`pfsurvey.steps.detection`) and the shared accelerometer grid
(`pfsurvey.steps.accel_grid`) both start here.
"""

from __future__ import annotations

import numpy as np

__all__ = ["uniform_grid", "lowpass"]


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
