"""Check-ins through the pipeline: ingest reads checkins.parquet (its bytes in the cache key),
pf2 weighs them and notes them; a wrong tap re-seeds and warns; a tap before the start is an
input error; a walk without check-ins keeps its outputs."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pfsurvey.config import load_config
from pfsurvey.io.building import read_table, read_truth, walk_dir
from pfsurvey.io.checkins import CHECKINS_FILE, write_checkins
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.store import ArtefactStore

SMALL = ["pf2.n_min=600", "pf2.n_max=2000", "pf2.checkin_time_sigma_s=0"]  # exact tap times


def _rec(res, stage, walk):
    return next(r for r in res.records if r["stage"] == stage and r.get("walk") == walk)


def _table(art, rec, name):
    return read_table(ArtefactStore(art).dir_for(rec["stage"], rec["key"]) / f"{name}.parquet")


def _run(bdir, art):
    return run_pipeline(
        [bdir], art, config=load_config(sets=SMALL), scheduler="sync", stages=["pf2"]
    )


def _tap(bdir, walk, frac=0.6, shift=(0.0, 0.0)):
    wd = walk_dir(bdir, walk)
    tr = read_truth(wd / "truth.parquet")
    i = int(frac * (len(tr) - 1))
    write_checkins(
        wd / CHECKINS_FILE,
        pd.DataFrame(
            {
                "t_ms": [int(tr["t_ms"].iloc[i])],
                "x_m": [float(tr["x_m"].iloc[i]) + shift[0]],
                "y_m": [float(tr["y_m"].iloc[i]) + shift[1]],
                "sigma_m": [0.5],
                "source": ["tap"],
            }
        ),
    )


def test_checkins_reach_pf2_and_keys_follow_the_file(tiny_building, tmp_path):
    art = tmp_path / "art"
    before = _run(tiny_building, art)
    assert before.ok, before.failed
    _tap(tiny_building, "w1")
    ck = pd.read_parquet(walk_dir(tiny_building, "w1") / CHECKINS_FILE)
    old = _table(art, _rec(before, "pf2", "w1"), "pf2")
    res = _run(tiny_building, art)
    assert res.ok, res.failed
    # w1's ingest (and everything after it) has a new key; w2 is unchanged and cached
    assert _rec(res, "ingest", "w1")["key"] != _rec(before, "ingest", "w1")["key"]
    assert _rec(res, "pf2", "w2")["key"] == _rec(before, "pf2", "w2")["key"]
    ck = _table(art, _rec(res, "ingest", "w1"), "checkins")
    assert len(ck) == 1 and list(ck.columns) == ["t_ms", "x_m", "y_m", "sigma_m", "source"]
    rec = _rec(res, "pf2", "w1")
    notes = ArtefactStore(art).lookup("pf2", rec["key"]).notes
    assert notes["checkins"] == 1 and notes["checkin_steps"] == 1
    assert notes["checkins_far"] == [] and "warnings" not in notes

    def miss(track):  # the trajectory's distance from the tap at the tap's time, m
        t = ck["t_ms"].iloc[0]
        x = np.interp(t, track["t_ms"], track["x_m"])
        y = np.interp(t, track["t_ms"], track["y_m"])
        return np.hypot(x - ck["x_m"].iloc[0], y - ck["y_m"].iloc[0])

    # this fixture's PDR stride is far off (PF2 misses the spot by 5 m without the tap)
    assert miss(old) > 4.0 and miss(_table(art, rec, "pf2")) < 0.5 * miss(old)
    # a change of the file's bytes is a new key
    _tap(tiny_building, "w1", frac=0.7)
    again = _run(tiny_building, art)
    assert _rec(again, "ingest", "w1")["key"] != _rec(res, "ingest", "w1")["key"]


def test_wrong_tap_reseeds_and_warns(tiny_building, tmp_path):
    _tap(tiny_building, "w1", shift=(0.0, 0.0))
    wd = walk_dir(tiny_building, "w1")
    ck = pd.read_parquet(wd / CHECKINS_FILE)
    ck["x_m"] = 0.5  # the start of the 20 m corridor: PF2 is past 10 m by then
    ck["sigma_m"] = 0.1  # a confident tap, many sigma from the whole cloud
    write_checkins(wd / CHECKINS_FILE, ck)
    art = tmp_path / "art"
    res = _run(tiny_building, art)
    assert res.ok, res.failed
    rec = _rec(res, "pf2", "w1")
    notes = ArtefactStore(art).lookup("pf2", rec["key"]).notes
    assert len(notes["checkins_far"]) == 1 and notes["checkins_far"][0]["distance_m"] > 3
    assert any("re-seeded its cloud around the tap" in w for w in notes["warnings"])
    pf2 = _table(art, rec, "pf2")
    assert pf2["recovered"].sum() == 1 and np.isfinite(pf2[["x_m", "y_m"]].to_numpy()).all()


def test_checkin_before_the_start_is_an_input_error(tiny_building, tmp_path):
    wd = walk_dir(tiny_building, "w1")
    t0 = int(read_table(wd / "accel.parquet")["t_ms"].iloc[0])
    write_checkins(
        wd / CHECKINS_FILE,
        pd.DataFrame(
            {"t_ms": [t0 - 5000], "x_m": [1.0], "y_m": [2.5], "sigma_m": [1.0], "source": ["tap"]}
        ),
    )
    res = run_pipeline(
        [tiny_building], tmp_path / "art", config=load_config(), scheduler="sync", stages=["ingest"]
    )
    bad = [r for r in res.failed if r.get("walk") == "w1"]
    assert bad and "before the walk's start" in bad[0]["error"]
    assert CHECKINS_FILE in bad[0]["error"]
    assert _rec(res, "ingest", "w2")["status"] != "failed"
