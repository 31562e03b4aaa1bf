"""The map stages inside the pipeline: survey_points -> gpmap / gpmap_ref -> rss90 -> fingerprints.

A toy ``pf1`` (the truth trajectory, shifted by 0.3 m) stands in for the particle filter.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from shapely.geometry import LineString, box

from pfsurvey.config import load_config
from pfsurvey.errors import InputError
from pfsurvey.floorplan.geojson import write_floorplan
from pfsurvey.io.building import (
    BuildingMeta,
    WalkMeta,
    floor_dir,
    read_table,
    walk_dir,
    write_building_toml,
    write_sensor,
    write_table,
    write_truth,
    write_walk_toml,
    write_wifi,
)
from pfsurvey.maps.floorclass import maps_from_database
from pfsurvey.maps.synthetic import grid_survey, serpentine_path, synthetic_aps, synthetic_walk
from pfsurvey.pipeline import registry
from pfsurvey.pipeline.fingerprint_db import publish_fingerprints, read_database
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.locate import locate_walk
from pfsurvey.pipeline.registry import stage
from pfsurvey.pipeline.store import ArtefactStore

BOUNDS = (0.0, 0.0, 30.0, 16.0)


@pytest.fixture
def map_stages(monkeypatch):
    import pfsurvey.tasks.ingest as ing

    real = dict(registry.load_all_stages())
    monkeypatch.setattr(registry, "STAGES", {})
    monkeypatch.setattr(registry, "STAGE_MODULES", ())
    stage("ingest", version=1, scope="walk", inputs=(), config="ingest")(ing.ingest)

    @stage(
        "pf1",
        version=1,
        scope="walk",
        inputs=("ingest",),
        config="pf1",
        publish=registry.TRAJECTORIES,
    )
    def toy_pf1(ctx, cfg):
        tr = ctx.read("ingest", "truth")
        return {
            "pf1": pd.DataFrame(
                {
                    "step": np.arange(len(tr)),
                    "t_ms": tr["t_ms"],
                    "x_m": tr["x_m"] + 0.3,
                    "y_m": tr["y_m"],
                    "heading_rad": 0.0,
                }
            )
        }

    for name in ("survey_points", "gpmap", "gpmap_ref", "rss90", "positioning", "fingerprints"):
        registry.STAGES[name] = real[name]
    yield


def _building(bdir, with_reference=True, wifi_walks=("w1", "w2")):
    rng = np.random.default_rng(7)
    aps = synthetic_aps(rng, 20, BOUNDS)
    walkable = box(*BOUNDS)
    write_floorplan(
        floor_dir(bdir, "F1") / "floorplan.geojson",
        walkable,
        [LineString(walkable.exterior.coords)],
        rooms=[("hall", walkable)],
    )
    walks = ("w1", "w2", "w3")
    for i, w in enumerate(walks):
        wp = serpentine_path((1.0, 1.0 + i, 29.0, 15.0), 4.0)
        traj, wifi = synthetic_walk(rng, aps, wp, t0_ms=1_000_000 * (i + 1), rate_hz=50.0)
        d = walk_dir(bdir, w)
        t = traj["t_ms"].to_numpy()
        n = t.size
        write_sensor(
            d / "accel.parquet", "accel", t, np.c_[np.zeros(n), np.zeros(n), np.full(n, 9.8)]
        )
        write_sensor(d / "gyro.parquet", "gyro", t, np.zeros((n, 3)))
        if w in wifi_walks:
            write_wifi(d / "wifi.parquet", wifi)
        write_truth(d / "truth.parquet", traj)
        write_walk_toml(
            d / "walk.toml",
            WalkMeta(id=w, floor="F1", start_x_m=wp[0, 0], start_y_m=wp[0, 1], source="test"),
        )
    if with_reference:
        gx, gy = np.meshgrid(np.arange(1.0, 30.0, 2.0), np.arange(1.0, 16.0, 2.0))
        write_table(
            floor_dir(bdir, "F1") / "reference.parquet",
            grid_survey(rng, aps, np.c_[gx.ravel(), gy.ravel()], scans=3),
        )
    write_building_toml(
        bdir, BuildingMeta(id="syn", floors=("F1",), walks=tuple((w, "F1") for w in walks))
    )


def _table(art, stg, table, floor="F1", walk=None):
    store = ArtefactStore(art)
    import json

    runs = json.loads((art / "run.json").read_text())["tasks"]
    rec = next(
        r for r in runs if r["stage"] == stg and r.get("floor") == floor and r.get("walk") == walk
    )
    assert rec["status"] in ("ok", "cached"), rec
    key = rec.get("key")
    path = store.dir_for(stg, key) / f"{table}.parquet"
    return read_table(path)


def test_map_stages_end_to_end(tmp_path, map_stages):
    bdir = tmp_path / "b"
    _building(bdir)
    art = tmp_path / "art"
    res = run_pipeline(
        [bdir], art, config=load_config(sets=["gpmap.fit_points=300"]), scheduler="sync"
    )
    st = {(r["stage"], r.get("walk")): r["status"] for r in res.records}
    assert not res.failed, res.failed
    assert st[("survey_points", "w3")] == "skipped"  # no WiFi
    assert st[("survey_points", "w1")] == "ok" and st[("gpmap", None)] == "ok"

    sp = read_table(art / "survey_points" / "syn" / "F1" / "w1.parquet")
    assert list(sp.columns) == ["t_ms", "bssid", "rssi_dbm", "x_m", "y_m"]
    gm = read_table(art / "maps" / "syn" / "F1.parquet")
    assert list(gm.columns) == ["x_m", "y_m", "bssid", "mean_dbm", "var_db2"]
    assert np.allclose(gm["x_m"] / 1.0, np.rint(gm["x_m"]))  # 1 m lattice

    summ = _table(art, "rss90", "rss90_summary")
    assert summ["n"].iloc[0] > 1000
    assert 0.0 < summ["median_db"].iloc[0] < 15.0
    assert summ["p90_db"].iloc[0] >= summ["median_db"].iloc[0]
    assert 0.0 < summ["median_latent_db"].iloc[0] < summ["median_db"].iloc[0]

    pos = _table(art, "positioning", "positioning")
    got = {(r.map, r.test): r for r in pos.itertuples()}
    assert set(got) == {
        ("pfs", "walks_in_map"),
        ("pfs", "manual"),
        ("ref", "walks_in_map"),
        ("ref", "manual"),
    }  # w3 has no WiFi: no held-out walk
    assert got[("pfs", "walks_in_map")].error_p50_m < 3.0
    assert got[("ref", "manual")].error_p50_m < got[("pfs", "manual")].error_p90_m
    pts = _table(art, "positioning", "positioning_points")
    assert (pts["dist_to_path_m"] >= 0).all() and set(pts["test"]) == {"w1", "w2", "manual"}

    tables = {
        k: _table(art, "fingerprints", k, floor=None)
        for k in ("maps", "survey_points", "provenance")
    }
    prov = tables["provenance"]
    assert prov["walks"].iloc[0] == "w1,w2" and prov["n_aps"].iloc[0] == gm["bssid"].nunique()
    loc = locate_walk(art, bdir, "w2")
    assert list(loc.columns) == ["t_ms", "x_m", "y_m", "scan_t_ms", "n_heard", "error_m"]
    assert np.nanmedian(loc["error_m"]) < 3.0
    with pytest.raises(InputError, match="wifi.parquet"):
        locate_walk(art, bdir, "w3")
    publish_fingerprints(art, "syn", tables)
    db = read_database(art)
    assert len(db["maps"]) == len(gm)
    assert set(db["survey_points"]["walk"]) == {"w1", "w2"}
    assert db["provenance"]["config_hash"].iloc[0] == prov["config_hash"].iloc[0]
    fmaps = maps_from_database(db["maps"], "syn")
    assert list(fmaps) == ["F1"] and len(fmaps["F1"]) == len(gm)
    _check_units_and_frame(art)


def _schema(path):
    import json

    import pyarrow.parquet as pq

    md = pq.read_schema(path).metadata
    return json.loads(md[b"pfsurvey_units"]), json.loads(md[b"pfsurvey_frame"])


def _check_units_and_frame(art):
    """Cache and published tables alike say their units and frame (issue 14)."""
    import json

    runs = {
        (r["stage"], r.get("walk")): r for r in json.loads((art / "run.json").read_text())["tasks"]
    }
    store = ArtefactStore(art)
    cache_sp = (
        store.dir_for("survey_points", runs[("survey_points", "w1")]["key"])
        / "survey_points.parquet"
    )
    cache_map = store.dir_for("gpmap", runs[("gpmap", None)]["key"]) / "gpmap.parquet"
    heat = store.dir_for("rss90", runs[("rss90", None)]["key"]) / "rss90_heat.parquet"
    assert _schema(heat)[1]["grid_m"] == 1.0
    fp_maps = art / "fingerprints" / "maps" / "building=syn" / "floor=F1" / "part-0.parquet"
    for path, want in (
        (cache_sp, {"t_ms": "ms", "x_m": "m", "rssi_dbm": "dBm"}),
        (
            art / "trajectories" / "syn" / "F1" / "w1.parquet",
            {"t_ms": "ms", "x_m": "m", "y_m": "m", "heading_rad": "rad"},
        ),
        (cache_map, {"x_m": "m", "mean_dbm": "dBm", "var_db2": "dB^2"}),
        (art / "maps" / "syn" / "F1.parquet", {"mean_dbm": "dBm", "var_db2": "dB^2"}),
        (fp_maps, {"mean_dbm": "dBm"}),
    ):
        units, frame = _schema(path)
        assert {k: units.get(k) for k in want} == want, path
        assert frame["heading"] == "0 = +x axis, counter-clockwise, radians", path
        assert "origin" in frame, path
        gridded = "mean_dbm" in want
        assert frame.get("grid_m") == (1.0 if gridded else None), path


def test_reference_from_truth_and_missing_reference_skips(tmp_path, map_stages):
    bdir = tmp_path / "b"
    _building(bdir, with_reference=False)
    art = tmp_path / "art"
    cfg = load_config(sets=["gpmap.fit_points=300", 'gpmap.reference="manual"'])
    res = run_pipeline([bdir], art, config=cfg, scheduler="sync", stages=["gpmap_ref", "rss90"])
    st = {r["stage"]: r["status"] for r in res.records if r.get("walk") is None}
    assert st["gpmap_ref"] == "skipped" and st["rss90"] == "skipped"
    cfg = load_config(sets=["gpmap.fit_points=300"])  # auto: no manual survey -> truth
    res = run_pipeline([bdir], art, config=cfg, scheduler="sync", stages=["gpmap_ref"])
    assert not res.failed, res.failed
    ref = _table(art, "gpmap_ref", "ref_readings")
    assert set(ref["walk"]) == {"w1", "w2"}
    truth = read_table(walk_dir(bdir, "w1") / "truth.parquet")
    r1 = ref[ref["walk"] == "w1"].iloc[0]
    assert r1["x_m"] == pytest.approx(np.interp(r1["t_ms"], truth["t_ms"], truth["x_m"]))


def test_walk_judged_lost_is_left_out_of_the_map_and_named(tmp_path, map_stages):
    """issue 12: gpmap leaves out walks whose quality verdict gpmap.exclude_quality lists."""

    @stage("quality", version=1, scope="walk", inputs=("pf1",), config="quality")
    def toy_quality(ctx, cfg):
        v = "lost" if ctx.walk == "w2" else "ok"
        ctx.note("quality", v)
        return {"quality": pd.DataFrame([{"verdict": v, "reasons": ""}])}

    bdir = tmp_path / "b"
    _building(bdir)
    art = tmp_path / "art"
    res = run_pipeline(
        [bdir],
        art,
        config=load_config(sets=["gpmap.fit_points=300"]),
        scheduler="sync",
        stages=["gpmap"],
    )
    assert not res.failed, res.failed
    rec = next(r for r in res.records if r["stage"] == "gpmap")
    m = ArtefactStore(art).lookup("gpmap", rec["key"])
    assert m.notes["excluded_walks"] == ["w2"] and m.notes["walks"] == ["w1"]
    assert any("w2" in w and "lost" in w for w in m.notes["warnings"])
    # with nothing excluded both walks are in the map (a different cache key)
    res = run_pipeline(
        [bdir],
        art,
        config=load_config(sets=["gpmap.fit_points=300", 'gpmap.exclude_quality=""']),
        scheduler="sync",
        stages=["gpmap"],
    )
    rec = next(r for r in res.records if r["stage"] == "gpmap")
    m = ArtefactStore(art).lookup("gpmap", rec["key"])
    assert m.notes["excluded_walks"] == [] and m.notes["walks"] == ["w1", "w2"]
