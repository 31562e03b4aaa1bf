"""Building directory format (pfsurvey.io.building): round trips and validation errors."""

from __future__ import annotations

import tomllib

import numpy as np
import pandas as pd
import pytest
from shapely.geometry import box

from pfsurvey.errors import InputError
from pfsurvey.floorplan.geojson import write_floorplan
from pfsurvey.io.building import (
    BuildingMeta,
    WalkMeta,
    atomic_write_bytes,
    dumps_toml,
    field_units,
    floor_dir,
    read_building,
    read_sensor,
    read_table,
    read_truth,
    read_walk_toml,
    read_wifi,
    validate_id,
    write_building_toml,
    write_sensor,
    write_truth,
    write_walk_toml,
    write_wifi,
)


@pytest.mark.parametrize("good", ["F1", "site1", "5dd9e7aac5b77e0006b1732b", "a.b-c_d"])
def test_validate_id_accepts(good):
    assert validate_id(good, "walk", "x") == good


@pytest.mark.parametrize("bad", ["", ".", "..", "a/b", "../a", "a\\b", "a b", "ä", None])
def test_validate_id_rejects_with_the_path(bad):
    with pytest.raises(InputError) as ei:
        validate_id(bad, "walk", "some/file.toml")
    assert str(ei.value).startswith("some/file.toml: invalid walk id")


def test_atomic_write_leaves_no_temp_files(tmp_path):
    p = tmp_path / "d" / "f.bin"
    atomic_write_bytes(p, b"one")
    atomic_write_bytes(p, b"two")
    assert p.read_bytes() == b"two"
    assert [q.name for q in p.parent.iterdir()] == ["f.bin"]


def test_sensor_round_trip_with_units(tmp_path):
    t = np.arange(10, dtype=np.int64) * 20 + 1000
    xyz = np.random.default_rng(0).normal(size=(10, 3))
    p = tmp_path / "accel.parquet"
    write_sensor(p, "accel", t, xyz)
    df = read_sensor(p, "accel")
    assert df["t_ms"].dtype == np.int64
    np.testing.assert_array_equal(df["t_ms"].to_numpy(), t)
    np.testing.assert_array_equal(df[["x", "y", "z"]].to_numpy(), xyz)
    assert field_units(p) == {"t_ms": "ms", "x": "m/s^2", "y": "m/s^2", "z": "m/s^2"}
    with pytest.raises(InputError, match="unit"):
        read_sensor(p, "gyro")


def test_sensor_time_must_strictly_increase(tmp_path):
    t = np.array([0, 20, 20, 40], dtype=np.int64)
    with pytest.raises(InputError, match="backwards at row 2"):
        write_sensor(tmp_path / "a.parquet", "accel", t, np.zeros((4, 3)))
    p = tmp_path / "b.parquet"
    pd.DataFrame({"t_ms": t, "x": 0.0, "y": 0.0, "z": 0.0}).to_parquet(p)
    with pytest.raises(InputError) as ei:
        read_sensor(p, "accel")
    assert str(p) in str(ei.value)


def test_sensor_validation_errors(tmp_path):
    p = tmp_path / "a.parquet"
    pd.DataFrame({"t_ms": np.arange(3, dtype=np.int64), "x": 0.0, "y": 0.0}).to_parquet(p)
    with pytest.raises(InputError, match="missing columns"):
        read_sensor(p, "accel")
    pd.DataFrame({"t_ms": np.arange(3.0), "x": 0.0, "y": 0.0, "z": 0.0}).to_parquet(p)
    with pytest.raises(InputError, match="int64"):
        read_sensor(p, "accel")
    pd.DataFrame(
        {"t_ms": np.arange(3, dtype=np.int64), "x": [0, np.nan, 0], "y": 0.0, "z": 0.0}
    ).to_parquet(p)
    with pytest.raises(InputError, match="non-finite value at row 1"):
        read_sensor(p, "accel")
    with pytest.raises(InputError, match="file not found"):
        read_table(tmp_path / "missing.parquet")
    (tmp_path / "junk.parquet").write_bytes(b"not parquet")
    with pytest.raises(InputError, match="not a readable Parquet"):
        read_table(tmp_path / "junk.parquet")


def test_wifi_round_trip_sorted_by_scan(tmp_path):
    df = pd.DataFrame(
        {
            "t_ms": [5, 1, 2],
            "scan_t_ms": [9, 3, 3],
            "bssid": ["c", "b", "a"],
            "ssid": ["x", "y", "z"],
            "rssi_dbm": [-50, -60, -70],
            "freq_mhz": [2412, 5180, 2437],
        }
    )
    p = tmp_path / "wifi.parquet"
    write_wifi(p, df)
    out = read_wifi(p)
    assert out["bssid"].tolist() == ["a", "b", "c"]
    assert out["scan_t_ms"].tolist() == [3, 3, 9] and out["t_ms"].tolist() == [2, 1, 5]
    assert out["rssi_dbm"].dtype == np.float64
    assert field_units(p)["rssi_dbm"] == "dBm"


def test_truth_round_trip_and_room(tmp_path):
    p = tmp_path / "truth.parquet"
    write_truth(
        p, pd.DataFrame({"t_ms": [0, 10], "x_m": [1, 2], "y_m": [3, 4], "room": ["a", "b"]})
    )
    out = read_truth(p)
    assert out.columns.tolist() == ["t_ms", "x_m", "y_m", "room"]
    write_truth(p, pd.DataFrame({"t_ms": [10, 0], "x_m": [1, 2], "y_m": [3, 4]}))
    with pytest.raises(InputError, match="backwards"):
        read_truth(p)


def test_walk_toml_round_trip_and_errors(tmp_path):
    p = tmp_path / "walk.toml"
    meta = WalkMeta(
        id="w1",
        floor="F1",
        start_x_m=1.5,
        start_y_m=-2.0,
        truth_kind="waypoints",
        source="ilc20",
        extra={"n": 3, "model": 'PB "quoted"'},
    )
    write_walk_toml(p, meta)
    assert read_walk_toml(p) == meta
    p.write_text('id = "w1"\nfloor = "F1"\nstart_x_m = 1.0\n')
    with pytest.raises(InputError, match="missing key 'start_y_m'"):
        read_walk_toml(p)
    p.write_text('id = "w1"\nfloor = "F1"\nstart_x_m = 1.0\nstart_y_m = 1.0\nbogus = 1\n')
    with pytest.raises(InputError, match="unknown keys"):
        read_walk_toml(p)
    p.write_text('id = "../w"\nfloor = "F1"\nstart_x_m = 1.0\nstart_y_m = 1.0\n')
    with pytest.raises(InputError, match="invalid walk id"):
        read_walk_toml(p)
    p.write_text('id = "w1"\nfloor = "F1"\nstart_x_m = nan\nstart_y_m = 1.0\n')
    with pytest.raises(InputError, match="not finite"):
        read_walk_toml(p)
    p.write_text("id = [unclosed\n")
    with pytest.raises(InputError, match="invalid TOML"):
        read_walk_toml(p)


def test_dumps_toml_parses_back():
    d = {
        "id": "b",
        "n": 2,
        "x": 0.1,
        "flag": True,
        "floors": ["F1", "F2"],
        "t": {"a": 1, "b": 'q\\"z'},
        "walks": [{"id": "w", "floor": "F1"}],
        "skip": None,
    }
    back = tomllib.loads(dumps_toml(d))
    assert back == {k: v for k, v in d.items() if v is not None}


def _floor(bdir, fid):
    write_floorplan(floor_dir(bdir, fid) / "floorplan.geojson", box(0, 0, 10, 5), [])


def test_building_round_trip_and_validation(tmp_path):
    _floor(tmp_path, "F1")
    meta = BuildingMeta(id="b", floors=("F1",), walks=(("w1", "F1"), ("w2", "F1")))
    write_building_toml(tmp_path, meta)
    back = read_building(tmp_path)
    assert (back.id, back.floors, back.walks) == (meta.id, meta.floors, meta.walks)
    assert back.walks_on("F1") == ["w1", "w2"]
    bt = tmp_path / "building.toml"
    write_building_toml(tmp_path, BuildingMeta(id="b", floors=("F1",), walks=(("w1", "F2"),)))
    with pytest.raises(InputError, match="unknown floor 'F2'"):
        read_building(tmp_path)
    write_building_toml(
        tmp_path, BuildingMeta(id="b", floors=("F1",), walks=(("w1", "F1"), ("w1", "F1")))
    )
    with pytest.raises(InputError, match="listed twice"):
        read_building(tmp_path)
    write_building_toml(tmp_path, BuildingMeta(id="b", floors=("F1", "F9"), walks=()))
    with pytest.raises(InputError, match="floorplan not found"):
        read_building(tmp_path)
    bt.write_text('id = "b"\nfloors = []\n')
    with pytest.raises(InputError, match="no floors"):
        read_building(tmp_path)
    bt.unlink()
    with pytest.raises(InputError, match="file not found") as ei:
        read_building(tmp_path)
    assert str(bt) in str(ei.value)
