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
  or are at most one index apart (so a run may advance by 0, 1 or 2 indices per
  step: step-length differences, as in the example's repeated 6) and it does not
  move against the run's direction (judged over the last 4 rows). A block touching
  two runs of the same direction joins them; a run touching two blocks forks (each
  branch keeps the shared start), so an X-shaped crossing of a parallel and an
  anti-parallel run gives two MSPs, not one. Pairs contained in another pair of the
  same direction are dropped: what remains are the maximum ones.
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


def link_pairs(
    xy: np.ndarray, radius_m: float, min_sep_steps: int, max_sep_steps: int = 0
) -> np.ndarray:
    """All index pairs ``(i, j)``, ``i < j``, within ``radius_m`` and ``j - i >= min_sep_steps``
    (and ``j - i <= max_sep_steps`` when that is positive).

    Parameters
    ----------
    xy : (n, 2) float, m
    radius_m : float, m
    min_sep_steps : int
    max_sep_steps : int
        0: no upper limit.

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
    sep = pairs[:, 1] - pairs[:, 0]
    keep = sep >= max(int(min_sep_steps), 1)
    if max_sep_steps > 0:
        keep &= sep <= int(max_sep_steps)
    pairs = pairs[keep]
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return pairs[order]


@dataclass
class _Run:
    a_lo: int
    rows: list[int]
    centres: list[float]
    lo: int
    hi: int
    last: tuple[int, int]
    direction: int = 0  # +1 rising (parallel), -1 falling, 0 not yet known

    def extend(self, row: int, lo: int, hi: int, lookback: int) -> None:
        self.rows.append(row)
        self.centres.append(0.5 * (lo + hi))
        self.lo, self.hi = min(self.lo, lo), max(self.hi, hi)
        self.last = (lo, hi)
        k = max(0, len(self.centres) - 1 - lookback)
        diff = self.centres[-1] - self.centres[k]
        if abs(diff) >= 1.0:
            self.direction = 1 if diff > 0 else -1

    def copy(self) -> _Run:
        return _Run(
            self.a_lo,
            list(self.rows),
            list(self.centres),
            self.lo,
            self.hi,
            self.last,
            self.direction,
        )

    def merge(self, other: _Run) -> None:
        self.a_lo = min(self.a_lo, other.a_lo)
        self.lo, self.hi = min(self.lo, other.lo), max(self.hi, other.hi)
        if len(other.rows) > len(self.rows):
            self.rows, self.centres = other.rows, other.centres


_LOOKBACK = 4  # rows over which a run's direction is judged


def _row_blocks(pairs: np.ndarray) -> dict[int, list[tuple[int, int]]]:
    """Blocks of consecutive linked j per row i: ``{i: [(lo, hi), ...]}``."""
    i, j = pairs[:, 0], pairs[:, 1]
    new = np.ones(len(pairs), dtype=bool)
    new[1:] = (i[1:] != i[:-1]) | (j[1:] != j[:-1] + 1)
    starts = np.flatnonzero(new)
    ends = np.r_[starts[1:], len(pairs)] - 1
    out: dict[int, list[tuple[int, int]]] = {}
    for s, e in zip(starts, ends):
        out.setdefault(int(i[s]), []).append((int(j[s]), int(j[e])))
    return out


def _dominated(msps: list[MSP], chunk: int = 1 << 20) -> np.ndarray:
    """Which pairs lie inside another pair of the same direction.

    ``m`` is dominated when some other ``o`` with ``o.parallel == m.parallel`` has
    ``o.a_start <= m.a_start``, ``m.a_end <= o.a_end``, ``o.b_lo <= m.b_lo`` and
    ``m.b_hi <= o.b_hi``. Such an ``o`` starts within the longest A span before
    ``m`` ends, so only the pairs whose A starts in ``[m.a_end - L, m.a_start]`` (L the
    longest A span, in steps) are compared, in vectorised chunks of at most ``chunk``
    comparisons: the cost grows with the pairs times the pairs near each, not with the
    square of all pairs.

    Parameters
    ----------
    msps : list of MSP, distinct
    chunk : int
        Largest number of (pair, other pair) comparisons held at once.

    Returns
    -------
    (len(msps),) bool, True where a pair is dominated.
    """
    if not msps:
        return np.zeros(0, dtype=bool)
    arr = np.array(
        [(m.a_start, m.a_end, m.b_lo, m.b_hi, int(m.parallel)) for m in msps], dtype=np.int64
    )
    order = np.argsort(arr[:, 0], kind="stable")
    s = arr[order]
    longest = int((s[:, 1] - s[:, 0]).max())
    lo = np.searchsorted(s[:, 0], s[:, 1] - longest, side="left")
    hi = np.searchsorted(s[:, 0], s[:, 0], side="right")
    counts = hi - lo
    dom = np.zeros(len(s), dtype=bool)
    first = 0
    while first < len(s):
        # as many pairs as fit in one chunk of comparisons (at least one)
        ends = np.cumsum(counts[first:])
        last = first + max(1, int(np.searchsorted(ends, chunk, side="right")))
        k = np.repeat(np.arange(first, last), counts[first:last])
        starts = np.repeat(lo[first:last], counts[first:last])
        offsets = np.arange(len(k)) - np.repeat(
            np.cumsum(counts[first:last]) - counts[first:last], counts[first:last]
        )
        o = starts + offsets
        m_, o_ = s[k], s[o]
        hit = (
            (o != k)
            & (o_[:, 4] == m_[:, 4])
            & (o_[:, 0] <= m_[:, 0])
            & (m_[:, 1] <= o_[:, 1])
            & (o_[:, 2] <= m_[:, 2])
            & (m_[:, 3] <= o_[:, 3])
        )
        dom[first:last] = np.bincount(k[hit] - first, minlength=last - first) > 0
        first = last
    out = np.empty(len(s), dtype=bool)
    out[order] = dom
    return out


def find_msps(
    xy: np.ndarray,
    radius_m: float,
    min_sep_steps: int,
    min_len_steps: int,
    max_sep_steps: int = 0,
) -> list[MSP]:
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
    max_sep_steps : int
        Links between indices further apart than this are ignored (0: none ignored, the
        paper's search): caps how far back a pass looks for earlier passes.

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
    pairs = link_pairs(xy, radius_m, min_sep_steps, max_sep_steps)
    if len(pairs) == 0:
        return []
    blocks = _row_blocks(pairs)
    active: list[_Run] = []
    done: list[_Run] = []
    for row in range(int(pairs[0, 0]), int(pairs[-1, 0]) + 2):
        row_blocks = blocks.get(row, [])
        claims: list[list[_Run]] = [[] for _ in row_blocks]
        for run in active:
            plo, phi = run.last
            pc = 0.5 * (plo + phi)
            children = []
            for b, (lo, hi) in enumerate(row_blocks):
                if lo > phi + 1 or hi < plo - 1:
                    continue
                step = 0.5 * (lo + hi) - pc
                if run.direction * step < -1.0:  # turns against the run's direction
                    continue
                children.append(b)
            if not children:
                done.append(run)
            for n, b in enumerate(children):  # a fork continues a copy on each branch
                claims[b].append(run if n == 0 else run.copy())
        active = []
        for b, (lo, hi) in enumerate(row_blocks):
            if not claims[b]:
                claims[b] = [_Run(row, [], [], lo, hi, (lo, hi))]
            by_dir: dict[int, _Run] = {}
            for run in claims[b]:
                run.extend(row, lo, hi, _LOOKBACK)
                if run.direction in by_dir:
                    by_dir[run.direction].merge(run)
                else:
                    by_dir[run.direction] = run
            active.extend(by_dir.values())
    done.extend(active)
    found: set[MSP] = set()
    for run in done:
        a_lo, a_hi = run.a_lo, max(run.rows)
        lo, hi = run.lo, run.hi
        if a_hi >= lo:
            a_hi = lo - 1
        if a_hi - a_lo < min_len_steps or hi - lo < min_len_steps:
            continue
        rows = np.asarray(run.rows, dtype=np.float64)
        slope = np.cov(rows, run.centres)[0, 1] if len(rows) > 1 else 0.0
        found.add(MSP(a_lo, a_hi, lo, hi) if slope >= 0 else MSP(a_lo, a_hi, hi, lo))
    kept = list(found)  # the set's order: ties in the sort below keep it
    out = [m for m, d in zip(kept, _dominated(kept)) if not d]
    out.sort(key=lambda s: (s.a_start, s.b_lo, s.a_end, s.b_hi))
    return out
