"""End to end: the bundled real ILC20 sample through `run`; the demo and its report."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
from typer.testing import CliRunner

from pfsurvey.cli import app
from pfsurvey.config import load_config
from pfsurvey.io.ilc import import_ilc
from pfsurvey.pipeline.graph import run_pipeline

DATA = Path(__file__).resolve().parent / "data" / "ilc20"
runner = CliRunner()


def test_real_ilc20_sample_through_run(tmp_path):
    bdir, art = tmp_path / "B", tmp_path / "A"
    rep = import_ilc(DATA / "site1" / "F1", bdir, workers=1)
    assert rep.failed == [] and len(rep.imported) == 3
    res = run_pipeline([bdir], art, scheduler="sync")
    assert res.ok, [r["error"] for r in res.failed]
    for w in rep.imported:
        traj = pd.read_parquet(art / "trajectories" / "site1" / "F1" / f"{w}.parquet")
        assert list(traj.columns) == ["t_ms", "x_m", "y_m", "heading_rad"] and len(traj) >= 2
        pts = pd.read_parquet(art / "survey_points" / "site1" / "F1" / f"{w}.parquet")
        assert {"t_ms", "bssid", "rssi_dbm", "x_m", "y_m"} <= set(pts.columns)
    # three short walks: no access point is heard at the 20 points a map needs, so the map
    # is empty and the building database is skipped, not failed
    assert (art / "maps" / "site1" / "F1.parquet").exists()
    fp = next(r for r in res.records if r["stage"] == "fingerprints")
    assert fp["status"] == "skipped" and "non-empty map" in fp["reason"]
    # ... and the map's task says why, naming the key and the fix
    gm = next(r for r in res.records if r["stage"] == "gpmap")
    assert any(
        "gpmap.min_points = 20" in w and "--set gpmap.min_points=" in w
        for w in gm.get("warnings") or []
    ), gm
    assert "gpmap.min_points" in fp["reason"]
    res2 = run_pipeline(
        [bdir], tmp_path / "A2", scheduler="sync", config=load_config(sets=["gpmap.min_points=3"])
    )
    assert res2.ok
    db = pd.read_parquet(tmp_path / "A2" / "fingerprints" / "provenance")
    assert set(db["building"]) == {"site1"} and set(db["floor"]) == {"F1"}
    again = run_pipeline([bdir], art, scheduler="sync")
    assert set(again.counts) <= {"cached", "skipped"}


def test_demo_and_report_render_every_figure(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, ["demo", "--scheduler", "sync"])
    assert r.exit_code == 0, r.output
    last = r.output.strip().splitlines()[-1]
    assert "pfsurvey report pfsurvey-demo/art" in last and "index.html" in last, last
    art = tmp_path / "pfsurvey-demo" / "art"
    doc = json.loads((art / "run.json").read_text())
    assert doc["counts"].get("failed", 0) == 0
    stages = {t["stage"] for t in doc["tasks"]}
    assert {
        "ingest",
        "steps",
        "pf1",
        "straight",
        "closures",
        "pf2",
        "survey_points",
        "gpmap",
        "rss90",
        "fingerprints",
    } <= stages
    r = runner.invoke(app, ["report", str(art)])
    assert r.exit_code == 0, r.output
    rep = art / "report"
    pages = {p: p.read_text() for p in rep.rglob("*.html")}
    assert rep / "index.html" in pages
    pngs = list(rep.rglob("*.png"))
    for kind in (
        "walk-",
        "walks",
        "coverage",
        "density",
        "confidence",
        "aps",
        "rss90",
        "positioning",
        "error_cdf",
    ):
        hits = [p for p in pngs if p.name.startswith(kind)]
        assert hits, f"no {kind} figure"
        for h in hits:
            rel = h.relative_to(h.parent.parent if h.parent.name == "img" else h.parent)
            assert h.stat().st_size > 5000
            assert any(f'src="{rel.as_posix()}"' in t for t in pages.values()), h
    r = runner.invoke(app, ["evaluate", str(art), "--json"])

    def not_json(name: str):
        raise AssertionError(f"evaluate --json wrote {name}, which is not JSON")

    ev = json.loads(r.output, parse_constant=not_json)  # strict: NaN and inf are null
    methods = {e["method"] for e in ev["walks"]}
    assert {"pdr", "pf1", "pf2"} <= methods
    assert all(f.get("rss90_median_db") is not None for f in ev["floors"])
