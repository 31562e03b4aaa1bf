"""Inputs refused with a named error, the walk failing alone (issue 13, cases 3, 4 and 9)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from pfsurvey.config import ConfigError, load_config
from pfsurvey.errors import InputError
from pfsurvey.io.building import WalkMeta, read_building, walk_dir, write_walk_toml
from pfsurvey.io.ilc import import_ilc, parse_trace
from pfsurvey.pipeline.graph import run_pipeline

DATA = Path(__file__).resolve().parents[1] / "data" / "ilc20"
F1 = DATA / "site1" / "F1"
SMALL = "5dd9e7c59191710006b57065"  # 109 kB, 2 waypoints


def _lines():
    return (F1 / "path_data_files" / f"{SMALL}.txt").read_text(encoding="utf-8").split("\n")


def _write(tmp_path, lines, name="walk.txt"):
    p = tmp_path / name
    p.write_text("\n".join(lines), encoding="utf-8")
    return p


def _wp(lines):
    return [i for i, ln in enumerate(lines) if ln.split("\t")[1:2] == ["TYPE_WAYPOINT"]]


# ------------------------------------------------------------- 4. first ILC waypoint


@pytest.mark.parametrize("value", ["nan", "abc", ""])
def test_malformed_first_waypoint_fails_the_walk_naming_file_and_line(tmp_path, value):
    lines = _lines()
    i = _wp(lines)[0]
    f = lines[i].split("\t")
    f[2] = value
    lines[i] = "\t".join(f)
    p = _write(tmp_path, lines)
    with pytest.raises(InputError) as ei:
        parse_trace(p)
    assert ei.value.path == str(p) and ei.value.line == i + 1
    assert "first TYPE_WAYPOINT" in str(ei.value)


def test_malformed_later_waypoint_is_only_skipped(tmp_path):
    lines = _lines()
    i = _wp(lines)[1]
    f = lines[i].split("\t")
    f[2] = "nan"
    lines[i] = "\t".join(f)
    tr = parse_trace(_write(tmp_path, lines))
    assert tr.n_bad == 1 and len(tr.waypoints) == 1


def test_import_fails_only_the_walk_with_a_bad_first_waypoint(tmp_path):
    dst = tmp_path / "site9" / "F1"
    (dst / "path_data_files").mkdir(parents=True)
    for f in ("geojson_map.json", "floor_info.json"):
        shutil.copy(F1 / f, dst / f)
    good = sorted((F1 / "path_data_files").glob("*.txt"))[0]
    shutil.copy(good, dst / "path_data_files" / good.name)
    lines = _lines()
    i = _wp(lines)[0]
    f = lines[i].split("\t")
    f[3] = "nan"
    lines[i] = "\t".join(f)
    _write(dst / "path_data_files", lines, "badstart.txt")
    rep = import_ilc(dst, tmp_path / "B", workers=1)
    failed = dict(rep.failed)
    assert list(failed) == ["badstart"] and f"badstart.txt:{i + 1}" in failed["badstart"]
    assert good.stem in rep.imported


# ------------------------------------------------------------- not UTF-8


def test_utf16_trace_config_and_toml_say_so(tmp_path, tiny_building):
    p = tmp_path / "w16.txt"
    p.write_bytes("\n".join(_lines()[:50]).encode("utf-16"))
    with pytest.raises(InputError, match="UTF-16"):
        parse_trace(p)
    c = tmp_path / "c.toml"
    c.write_bytes("[pf1]\nn_min = 600\n".encode("utf-16"))
    with pytest.raises(ConfigError, match="UTF-16"):
        load_config([c])
    c.write_bytes(b'[pf1]\nsmoother = "caf\xe9"\n')
    with pytest.raises(ConfigError, match="not UTF-8.*0xe9"):
        load_config([c])
    bt = tiny_building / "building.toml"
    bt.write_bytes(bt.read_text().encode("utf-16"))
    with pytest.raises(InputError, match="UTF-16"):
        read_building(tiny_building)


# ------------------------------------------------------------- 3. start outside the floor


def test_start_problem_geometry():
    from shapely.geometry import Polygon, box

    from pfsurvey.floorplan.model import Floorplan

    hole = box(8, 1, 12, 4)
    walkable = Polygon(box(0, 0, 20, 5).exterior.coords, [hole.exterior.coords])
    fp = Floorplan(walkable, [[0, 0, 20, 0], [20, 0, 20, 5], [20, 5, 0, 5], [0, 5, 0, 0]])
    assert fp.start_problem(1.0, 2.5, 1.0) is None
    assert "outside the floor outline" in fp.start_problem(500.0, -300.0, 1.0)
    assert "outside the floor outline" in fp.start_problem(-0.5, 2.5, 1.0)
    assert fp.start_problem(8.5, 2.5, 1.0) is None  # in the obstacle, free space 0.5 m away
    assert "no free space within" in fp.start_problem(10.0, 2.5, 1.0)


@pytest.mark.parametrize("start", [(500.0, -300.0), (-40.0, 2.5)])
def test_start_outside_the_floor_fails_the_walk_alone(tiny_building, tmp_path, start):
    d = walk_dir(tiny_building, "w1")
    write_walk_toml(
        d / "walk.toml",
        WalkMeta(
            id="w1",
            floor="F1",
            start_x_m=start[0],
            start_y_m=start[1],
            start_heading_rad=0.0,
            truth_kind="dense",
            source="test",
        ),
    )
    cfg = load_config(
        sets=["pf1.baselines=", "pf1.n_min_rule=fixed", "pf1.n_min=100", "pf1.n_max=200"]
    )
    res = run_pipeline([tiny_building], tmp_path / "art", cfg, scheduler="sync", stages=["pf1"])
    rec = {r["walk"]: r for r in res.records if r["stage"] == "pf1"}
    assert rec["w1"]["status"] == "failed" and rec["w2"]["status"] == "ok"
    err = rec["w1"]["error"]
    assert str(d / "walk.toml") in err and "outside the floor outline" in err


# ------------------------------------------------------------- 9. ids: full match


@pytest.mark.parametrize("bad", ["F1_w01\n", "w\n", "a\tb", "w\x00", "\nw", "w\r", "é"])
def test_ids_are_full_matches_without_control_characters(bad):
    from pfsurvey.io.building import validate_id

    with pytest.raises(InputError, match="invalid walk id"):
        validate_id(bad, "walk", "x")


def test_walk_id_with_a_newline_in_building_toml_is_refused(tiny_building):
    bt = tiny_building / "building.toml"
    text = bt.read_text()
    assert '"w1"' in text
    bt.write_text(text.replace('"w1"', '"w1\\n"'))
    with pytest.raises(InputError, match="invalid walk id"):
        read_building(tiny_building)


def test_trace_file_with_a_newline_in_its_name_fails_alone(tmp_path):
    dst = tmp_path / "site9" / "F1"
    (dst / "path_data_files").mkdir(parents=True)
    for f in ("geojson_map.json", "floor_info.json"):
        shutil.copy(F1 / f, dst / f)
    shutil.copy(F1 / "path_data_files" / f"{SMALL}.txt", dst / "path_data_files" / "nl\n.txt")
    shutil.copy(F1 / "path_data_files" / f"{SMALL}.txt", dst / "path_data_files" / "ok.txt")
    rep = import_ilc(dst, tmp_path / "B", workers=1)
    assert [w for w, _ in rep.failed] == ["nl\n"] and rep.imported == ["ok"]
