"""Validation rules each reject a constructed counter-example; path splitting."""

from __future__ import annotations

import numpy as np
import pytest

from pfsurvey.closures.mapping import map_closures
from pfsurvey.closures.validate import (
    cost_scale,
    path_length,
    split_at_cost,
    split_warping_path,
    validate_match,
)


def _line(x0, x1, y, k):
    return np.column_stack([np.linspace(x0, x1, k), np.full(k, float(y))])


def test_valid_pair():
    n, m = _line(0, 5, 0, 40), _line(0, 5, 1, 40)
    v = validate_match(n, m, n, m)
    assert v.valid and v.rejected_by == ""
    assert v.len_n_m == pytest.approx(5) and v.mean_dist_m == pytest.approx(1)
    assert v.var_dist_m2 == pytest.approx(0, abs=1e-12)


def test_length_rule():
    n, m = _line(0, 2, 0, 20), _line(0, 2, 1, 20)  # 2 m < 2.5 m
    assert validate_match(n, m, n, m).rejected_by == "length"
    n, m = _line(0, 2.6, 0, 20), _line(0, 1.4, 1, 20)  # only one needs to be > 2.5 m
    assert validate_match(n, m, n, m).rejected_by == ""


def test_ratio_rule():
    n, m = _line(0, 6, 0, 40), _line(0, 2.9, 1, 40)  # 6 / 2.9 > 2
    assert validate_match(n, m, n, m).rejected_by == "ratio"
    still = np.zeros((10, 2))  # zero length: infinite ratio
    assert (
        validate_match(_line(0, 3, 0, 10), still, _line(0, 3, 0, 10), still).rejected_by == "ratio"
    )


def test_mean_distance_rule():
    n, m = _line(0, 5, 0, 40), _line(0, 5, 3.2, 40)
    assert validate_match(n, m, n, m).rejected_by == "mean_dist"


def test_variance_rule():
    n = _line(0, 10, 0, 40)
    m = np.column_stack([np.linspace(0, 10, 40), np.linspace(-4, 4, 40)])  # crossing
    v = validate_match(n, m, n, m)
    assert v.mean_dist_m < 3 and v.rejected_by == "var_dist"


def test_path_length():
    assert path_length(np.array([[0, 0], [3, 4], [3, 5]])) == pytest.approx(6)
    assert path_length(np.zeros((1, 2))) == 0.0


def test_split_at_horizontal_runs():
    i = np.arange(12)
    j = np.array([0, 1, 2, 2, 3, 3, 3, 3, 3, 4, 6, 7])  # run of 2 kept, run of 5 cut
    pieces = split_warping_path(i, j, max_run=2)
    assert [(a.tolist(), b.tolist()) for a, b in pieces] == [
        ([0, 1, 2, 3, 4], [0, 1, 2, 2, 3]),
        ([8, 9, 10, 11], [3, 4, 6, 7]),
    ]
    assert len(split_warping_path(i, j, max_run=4)) == 1


def test_map_closures_anti_parallel_and_separation():
    steps = np.arange(0, 30000, 500.0)  # 60 steps
    later = np.array([20000.0, 24000.0])  # steps 40..48
    earlier = np.array([8000.0, 4000.0])  # walked the other way: 16..8
    s, p, mt = map_closures(steps, later, earlier, min_sep_steps=10)
    assert s.tolist() == list(range(40, 49))
    assert p.tolist() == list(range(16, 7, -1))
    assert np.allclose(mt, 8000 - (steps[40:49] - 20000))
    s, _, _ = map_closures(
        steps, np.array([5000.0, 6000.0]), np.array([3000.0, 4000.0]), min_sep_steps=10
    )
    assert s.size == 0  # only 4 steps apart


def test_cost_scale_is_median_step_change():
    f = np.column_stack([np.arange(6.0), np.zeros(6)])  # moves 1 uT per sample
    assert cost_scale(f) == pytest.approx(1.0)
    f[3:] += 10.0  # one jump does not move the median
    assert cost_scale(f) == pytest.approx(1.0)
    assert cost_scale(np.zeros(1)) == 0.0


def test_split_at_cost_cuts_expensive_parts():
    i = np.arange(20)
    c = np.zeros(20)
    c[8:12] = 5.0  # a mismatching stretch
    pieces = split_at_cost(i, i + 3, c, limit=1.0, window=3)
    assert [(a[0], a[-1]) for a, _ in pieces] == [(0, 6), (13, 19)]
    assert all((b == a + 3).all() for a, b in pieces)
    assert split_at_cost(i, i, c + 2.0, limit=1.0, window=3) == []
    # a cheap path is one piece whatever the window (also when longer than the path)
    whole = split_at_cost(i[:3], i[:3], np.zeros(3), limit=1.0, window=10)
    assert len(whole) == 1 and whole[0][0].tolist() == [0, 1, 2]
