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

Ours, after the paper's rules (``closures.max_cost_ratio``; the paper found a *global*
DTW-distance threshold hard to set, so this one is relative to the walk): a candidate
whose mean per-sample matching cost (Euclidean feature distance between matched
samples) exceeds ``max_cost_ratio`` times the walk's typical sample-to-sample feature
change (`cost_scale`) is rejected as ``"cost"``. Short smooth sequences can be warped
onto almost anything (the spatial rules cannot tell a parallel path 2 m away from the
same path), so the matched values must agree about as well as neighbouring samples of
one pass do. With ``closures.cost_split_window > 0`` the warping path is also cut
where the matching cost, averaged over that many path points, exceeds the same limit
(`split_at_cost`): partial overlaps at MSP ends that OBE-DTW must still match (every
query sample is matched) are trimmed instead of spoiling the whole piece.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "split_warping_path",
    "path_length",
    "Validation",
    "validate_match",
    "RULES",
    "cost_scale",
    "split_at_cost",
]

RULES = ("length", "ratio", "mean_dist", "var_dist")


def split_warping_path(
    index1: np.ndarray, index2: np.ndarray, max_run: int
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
        if p == 0:
            break
        change = np.flatnonzero(idx[1:] != idx[:-1]) + 1
        firsts = np.concatenate(([0], change))
        lasts = np.concatenate((change, [p])) - 1
        long = lasts - firsts > max_run
        runs.extend(zip(firsts[long].tolist(), lasts[long].tolist()))
    pieces = []
    cur = 0
    for first, last in sorted(runs):
        if first - cur >= 1:
            pieces.append((i1[cur : first + 1], i2[cur : first + 1]))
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


def validate_match(
    n_xy: np.ndarray,
    m_xy: np.ndarray,
    matched_n_xy: np.ndarray,
    matched_m_xy: np.ndarray,
    *,
    min_length_m: float = 2.5,
    max_length_ratio: float = 2.0,
    max_mean_dist_m: float = 3.0,
    max_dist_var_m2: float = 1.0,
) -> Validation:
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


def cost_scale(features: np.ndarray) -> float:
    """Typical sample-to-sample change of a feature sequence (median of the Euclidean
    norm of first differences), the unit of ``closures.max_cost_ratio``.

    Parameters
    ----------
    features : (n,) or (n, k) float
        The walk's (resampled) magnetic features, uT.

    Returns
    -------
    float, uT (0.0 for fewer than two samples)

    Examples
    --------
    >>> cost_scale(np.array([0., 1., 3., 4.]))
    1.0
    """
    f = np.asarray(features, dtype=np.float64)
    f = f[:, None] if f.ndim == 1 else f
    if len(f) < 2:
        return 0.0
    return float(np.median(np.linalg.norm(np.diff(f, axis=0), axis=1)))


def split_at_cost(
    index1: np.ndarray, index2: np.ndarray, cost: np.ndarray, limit: float, window: int
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Cut a warping-path piece where its local matching cost is too high.

    Parameters
    ----------
    index1, index2 : (p,) int
        The piece.
    cost : (p,) float
        Matching cost of each path point.
    limit : float
        Largest accepted moving-average cost.
    window : int
        Moving-average length, path points (centred; shorter at the ends).

    Returns
    -------
    list of (index1_piece, index2_piece)
        The runs of points whose moving-average cost is ``<= limit``, at least two
        points long.

    Examples
    --------
    >>> i = np.arange(8); c = np.array([0, 0, 0, 9, 9, 0, 0, 0.])
    >>> [a.tolist() for a, _ in split_at_cost(i, i, c, 1.0, 1)]
    [[0, 1, 2], [5, 6, 7]]
    """
    i1, i2 = np.asarray(index1), np.asarray(index2)
    c = np.asarray(cost, dtype=np.float64)
    w = max(int(window), 1)
    cs = np.r_[0.0, np.cumsum(c)]
    pos = np.arange(len(c))
    lo = np.clip(pos - w // 2, 0, len(c))
    hi = np.clip(pos - w // 2 + w, 0, len(c))
    avg = (cs[hi] - cs[lo]) / (hi - lo)
    ok = np.r_[False, avg <= limit, False]
    edges = np.flatnonzero(np.diff(ok.astype(np.int8)))
    return [(i1[a:b], i2[a:b]) for a, b in zip(edges[::2], edges[1::2]) if b - a >= 2]
