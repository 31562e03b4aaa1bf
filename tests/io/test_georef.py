"""The floor georeference: exact ENU against pyproj, round trips, building.toml, north."""

import numpy as np
import pytest

from pfsurvey.errors import InputError
from pfsurvey.io.building import BuildingMeta, read_building, write_building_toml
from pfsurvey.io.georef import Georef, georef_from_table, parse_georef


def _pyproj_enu(lat0, lon0, lat, lon):
    pyproj = pytest.importorskip("pyproj")
    t = pyproj.Transformer.from_pipeline(
        "+proj=pipeline +step +proj=cart +ellps=WGS84 "
        f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat0} +lon_0={lon0} +h_0=0"
    )
    e, n, _ = t.transform(lon, lat, np.zeros_like(lat), radians=False)
    return e, n


@pytest.mark.parametrize(
    "lat0,lon0", [(49.4478, 11.0847), (-33.9, 151.2), (0.0, -179.9), (69.6, 18.9)]
)
def test_to_floor_matches_pyproj_topocentric(lat0, lon0):
    rng = np.random.default_rng(3)
    lat = lat0 + rng.uniform(-0.005, 0.005, 200)  # within ~500 m
    lon = lon0 + rng.uniform(-0.005, 0.005, 200)
    e, n = _pyproj_enu(lat0, lon0, lat, lon)
    x, y = Georef(lat0, lon0, 0.0).to_floor(lat, lon)
    np.testing.assert_allclose(x, e, atol=1e-6)
    np.testing.assert_allclose(y, n, atol=1e-6)
    # a rotated frame is the same plane, turned counter-clockwise from east
    r = np.radians(30.0)
    xr, yr = Georef(lat0, lon0, 30.0).to_floor(lat, lon)
    np.testing.assert_allclose(xr, np.cos(r) * e + np.sin(r) * n, atol=1e-6)
    np.testing.assert_allclose(yr, -np.sin(r) * e + np.cos(r) * n, atol=1e-6)


def test_round_trip_sub_millimetre():
    g = Georef(49.4478, 11.0847, -17.0)
    rng = np.random.default_rng(5)
    x, y = rng.uniform(-2000, 2000, (2, 500))
    lat, lon = g.to_wgs84(x, y)
    x2, y2 = g.to_floor(lat, lon)
    assert np.abs(x2 - x).max() < 1e-3 and np.abs(y2 - y).max() < 1e-3
    lat0, lon0 = g.to_wgs84(0.0, 0.0)
    assert abs(lat0 - 49.4478) < 1e-9 and abs(lon0 - 11.0847) < 1e-9


def test_true_north_follows_rotation():
    # a point 100 m due north of the origin lies at true_north_deg in the floor frame
    for rot in (0.0, 12.5, 90.0, -40.0, 200.0):
        g = Georef(49.0, 11.0, rot)
        lat, lon = Georef(49.0, 11.0, 0.0).to_wgs84(0.0, 100.0)
        x, y = g.to_floor(lat, lon)
        ang = np.degrees(np.arctan2(y, x)) % 360.0
        assert abs((ang - g.true_north_deg + 180) % 360 - 180) < 1e-6


def test_building_toml_round_trip(tmp_path):
    fp = tmp_path / "floors" / "F1.5" / "floorplan.geojson"
    fp.parent.mkdir(parents=True)
    fp.write_text('{"type": "FeatureCollection", "features": []}')
    meta = BuildingMeta(
        id="B",
        floors=("F1.5",),
        walks=(),
        north_deg=(("F1.5", 77.5),),
        georef=(("F1.5", Georef(49.1, 11.2, 12.5)),),
    )
    write_building_toml(tmp_path, meta)
    text = (tmp_path / "building.toml").read_text()
    assert '[georef."F1.5"]' in text
    back = read_building(tmp_path)
    assert back.georef_of("F1.5") == Georef(49.1, 11.2, 12.5)
    assert back.north_of("F1.5") == 77.5


@pytest.mark.parametrize(
    "table,msg",
    [
        ({"origin_lat": 49.0}, "missing key 'origin_lon'"),
        ({"origin_lat": 91.0, "origin_lon": 0.0}, "not in [-90, 90]"),
        ({"origin_lat": True, "origin_lon": 0.0}, "finite number"),
        ({"origin_lat": 1.0, "origin_lon": "x"}, "finite number"),
        ({"origin_lat": 1.0, "origin_lon": 2.0, "rot": 3.0}, "unknown key"),
        ([1, 2], "must be a table"),
    ],
)
def test_bad_georef_tables_name_the_key(table, msg):
    with pytest.raises(InputError, match=msg.replace("[", r"\[").replace("]", r"\]")) as e:
        georef_from_table(table, "building.toml", "F1")
    assert "building.toml" in str(e.value)


def test_parse_georef_option():
    assert parse_georef("49.5,11.0,12") == Georef(49.5, 11.0, 12.0)
    assert parse_georef("49.5, 11.0") == Georef(49.5, 11.0, 0.0)
    for bad in ("49.5", "a,b,c", "1,2,3,4", "95,0,0", "nan,1,2"):
        with pytest.raises(ValueError, match="--georef"):
            parse_georef(bad)


@pytest.mark.parametrize("floor", ["site1/F1", "site2/F8"])
def test_ilc_import_writes_the_georeference_it_implies(tmp_path, floor):
    """The ILC20 floor frame (equirectangular sphere) and the written ENU georeference agree
    on the floor outline to 0.4 % of the extent, and north_deg is true north."""
    import json
    from pathlib import Path

    import shapely

    from pfsurvey.floorplan.geojson import read_floorplan
    from pfsurvey.io.ilc import import_ilc

    src = Path(__file__).resolve().parents[1] / "data" / "ilc20" / floor
    dst = tmp_path / src.parent.name / src.name
    (dst / "path_data_files").mkdir(parents=True)
    for f in ("geojson_map.json", "floor_info.json"):
        (dst / f).write_bytes((src / f).read_bytes())
    one = sorted((src / "path_data_files").glob("*.txt"))[0]
    (dst / "path_data_files" / one.name).write_bytes(one.read_bytes())
    bdir = tmp_path / "b"
    import_ilc(dst, bdir, workers=1)
    meta = read_building(bdir)
    fid = src.name
    g = meta.georef_of(fid)
    assert g is not None and g.rotation_deg == 0.0
    assert abs(meta.north_of(fid) - g.true_north_deg) < 1e-9
    outline = shapely.geometry.shape(
        json.loads((src / "geojson_map.json").read_text())["features"][0]["geometry"]
    )
    c = shapely.get_coordinates(outline)
    x, y = g.to_floor(c[:, 1], c[:, 0])
    fp = read_floorplan(bdir / "floors" / fid / "floorplan.geojson")
    ext = max(fp.properties["width_m"], fp.properties["height_m"])
    assert abs(x.min()) < 0.01 and abs(y.min()) < 0.01
    assert abs(x.max() - fp.properties["width_m"]) < 0.004 * ext
    assert abs(y.max() - fp.properties["height_m"]) < 0.004 * ext
