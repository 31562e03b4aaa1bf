"""Issue 3 geometry checks: floors meet the size/room rules; truth never crosses a wall."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import shapely
from shapely.geometry import MultiLineString

from pfsurvey.config.sim import SimConfig
from pfsurvey.floorplan.geojson import read_floorplan
from pfsurvey.io.building import floor_dir, read_truth, walk_dir
from pfsurvey.sim.build import make_floors


def _crossings(truth: pd.DataFrame, walls) -> int:
    xy = truth[["x_m", "y_m"]].to_numpy()
    segs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
    tree = shapely.STRtree(list(walls))
    hit = tree.query(segs, predicate="intersects")
    return hit.shape[1]


@pytest.mark.parametrize("fixture", ["office", "loop"])
def test_no_truth_segment_crosses_a_wall(fixture, request):
    bdir, meta = request.getfixturevalue(fixture)
    for wid, fid in meta.walks:
        fp = read_floorplan(floor_dir(bdir, fid) / "floorplan.geojson")
        truth = read_truth(walk_dir(bdir, wid) / "truth.parquet")
        assert _crossings(truth, fp.walls) == 0, wid
        xy = truth[["x_m", "y_m"]].to_numpy()
        assert shapely.contains_xy(fp.walkable, xy[:, 0], xy[:, 1]).all()
        # the walker keeps clear of walls and avoids the (unmapped) furniture
        d = shapely.distance(shapely.points(xy), MultiLineString(list(fp.walls)))
        assert d.min() > 0.2
        furn = pd.read_parquet(floor_dir(bdir, fid) / "furniture.parquet")
        for x, y, r in furn.to_numpy():
            assert np.hypot(xy[:, 0] - x, xy[:, 1] - y).min() > r + 0.15


def test_full_rate_path_never_crosses_a_wall(walk10):
    floor, w = walk10
    xy = w["traj"].xy[::2]
    segs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
    tree = shapely.STRtree(list(shapely.linestrings(floor.layout.walls.reshape(-1, 2, 2))))
    assert tree.query(segs, predicate="intersects").shape[1] == 0


def test_wall_crossing_check_can_fail(office):
    bdir, meta = office
    fp = read_floorplan(floor_dir(bdir, "F1") / "floorplan.geojson")
    bad = pd.DataFrame({"x_m": [5.0, 5.0], "y_m": [1.0, 20.0]})  # straight through the rooms
    assert _crossings(bad, fp.walls) > 0


@pytest.mark.parametrize("layout", ["office", "loop"])
def test_floor_rules(layout):
    floors = make_floors(21, 2, layout, SimConfig())
    for f in floors:
        lay = f.layout
        minx, miny, maxx, maxy = lay.walkable.bounds
        assert maxx - minx >= 60.0 and maxy - miny >= 25.0
        rooms = [r for r in lay.rooms if r.kind == "room"]
        assert len(rooms) >= 12
        for r in rooms:
            x0, y0, x1, y1 = r.polygon.bounds
            assert 3.0 <= x1 - x0 <= 8.0 and 3.0 <= y1 - y0 <= 8.0, r
        assert {r.kind for r in lay.rooms} == {"room", "corridor", "open"}
        for d in lay.doors:
            assert abs(d.line.length - 0.9) < 1e-9
            # the door is a gap: its centre is on no wall
            assert shapely.distance(shapely.Point(*d.centre), lay.wall_geometry()) > 0.4
        corr = lay.room("corridor").polygon
        assert corr.length > 100.0  # a long main corridor (perimeter)
        if layout == "loop":
            assert len(corr.interiors) == 1  # a loop round a core
        assert len(lay.furniture) > 0
    # floors of a building differ
    assert not np.array_equal(floors[0].layout.walls, floors[1].layout.walls)


def test_floorplan_file_has_rooms_doors_and_no_furniture(office):
    bdir, _ = office
    fp = read_floorplan(floor_dir(bdir, "F1") / "floorplan.geojson")
    names = [n for n, _ in fp.rooms]
    assert "corridor" in names and "open_plan" in names and len(names) >= 14
    assert len(fp.doors) >= 12 and all(len(r) == 2 for _, r in fp.doors)
    assert fp.obstacles == ()
    # walkable area includes where the tables stand
    furn = pd.read_parquet(floor_dir(bdir, "F1") / "furniture.parquet")
    assert shapely.contains_xy(fp.walkable, furn["x_m"], furn["y_m"]).all()


def test_small_layout_keeps_the_room_rules():
    """``small`` is below the 60 m x 25 m floor size on purpose, but keeps rooms and doors."""
    lay = make_floors(3, 1, "small", SimConfig())[0].layout
    rooms = [r for r in lay.rooms if r.kind == "room"]
    assert len(rooms) >= 12
    for r in rooms:
        x0, y0, x1, y1 = r.polygon.bounds
        assert 3.0 <= x1 - x0 <= 8.0 and 3.0 <= y1 - y0 <= 8.0
    assert {r.kind for r in lay.rooms} == {"room", "corridor", "open"}
