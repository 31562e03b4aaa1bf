"""import-gsd: GetSensorData logs (simulator-written, and a few seconds of hand-written lines)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from shapely.geometry import box
from typer.testing import CliRunner

from pfsurvey.cli import app
from pfsurvey.config import CheckinsConfig
from pfsurvey.errors import InputError
from pfsurvey.floorplan.geojson import write_floorplan
from pfsurvey.io.building import read_building, read_sensor, read_truth, read_walk_toml, read_wifi
from pfsurvey.io.checkins import parse_checkin_mode, read_checkins
from pfsurvey.io.georef import Georef
from pfsurvey.io.gsd import fit_clock, read_gsd
from pfsurvey.io.gsd_import import (
    GsdOptions,
    import_gsd,
    parse_floor_map,
    pressure_cut,
)
from pfsurvey.sim import simulate_building

runner = CliRunner()
GEO = Georef(49.0, 11.0, 0.0)
OFFSET_S = 5000.25  # sensor clock - app clock of the hand-written logs


def _log_text(
    taps=((1.0, 2.0, 3.0, "0"),),
    dur_s: float = 8.0,
    building: str = "7",
    acce: bool = True,
    gyro: bool = True,
    backwards: int = 0,
    pressure=None,
    zero_coords: bool = False,
    extra: tuple[str, ...] = (),
) -> str:
    """A GetSensorData log at 50 Hz; taps = (app s, x m, y m, POSI floor) in GEO's frame."""
    lines = [
        "% LogFile created by the 'GetSensorData' App for Android.",
        "% Version 2.21 July 2021",
        "% Manufacturer:            \tacme",
        "% Model:                   \tPhone-1",
    ]
    rng = np.random.default_rng(0)
    n = int(dur_s * 50)
    recs = []
    for i in range(n):
        app = 0.05 + i * 0.02
        sen = app + OFFSET_S - rng.uniform(0.0, 0.004)  # the app reads a little late
        if acce:
            recs.append((app, f"ACCE;{app:.4f};{sen:.4f};0.1;0.2;9.8;3"))
        if gyro:
            recs.append((app, f"GYRO;{app:.4f};{sen:.4f};0.01;0.02;0.03;3"))
        recs.append((app, f"MAGN;{app:.4f};{sen:.4f};20.0;5.0;-40.0;0"))
        recs.append((app, f"AHRS;{app:.4f};{sen:.4f};1.0;2.0;-30.0;0.1;0.2;0.3;3"))
        if i % 10 == 0:
            p = 1000.0 if pressure is None else pressure(app)
            recs.append((app, f"PRES;{app:.4f};{sen:.4f};{p:.4f};3"))
            recs.append((app, f"SOUN;{app:.4f};3093.40;0.09441;73.48"))
        if i % 100 == 50:
            recs.append((app, f"WIFI;{app:.4f};{sen - 0.1:.2f};net;AA:BB:CC:00:00:01;2437;-60"))
            recs.append((app, f"WIFI;{app:.4f};{sen - 0.1:.2f};a;b;AA:BB:CC:00:00:02;5180;-71"))
    for k, (app, x, y, fl) in enumerate(taps):
        lat, lon = GEO.to_wgs84(x, y)
        if zero_coords:
            lat = lon = 0.0
        recs.append(
            (app, f"POSI;{app:.4f};{k + 1};{float(lat):.12f};{float(lon):.12f};{fl};{building}")
        )
    recs.sort(key=lambda r: r[0])
    body = [r[1] for r in recs]
    if backwards:  # swap the sensor times of a few ACCE rows with their successor's
        acc = [i for i, ln in enumerate(body) if ln.startswith("ACCE")]
        for j in range(backwards):
            a, b = acc[10 + 3 * j], acc[11 + 3 * j]
            pa, pb = body[a].split(";"), body[b].split(";")
            pa[2], pb[2] = pb[2], pa[2]
            body[a], body[b] = ";".join(pa), ";".join(pb)
    return "\n".join(lines + body + list(extra)) + "\n"


def _write(d: Path, name: str, **kw) -> Path:
    p = d / f"{name}.txt"
    p.write_text(_log_text(**kw))
    return p


def _opts(**kw) -> GsdOptions:
    base = dict(floor="F0", no_floorplan=True, georef=GEO, building="7")
    base.update(kw)
    return GsdOptions(**base)


# --------------------------------------------------------------------------- parser


def test_parse_clock_ahrs_and_skipped(tmp_path):
    p = _write(tmp_path, "w1", taps=((1.0, 2.0, 3.0, "0"), (5.5, 4.0, 3.0, "0")))
    lg = read_gsd(p)
    assert lg.header["model"] == "Phone-1" and lg.header["manufacturer"] == "acme"
    assert lg.n_skipped == {"SOUN": 40}
    # the fitted offset is the median read delay below OFFSET_S (uniform 0-4 ms: ~2 ms)
    assert lg.clock.offset_ms == pytest.approx(OFFSET_S * 1000 - 2.0, abs=0.6)
    assert lg.clock.mad_ms < 1.5 and lg.clock.p99_ms < 2.5
    t = lg.taps["t_ms"].to_numpy()
    assert np.abs(t - (np.array([1.0, 5.5]) + OFFSET_S) * 1000).max() <= 3
    np.testing.assert_allclose(lg.rotvec[1][0], [0.1, 0.2, 0.3])
    assert np.all(np.diff(lg.accel[0]) > 0)
    # WiFi: reading time from the sensor field, scan time from the app field; SSID with ';'
    assert list(lg.wifi["ssid"][:2]) == ["net", "a;b"]
    assert (lg.wifi["t_ms"] < lg.wifi["scan_t_ms"]).all()


def test_fit_clock_robust():
    app = np.arange(1000) * 0.01
    sen = app + 100.0
    sen[::50] += 0.5  # 2 % late reads
    fit = fit_clock(app, sen)
    assert fit.offset_ms == pytest.approx(100_000.0, abs=1e-6)
    assert fit.mad_ms == pytest.approx(0.0, abs=1e-6)


def test_few_backward_timestamps_sorted_with_warning(tmp_path):
    lg = read_gsd(_write(tmp_path, "w1", backwards=2))
    assert any("backwards 2 times" in w for w in lg.warnings)
    assert np.all(np.diff(lg.accel[0]) > 0)


def test_many_backward_timestamps_refused(tmp_path):
    p = _write(tmp_path, "w1", backwards=8)  # 8 of 400 rows: 2 %
    with pytest.raises(InputError, match=r"ACCE sensor timestamps go backwards 8 times") as ei:
        read_gsd(p)
    assert ei.value.line is not None and str(p) in str(ei.value)


@pytest.mark.parametrize("missing", ["ACCE", "GYRO"])
def test_no_acce_or_gyro(tmp_path, missing):
    p = _write(tmp_path, "w1", acce=missing != "ACCE", gyro=missing != "GYRO")
    with pytest.raises(InputError, match=f"no {missing} records"):
        read_gsd(p)


def test_malformed_lines_counted(tmp_path):
    p = _write(tmp_path, "w1", extra=("ACCE;9.0;x;1;2;3;3",))
    lg = read_gsd(p)
    assert lg.n_bad == 1 and "malformed" in lg.warnings[0]


# --------------------------------------------------------------------------- import


def test_import_no_floorplan_checkins_and_meta(tmp_path):
    taps = ((1.0, 0.0, 0.0, "0"), (3.0, 2.0, 0.0, "0"), (5.0, 2.0, 2.0, "0"), (7.0, 0.0, 2.0, "0"))
    p = _write(tmp_path, "walkA", taps=taps)
    bdir = tmp_path / "b"
    rep = import_gsd([p], bdir, _opts(checkins=parse_checkin_mode("every:2")))
    assert rep.imported == ["walkA"] and not rep.failed
    meta = read_building(bdir)
    assert meta.id == "7" and meta.floors == ("F0",)
    assert meta.georef_of("F0") == GEO and meta.north_of("F0") == pytest.approx(90.0)
    wd = bdir / "walks" / "walkA"
    wm = read_walk_toml(wd / "walk.toml")
    assert wm.truth_kind == "waypoints" and wm.source == "gsd"
    assert (wm.start_x_m, wm.start_y_m) == pytest.approx((0.0, 0.0), abs=1e-6)
    assert wm.extra["device"] == "Phone-1"
    acc = read_sensor(wd / "accel.parquet", "accel")
    # the walk starts at its first tap
    assert wm.extra["first_t_ms"] == acc["t_ms"].iloc[0] >= (1.0 + OFFSET_S) * 1000 - 3
    assert wm.extra["last_t_ms"] == acc["t_ms"].iloc[-1]
    truth = read_truth(wd / "truth.parquet")
    assert len(truth) == 4
    np.testing.assert_allclose(truth[["x_m", "y_m"]].to_numpy(), [t[1:3] for t in taps], atol=1e-6)
    ck = read_checkins(wd / "checkins.parquet")
    assert list(ck["t_ms"]) == [truth["t_ms"].iloc[2]]  # every:2 -> tap 2 only
    assert (ck["sigma_m"] == CheckinsConfig().gsd_sigma_m).all() and list(ck["source"]) == ["tap"]
    assert read_sensor(wd / "rotvec.parquet", "rotvec")["x"].iloc[0] == pytest.approx(0.1)
    assert len(read_wifi(wd / "wifi.parquet")) > 0


def test_no_georef_first_tap_is_origin(tmp_path):
    p = _write(tmp_path, "w1", taps=((1.0, 10.0, 20.0, "0"), (4.0, 13.0, 24.0, "0")))
    rep = import_gsd([p], tmp_path / "b", _opts(georef=None))
    assert rep.imported == ["w1"]
    truth = read_truth(tmp_path / "b" / "walks" / "w1" / "truth.parquet")
    np.testing.assert_allclose(truth[["x_m", "y_m"]].to_numpy(), [[0, 0], [3, 4]], atol=1e-3)
    g = read_building(tmp_path / "b").georef_of("F0")
    assert g is not None and g.rotation_deg == 0.0


def test_tap_coords_and_missing_counter(tmp_path):
    p = _write(tmp_path, "w1", zero_coords=True, taps=((1.0, 0, 0, "0"), (4.0, 0, 0, "0")))
    rep = import_gsd([p], tmp_path / "b", _opts())
    assert rep.failed and "without coordinates" in rep.failed[0][1] and ":" in rep.failed[0][1]
    csv = tmp_path / "taps.csv"
    csv.write_text("counter,x_m,y_m\n1,5.0,6.0\n2,7.0,6.0\n")
    rep = import_gsd([p], tmp_path / "b", _opts(tap_coords=csv, georef=None))
    assert rep.imported == ["w1"]
    truth = read_truth(tmp_path / "b" / "walks" / "w1" / "truth.parquet")
    np.testing.assert_allclose(truth[["x_m", "y_m"]].to_numpy(), [[5, 6], [7, 6]])
    csv.write_text("counter,x_m,y_m\n1,5.0,6.0\n")
    rep = import_gsd([p], tmp_path / "c", _opts(tap_coords=csv, georef=None))
    assert rep.failed and "no row for counter 2" in rep.failed[0][1]
    assert str(csv) in rep.failed[0][1]


def test_tap_outside_floor(tmp_path):
    fp = tmp_path / "plan.geojson"
    write_floorplan(fp, box(-1, -1, 5, 5), [])
    p = _write(tmp_path, "w1", taps=((1.0, 1.0, 1.0, "0"), (4.0, 9.0, 1.0, "0")))
    ok = _write(tmp_path, "w2", taps=((1.0, 1.0, 1.0, "0"), (4.0, 3.0, 1.0, "0")))
    rep = import_gsd([p, ok], tmp_path / "b", _opts(no_floorplan=False, floorplan=fp))
    assert rep.imported == ["w2"]  # the other walk is unaffected
    assert len(rep.failed) == 1 and "outside floor F0" in rep.failed[0][1]
    assert f"{p}:" in rep.failed[0][1]  # names file and line


def test_tap_before_walk_start(tmp_path):
    p = _write(tmp_path, "w1", taps=((0.01, 1.0, 1.0, "0"), (4.0, 3.0, 1.0, "0")))
    rep = import_gsd([p], tmp_path / "b", _opts())
    assert rep.failed and "before the walk starts" in rep.failed[0][1]


def test_other_building_refused(tmp_path):
    p = _write(tmp_path, "w1", building="3")
    rep = import_gsd([p], tmp_path / "b", _opts(building="7"))
    assert rep.failed and "POSI building '3'" in rep.failed[0][1]
    rep = import_gsd([p], tmp_path / "b", _opts(building="museum", posi_building="3"))
    assert rep.imported == ["w1"] and read_building(tmp_path / "b").id == "museum"
    # an existing directory names its building
    p2 = _write(tmp_path, "w2", building="4")
    rep = import_gsd([p2], tmp_path / "b", _opts(building=None, posi_building="3"))
    assert rep.failed and "POSI building '4'" in rep.failed[0][1]
    with pytest.raises(InputError, match="holds building 'museum'"):
        import_gsd([p2], tmp_path / "b", _opts(building="4"))


def _two_floor_taps():
    return (
        (1.0, 0.0, 0.0, "0"),
        (3.0, 2.0, 0.0, "0"),
        (12.0, 2.0, 2.0, "-1"),
        (15.0, 0.0, 2.0, "-1"),
    )


def test_floor_change_split_at_pressure_step(tmp_path):
    # 0.4 hPa up (one storey down) between app 8 and 10 s
    p = _write(
        tmp_path,
        "w1",
        dur_s=20.0,
        taps=_two_floor_taps(),
        pressure=lambda t: 1000.0 + 0.4 * np.clip((t - 8.0) / 2.0, 0.0, 1.0),
    )
    opts = _opts(floor=None, floor_map=parse_floor_map("0=F0,-1=Fm1"))
    rep = import_gsd([p], tmp_path / "b", opts)
    assert rep.imported == ["w1_1_F0", "w1_2_Fm1"], rep.failed
    meta = read_building(tmp_path / "b")
    assert dict(meta.walks) == {"w1_1_F0": "F0", "w1_2_Fm1": "Fm1"}
    a = read_walk_toml(tmp_path / "b" / "walks" / "w1_1_F0" / "walk.toml").extra
    b = read_walk_toml(tmp_path / "b" / "walks" / "w1_2_Fm1" / "walk.toml").extra
    cut_s = a["last_t_ms"] / 1000 - OFFSET_S
    assert 8.5 <= cut_s <= 9.5  # the middle of the step
    assert b["first_t_ms"] / 1000 - OFFSET_S == pytest.approx(12.0, abs=0.03)  # its first tap
    assert len(read_truth(tmp_path / "b" / "walks" / "w1_2_Fm1" / "truth.parquet")) == 2


def test_floor_change_without_pressure_step_refused(tmp_path):
    p = _write(tmp_path, "w1", dur_s=20.0, taps=_two_floor_taps())
    opts = _opts(floor=None, floor_map=parse_floor_map("0=F0,-1=Fm1"))
    rep = import_gsd([p], tmp_path / "b", opts)
    assert not rep.imported
    msg = rep.failed[0][1]
    assert "refusing to mix floors" in msg and "3.0 s" in msg and "12.0 s" in msg
    # and with --floor only, a floor change is refused naming the times
    rep = import_gsd([p], tmp_path / "c", _opts())
    assert "give --floor-map" in rep.failed[0][1] and "12.0 s" in rep.failed[0][1]


def test_pressure_cut_unit():
    t = np.arange(0, 20_000, 200, dtype=np.int64)
    p = 1000.0 + 0.5 * (t > 12_000)
    cut, dp = pressure_cut((t, p), 2_000, 18_000, 0.2)
    assert dp == pytest.approx(0.5) and abs(cut - 12_000) <= 500
    assert pressure_cut((t, p * 0 + 1000.0), 2_000, 18_000, 0.2)[0] is None
    assert pressure_cut(None, 2_000, 18_000, 0.2)[0] is None


def test_parse_floor_map():
    assert parse_floor_map("0=F0, -2=Fm2") == (("0", "F0"), ("-2", "Fm2"))
    for bad in ("0", "0=F0,0=F1", "0=a/b"):
        with pytest.raises(ValueError):
            parse_floor_map(bad)


def test_cli_exit_2_and_other_logs_imported(tmp_path):
    good = _write(tmp_path, "good")
    bad = _write(tmp_path, "bad", acce=False)
    bdir = tmp_path / "b"
    args = ["import-gsd", str(good), str(bad), str(bdir), "--floor", "F0", "--no-floorplan"]
    r = runner.invoke(app, args + ["--georef", "49,11,0", "--building", "7", "--scheduler", "sync"])
    assert r.exit_code == 2, r.output
    assert "FAILED" in r.output and "no ACCE records" in r.output and str(bad) in r.output
    assert (bdir / "walks" / "good" / "walk.toml").exists()
    assert not (bdir / "walks" / "bad").exists()
    r = runner.invoke(app, ["import-gsd", str(good), str(bdir)])
    assert r.exit_code == 2 and "--floor" in r.output


# --------------------------------------------------------------------------- simulator round trip


@pytest.fixture(scope="module")
def sim_gsd(tmp_path_factory):
    d = tmp_path_factory.mktemp("simgsd")
    simulate_building(
        d, seed=3, floors=1, walks_per_floor=1, duration_s=30.0, layout="small", gsd=True
    )
    return d


def test_simulate_gsd_round_trip(sim_gsd, tmp_path):
    direct = sim_gsd / "walks" / "F1_w01"
    bdir = tmp_path / "b"
    shutil.copytree(sim_gsd, bdir)
    shutil.rmtree(bdir / "walks" / "F1_w01")
    meta = read_building(bdir)
    assert meta.georef_of("F1").true_north_deg == pytest.approx(meta.north_of("F1"), abs=1e-5)
    rep = import_gsd(
        [sim_gsd / "gsd" / "F1_w01.txt"], bdir, GsdOptions(floor="F1"), scheduler="sync"
    )
    assert rep.imported == ["F1_w01"], rep.failed
    got = bdir / "walks" / "F1_w01"
    for s in ("accel", "gyro", "mag"):
        a, b = read_sensor(direct / f"{s}.parquet", s), read_sensor(got / f"{s}.parquet", s)
        assert (a["t_ms"].to_numpy() == b["t_ms"].to_numpy()).all()
        np.testing.assert_allclose(b[["x", "y", "z"]], a[["x", "y", "z"]], rtol=0, atol=5.1e-6)
    wa, wb = read_wifi(direct / "wifi.parquet"), read_wifi(got / "wifi.parquet")
    pd.testing.assert_frame_equal(wa.reset_index(drop=True), wb.reset_index(drop=True))
    truth = read_truth(direct / "truth.parquet")
    taps = read_truth(got / "truth.parquet")
    ref = truth.set_index("t_ms").loc[taps["t_ms"]]
    np.testing.assert_allclose(taps[["x_m", "y_m"]], ref[["x_m", "y_m"]], atol=1e-4)
    assert len(taps) == 4  # 0, 10, 20 s and the last sample
    wm = read_walk_toml(got / "walk.toml")
    assert wm.extra["device"] == "pfsurvey-sim" and wm.extra["clock_mad_ms"] == 0.0
    assert len(read_checkins(got / "checkins.parquet")) == 3  # default --checkins all


def test_ahrs_quaternion_is_the_rotation_vector(tmp_path):
    """AHRS q2-q4 are rotvec x, y, z; YawZ is minus the azimuth (as on the IPIN logs)."""
    from pfsurvey.steps.compass import rotvec_azimuth

    yaw = -30.0  # deg: the phone turned 30 deg clockwise from north, flat
    q4 = np.sin(np.radians(yaw) / 2)
    p = _write(tmp_path, "w1")
    text = p.read_text().replace(
        ";1.0;2.0;-30.0;0.1;0.2;0.3;3", f";0.0;0.0;{yaw};0.0;0.0;{q4:.8f};3"
    )
    p.write_text(text)
    lg = read_gsd(p)
    az = np.degrees(rotvec_azimuth(lg.rotvec[1]))
    np.testing.assert_allclose(az, -yaw, atol=1e-5)


def test_cli_simulate_format(tmp_path):
    r = runner.invoke(app, ["simulate", str(tmp_path / "x"), "--seed", "1", "--format", "csv"])
    assert r.exit_code == 2 and "--format" in r.output
    args = ["simulate", str(tmp_path / "s"), "--seed", "2", "--floors", "1"]
    args += ["--walks-per-floor", "1", "--duration-s", "20", "--layout", "small", "--format", "gsd"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    head = (tmp_path / "s" / "gsd" / "F1_w01.txt").read_text()[:2000]
    assert "% Model:" in head and "\nACCE;0.000;" in head
    assert "POSI;0.000;1;" in head


def test_existing_floor_used_as_it_is(tmp_path):
    bdir = tmp_path / "b"
    p1 = _write(tmp_path, "w1", taps=((1.0, 1.0, 1.0, "0"), (4.0, 3.0, 1.0, "0")))
    assert import_gsd([p1], bdir, _opts()).imported == ["w1"]
    fp = (bdir / "floors" / "F0" / "floorplan.geojson").read_bytes()
    # a second log joins the floor; its plan and georeference stay as they were
    p2 = _write(tmp_path, "w2", taps=((1.0, 2.0, 2.0, "0"), (4.0, 3.0, 2.0, "0")))
    rep = import_gsd([p2], bdir, _opts(building=None, georef=None))
    assert rep.imported == ["w2"]
    meta = read_building(bdir)
    assert [w for w, _ in meta.walks] == ["w1", "w2"] and meta.georef_of("F0") == GEO
    assert (bdir / "floors" / "F0" / "floorplan.geojson").read_bytes() == fp
    with pytest.raises(InputError, match="already has the georeference"):
        import_gsd([p2], bdir, _opts(building=None, georef=Georef(49.0, 11.0, 5.0)))


def test_simulated_checkins_travel_through_the_log(tmp_path):
    """simulate --format gsd --checkins-every S: the log's POSI taps after the start are the
    simulated check-ins, tap errors included, so import-gsd gives them back."""
    src = tmp_path / "sim"
    simulate_building(
        src,
        seed=4,
        floors=1,
        walks_per_floor=1,
        duration_s=40.0,
        layout="small",
        gsd=True,
        checkins_every_s=10.0,
    )
    want = read_checkins(src / "walks" / "F1_w01" / "checkins.parquet")
    bdir = tmp_path / "b"
    shutil.copytree(src, bdir)
    shutil.rmtree(bdir / "walks" / "F1_w01")
    rep = import_gsd([src / "gsd" / "F1_w01.txt"], bdir, GsdOptions(floor="F1"), scheduler="sync")
    assert rep.imported == ["F1_w01"], rep.failed
    got = read_checkins(bdir / "walks" / "F1_w01" / "checkins.parquet")
    assert len(got) == len(want) > 0
    np.testing.assert_array_equal(got["t_ms"], want["t_ms"])
    np.testing.assert_allclose(got[["x_m", "y_m"]], want[["x_m", "y_m"]], atol=1e-4)


def test_consecutive_logs_of_one_phone_chain(sim_gsd, tmp_path):
    """Two logs of one phone on one floor, the second starting 3 s after the first ends:
    the first walk gets an end check-in at the second's start (default --chain)."""
    text = (sim_gsd / "gsd" / "F1_w01.txt").read_text()
    lines = text.splitlines()
    body = [ln for ln in lines if not ln.startswith("%")]
    head = [ln for ln in lines if ln.startswith("%")]
    last_s = max(float(ln.split(";")[2]) for ln in body if ln.startswith("ACCE"))

    def shifted(ln: str, dt: float) -> str:
        f = ln.split(";")
        if f[0] == "POSI":
            f[1] = f"{float(f[1]) + dt:.3f}"
        else:
            f[1] = f"{float(f[1]) + dt:.3f}"
            f[2] = f"{float(f[2]) + dt:.3f}"
        return ";".join(f)

    dt = last_s + 3.0 - min(float(ln.split(";")[2]) for ln in body if ln.startswith("ACCE"))
    (tmp_path / "a.txt").write_text(text)
    (tmp_path / "b.txt").write_text("\n".join(head + [shifted(ln, dt) for ln in body]) + "\n")
    bdir = tmp_path / "b"
    shutil.copytree(sim_gsd, bdir)
    rep = import_gsd(
        [tmp_path / "a.txt", tmp_path / "b.txt"], bdir, GsdOptions(floor="F1"), scheduler="sync"
    )
    assert sorted(rep.imported) == ["a", "b"], rep.failed
    assert [c.walk for c in rep.chains] == ["a"]
    ci = read_checkins(bdir / "walks" / "a" / "checkins.parquet")
    assert (ci["source"] == "chain").sum() == 1
    rep2 = import_gsd(
        [tmp_path / "a.txt"],
        tmp_path / "c",
        GsdOptions(floor="F1", no_floorplan=True, chain=False),
        scheduler="sync",
    )
    assert rep2.chains == []
