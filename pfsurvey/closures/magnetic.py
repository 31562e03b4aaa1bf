"""Magnetic sequences for loop-closure matching.

Paper "Loop Closure Detection and Validation", step 3: each magnetometer sample is
associated with a PF1 position by time interpolation, and the sequence of a trajectory
segment is the magnetometer samples whose time falls inside the segment's time span.

Decisions (ours):

* The magnetometer (50-200 Hz on phones) is averaged into bins of ``1 / rate_hz``
  seconds (default 10 Hz, ``closures.mag_rate_hz``) before matching: at walking speed
  that is one sample per ~0.13 m, finer than the spatial detail of indoor magnetic
  anomalies, and it keeps DTW over a 10-minute walk fast (cost ~ length^2). Bins with
  no sample are linearly interpolated. ``rate_hz <= 0`` keeps the raw samples.
* Features: ``"magnitude"`` (the paper) is |B| in uT, independent of the phone's
  orientation. ``"components"`` is (horizontal, vertical) relative to gravity, with
  "up" from the low-passed accelerometer (the phone is held flat, so yaw changes do
  not change either component); matched with a Euclidean local distance.
"""

from __future__ import annotations

import numpy as np

from pfsurvey.steps.pdr import up_vector
from pfsurvey.trajectory import interpolate_xy

__all__ = ["FEATURES", "resample_bins", "mag_features", "positions_at", "samples_in_span"]

FEATURES = ("magnitude", "components")


def resample_bins(
    t_ms: np.ndarray, values: np.ndarray, rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """Average a stream into uniform time bins.

    Parameters
    ----------
    t_ms : (n,) int or float, ms, non-decreasing
    values : (n,) or (n, d) float
    rate_hz : float, Hz
        Output rate; ``<= 0`` returns the input unchanged (as float64).

    Returns
    -------
    t_out : (m,) float64, ms
        Bin centres, the first bin starting at ``t_ms[0]``.
    v_out : (m,) or (m, d) float64
        Mean of the samples in each bin; empty bins interpolated linearly in time.
    """
    t = np.asarray(t_ms, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if t.ndim != 1 or len(t) != len(v):
        raise ValueError("t_ms must be (n,) and values (n,) or (n, d)")
    if rate_hz <= 0 or len(t) < 2:
        return t.copy(), v.copy()
    squeeze = v.ndim == 1
    v2 = v[:, None] if squeeze else v
    dt = 1000.0 / rate_hz
    k = np.floor((t - t[0]) / dt).astype(np.int64)
    m = int(k[-1]) + 1
    counts = np.bincount(k, minlength=m).astype(np.float64)
    sums = np.column_stack(
        [np.bincount(k, weights=v2[:, c], minlength=m) for c in range(v2.shape[1])]
    )
    centres = t[0] + (np.arange(m) + 0.5) * dt
    full = counts > 0
    out = np.empty_like(sums)
    for c in range(v2.shape[1]):
        out[:, c] = np.interp(centres, centres[full], sums[full, c] / counts[full])
    return centres, (out[:, 0] if squeeze else out)


def mag_features(
    t_ms: np.ndarray,
    xyz: np.ndarray,
    kind: str = "magnitude",
    *,
    t_acc_ms: np.ndarray | None = None,
    acc: np.ndarray | None = None,
    gravity_tau_s: float = 1.0,
) -> np.ndarray:
    """Per-sample features of the magnetic field.

    Parameters
    ----------
    t_ms : (n,) ms
    xyz : (n, 3) float, uT, phone frame
    kind : {"magnitude", "components"}
    t_acc_ms, acc : (p,) ms and (p, 3) m/s^2
        Accelerometer, needed for ``"components"``.
    gravity_tau_s : float, s
        Time constant of the gravity low-pass (``"components"``).

    Returns
    -------
    (n, 1) magnitude or (n, 2) (horizontal, vertical), uT
    """
    b = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if kind == "magnitude":
        return np.linalg.norm(b, axis=1)[:, None]
    if kind == "components":
        if t_acc_ms is None or acc is None:
            raise ValueError("components features need the accelerometer")
        up = up_vector(
            np.asarray(t_acc_ms), np.asarray(acc), np.asarray(t_ms, dtype=np.float64), gravity_tau_s
        )
        vert = np.einsum("ij,ij->i", b, up)
        horiz = np.linalg.norm(b - vert[:, None] * up, axis=1)
        return np.column_stack([horiz, vert])
    raise ValueError(f"unknown magnetic features {kind!r} (known: {', '.join(FEATURES)})")


def positions_at(t_ms: np.ndarray, traj_t_ms: np.ndarray, traj_xy: np.ndarray) -> np.ndarray:
    """Trajectory positions at given times by linear interpolation (clamped at the ends).

    Parameters
    ----------
    t_ms : (n,) ms
    traj_t_ms : (s,) ms, increasing
    traj_xy : (s, 2) m

    Returns
    -------
    (n, 2) float64, m
    """
    xy = np.asarray(traj_xy, dtype=np.float64)
    x, y, _ = interpolate_xy(t_ms, traj_t_ms, xy[:, 0], xy[:, 1], outside="clamp")
    return np.column_stack([x, y])


def samples_in_span(
    t_samples_ms: np.ndarray, t_start_ms: float, t_end_ms: float
) -> tuple[int, int]:
    """Index range ``[lo, hi)`` of the (sorted) samples with ``t_start <= t <= t_end``."""
    t = np.asarray(t_samples_ms)
    return (
        int(np.searchsorted(t, t_start_ms, side="left")),
        int(np.searchsorted(t, t_end_ms, side="right")),
    )
