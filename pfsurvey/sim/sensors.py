"""Phone IMU readings (accelerometer, gyroscope) along a simulated trajectory.

Phone frame: held flat, x right, y forward, z up. The accelerometer measures specific
force including gravity (+9.81 m/s^2 on z at rest); the gyroscope z axis measures
d(heading)/dt (heading 0 = +x, counter-clockwise positive). A small constant tilt
(pitch ``tilt_pitch_*``, roll ``tilt_roll_max_deg``) rotates all three sensors, so
gravity is not exactly on z.

Accelerometer: horizontal acceleration of the walked path (turns, starts, stops) plus a
gait model driven by the continuous step phase: vertical ``A_i (sin 2 pi phi +
h2 sin 4 pi phi)`` (one dominant peak per step, amplitude varying per step), forward
oscillation at the step frequency and lateral sway at half of it, all faded out while
standing; white noise and a constant per-axis bias.

Gyroscope: true yaw rate of the phone (walking heading + gait yaw sway at the stride
frequency + slow hand yaw wander) + bias + white noise. The z bias starts at a random
sign times a log-uniform draw in [gyro_bias_min_degs, gyro_bias_max_degs] and drifts as an Ornstein-Uhlenbeck
process (``gyro_bias_drift_degs``, ``gyro_bias_tau_s``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from pfsurvey.config.sim import SimConfig
from pfsurvey.config.units import in_si
from pfsurvey.sim.surveyor import Trajectory, ou_process

__all__ = ["PhonePose", "draw_pose", "imu", "tilt_matrix", "to_phone"]

G = 9.80665


@dataclass(frozen=True)
class PhonePose:
    """Phone orientation along a walk.

    Attributes
    ----------
    yaw : (n,) float, rad
        Direction of the phone's y axis (0 = +x, counter-clockwise), unwrapped.
    tilt : (3, 3) float
        Rotation from the level phone frame to the sensor frame (applied as ``R.T @ v``).
    pitch_deg, roll_deg : float
    """

    yaw: np.ndarray
    tilt: np.ndarray
    pitch_deg: float
    roll_deg: float


def tilt_matrix(pitch_rad: float, roll_rad: float) -> np.ndarray:
    """Sensor-to-level rotation for a phone pitched about x then rolled about y."""
    cp, sp = np.cos(pitch_rad), np.sin(pitch_rad)
    cr, sr = np.cos(roll_rad), np.sin(roll_rad)
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    ry = np.array([[cr, 0, sr], [0, 1, 0], [-sr, 0, cr]])
    return rx @ ry


def draw_pose(
    traj: Trajectory, rate_hz: int, rng: np.random.Generator, cfg: SimConfig | None = None
) -> PhonePose:
    """Draw the phone's tilt and yaw (walking heading + gait sway + hand wander)."""
    cfg = cfg or SimConfig()
    si = in_si(cfg)  # the section with its degrees in radians
    pitch = rng.uniform(cfg.tilt_pitch_min_deg, cfg.tilt_pitch_max_deg)
    roll = rng.uniform(-cfg.tilt_roll_max_deg, cfg.tilt_roll_max_deg)
    n = len(traj.t_s)
    # hand wander: OU at 10 Hz, interpolated, smooth
    k = max(2, int(n / rate_hz * 10) + 2)
    hand = ou_process(rng, k, si["hand_yaw_sd_rad"], cfg.hand_yaw_tau_s * 10)
    hand = gaussian_filter1d(hand, 3.0)
    hand = np.interp(traj.t_s, np.arange(k) / 10.0, hand)
    sway = (
        si["yaw_sway_rad"] * traj.walking * np.sin(np.pi * traj.phase + rng.uniform(0, 2 * np.pi))
    )
    yaw = traj.heading + hand + sway
    return PhonePose(
        yaw=yaw,
        tilt=tilt_matrix(np.deg2rad(pitch), np.deg2rad(roll)),  # drawn in degrees
        pitch_deg=float(pitch),
        roll_deg=float(roll),
    )


def to_phone(
    vx: np.ndarray, vy: np.ndarray, vz: np.ndarray, yaw: np.ndarray, tilt: np.ndarray
) -> np.ndarray:
    """Rotate world vectors (x east, y north, z up) into the tilted phone frame; (n, 3)."""
    c, s = np.cos(yaw), np.sin(yaw)
    level = np.column_stack([vx * s - vy * c, vx * c + vy * s, vz])
    return level @ tilt  # row-wise R.T @ v


def _bias_walk(rng, n, rate_hz, b0, drift_sd, tau_s):
    k = max(2, int(n / rate_hz) + 2)
    b = b0 + ou_process(rng, k, drift_sd, tau_s)
    return np.interp(np.arange(n) / rate_hz, np.arange(k, dtype=float), b)


def imu(
    traj: Trajectory,
    pose: PhonePose,
    rate_hz: int,
    rng: np.random.Generator,
    cfg: SimConfig | None = None,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Accelerometer (n, 3) m/s^2 and gyroscope (n, 3) rad/s in the phone frame.

    Returns
    -------
    accel, gyro : (n, 3) float
    info : dict
        True z gyro bias at the start and end (deg/s), accel bias (m/s^2).
    """
    cfg = cfg or SimConfig()
    n = len(traj.t_s)
    phi = traj.phase
    env = traj.walking
    si = in_si(cfg)  # the section with its degrees in radians
    # sensor errors first, so they depend only on the seed and the duration (not on the route)
    b0 = np.deg2rad(  # drawn in deg/s (log-uniform in the declared range)
        np.exp(rng.uniform(np.log(cfg.gyro_bias_min_degs), np.log(cfg.gyro_bias_max_degs)))
    )
    b0 *= rng.choice([-1.0, 1.0])
    drift = si["gyro_bias_drift_rads"]
    bz = _bias_walk(rng, n, rate_hz, b0, drift, cfg.gyro_bias_tau_s)
    bx = _bias_walk(rng, n, rate_hz, rng.normal(0, abs(b0)), drift, cfg.gyro_bias_tau_s)
    by = _bias_walk(rng, n, rate_hz, rng.normal(0, abs(b0)), drift, cfg.gyro_bias_tau_s)
    abias = rng.normal(0.0, cfg.accel_bias_sd_ms2, size=3)
    p2 = rng.uniform(0, 2 * np.pi, size=3)
    gyro_noise = rng.normal(0.0, cfg.gyro_noise_rads, size=(n, 3))
    accel_noise = rng.normal(0.0, cfg.accel_noise_ms2, size=(n, 3))

    # path acceleration (turns, starts, stops)
    sm = gaussian_filter1d(traj.xy, 0.08 * rate_hz, axis=0, mode="nearest")
    acc = np.gradient(np.gradient(sm, axis=0), axis=0) * rate_hz**2
    # per-step vertical amplitude, interpolated over the phase
    nst = int(np.ceil(phi.max())) + 2
    amp = cfg.vertical_amp_ms2 * np.clip(
        1 + cfg.vertical_amp_jitter * rng.normal(size=nst), 0.4, 1.8
    )
    a_i = np.interp(phi, np.arange(nst) + 0.5, amp)
    vert = (
        env
        * a_i
        * (np.sin(2 * np.pi * phi) + cfg.second_harmonic * np.sin(4 * np.pi * phi + p2[0]))
    )
    fwd = env * cfg.forward_amp_ms2 * np.sin(2 * np.pi * phi + p2[1])
    lat = env * cfg.lateral_amp_ms2 * np.sin(np.pi * phi + p2[2])
    ch, sh = np.cos(traj.heading), np.sin(traj.heading)
    ax = acc[:, 0] + fwd * ch - lat * sh
    ay = acc[:, 1] + fwd * sh + lat * ch
    accel = to_phone(ax, ay, G + vert, pose.yaw, pose.tilt)
    accel += abias + accel_noise

    yaw_rate = np.gradient(pose.yaw) * rate_hz
    trem = cfg.gyro_tremor_rads * env
    wx = trem * np.sin(2 * np.pi * phi + 1.0)
    wy = trem * np.sin(np.pi * phi + 2.0)
    gyro = np.column_stack([wx, wy, yaw_rate]) @ pose.tilt
    gyro += np.column_stack([bx, by, bz]) + gyro_noise
    info = {
        "gyro_bias_start_degs": float(np.rad2deg(bz[0])),
        "gyro_bias_end_degs": float(np.rad2deg(bz[-1])),
        "accel_bias_ms2": [float(v) for v in abias],
    }
    return accel, gyro, info
