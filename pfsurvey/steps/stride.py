"""The walk's stride from the acceleration amplitude (Weinberg's model), for short walks.

Weinberg (Analog Devices AN-602, 2002): a step's length is ``K * (a_max - a_min)^(1/4)``,
with ``a_max - a_min`` the peak-to-peak vertical acceleration of the step and ``K`` a
constant of the phone and its carrier. Here the amplitude is that of the low-passed
accelerometer magnitude (the signal the step detector uses) between two detected steps,
and the walk's stride is ``K`` times the fourth root of its median over the walk's steps.
PF2 uses it for walks too short for PF1's walls to measure the stride
(``pf2.step_length_min_steps``); see `pfsurvey.tasks.pf2`.
"""

from __future__ import annotations

import numpy as np

from pfsurvey.steps.accel_grid import AccelGrid, accel_grid

__all__ = ["step_amplitudes", "weinberg_stride"]


def step_amplitudes(
    t_acc_ms: np.ndarray,
    acc: np.ndarray,
    t_steps_ms: np.ndarray,
    lowpass_hz: float = 3.0,
    grid: AccelGrid | None = None,
) -> np.ndarray:
    """Peak-to-peak low-passed acceleration magnitude between consecutive detected steps.

    Parameters
    ----------
    t_acc_ms, acc : (n,) int64 ms and (n, 3) m/s^2
    t_steps_ms : (k,) int64 ms, detection times, increasing
    lowpass_hz : float, Hz
        The step detector's low-pass cut-off.
    grid : AccelGrid, optional
        The accelerometer's grid (`pfsurvey.steps.accel_grid`): the detector's low-passed
        magnitude, computed once.

    Returns
    -------
    (k - 1,) float64, m/s^2 (NaN for an interval with fewer than 4 samples)
    """
    g = accel_grid(t_acc_ms, acc, grid)
    mag = g.magnitude_lowpass(lowpass_hz)
    idx = np.searchsorted(g.tg, np.asarray(t_steps_ms, np.float64))
    out = np.full(max(idx.size - 1, 0), np.nan)
    a, b = idx[:-1], idx[1:]
    full = b - a >= 4
    if full.any():
        # max and min of each mag[a:b] at once: the intervals are disjoint and in order,
        # so reduceat over the bounds [a0, b0, a1, b1, ...] reduces each even slot over
        # exactly mag[a:b] (a trailing pad keeps a bound at len(mag) a valid index)
        bounds = np.column_stack([a[full], b[full]]).ravel()
        padded = np.append(mag, 0.0)
        hi = np.maximum.reduceat(padded, bounds)[::2]
        lo = np.minimum.reduceat(padded, bounds)[::2]
        out[full] = hi - lo
    return out


def weinberg_stride(
    t_acc_ms: np.ndarray,
    acc: np.ndarray,
    t_steps_ms: np.ndarray,
    k: float,
    lowpass_hz: float = 3.0,
    min_steps: int = 5,
    grid: AccelGrid | None = None,
) -> float:
    """The walk's stride, m: ``k * median(amplitude)^(1/4)`` (`step_amplitudes`).

    NaN with fewer than ``min_steps`` measured steps or ``k <= 0``. ``grid``: the
    accelerometer's `pfsurvey.steps.accel_grid.AccelGrid`, when the caller has one.

    Examples
    --------
    A 2 Hz gait whose magnitude swings by 8 m/s^2 peak to peak (about 7.3 after the 3 Hz
    low-pass), K = 0.4:

    >>> t = np.arange(0, 20000, 10)
    >>> a = np.zeros((t.size, 3)); a[:, 2] = 9.81 + 4.0 * np.sin(2 * np.pi * 2 * t / 1000)
    >>> round(weinberg_stride(t, a, np.arange(125, 20000, 500), 0.4), 2)
    0.64
    """
    if k <= 0:
        return float("nan")
    amp = step_amplitudes(t_acc_ms, acc, t_steps_ms, lowpass_hz, grid)
    amp = amp[np.isfinite(amp)]
    if amp.size < min_steps:
        return float("nan")
    return float(k * np.median(amp) ** 0.25)
