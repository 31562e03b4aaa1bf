"""Issue 24: every reader names the file and key or column, checks types and units, and
refuses (or, for WiFi readings, drops and counts) what no phone can measure."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from bldfixtures import make_building

from pfsurvey.errors import InputError
from pfsurvey.filters.quality import verdict
from pfsurvey.io.building import (
    read_building,
    read_sensor,
    read_truth,
    read_walk_toml,
    read_wifi,
    walk_dir,
    write_sensor,
    write_table,
)
from pfsurvey.io.plausible import check_imu

WALK = 'id = "w1"\nfloor = "F1"\nstart_x_m = 1.0\nstart_y_m = 2.0\n'


@pytest.mark.parametrize(
    "line, key",
    [
        ('start_heading_rad = "north"', "start_heading_rad"),
        ('truth_kind = ["dense"]', "truth_kind"),
        ('truth_kind = "Dense"', "truth_kind"),
        ("start_room = 3", "start_room"),
        ("source = 1", "source"),
        ("start_heading_rad = inf", "start_heading_rad"),
        ("extra = 3", "extra"),
    ],
)
def test_walk_toml_wrong_types_name_file_and_key(tmp_path, line, key):
    p = tmp_path / "walk.toml"
    p.write_text(line + "\n" + WALK)
    with pytest.raises(InputError, match=key) as e:
        read_walk_toml(p)
    assert str(p) in str(e.value)


@pytest.mark.parametrize("key", ["start_x_m", "start_y_m", "start_heading_rad"])
def test_walk_toml_bool_is_not_a_number(tmp_path, key):
    p = tmp_path / "walk.toml"
    body = "\n".join(ln for ln in WALK.splitlines() if not ln.startswith(key))
    p.write_text(f"{key} = true\n{body}\n")
    with pytest.raises(InputError, match=f"{key} must be a number, got bool"):
        read_walk_toml(p)


def test_building_toml_unknown_keys_are_named(tiny_building):
    path = tiny_building / "building.toml"
    text = path.read_text()
    path.write_text(text.replace("[[walks]]", "[[walk]]"))
    with pytest.raises(InputError, match=r"unknown keys 'walk' \(did you mean 'walks'\?\)"):
        read_building(tiny_building)
    path.write_text(text.replace('[[walks]]\nid = "w1"', '[[walks]]\nid = "w1"\nfloorr = "F1"'))
    with pytest.raises(InputError, match=r"walks\[0\]\.'floorr'"):
        read_building(tiny_building)
    path.write_text(text.replace("floors = [", 'floors = "F1"\nx = ['))
    with pytest.raises(InputError):
        read_building(tiny_building)
    # georef is known (validated by its own reader): a table per floor is accepted
    path.write_text(text + "\n[georef.F1]\norigin_lat = 52.0\norigin_lon = 4.0\n")
    assert read_building(tiny_building).floors == ("F1",)
    path.write_text(text.replace('id = "tiny"', 'id = "tiny"\ngeoref = 3'))
    with pytest.raises(InputError, match="georef must hold one table per floor"):
        read_building(tiny_building)


def test_building_toml_floors_must_be_a_list(tiny_building):
    path = tiny_building / "building.toml"
    lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("floors")]
    path.write_text('floors = "F1"\n' + "\n".join(lines) + "\n")
    with pytest.raises(InputError, match="floors must be a list"):
        read_building(tiny_building)


def _sensor(tmp_path, df, name="accel.parquet"):
    p = tmp_path / name
    write_table(p, df)
    return p


def test_string_sensor_values_name_the_column(tmp_path):
    t = np.arange(0, 1000, 20, dtype=np.int64)
    df = pd.DataFrame({"t_ms": t, "x": ["1.0"] * t.size, "y": 0.0, "z": 9.8})
    with pytest.raises(InputError, match="column x must hold numbers") as e:
        read_sensor(_sensor(tmp_path, df), "accel")
    assert "accel.parquet" in str(e.value)


def test_string_wifi_times_name_the_column(tmp_path):
    df = pd.DataFrame(
        {
            "t_ms": ["1000"],
            "scan_t_ms": [1000],
            "bssid": ["aa"],
            "ssid": ["x"],
            "rssi_dbm": [-50.0],
            "freq_mhz": [2412.0],
        }
    )
    with pytest.raises(InputError, match="column t_ms must hold integers"):
        read_wifi(_sensor(tmp_path, df, "wifi.parquet"))


def test_string_truth_positions_name_the_column(tmp_path):
    df = pd.DataFrame({"t_ms": [1, 2], "x_m": ["a", "b"], "y_m": [0.0, 1.0]})
    with pytest.raises(InputError, match="column x_m"):
        read_truth(_sensor(tmp_path, df, "truth.parquet"))


def test_impossible_wifi_readings_are_dropped_and_counted(tmp_path):
    df = pd.DataFrame(
        {
            "t_ms": [1, 2, 3, 4, 5],
            "scan_t_ms": [1, 2, 3, 4, 5],
            "bssid": ["aa", "bb", None, "cc", "dd"],
            "ssid": ["x"] * 5,
            "rssi_dbm": [-50.0, 20.0, -60.0, -200.0, -120.0],
            "freq_mhz": [2412.0] * 5,
        }
    )
    warned: list[str] = []
    got = read_wifi(_sensor(tmp_path, df, "wifi.parquet"), warned.append)
    assert list(got["bssid"]) == ["aa", "dd"]
    assert len(warned) == 1 and "wifi.parquet" in warned[0]
    assert "2 reading(s) with rssi_dbm outside [-120, 0] dBm" in warned[0]
    assert "1 reading(s) with a null or empty bssid" in warned[0]


def _imu(tmp_path, t_acc, acc, t_gyr=None, gyr=None):
    t_gyr = t_acc if t_gyr is None else t_gyr
    gyr = np.zeros((len(t_gyr), 3)) if gyr is None else gyr
    paths = {"accel": tmp_path / "accel.parquet", "gyro": tmp_path / "gyro.parquet"}
    write_sensor(paths["accel"], "accel", t_acc, acc)
    write_sensor(paths["gyro"], "gyro", t_gyr, gyr)
    tables = {k: read_sensor(p, k) for k, p in paths.items()}
    return paths, tables


def _gravity(n):
    return np.tile([0.0, 0.0, 9.81], (n, 1))


def test_plausible_imu_passes(tmp_path):
    t = np.arange(0, 20_000, 20, dtype=np.int64)
    assert check_imu(*_imu(tmp_path, t, _gravity(t.size))) == {"accel": 50.0, "gyro": 50.0}


@pytest.mark.parametrize(
    "case, match",
    [
        ("microseconds", r"accel.parquet: column t_ms: sample rate 0.05 Hz .*microseconds"),
        ("slow", r"accel.parquet: column t_ms: sample rate 0.1 Hz is outside 5-1000 Hz"),
        ("huge", r"accel.parquet: columns x, y, z: acceleration of 1e\+300"),
        ("in_g", r"accel.parquet: columns x, y, z: median acceleration 1 m/s\^2.* unit g"),
        ("one_row", r"accel.parquet: column t_ms: 1 sample\(s\)"),
        ("apart", r"gyro.parquet: column t_ms: .* not recorded together"),
        ("deg_s", r"gyro.parquet: columns x, y, z: rate of turn 90"),
    ],
)
def test_implausible_imu_is_refused_naming_file_and_column(tmp_path, case, match):
    t = np.arange(0, 20_000, 20, dtype=np.int64)
    acc, t_gyr, gyr = _gravity(t.size), None, None
    if case == "microseconds":
        t = t * 1000
    elif case == "slow":
        t = np.arange(0, 200_000, 10_000, dtype=np.int64)
        acc = _gravity(t.size)
    elif case == "huge":
        acc[5] = 1e300
    elif case == "in_g":
        acc = acc / 9.81
    elif case == "one_row":
        t, acc = t[:1], acc[:1]
    elif case == "apart":
        t_gyr = t + 60_000
    elif case == "deg_s":
        gyr = np.tile([0.0, 0.0, 90.0], (t.size, 1))
    with pytest.raises(InputError, match=match):
        check_imu(*_imu(tmp_path, t, acc, t_gyr, gyr))


def test_no_steps_is_lost_never_ok():
    from pfsurvey.config import load_config

    sig = {"steps": 0, "recoveries_pf1": 0, "recoveries_pf2": 0}
    v, reasons = verdict(sig, load_config().quality)
    assert v == "lost" and "no steps detected" in reasons


def test_walk_of_no_steps_fails_and_bad_imu_fails_naming_file(tmp_path):
    """Through the pipeline: a walk whose phone lay still (0 steps) fails at ``steps``, a walk
    with a 1e300 accel sample fails at ``ingest``; neither gets a quality verdict."""
    from pfsurvey.pipeline.graph import run_pipeline

    bdir = tmp_path / "bld"
    make_building(bdir, walks=("w1", "w2", "w3"), wifi=False, mag=False)
    t = np.arange(0, 20_000, 20, dtype=np.int64) + 1_000_000
    still = _gravity(t.size) + np.random.default_rng(0).normal(0, 0.01, (t.size, 3))
    write_sensor(walk_dir(bdir, "w1") / "accel.parquet", "accel", t, still)
    huge = _gravity(t.size)
    huge[3] = 1e300
    write_sensor(walk_dir(bdir, "w2") / "accel.parquet", "accel", t, huge)
    res = run_pipeline([bdir], tmp_path / "art", scheduler="sync", stages=["quality"])
    failed = {
        (r["stage"], r["walk"]): r["error"] for r in res.failed if not r.get("upstream_failed")
    }
    assert set(failed) == {("steps", "w1"), ("ingest", "w2")}
    assert "no steps detected" in failed[("steps", "w1")]
    assert "w1/accel.parquet" in failed[("steps", "w1")]
    assert "w2/accel.parquet: columns x, y, z: acceleration of 1e+300" in failed[("ingest", "w2")]
    ok = {r["walk"] for r in res.records if r["stage"] == "quality" and r["status"] == "ok"}
    assert ok == {"w3"}


@pytest.mark.parametrize(
    "doc, match",
    [
        (
            {"type": "FeatureCollection", "features": ["walkable"]},
            "feature 0: must be a GeoJSON Feature",
        ),
        ({"type": "FeatureCollection", "features": {"a": 1}}, "features must be a list"),
        (
            {"type": "FeatureCollection", "features": [{"properties": [1], "geometry": None}]},
            "feature 0: properties must be an object",
        ),
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "properties": {"kind": "wall"},
                        "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, "x"]]},
                    }
                ],
            },
            "feature 0 \\(wall\\)",
        ),
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "properties": {"kind": "wall"},
                        "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1e400]]},
                    }
                ],
            },
            "feature 0 \\(wall\\): non-finite coordinates",
        ),
    ],
)
def test_bad_floorplan_features_name_file_and_feature(tmp_path, doc, match):
    import json

    from pfsurvey.floorplan.geojson import read_floorplan

    p = tmp_path / "floorplan.geojson"
    p.write_text(json.dumps(doc).replace("Infinity", "1e400"))
    with pytest.raises(InputError, match=match) as e:
        read_floorplan(p)
    assert str(p) in str(e.value)
