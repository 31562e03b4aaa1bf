"""MSP search: the paper's 9-step example, parallel runs, the separation rule."""

from __future__ import annotations

import numpy as np

from pfsurvey.closures.msp import MSP, find_msps, link_pairs

# The paper's Figure 9 situation: 0..3 walk out, 4 turns, 5..8 come back; moving 0..3
# the linked indices are 8, 7, 6 and (6, 5): index 6 is within R of both 2 and 3.
PAPER_XY = np.array(
    [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0.5], [3.6, 1], [2.5, 1], [1, 1], [0, 1]], dtype=float
)


def test_paper_nine_step_example():
    pairs = link_pairs(PAPER_XY, 1.2, min_sep_steps=2)
    assert [tuple(p) for p in pairs] == [(0, 8), (1, 7), (2, 6), (3, 5), (3, 6)]
    observed = [j for _, j in sorted(pairs.tolist(), key=lambda p: (p[0], -p[1]))]
    assert observed == [8, 7, 6, 6, 5]
    msps = find_msps(PAPER_XY, 1.2, min_sep_steps=2, min_len_steps=3)
    assert msps == [MSP(0, 3, 8, 5)]
    assert not msps[0].parallel


def test_min_len_and_min_sep():
    assert find_msps(PAPER_XY, 1.2, min_sep_steps=2, min_len_steps=4) == []
    # with a larger separation 3<->5 and then 3<->6 are excluded: the run gets shorter
    assert find_msps(PAPER_XY, 1.2, min_sep_steps=3, min_len_steps=2) == [MSP(0, 3, 8, 6)]
    assert find_msps(PAPER_XY, 1.2, min_sep_steps=4, min_len_steps=2) == [MSP(0, 2, 8, 6)]


def test_neighbours_alone_give_no_msp():
    xy = np.column_stack([np.arange(50) * 0.75, np.zeros(50)])  # one straight line
    assert len(link_pairs(xy, 3.0, min_sep_steps=1)) > 0  # neighbours are linked ...
    assert len(link_pairs(xy, 3.0, min_sep_steps=10)) == 0  # ... but not 10 steps apart
    assert find_msps(xy, 3.0, min_sep_steps=10, min_len_steps=4) == []
    assert find_msps(xy, 3.0, min_sep_steps=1, min_len_steps=4) == []  # A would overlap B


def test_parallel_loop_walked_twice():
    t = np.linspace(0, 4 * np.pi, 160, endpoint=False)  # a circle of radius 8 m, twice
    xy = 8 * np.column_stack([np.cos(t), np.sin(t)])
    msps = find_msps(xy, 3.0, min_sep_steps=10, min_len_steps=4)
    assert len(msps) == 1
    m = msps[0]
    assert m.parallel
    assert m.a_start == 0 and m.b_end == 159
    assert m.b_start - m.a_start > 60 and m.a_end < m.b_start


def _three_passes() -> tuple[np.ndarray, int]:
    """Out along y=0, back along y=1 (anti-parallel), out again along y=-1 (parallel):
    (3n, 2) positions, n steps a pass."""
    x = np.arange(0, 30, 0.75)
    n = len(x)
    xy = np.vstack(
        [
            np.column_stack([x, np.zeros(n)]),
            np.column_stack([x[::-1], np.ones(n)]),
            np.column_stack([x, -np.ones(n)]),
        ]
    )
    return xy, n


def test_two_separate_revisits():
    xy, n = _three_passes()
    msps = find_msps(xy, 1.5, min_sep_steps=10, min_len_steps=4)
    # pass 1 meets pass 2 (anti-parallel) and pass 3 (parallel); 2 and 3 are 2 m apart.
    # The two runs share their first rows (an X in the link matrix) but stay separate.
    assert len(msps) == 2
    anti, para = sorted(msps, key=lambda m: m.parallel)
    assert not anti.parallel and para.parallel
    assert anti.a_start == 0 and anti.a_end >= 30 and n <= anti.b_end and anti.b_start <= 2 * n + 3
    assert para.a_start == 0 and para.a_end == n - 1 and para.b_end == 3 * n - 1
    assert para.b_start >= 2 * n - 3


def test_max_sep_drops_only_the_links_further_back():
    # the three passes above: with links at most 1.5 passes back, pass 3 meets pass 2 only
    xy, n = _three_passes()
    every = link_pairs(xy, 2.5, min_sep_steps=10)
    near = link_pairs(xy, 2.5, min_sep_steps=10, max_sep_steps=int(1.5 * n))
    sep = every[:, 1] - every[:, 0]
    assert np.array_equal(near, every[sep <= int(1.5 * n)])
    assert (sep > 1.5 * n).any()  # something was dropped
    assert find_msps(xy, 2.5, 10, 4, max_sep_steps=0) == find_msps(xy, 2.5, 10, 4)
    capped = find_msps(xy, 2.5, 10, 4, max_sep_steps=int(1.5 * n))
    assert capped and all(m.b_hi - m.a_start <= 1.5 * n + n for m in capped)
    assert not any(m.a_start < n // 2 and m.b_hi >= 2 * n + n // 2 for m in capped)
