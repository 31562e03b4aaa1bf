"""Stages steps, pf1, straight through the pipeline, and their pure entry points."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pfsurvey.config import PF1Config, StepsConfig, load_config
from pfsurvey.io.building import WalkMeta, read_table, walk_dir, write_walk_toml
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.publish import published_path
from pfsurvey.pipeline.store import ArtefactStore
from pfsurvey.tasks.pf1 import run_pf1
from pfsurvey.tasks.steps import steps_from_tables
from pfsurvey.tasks.straight import straight_runs


def _table(art, rec, name):
    return read_table(ArtefactStore(art).dir_for(rec["stage"], rec["key"]) / f"{name}.parquet")


def _notes(art, rec):
    return ArtefactStore(art).lookup(rec["stage"], rec["key"]).notes


def _rec(res, stage, walk):
    return next(r for r in res.records if r["stage"] == stage and r.get("walk") == walk)


def test_pipeline_steps_pf1_straight_publish(tiny_building, tmp_path):
    art = tmp_path / "art"
    res = run_pipeline([tiny_building], art, scheduler="sync", stages=["pf1", "straight"])
    assert res.ok, res.failed
    rec = _rec(res, "pf1", "w1")
    steps = _table(art, _rec(res, "steps", "w1"), "steps")
    pf1 = _table(art, rec, "pf1")
    cloud = _table(art, rec, "pf1_cloud")
    st = _table(art, _rec(res, "straight", "w1"), "straight")
    # 20 s at 1.8 steps/s along y = 2.5 from x = 1
    assert 33 <= len(steps) - 1 <= 38
    assert pf1["step"].tolist() == steps["step"].tolist()
    assert pf1["t_ms"].tolist() == steps["t_ms"].tolist()
    assert list(pf1.columns) == [
        "step",
        "t_ms",
        "x_m",
        "y_m",
        "heading_rad",
        "recovered",
        "n_particles",
    ]
    assert not pf1["recovered"].any() and (pf1["n_particles"] >= 504).all()
    assert ((pf1["y_m"] > 0) & (pf1["y_m"] < 5) & (pf1["x_m"] > 0) & (pf1["x_m"] < 20)).all()
    assert abs(pf1["x_m"].iloc[0] - 1.0) < 0.5
    assert set(cloud.columns) == {"step", "t_ms", "x_m", "y_m", "heading_rad", "weight", "survives"}
    assert len(_table(art, rec, "baselines")) == 0  # opt-in (pf1.baselines)
    assert cloud["step"].nunique() == 4 and cloud["survives"].any()
    assert st["straight"].sum() >= 30 and st["run_id"].max() == 0
    assert _notes(art, rec)["recoveries"] == 0
    traj = read_table(published_path(art, "trajectories", "tiny", "F1", "w1"))
    assert list(traj.columns) == ["t_ms", "x_m", "y_m", "heading_rad"]
    assert np.allclose(traj["x_m"], pf1["x_m"])


def test_smoother_choice_by_config(tiny_building, tmp_path):
    art = tmp_path / "art"
    cfg = load_config(sets=['pf1.smoother="fl"', 'pf1.baselines="ffbsi,ffbsm"'])
    res = run_pipeline(
        [tiny_building], art, config=cfg, scheduler="sync", stages=["pf1"], walks=["w1"]
    )
    assert res.ok, res.failed
    rec = _rec(res, "pf1", "w1")
    assert _notes(art, rec)["smoother"] == "fl"
    base = _table(art, rec, "baselines")
    assert sorted(base["method"].unique()) == ["pf1-ffbsi", "pf1-ffbsm"]
    assert (base.groupby("method").size() == len(_table(art, rec, "pf1"))).all()


def test_depletion_flagged_in_stage_output(tiny_building, tmp_path, monkeypatch):
    # a start position outside the floor: the filter must recover and say so. Since issue 13
    # the stage refuses such a start (tests/io/test_refused_inputs.py); the check is switched
    # off here to reach the recovery path, which a wall-hugging walk does not (particles with
    # short or negative step draws survive beside the wall)
    from pfsurvey.floorplan.model import Floorplan

    monkeypatch.setattr(Floorplan, "start_problem", lambda self, x, y, r: None)
    d = walk_dir(tiny_building, "w1")
    write_walk_toml(
        d / "walk.toml",
        WalkMeta(id="w1", floor="F1", start_x_m=-30.0, start_y_m=2.5, start_heading_rad=0.0),
    )
    art = tmp_path / "art"
    res = run_pipeline([tiny_building], art, scheduler="sync", stages=["pf1"], walks=["w1"])
    assert res.ok, res.failed
    rec = _rec(res, "pf1", "w1")
    pf1 = _table(art, rec, "pf1")
    assert pf1["recovered"].any() and _notes(art, rec)["recoveries"] >= 1
    assert any("depletion" in w for w in rec["warnings"])
    assert np.isfinite(pf1[["x_m", "y_m"]].to_numpy()).all()


def _steps_table():
    from steps_synth import synth_walk  # tests/steps helper

    w = synth_walk([(8, 0)], rate_hz=50, seed=0)
    acc = pd.DataFrame(
        {"t_ms": w["t_ms"], "x": w["acc"][:, 0], "y": w["acc"][:, 1], "z": w["acc"][:, 2]}
    )
    gyr = pd.DataFrame(
        {"t_ms": w["t_ms"], "x": w["gyr"][:, 0], "y": w["gyr"][:, 1], "z": w["gyr"][:, 2]}
    )
    return steps_from_tables(acc, gyr, StepsConfig(), 1.0, 2.5, 0.0)


def test_run_pf1_seeds(monkeypatch):
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).parents[1] / "steps"))
    monkeypatch.syspath_prepend(str(Path(__file__).parents[1] / "filters"))
    from pf_standin import corridor_plan

    steps = _steps_table()
    fp = corridor_plan(20.0, 5.0)
    kw = dict(x0=1.0, y0=2.5, heading0=0.0)
    a = run_pf1(steps, fp, PF1Config(), np.random.default_rng(1), **kw).table
    b = run_pf1(steps, fp, PF1Config(), np.random.default_rng(1), **kw).table
    c = run_pf1(steps, fp, PF1Config(), np.random.default_rng(2), **kw).table
    pd.testing.assert_frame_equal(a, b)
    assert not np.allclose(a["x_m"], c["x_m"])
    assert len(a) == len(steps) and abs(a["x_m"].iloc[-1] - steps["x_m"].iloc[-1]) < 2.0


def test_straight_runs():
    d = np.radians(np.r_[0, [1] * 12, 30, [2] * 5, 40, [-3] * 10])
    s, r = straight_runs(d, math.radians(5), 10)
    assert not s[0] and s[1:13].all() and not s[13:20].any() and s[20:].all()
    assert r[1] == 0 and r[-1] == 1 and r[15] == -1
    s2, _ = straight_runs(d, math.radians(5), 11)
    assert s2[1:13].all() and not s2[20:].any()
