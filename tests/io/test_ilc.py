"""ILC20 trace parsing and floor import (pfsurvey.io.ilc), on the real walks in tests/data."""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
import shapely

from pfsurvey.config import IngestConfig
from pfsurvey.errors import InputError
from pfsurvey.floorplan.geojson import read_floorplan
from pfsurvey.io.building import read_building, read_sensor, read_truth, read_walk_toml, read_wifi
from pfsurvey.io.ilc import KEPT_TYPES, import_ilc, list_traces, parse_trace
from pfsurvey.io.ilc_floor import read_ilc_floor

DATA = Path(__file__).resolve().parents[1] / "data" / "ilc20"
F1 = DATA / "site1" / "F1"
F8 = DATA / "site2" / "F8"
SMALL = "5dd9e7c59191710006b57065"  # 109 kB, 2 waypoints
F1_WALKS = sorted(p.stem for p in (F1 / "path_data_files").glob("*.txt"))
F8_WALKS = sorted(p.stem for p in (F8 / "path_data_files").glob("*.txt"))


def _trace_lines(walk: str = SMALL, floor: Path = F1) -> list[str]:
    return (floor / "path_data_files" / f"{walk}.txt").read_text(encoding="utf-8").split("\n")


def _write(tmp_path: Path, lines: list[str], name: str = "walk.txt") -> Path:
    p = tmp_path / name
    p.write_text("\n".join(lines), encoding="utf-8")
    return p


def _indices(lines: list[str], ty: str) -> list[int]:
    """0-based indices of the lines of record type ``ty``."""
    return [i for i, ln in enumerate(lines) if ln.split("\t")[1:2] == [ty]]


def _floor_copy(tmp_path: Path, src: Path = F1, walks=(SMALL,)) -> Path:
    """A floor directory in tmp_path with the GeoJSON/info of ``src`` and some walks."""
    dst = tmp_path / "site9" / src.name
    (dst / "path_data_files").mkdir(parents=True)
    for f in ("geojson_map.json", "floor_info.json"):
        shutil.copy(src / f, dst / f)
    for w in walks:
        shutil.copy(src / "path_data_files" / f"{w}.txt", dst / "path_data_files" / f"{w}.txt")
    return dst


# --------------------------------------------------------------------------- parsing


def test_parse_real_walk_matches_the_text():
    lines = _trace_lines()
    tr = parse_trace(F1 / "path_data_files" / f"{SMALL}.txt")
    counts = {
        ty: len(_indices(lines, ty))
        for ty in (
            "TYPE_ACCELEROMETER",
            "TYPE_GYROSCOPE",
            "TYPE_MAGNETIC_FIELD",
            "TYPE_WIFI",
            "TYPE_WAYPOINT",
            "TYPE_ROTATION_VECTOR",
            "TYPE_BEACON",
        )
    }
    assert tr.n_bad == 0 and tr.bad_examples == []
    assert len(tr.accel[0]) == counts["TYPE_ACCELEROMETER"] > 100
    assert len(tr.gyro[0]) == counts["TYPE_GYROSCOPE"]
    assert len(tr.mag[0]) == counts["TYPE_MAGNETIC_FIELD"]
    assert len(tr.wifi) == counts["TYPE_WIFI"] > 0
    assert len(tr.waypoints) == counts["TYPE_WAYPOINT"] == 2
    # the rotation vector is kept (issue 12), value by value
    assert "TYPE_ROTATION_VECTOR" not in tr.n_skipped
    assert len(tr.rotvec[0]) == counts["TYPE_ROTATION_VECTOR"] > 100
    f = lines[_indices(lines, "TYPE_ROTATION_VECTOR")[0]].split("\t")
    assert tr.rotvec[0][0] == int(f[0])
    np.testing.assert_array_equal(tr.rotvec[1][0], [float(f[2]), float(f[3]), float(f[4])])
    assert tr.n_skipped.get("TYPE_BEACON", 0) == counts["TYPE_BEACON"]
    assert "TYPE_ACCELEROMETER" not in tr.n_skipped
    assert tr.header["FloorName"] == "F1" and "startTime" in tr.header and tr.header["sensors"]
    # first accelerometer record, value by value
    f = lines[_indices(lines, "TYPE_ACCELEROMETER")[0]].split("\t")
    assert tr.accel[0][0] == int(f[0])
    np.testing.assert_array_equal(tr.accel[1][0], [float(f[2]), float(f[3]), float(f[4])])
    for t, xyz in (tr.accel, tr.gyro, tr.mag):
        assert t.dtype == np.int64 and xyz.shape == (t.size, 3) and np.all(np.diff(t) > 0)
    # WiFi: scan time is the line's time, t_ms the reading's last-seen time, before the scan
    w = tr.wifi
    assert list(w.columns) == ["t_ms", "scan_t_ms", "bssid", "ssid", "rssi_dbm", "freq_mhz"]
    assert np.all(np.diff(w["scan_t_ms"].to_numpy()) >= 0)
    assert np.all(w["t_ms"].to_numpy() <= w["scan_t_ms"].to_numpy())
    fw = lines[_indices(lines, "TYPE_WIFI")[0]].split("\t")
    row = w.iloc[0]
    assert (row.scan_t_ms, row.t_ms, row.bssid, row.rssi_dbm, row.freq_mhz) == (
        int(fw[0]),
        int(fw[6]),
        fw[3].lower(),
        float(fw[4]),
        float(fw[5]),
    )
    fp = lines[_indices(lines, "TYPE_WAYPOINT")[0]].split("\t")
    assert tr.waypoints.iloc[0].tolist() == [int(fp[0]), float(fp[2]), float(fp[3])]


def test_crlf_line_endings_parse_the_same(tmp_path):
    lines = _trace_lines()
    a = parse_trace(_write(tmp_path, lines))
    p = tmp_path / "crlf.txt"
    p.write_bytes("\r\n".join(lines).encode())
    b = parse_trace(p)
    np.testing.assert_array_equal(a.accel[1], b.accel[1])
    assert len(a.wifi) == len(b.wifi) and b.n_bad == 0


def test_run_together_records_are_skipped_counted_and_warned(tmp_path, caplog):
    lines = _trace_lines()
    i = _indices(lines, "TYPE_ACCELEROMETER")[5]
    assert lines[i + 1].split("\t")[1] == "TYPE_MAGNETIC_FIELD"
    merged = lines[:i] + [lines[i] + lines[i + 1]] + lines[i + 2 :]
    ref = parse_trace(_write(tmp_path, lines, "ref.txt"))
    p = _write(tmp_path, merged)
    with caplog.at_level(logging.WARNING, logger="pfsurvey"):
        tr = parse_trace(p)
    assert tr.n_bad == 1
    assert tr.bad_examples[0][0] == i + 1  # 1-based line number
    assert "TYPE_MAGNETIC_FIELD" in tr.bad_examples[0][1]
    assert len(tr.accel[0]) == len(ref.accel[0]) - 1
    assert len(tr.mag[0]) == len(ref.mag[0]) - 1
    msg = caplog.text
    assert str(p) in msg and f"line {i + 1}" in msg and "malformed" in msg


def test_run_together_behind_a_skipped_type_is_bad_not_skipped(tmp_path):
    """A kept record glued behind a skipped one must not vanish as a 'skipped' line."""
    lines = _trace_lines()
    skip = "TYPE_ACCELEROMETER_UNCALIBRATED"
    i = next(k for k in _indices(lines, skip)[3:] if lines[k + 1].split("\t")[1] in KEPT_TYPES)
    j = i + 1
    ref = parse_trace(_write(tmp_path, lines, "ref.txt"))
    merged = lines[:i] + [lines[i] + lines[j]] + lines[j + 1 :]
    tr = parse_trace(_write(tmp_path, merged))
    assert tr.n_bad == 1 and tr.bad_examples[0][0] == i + 1
    assert tr.n_skipped[skip] == ref.n_skipped[skip] - 1


def test_wifi_ssid_that_looks_like_a_type_is_not_bad(tmp_path):
    lines = _trace_lines()
    i = _indices(lines, "TYPE_WIFI")[0]
    f = lines[i].split("\t")
    f[2] = "TYPE_FREE_WIFI"
    lines[i] = "\t".join(f)
    tr = parse_trace(_write(tmp_path, lines))
    assert tr.n_bad == 0 and "TYPE_FREE_WIFI" in set(tr.wifi["ssid"])


@pytest.mark.parametrize("cut", ["mid_number", "mid_type", "timestamp_only"])
def test_truncated_last_line_is_bad(tmp_path, cut):
    lines = _trace_lines()
    while not lines[-1] or lines[-1].startswith("#"):
        lines.pop()
    k = _indices(lines, "TYPE_ACCELEROMETER")[-1]
    lines = lines[: k + 1]
    last = lines[-1]
    lines[-1] = {
        "mid_number": last[: last.index("\t", 20) + 4],
        "mid_type": last[:20],
        "timestamp_only": last[:9],
    }[cut]
    tr = parse_trace(_write(tmp_path, lines))
    assert tr.n_bad == 1 and tr.bad_examples[0][0] == len(lines)


@pytest.mark.parametrize("value", ["abc", "nan", "inf", ""])
def test_unparsable_or_non_finite_number_is_bad(tmp_path, value):
    lines = _trace_lines()
    i = _indices(lines, "TYPE_GYROSCOPE")[7]
    f = lines[i].split("\t")
    f[3] = value
    lines[i] = "\t".join(f)
    tr = parse_trace(_write(tmp_path, lines))
    assert tr.n_bad == 1 and tr.bad_examples == [(i + 1, lines[i])]
    assert np.isfinite(tr.gyro[1]).all()


def test_share_of_bad_lines_above_the_limit_fails(tmp_path):
    lines = _trace_lines()
    n_data = sum(1 for ln in lines if ln and not ln.startswith("#"))
    acc = _indices(lines, "TYPE_ACCELEROMETER")
    n_ok = int(0.01 * n_data)  # exactly at 1%: still fine
    for i in acc[:n_ok]:
        lines[i] = lines[i] + "\tjunk"
    tr = parse_trace(_write(tmp_path, lines, "ok.txt"))
    assert tr.n_bad == n_ok
    lines[acc[n_ok]] += "\tjunk"
    with pytest.raises(InputError) as ei:
        parse_trace(_write(tmp_path, lines, "bad.txt"))
    assert str(tmp_path / "bad.txt") in str(ei.value) and "malformed" in str(ei.value)
    assert ei.value.line == acc[0] + 1
    # a configurable share
    assert parse_trace(tmp_path / "bad.txt", max_bad_line_share=0.05).n_bad == n_ok + 1


def test_warning_quotes_warn_lines_bad_lines(tmp_path, caplog):
    lines = _trace_lines()
    acc = _indices(lines, "TYPE_ACCELEROMETER")[:4]
    for i in acc:
        lines[i] += "\tjunk"
    with caplog.at_level(logging.WARNING, logger="pfsurvey"):
        tr = parse_trace(_write(tmp_path, lines), warn_lines=2)
    assert tr.n_bad == 4 and [ln for ln, _ in tr.bad_examples] == [acc[0] + 1, acc[1] + 1]
    assert f"line {acc[1] + 1}" in caplog.text and f"line {acc[2] + 1}" not in caplog.text


def test_backwards_timestamp_names_file_and_line(tmp_path):
    lines = _trace_lines()
    acc = _indices(lines, "TYPE_ACCELEROMETER")
    i = acc[10]
    f = lines[i].split("\t")
    f[0] = str(int(lines[acc[8]].split("\t")[0]))
    lines[i] = "\t".join(f)
    p = _write(tmp_path, lines)
    with pytest.raises(InputError) as ei:
        parse_trace(p)
    assert ei.value.line == i + 1 and ei.value.path == str(p)
    assert "backwards" in str(ei.value) and "TYPE_ACCELEROMETER" in str(ei.value)
    assert str(ei.value).startswith(f"{p}:{i + 1}:")


def test_backwards_wifi_scan_time_is_an_error(tmp_path):
    lines = _trace_lines("5dd9e7c5c5b77e0006b17337")
    wifi = _indices(lines, "TYPE_WIFI")
    last = wifi[-1]
    f = lines[last].split("\t")
    f[0] = lines[wifi[0]].split("\t")[0]
    scans = {lines[i].split("\t")[0] for i in wifi}
    assert len(scans) > 1
    lines[last] = "\t".join(f)
    with pytest.raises(InputError) as ei:
        parse_trace(_write(tmp_path, lines))
    assert ei.value.line == last + 1 and "TYPE_WIFI" in str(ei.value)


def test_duplicate_timestamp_keeps_the_first_record(tmp_path, caplog):
    lines = _trace_lines()
    i = _indices(lines, "TYPE_ACCELEROMETER")[4]
    f = lines[i].split("\t")
    f[2] = "99.0"
    dup = "\t".join(f)
    lines = lines[: i + 1] + [dup] + lines[i + 1 :]
    with caplog.at_level(logging.WARNING, logger="pfsurvey"):
        tr = parse_trace(_write(tmp_path, lines))
    assert tr.n_duplicates == {"TYPE_ACCELEROMETER": 1} and tr.n_bad == 0
    assert 99.0 not in tr.accel[1][:, 0] and np.all(np.diff(tr.accel[0]) > 0)
    assert "duplicate" in caplog.text


def test_empty_and_header_only_files_are_errors(tmp_path):
    empty = tmp_path / "empty.txt"
    empty.write_bytes(b"")
    with pytest.raises(InputError, match="empty file") as ei:
        parse_trace(empty)
    assert ei.value.path == str(empty)
    blank = tmp_path / "blank.txt"
    blank.write_text("\n\n  \n")
    with pytest.raises(InputError, match="empty file"):
        parse_trace(blank)
    header = [ln for ln in _trace_lines() if ln.startswith("#")]
    with pytest.raises(InputError, match="no records"):
        parse_trace(_write(tmp_path, header, "header.txt"))


def test_no_imu_is_an_error(tmp_path):
    lines = [ln for ln in _trace_lines() if "\tTYPE_GYROSCOPE\t" not in ln]
    with pytest.raises(InputError, match="TYPE_GYROSCOPE"):
        parse_trace(_write(tmp_path, lines))


def test_no_mag_or_no_wifi_is_valid_with_a_warning(tmp_path, caplog):
    lines = _trace_lines()
    no_mag = [ln for ln in lines if "\tTYPE_MAGNETIC_FIELD\t" not in ln]
    no_wifi = [ln for ln in lines if "\tTYPE_WIFI\t" not in ln]
    with caplog.at_level(logging.WARNING, logger="pfsurvey"):
        a = parse_trace(_write(tmp_path, no_mag, "nomag.txt"))
        b = parse_trace(_write(tmp_path, no_wifi, "nowifi.txt"))
    assert a.mag is None and len(a.accel[0]) > 0 and len(a.wifi) > 0
    assert b.mag is not None and len(b.wifi) == 0
    assert list(b.wifi.columns) == ["t_ms", "scan_t_ms", "bssid", "ssid", "rssi_dbm", "freq_mhz"]
    assert "nomag.txt: no magnetometer" in caplog.text and "nowifi.txt: no WiFi" in caplog.text
    # uncalibrated magnetometer records are not a magnetometer
    assert a.n_skipped["TYPE_MAGNETIC_FIELD_UNCALIBRATED"] > 0


def test_unknown_record_type_is_skipped_not_bad(tmp_path):
    lines = _trace_lines()
    i = _indices(lines, "TYPE_ACCELEROMETER")[2]
    t = lines[i].split("\t")[0]
    lines.insert(i, f"{t}\tTYPE_FUTURE_SENSOR\t1\t2")
    tr = parse_trace(_write(tmp_path, lines))
    assert tr.n_bad == 0 and tr.n_skipped["TYPE_FUTURE_SENSOR"] == 1


# --------------------------------------------------------------------------- floor frame


@pytest.mark.parametrize("floor", [F1, F8], ids=["site1-F1", "site2-F8"])
def test_conversion_reproduces_floor_info_to_1cm(floor):
    _geom, info = read_ilc_floor(floor)
    ref = json.loads((floor / "floor_info.json").read_text())["map_info"]
    assert abs(info["width_m"] - ref["width"]) < 0.01
    assert abs(info["height_m"] - ref["height"]) < 0.01


def test_waypoints_lie_in_the_walkable_area():
    """The frame is right if the surveyors' clicks fall in the corridors, not in shops.

    Found on the copied walks: 100 % of waypoints inside the walkable area (and on the
    whole of site1/F1 and site2/F8, 935 waypoints: also 100 %). Mirroring the frame
    north-south puts a clearly smaller share there.
    """
    for floor in (F1, F8):
        geom, info = read_ilc_floor(floor)
        xy = np.concatenate(
            [parse_trace(p).waypoints[["x_m", "y_m"]].to_numpy() for p in list_traces(floor)]
        )
        d = shapely.distance(geom.walkable, shapely.points(xy))
        assert np.mean(d <= 0.5) >= 0.95, (floor, np.mean(d <= 0.5))
        mirrored = np.c_[xy[:, 0], info["height_m"] - xy[:, 1]]
        dm = shapely.distance(geom.walkable, shapely.points(mirrored))
        assert np.mean(dm <= 0.5) < np.mean(d <= 0.5) - 0.2


def test_invalid_geojson_geometry_names_the_file(tmp_path):
    floor = _floor_copy(tmp_path)
    gj = floor / "geojson_map.json"
    doc = json.loads(gj.read_text())
    doc["features"][0]["geometry"] = {
        "type": "Polygon",
        "coordinates": [[[0, 0], [1, 1], [1, 0], [0, 1], [0, 0]]],
    }
    gj.write_text(json.dumps(doc))
    with pytest.raises(InputError) as ei:
        import_ilc(floor, tmp_path / "b", workers=1)
    assert ei.value.path == str(gj) and "invalid" in str(ei.value)
    doc["features"][0]["geometry"] = {"type": "Polygon", "coordinates": [[["a", 0]]]}
    gj.write_text(json.dumps(doc))
    with pytest.raises(InputError) as ei:
        import_ilc(floor, tmp_path / "b", workers=1)
    assert ei.value.path == str(gj)
    gj.write_text("{not json")
    with pytest.raises(InputError) as ei:
        import_ilc(floor, tmp_path / "b", workers=1)
    assert ei.value.path == str(gj)
    assert not (tmp_path / "b").exists()


# --------------------------------------------------------------------------- import


def _check_walk(bdir: Path, walk: str, floor_id: str, src: Path):
    d = bdir / "walks" / walk
    tr = parse_trace(src / "path_data_files" / f"{walk}.txt")
    meta = read_walk_toml(d / "walk.toml")
    assert (meta.id, meta.floor, meta.source, meta.truth_kind) == (
        walk,
        floor_id,
        "ilc20",
        "waypoints",
    )
    assert meta.start_heading_rad is None
    assert (meta.start_x_m, meta.start_y_m) == (tr.waypoints.x_m.iloc[0], tr.waypoints.y_m.iloc[0])
    acc = read_sensor(d / "accel.parquet", "accel")
    np.testing.assert_array_equal(acc["t_ms"].to_numpy(), tr.accel[0])
    np.testing.assert_array_equal(acc[["x", "y", "z"]].to_numpy(), tr.accel[1])
    read_sensor(d / "gyro.parquet", "gyro")
    read_sensor(d / "mag.parquet", "mag")
    wifi = read_wifi(d / "wifi.parquet")
    assert len(wifi) == len(tr.wifi) and np.all(np.diff(wifi["scan_t_ms"].to_numpy()) >= 0)
    truth = read_truth(d / "truth.parquet")
    np.testing.assert_array_equal(
        truth[["t_ms", "x_m", "y_m"]].to_numpy(), tr.waypoints[["t_ms", "x_m", "y_m"]].to_numpy()
    )


def test_import_floor_writes_a_valid_building(tmp_path):
    bdir = tmp_path / "b"
    progress = []
    rep = import_ilc(F1, bdir, workers=1, progress=lambda i, n, w: progress.append((i, n, w)))
    assert rep.failed == [] and sorted(rep.imported) == F1_WALKS
    assert (rep.building, rep.floor) == ("site1", "F1") and rep.n_bad_lines == 0
    assert [p[0] for p in progress] == list(range(1, len(F1_WALKS) + 1))
    meta = read_building(bdir)
    assert meta.id == "site1" and meta.floors == ("F1",)
    assert sorted(meta.walks_on("F1")) == F1_WALKS
    fp = read_floorplan(bdir / "floors" / "F1" / "floorplan.geojson")
    assert abs(fp.properties["width_m"] - 239.8175) < 0.01
    assert abs(fp.properties["height_m"] - 176.4412) < 0.01
    assert fp.properties["source"] == "ilc20"
    assert fp.obstacles and fp.walkable.area < 239.82 * 176.45
    for w in F1_WALKS:
        _check_walk(bdir, w, "F1", F1)
    leftovers = [p.name for p in (bdir / "walks").iterdir() if p.name.startswith(".")]
    assert leftovers == []


def test_two_floors_merge_and_reimport_replaces(tmp_path):
    bdir = tmp_path / "b"
    import_ilc(F1, bdir, workers=2)
    stale = bdir / "walks" / F1_WALKS[0] / "stale.parquet"
    stale.write_bytes(b"x")
    rep8 = import_ilc(F8, bdir, workers=1)
    assert rep8.building == "site1" and sorted(rep8.imported) == F8_WALKS  # joins the existing id
    rep1 = import_ilc(F1, bdir, workers=2, walks=[F1_WALKS[0]])
    assert rep1.imported == [F1_WALKS[0]]
    meta = read_building(bdir)
    assert meta.floors == ("F1", "F8")
    assert sorted(meta.walks_on("F1")) == F1_WALKS and sorted(meta.walks_on("F8")) == F8_WALKS
    assert len(meta.walks) == len(F1_WALKS) + len(F8_WALKS)
    assert not stale.exists()  # the walk directory was replaced as a whole
    _check_walk(bdir, F1_WALKS[0], "F1", F1)
    _check_walk(bdir, F8_WALKS[0], "F8", F8)


def test_building_and_floor_conflicts(tmp_path):
    bdir = tmp_path / "b"
    import_ilc(F1, bdir, workers=1, walks=[SMALL])
    with pytest.raises(InputError, match="holds building 'site1'"):
        import_ilc(F8, bdir, building_id="other", workers=1)
    with pytest.raises(InputError, match="different floorplan"):
        import_ilc(F8, bdir, floor_id="F1", workers=1)
    assert read_building(bdir).walks == ((SMALL, "F1"),)


@pytest.mark.parametrize("bad", ["../x", "a/b", "..", "a..b", "", "x y"])
def test_bad_building_or_floor_id_is_an_error(tmp_path, bad):
    with pytest.raises(InputError, match="invalid building id"):
        import_ilc(F1, tmp_path / "b", building_id=bad, workers=1)
    with pytest.raises(InputError, match="invalid floor id"):
        import_ilc(F1, tmp_path / "b", floor_id=bad, workers=1)
    assert not (tmp_path / "b").exists()


def test_one_bad_walk_fails_alone(tmp_path):
    floor = _floor_copy(tmp_path, walks=F1_WALKS)
    pdf = floor / "path_data_files"
    good = [w for w in F1_WALKS if w != SMALL]
    # a walk with far too many malformed lines, one with '..' in its id, one without waypoints,
    # one with backwards time, an empty one
    lines = _trace_lines()
    acc = _indices(lines, "TYPE_ACCELEROMETER")
    junk = list(lines)
    for i in acc[:200]:
        junk[i] += "\tjunk"
    (pdf / f"{SMALL}.txt").write_text("\n".join(junk))
    shutil.copy(F1 / "path_data_files" / f"{SMALL}.txt", pdf / "a..b.txt")
    (pdf / "nowp.txt").write_text("\n".join(ln for ln in lines if "\tTYPE_WAYPOINT\t" not in ln))
    back = list(lines)
    back[acc[5]], back[acc[6]] = back[acc[6]], back[acc[5]]
    (pdf / "back.txt").write_text("\n".join(back))
    (pdf / "empty.txt").write_text("")
    rep = import_ilc(floor, tmp_path / "b", workers=2)
    assert sorted(rep.imported) == good
    failed = dict(rep.failed)
    assert set(failed) == {SMALL, "a..b", "nowp", "back", "empty"}
    assert "malformed" in failed[SMALL] and f"{SMALL}.txt" in failed[SMALL]
    assert "'..'" in failed["a..b"]
    assert "no TYPE_WAYPOINT" in failed["nowp"]
    assert f"back.txt:{acc[6] + 1}:" in failed["back"]
    assert "empty file" in failed["empty"]
    meta = read_building(tmp_path / "b")
    assert sorted(w for w, _ in meta.walks) == good
    assert sorted(p.name for p in (tmp_path / "b" / "walks").iterdir()) == good
    for w in good:
        _check_walk(tmp_path / "b", w, "F1", F1)


def test_walk_without_mag_and_wifi_imports_without_those_tables(tmp_path):
    floor = _floor_copy(tmp_path, walks=())
    lines = [
        ln
        for ln in _trace_lines()
        if "\tTYPE_MAGNETIC_FIELD\t" not in ln and "\tTYPE_WIFI\t" not in ln
    ]
    (floor / "path_data_files" / "bare.txt").write_text("\n".join(lines))
    rep = import_ilc(floor, tmp_path / "b", workers=1)
    assert rep.imported == ["bare"] and rep.failed == []
    assert any("no magnetometer" in w for w in rep.warnings)
    assert any("no WiFi" in w for w in rep.warnings)
    d = tmp_path / "b" / "walks" / "bare"
    assert sorted(p.name for p in d.iterdir()) == [
        "accel.parquet",
        "gyro.parquet",
        "rotvec.parquet",
        "truth.parquet",
        "walk.toml",
    ]


def test_failed_reimport_keeps_the_earlier_walk(tmp_path):
    floor = _floor_copy(tmp_path)
    bdir = tmp_path / "b"
    import_ilc(floor, bdir, workers=1)
    (floor / "path_data_files" / f"{SMALL}.txt").write_text("")
    rep = import_ilc(floor, bdir, workers=1)
    assert rep.imported == [] and [w for w, _ in rep.failed] == [SMALL]
    assert any("earlier import is kept" in w for w in rep.warnings)
    assert read_building(bdir).walks == ((SMALL, "F1"),)
    _check_walk(bdir, SMALL, "F1", F1)


def test_unknown_requested_walk_fails_alone(tmp_path):
    rep = import_ilc(F1, tmp_path / "b", workers=1, walks=[SMALL, "nosuch"])
    assert rep.imported == [SMALL]
    assert rep.failed[0][0] == "nosuch" and "no such trace file" in rep.failed[0][1]


def test_import_uses_the_config_share(tmp_path):
    floor = _floor_copy(tmp_path)
    lines = _trace_lines()
    acc = _indices(lines, "TYPE_ACCELEROMETER")
    for i in acc[:30]:
        lines[i] += "\tjunk"
    (floor / "path_data_files" / f"{SMALL}.txt").write_text("\n".join(lines))
    assert import_ilc(floor, tmp_path / "b1", workers=1).failed
    rep = import_ilc(floor, tmp_path / "b2", workers=1, cfg=IngestConfig(max_bad_line_share=0.05))
    assert rep.imported == [SMALL] and rep.n_bad_lines == 30
    assert (
        read_walk_toml(tmp_path / "b2" / "walks" / SMALL / "walk.toml").extra["n_bad_lines"] == 30
    )


def test_dead_worker_process_falls_back_in_process(tmp_path, monkeypatch):
    """A worker killed mid-walk (e.g. out of memory) costs time, not walks."""
    import os

    import pfsurvey.io.ilc as ilc

    parent = os.getpid()
    real = ilc._import_one

    def dies_in_worker(path, *args):
        if os.getpid() != parent and path.stem == F1_WALKS[1]:
            os._exit(3)
        return real(path, *args)

    monkeypatch.setattr(ilc, "_import_one", dies_in_worker)
    rep = import_ilc(F1, tmp_path / "b", workers=2)
    assert any("worker process died" in w for w in rep.warnings)
    assert sorted(rep.imported) == F1_WALKS and rep.failed == []
    for w in F1_WALKS:
        _check_walk(tmp_path / "b", w, "F1", F1)


# --------------------------------------------------------------------------- fast path


def _same_records(fast, slow):
    header, parsed, skipped, n_lines, n_data = fast
    h2, p2, s2, bad, lines, nd2 = slow
    assert (header, skipped, n_lines, n_data) == (h2, s2, len(lines), nd2) and bad == []
    for ty, (t, vals, ints, lno, strs) in parsed.items():
        t2, vals2, ints2, lno2, strs2 = p2[ty]
        for a, b in ((t, t2), (vals, vals2), (ints, ints2), (lno, lno2)):
            assert a.dtype == b.dtype and np.array_equal(a, b), ty
        assert strs == strs2, ty


@pytest.mark.parametrize(
    "path", sorted((DATA).glob("site*/F*/path_data_files/*.txt")), ids=lambda p: p.stem
)
def test_fast_path_takes_real_files_and_equals_the_line_parser(path):
    from pfsurvey.io.ilc import _records_fast, _records_slow

    raw = path.read_bytes()
    fast = _records_fast(raw)
    assert fast is not None
    _same_records(fast, _records_slow(raw))


def _edit(kind: str) -> list[str]:
    lines = _trace_lines()
    acc = _indices(lines, "TYPE_ACCELEROMETER")
    wifi = _indices(lines, "TYPE_WIFI")
    i = acc[6]
    f = lines[i].split("\t")
    if kind == "run_together":
        return lines[:i] + [lines[i] + lines[i + 1]] + lines[i + 2 :]
    if kind == "truncated":
        return lines[:i] + [lines[i][:30]]
    if kind in ("abc", "nan", "", "0x10", "1.5 ", "1_0"):
        f[3] = kind
    elif kind == "extra_field":
        f.append("junk")
    elif kind == "no_type_fields":
        return lines[:i] + [f"{f[0]}\tTYPE_ACCELER"] + lines[i:]
    elif kind == "ssid_type":
        g = lines[wifi[0]].split("\t")
        g[2] = "TYPE_X"
        lines[wifi[0]] = "\t".join(g)
        return lines
    elif kind == "empty_bssid":
        g = lines[wifi[0]].split("\t")
        g[3] = " "
        lines[wifi[0]] = "\t".join(g)
        return lines
    elif kind == "space_line":
        return lines[:i] + [" "] + lines[i:]
    elif kind == "signed_time":
        f[0] = "+" + f[0]
    elif kind == "type_token_later":
        return lines[:i] + [f"{f[0]}\tTXYZ\t1\tTYPE_Y\t2"] + lines[i:]
    elif kind == "huge_time":
        f[0] = "9" * 20
    elif kind == "non_ascii_type":
        return lines[:i] + [f"{f[0]}\tTYPE_Ä\t1"] + lines[i:]
    elif kind == "unknown_type":
        return lines[:i] + [f"{f[0]}\tTYPE_FUTURE\t1\t2"] + lines[i:]
    elif kind == "duplicate":
        return lines[: i + 1] + [lines[i]] + lines[i + 1 :]
    elif kind == "no_mag":
        return [ln for ln in lines if "\tTYPE_MAGNETIC_FIELD\t" not in ln]
    elif kind == "empty_ssid":
        g = lines[wifi[0]].split("\t")
        g[2] = ""
        lines[wifi[0]] = "\t".join(g)
        return lines
    lines[i] = "\t".join(f)
    return lines


@pytest.mark.parametrize(
    "kind",
    [
        "run_together",
        "truncated",
        "abc",
        "nan",
        "",
        "0x10",
        "1.5 ",
        "1_0",
        "extra_field",
        "no_type_fields",
        "ssid_type",
        "empty_bssid",
        "space_line",
        "signed_time",
        "non_ascii_type",
        "type_token_later",
        "huge_time",
    ],
)
def test_fast_path_declines_anything_unusual(kind):
    from pfsurvey.io.ilc import _records_fast

    assert _records_fast("\n".join(_edit(kind)).encode()) is None


@pytest.mark.parametrize("kind", ["unknown_type", "duplicate", "no_mag", "empty_ssid"])
def test_fast_path_equals_the_line_parser_on_valid_edits(kind):
    from pfsurvey.io.ilc import _records_fast, _records_slow

    raw = "\n".join(_edit(kind)).encode()
    fast = _records_fast(raw)
    assert fast is not None
    _same_records(fast, _records_slow(raw))


# --------------------------------------------------------------------------- executors


def _tree(bdir: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(bdir)): p.read_bytes() for p in sorted(bdir.rglob("*")) if p.is_file()
    }


@pytest.mark.parametrize("scheduler", ["threads", "distributed"])
def test_import_on_runs_executors_writes_the_same_building(tmp_path, scheduler):
    """The importer honours --scheduler like `run` (distributed: an own LocalCluster)."""
    ref = import_ilc(F1, tmp_path / "ref", scheduler="sync")
    rep = import_ilc(F1, tmp_path / "b", scheduler=scheduler, workers=2)
    assert rep.imported == ref.imported and rep.failed == [] and rep.warnings == ref.warnings
    assert _tree(tmp_path / "b") == _tree(tmp_path / "ref")


def test_import_refuses_an_unknown_scheduler_before_writing_walks(tmp_path):
    with pytest.raises(ValueError, match="unknown scheduler"):
        import_ilc(F1, tmp_path / "b", scheduler="dask")
    assert not (tmp_path / "b").exists()


def test_cli_import_takes_run_s_executor_options(tmp_path):
    from typer.testing import CliRunner

    from pfsurvey.cli import app

    floor = _floor_copy(tmp_path)
    res = CliRunner().invoke(
        app,
        ["import-ilc", str(floor), str(tmp_path / "b"), "--scheduler", "threads", "--workers", "2"],
    )
    assert res.exit_code == 0, res.output
    assert read_building(tmp_path / "b").walks == ((SMALL, "F1"),)
    res = CliRunner().invoke(
        app, ["import-ilc", str(floor), str(tmp_path / "c"), "--scheduler", "dask"]
    )
    assert res.exit_code == 2 and "unknown scheduler 'dask'" in res.output
