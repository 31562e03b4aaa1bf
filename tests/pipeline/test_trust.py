"""Results a user can trust (issue 13): no partial result cached as complete, damaged
artefacts caught and recomputed, bad values refused up front."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pfsurvey.pipeline import registry
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.publish import published_path
from pfsurvey.pipeline.registry import stage
from pfsurvey.pipeline.store import MANIFEST, ArtefactStore

FAIL: set[str] = set()  # walks whose toy pf1 fails (a transient failure: disk full, ...)


@pytest.fixture
def toy(monkeypatch):
    """ingest -> pf1 (walk) -> floor_toy (floor) -> bld_toy (building)."""
    import pfsurvey.tasks.ingest as ing

    monkeypatch.setattr(registry, "STAGES", {})
    monkeypatch.setattr(registry, "STAGE_MODULES", ())
    stage("ingest", version=1, scope="walk", inputs=(), config="ingest")(ing.ingest)

    @stage("pf1", version=1, scope="walk", inputs=("ingest",), config="steps")
    def toy_track(ctx, cfg):
        if ctx.walk in FAIL:
            raise OSError(28, "No space left on device (simulated)")
        t = ctx.read("ingest", "accel")["t_ms"].to_numpy()[::50]
        return {"pf1": pd.DataFrame({"t_ms": t, "x_m": np.linspace(1, 2, t.size), "y_m": 2.5,
                                     "heading_rad": 0.0})}

    @stage("floor_toy", version=1, scope="floor", inputs=("pf1",), config="gpmap")
    def toy_floor(ctx, cfg):
        return {"floor_toy": pd.DataFrame({"walk": [r.walk for r in ctx.refs("pf1")]})}

    @stage("bld_toy", version=1, scope="building", inputs=("floor_toy",), config="fingerprints")
    def toy_bld(ctx, cfg):
        return {"bld_toy": pd.concat([ctx.read("floor_toy", walk=None)])}

    FAIL.clear()
    yield
    FAIL.clear()


def _rec(res, stage_name):
    return next(r for r in res.records if r["stage"] == stage_name)


def _floor_walks(art, rec, name="floor_toy"):
    d = ArtefactStore(art).dir_for(name, rec["key"])
    return sorted(pd.read_parquet(d / f"{name}.parquet")["walk"])


# ---------------------------------------------------------------- 1. cache correctness


def test_floor_task_with_failed_upstream_is_not_cached_as_complete(tiny_building, tmp_path, toy):
    art = tmp_path / "art"
    FAIL.add("w2")
    r1 = run_pipeline([tiny_building], art, scheduler="sync")
    fl1, b1 = _rec(r1, "floor_toy"), _rec(r1, "bld_toy")
    assert fl1["status"] == "ok" and fl1["partial"] and fl1["missing_upstream"]
    assert b1["partial"]  # partial upstream: partial too
    assert _floor_walks(art, fl1) == ["w1"]
    # the same failure again: the partial result is reused (it records what it used)
    r2 = run_pipeline([tiny_building], art, scheduler="sync")
    assert _rec(r2, "floor_toy")["status"] == "cached"
    assert _rec(r2, "floor_toy")["key"] == fl1["key"]
    # the walk succeeds now (nothing in its inputs changed): floor and building recompute
    FAIL.clear()
    r3 = run_pipeline([tiny_building], art, scheduler="sync")
    fl3, b3 = _rec(r3, "floor_toy"), _rec(r3, "bld_toy")
    assert fl3["status"] == "ok" and not fl3.get("partial") and b3["status"] == "ok"
    assert _floor_walks(art, fl3) == ["w1", "w2"]
    assert sorted(pd.read_parquet(ArtefactStore(art).dir_for("bld_toy", b3["key"])
                                  / "bld_toy.parquet")["walk"]) == ["w1", "w2"]
    r4 = run_pipeline([tiny_building], art, scheduler="sync")
    assert {r["status"] for r in r4.records} == {"cached"}
