"""The simulated surveyor's taps (pfsurvey.sim.taps, simulate --checkins-every; issue 22)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from pfsurvey.cli import app
from pfsurvey.io.building import read_truth, walk_dir
from pfsurvey.io.checkins import CHECKINS_FILE, read_checkins
from pfsurvey.sim import simulate_building
from pfsurvey.sim.taps import simulate_taps


def _line_truth(seconds: float = 600.0) -> pd.DataFrame:
    t = np.arange(0, int(seconds * 10) + 1, dtype=np.int64) * 100  # 10 Hz
    return pd.DataFrame({"t_ms": t + 5000, "x_m": t / 1000.0, "y_m": np.zeros(t.size)})


def test_tap_errors_have_the_asked_spread():
    tr = _line_truth(6000.0)  # walking 1 m/s along x: a time error is an x error
    taps = simulate_taps(tr, 10.0, 1.0, 2.0, np.random.default_rng(1), declared_sigma_m=1.5)
    assert len(taps) == 599
    assert np.all(np.diff(taps["t_ms"]) == 10_000) and taps["t_ms"].iloc[0] == 15_000
    assert set(taps["sigma_m"]) == {1.5} and set(taps["source"]) == {"tap"}
    ey = taps["y_m"] - taps["true_y_m"]
    assert ey.std() == pytest.approx(1.0, rel=0.1)
    dt_s = (taps["t_ms"] - taps["true_t_ms"]) / 1000.0
    assert dt_s.std() == pytest.approx(2.0, rel=0.1)
    # the tapped point is where the walker was dt before the stamp, plus the noise
    assert (taps["true_x_m"] - (taps["true_t_ms"] - 5000) / 1000.0).abs().max() < 1e-9
    ex = taps["x_m"] - taps["t_ms"].sub(5000).div(1000.0)  # off the stamp's position
    assert ex.std() == pytest.approx(np.hypot(1.0, 2.0), rel=0.12)


def test_no_error_no_taps_and_bad_arguments():
    tr = _line_truth(25.0)
    taps = simulate_taps(tr, 10.0, 0.0, 0.0, np.random.default_rng(0), declared_sigma_m=1.0)
    assert taps["t_ms"].tolist() == [15_000, 25_000]
    assert np.allclose(taps["x_m"], [10.0, 20.0]) and np.allclose(taps["y_m"], 0.0)
    assert len(simulate_taps(tr, 100.0, 1.0, 1.0, np.random.default_rng(0))) == 0
    for bad in (dict(every_s=0.0), dict(sigma_m=-1.0), dict(declared_sigma_m=0.0)):
        kw = dict(every_s=10.0, sigma_m=1.0, dt_sd_s=1.0, declared_sigma_m=None) | bad
        with pytest.raises(ValueError):
            simulate_taps(tr, rng=np.random.default_rng(0), **kw)


def test_simulate_checkins_every(tmp_path):
    bdir = tmp_path / "b"
    simulate_building(
        bdir,
        seed=13,
        floors=1,
        walks_per_floor=1,
        duration_s=60.0,
        layout="small",
        checkins_every_s=20.0,
        checkin_sigma_m=1.5,
    )
    wd = walk_dir(bdir, "F1_w01")
    ci = read_checkins(wd / CHECKINS_FILE)
    tr = read_truth(wd / "truth.parquet")
    assert len(ci) == 2 and set(ci["source"]) == {"tap"} and set(ci["sigma_m"]) == {1.5}
    assert (ci["t_ms"] - tr["t_ms"].iloc[0]).tolist() == [20_000, 40_000]
    # the same seed without taps writes no check-ins; the CLI passes the option through
    simulate_building(
        tmp_path / "c", seed=13, floors=1, walks_per_floor=1, duration_s=60.0, layout="small"
    )
    assert not (walk_dir(tmp_path / "c", "F1_w01") / CHECKINS_FILE).exists()
    r = CliRunner().invoke(
        app,
        [
            "simulate",
            str(tmp_path / "d"),
            "--seed",
            "13",
            "--floors",
            "1",
            "--walks-per-floor",
            "1",
            "--duration-s",
            "60",
            "--layout",
            "small",
            "--checkins-every",
            "20",
        ],
    )
    assert r.exit_code == 0, r.output
    d = read_checkins(walk_dir(tmp_path / "d", "F1_w01") / CHECKINS_FILE)
    assert d[["t_ms", "x_m", "y_m"]].equals(ci[["t_ms", "x_m", "y_m"]])


def test_mistaken_taps():
    tr = _line_truth(20000.0)
    rng = np.random.default_rng(3)
    taps = simulate_taps(
        tr, 10.0, 0.0, 0.0, rng, declared_sigma_m=1.0, blunder_share=0.05, blunder_m=5.0
    )
    off = np.hypot(taps["x_m"] - taps["true_x_m"], taps["y_m"] - taps["true_y_m"])
    assert taps["blunder"].mean() == pytest.approx(0.05, abs=0.01)
    assert np.allclose(off[taps["blunder"]], 5.0) and np.allclose(off[~taps["blunder"]], 0.0)
    # without blunders the ordinary errors are the same draws
    a = simulate_taps(tr, 10.0, 1.0, 1.0, np.random.default_rng(4))
    b = simulate_taps(
        tr, 10.0, 1.0, 1.0, np.random.default_rng(4), blunder_share=0.0, blunder_m=9.0
    )
    assert a.equals(b) and not a["blunder"].any()
    with pytest.raises(ValueError):
        simulate_taps(tr, 10.0, 1.0, 1.0, rng, blunder_share=1.5)


def test_taps_stay_on_the_floor():
    from shapely.geometry import box

    tr = _line_truth(300.0)  # along y = 0, the floor's edge
    floor = box(-1.0, 0.0, 400.0, 10.0)
    free = simulate_taps(tr, 10.0, 2.0, 0.0, np.random.default_rng(5))
    kept = simulate_taps(tr, 10.0, 2.0, 0.0, np.random.default_rng(5), inside=floor)
    assert (free["y_m"] < 0).any()
    assert (kept["y_m"] >= 0).all()
    on = free["y_m"] >= 0
    assert np.allclose(kept.loc[on, "y_m"], free.loc[on, "y_m"])
    assert np.allclose(kept["x_m"], free["x_m"])  # moved straight onto the edge
