"""Splitting a warping path into candidate matches, and the paper's validation rules.

Paper "Loop Closure Detection and Validation", steps 3-4. A horizontal part of the
warping path (one index fixed while the other advances) means DTW either stretched one
signal (a speed difference) or mapped a chunk that matches nothing to a single value;
the path is cut there and each piece is a candidate matched pair (N, M). A candidate
is kept when

1. ``length(N) > min_length_m`` or ``length(M) > min_length_m`` (2.5 m),
2. longer / shorter ``< max_length_ratio`` (2.0),
3. the mean distance between matched points on PF1 ``< max_mean_dist_m`` (3.0 m),
4. the variance of those distances ``< max_dist_var_m2`` (1.0 m^2).

Lengths are path lengths along the PF1 positions of the samples of N and M; the
variance is the population variance. Rules are checked in this order and the first
one failing is reported (``"length"``, ``"ratio"``, ``"mean_dist"``, ``"var_dist"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["split_warping_path", "path_length", "Validation", "validate_match", "RULES"]

RULES = ("length", "ratio", "mean_dist", "var_dist")


def split_warping_path(index1: np.ndarray, index2: np.ndarray, max_run: int
                       ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Cut a warping path at its horizontal runs.

    A run is a maximal stretch of consecutive path points sharing ``index1`` or sharing
    ``index2``; it is horizontal when the other index advances more than ``max_run``
    times along it. The run's interior is dropped: the piece before ends at the run's
    first point, the piece after starts at its last point. Pieces of fewer than two
    points are dropped.

    Parameters
    ----------
    index1, index2 : (p,) int
        The path (both non-decreasing).
    max_run : int
        Longest tolerated run, in samples (``closures.split_run_samples``).

    Returns
    -------
    list of (index1_piece, index2_piece)

    Examples
    --------
    >>> i = np.arange(10); j = np.array([0, 1, 2, 3, 3, 3, 3, 3, 4, 5])
    >>> [(a.tolist(), b.tolist()) for a, b in split_warping_path(i, j, 2)]
    [([0, 1, 2, 3], [0, 1, 2, 3]), ([7, 8, 9], [3, 4, 5])]
    """
    i1 = np.asarray(index1, dtype=np.int64)
    i2 = np.asarray(index2, dtype=np.int64)
    p = len(i1)
    if p != len(i2):
        raise ValueError("index1 and index2 differ in length")
    runs: list[tuple[int, int]] = []  # (first point, last point) of each horizontal run
    for idx in (i1, i2):
        first = 0
        for k in range(1, p + 1):
            if k == p or idx[k] != idx[first]:
                if k - 1 - first > max_run:
                    runs.append((first, k - 1))
                first = k
    pieces = []
    cur = 0
    for first, last in sorted(runs):
        if first - cur >= 1:
            pieces.append((i1[cur:first + 1], i2[cur:first + 1]))
        cur = max(cur, last)
    if p - cur >= 2:
        pieces.append((i1[cur:], i2[cur:]))
    return pieces


def path_length(xy: np.ndarray) -> float:
    """Length of the polyline through ``xy`` ((k, 2), m), in m."""
    xy = np.asarray(xy, dtype=np.float64)
    if len(xy) < 2:
        return 0.0
    return float(np.hypot(*np.diff(xy, axis=0).T).sum())


@dataclass(frozen=True)
class Validation:
    """Figures of one candidate and the rule that rejected it (``""`` when valid)."""

    len_n_m: float
    len_m_m: float
    mean_dist_m: float
    var_dist_m2: float
    rejected_by: str

    @property
    def valid(self) -> bool:
        return self.rejected_by == ""


def validate_match(n_xy: np.ndarray, m_xy: np.ndarray, matched_n_xy: np.ndarray,
                   matched_m_xy: np.ndarray, *, min_length_m: float = 2.5,
                   max_length_ratio: float = 2.0, max_mean_dist_m: float = 3.0,
                   max_dist_var_m2: float = 1.0) -> Validation:
    """Apply the paper's four rules to one candidate (N, M).

    Parameters
    ----------
    n_xy, m_xy : (a, 2), (b, 2) float, m
        PF1 positions of the consecutive samples of N and of M (their lengths).
    matched_n_xy, matched_m_xy : (k, 2) float, m
        PF1 positions of the matched points, pair by pair (the warping path).
    min_length_m, max_length_ratio, max_mean_dist_m, max_dist_var_m2 : float
        The thresholds (paper: 2.5 m, 2.0, 3.0 m, 1.0 m^2).

    Returns
    -------
    Validation
    """
    ln, lm = path_length(n_xy), path_length(m_xy)
    d = np.hypot(*(np.asarray(matched_n_xy, float) - np.asarray(matched_m_xy, float)).T)
    mean = float(d.mean()) if d.size else float("inf")
    var = float(d.var()) if d.size else float("inf")
    longer, shorter = max(ln, lm), min(ln, lm)
    ratio = longer / shorter if shorter > 0 else float("inf")
    if not longer > min_length_m:
        rule = "length"
    elif not ratio < max_length_ratio:
        rule = "ratio"
    elif not mean < max_mean_dist_m:
        rule = "mean_dist"
    elif not var < max_dist_var_m2:
        rule = "var_dist"
    else:
        rule = ""
    return Validation(ln, lm, mean, var, rule)
