"""Synthetic hand-held IMU walks for step/PDR tests (no simulator needed)."""

from __future__ import annotations

import numpy as np


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def synth_walk(
    legs,
    rate_hz: int = 50,
    seed: int = 0,
    cadence_hz: float = 1.8,
    step_m: float = 0.75,
    tilt_deg=(0.0, 0.0),
    stand_s: float = 2.0,
    bounce_ms2: float = 2.0,
    gyro_bias: float = 0.0,
):
    """A walk of straight legs joined by turns, as phone-frame accel/gyro streams.

    Parameters
    ----------
    legs : list of (n_steps, turn_deg) -- walk n_steps, then turn (over ~1 s, while walking)
    tilt_deg : (pitch, roll) of the phone relative to flat, deg

    Returns
    -------
    dict with t_ms, acc (n, 3), gyr (n, 3), step_t_ms (true step times), heading (n,),
    turn_total_rad, x, y (true positions at the step times, start at 0, 0).
    """
    rng = np.random.default_rng(seed)
    # heading schedule per step: turns spread over the 2 steps after each leg
    yaw_steps = []
    h = 0.0
    for n, turn in legs:
        yaw_steps += [h] * n
        h += np.radians(turn)
    n_steps = len(yaw_steps)
    period = 1.0 / cadence_hz
    step_t = stand_s + period * (np.arange(n_steps) + 0.5) + rng.normal(0, 0.02, n_steps)
    dur = stand_s * 2 + n_steps * period
    t = np.arange(0, dur, 1.0 / rate_hz)
    # heading as a smooth function of time: linear interpolation between step times
    yaw_at_steps = np.array(yaw_steps)
    # each step's heading applies to the move that ends at that step
    yaw = np.interp(t, step_t, yaw_at_steps)
    yaw_rate = np.gradient(yaw, t)
    walking = (t > stand_s) & (t < step_t[-1] + 0.5 * period)
    phase = np.interp(t, step_t, np.arange(n_steps))
    bounce = np.where(walking, bounce_ms2 * np.cos(2 * np.pi * phase), 0.0)
    a_world = np.c_[rng.normal(0, 0.3, t.size), rng.normal(0, 0.3, t.size), 9.81 + bounce]
    # world -> phone: yaw about vertical, then the tilt
    tilt = _rot_x(np.radians(tilt_deg[0])) @ _rot_y(np.radians(tilt_deg[1]))
    c, s = np.cos(yaw), np.sin(yaw)
    ax = c * a_world[:, 0] + s * a_world[:, 1]
    ay = -s * a_world[:, 0] + c * a_world[:, 1]
    a_body = np.c_[ax, ay, a_world[:, 2]]
    acc = a_body @ tilt  # = (tilt^T a)^T
    w_body = np.c_[np.zeros(t.size), np.zeros(t.size), yaw_rate] @ tilt
    gyr = w_body + rng.normal(0, 0.005, (t.size, 3)) + gyro_bias
    x = np.cumsum(step_m * np.cos(yaw_at_steps))
    y = np.cumsum(step_m * np.sin(yaw_at_steps))
    t_ms = np.round(t * 1000).astype(np.int64) + 1_000_000
    return {
        "t_ms": t_ms,
        "acc": acc,
        "gyr": gyr,
        "step_t_ms": np.round(step_t * 1000).astype(np.int64) + 1_000_000,
        "turn_total_rad": float(h - np.radians(legs[-1][1])),
        "x": x,
        "y": y,
    }
