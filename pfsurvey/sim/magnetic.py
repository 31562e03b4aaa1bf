"""Magnetometer: Earth field plus a stable, spatially smooth building anomaly.

World field ``B(p) = E + D(p)`` with ``E`` the Earth field (horizontal
``earth_horizontal_ut`` towards magnetic north, vertical ``earth_vertical_ut``, negative =
downwards as in the northern hemisphere) and ``D`` a per-floor 3-component smooth random
field (`pfsurvey.sim.fields`, sd ``mag_anomaly_sd_ut`` per component, correlation length
``mag_corr_len_m``), fixed in time so revisits of a spot read the same field. The
reading rotates ``B`` into the phone frame and adds a residual hard-iron offset (a
calibrated phone; ``mag_hard_iron_ut``) and white noise (``mag_noise_ut``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pfsurvey.sim.config import SimConfig
from pfsurvey.sim.fields import RandomField, random_field
from pfsurvey.sim.sensors import PhonePose, to_phone

__all__ = ["MagneticMap", "draw_magnetic_map", "magnetometer"]


@dataclass(frozen=True)
class MagneticMap:
    """World magnetic field of one floor: ``field(xy) -> (n, 3)`` uT."""

    earth: np.ndarray  # (3,) uT
    anomaly: RandomField

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        return self.earth + self.anomaly(xy)


def draw_magnetic_map(rng: np.random.Generator, north_rad: float, cfg: SimConfig | None = None) -> MagneticMap:
    """Draw one floor's field; ``north_rad`` is magnetic north's direction in the floor frame."""
    cfg = cfg or SimConfig()
    h = cfg.earth_horizontal_ut
    earth = np.array([h * np.cos(north_rad), h * np.sin(north_rad), cfg.earth_vertical_ut])
    return MagneticMap(earth=earth, anomaly=random_field(rng, cfg.mag_anomaly_sd_ut, cfg.mag_corr_len_m,
                                                         3, cfg.mag_features))


def magnetometer(field: MagneticMap, xy: np.ndarray, pose: PhonePose, rng: np.random.Generator,
                 cfg: SimConfig | None = None) -> np.ndarray:
    """Magnetometer readings (n, 3) uT in the phone frame at positions ``xy`` (n, 2)."""
    cfg = cfg or SimConfig()
    b = field(xy)
    out = to_phone(b[:, 0], b[:, 1], b[:, 2], pose.yaw, pose.tilt)
    out += rng.normal(0.0, cfg.mag_hard_iron_ut, size=3)
    out += rng.normal(0.0, cfg.mag_noise_ut, size=out.shape)
    return out
