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

from pfsurvey.steps.detection import lowpass, uniform_grid

__all__ = ["step_amplitudes", "weinberg_stride"]


def step_amplitudes(
    t_acc_ms: np.ndarray, acc: np.ndarray, t_steps_ms: np.ndarray, lowpass_hz: float = 3.0
) -> np.ndarray:
    """Peak-to-peak low-passed acceleration magnitude between consecutive detected steps.

    Parameters
    ----------
    t_acc_ms, acc : (n,) int64 ms and (n, 3) m/s^2
    t_steps_ms : (k,) int64 ms, detection times, increasing
    lowpass_hz : float, Hz
        The step detector's low-pass cut-off.

    Returns
    -------
    (k - 1,) float64, m/s^2 (NaN for an interval with fewer than 4 samples)
    """
    tg, ag, fs = uniform_grid(t_acc_ms, np.asarray(acc, np.float64).reshape(-1, 3))
    mag = lowpass(np.sqrt((ag * ag).sum(axis=1)), fs, lowpass_hz)
    idx = np.searchsorted(tg, np.asarray(t_steps_ms, np.float64))
    out = np.full(max(idx.size - 1, 0), np.nan)
    for i, (a, b) in enumerate(zip(idx[:-1], idx[1:])):
        if b - a >= 4:
            seg = mag[a:b]
            out[i] = seg.max() - seg.min()
    return out


def weinberg_stride(
    t_acc_ms: np.ndarray,
    acc: np.ndarray,
    t_steps_ms: np.ndarray,
    k: float,
    lowpass_hz: float = 3.0,
    min_steps: int = 5,
) -> float:
    """The walk's stride, m: ``k * median(amplitude)^(1/4)`` (`step_amplitudes`).

    NaN with fewer than ``min_steps`` measured steps or ``k <= 0``.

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
    amp = step_amplitudes(t_acc_ms, acc, t_steps_ms, lowpass_hz)
    amp = amp[np.isfinite(amp)]
    if amp.size < min_steps:
        return float("nan")
    return float(k * np.median(amp) ** 0.25)
