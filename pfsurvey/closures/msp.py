"""Maximum segment pairs (MSPs): parts of a trajectory that run close to each other.

Paper "Loop Closure Detection and Validation", step 2 (MSP search). Every index of the
PF1 trajectory is linked to all other indices within a radius R; a sequential pass
then follows the linked indices while they rise (the two parts run in parallel) or
fall (anti-parallel) from one index to the next. The paper's 9-step example: moving
along 0..3 one observes the linked indices 8, 7, 6, 6 and 5, giving the MSP
{0:3} with {8:5}.

Decisions the paper leaves open (ours):

* Each index is trivially close to its own neighbours in time, so links with
  ``|i - j| < min_sep_steps`` are ignored. With R = 3 m and 0.75 m steps a point is
  within R of about 8 consecutive positions of a path, so the default separation
  (``closures.msp_min_sep_steps = 10``) sits just above that.
* Only pairs ``i < j`` are used, so each MSP is found once: segment A is the earlier.
* On row i (index i of the pass) the linked indices j form blocks of consecutive
  indices. A block on row i continues a run of row i-1 when the two blocks overlap
  or are at most one index apart, so a run may advance by 0, 1 or 2 indices per
  step (step-length differences), as in the example's repeated 6. Runs that fork or
  meet are one MSP (union-find over blocks): a maximum pair contains every segment
  pair of its run.
* The MSP's A is the span of its rows, B the span of its linked indices; B is
  written descending (``b_start > b_end``) when the run falls, judged by the sign
  of the least-squares slope of block centres against rows.
* A run whose B starts before A ends (e.g. a slow walk inside a small room) has A
  cut to end just before B starts, so the two segments never share an index.
* Both segments must span at least ``min_len_steps`` steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["MSP", "find_msps", "link_pairs"]


@dataclass(frozen=True)
class MSP:
    """A maximum segment pair of trajectory indices (both ends inclusive).

    ``a_start <= a_end`` always; ``b_start > b_end`` marks an anti-parallel pair
    (B walked in the opposite direction). A ends before B starts.
    """

    a_start: int
    a_end: int
    b_start: int
    b_end: int

    @property
    def parallel(self) -> bool:
        return self.b_end >= self.b_start

    @property
    def b_lo(self) -> int:
        return min(self.b_start, self.b_end)

    @property
    def b_hi(self) -> int:
        return max(self.b_start, self.b_end)


def link_pairs(xy: np.ndarray, radius_m: float, min_sep_steps: int) -> np.ndarray:
    """All index pairs ``(i, j)``, ``i < j``, within ``radius_m`` and ``j - i >= min_sep_steps``.

    Parameters
    ----------
    xy : (n, 2) float, m
    radius_m : float, m
    min_sep_steps : int

    Returns
    -------
    (p, 2) int64, sorted by i then j.
    """
    xy = np.asarray(xy, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"xy must have shape (n, 2), got {xy.shape}")
    if len(xy) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = cKDTree(xy).query_pairs(r=float(radius_m), output_type="ndarray").astype(np.int64)
    pairs = pairs[pairs[:, 1] - pairs[:, 0] >= max(int(min_sep_steps), 1)]
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return pairs[order]


def _find(parent: list[int], x: int) -> int:
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


def find_msps(xy: np.ndarray, radius_m: float, min_sep_steps: int,
              min_len_steps: int) -> list[MSP]:
    """Find the maximum segment pairs of a trajectory.

    Parameters
    ----------
    xy : (n, 2) float, m
        Trajectory positions (PF1, one per step end point).
    radius_m : float, m
        Link radius R (paper: 3 m).
    min_sep_steps : int
        Links between indices closer than this in the sequence are ignored.
    min_len_steps : int
        Both segments must span at least this many steps (``end - start``).

    Returns
    -------
    list of MSP, sorted by (a_start, b_start).

    Examples
    --------
    >>> xy = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [4, .5], [3.6, 1], [2.5, 1],
    ...                [1, 1], [0, 1]])
    >>> find_msps(xy, 1.2, min_sep_steps=2, min_len_steps=3)
    [MSP(a_start=0, a_end=3, b_start=8, b_end=5)]
    """
    pairs = link_pairs(xy, radius_m, min_sep_steps)
    if len(pairs) == 0:
        return []
    # blocks of consecutive j on each row i
    i, j = pairs[:, 0], pairs[:, 1]
    new_block = np.ones(len(pairs), dtype=bool)
    new_block[1:] = (i[1:] != i[:-1]) | (j[1:] != j[:-1] + 1)
    starts = np.flatnonzero(new_block)
    ends = np.r_[starts[1:], len(pairs)] - 1
    b_row = i[starts]
    b_lo = j[starts]
    b_hi = j[ends]
    nb = len(starts)
    parent = list(range(nb))
    # connect each block to the blocks of the previous row it overlaps or touches
    prev_row_blocks: list[int] = []
    cur_row = None
    cur_blocks: list[int] = []
    for k in range(nb):
        r = int(b_row[k])
        if r != cur_row:
            prev_row_blocks = cur_blocks if cur_row == r - 1 else []
            cur_row, cur_blocks = r, []
        for p in prev_row_blocks:
            if b_lo[k] <= b_hi[p] + 1 and b_hi[k] >= b_lo[p] - 1:
                ra, rb = _find(parent, k), _find(parent, p)
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
        cur_blocks.append(k)
    roots = np.array([_find(parent, k) for k in range(nb)])
    out: list[MSP] = []
    for root in np.unique(roots):
        ks = np.flatnonzero(roots == root)
        rows = b_row[ks].astype(np.float64)
        centres = 0.5 * (b_lo[ks] + b_hi[ks])
        a_lo, a_hi = int(rows.min()), int(rows.max())
        lo, hi = int(b_lo[ks].min()), int(b_hi[ks].max())
        if a_hi >= lo:
            a_hi = lo - 1
        if a_hi - a_lo < min_len_steps or hi - lo < min_len_steps:
            continue
        slope = np.cov(rows, centres)[0, 1] if len(ks) > 1 else 0.0
        if slope >= 0:
            out.append(MSP(a_lo, a_hi, lo, hi))
        else:
            out.append(MSP(a_lo, a_hi, hi, lo))
    out.sort(key=lambda s: (s.a_start, s.b_lo))
    return out
