"""Pipeline core: cache keys, reruns, atomicity, isolation, skipping, publishing."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pfsurvey.config import load_config
from pfsurvey.io.building import walk_dir
from pfsurvey.pipeline import registry
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.publish import published_path
from pfsurvey.pipeline.registry import stage
from pfsurvey.pipeline.store import MANIFEST, ArtefactStore

CALLS: list[tuple[str, str | None]] = []


@pytest.fixture
def toy_stages(monkeypatch):
    """Replace the registry by ingest + three toy stages (walk, walk, floor scope)."""
    import pfsurvey.tasks.ingest as ing

    monkeypatch.setattr(registry, "STAGES", {})
    monkeypatch.setattr(registry, "STAGE_MODULES", ())
    stage("ingest", version=1, scope="walk", inputs=(), config="ingest")(ing.ingest)

    @stage(
        "pf1",
        version=1,
        scope="walk",
        inputs=("ingest",),
        config="steps",
        publish=registry.TRAJECTORIES,
    )
    def toy_track(ctx, cfg):
        CALLS.append(("pf1", ctx.walk))
        acc = ctx.read("ingest", "accel")
        t = acc["t_ms"].to_numpy()[::50]
        return {
            "pf1": pd.DataFrame(
                {
                    "t_ms": t,
                    "x_m": np.linspace(1, 2, t.size) * cfg.step_length_m,
                    "y_m": 2.5,
                    "heading_rad": 0.0,
                }
            )
        }

    @stage(
        "wifi_toy", version=1, scope="walk", inputs=("pf1",), config="straight", requires=("wifi",)
    )
    def toy_wifi(ctx, cfg):
        CALLS.append(("wifi_toy", ctx.walk))
        return {"wifi_toy": pd.DataFrame({"n": [len(ctx.read("pf1"))]})}

    @stage("floor_toy", version=1, scope="floor", inputs=("pf1",), config="gpmap")
    def toy_floor(ctx, cfg):
        CALLS.append(("floor_toy", ctx.floor))
        return {"floor_toy": pd.DataFrame({"walk": [r.walk for r in ctx.refs("pf1")]})}

    CALLS.clear()
    yield


def statuses(res):
    return {(r["stage"], r.get("walk") or r.get("floor")): r["status"] for r in res.records}


def test_rerun_is_cached_and_config_change_reruns_downstream_only(
    tiny_building, tmp_path, toy_stages
):
    art = tmp_path / "art"
    r1 = run_pipeline([tiny_building], art, scheduler="sync")
    assert r1.ok and set(statuses(r1).values()) == {"ok"}
    assert len(CALLS) == 5  # 2 x pf1, 2 x wifi_toy, 1 x floor_toy
    CALLS.clear()
    r2 = run_pipeline([tiny_building], art, scheduler="sync")
    assert set(statuses(r2).values()) == {"cached"} and CALLS == []
    # a change in the straight section touches wifi_toy only
    cfg = load_config(sets=["straight.min_run_steps=12"])
    r3 = run_pipeline([tiny_building], art, cfg, scheduler="sync")
    s3 = statuses(r3)
    assert s3[("wifi_toy", "w1")] == "ok" and s3[("pf1", "w1")] == "cached"
    assert s3[("floor_toy", "F1")] == "cached"
    # a change in pf1's section (steps) reruns pf1 and everything below it, not ingest
    CALLS.clear()
    cfg = load_config(sets=["steps.step_length_m=0.7"])
    s4 = statuses(run_pipeline([tiny_building], art, cfg, scheduler="sync"))
    assert s4[("ingest", "w1")] == "cached"
    assert s4[("pf1", "w1")] == s4[("wifi_toy", "w2")] == s4[("floor_toy", "F1")] == "ok"
    doc = json.loads((art / "run.json").read_text())
    assert {"stage", "building", "floor", "walk", "status", "elapsed_s", "cpu_s", "error"} <= set(
        doc["tasks"][0]
    )


def test_raw_input_change_reruns_that_walk_only(tiny_building, tmp_path, toy_stages):
    art = tmp_path / "art"
    run_pipeline([tiny_building], art, scheduler="sync")
    from bldfixtures import make_walk

    make_walk(tiny_building, "w2", "F1", seed=99)
    s = statuses(run_pipeline([tiny_building], art, scheduler="sync"))
    assert s[("ingest", "w1")] == "cached" and s[("ingest", "w2")] == "ok"
    assert s[("floor_toy", "F1")] == "ok"


def test_crash_before_manifest_leaves_nothing_visible(
    tiny_building, tmp_path, toy_stages, monkeypatch
):
    art = tmp_path / "art"

    def boom(directory, manifest):
        raise OSError("disk full (simulated) before manifest")

    monkeypatch.setattr(ArtefactStore, "_write_manifest", staticmethod(boom))
    res = run_pipeline([tiny_building], art, scheduler="sync")
    assert all(r["status"] == "failed" for r in res.records)
    store = ArtefactStore(art)
    for r in res.records:
        assert store.lookup(r["stage"], r["key"]) is None
        assert not store.dir_for(r["stage"], r["key"]).exists()
    assert not list((art / "cache").glob("*/*/.tmp-*"))  # temp dirs removed
    monkeypatch.undo()


def test_partial_artefact_without_manifest_is_ignored(tiny_building, tmp_path, toy_stages):
    art = tmp_path / "art"
    res = run_pipeline([tiny_building], art, scheduler="sync")
    rec = next(r for r in res.records if r["stage"] == "pf1")
    store = ArtefactStore(art)
    (store.dir_for("pf1", rec["key"]) / MANIFEST).unlink()
    res2 = run_pipeline([tiny_building], art, scheduler="sync")
    again = next(r for r in res2.records if r["id"] == rec["id"])
    assert again["status"] == "ok"  # recomputed, not read half-written


def test_broken_walk_fails_alone(tiny_building, tmp_path, toy_stages):
    (walk_dir(tiny_building, "w1") / "accel.parquet").write_bytes(b"not parquet at all")
    art = tmp_path / "art"
    res = run_pipeline([tiny_building], art, scheduler="threads", workers=2)
    s = statuses(res)
    assert s[("ingest", "w1")] == "failed" and s[("pf1", "w1")] == "failed"
    assert s[("ingest", "w2")] == "ok" and s[("pf1", "w2")] == "ok"
    assert s[("floor_toy", "F1")] == "ok"  # the floor goes on with the good walk
    err = next(r for r in res.records if r["stage"] == "ingest" and r["walk"] == "w1")["error"]
    assert "accel.parquet" in err and "Parquet" in err
    doc = json.loads((art / "run.json").read_text())
    assert any(t["status"] == "failed" and "traceback" in t for t in doc["tasks"])
    floor_out = pd.read_parquet(
        ArtefactStore(art).dir_for(
            "floor_toy", next(r for r in res.records if r["stage"] == "floor_toy")["key"]
        )
        / "floor_toy.parquet"
    )
    assert list(floor_out["walk"]) == ["w2"]


def test_walk_without_wifi_skips_only_wifi_stages(tmp_path, toy_stages):
    from bldfixtures import make_building

    bdir = tmp_path / "b"
    make_building(bdir, walks=("w1",), wifi=False, mag=False)
    res = run_pipeline([bdir], tmp_path / "art", scheduler="sync")
    s = statuses(res)
    assert s[("pf1", "w1")] == "ok" and s[("wifi_toy", "w1")] == "skipped"
    ing = next(r for r in res.records if r["stage"] == "ingest")
    assert any("no WiFi" in w for w in ing["warnings"]) and any(
        "magnetometer" in w for w in ing["warnings"]
    )
    assert res.ok
    s2 = statuses(run_pipeline([bdir], tmp_path / "art", scheduler="sync"))
    assert s2[("wifi_toy", "w1")] == "skipped"


def test_trajectory_is_published(tiny_building, tmp_path, toy_stages):
    art = tmp_path / "art"
    run_pipeline([tiny_building], art, scheduler="sync")
    p = published_path(art, "trajectories", "tiny", "F1", "w1")
    df = pd.read_parquet(p)
    assert list(df.columns) == ["t_ms", "x_m", "y_m", "heading_rad"]
    assert df["t_ms"].dtype == np.int64


def test_processes_scheduler_matches_sync(tiny_building, tmp_path, toy_stages):
    a = run_pipeline([tiny_building], tmp_path / "a", scheduler="sync")
    b = run_pipeline([tiny_building], tmp_path / "b", scheduler="threads", workers=2)
    assert {r["id"]: r["key"] for r in a.records} == {r["id"]: r["key"] for r in b.records}


def test_bad_building_toml_is_reported(tmp_path, toy_stages, tiny_building):
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "building.toml").write_text('id = "../evil"\nfloors = ["F1"]\n')
    res = run_pipeline([bad, tiny_building], tmp_path / "art", scheduler="sync")
    fails = [r for r in res.records if r["status"] == "failed"]
    assert len(fails) == 1 and "building.toml" in fails[0]["error"] and ".." in fails[0]["error"]
    assert any(r["status"] == "ok" for r in res.records)
