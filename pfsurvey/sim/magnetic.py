"""Magnetometer: Earth field plus a stable building anomaly, smooth and local.

World field ``B(p) = E + D(p) + S(p)`` with ``E`` the Earth field (horizontal
``earth_horizontal_ut`` towards magnetic north, vertical ``earth_vertical_ut``, negative =
downwards as in the northern hemisphere), ``D`` a per-floor 3-component smooth random
field (`pfsurvey.sim.fields`, sd ``mag_anomaly_sd_ut`` per component, correlation length
``mag_corr_len_m``) and ``S`` the strong local anomalies of steel pillars, cabinets and
lifts (issue 12): point dipoles, one per ``mag_dipole_area_m2`` of the floor's bounding
box at uniform positions, ``mag_dipole_depth_m`` below or above the phone's plane, with
random orientation and a field strength at 1 m log-uniform in ``mag_dipole_min_ut`` ..
``mag_dipole_max_ut`` (falling off as 1/r^3). All fixed in time, so revisits of a spot read
the same field. The reading rotates ``B`` into the phone frame and adds a residual
hard-iron offset (a calibrated phone; ``mag_hard_iron_ut``) and white noise
(``mag_noise_ut``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pfsurvey.config.sim import SimConfig
from pfsurvey.sim.fields import RandomField, random_field
from pfsurvey.sim.sensors import PhonePose, to_phone

__all__ = ["MagneticMap", "draw_magnetic_map", "dipole_field", "magnetometer"]


@dataclass(frozen=True)
class MagneticMap:
    """World magnetic field of one floor: ``field(xy) -> (n, 3)`` uT."""

    earth: np.ndarray  # (3,) uT
    anomaly: RandomField
    dipole_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (k, 3) m
    dipole_moment: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (k, 3) uT m^3

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return self.earth + self.anomaly(xy) + dipole_field(xy, self.dipole_pos, self.dipole_moment)


def dipole_field(
    xy: np.ndarray, pos: np.ndarray, moment: np.ndarray, chunk: int = 4096
) -> np.ndarray:
    """Field (n, 3) uT at ``xy`` (n, 2) m (in the phone's plane, z = 0) of point dipoles at
    ``pos`` (k, 3) m with moments ``moment`` (k, 3) uT m^3: ``(3 (m.u) u - m) / r^3``."""
    out = np.zeros((xy.shape[0], 3))
    if pos.shape[0] == 0:
        return out
    for i in range(0, xy.shape[0], chunk):
        p = np.column_stack([xy[i : i + chunk], np.zeros(min(chunk, xy.shape[0] - i))])
        r = p[:, None, :] - pos[None, :, :]  # (n, k, 3)
        d = np.linalg.norm(r, axis=2)
        u = r / d[..., None]
        mu = (u * moment[None]).sum(axis=2)
        out[i : i + chunk] = ((3.0 * mu[..., None] * u - moment[None]) / d[..., None] ** 3).sum(
            axis=1
        )
    return out


def draw_magnetic_map(
    rng: np.random.Generator,
    north_rad: float,
    cfg: SimConfig | None = None,
    size_m: tuple[float, float] | None = None,
    dipole_rng: np.random.Generator | None = None,
) -> MagneticMap:
    """Draw one floor's field; ``north_rad`` is magnetic north's direction in the floor frame.

    ``size_m`` (width, height) is the floor's bounding box from the origin; with it (and
    ``dipole_rng``) the local dipole anomalies are drawn over it.
    """
    cfg = cfg or SimConfig()
    h = cfg.earth_horizontal_ut
    earth = np.array([h * np.cos(north_rad), h * np.sin(north_rad), cfg.earth_vertical_ut])
    smooth = random_field(rng, cfg.mag_anomaly_sd_ut, cfg.mag_corr_len_m, 3, cfg.mag_features)
    if size_m is None or dipole_rng is None or cfg.mag_dipole_area_m2 <= 0:
        return MagneticMap(earth=earth, anomaly=smooth)
    w, hgt = size_m
    k = int(round(w * hgt / cfg.mag_dipole_area_m2))
    pos = np.column_stack(
        [
            dipole_rng.uniform(0, w, k),
            dipole_rng.uniform(0, hgt, k),
            cfg.mag_dipole_depth_m * dipole_rng.choice([-1.0, 1.0], k),
        ]
    )
    axis = dipole_rng.normal(size=(k, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    # strength: the on-axis field 2|m|/r^3 at r = 1 m is log-uniform in [min, max] uT
    lo, hi = np.log(cfg.mag_dipole_min_ut), np.log(cfg.mag_dipole_max_ut)
    strength = 0.5 * np.exp(dipole_rng.uniform(lo, hi, k))
    return MagneticMap(
        earth=earth, anomaly=smooth, dipole_pos=pos, dipole_moment=axis * strength[:, None]
    )


def magnetometer(
    field: MagneticMap,
    xy: np.ndarray,
    pose: PhonePose,
    rng: np.random.Generator,
    cfg: SimConfig | None = None,
) -> np.ndarray:
    """Magnetometer readings (n, 3) uT in the phone frame at positions ``xy`` (n, 2)."""
    cfg = cfg or SimConfig()
    b = field(xy)
    out = to_phone(b[:, 0], b[:, 1], b[:, 2], pose.yaw, pose.tilt)
    out += rng.normal(0.0, cfg.mag_hard_iron_ut, size=3)
    out += rng.normal(0.0, cfg.mag_noise_ut, size=out.shape)
    return out
