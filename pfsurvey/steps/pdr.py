"""Pedestrian dead reckoning: heading change per step from the gyroscope, and the track.

The heading change is the rotation rate about the gravity direction (the "up" axis),
integrated over time. Gravity is estimated from the accelerometer by a slow low-pass
(time constant ``gravity_tau_s``), so a phone held slightly tilted (not exactly flat)
still gives the turn rate about the vertical rather than about its own z axis.

Conventions: heading 0 = +x (east), counter-clockwise positive, rad. On a phone at
rest the accelerometer reads +g along "up"; a counter-clockwise turn seen from above
is a positive rotation about "up" (right-hand rule), so ``yaw_rate = gyro . up``.

The step table (`pdr_table`) has one leading row for the start: row 0 is step 0 at the
first IMU time at the start position with ``dtheta_rad = 0``; row i >= 1 is the i-th
detected step. ``dtheta_rad[i]`` is the heading change from the time of row i-1 to the
time of row i, ``heading_rad[i]`` the heading of the displacement from row i-1 to row i
(``heading_rad[0]`` is the start heading), and ``x_m, y_m`` the PDR position after it.

Times (ours). A detected step is an acceleration peak, which comes at a heel strike: a
walker who starts from standing has moved half a step at the first heel strike, and each
step's end point is passed between two heel strikes. So ``t_event_ms`` is the detection
time, while ``t_ms`` (the time the position of the row is reached, which every later stage
uses) lags it by ``position_lag_steps`` of the step interval (the interval to the next
step, at most the walk's median interval; 0 gives the detection times, as in the paper).
Heading changes are integrated between detection times.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pfsurvey.steps.accel_grid import AccelGrid, accel_grid
from pfsurvey.steps.detection import detect_steps
from pfsurvey.steps.vec3 import columns, dot3

__all__ = [
    "up_vector",
    "yaw_rate",
    "rest_mask",
    "rest_bias",
    "cumulative_yaw",
    "step_dtheta",
    "pdr_track",
    "pdr_table",
    "STEP_COLUMNS",
]

STEP_COLUMNS = ["step", "t_ms", "dtheta_rad", "heading_rad", "x_m", "y_m", "t_event_ms"]


def position_times(rows_t_ms: np.ndarray, lag_steps: float) -> np.ndarray:
    """Times at which the step table's positions are reached.

    Parameters
    ----------
    rows_t_ms : (n,) int64, ms
        Row 0 (the start) then the detection time of each step, increasing.
    lag_steps : float in [0, 1)
        Lag behind the detection, as a fraction of the interval to the next step (capped
        at the median step interval; the last step uses the median).

    Returns
    -------
    (n,) int64, ms, strictly increasing; row 0 unchanged.
    """
    t = np.asarray(rows_t_ms, dtype=np.int64)
    if not 0.0 <= lag_steps < 1.0:
        raise ValueError(f"position_lag_steps must be in [0, 1), got {lag_steps}")
    if lag_steps == 0.0 or t.size < 3:
        return t.copy()
    ev = t[1:].astype(np.float64)
    gaps = np.diff(ev)
    typical = float(np.median(gaps))
    nxt = np.append(np.minimum(gaps, typical), typical)
    out = t.copy()
    # integer ms and lag < 1 keep the order: floor(ev[i] + lag * gap) < ev[i + 1]
    out[1:] = np.floor(ev + lag_steps * nxt).astype(np.int64)
    return out


def up_vector(
    t_acc_ms: np.ndarray,
    acc: np.ndarray,
    t_out_ms: np.ndarray,
    gravity_tau_s: float = 1.0,
    grid: AccelGrid | None = None,
) -> np.ndarray:
    """Unit "up" direction in the phone frame, from the low-passed accelerometer.

    Parameters
    ----------
    t_acc_ms : (n,) int64, ms
    acc : (n, 3) float, m/s^2, phone frame
    t_out_ms : (m,) times to evaluate at, ms (clamped to the accelerometer's span)
    gravity_tau_s : float, s
        Low-pass time constant; cut-off ``1 / (2 pi tau)`` Hz.
    grid : AccelGrid, optional
        This accelerometer's grid (`pfsurvey.steps.accel_grid`): its gravity estimate is
        computed once for every caller.

    Returns
    -------
    (m, 3) float64, unit vectors
    """
    return accel_grid(t_acc_ms, acc, grid).up_at(t_out_ms, gravity_tau_s)


def yaw_rate(
    t_acc_ms, acc, t_gyr_ms, gyr, gravity_tau_s: float = 1.0, grid: AccelGrid | None = None
) -> np.ndarray:
    """Turn rate about the vertical at each gyroscope sample.

    Parameters
    ----------
    t_acc_ms, acc : accelerometer, (n,) ms and (n, 3) m/s^2
    t_gyr_ms, gyr : gyroscope, (m,) ms and (m, 3) rad/s
    gravity_tau_s : float, s
    grid : AccelGrid, optional
        The accelerometer's grid (`up_vector`).

    Returns
    -------
    (m,) float64, rad/s, counter-clockwise positive seen from above
    """
    up = accel_grid(t_acc_ms, acc, grid).up_columns_at(t_gyr_ms, gravity_tau_s)
    return dot3(columns(gyr), up)


def rest_mask(
    t_acc_ms,
    acc,
    t_out_ms,
    *,
    window_s: float = 1.0,
    accel_std_ms2: float = 0.3,
    min_rest_s: float = 1.0,
    grid: AccelGrid | None = None,
) -> np.ndarray:
    """Times at which the surveyor stands still: the accelerometer magnitude is quiet.

    Parameters
    ----------
    t_acc_ms, acc : (n,) ms and (n, 3) m/s^2
    t_out_ms : (m,) ms, times to classify
    window_s : float, s
        Width of the moving standard deviation of the magnitude.
    accel_std_ms2 : float, m/s^2
        Quiet when that standard deviation is below this.
    min_rest_s : float, s
        Shorter quiet runs are ignored (pauses between two steps).
    grid : AccelGrid, optional
        The accelerometer's grid (`pfsurvey.steps.accel_grid`).

    Returns
    -------
    (m,) bool
    """
    from scipy.ndimage import uniform_filter1d

    g = accel_grid(t_acc_ms, acc, grid)
    tg, fs, mag = g.tg, g.fs, g.magnitude
    w = max(3, int(round(window_s * fs)))
    mean = uniform_filter1d(mag, w, mode="nearest")
    var = uniform_filter1d(mag * mag, w, mode="nearest") - mean * mean
    quiet = var < accel_std_ms2**2
    edges = np.diff(np.concatenate([[0], quiet.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    keep = np.zeros_like(quiet)
    for a, b in zip(starts, ends):
        if (b - a) / fs >= min_rest_s:
            keep[a:b] = True
    return np.interp(np.asarray(t_out_ms, dtype=np.float64), tg, keep.astype(float)) > 0.999


def rest_bias(rate: np.ndarray, rest: np.ndarray, max_rate_rads: float = 0.05) -> float:
    """Gyroscope bias about the vertical: the mean turn rate while at rest (rad/s).

    Samples turning faster than ``max_rate_rads`` (the surveyor turning on the spot) are
    left out; 0 when no rest sample remains.
    """
    rate = np.asarray(rate, dtype=np.float64)
    sel = np.asarray(rest, dtype=bool) & (np.abs(rate) < max_rate_rads)
    return float(rate[sel].mean()) if sel.sum() >= 10 else 0.0


def cumulative_yaw(t_gyr_ms: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """Trapezoidal integral of ``rate`` (rad/s) over time; (m,) rad, 0 at the first sample."""
    t = np.asarray(t_gyr_ms, dtype=np.float64) / 1000.0
    rate = np.asarray(rate, dtype=np.float64)
    out = np.zeros(t.size)
    if t.size > 1:
        out[1:] = np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))
    return out


def step_dtheta(t_rows_ms: np.ndarray, t_gyr_ms: np.ndarray, yaw_cum: np.ndarray) -> np.ndarray:
    """Heading change between consecutive row times.

    Parameters
    ----------
    t_rows_ms : (k,) ms, increasing (row 0 = the start)
    t_gyr_ms, yaw_cum : (m,) ms and (m,) rad from `cumulative_yaw`

    Returns
    -------
    (k,) float64, rad; element 0 is 0.
    """
    yaw = np.interp(
        np.asarray(t_rows_ms, dtype=np.float64), np.asarray(t_gyr_ms, dtype=np.float64), yaw_cum
    )
    d = np.zeros(yaw.size)
    d[1:] = np.diff(yaw)
    return d


def pdr_track(
    dtheta: np.ndarray,
    step_length_m: float = 0.75,
    x0: float = 0.0,
    y0: float = 0.0,
    heading0: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dead-reckoned positions from per-step heading changes.

    Parameters
    ----------
    dtheta : (k,) rad; element 0 (the start row) is ignored
    step_length_m : float, m
    x0, y0 : float, m, start position
    heading0 : float, rad, start heading

    Returns
    -------
    x, y, heading : (k,) float64 (m, m, rad); row 0 is the start.
    """
    dtheta = np.asarray(dtheta, dtype=np.float64).copy()
    dtheta[:1] = 0.0
    heading = heading0 + np.cumsum(dtheta)
    dx = step_length_m * np.cos(heading)
    dy = step_length_m * np.sin(heading)
    dx[:1] = 0.0
    dy[:1] = 0.0
    return x0 + np.cumsum(dx), y0 + np.cumsum(dy), heading


def pdr_table(
    t_acc_ms,
    acc,
    t_gyr_ms,
    gyr,
    *,
    step_length_m: float = 0.75,
    lowpass_hz: float = 3.0,
    min_step_interval_s: float = 0.3,
    min_peak_height_ms2: float = 0.6,
    min_prominence_ms2: float = 0.5,
    gravity_tau_s: float = 1.0,
    x0: float = 0.0,
    y0: float = 0.0,
    heading0: float | None = None,
    gyro_bias_at_rest: bool = False,
    rest_accel_std_ms2: float = 0.3,
    rest_min_s: float = 1.0,
    position_lag_steps: float = 0.0,
    grid: AccelGrid | None = None,
) -> pd.DataFrame:
    """Detect steps and dead-reckon: the step table (see the module docstring).

    Parameters
    ----------
    t_acc_ms, acc : (n,) int64 ms and (n, 3) m/s^2
    t_gyr_ms, gyr : (m,) int64 ms and (m, 3) rad/s
    step_length_m : float, m
    lowpass_hz, min_step_interval_s, min_peak_height_ms2, min_prominence_ms2, gravity_tau_s
        Passed to `detect_steps` (and ``gravity_tau_s`` to `yaw_rate`).
    x0, y0 : float, m, start position
    heading0 : float or None, rad
        Start heading; None (unknown) dead-reckons from heading 0.
    gyro_bias_at_rest : bool
        Subtract the turn-rate bias measured while standing still (`rest_mask`,
        `rest_bias` with ``rest_accel_std_ms2`` and ``rest_min_s``).
    position_lag_steps : float
        `position_times`: how far ``t_ms`` lags the detection ``t_event_ms``.
    grid : AccelGrid, optional
        The accelerometer's grid (`pfsurvey.steps.accel_grid`), shared by the detection,
        the yaw rate and the rest mask (and by the caller's compass and stride); built
        here when not given.

    Returns
    -------
    DataFrame with columns `STEP_COLUMNS`: step int64, t_ms int64, dtheta_rad,
    heading_rad, x_m, y_m (float64), t_event_ms int64. Row 0 is the start at the first
    IMU time.
    """
    t_acc = np.asarray(t_acc_ms, dtype=np.int64)
    t_gyr = np.asarray(t_gyr_ms, dtype=np.int64)
    grid = accel_grid(t_acc, acc, grid)
    steps_t = detect_steps(
        t_acc,
        acc,
        lowpass_hz=lowpass_hz,
        min_step_interval_s=min_step_interval_s,
        min_peak_height_ms2=min_peak_height_ms2,
        min_prominence_ms2=min_prominence_ms2,
        gravity_tau_s=gravity_tau_s,
        grid=grid,
    )
    t0 = int(min(t_acc[0], t_gyr[0]))
    steps_t = steps_t[steps_t > t0]
    rows_t = np.concatenate([[t0], steps_t]).astype(np.int64)
    rate = yaw_rate(t_acc, acc, t_gyr, gyr, gravity_tau_s, grid)
    if gyro_bias_at_rest:
        rest = rest_mask(
            t_acc,
            acc,
            t_gyr,
            accel_std_ms2=rest_accel_std_ms2,
            min_rest_s=rest_min_s,
            grid=grid,
        )
        rate = rate - rest_bias(rate, rest)
    dth = step_dtheta(rows_t, t_gyr, cumulative_yaw(t_gyr, rate))
    x, y, h = pdr_track(dth, step_length_m, x0, y0, 0.0 if heading0 is None else heading0)
    return pd.DataFrame(
        {
            "step": np.arange(rows_t.size, dtype=np.int64),
            "t_ms": position_times(rows_t, position_lag_steps),
            "dtheta_rad": dth,
            "heading_rad": h,
            "x_m": x,
            "y_m": y,
            "t_event_ms": rows_t,
        }
    )
