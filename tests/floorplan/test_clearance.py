"""The clearance early-out of the wall-crossing test gives exactly the full test's answers."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, box

from pfsurvey.floorplan import FloorGeometry, Floorplan
from pfsurvey.floorplan.kernels import build_clearance, crosses_clear_kernel, crosses_kernel


@pytest.fixture(scope="module")
def fp():
    walkable = box(0, 0, 20, 10)
    walls = (
        LineString(walkable.exterior.coords),
        LineString([(0, 3), (4, 3)]),
        LineString([(5, 3), (14, 3)]),
        LineString([(10, 3), (10, 10)]),
        LineString([(12.3, 5.1), (17.9, 8.7)]),  # a diagonal wall
        LineString([(14, 3), (14, 3.2)]),
    )
    g = FloorGeometry(
        walkable=walkable, walls=walls, rooms=(), doors=(), obstacles=(), properties={}
    )
    return Floorplan.from_geometry(g, cell_m=2.0)


def _both(fp, x0, y0, x1, y1):
    a = [np.ascontiguousarray(v, np.float64) for v in (x0, y0, x1, y1)]
    full = np.empty(a[0].size, np.bool_)
    fast = np.empty(a[0].size, np.bool_)
    crosses_kernel(*a, *fp.kernel_args(), full)
    crosses_clear_kernel(*a, *fp.kernel_args(), *fp.clearance_args(), fast)
    return full, fast


def test_clearance_is_a_lower_bound(fp):
    clear, cx0, cy0, res, cnx, cny, near_start, near_walls, near_h2 = fp.clearance_args()
    assert clear.dtype == np.float32 and clear.size == cnx * cny and (clear >= 0).all()
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1, 21, 20000), rng.uniform(-1, 11, 20000)
    i, j = np.floor((x - cx0) / res).astype(int), np.floor((y - cy0) / res).astype(int)
    ok = (i >= 0) & (i < cnx) & (j >= 0) & (j < cny)
    assert 0.5 < ok.mean() < 1.0  # the raster covers the floor's bounds
    x, y, i, j = x[ok], y[ok], i[ok], j[ok]
    assert (clear[j * cnx + i] <= fp.nearest_wall_distance(x, y)).all()
    assert (clear > 0.5).any()
    assert near_start.size == cnx * cny + 1 and near_walls.size == near_start[-1] > 0
    assert near_h2 == 1.0


def test_near_lists_hold_every_wall_in_reach(fp):
    clear, cx0, cy0, res, cnx, cny, near_start, near_walls, near_h2 = fp.clearance_args()
    cx = cx0 + (np.arange(cnx) + 0.5) * res
    cy = cy0 + (np.arange(cny) + 0.5) * res
    reach = np.sqrt(near_h2) + 0.5 * np.sqrt(2.0) * res
    w = fp.walls
    for c in np.random.default_rng(3).choice(cnx * cny, 300, replace=False):
        px, py = cx[c % cnx], cy[c // cnx]
        listed = set(near_walls[near_start[c] : near_start[c + 1]].tolist())
        for k in range(len(w)):
            # distance from the centre to wall k (shapely)
            dist = LineString([(w[k, 0], w[k, 1]), (w[k, 2], w[k, 3])]).distance(
                box(px, py, px, py)
            )
            if dist <= reach:
                assert k in listed


def test_same_answers_as_the_full_test(fp):
    rng = np.random.default_rng(1)
    n = 100_000
    x0, y0 = rng.uniform(-2, 22, n), rng.uniform(-2, 12, n)
    ln, th = rng.exponential(0.8, n), rng.uniform(-np.pi, np.pi, n)
    x1, y1 = x0 + ln * np.cos(th), y0 + ln * np.sin(th)
    full, fast = _both(fp, x0, y0, x1, y1)
    assert np.array_equal(full, fast)
    assert np.array_equal(fp.crosses(x0, y0, x1, y1), fp.crosses_shapely(x0, y0, x1, y1))
    assert 0.05 < full.mean() < 0.95


def test_touching_exactly_and_non_finite(fp):
    # end points exactly on a wall, grazing moves, zero-length moves, huge and NaN coordinates
    x0 = np.array([5.0, 9.0, 10.0, 6.0, 6.0, np.nan, 1e300, 3.0, 2.0])
    y0 = np.array([2.0, 5.0, 5.0, 6.0, 6.0, 1.0, 1.0, 1.5, 5.0])
    x1 = np.array([5.0, 10.0, 10.0, 6.0, 6.0 + 1e-9, 2.0, 2.0, 3.0, 2.0])
    y1 = np.array([3.0, 5.0, 5.0, 6.0, 6.0, 1.0, 1.0, 1.5 + 1e-12, 5.0])
    full, fast = _both(fp, x0, y0, x1, y1)
    assert np.array_equal(full, fast)
    assert full.tolist() == [True, True, True, False, False, True, True, False, False]


def test_no_walls_and_coarse_raster(fp):
    clear, *_ = build_clearance(fp.kernel_args(), fp.bounds, res_m=0.01, max_cells=1000)
    assert clear.size <= 1100
    *_, near_start, near_walls, near_h2 = build_clearance(fp.kernel_args(), fp.bounds, max_near=5)
    assert near_h2 < 0 and near_walls.size == 0  # too many entries: no lists
    x0, y0 = np.array([5.0, 5.0]), np.array([2.5, 1.0])
    x1, y1 = np.array([5.0, 5.5]), np.array([3.5, 1.0])
    out = np.empty(2, np.bool_)
    ca = build_clearance(fp.kernel_args(), fp.bounds, max_near=5)
    crosses_clear_kernel(x0, y0, x1, y1, *fp.kernel_args(), *ca, out)
    assert out.tolist() == [True, False]
    # no walls at all: every finite move is clear, non-finite ones still count as crossing
    args = fp.kernel_args()
    empty = (np.empty((0, 4)), np.zeros(args[1].size, np.int64), args[2][:0], args[3][:0])
    empty += args[4:]
    ca = build_clearance(empty, fp.bounds)
    assert (ca[0] > 1.5).all() and ca[7].size == 0
    x0 = np.array([1.0, 2.0, np.nan, 1.0])
    y0 = np.array([1.0, 2.0, 1.0, 1.0])
    x1 = np.array([4.0, 2.5, 1.0, np.inf])
    y1 = np.array([4.0, 2.5, 1.0, 1.0])
    full, fast = np.empty(4, np.bool_), np.empty(4, np.bool_)
    crosses_kernel(x0, y0, x1, y1, *empty, full)
    crosses_clear_kernel(x0, y0, x1, y1, *empty, *ca, fast)
    assert np.array_equal(full, fast) and fast.tolist() == [False, False, True, True]


def test_same_answers_near_walls(fp):
    # moves starting within 0.6 m of a wall (grazing, touching, crossing), up to 2.5 m long
    rng = np.random.default_rng(2)
    n = 100_000
    w = fp.walls[rng.integers(0, len(fp.walls), n)]
    t = rng.uniform(-0.1, 1.1, n)
    x0 = w[:, 0] + t * (w[:, 2] - w[:, 0]) + rng.uniform(-0.6, 0.6, n)
    y0 = w[:, 1] + t * (w[:, 3] - w[:, 1]) + rng.uniform(-0.6, 0.6, n)
    ln, th = rng.uniform(0.0, 2.5, n), rng.uniform(-np.pi, np.pi, n)
    x1, y1 = x0 + ln * np.cos(th), y0 + ln * np.sin(th)
    full, fast = _both(fp, x0, y0, x1, y1)
    assert np.array_equal(full, fast)
    assert 0.2 < full.mean() < 0.9
