"""A synthetic walk with a known loop, for the closure tests and benchmark.

A 20 m x 10 m rectangle walked twice (the second lap a little faster and 0.3 m to the
side), a smooth spatial magnetic field sampled at 50 Hz along the true path, and a
"PF1" trajectory that is the true one scaled, rotated and jittered.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SynthWalk", "rectangle_walk", "field_uT"]


@dataclass(frozen=True)
class SynthWalk:
    step_t_ms: np.ndarray  # (s,) int64
    true_xy: np.ndarray  # (s, 2) true step end points
    pf1_xy: np.ndarray  # (s, 2) distorted estimate
    mag_t_ms: np.ndarray  # (n,) int64, 50 Hz
    mag_xyz: np.ndarray  # (n, 3) uT
    mag_true_xy: np.ndarray  # (n, 2)


def field_uT(xy: np.ndarray) -> np.ndarray:
    """A smooth spatial field (3 components, uT) with anomalies of 1-4 m scale."""
    x, y = xy[:, 0], xy[:, 1]
    bx = 20 + 6 * np.sin(1.3 * x + 0.4) * np.cos(0.9 * y) + 3 * np.sin(2.1 * x - 1.7 * y)
    by = 5 + 5 * np.cos(0.7 * x - 0.3) * np.sin(1.1 * y + 1.0) + 2.5 * np.cos(2.6 * y + x)
    bz = -40 + 7 * np.sin(0.8 * x + 1.9 * y) + 4 * np.cos(1.7 * x) * np.sin(0.5 * y)
    # short-scale anomalies (steel, ~1-2 m), as indoors
    bz = bz + 5 * np.sin(3.1 * x + 0.5) * np.cos(2.7 * y - 0.3) + 3 * np.cos(4.3 * x - 2.2 * y)
    bx = bx + 3 * np.sin(3.7 * y + 2.9 * x)
    return np.column_stack([bx, by, bz])


def _lap(w: float, h: float, step: float, offset: float) -> np.ndarray:
    o = offset  # the lap starts in the middle of the bottom side
    corners = np.array(
        [[w / 2, o], [w - o, o], [w - o, h - o], [o, h - o], [o, o], [w / 2, o]], float
    )
    seg = np.diff(corners, axis=0)
    seglen = np.hypot(*seg.T)
    cum = np.r_[0, np.cumsum(seglen)]
    s = np.arange(0, cum[-1], step)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    frac = (s - cum[k]) / seglen[k]
    return corners[k] + frac[:, None] * seg[k]


def rectangle_walk(
    seed: int = 0, laps: int = 2, w: float = 20.0, h: float = 10.0, step_m: float = 0.75
) -> SynthWalk:
    rng = np.random.default_rng(seed)
    pts, dts = [], []
    for lap in range(laps):
        p = _lap(w, h, step_m, 0.3 * (lap % 2))
        pts.append(p)
        dts.append(np.full(len(p), 500.0 if lap % 2 == 0 else 440.0))
    true_xy = np.vstack(pts)
    dt = np.concatenate(dts) * rng.uniform(0.95, 1.05, len(true_xy))
    step_t = (1_000_000 + np.r_[0, np.cumsum(dt[1:])]).astype(np.int64)
    mag_t = np.arange(step_t[0], step_t[-1], 20, dtype=np.int64)
    mag_true = np.column_stack(
        [np.interp(mag_t, step_t, true_xy[:, 0]), np.interp(mag_t, step_t, true_xy[:, 1])]
    )
    mag = field_uT(mag_true) + rng.normal(0, 0.3, (len(mag_t), 3))
    a = np.deg2rad(2.0)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    pf1 = 1.03 * true_xy @ rot.T + rng.normal(0, 0.2, true_xy.shape)
    return SynthWalk(step_t, true_xy, pf1, mag_t, mag, mag_true)
