"""Open-begin-end dynamic time warping with the asymmetric step pattern.

The recursion (query index i, reference index j, local distance d)::

    g[i, j] = d[i, j] + min(g[i-1, j], g[i-1, j-1], g[i-1, j-2])

is Giorgino's "asymmetric" pattern (slope 0..2, every query sample matched once).
Open begin: ``g[0, j] = d[0, j]`` for every j (the match may start anywhere in the
reference). Open end: the match ends at the j minimising ``g[n-1, j] / n`` (the
pattern's "N" normalisation). Paper "Loop Closure Detection and Validation";
docs/decisions.md.

This is an independent implementation of the same recursion as the R/Python ``dtw``
package (Giorgino; GPL, used only as the test oracle). It reproduces that package's
conventions exactly, so the tests can compare distance and path:

* the cost of a cell is ``g_prev + d`` and ties between the three predecessors go
  to the first in the order (i-1, j), (i-1, j-1), (i-1, j-2) (strict ``<``);
* the end column is the first minimum of ``g[n-1, :] / n``;
* ``distance`` is the unnormalised ``g[n-1, jmin]``, ``normalized_distance`` that
  value divided by the query length n.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["DTWResult", "obe_dtw", "local_distance"]


@dataclass(frozen=True)
class DTWResult:
    """An alignment of a query against a reference.

    Attributes
    ----------
    distance : float
        Accumulated cost of the best path (not normalised).
    normalized_distance : float
        ``distance / n`` with n the query length.
    index1 : (p,) int64
        Query indices along the warping path (p == n for the asymmetric pattern).
    index2 : (p,) int64
        Matching reference indices (non-decreasing).
    jmin : int
        Last reference index matched.
    """

    distance: float
    normalized_distance: float
    index1: np.ndarray
    index2: np.ndarray
    jmin: int


@numba.njit(cache=True)
def _dist(q, r, i, j):
    s = 0.0
    for k in range(q.shape[1]):
        t = q[i, k] - r[j, k]
        s += t * t
    return np.sqrt(s)


@numba.njit(cache=True)
def _forward(q, r, open_begin):
    """Cost rows two at a time; returns the last row and the (n, m) step choices."""
    n = q.shape[0]
    m = r.shape[0]
    prev = np.empty(m, dtype=np.float64)
    cur = np.empty(m, dtype=np.float64)
    dirs = np.full((n, m), -1, dtype=np.int8)
    for j in range(m):
        if open_begin:
            prev[j] = 0.0 + _dist(q, r, 0, j)
        elif j == 0:
            prev[j] = _dist(q, r, 0, 0)
        else:
            prev[j] = np.nan
    for i in range(1, n):
        for j in range(m):
            d = _dist(q, r, i, j)
            best = np.inf
            bk = -1
            for k in range(3):
                if j - k < 0:
                    break
                c = prev[j - k] + d
                if c < best:  # NaN never wins; first minimum wins ties
                    best = c
                    bk = k
            if bk >= 0:
                cur[j] = best
                dirs[i, j] = bk
            else:
                cur[j] = np.nan
        prev, cur = cur, prev
    return prev, dirs


@numba.njit(cache=True)
def _backtrack(dirs, jmin):
    n = dirs.shape[0]
    path_j = np.empty(n, dtype=np.int64)
    j = jmin
    path_j[n - 1] = j
    for i in range(n - 1, 0, -1):
        j -= dirs[i, j]
        path_j[i - 1] = j
    return path_j


def _as_2d(x: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty (n,) or (n, k) array, got shape {a.shape}")
    return np.ascontiguousarray(a)


def local_distance(query: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Euclidean local distance matrix, (n, m), between rows of query and reference."""
    q, r = _as_2d(query, "query"), _as_2d(reference, "reference")
    return np.sqrt(((q[:, None, :] - r[None, :, :]) ** 2).sum(axis=2))


def obe_dtw(
    query: np.ndarray, reference: np.ndarray, *, open_begin: bool = True, open_end: bool = True
) -> DTWResult:
    """Align all of ``query`` to a part of ``reference`` (asymmetric step pattern).

    Parameters
    ----------
    query : (n,) or (n, k) float
        The shorter sequence (k features per sample, Euclidean local distance).
    reference : (m,) or (m, k) float
    open_begin, open_end : bool
        Let the match start / end anywhere in the reference (default both: OBE-DTW).

    Returns
    -------
    DTWResult

    Raises
    ------
    ValueError
        On empty or mismatched inputs, or when no path fits (a closed alignment with
        ``m > 2 n - 1``).

    Examples
    --------
    >>> r = np.array([0., 0., 1., 2., 3., 0., 0.])
    >>> res = obe_dtw(np.array([1., 2., 3.]), r)
    >>> res.distance, res.index2.tolist()
    (0.0, [2, 3, 4])
    """
    q, r = _as_2d(query, "query"), _as_2d(reference, "reference")
    if q.shape[1] != r.shape[1]:
        raise ValueError(f"query has {q.shape[1]} features, reference {r.shape[1]}")
    n, m = q.shape[0], r.shape[0]
    last, dirs = _forward(q, r, bool(open_begin))
    lastcol = last / n
    if open_end:
        if np.all(np.isnan(lastcol)):
            raise ValueError("no warping path fits the step pattern")
        jmin = int(np.nanargmin(lastcol))
    else:
        jmin = m - 1
    dist = float(last[jmin])
    if np.isnan(dist):
        raise ValueError("no warping path fits the step pattern")
    path_j = _backtrack(dirs, jmin)
    return DTWResult(
        distance=dist,
        normalized_distance=float(lastcol[jmin]),
        index1=np.arange(n, dtype=np.int64),
        index2=path_j,
        jmin=jmin,
    )
