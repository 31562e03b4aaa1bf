"""Post-hoc truth of loop closures (paper "Evaluation": true vs false positives).

A closure is true when the ground-truth positions at its two step times are within
``tol_m`` (ours: 1.5 m, two steps; the paper classifies by eye on the final trajectory).
Truth is interpolated linearly in time (dense simulator truth or sparse ILC20
waypoints).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["closure_truth_distance", "count_true_false"]


def closure_truth_distance(closures: pd.DataFrame, truth: pd.DataFrame) -> np.ndarray:
    """True distance between the two ends of each closure, m.

    Parameters
    ----------
    closures : DataFrame with t_ms and partner_t_ms (ms)
    truth : DataFrame with t_ms, x_m, y_m

    Returns
    -------
    (c,) float64, m
    """
    tt = truth["t_ms"].to_numpy(np.float64)
    tx, ty = truth["x_m"].to_numpy(np.float64), truth["y_m"].to_numpy(np.float64)
    a = closures["t_ms"].to_numpy(np.float64)
    b = closures["partner_t_ms"].to_numpy(np.float64)
    return np.hypot(
        np.interp(a, tt, tx) - np.interp(b, tt, tx), np.interp(a, tt, ty) - np.interp(b, tt, ty)
    )


def count_true_false(
    closures: pd.DataFrame, truth: pd.DataFrame, tol_m: float = 1.5
) -> tuple[int, int]:
    """(true, false) counts of closures against ground truth."""
    if len(closures) == 0:
        return 0, 0
    d = closure_truth_distance(closures, truth)
    return int((d <= tol_m).sum()), int((d > tol_m).sum())
