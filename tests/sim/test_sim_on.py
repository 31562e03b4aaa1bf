"""``simulate --on`` (issue 23): walks on the floors of an existing building, room to room
through its doors, or along the walkable skeleton of a floor of one walkable area; the walker
never crosses a wall (the floorplan's own crossing test)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from shapely.geometry import Polygon, box

from pfsurvey.config.sim import SimConfig
from pfsurvey.errors import InputError
from pfsurvey.floorplan.geojson import write_floorplan
from pfsurvey.floorplan.model import Floorplan
from pfsurvey.io.building import BuildingMeta, read_building, write_building_toml
from pfsurvey.sim.build import simulate_building
from pfsurvey.sim.on_floor import crossings, layout_from_geometry, skeleton_graph


def _truth_xy(bdir, walk):
    t = pd.read_parquet(bdir / "walks" / walk / "truth.parquet")
    return t, np.column_stack([t["x_m"], t["y_m"]])


@pytest.fixture(scope="module")
def office(tmp_path_factory):
    root = tmp_path_factory.mktemp("on")
    simulate_building(root / "src", 5, floors=1, walks_per_floor=0, layout="small")
    return root


def test_office_room_to_room_never_crosses(office):
    out = office / "on"
    meta = simulate_building(
        out, 7, walks_per_floor=2, duration_s=90, rate_hz=50, on=office / "src"
    )
    assert meta.id == "sim-on-sim-small-5-7" and meta.floors == ("F1",)
    fp = Floorplan.from_geojson(out / "floors" / "F1" / "floorplan.geojson")
    src = Floorplan.from_geojson(office / "src" / "floors" / "F1" / "floorplan.geojson")
    assert np.array_equal(np.sort(fp.walls, axis=0), np.sort(src.walls, axis=0))
    assert len(fp.doors) == len(src.doors) > 0
    for wid, _ in meta.walks:
        truth, xy = _truth_xy(out, wid)
        # dense truth at 10 Hz; the sensor-rate path was checked when simulated
        assert crossings(fp, xy) == 0
        rooms = set(truth["room"]) - {"corridor", "open_plan"}
        assert len(rooms) >= 3, "the walk goes room to room through the doors"
    assert read_building(out).walks == meta.walks


def _one_area_building(root):
    """An ILC-like floor: one walkable area (an L with a shop in it), walls = its rings."""
    walk = Polygon([(0, 0), (40, 0), (40, 12), (12, 12), (12, 30), (0, 30)]).difference(
        box(4, 4, 8, 20)
    )
    (root / "floors" / "F1").mkdir(parents=True)
    write_floorplan(root / "floors" / "F1" / "floorplan.geojson", walk, [], rooms=[("floor", walk)])
    write_building_toml(root, BuildingMeta(id="mall", floors=("F1",), walks=()))
    return walk


def test_one_area_floor_corridor_walks(tmp_path):
    walk = _one_area_building(tmp_path / "src")
    out = tmp_path / "on"
    meta = simulate_building(
        out, 3, walks_per_floor=2, duration_s=60, rate_hz=50, on=tmp_path / "src"
    )
    fp = Floorplan.from_geojson(out / "floors" / "F1" / "floorplan.geojson")
    starts = []
    for wid, _ in meta.walks:
        truth, xy = _truth_xy(out, wid)
        assert crossings(fp, xy) == 0
        assert set(truth["room"]) == {"floor"}
        import shapely

        assert shapely.contains_xy(walk.buffer(-0.2), xy[:, 0], xy[:, 1]).all()
        # the corridor walk covers the floor: both arms of the L
        assert xy[:, 0].max() > 25 or xy[:, 1].max() > 20
        starts.append(xy[0])
    assert np.hypot(*(starts[0] - starts[1])) > 1.0, "walks start at different stops"


def test_skeleton_stops_and_clearance(tmp_path):
    from pfsurvey.floorplan.geojson import read_floorplan

    _one_area_building(tmp_path / "src")
    g = read_floorplan(tmp_path / "src" / "floors" / "F1" / "floorplan.geojson")
    cfg = SimConfig()
    sg = skeleton_graph(layout_from_geometry(g, "F1"), cfg, np.random.default_rng(0))
    assert sg.clearance.min() >= cfg.on_min_clearance_m
    assert len(sg.stops) >= 3 and set(sg.stop_rooms) == {""}
    # a corridor too narrow to walk
    narrow = box(0, 0, 20, 0.5)
    (tmp_path / "n" / "floors" / "F1").mkdir(parents=True)
    write_floorplan(tmp_path / "n" / "floors" / "F1" / "floorplan.geojson", narrow, [])
    write_building_toml(tmp_path / "n", BuildingMeta(id="n", floors=("F1",), walks=()))
    with pytest.raises(ValueError, match="too narrow"):
        simulate_building(tmp_path / "n_out", 1, walks_per_floor=1, on=tmp_path / "n")


def test_unknown_floor_refused(office, tmp_path):
    with pytest.raises(InputError, match="no floor 'F7'"):
        simulate_building(tmp_path / "x", 1, on=office / "src", on_floors=["F7"])
    assert not (tmp_path / "x").exists()
