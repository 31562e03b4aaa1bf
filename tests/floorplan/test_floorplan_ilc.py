"""The fast crossing query against shapely on a real ILC20 floor (site1/F1, MIT licence).

Uses the copy of the floor under tests/data/ilc20/site1/F1 so the suite stands alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely

from pfsurvey.floorplan import Floorplan
from pfsurvey.io.ilc_floor import read_ilc_floor

FLOOR = Path(__file__).resolve().parents[1] / "data" / "ilc20" / "site1" / "F1"


@pytest.fixture(scope="module")
def ilc():
    g, _ = read_ilc_floor(FLOOR)
    return Floorplan.from_geometry(g)


def _moves(fp: Floorplan, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Mixed move sets, each an (n, 4) array x0, y0, x1, y1 (m)."""
    w = fp.walls
    q0, q1 = w[:, :2], w[:, 2:]
    d = q1 - q0
    length = np.hypot(d[:, 0], d[:, 1])
    minx, miny, maxx, maxy = fp.bounds

    def pick(n):
        return rng.choice(len(w), size=n, p=length / length.sum())

    def heading(n, lo, hi):
        th = rng.uniform(0, 2 * np.pi, n)
        ln = rng.uniform(lo, hi, n)
        return np.c_[ln * np.cos(th), ln * np.sin(th)]

    out = {}
    # particle steps near walls: start within ~0.5 m of a wall, 0.2-1.5 m long
    n = 40000
    k = pick(n)
    p = q0[k] + rng.random(n)[:, None] * d[k] + rng.normal(0, 0.5, (n, 2))
    out["short_near_walls"] = np.c_[p, p + heading(n, 0.2, 1.5)]
    # long random moves, end points up to 20 m outside the floor's bounds (off the grid)
    n = 20000
    a = np.c_[rng.uniform(minx - 20, maxx + 20, n), rng.uniform(miny - 20, maxy + 20, n)]
    short = rng.random(n) < 0.5
    b = np.c_[rng.uniform(minx - 20, maxx + 20, n), rng.uniform(miny - 20, maxy + 20, n)]
    b[short] = a[short] + heading(short.sum(), 1.5, 30.0)
    out["long_random"] = np.c_[a, b]
    # moves ending on a wall (interpolated: on it up to rounding)
    n = 10000
    k = pick(n)
    e = q0[k] + rng.random(n)[:, None] * d[k]
    out["end_on_wall"] = np.c_[e + heading(n, 0.05, 1.5), e]
    # moves from / to wall vertices exactly
    n = 10000
    k = rng.integers(0, len(w), n)
    v = np.where(rng.random(n)[:, None] < 0.5, q0[k], q1[k])
    s = v + heading(n, 0.05, 1.5)
    # half of them aim a few ulps beside the vertex instead (exact predicates decide)
    near = rng.random(n) < 0.5
    for _ in range(3):
        tgt = v + rng.choice([-1.0, 1.0], size=(n, 2)) * 1e3
        v = np.where(near[:, None] & (rng.random((n, 2)) < 0.7), np.nextafter(v, tgt), v)
    to_v = rng.random(n) < 0.5
    out["vertex"] = np.where(to_v[:, None], np.c_[s, v], np.c_[v, s])
    # collinear moves along walls: sub-segments, overlaps, extensions past the ends
    n = 10000
    k = pick(n)
    t = np.sort(rng.uniform(-0.6, 1.6, (n, 2)), axis=1)
    out["collinear_interp"] = np.c_[q0[k] + t[:, :1] * d[k], q0[k] + t[:, 1:] * d[k]]
    n = 10000
    k = rng.integers(0, len(w), n)
    f = rng.uniform(0.01, 1.0, n)[:, None]
    kind = rng.integers(0, 4, n)
    ext = q1[k] + f * d[k]
    cases = [
        np.c_[q0[k], q1[k]],  # the wall itself
        np.c_[q1[k], ext],  # collinear, touching at the end vertex
        np.c_[ext, ext + f * d[k]],  # collinear beyond the end, disjoint
        np.c_[q0[k] - f * d[k], ext],
    ]  # collinear, covering the wall
    out["collinear_vertex"] = np.choose(kind[:, None], cases)
    # axis-parallel moves through the y (or x) of wall vertices: tangent touches
    n = 5000
    k = rng.integers(0, len(w), n)
    v = np.where(rng.random(n)[:, None] < 0.5, q0[k], q1[k])
    dx = rng.uniform(-1.5, 1.5, n)
    horiz = rng.random(n) < 0.5
    a = v + np.where(horiz[:, None], np.c_[dx, np.zeros(n)], np.c_[np.zeros(n), dx])
    b = (
        v
        - np.where(horiz[:, None], np.c_[dx, np.zeros(n)], np.c_[np.zeros(n), dx])
        * rng.uniform(-1, 1, n)[:, None]
    )
    out["axis_through_vertex"] = np.c_[a, b]
    # zero-length moves: on walls (vertices, interpolated) and near them
    n = 5000
    k = pick(n)
    z = np.where(
        rng.random(n)[:, None] < 0.3,
        q0[k],
        q0[k]
        + rng.random(n)[:, None] * d[k]
        + rng.normal(0, 1e-3, (n, 2)) * (rng.random(n)[:, None] < 0.5),
    )
    out["zero_length"] = np.c_[z, z]
    return out


def test_crossing_matches_shapely_on_real_floor(ilc):
    rng = np.random.default_rng(20)
    sets = _moves(ilc, rng)
    total = sum(len(m) for m in sets.values())
    assert total >= 100_000
    report = {}
    for name, m in sets.items():
        fast = ilc.crosses(m[:, 0], m[:, 1], m[:, 2], m[:, 3])
        oracle = ilc.crosses_shapely(m[:, 0], m[:, 1], m[:, 2], m[:, 3])
        report[name] = (int((fast != oracle).sum()), float(oracle.mean()))
    mismatches = {k: v for k, v in report.items() if v[0]}
    assert not mismatches, report
    # every set exercises both outcomes
    for name, (_, rate) in report.items():
        assert 0.0 < rate < 1.0, (name, rate)


def test_crossing_independent_of_cell_size(ilc):
    rng = np.random.default_rng(21)
    m = _moves(ilc, rng)
    m = np.vstack([m["short_near_walls"][:5000], m["long_random"][:5000]])
    ref = ilc.crosses(*m.T)
    g, _ = read_ilc_floor(FLOOR)
    for cell in (0.7, 5.0, 40.0):
        assert np.array_equal(Floorplan.from_geometry(g, cell_m=cell).crosses(*m.T), ref)


def test_ilc_rooms_and_walkable(ilc):
    rng = np.random.default_rng(22)
    minx, miny, maxx, maxy = ilc.bounds
    x = rng.uniform(minx - 5, maxx + 5, 20000)
    y = rng.uniform(miny - 5, maxy + 5, 20000)
    inside = ilc.contains(x, y)
    assert np.array_equal(inside, shapely.intersects_xy(ilc.walkable, x, y))
    idx = ilc.room_index(x, y)
    assert np.array_equal(idx >= 0, inside)  # ILC rooms are the walkable parts
    for r in np.unique(idx[idx >= 0])[:10]:
        assert shapely.intersects_xy(ilc.rooms[r][1], x[idx == r], y[idx == r]).all()
    a = ilc.parallel_angle(x, y, x + 0.5, y + 0.3, room_radius_m=10.0)
    ok = ~np.isnan(a)
    assert ok.mean() > 0.3 and np.all((a[ok] >= 0) & (a[ok] <= np.pi / 2 + 1e-15))
