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
    clear, cx0, cy0, res, cnx, cny = fp.clearance_args()
    assert clear.dtype == np.float32 and clear.size == cnx * cny and (clear >= 0).all()
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1, 21, 20000), rng.uniform(-1, 11, 20000)
    i, j = np.floor((x - cx0) / res).astype(int), np.floor((y - cy0) / res).astype(int)
    ok = (i >= 0) & (i < cnx) & (j >= 0) & (j < cny)
    assert 0.5 < ok.mean() < 1.0  # the raster covers the floor's bounds
    x, y, i, j = x[ok], y[ok], i[ok], j[ok]
    assert (clear[j * cnx + i] <= fp.nearest_wall_distance(x, y)).all()
    assert (clear > 0.5).any()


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
    args = fp.kernel_args()
    empty = (np.empty((0, 4)),) + args[1:]
    c, *rest = build_clearance(empty, fp.bounds)
    assert (c == 0).all()
