"""The surveyor's view: check-ins on the walk pages with their residuals (issue 22)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pfsurvey.config import load_config
from pfsurvey.io.building import walk_dir
from pfsurvey.io.checkins import CHECKINS_FILE, read_checkins, write_checkins
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.report import write_report
from pfsurvey.report.checkins import FLAG_SIGMAS, checkin_residuals
from pfsurvey.sim.build import simulate_building


def test_residuals_and_the_flag():
    ci = pd.DataFrame(
        {
            "t_ms": [1000, 2000, 3000, 9000],
            "x_m": [1.0, 2.0, 10.0, 0.0],
            "y_m": [0.5, 0.0, 0.0, 0.0],
            "sigma_m": [1.0, 1.0, 2.0, 1.0],
            "source": ["tap", "tap", "chain", "tap"],
        }
    )
    traj = pd.DataFrame({"t_ms": [0, 4000], "x_m": [0.0, 4.0], "y_m": [0.0, 0.0]})
    r = checkin_residuals(ci, traj)
    assert r["residual_m"].tolist() == pytest.approx([0.5, 0.0, 7.0, 4.0])
    assert r["z"].iloc[2] == pytest.approx(3.5) and 3.5 > FLAG_SIGMAS
    assert r["flagged"].tolist() == [False, False, True, True]
    assert r["outside"].tolist() == [False, False, False, True]  # against the last step
    none = checkin_residuals(ci, None)
    assert not none["flagged"].any() and np.isnan(none["residual_m"]).all()


@pytest.fixture(scope="module")
def tapped(tmp_path_factory):
    root = tmp_path_factory.mktemp("repci")
    bdir, art = root / "B", root / "A"
    simulate_building(
        bdir,
        5,
        floors=1,
        walks_per_floor=1,
        duration_s=60.0,
        layout="small",
        checkins_every_s=15.0,
        checkin_sigma_m=1.1,
    )
    p = walk_dir(bdir, "F1_w01") / CHECKINS_FILE
    ci = read_checkins(p)
    ci.loc[1, "x_m"] += 25.0  # a mistaken tap
    write_checkins(p, ci)
    cfg = load_config(sets=["pf2.n_min=500", "pf2.n_max=1000", "pf1.n_min=500", "pf1.n_max=1000"])
    res = run_pipeline([bdir], art, scheduler="sync", config=cfg, stages=["pf2"])
    assert res.ok, [r["error"] for r in res.failed]
    write_report(art, workers=1)
    return bdir, art, len(ci)


def test_walk_page_lists_check_ins_and_flags_the_wrong_one(tapped):
    bdir, art, n = tapped
    pages = list((art / "report").rglob("walk-F1_w01.html"))
    assert len(pages) == 1
    html = pages[0].read_text(encoding="utf-8")
    assert 'id="checkins"' in html and f"{n} check-ins" in html
    assert html.count('<tr class="error">') == 1 and "over 3 σ" in html
    floor = (pages[0].parent / "index.html").read_text(encoding="utf-8")
    assert f"check-ins: {n} on 1 walks (0 from chained walks)" in floor
    assert (pages[0].parent / "img" / "walk-F1_w01.png").stat().st_size > 10_000
