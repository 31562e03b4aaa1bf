"""Where a trajectory was at given times: the one position interpolator of the package.

Used to label WiFi readings (`pfsurvey.maps.survey`), to score trajectories against truth
(`pfsurvey.trajectory_accuracy`) and to place magnetic samples on PF1's path (`pfsurvey.closures`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["interpolate_xy", "OUTSIDE"]

#: what `interpolate_xy` gives at times outside the trajectory's span
OUTSIDE = ("nan", "clamp")


def interpolate_xy(
    t_ms: np.ndarray,
    traj_t_ms: np.ndarray,
    traj_x: np.ndarray,
    traj_y: np.ndarray,
    outside: str = "nan",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linear interpolation of a trajectory's position at times ``t_ms``.

    Parameters
    ----------
    t_ms : (n,) int or float, ms
        Query times.
    traj_t_ms : (m,) non-decreasing, ms
        Trajectory times; of samples sharing one time the first counts (two steps at
        one ms would otherwise make the interpolation ambiguous).
    traj_x, traj_y : (m,) float, m
        Trajectory positions in the floor frame.
    outside : {"nan", "clamp"}
        Times before the first or after the last trajectory time: NaN (no extrapolation),
        or the trajectory's first / last position.

    Returns
    -------
    x, y : (n,) float, m
    inside : (n,) bool
        True where ``t_ms`` lies in ``[traj_t_ms[0], traj_t_ms[-1]]``.

    Examples
    --------
    >>> x, y, ok = interpolate_xy([-5, 5, 20], [0, 10], [0.0, 1.0], [0.0, 2.0])
    >>> x.tolist(), y.tolist(), ok.tolist()
    ([nan, 0.5, nan], [nan, 1.0, nan], [False, True, False])
    >>> interpolate_xy([-5], [0, 10], [0.0, 1.0], [0.0, 2.0], outside="clamp")[0].tolist()
    [0.0]
    """
    if outside not in OUTSIDE:
        raise ValueError(f"outside must be one of {', '.join(OUTSIDE)}, got {outside!r}")
    t = np.asarray(t_ms, dtype=np.float64)
    tt = np.asarray(traj_t_ms, dtype=np.float64)
    if tt.size == 0:
        nan = np.full(t.shape, np.nan)
        return nan, nan.copy(), np.zeros(t.shape, bool)
    keep = np.r_[True, np.diff(tt) > 0]
    tt, xx, yy = tt[keep], np.asarray(traj_x, float)[keep], np.asarray(traj_y, float)[keep]
    inside = (t >= tt[0]) & (t <= tt[-1])
    x, y = np.interp(t, tt, xx), np.interp(t, tt, yy)
    if outside == "nan":
        x, y = np.where(inside, x, np.nan), np.where(inside, y, np.nan)
    return x, y, inside
