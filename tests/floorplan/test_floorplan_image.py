"""Floorplan images (issue 23): calibration fits, option parsing, and an image drawn with
matplotlib from a known floor (walls black on white, text labels in the rooms, door gaps)
whose import recovers the walls within 0.2 m."""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, MultiLineString, box

from pfsurvey.config.floorplan import ImageConfig
from pfsurvey.errors import InputError
from pfsurvey.floorplan.image import (
    CalLine,
    ImageCalibration,
    parse_cal,
    parse_color,
    parse_control_points,
    read_floorplan_image,
)
from pfsurvey.floorplan.model import Floorplan
from pfsurvey.io.georef import Georef

matplotlib.use("Agg")

# the known floor: 16 m x 10 m, a wall at x = 8 with a 1 m door (y 4.5-5.5), a wall at
# y = 6 on the west half with a 1 m door (x 3-4)
OUTLINE = box(0.0, 0.0, 16.0, 10.0)
WALLS = [
    [(0, 0), (16, 0), (16, 10), (0, 10), (0, 0)],
    [(8, 0), (8, 4.5)],
    [(8, 5.5), (8, 10)],
    [(0, 6), (3, 6)],
    [(4, 6), (8, 6)],
]
# labels inside the rooms, and one across the wall at x = 8 (its strokes touch the wall)
LABELS = [
    (2.0, 2.5, "Office 1.01"),
    (11.0, 3.0, "Meeting"),
    (1.5, 8.0, "Store"),
    (10, 8, "Lab"),
    (7.75, 8.9, "Hall"),
]
PX_PER_M = 25
MARGIN_M = 1.0


def draw(path, labels=True, wall_px=3.0):
    """Draw the floor; returns (W, H) px. Pixel (0, H) is floor (-1, -1)."""
    import matplotlib.pyplot as plt

    wm, hm = 16 + 2 * MARGIN_M, 10 + 2 * MARGIN_M
    w, h = int(wm * PX_PER_M), int(hm * PX_PER_M)
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(-MARGIN_M, 16 + MARGIN_M)
    ax.set_ylim(-MARGIN_M, 10 + MARGIN_M)
    ax.axis("off")
    for line in WALLS:
        xs, ys = zip(*line)
        ax.plot(xs, ys, "k-", lw=wall_px * 72 / 100, solid_capstyle="butt")
    if labels:
        for x, y, t in LABELS:
            ax.text(x, y, t, fontsize=9, color="0.1")
    fig.savefig(path, dpi=100, facecolor="white")
    plt.close(fig)
    return w, h


def calibration(w, h):
    return ImageCalibration.from_control_points(
        [(0, h, -MARGIN_M, -MARGIN_M), (w, 0, 16 + MARGIN_M, 10 + MARGIN_M)]
    )


def _dense(lines, step=0.05):
    pts = []
    for ls in lines:
        n = max(2, int(math.ceil(ls.length / step)) + 1)
        pts.append(
            np.array([ls.interpolate(t, normalized=True).coords[0] for t in np.linspace(0, 1, n)])
        )
    return np.vstack(pts)


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    p = tmp_path_factory.mktemp("img") / "plan.png"
    w, h = draw(p)
    geom, rep = read_floorplan_image(p, calibration(w, h))
    return p, (w, h), geom, rep


def test_walkable_area_within_0_2_m(drawn):
    _, _, geom, rep = drawn
    wk = geom.walkable
    # Hausdorff on the walkable area: each within 0.2 m of the other
    assert OUTLINE.buffer(0.2).contains(wk)
    assert wk.buffer(0.2).contains(OUTLINE)
    assert abs(wk.area - OUTLINE.area) < 0.05 * OUTLINE.area
    assert rep.walkable_m2 == pytest.approx(wk.area)
    assert "Otsu" in rep.selection


def test_walls_within_0_2_m_and_labels_gone(drawn):
    _, _, geom, _ = drawn
    truth = _dense([LineString(c) for c in WALLS])
    got = _dense(list(geom.walls))
    tree_t = shapely.STRtree([LineString(c) for c in WALLS])
    d_got = shapely.distance(shapely.points(got), MultiLineString(WALLS))
    assert d_got.max() <= 0.2, "a recovered wall (a text label?) is > 0.2 m from every true wall"
    d_truth = shapely.distance(
        shapely.points(truth), MultiLineString([ls.coords for ls in geom.walls])
    )
    assert d_truth.max() <= 0.2, "a true wall is missing from the recovered walls"
    assert len(tree_t.geometries) == len(WALLS)
    # one walkable piece: the doors kept the rooms joined
    assert len(geom.rooms) == 1 and geom.rooms[0][0] == "floor"


def test_doors_open_walls_closed(drawn):
    _, _, geom, _ = drawn
    fp = Floorplan.from_geometry(geom)
    # through the doors: free; through the walls beside them: blocked
    x0, y0 = np.array([7.0, 3.5, 7.0, 1.5]), np.array([5.0, 5.0, 2.0, 5.0])
    x1, y1 = np.array([9.0, 3.5, 9.0, 1.5]), np.array([5.0, 7.0, 2.0, 7.0])
    assert fp.crosses(x0, y0, x1, y1).tolist() == [False, False, True, True]
    # a label's spot is walkable and crossing it is free
    assert not fp.crosses([1.0], [2.6], [5.0], [2.6])[0]


def test_properties_carry_placement(drawn):
    p, (w, h), geom, _ = drawn
    im = geom.properties["image"]
    assert (im["width_px"], im["height_px"]) == (w, h)
    assert im["file"] == p.name
    cal = ImageCalibration(tuple(im["affine"]))
    assert cal.m_per_px == pytest.approx(1 / PX_PER_M)


def test_without_labels_same_walls(tmp_path, drawn):
    p = tmp_path / "plain.png"
    w, h = draw(p, labels=False)
    geom, rep = read_floorplan_image(p, calibration(w, h))
    assert not any("text" in d for d in rep.dropped)
    assert any("text" in d for d in drawn[3].dropped)
    assert geom.walkable.symmetric_difference(drawn[2].walkable).area < 0.5


def test_colour_choice(tmp_path, drawn):
    p, (w, h), _, _ = drawn
    geom, rep = read_floorplan_image(p, calibration(w, h), walkable_color=(255, 255, 255), tol=60)
    assert geom.walkable.symmetric_difference(drawn[2].walkable).area < 0.5
    geom2, _ = read_floorplan_image(p, calibration(w, h), wall_color=(0, 0, 0), tol=200)
    assert OUTLINE.buffer(0.2).contains(geom2.walkable)
    # a colour no pixel has: refused, naming the colour
    with pytest.raises(InputError, match=r"plan.png.*under 10 m\^2.*#ff0000.*colour"):
        read_floorplan_image(p, calibration(w, h), walkable_color=(255, 0, 0))


def test_small_walkable_refused_names_threshold(drawn):
    p, (w, h), _, _ = drawn
    big = ImageConfig(min_walkable_m2=1000.0)
    with pytest.raises(InputError, match="Otsu"):
        read_floorplan_image(p, calibration(w, h), cfg=big)


def test_unreadable_image(tmp_path):
    bad = tmp_path / "plan.png"
    bad.write_text("not an image")
    cal = ImageCalibration.from_scale(0.05, (0, 100))
    with pytest.raises(InputError, match=r"plan.png: cannot read the image"):
        read_floorplan_image(bad, cal)
    with pytest.raises(InputError, match=r"missing.png: floorplan image not found"):
        read_floorplan_image(tmp_path / "missing.png", cal)


# --------------------------------------------------------------------------- calibration


def _similarity(s, th, tx, ty):
    p, q = s * math.cos(th), s * math.sin(th)
    return ImageCalibration((p, q, tx, q, -p, ty))


def test_two_points_exact():
    rng = np.random.default_rng(3)
    for _ in range(20):
        true = _similarity(
            rng.uniform(0.01, 0.5), rng.uniform(-np.pi, np.pi), *rng.normal(0, 50, 2)
        )
        uv = rng.uniform(0, 2000, (2, 2))
        xy = np.column_stack(true.to_floor(uv[:, 0], uv[:, 1]))
        fit = ImageCalibration.from_control_points(np.hstack([uv, xy]))
        assert np.allclose(fit.affine, true.affine, atol=1e-9)
        assert fit.residual_m < 1e-9


def test_noisy_points_residual():
    rng = np.random.default_rng(4)
    true = _similarity(0.05, 0.3, 10.0, -4.0)
    uv = rng.uniform(0, 2000, (6, 2))
    xy = np.column_stack(true.to_floor(uv[:, 0], uv[:, 1])) + rng.normal(0, 0.1, (6, 2))
    fit = ImageCalibration.from_control_points(np.hstack([uv, xy]))
    assert 0.02 < fit.rms_m <= fit.residual_m < 0.5
    assert fit.m_per_px == pytest.approx(0.05, rel=0.01)
    assert math.radians(fit.rotation_deg) == pytest.approx(0.3, abs=0.01)
    # the same with one point 3 m off: refused, naming that point
    xy[2] += 3.0
    with pytest.raises(InputError, match=r"--control-points: control point 3 disagrees.* m"):
        ImageCalibration.from_control_points(np.hstack([uv, xy]))


def test_collinear_and_coincident_refused():
    pts = [(0, 0, 0, 0), (100, 100, 5, -5), (200, 200, 10, -10)]
    with pytest.raises(InputError, match="collinear"):
        ImageCalibration.from_control_points(pts)
    with pytest.raises(InputError, match="coincide"):
        ImageCalibration.from_control_points([(0, 0, 0, 0), (0, 0, 5, 5)])
    with pytest.raises(InputError, match="at least two"):
        ImageCalibration.from_control_points([(0, 0, 0, 0)])


def test_flip_and_ilc_placement():
    # the ILC20 placement: bottom-left pixel at (0, 0), top-right at the extent
    cal = ImageCalibration.from_control_points([(0, 600, 0, 0), (800, 0, 240.0, 180.0)])
    x, y = cal.to_floor([0, 800, 0], [0, 600, 600])
    assert np.allclose(x, [0, 240, 0], atol=1e-9) and np.allclose(y, [180, 0, 0], atol=1e-9)
    u, v = cal.to_pixel(x, y)
    assert np.allclose(u, [0, 800, 0]) and np.allclose(v, [0, 600, 600])
    assert cal.m_per_px == pytest.approx(0.3) and cal.rotation_deg == pytest.approx(0, abs=1e-9)


def test_from_scale():
    cal = ImageCalibration.from_scale(0.1, (10, 200), 90.0)
    # image +px points along floor +y; image up (-py) along floor -x
    x, y = cal.to_floor([10, 20, 10], [200, 200, 190])
    assert np.allclose(x, [0, 0, -1], atol=1e-12) and np.allclose(y, [0, 1, 0], atol=1e-12)
    for bad in (0.0, -0.5, float("nan")):
        with pytest.raises(InputError, match="--scale-m-per-px: scale must be a positive"):
            ImageCalibration.from_scale(bad, (0, 0))


def test_from_cal_through_georef():
    line = parse_cal("49.4478, 11.0847, 30, 0.05")
    assert line == CalLine(49.4478, 11.0847, 30.0, 0.05)
    g = Georef(49.4470, 11.0840, 12.0)
    cal, used = ImageCalibration.from_cal(line, (1000, 600), g)
    assert used is g
    lat, lon = g.to_wgs84(*cal.to_floor(500, 300))
    assert lat == pytest.approx(49.4478, abs=1e-9) and lon == pytest.approx(11.0847, abs=1e-9)
    # image up (towards row 0) is at bearing 30 deg: north 100 px * 0.05 m * cos 30
    lat2, lon2 = g.to_wgs84(*cal.to_floor(500, 200))
    north = Georef(49.4478, 11.0847, 0.0).to_floor(lat2, lon2)
    assert north[0] == pytest.approx(5 * math.sin(math.radians(30)), abs=1e-3)
    assert north[1] == pytest.approx(5 * math.cos(math.radians(30)), abs=1e-3)
    # without a georeference the floor frame is put at the image centre, +x east
    cal2, g2 = ImageCalibration.from_cal(line, (1000, 600))
    assert (g2.origin_lat, g2.origin_lon, g2.rotation_deg) == (49.4478, 11.0847, 0.0)
    assert np.allclose(cal2.to_floor(500, 300), (0, 0), atol=1e-6)


def test_parsers():
    pts = parse_control_points("0,588,0,0; 800,0,239.8,176.4;")
    assert pts.shape == (2, 4) and pts[1, 2] == 239.8
    for bad, msg in (
        ("0,588,0", "4 numbers"),
        ("0,1,2,3", "at least two"),
        ("a,b,c,d;1,2,3,4", "expected numbers"),
    ):
        with pytest.raises(InputError, match=msg):
            parse_control_points(bad)
    for bad, msg in (("1,2,3", "4 numbers"), ("95,0,0,1", "out of range"), ("1,2,3,0", "positive")):
        with pytest.raises(InputError, match=f"--cal: .*{msg}"):
            parse_cal(bad)
    assert parse_color("#C3EBF5") == (195, 235, 245)
    assert parse_color("195, 235, 245") == (195, 235, 245)
    with pytest.raises(InputError, match="0-255"):
        parse_color("300,0,0")


def test_calibration_from_options(drawn):
    from pfsurvey.floorplan.image import calibration_from_options

    p, (w, h), _, _ = drawn
    cal, g = calibration_from_options(p, control_points=f"0,{h},-1,-1;{w},0,17,11")
    assert g is None and cal.m_per_px == pytest.approx(0.04)
    cal, _ = calibration_from_options(p, scale_m_per_px=0.04)
    assert np.allclose(cal.to_floor(0, h), (0, 0))
    cal, _ = calibration_from_options(p, scale_m_per_px=0.04, origin_px="25,275", rotation_deg=0)
    assert np.allclose(cal.to_floor(25, 275), (0, 0))
    cal, g = calibration_from_options(p, cal="49.4,11.1,0,0.04")
    assert g is not None and np.allclose(cal.to_floor(w / 2, h / 2), (0, 0), atol=1e-6)
    with pytest.raises(InputError, match=r"plan.png: give exactly one calibration.*none"):
        calibration_from_options(p)
    with pytest.raises(InputError, match="--scale-m-per-px, --cal"):
        calibration_from_options(p, scale_m_per_px=0.1, cal="1,2,3,4")
    with pytest.raises(InputError, match=r"plan.png \(--scale-m-per-px\): scale must be"):
        calibration_from_options(p, scale_m_per_px=-0.1)
    with pytest.raises(InputError, match=r"plan.png \(--control-points\): .*collinear"):
        calibration_from_options(p, control_points="0,0,0,0;10,10,1,1;20,20,2,2")


# --------------------------------------------------------------------------- import-floorplan


def _cli(*args):
    from typer.testing import CliRunner

    from pfsurvey.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def test_import_floorplan_image_cli(tmp_path, drawn):
    import json

    p, (w, h), geom, _ = drawn
    b = tmp_path / "B"
    r = _cli(
        "import-floorplan",
        p,
        b,
        "--format",
        "image",
        "--floor",
        "F1",
        "--control-points",
        f"0,{h},-1,-1;{w},0,17,11",
    )
    assert r.exit_code == 0, r.output
    assert "residual max 0.000 m" in r.output and "Otsu" in r.output
    doc = json.loads((b / "floors" / "F1" / "floorplan.geojson").read_text())
    assert doc["properties"]["image_size_px"] == [w, h]
    cal = ImageCalibration(tuple(doc["properties"]["image_affine"]))
    assert np.allclose(cal.to_floor(0, h), (-1, -1))
    assert (b / "floors" / "F1" / "source_image.png").is_file()
    fp = Floorplan.from_geojson(b / "floors" / "F1" / "floorplan.geojson")
    assert fp.walkable.symmetric_difference(geom.walkable).area < 1e-6


@pytest.mark.parametrize(
    "opts, msg",
    [
        (["--control-points", "0,0,0,0;10,10,1,1;20,20,2,2"], "collinear"),
        (["--control-points", "0,0,0,0;100,0,4,0;0,100,0,9"], "disagrees"),
        (["--scale-m-per-px", "0"], "scale must be a positive"),
        (["--scale-m-per-px", "-0.04"], "scale must be a positive"),
        (["--scale-m-per-px", "0.04", "--walkable-color", "#ff0000"], "#ff0000"),
        (["--cal", "49,11,0,0.04", "--scale-m-per-px", "0.04"], "exactly one"),
        ([], "exactly one"),
    ],
)
def test_import_floorplan_image_refused(tmp_path, drawn, opts, msg):
    p = drawn[0]
    b = tmp_path / "B"
    r = _cli("import-floorplan", p, b, "--format", "image", *opts)
    assert r.exit_code == 2, r.output
    assert "plan.png" in r.output and msg in r.output
    assert not b.exists()


def test_import_floorplan_unreadable_image(tmp_path):
    bad = tmp_path / "scan.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    r = _cli(
        "import-floorplan", bad, tmp_path / "B", "--format", "image", "--scale-m-per-px", "0.05"
    )
    assert r.exit_code == 2 and "scan.png: cannot read the image" in r.output
    assert not (tmp_path / "B").exists()
