"""Floorplan model on a synthetic floor: crossing, rooms, walkable, parallel angle, errors."""

from __future__ import annotations

import json
import math
import pickle
from fractions import Fraction

import numba
import numpy as np
import pytest
import shapely
import shapely.affinity
from shapely.geometry import LineString, box

from pfsurvey.errors import InputError
from pfsurvey.floorplan import FloorGeometry, Floorplan, write_floorplan
from pfsurvey.floorplan.kernels import crosses_kernel, orient, segments_intersect


def _geometry():
    """20 m x 10 m box: corridor y in [0, 3], rooms A (x < 10) and B above it.

    The corridor wall y = 3 has door gaps x in [4, 5] (to A) and [14, 15] (to B); a 0.2 m
    door jamb stands at x = 14.
    """
    walkable = box(0, 0, 20, 10)
    walls = (
        LineString(walkable.exterior.coords),
        LineString([(0, 3), (4, 3)]),
        LineString([(5, 3), (14, 3)]),
        LineString([(15, 3), (20, 3)]),
        LineString([(10, 3), (10, 10)]),
        LineString([(14, 3), (14, 3.2)]),
    )
    rooms = (("corridor", box(0, 0, 20, 3)), ("A", box(0, 3, 10, 10)), ("B", box(10, 3, 20, 10)))
    doors = (
        (LineString([(4, 3), (5, 3)]), ("corridor", "A")),
        (LineString([(14, 3), (15, 3)]), ("corridor", "B")),
    )
    return FloorGeometry(
        walkable=walkable,
        walls=walls,
        rooms=rooms,
        doors=doors,
        obstacles=(),
        properties={"floor": "T"},
    )


@pytest.fixture(scope="module")
def fp():
    return Floorplan.from_geometry(_geometry(), cell_m=2.0)


def test_construction(fp):
    assert fp.room_names == ("corridor", "A", "B")
    assert fp.walls.shape == (4 + 3 + 1 + 1, 4)
    assert fp.walls.dtype == np.float64 and not fp.walls.flags.writeable
    assert fp.bounds == (0.0, 0.0, 20.0, 10.0)
    assert len(fp.doors) == 2
    # every wall is registered in the grid, in the cells of its box
    assert set(fp.cell_walls.tolist()) == set(range(fp.walls.shape[0]))
    assert fp.cell_start[-1] == fp.cell_walls.size
    with pytest.raises(ValueError):
        fp.walls[0, 0] = 1.0


def test_walls_from_walkable_when_none_given():
    g = FloorGeometry(
        walkable=box(0, 0, 4, 2).difference(box(1, 0.5, 2, 1.5)),
        walls=(),
        rooms=(),
        doors=(),
        obstacles=(),
        properties={},
    )
    fp = Floorplan.from_geometry(g)
    assert fp.walls.shape == (8, 4)  # outer ring + hole, 4 segments each
    assert fp.crosses([0.5], [1.0], [1.5], [1.0])[0]  # into the hole
    assert not fp.crosses([0.5], [0.2], [3.5], [0.2])[0]


CASES = [
    # (x0, y0, x1, y1, expected)
    ((4.5, 2.0, 4.5, 4.0), False),  # through door A
    ((2.0, 2.0, 2.0, 4.0), True),  # through the corridor wall
    ((1.0, 1.5, 19.0, 1.5), False),  # along the corridor
    ((2.0, 2.0, 2.0, 3.0), True),  # ends exactly on a wall
    ((4.0, 2.0, 4.0, 3.0), True),  # ends on the door jamb's end point
    ((4.2, 3.0, 4.8, 3.0), False),  # collinear with the wall, inside the door gap
    ((1.0, 3.0, 2.0, 3.0), True),  # collinear, overlapping a wall
    ((3.5, 3.0, 4.0, 3.0), True),  # collinear, touching a wall's end
    ((4.5, 3.0, 4.9, 3.0), False),
    ((-5.0, 5.0, 25.0, 5.0), True),  # leaves the grid on both sides, crosses 3 walls
    ((-5.0, -5.0, -1.0, -1.0), False),  # entirely off the grid
    ((-100.0, -50.0, 120.0, -40.0), False),
    ((-100.0, -50.0, 120.0, 60.0), True),  # long, diagonal, off the grid at both ends
    ((2.0, 3.0, 2.0, 3.0), True),  # zero-length move on a wall
    ((2.0, 2.0, 2.0, 2.0), False),  # zero-length move in free space
    ((14.5, 2.5, 13.9, 3.1), True),  # clips the 0.2 m jamb (still a wall for crossing)
    ((14.5, 2.5, 14.5, 3.5), False),  # through door B
    ((9.0, 5.0, 11.0, 5.0), True),  # A -> B through the partition
    ((10.0, 12.0, 10.0, 10.0), True),  # from outside to the outer wall's corner region
]


def test_crossing_cases(fp):
    arr = np.array([c for c, _ in CASES])
    exp = np.array([e for _, e in CASES])
    got = fp.crosses(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3])
    ora = fp.crosses_shapely(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3])
    assert ora.tolist() == exp.tolist()
    assert got.tolist() == exp.tolist()


def test_crossing_lattice_degeneracies(fp):
    """End points on a 0.5 m lattice: many exact collinear/touching cases vs shapely."""
    rng = np.random.default_rng(3)
    n = 20000
    p = rng.integers(-4, 45, size=(n, 4)) * 0.5
    p[:, [1, 3]] = np.clip(p[:, [1, 3]], -2, 22)
    short = rng.random(n) < 0.7
    p[short, 2:] = p[short, :2] + rng.integers(-3, 4, size=(short.sum(), 2)) * 0.5
    got = fp.crosses(p[:, 0], p[:, 1], p[:, 2], p[:, 3])
    ora = fp.crosses_shapely(p[:, 0], p[:, 1], p[:, 2], p[:, 3])
    assert 0.2 < ora.mean() < 0.9
    assert np.array_equal(got, ora)


def test_crosses_shapes_broadcast(fp):
    x0 = np.full((3, 2), 2.0)
    out = fp.crosses(x0, 2.0, 2.0, np.array([2.5, 4.0]))
    assert out.shape == (3, 2)
    assert out[:, 1].all() and not out[:, 0].any()


def test_orientation_exact_near_degenerate():
    # points on y = x at large coordinates, perturbed by one ulp: the naive determinant is
    # 0 or the wrong sign, the exact predicate is not
    a = 1e15
    assert orient(0.0, 0.0, 1.0, 1.0, a, a) == 0
    assert orient(0.0, 0.0, 1.0, 1.0, a, np.nextafter(a, 2 * a)) == 1
    assert orient(0.0, 0.0, 1.0, 1.0, a, np.nextafter(a, 0.0)) == -1
    # interpolated points on random segments: compare with exact rational arithmetic
    rng = np.random.default_rng(11)
    for _ in range(3000):
        ax, ay, bx, by = rng.uniform(-300, 300, 4)
        t = rng.uniform(-1, 2)
        cx, cy = ax + t * (bx - ax), ay + t * (by - ay)
        fax, fay, fbx, fby, fcx, fcy = map(Fraction, (ax, ay, bx, by, cx, cy))
        det = (fax - fcx) * (fby - fcy) - (fay - fcy) * (fbx - fcx)
        assert orient(ax, ay, bx, by, cx, cy) == (det > 0) - (det < 0)
    assert segments_intersect(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 2.0, 0.0)
    assert not segments_intersect(0.0, 0.0, 1.0, 0.0, np.nextafter(1.0, 2.0), 0.0, 2.0, 0.0)


def test_raw_kernel_callable_from_njit(fp):
    @numba.njit
    def filter_step(
        x0, y0, x1, y1, walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny
    ):
        hit = np.empty(x0.shape[0], np.bool_)
        crosses_kernel(
            x0, y0, x1, y1, walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny, hit
        )
        return hit.sum()

    arr = np.array([c for c, _ in CASES])
    n_hit = filter_step(
        arr[:, 0].copy(), arr[:, 1].copy(), arr[:, 2].copy(), arr[:, 3].copy(), *fp.kernel_args()
    )
    assert n_hit == sum(e for _, e in CASES)


def test_room_index_and_room_of(fp):
    x = np.array([5.0, 2.0, 15.0, 30.0, 10.0, 4.5, -0.0, 20.0, 19.99])
    y = np.array([1.0, 8.0, 8.0, 5.0, 5.0, 3.0, 0.0, 10.0, 9.99])
    idx = fp.room_index(x, y)
    # boundary points belong to the first room covering them (corridor before A before B)
    assert idx.tolist() == [0, 1, 2, -1, 1, 0, 0, 2, 2]
    assert fp.room_of(x, y).tolist() == [
        "corridor",
        "A",
        "B",
        None,
        "A",
        "corridor",
        "corridor",
        "B",
        "B",
    ]


def _first_room(rooms, x, y):
    out = np.full(x.shape, -1)
    for r, (_, poly) in enumerate(rooms):
        hit = shapely.intersects_xy(poly, x, y) & (out < 0)
        out[hit] = r
    return out


def test_room_index_and_contains_match_shapely(fp):
    rng = np.random.default_rng(5)
    n = 20000
    x = rng.uniform(-2, 22, n)
    y = rng.uniform(-2, 12, n)
    # a third on the 0.25 m lattice: many points exactly on room / walkable boundaries
    lat = rng.random(n) < 0.33
    x[lat] = np.round(x[lat] * 4) / 4
    y[lat] = np.round(y[lat] * 4) / 4
    assert np.array_equal(fp.room_index(x, y), _first_room(fp.rooms, x, y))
    assert np.array_equal(fp.contains(x, y), shapely.intersects_xy(fp.walkable, x, y))
    assert fp.contains(x, y).sum() < n


def test_parallel_angle_basic(fp):
    deg = math.radians
    moves = np.array(
        [
            [1.0, 1.5, 2.0, 1.5],  # along the corridor
            [1.0, 1.5, 1.0 + math.cos(deg(30)), 1.5 + math.sin(deg(30))],  # 30 deg in corridor
            [
                1.0,
                1.5,
                1.0 + math.cos(deg(80)),
                1.5 + math.sin(deg(80)),
            ],  # 80: end walls are 10 off
            [3.0, 6.0, 3.0 + math.cos(deg(45)), 6.0 + math.sin(deg(45))],  # 45 deg in room A
            [3.0, 6.0, 3.0 - math.cos(deg(20)), 6.0 - math.sin(deg(20))],  # backwards, 20 deg
            [3.0, 6.0, 3.0, 6.0],  # zero length -> NaN
            [50.0, 50.0, 51.0, 50.0],  # nowhere near a wall
        ]
    )
    a = fp.parallel_angle(*moves.T)
    np.testing.assert_allclose(a[:5], [0, deg(30), deg(10), deg(45), deg(20)], atol=1e-12)
    assert np.isnan(a[5]) and np.isnan(a[6])
    assert np.all((a[:5] >= 0) & (a[:5] <= math.pi / 2))


def test_parallel_angle_outside_rooms_uses_radius(fp):
    deg = math.radians
    # end point outside every room, 1 m left of the west wall (vertical): 30 deg off vertical
    m = [-1.5, 5.0, -1.5 + math.cos(deg(60)), 5.0 + math.sin(deg(60))]
    np.testing.assert_allclose(fp.parallel_angle(*m), deg(30), atol=1e-12)
    assert np.isnan(fp.parallel_angle(*m, radius_m=0.5))


def test_parallel_angle_room_radius_and_jambs():
    deg = math.radians
    walkable = box(0, 0, 10, 2)
    walls = (
        LineString([(0, 0), (10, 0)]),
        LineString([(0, 2), (10, 2)]),
        LineString([(5, 0), (5, 0.2)]),
    )  # a jamb, 0.2 m
    g = FloorGeometry(
        walkable=walkable,
        walls=walls,
        rooms=(("c", walkable),),
        doors=(),
        obstacles=(),
        properties={},
    )
    up = [5.0, 0.9, 5.0, 1.0]
    fp = Floorplan.from_geometry(g)
    np.testing.assert_allclose(fp.parallel_angle(*up), math.pi / 2, atol=1e-12)
    # without rooms every wall within radius_m counts, the jamb only once it is long enough
    g_open = FloorGeometry(
        walkable=walkable, walls=walls, rooms=(), doors=(), obstacles=(), properties={}
    )
    np.testing.assert_allclose(
        Floorplan.from_geometry(g_open).parallel_angle(*up), math.pi / 2, atol=1e-12
    )
    fp_jamb = Floorplan.from_geometry(g_open, min_wall_m=0.1)
    np.testing.assert_allclose(fp_jamb.parallel_angle(*up), 0.0, atol=1e-12)
    # a jamb perpendicular to the room boundary is not one of the room's walls
    assert Floorplan.from_geometry(g, min_wall_m=0.1).room_walls.tolist() == [0, 1]
    # room walls limited to 0.5 m around the end point: none, so fall back to radius_m
    m = [5.0, 0.9, 5.0 + math.cos(deg(20)), 0.9 + math.sin(deg(20))]
    np.testing.assert_allclose(fp.parallel_angle(*m, room_radius_m=0.5), deg(20), atol=1e-12)
    assert np.isnan(fp.parallel_angle(*m, room_radius_m=0.5, radius_m=0.5))
    # precomputed rooms give the same answer
    np.testing.assert_allclose(fp.parallel_angle(*m, room=0), fp.parallel_angle(*m))


def test_parallel_angle_room_walls(fp):
    # room A's walls: west/north outer walls, the partition and the corridor wall pieces
    a = fp.room_names.index("A")
    member = {tuple(fp.walls[w]) for w in fp.room_walls[fp.room_start[a] : fp.room_start[a + 1]]}
    assert (10.0, 3.0, 10.0, 10.0) in member and (0.0, 3.0, 4.0, 3.0) in member
    assert (15.0, 3.0, 20.0, 3.0) not in member  # along B only
    assert (14.0, 3.0, 14.0, 3.2) not in member  # jamb


def test_pickle_roundtrip(fp):
    fp2 = pickle.loads(pickle.dumps(fp))
    arr = np.array([c for c, _ in CASES])
    assert np.array_equal(fp2.crosses(*arr.T), fp.crosses(*arr.T))
    assert fp2.room_names == fp.room_names


def test_from_geojson_roundtrip(tmp_path, fp):
    g = _geometry()
    path = tmp_path / "floorplan.geojson"
    write_floorplan(path, g.walkable, g.walls, g.rooms, g.doors, properties=g.properties)
    fp2 = Floorplan.from_geojson(path)
    assert fp2.source == str(path)
    assert np.array_equal(fp2.walls, fp.walls)
    assert fp2.room_names == fp.room_names
    assert fp2.properties == {"floor": "T"}


def test_invalid_geometry_names_file(tmp_path):
    path = tmp_path / "bad.geojson"
    bowtie = {"type": "Polygon", "coordinates": [[[0, 0], [2, 2], [2, 0], [0, 2], [0, 0]]]}
    path.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "features": [
                    {"type": "Feature", "properties": {"kind": "walkable"}, "geometry": bowtie}
                ],
            }
        )
    )
    with pytest.raises(InputError) as e:
        Floorplan.from_geojson(path)
    assert str(path) in str(e.value) and "invalid polygon" in str(e.value)
    path.write_text("{not json")
    with pytest.raises(InputError, match="invalid JSON"):
        Floorplan.from_geojson(path)
    with pytest.raises(InputError, match="not found"):
        Floorplan.from_geojson(tmp_path / "missing.geojson")


def test_non_finite_walls_rejected():
    with pytest.raises(InputError, match="finite"):
        Floorplan(box(0, 0, 1, 1), np.array([[0.0, 0.0, np.nan, 1.0]]), source="x.geojson")


def test_nearest_wall_distance_matches_shapely(fp):
    rng = np.random.default_rng(9)
    x = np.r_[rng.uniform(-30, 50, 3000), 4.5, 2.0]
    y = np.r_[rng.uniform(-30, 40, 3000), 3.0, 3.0]
    got = fp.nearest_wall_distance(x, y)
    ref = shapely.distance(shapely.points(x, y), shapely.multilinestrings(fp.wall_lines))
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9)
    assert got[-1] == 0.0 and got[-2] == 0.5  # on a wall; middle of door gap A


def test_crosses_one_per_particle_loop(fp):
    from pfsurvey.floorplan.kernels import crosses_one

    @numba.njit
    def loop(m, walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny):
        stamp = np.full(walls.shape[0], -1, np.int64)
        out = np.empty(m.shape[0], np.bool_)
        for k in range(m.shape[0]):
            out[k] = crosses_one(
                k,
                m[k, 0],
                m[k, 1],
                m[k, 2],
                m[k, 3],
                walls,
                cell_start,
                cell_walls,
                cell_segs,
                gx0,
                gy0,
                cell_m,
                nx,
                ny,
                stamp,
            )
        return out

    arr = np.array([c for c, _ in CASES] + [(np.nan, 1.0, 2.0, 2.0)])
    got = loop(arr, *fp.kernel_args())
    assert got.tolist() == [e for _, e in CASES] + [True]
    assert fp.crosses(*arr.T).tolist() == got.tolist()  # non-finite moves count as crossing


def test_random_diagonal_walls_and_rooms_match_shapely():
    """Long walls at random angles on a fine grid; rotated rooms; vs shapely."""
    rng = np.random.default_rng(13)
    c = rng.uniform(0, 60, (60, 2))
    ang = rng.uniform(0, np.pi, 60)
    ln = rng.uniform(2, 50, 60)
    walls = np.c_[c, c + ln[:, None] * np.c_[np.cos(ang), np.sin(ang)]]
    rooms = tuple(
        (f"r{i}", shapely.affinity.rotate(box(x, y, x + w, y + h), a, origin="centroid"))
        for i, (x, y, w, h, a) in enumerate(
            zip(
                rng.uniform(0, 50, 12),
                rng.uniform(0, 50, 12),
                rng.uniform(1, 15, 12),
                rng.uniform(1, 15, 12),
                rng.uniform(0, 90, 12),
            )
        )
    )
    walkable = shapely.union_all([p for _, p in rooms])
    fp = Floorplan(walkable, walls, rooms, cell_m=0.7, raster_cell_m=0.3)
    n = 20000
    a = rng.uniform(-10, 110, (n, 2))
    b = np.where(
        rng.random(n)[:, None] < 0.6, a + rng.normal(0, 1.0, (n, 2)), rng.uniform(-10, 110, (n, 2))
    )
    k = rng.integers(0, 60, n)
    on = rng.random(n) < 0.2  # end points interpolated on walls
    b[on] = walls[k[on], :2] + rng.random(on.sum())[:, None] * (walls[k[on], 2:] - walls[k[on], :2])
    assert np.array_equal(
        fp.crosses(a[:, 0], a[:, 1], b[:, 0], b[:, 1]),
        fp.crosses_shapely(a[:, 0], a[:, 1], b[:, 0], b[:, 1]),
    )
    # points on room edges (interpolated) and random points
    pts = rng.uniform(-5, 70, (n, 2))
    edges = np.vstack([np.asarray(p.exterior.coords) for _, p in rooms])
    e = rng.integers(0, len(edges) - 1, n // 2)
    t = rng.random(n // 2)[:, None]
    pts[: n // 2] = edges[e] + t * (edges[e + 1] - edges[e])
    assert np.array_equal(fp.room_index(*pts.T), _first_room(fp.rooms, *pts.T))
    assert np.array_equal(fp.contains(*pts.T), shapely.intersects_xy(walkable, *pts.T))
    np.testing.assert_allclose(
        fp.nearest_wall_distance(*pts[:3000].T),
        shapely.distance(shapely.points(pts[:3000]), shapely.multilinestrings(fp.wall_lines)),
        rtol=0,
        atol=1e-9,
    )


def _parallel_reference(fp, m, radius_m, room_radius_m):
    """parallel_angle by brute force over all walls (numpy + shapely distances)."""
    w = fp.walls
    wd = np.arctan2(w[:, 3] - w[:, 1], w[:, 2] - w[:, 0])
    lines = fp.wall_lines
    rid = _first_room(fp.rooms, m[:, 2], m[:, 3])
    member = fp.room_member
    out = np.full(len(m), np.nan)
    for k, (x0, y0, x1, y1) in enumerate(m):
        if x0 == x1 and y0 == y1:
            continue
        dist = shapely.distance(shapely.Point(x1, y1), lines)
        ok = fp.wall_ok.copy()
        cand = ok & member[rid[k]] & (dist <= room_radius_m) if rid[k] >= 0 else ok & False
        if not cand.any():
            cand = ok & (dist <= radius_m)
        if cand.any():
            d = np.abs(np.arctan2(y1 - y0, x1 - x0) - wd[cand]) % np.pi
            out[k] = np.minimum(d, np.pi - d).min()
    return out


def test_parallel_angle_matches_brute_force():
    rng = np.random.default_rng(17)
    c = rng.uniform(0, 40, (80, 2))
    ang = rng.uniform(0, np.pi, 80)
    ln = rng.uniform(0.1, 20, 80)
    walls = np.c_[c, c + ln[:, None] * np.c_[np.cos(ang), np.sin(ang)]]
    rooms = (("a", box(5, 5, 20, 20)), ("b", box(20, 5, 35, 12)), ("c", box(0, 25, 40, 40)))
    walls = np.vstack([walls] + [_segs(p) for _, p in rooms])
    fp = Floorplan(box(-5, -5, 45, 45), walls, rooms)
    n = 1500
    a = rng.uniform(-5, 45, (n, 2))
    th = rng.uniform(0, 2 * np.pi, n)
    m = np.c_[a, a + 0.7 * np.c_[np.cos(th), np.sin(th)]]
    m[:20, 2:] = m[:20, :2]  # zero length
    for rr in (np.inf, 6.0, 1.0):
        got = fp.parallel_angle(*m.T, radius_m=4.0, room_radius_m=rr)
        ref = _parallel_reference(fp, m, 4.0, rr)
        assert np.array_equal(np.isnan(got), np.isnan(ref))
        np.testing.assert_allclose(got[~np.isnan(got)], ref[~np.isnan(ref)], atol=1e-9)
        assert 0.02 < np.isnan(got[20:]).mean() < 0.5  # some moves have no candidate wall


def _segs(poly):
    c = np.asarray(poly.exterior.coords)
    return np.c_[c[:-1], c[1:]]


def test_degenerate_inputs(fp):
    e = np.empty(0)
    assert fp.crosses(e, e, e, e).shape == (0,)
    assert fp.room_index(e, e).shape == (0,)
    # absurd coordinates: clamped to the grid, still exact
    big = np.array([-1e300, 1e12, -1e12, 5.0])
    m = (big, np.array([5.0, -1e12, 1e12, 1e300]), -big, np.array([5.0, 1e12, -1e12, -1e300]))
    assert fp.crosses(*m).tolist() == fp.crosses_shapely(*m).tolist() == [True] * 4
    assert fp.room_index(np.array([np.nan, 1e300]), np.array([1.0, 1.0])).tolist() == [-1, -1]
    # a floor without walls or rooms
    g = FloorGeometry(
        walkable=box(0, 0, 1, 1), walls=(), rooms=(), doors=(), obstacles=(), properties={}
    )
    bare = Floorplan(g.walkable, np.empty((0, 4)))
    assert not bare.crosses([0.5], [0.5], [5.0], [5.0])[0]
    assert np.isnan(bare.parallel_angle([0.5], [0.5], [0.6], [0.5])[0])
    assert bare.room_index([0.5], [0.5])[0] == -1 and bare.contains([0.5], [0.5])[0]
    assert np.isinf(bare.nearest_wall_distance([0.5], [0.5])[0])
    with pytest.raises(ValueError):
        Floorplan(g.walkable, np.empty((0, 4)), cell_m=0.0)


def test_tiny_cells_overflowing_strips_stay_exact():
    # cells so small that the rounding margin of a far-away long wall spans many of them
    walls = np.array([[0.0, 0.0, 3.0, 1.0], [1e7, 0.0, 1e7 + 2.0, 2.0], [0.0, 2.0, 2.0, 2.5]])
    fp = Floorplan(box(0, 0, 3, 3), walls, cell_m=1e-3)
    rng = np.random.default_rng(2)
    a = rng.uniform(-1, 4, (3000, 2))
    b = a + rng.normal(0, 0.5, (3000, 2))
    assert np.array_equal(fp.crosses(*a.T, *b.T), fp.crosses_shapely(*a.T, *b.T))
