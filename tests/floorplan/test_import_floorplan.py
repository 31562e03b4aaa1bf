"""import-floorplan (issue 23): IMDF folder and zip, the geojson format, bad inputs, walls
cut at doors, the georeference round trip, existing walks kept, and the floorplan drawing."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from imdf_archive import GEOREF, fid, line, rect, write_imdf
from typer.testing import CliRunner

from pfsurvey.cli import app
from pfsurvey.config import load_config
from pfsurvey.errors import InputError
from pfsurvey.floorplan import Floorplan
from pfsurvey.floorplan.geojson import read_floorplan, write_floorplan
from pfsurvey.io.building import BuildingMeta, read_building, write_building_toml
from pfsurvey.io.floorplan_import import import_floorplan

runner = CliRunner()


def _tree_hash(d: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(d.rglob("*")):
        h.update(str(p.relative_to(d)).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    root = tmp_path_factory.mktemp("imdf")
    src = write_imdf(root / "venue")
    bdir = root / "bld"
    rep = import_floorplan(src, bdir, "imdf")
    return src, bdir, rep


def test_imdf_folder_two_levels(imported):
    _, bdir, rep = imported
    meta = read_building(bdir)
    assert meta.id == "Test_Campus"
    assert meta.floors == ("EG", "1.OG")  # short_name, by ordinal
    g = read_floorplan(bdir / "floors" / "EG" / "floorplan.geojson")
    # 20 x 10 m less the elevator (2 x 4) and the desk fixture (2 x 1)
    assert g.walkable.area == pytest.approx(190.0, abs=0.01)
    names = sorted(n for n, _ in g.rooms)
    assert "Room 101" in names and "WC" in names and "Lift" not in names
    assert fid("unit-eg-6") in names  # the unnamed office: its id
    assert len(g.doors) == 4
    assert len(g.obstacles) == 2  # the elevator and the desk
    assert g.properties["imdf_level_id"] == fid("level-eg")
    assert g.properties["imdf_ordinal"] == 0
    s = {f.floor: f for f in rep.floors}
    assert s["EG"].doors == 4 and s["EG"].rooms == 6
    assert ("amenity.geojson", 1, "feature type not used by pfsurvey") in rep.dropped
    text = "\n".join(rep.lines())
    assert "floor EG: walkable 190.0 m²" in text and "amenity.geojson: 1" in text


def test_imdf_zip_same_as_folder(imported, tmp_path):
    _, bdir, _ = imported
    src = write_imdf(tmp_path / "venue", as_zip=True)
    assert src.suffix == ".zip"
    import_floorplan(src, tmp_path / "bz", "imdf")
    for f in ("EG", "1.OG"):
        a = (bdir / "floors" / f / "floorplan.geojson").read_bytes()
        assert (tmp_path / "bz" / "floors" / f / "floorplan.geojson").read_bytes() == a


def test_walls_cut_at_doors(imported):
    _, bdir, _ = imported
    fp = Floorplan.from_geojson(bdir / "floors" / "EG" / "floorplan.geojson")
    x0, y0, x1, y1 = np.array(
        [
            (4.5, 5.5, 4.5, 6.5),  # corridor -> Room 101 through its door
            (14.5, 5.5, 14.5, 6.5),  # corridor -> Room 102
            (4.5, 4.5, 4.5, 3.5),  # corridor -> WC
            (15.5, 4.5, 15.5, 3.5),  # corridor -> the unnamed office
            (5.0, 5.0, 15.0, 5.0),  # along the corridor, over its two pieces' seam
            (2.0, 5.5, 2.0, 6.5),  # through the wall beside the door
            (5.3, 5.5, 5.3, 6.5),  # just past the door's end
            (11.0, 5.0, 11.0, 3.0),  # into the elevator shaft
            (16.0, 7.5, 16.0, 8.5),  # into the desk (fixture outline)
            (9.5, 8.0, 10.5, 8.0),  # Room 101 -> Room 102: wall
        ]
    ).T
    assert fp.crosses(x0, y0, x1, y1).tolist() == [False] * 5 + [True] * 5
    assert fp.crosses_shapely(x0, y0, x1, y1).tolist() == [False] * 5 + [True] * 5
    doors = {tuple(sorted(r)) for _, r in fp.doors}
    assert ("Corridor", "Room 101") in doors


def test_georef_round_trip(imported):
    _, bdir, _ = imported
    meta = read_building(bdir)
    g = meta.georef_of("EG")
    assert g is not None and g.rotation_deg == 0.0
    assert meta.north_of("EG") == pytest.approx(g.true_north_deg) == pytest.approx(90.0)
    # the venue's corners (m, in the generator's frame) -> lon/lat -> the imported frame
    corners = np.array([(0, 0), (20, 0), (20, 10), (0, 10), (15, 8), (17, 9)], float)
    lat, lon = GEOREF.to_wgs84(corners[:, 0], corners[:, 1])
    x, y = g.to_floor(lat, lon)
    # both frames are ENU planes with +x east, origins ~ the same point: a translation
    d = np.c_[x, y] - corners
    assert np.ptp(d, axis=0).max() < 1e-3
    fp = read_floorplan(bdir / "floors" / "EG" / "floorplan.geojson")
    wx0, wy0, wx1, wy1 = fp.walkable.bounds
    assert (wx0, wy0) == pytest.approx((x[0], y[0]), abs=1e-6)
    assert (wx1, wy1) == pytest.approx((x[2], y[2]), abs=1e-6)
    # and floor metres go back to the archive's lon/lat
    blat, blon = g.to_wgs84(np.array([wx1]), np.array([wy1]))
    assert blat[0] == pytest.approx(lat[2], abs=1e-9) and blon[0] == pytest.approx(lon[2], abs=1e-9)


def test_existing_walks_and_floors_kept(tmp_path):
    bdir = tmp_path / "bld"
    from shapely.geometry import box

    (bdir / "floors" / "X").mkdir(parents=True)
    write_floorplan(bdir / "floors" / "X" / "floorplan.geojson", box(0, 0, 30, 30), [])
    write_building_toml(
        bdir,
        BuildingMeta(
            id="B", floors=("X", "EG"), walks=(("w1", "X"), ("w2", "EG")), north_deg=(("X", 12.0),)
        ),
    )
    (bdir / "floors" / "EG").mkdir()
    write_floorplan(bdir / "floors" / "EG" / "floorplan.geojson", box(0, 0, 5, 5), [])
    rep = import_floorplan(write_imdf(tmp_path / "venue"), bdir, "imdf")
    meta = read_building(bdir)
    assert meta.id == "B"
    assert meta.floors == ("X", "EG", "1.OG")
    assert dict(meta.walks) == {"w1": "X", "w2": "EG"}
    assert meta.north_of("X") == 12.0 and meta.georef_of("X") is None
    eg = {f.floor: f for f in rep.floors}["EG"]
    assert eg.replaced and eg.walks_kept == 1
    assert "replaced the earlier plan (1 walks on it kept)" in "\n".join(rep.lines())


def test_one_level_by_floor(tmp_path):
    rep = import_floorplan(write_imdf(tmp_path / "v"), tmp_path / "b", "imdf", floor="1.OG")
    assert [f.floor for f in rep.floors] == ["1.OG"]
    assert read_building(tmp_path / "b").floors == ("1.OG",)
    with pytest.raises(InputError, match="names no level"):
        import_floorplan(tmp_path / "v", tmp_path / "c", "imdf", floor="F9")


# --------------------------------------------------------------------------- bad input


def _no_manifest(files):
    del files["manifest.json"]


def _unit_unknown_level(files):
    files["unit.geojson"]["features"][3]["properties"]["level_id"] = "no-such-level"


def _unit_point(files):
    files["unit.geojson"]["features"][2]["geometry"] = {"type": "Point", "coordinates": [11, 49]}


def _opening_polygon(files):
    files["opening.geojson"]["features"][0]["geometry"] = rect(4, 5.9, 5, 6.1)


def _fixture_unknown_level(files):
    files["fixture.geojson"]["features"][0]["properties"]["level_id"] = fid("nowhere")


def _tiny_walkable(files):
    for f in files["unit.geojson"]["features"]:
        f["properties"]["category"] = "nonpublic"
    files["unit.geojson"]["features"][0]["properties"]["category"] = "walkway"
    files["unit.geojson"]["features"][0]["geometry"] = rect(0, 4, 2, 6)


def _opening_line_ok(files):  # a control: a valid edit imports fine
    files["opening.geojson"]["features"][0]["geometry"] = line(4, 6, 5.5, 6)


@pytest.mark.parametrize(
    "edit, as_zip, where, words",
    [
        (_no_manifest, False, "venue", "no manifest.json"),
        (_no_manifest, True, "venue.zip", "no manifest.json"),
        (
            _unit_unknown_level,
            False,
            "unit.geojson",
            f"feature {fid('unit-eg-3')} (unit): level_id",
        ),
        (_unit_unknown_level, True, "unit.geojson", "'no-such-level' is not a level"),
        (
            _unit_point,
            False,
            "unit.geojson",
            f"feature {fid('unit-eg-2')} (unit): expected Polygon",
        ),
        (_opening_polygon, False, "opening.geojson", "expected LineString, got Polygon"),
        (_fixture_unknown_level, False, "fixture.geojson", f"feature {fid('fixture-eg-0')}"),
        (_tiny_walkable, False, "unit.geojson", "walkable area 4.0 m² is under 10 m²"),
    ],
)
def test_bad_imdf_exits_2_and_writes_nothing(tmp_path, edit, as_zip, where, words):
    src = write_imdf(tmp_path / "venue", as_zip=as_zip, edit=edit)
    bdir = tmp_path / "bld"
    r = runner.invoke(app, ["import-floorplan", str(src), str(bdir), "--format", "imdf"])
    assert r.exit_code == 2, r.output
    assert where in r.output and words in r.output, r.output
    assert not bdir.exists()


def test_bad_input_leaves_an_existing_building_untouched(imported, tmp_path):
    _, bdir0, _ = imported
    import shutil

    bdir = tmp_path / "bld"
    shutil.copytree(bdir0, bdir)
    before = _tree_hash(bdir)
    src = write_imdf(tmp_path / "venue", edit=_unit_point)
    r = runner.invoke(app, ["import-floorplan", str(src), str(bdir), "--format", "imdf"])
    assert r.exit_code == 2
    assert _tree_hash(bdir) == before


def test_valid_edit_imports(tmp_path):
    src = write_imdf(tmp_path / "venue", edit=_opening_line_ok)
    r = runner.invoke(app, ["import-floorplan", str(src), str(tmp_path / "b"), "--format", "imdf"])
    assert r.exit_code == 0, r.output
    assert "floor EG: walkable 190.0 m²" in r.output


def test_category_table_from_config(tmp_path):
    src = write_imdf(tmp_path / "venue")
    cfg = load_config(sets=['floorplan_import.walkable_categories="walkway,office,room,elevator"'])
    rep = import_floorplan(src, tmp_path / "b", "imdf", cfg=cfg)
    eg = {f.floor: f for f in rep.floors}["EG"]
    assert eg.walkable_m2 == pytest.approx(200 - 40 - 2, abs=0.01)  # WC now an obstacle
    assert eg.rooms == 6


def test_image_format_needs_a_calibration(tmp_path):
    # the image format itself is tested in tests/floorplan/test_floorplan_image.py
    p = tmp_path / "plan.png"
    p.write_bytes(b"\x89PNG")
    r = runner.invoke(app, ["import-floorplan", str(p), str(tmp_path / "b"), "--format", "image"])
    assert r.exit_code == 2 and "give exactly one calibration" in r.output
    assert not (tmp_path / "b").exists()


# --------------------------------------------------------------------------- geojson


def test_geojson_format_with_georef(imported, tmp_path):
    _, bdir0, _ = imported
    src = bdir0 / "floors" / "EG" / "floorplan.geojson"
    bdir = tmp_path / "b"
    r = runner.invoke(
        app,
        [
            "import-floorplan",
            str(src),
            str(bdir),
            "--format",
            "geojson",
            "--floor",
            "G0",
            "--georef",
            "49.45,11.08,30",
            "--building",
            "HQ",
        ],
    )
    assert r.exit_code == 0, r.output
    meta = read_building(bdir)
    assert meta.id == "HQ" and meta.floors == ("G0",)
    g = meta.georef_of("G0")
    assert g is not None and g.rotation_deg == 30.0
    assert meta.north_of("G0") == pytest.approx(60.0)
    a, b = read_floorplan(src), read_floorplan(bdir / "floors" / "G0" / "floorplan.geojson")
    assert b.walkable.equals(a.walkable) and len(b.walls) == len(a.walls)
    assert b.properties["floor"] == "G0"


def test_geojson_format_refuses_bad_files(tmp_path):
    from shapely.geometry import box

    bad = tmp_path / "small.geojson"
    write_floorplan(bad, box(0, 0, 2, 2), [])
    r = runner.invoke(
        app, ["import-floorplan", str(bad), str(tmp_path / "b"), "--format", "geojson"]
    )
    assert r.exit_code == 2 and "4.0 m² is under 10 m²" in r.output
    lonlat_plan = tmp_path / "lonlat.geojson"
    write_floorplan(lonlat_plan, box(11.08, 49.44, 11.081, 49.441), [])
    r = runner.invoke(
        app, ["import-floorplan", str(lonlat_plan), str(tmp_path / "b"), "--format", "geojson"]
    )
    assert r.exit_code == 2 and "look like lon/lat degrees" in r.output
    notjson = tmp_path / "x.geojson"
    notjson.write_text(
        '{"type": "FeatureCollection", "features": [{"properties": {"kind": '
        '"room", "name": "a"}, "geometry": {"type": "Point", "coordinates": [0, 0]}}]}'
    )
    r = runner.invoke(
        app, ["import-floorplan", str(notjson), str(tmp_path / "b"), "--format", "geojson"]
    )
    assert r.exit_code == 2 and "x.geojson" in r.output and "feature 0 (room)" in r.output
    r = runner.invoke(
        app,
        ["import-floorplan", str(bad), str(tmp_path / "b"), "--format", "imdf", "--georef", "1,2"],
    )
    assert r.exit_code == 2
    assert not (tmp_path / "b").exists()


# --------------------------------------------------------------------------- drawing


def test_floorplan_drawing(imported, tmp_path, monkeypatch):
    _, bdir, _ = imported
    out = tmp_path / "eg.png"
    r = runner.invoke(app, ["floorplan", str(bdir), "--floor", "EG", "--out", str(out)])
    assert r.exit_code == 0, r.output
    from PIL import Image

    with Image.open(out) as im:
        assert im.size[0] > 500
    r = runner.invoke(app, ["floorplan", str(bdir), "--floor", "NOPE"])
    assert r.exit_code == 2 and "floorplan not found" in r.output
    # by default into the working directory, never into the building (the pipeline's input)
    before = _tree_hash(bdir)
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, ["floorplan", str(bdir), "--floor", "1.OG"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / f"floorplan_{bdir.name}_1.OG.png").is_file()
    assert _tree_hash(bdir) == before


def test_image_placement_affine(tmp_path):
    from shapely.geometry import box

    from pfsurvey.floorplan.draw import image_placement, render_floor

    fd = tmp_path / "b" / "floors" / "F1"
    fd.mkdir(parents=True)
    img = np.zeros((50, 100, 3), np.uint8)
    img[:, :50] = 255
    from PIL import Image

    Image.fromarray(img).save(fd / "source_image.png")
    aff = [0.2, 0.0, 0.0, 0.0, -0.2, 10.0]  # 100 x 50 px -> 20 x 10 m, rows downward
    write_floorplan(
        fd / "floorplan.geojson",
        box(0, 0, 20, 10),
        [],
        properties={"source_image": "source_image.png", "image_affine": aff},
    )
    path, m = image_placement(
        fd / "floorplan.geojson", read_floorplan(fd / "floorplan.geojson").properties
    )
    assert path.name == "source_image.png"
    assert m @ np.array([100, 50, 1.0]) == pytest.approx([20.0, 0.0])
    out = render_floor(tmp_path / "b", "F1", tmp_path / "f1.png")  # no building.toml: no arrow
    assert out.is_file()
    from pfsurvey.floorplan.files import floor_image

    fp = fd / "floorplan.geojson"
    assert floor_image(fp) == (fd / "source_image.png", (0.0, 20.0, 0.0, 10.0))
    rot = [0.0, 0.2, 0.0, 0.2, 0.0, 0.0]  # turned a quarter: drawn, but no extent
    write_floorplan(fp, box(0, 0, 20, 10), [], properties={"image_affine": rot})
    assert floor_image(fp) is None
    assert render_floor(tmp_path / "b", "F1", tmp_path / "f1r.png").is_file()


# --------------------------------------------------------------------------- details


def test_floor_ids_from_short_name_else_ordinal_stable(tmp_path):
    def edit(files):
        lv = files["level.geojson"]["features"]
        lv[0]["properties"]["short_name"] = None  # -> L0
        lv[1]["properties"]["short_name"] = {"en": "Level 1 / Süd"}  # sanitised

    src = write_imdf(tmp_path / "v", edit=edit)
    a = import_floorplan(src, tmp_path / "a", "imdf")
    b = import_floorplan(src, tmp_path / "b", "imdf")
    assert [f.floor for f in a.floors] == [f.floor for f in b.floors] == ["L0", "Level_1_S_d"]
    by_level = import_floorplan(src, tmp_path / "c", "imdf", floor=fid("level-og1"))
    assert [f.floor for f in by_level.floors] == ["Level_1_S_d"]


def test_same_short_name_twice_gets_the_level_id(tmp_path):
    def edit(files):
        for lv in files["level.geojson"]["features"]:
            lv["properties"]["short_name"] = {"en": "X"}

    rep = import_floorplan(write_imdf(tmp_path / "v", edit=edit), tmp_path / "b", "imdf")
    assert [f.floor for f in rep.floors] == ["X", f"X_{fid('level-og1')[:8]}"]


def test_zip_with_a_top_folder_and_a_multipolygon_unit(tmp_path):
    import json
    import zipfile

    def edit(files):
        u = files["unit.geojson"]["features"][2]  # Room 101 in two parts
        a, b = rect(0, 6, 4, 10)["coordinates"], rect(6, 6, 10, 10)["coordinates"]
        u["geometry"] = {"type": "MultiPolygon", "coordinates": [a, b]}

    d = write_imdf(tmp_path / "v", edit=edit)
    z = tmp_path / "nested.zip"
    with zipfile.ZipFile(z, "w") as zf:
        for p in d.iterdir():
            zf.writestr(f"venue_export/{p.name}", p.read_text())
    rep = import_floorplan(z, tmp_path / "b", "imdf")
    g = read_floorplan(tmp_path / "b" / "floors" / "EG" / "floorplan.geojson")
    names = [n for n, _ in g.rooms]
    assert "Room 101 #1" in names and "Room 101 #2" in names
    assert {f.floor for f in rep.floors} == {"EG", "1.OG"}
    assert json.loads((d / "manifest.json").read_text())["version"] == "1.0.0"


def test_self_intersecting_unit_repaired_and_reported(tmp_path):
    def edit(files):
        u = files["unit.geojson"]["features"][4]  # the WC as a bow tie
        c = u["geometry"]["coordinates"][0]
        u["geometry"]["coordinates"] = [[c[0], c[2], c[1], c[3], c[0]]]

    rep = import_floorplan(write_imdf(tmp_path / "v", edit=edit), tmp_path / "b", "imdf")
    assert any("repaired with make_valid" in why for _, _, why in rep.dropped)


def test_feature_without_id_and_other_building_refused(imported, tmp_path):
    def edit(files):
        del files["opening.geojson"]["features"][1]["id"]

    src = write_imdf(tmp_path / "v", edit=edit)
    with pytest.raises(InputError, match="opening.geojson.*feature 1: no 'id'"):
        import_floorplan(src, tmp_path / "b", "imdf")
    _, bdir, _ = imported
    with pytest.raises(InputError, match="holds building 'Test_Campus'"):
        import_floorplan(imported[0], bdir, "imdf", building="Other")


def test_unknown_and_missing_categories_reported(tmp_path):
    def edit(files):
        u = files["unit.geojson"]["features"]
        u[4]["properties"]["category"] = "spa"  # the WC
        u[6]["properties"].pop("category")  # the unnamed office

    src = write_imdf(tmp_path / "v", edit=edit)
    rep = import_floorplan(src, tmp_path / "b", "imdf")
    why = {w for _, _, w in rep.dropped}
    assert "category 'spa' is no IMDF unit category: taken as non-walkable (an obstacle)" in why
    assert "no category: taken as non-walkable (an obstacle)" in why
    eg = {f.floor: f for f in rep.floors}["EG"]
    assert eg.walkable_m2 == pytest.approx(190 - 40 - 32, abs=0.01)
    cfg = load_config(sets=[f'floorplan_import.walkable_categories="{_walk_plus("spa")}"'])
    rep = import_floorplan(src, tmp_path / "c", "imdf", cfg=cfg)
    assert "category 'spa' is no IMDF unit category: taken as walkable" in {
        w for _, _, w in rep.dropped
    }


def _walk_plus(cat: str) -> str:
    from pfsurvey.config.floorplan import IMDF_WALKABLE

    return IMDF_WALKABLE + "," + cat


def test_wall_drawn_as_a_unit_needs_a_wider_opening_cut(tmp_path):
    def edit(files):
        u = files["unit.geojson"]["features"]
        u[2]["geometry"] = rect(0, 6.2, 10, 10)  # Room 101 behind a 20 cm drywall unit
        lid = u[2]["properties"]["level_id"]
        u.append(
            {
                "id": fid("wall-unit"),
                "type": "Feature",
                "feature_type": "unit",
                "geometry": rect(0, 6, 10, 6.2),
                "properties": {"category": "drywall", "level_id": lid, "name": None},
            }
        )

    src = write_imdf(tmp_path / "v", edit=edit)
    through = (4.5, 5.5, 4.5, 6.5)  # corridor -> Room 101 through the door at y = 6
    for cut, crosses in ((0.1, True), (0.25, False)):
        cfg = load_config(sets=[f"floorplan_import.opening_cut_m={cut}"])
        import_floorplan(src, tmp_path / f"b{cut}", "imdf", cfg=cfg)
        fp = Floorplan.from_geojson(tmp_path / f"b{cut}" / "floors" / "EG" / "floorplan.geojson")
        assert bool(fp.crosses(*through)) is crosses, cut
