"""The compass heading in the pipeline (issue 12): steps finds it, PF1/PF2 start from it."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from pfsurvey.config import load_config
from pfsurvey.filters.specs import filter_specs
from pfsurvey.io.building import read_building, read_sensor, read_walk_toml, walk_dir, write_sensor
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.store import ArtefactStore
from pfsurvey.sim.build import simulate_building
from pfsurvey.steps.compass import HeadingEstimate
from pfsurvey.steps.heading import heading_table, start_heading
from pfsurvey.trajectory_accuracy import evaluate


def _records(art):
    return json.loads((art / "run.json").read_text())["tasks"]


def _notes(art, stage):
    store = ArtefactStore(art)
    rec = next(r for r in _records(art) if r["stage"] == stage)
    return store.lookup(stage, rec["key"]).notes, store.dir_for(stage, rec["key"])


@pytest.fixture(scope="module")
def walks(tmp_path_factory):
    """The same simulated 4-minute walk twice: start heading withheld and given."""
    root = tmp_path_factory.mktemp("heading")
    out = {}
    for mode in ("withheld", "given"):
        bdir = root / mode
        simulate_building(
            bdir, 23, floors=1, walks_per_floor=1, duration_s=240.0, start_heading=mode
        )
        art = root / f"art-{mode}"
        res = run_pipeline([bdir], art, config=load_config(), scheduler="sync", stages=["quality"])
        assert not res.failed, res.failed
        out[mode] = (bdir, art)
    return out


def test_withheld_start_heading_is_found_by_the_compass(walks):
    bdir, art = walks["withheld"]
    meta = read_building(bdir)
    assert meta.north_of("F1") is not None  # the simulator writes the north it drew
    wm = read_walk_toml(walk_dir(bdir, meta.walks[0][0]) / "walk.toml")
    assert wm.start_heading_rad is None
    notes, d = _notes(art, "steps")
    assert notes["heading_source"] == "compass"  # the simulator logs no rotation vector
    head = pd.read_parquet(d / "heading.parquet")
    err = math.remainder(
        head["start_heading_rad"].iloc[0] - wm.extra["true_start_heading_rad"], 2 * math.pi
    )
    assert abs(err) < 3 * head["sigma_rad"].iloc[0]
    assert notes["heading_sigma_deg"] >= 10.0 and 0.3 < notes["heading_usable_share"] <= 1.0
    steps = pd.read_parquet(d / "steps.parquet")
    assert np.isfinite(steps["compass_rad"]).mean() > 0.5
    assert _notes(art, "pf1")[0]["heading_source"] == "compass"
    assert _notes(art, "pf2")[0]["heading_source"] == "compass"


def test_withheld_walk_finishes_within_10_percent_of_the_given_one(walks):
    got = {}
    for mode, (_, art) in walks.items():
        ev = {e["method"]: e for e in evaluate(art)["walks"]}
        got[mode] = ev["pf2"]
        assert ev["pf2"]["heading_source"] == ("compass" if mode == "withheld" else "given")
        assert ev["pf2"]["quality"] in ("ok", "ambiguous", "lost")
    w, g = got["withheld"], got["given"]
    assert w["error_p90_m"] <= 1.1 * g["error_p90_m"] + 0.05, (w, g)
    assert w["error_p50_m"] <= 1.1 * g["error_p50_m"] + 0.05, (w, g)


def test_scrambled_compass_gives_none_and_a_uniform_start(walks, tmp_path):
    import shutil

    src, _ = walks["withheld"]
    bdir = tmp_path / "b"
    shutil.copytree(src, bdir)
    wd = walk_dir(bdir, read_building(bdir).walks[0][0])
    mag = read_sensor(wd / "mag.parquet", "mag")
    rng = np.random.default_rng(0)
    v = rng.standard_normal((len(mag), 3))
    v *= 48.0 / np.linalg.norm(v, axis=1, keepdims=True)  # Earth-like strength, any direction
    write_sensor(wd / "mag.parquet", "mag", mag["t_ms"].to_numpy(), v)
    art = tmp_path / "art"
    res = run_pipeline([bdir], art, config=load_config(), scheduler="sync", stages=["pf1"])
    assert not res.failed, res.failed
    notes, d = _notes(art, "steps")
    assert notes["heading_source"] == "none" and notes["heading_reason"]
    h0, sd, source = start_heading(pd.read_parquet(d / "heading.parquet"))
    assert h0 is None and sd is None and source == "none"
    init = filter_specs(load_config().pf1, 0.75, 0.0, 0.0, h0, sd).init
    assert init.heading_rad is None  # uniform start
    assert _notes(art, "pf1")[0]["heading_source"] == "none"


def test_start_heading_from_the_heading_table():
    est = HeadingEstimate("rotvec", 0.5, math.radians(12.0), usable_share=0.9)
    assert start_heading(heading_table(est)) == (0.5, pytest.approx(math.radians(12.0)), "rotvec")
    h0, sd, src = start_heading(heading_table(est, given=1.25))
    assert (h0, sd, src) == (1.25, None, "given")
    assert "rotvec" in heading_table(est, given=1.25)["reason"].iloc[0]
    init = filter_specs(load_config().pf1, 0.75, 0.0, 0.0, 0.5, math.radians(12.0)).init
    assert init.heading_sigma_rad == pytest.approx(math.radians(12.0))
    assert init.uniform_share == load_config().pf1.init_uniform_share
