"""Chained walks (pfsurvey.io.chains) and import-ilc's --checkins / --chain (issue 22)."""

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
from pfsurvey.io.building import (
    BuildingMeta,
    WalkMeta,
    floor_dir,
    read_truth,
    walk_dir,
    write_building_toml,
    write_sensor,
    write_walk_toml,
)
from pfsurvey.io.chains import apply_chains, find_chains, walk_span
from pfsurvey.io.checkins import CHECKINS_FILE, read_checkins, write_checkins
from pfsurvey.io.ilc import import_ilc

F1 = Path(__file__).resolve().parents[1] / "data" / "ilc20" / "site1" / "F1"
# the sample's two walks 10.2 s apart (by their trace headers; SECOND, 4 waypoints, ends
# before FIRST, 2 waypoints, starts), 4.6 m between SECOND's last waypoint and FIRST's first
FIRST, SECOND = "5dd9e7c59191710006b57065", "5dd9e7c5c5b77e0006b17337"


def _building(tmp_path: Path, walks: list[dict]) -> Path:
    """A building of walk.toml files only (and accel.parquet where ``accel`` is given)."""
    bdir = tmp_path / "B"
    for w in walks:
        wd = walk_dir(bdir, w["id"])
        wd.mkdir(parents=True)
        extra = {k: w[k] for k in ("device", "t_first_ms", "t_last_ms") if k in w}
        write_walk_toml(
            wd / "walk.toml", WalkMeta(w["id"], w["floor"], w["x"], w["y"], extra=extra)
        )
        if "accel" in w:
            t = np.asarray(w["accel"], np.int64)
            write_sensor(wd / "accel.parquet", "accel", t, np.zeros((t.size, 3)))
    floors = tuple(dict.fromkeys(w["floor"] for w in walks))
    for f in floors:
        write_floorplan(floor_dir(bdir, f) / "floorplan.geojson", box(-1, -1, 20, 20), [])
    write_building_toml(
        bdir, BuildingMeta("b", floors, tuple((w["id"], w["floor"]) for w in walks))
    )
    return bdir


def _walk(i, t0_s, t1_s, floor="F1", device="A5", x=None, y=0.0, **kw):
    w = dict(id=f"w{i}", floor=floor, x=float(i if x is None else x), y=y)
    if device is not None:
        w["device"] = device
    if "accel" not in kw:
        w["t_first_ms"], w["t_last_ms"] = int(t0_s * 1000), int(t1_s * 1000)
    w.update(kw)
    return w


def test_chain_same_floor_device_short_gap(tmp_path):
    bdir = _building(
        tmp_path,
        [
            _walk(0, 0, 60),
            _walk(1, 63, 120, x=5.0, y=2.0),  # 3 s after w0: chained
            _walk(2, 200, 260),  # 80 s: not
            _walk(3, 262, 300, device="S7"),  # other phone
            _walk(4, 302, 330, floor="F2"),  # other floor (its predecessor on F2: none)
            _walk(5, 264, 280, device=None),  # unknown phone: never
        ],
    )
    chains = find_chains(bdir, chain_gap_s=5.0)
    assert [(c.walk, c.next_walk) for c in chains] == [("w0", "w1")]
    c = chains[0]
    assert c.gap_s == pytest.approx(3.0) and c.t_ms == 60_000
    assert (c.x_m, c.y_m) == (5.0, 2.0) and c.device == "A5" and c.floor == "F1"
    assert find_chains(bdir, floor="F2") == []
    assert [c.walk for c in find_chains(bdir, chain_gap_s=100.0)] == ["w0", "w1"]


def test_overlap_does_not_chain_and_accel_span_is_the_fallback(tmp_path):
    bdir = _building(
        tmp_path,
        [
            _walk(0, 0, 0, accel=[1000, 2000, 30_000]),
            _walk(1, 0, 0, accel=[32_000, 40_000]),  # 2 s after
            _walk(2, 0, 0, accel=[39_000, 50_000]),  # starts before w1 ends
        ],
    )
    assert walk_span(walk_dir(bdir, "w0")).t_last_ms == 30_000
    assert [(c.walk, c.next_walk) for c in find_chains(bdir)] == [("w0", "w1")]
    shutil.rmtree(walk_dir(bdir, "w1"))
    (walk_dir(bdir, "w1")).mkdir()
    write_walk_toml(walk_dir(bdir, "w1") / "walk.toml", WalkMeta("w1", "F1", 0.0, 0.0))
    with pytest.raises(InputError, match="accel.parquet"):
        find_chains(bdir)


def test_apply_chains_is_idempotent_and_keeps_taps(tmp_path):
    bdir = _building(tmp_path, [_walk(0, 0, 60), _walk(1, 62, 90, x=7.0), _walk(2, 300, 320)])
    tap = pd.DataFrame(
        {"t_ms": [30_000], "x_m": [1.0], "y_m": [1.0], "sigma_m": [1.0], "source": ["tap"]}
    )
    write_checkins(walk_dir(bdir, "w0") / CHECKINS_FILE, tap)
    for _ in range(2):
        chains = apply_chains(bdir, "F1", chain_gap_s=5.0, sigma_m=2.5)
        assert len(chains) == 1
        ci = read_checkins(walk_dir(bdir, "w0") / CHECKINS_FILE)
        assert ci["source"].tolist() == ["tap", "chain"]
        assert ci["t_ms"].tolist() == [30_000, 60_000]
        assert ci.iloc[1][["x_m", "y_m", "sigma_m"]].tolist() == [7.0, 0.0, 2.5]
    assert not (walk_dir(bdir, "w1") / CHECKINS_FILE).exists()
    # a shorter gap undoes the chain, keeping the tap; a chain-only file goes away
    write_checkins(walk_dir(bdir, "w1") / CHECKINS_FILE, tap.assign(source="chain"))
    assert apply_chains(bdir, "F1", chain_gap_s=1.0) == []
    assert read_checkins(walk_dir(bdir, "w0") / CHECKINS_FILE)["source"].tolist() == ["tap"]
    assert not (walk_dir(bdir, "w1") / CHECKINS_FILE).exists()


def test_import_ilc_checkins_modes(tmp_path):
    bdir = tmp_path / "B"
    rep = import_ilc(F1, bdir, walks=[FIRST, SECOND], workers=1)
    assert rep.n_checkins == 0 and rep.chains == []
    assert not any((walk_dir(bdir, w) / CHECKINS_FILE).exists() for w in (FIRST, SECOND))
    cfg = CheckinsConfig(sigma_m=1.25, chain_gap_s=11.0)
    for mode, want in (("all", [1]), ("end", [1]), ("every:1", [1])):
        rep = import_ilc(F1, bdir, walks=[FIRST], workers=1, checkins=mode, checkins_cfg=cfg)
        ci = read_checkins(walk_dir(bdir, FIRST) / CHECKINS_FILE)
        wp = read_truth(walk_dir(bdir, FIRST) / "truth.parquet")
        assert ci["t_ms"].tolist() == wp["t_ms"].iloc[want].tolist(), mode
        assert set(ci["source"]) == {"tap"} and set(ci["sigma_m"]) == {1.25}
    # the second walk has 4 waypoints: every:2 gives waypoint 2 only
    import_ilc(F1, bdir, walks=[SECOND], workers=1, checkins="every:2")
    wp = read_truth(walk_dir(bdir, SECOND) / "truth.parquet")
    ci = read_checkins(walk_dir(bdir, SECOND) / CHECKINS_FILE)
    assert ci["t_ms"].tolist() == [wp["t_ms"].iloc[2]]
    # chains: 10.2 s apart, so only with an 11 s gap; the re-import does not duplicate
    rep = import_ilc(F1, bdir, walks=[SECOND], workers=1, chain=True)
    assert rep.chains == []
    for _ in range(2):
        rep = import_ilc(
            F1, bdir, walks=[SECOND], workers=1, checkins="end", chain=True, checkins_cfg=cfg
        )
        assert [(c.walk, c.next_walk) for c in rep.chains] == [(SECOND, FIRST)]
        assert rep.chains[0].gap_s == pytest.approx(10.2, abs=0.1)
        ci = read_checkins(walk_dir(bdir, SECOND) / CHECKINS_FILE)
        assert ci["source"].tolist() == ["tap", "chain"]
        first_wp = read_truth(walk_dir(bdir, FIRST) / "truth.parquet").iloc[0]
        assert ci.iloc[1][["x_m", "y_m"]].tolist() == [first_wp["x_m"], first_wp["y_m"]]
        assert ci.iloc[1]["sigma_m"] == cfg.chain_sigma_m


def test_cli_import_ilc_checkins(tmp_path):
    bdir = tmp_path / "B"
    r = CliRunner().invoke(app, ["import-ilc", str(F1), str(bdir), "--checkins", "bogus"])
    assert r.exit_code == 2 and "every:N" in r.output
    r = CliRunner().invoke(
        app,
        [
            "import-ilc",
            str(F1),
            str(bdir),
            "--workers",
            "1",
            "--checkins",
            "all",
            "--chain",
            "--set",
            "checkins.chain_gap_s=11",
        ],
    )
    assert r.exit_code == 0, r.output
    assert "1 walks chained to the next" in r.output and "check-ins (all)" in r.output


def test_status_shows_check_ins_and_chains(tiny_building, tmp_path):
    import json

    art = tmp_path / "art"
    runner = CliRunner()
    r = runner.invoke(app, ["ingest", str(tiny_building), "--out", str(art), "-q"])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["status", str(art)])
    assert r.exit_code == 0 and "check-ins" not in r.output
    ci = pd.DataFrame(
        {
            "t_ms": [1000, 2000],
            "x_m": [1.0, 2.0],
            "y_m": [1.0, 1.0],
            "sigma_m": [1.1, 2.5],
            "source": ["tap", "chain"],
        }
    )
    write_checkins(walk_dir(tiny_building, "w1") / CHECKINS_FILE, ci)
    r = runner.invoke(app, ["status", str(art)])
    assert "check-ins on F1: 1 taps and 1 from chained walks, on 1 walks" in r.output
    doc = json.loads(runner.invoke(app, ["status", str(art), "--json"]).output)
    assert doc["checkins"] == {"tiny": [{"walk": "w1", "floor": "F1", "n_tap": 1, "n_chain": 1}]}


def test_span_and_device_as_import_gsd_writes_them(tmp_path):
    bdir = _building(tmp_path, [_walk(0, 0, 0, accel=[5, 6])])
    wd = walk_dir(bdir, "w0")
    for extra, want in (
        ({"device": "SM-G930F", "first_t_ms": 1000, "last_t_ms": 9000}, ("SM-G930F", 1000, 9000)),
        ({"device": "unknown", "first_t_ms": 1000, "last_t_ms": 9000}, (None, 1000, 9000)),
        ({"phone_model": "PBCM10", "start_time_ms": 7, "end_time_ms": 8}, ("PBCM10", 7, 8)),
        ({}, (None, 5, 6)),  # accel.parquet's span
    ):
        write_walk_toml(wd / "walk.toml", WalkMeta("w0", "F1", 0.0, 0.0, extra=extra))
        s = walk_span(wd)
        assert (s.device, s.t_first_ms, s.t_last_ms) == want
