"""Stage pf2 through the pipeline: tables, notes, publishing, optional closures, ablations."""

from __future__ import annotations

import numpy as np
import pytest
from bldfixtures import make_building

from pfsurvey.config import load_config
from pfsurvey.io.building import read_table
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.publish import published_path
from pfsurvey.pipeline.store import ArtefactStore

# small filters keep the test fast; the stage logic is what is tested here
SMALL = ["pf2.n_min=600", "pf2.n_max=2000"]


def _rec(res, stage, walk):
    return next(r for r in res.records if r["stage"] == stage and r.get("walk") == walk)


def _table(art, rec, name):
    return read_table(ArtefactStore(art).dir_for(rec["stage"], rec["key"]) / f"{name}.parquet")


def _notes(art, rec):
    return ArtefactStore(art).lookup(rec["stage"], rec["key"]).notes


def test_pf2_stage_tables_and_publish(tiny_building, tmp_path):
    art = tmp_path / "art"
    cfg = load_config(sets=SMALL + ['pf2.ablations="noclosures,nostraight"'])
    res = run_pipeline(
        [tiny_building], art, config=cfg, scheduler="sync", stages=["pf2"], walks=["w1"]
    )
    assert res.ok, res.failed
    rec = _rec(res, "pf2", "w1")
    steps = _table(art, _rec(res, "steps", "w1"), "steps")
    pf2 = _table(art, rec, "pf2")
    assert list(pf2.columns) == [
        "step",
        "t_ms",
        "x_m",
        "y_m",
        "heading_rad",
        "recovered",
        "n_particles",
    ]
    assert pf2["step"].tolist() == steps["step"].tolist()
    assert not pf2["recovered"].any() and (pf2["n_particles"] >= 600).all()
    # the walk runs along y = 2.5 inside the 20 m x 5 m box
    assert ((pf2["y_m"] > 0) & (pf2["y_m"] < 5) & (pf2["x_m"] > 0) & (pf2["x_m"] < 20)).all()
    cloud = _table(art, rec, "pf2_cloud")
    assert {"step", "t_ms", "x_m", "y_m"} <= set(cloud.columns) and cloud["step"].nunique() == 4
    abl = _table(art, rec, "ablations")
    assert sorted(abl["method"].unique()) == ["pf2-noclosures", "pf2-nostraight"]
    assert (abl.groupby("method").size() == len(pf2)).all()
    notes = _notes(art, rec)
    assert notes["recoveries"] == 0
    assert notes["straight_steps"] >= 20  # a straight walk: most steps are straight
    # under step_length_min_steps: Weinberg's stride from the steps stage (clipped to
    # 0.5-1.5 x the fixed 0.75 m)
    w = float(_table(art, _rec(res, "steps", "w1"), "stride")["weinberg_m"].iloc[0])
    assert notes["step_length_source"] == "weinberg"
    assert notes["step_length_m"] == pytest.approx(min(max(w, 0.375), 1.125), abs=1e-6)
    assert "warnings" not in notes
    traj = read_table(published_path(art, "trajectories", "tiny", "F1", "w1"))
    assert list(traj.columns) == ["t_ms", "x_m", "y_m", "heading_rad"]
    assert np.allclose(traj["x_m"], pf2["x_m"])  # pf2 supersedes pf1


def test_walk_step_length_from_the_pf1_track():
    import pandas as pd

    from pfsurvey.tasks.pf2 import walk_step_length

    x = np.cumsum(np.full(400, 0.62))
    track = pd.DataFrame({"x_m": x, "y_m": 3.0 + 0.0 * x})
    assert walk_step_length(track, 0.75) == 0.62
    assert walk_step_length(track.iloc[:150], 0.75) == 0.75  # too short to tell
    assert walk_step_length(track.iloc[:150], 0.75, min_steps=100) == 0.62
    assert walk_step_length(track.assign(x_m=x * 0.1), 0.75) == 0.375  # clipped at 0.5 l
    assert walk_step_length(track.assign(x_m=x * 3.0), 0.75) == 1.125  # and at 1.5 l
    bad = track.copy()
    bad.loc[7, "y_m"] = np.nan
    assert walk_step_length(bad, 0.75) == 0.75


def test_step_length_choice_is_checked():
    import pytest

    from pfsurvey.config import ConfigError

    with pytest.raises(ConfigError, match="pf2.step_length"):
        load_config(sets=["pf2.step_length=pdr"])


def test_pf2_runs_without_closures_when_no_magnetometer(tmp_path):
    bdir = tmp_path / "bld"
    make_building(bdir, walks=("w1",), mag=False)
    art = tmp_path / "art"
    res = run_pipeline(
        [bdir], art, config=load_config(sets=SMALL), scheduler="sync", stages=["pf2"]
    )
    assert res.ok, res.failed
    rec = _rec(res, "pf2", "w1")
    notes = _notes(art, rec)
    assert notes["closures"] == 0 and notes["closure_steps"] == 0
    assert any("without loop closures" in w for w in notes["warnings"])
    assert len(_table(art, rec, "ablations")) == 0  # none by default
    assert len(_table(art, rec, "pf2")) == len(_table(art, _rec(res, "steps", "w1"), "steps"))


def test_position_lag_and_walk_stride_beat_the_papers_motion_model(tmp_path):
    """A simulated 5-minute office walk (a seed nothing was tuned on; the surveyor's stride
    is 0.68 m), scored against the dense truth: PF2 as the paper (positions at the detection
    times, the fixed 0.75 m step), with the step-time lag, and with the lag and the walk's own
    stride from PF1 (the default). The lag and stride variants pool three filter seeds (one
    run's p90 on a short walk is noisy)."""
    from pfsurvey.sim.build import simulate_building
    from pfsurvey.trajectory_accuracy import trajectory_errors

    bdir = tmp_path / "sim"
    # the start heading given: this test is about the motion model, not the compass
    simulate_building(
        bdir,
        31,
        floors=1,
        walks_per_floor=1,
        duration_s=300,
        layout="office",
        start_heading="given",
    )
    walk = next(p.name for p in (bdir / "walks").iterdir())
    truth = read_table(bdir / "walks" / walk / "truth.parquet")
    fixed = ["pf2.step_length=fixed"]
    seeds = [f"pf2.seed={k}" for k in (1, 2, 3)]
    variants = {
        "paper": [fixed + ["steps.position_lag_steps=0.0"]],
        "lag": [fixed + [k] for k in seeds],
        "stride": [[k] for k in seeds],
    }
    art = tmp_path / "art"  # one store: the variants share their upstream stages
    out, lengths = {}, {}
    for name, runs in variants.items():
        errs, along = [], []
        for sets in runs:
            res = run_pipeline(
                [bdir], art, config=load_config(sets=sets), scheduler="sync", stages=["pf2"]
            )
            assert res.ok, res.failed
            rec = _rec(res, "pf2", walk)
            lengths[name] = _notes(art, rec)["step_length_m"]
            est = _table(art, rec, "pf2")
            errs.append(trajectory_errors(est, truth, "dense"))
            # signed along-track error: + when the estimate runs ahead of the surveyor
            tt, te = truth["t_ms"].to_numpy(), est["t_ms"].to_numpy()
            vx = np.interp(te + 200, tt, truth["x_m"]) - np.interp(te - 200, tt, truth["x_m"])
            vy = np.interp(te + 200, tt, truth["y_m"]) - np.interp(te - 200, tt, truth["y_m"])
            v = np.hypot(vx, vy)
            mv = v > 0.2
            ax = est["x_m"].to_numpy() - np.interp(te, tt, truth["x_m"])
            ay = est["y_m"].to_numpy() - np.interp(te, tt, truth["y_m"])
            along.append((ax * vx + ay * vy)[mv] / v[mv])
        err = np.concatenate(errs)
        out[name] = (np.percentile(err, 50), np.percentile(err, 90), np.concatenate(along).mean())
    assert lengths["lag"] == 0.75
    assert abs(lengths["stride"] - 0.68) < 0.05  # PF1's mean step
    (_, _, qbias), (l50, l90, lbias) = out["paper"], out["lag"]
    s50, s90, sbias = out["stride"]
    assert qbias > 0.15  # the paper's model runs ahead: positions stamped at the heel strike
    assert max(abs(lbias), abs(sbias)) < 0.5 * qbias
    # the walk's stride tightens the track
    assert s50 < 0.9 * l50 and s90 < 0.9 * l90
