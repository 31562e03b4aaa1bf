"""The stage contract and the view of an artefact root: a plugin stage published and
scored, the cumulative index over buildings, the walk metadata from ingest, gc, show, api."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from bldfixtures import make_building
from typer.testing import CliRunner

from pfsurvey.cli import app
from pfsurvey.config import load_config
from pfsurvey.io.building import walk_dir
from pfsurvey.pipeline import registry
from pfsurvey.pipeline.context import meta_from_table, meta_table
from pfsurvey.pipeline.gc import collect_garbage
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.index import HISTORY, append_history
from pfsurvey.pipeline.registry import TRAJECTORIES, Score, stage
from pfsurvey.pipeline.status import artefact_status
from pfsurvey.pipeline.view import NoRunError, RunView
from pfsurvey.trajectory_accuracy import evaluate

PLUGINS = Path(__file__).resolve().parents[1] / "plugins"
FAIL: set[str] = set()  # walks whose toy track fails


@pytest.fixture
def toy(monkeypatch):
    """The real ingest, a toy trajectory stage ``track`` (truth + 1 m north, published as
    the trajectory, scored) and a floor stage."""
    real = dict(registry.load_all_stages())
    monkeypatch.setattr(registry, "STAGES", {"ingest": real["ingest"]})
    monkeypatch.setattr(registry, "STAGE_MODULES", ())

    @stage(
        "track",
        version=1,
        scope="walk",
        inputs=("ingest",),
        config="steps",
        publish=TRAJECTORIES,
        scores=(Score("track"),),
    )
    def track(ctx, cfg):
        if ctx.walk in FAIL:
            raise ValueError("toy failure")
        tr = ctx.read("ingest", "truth")
        return {
            "track": pd.DataFrame(
                {
                    "t_ms": tr["t_ms"],
                    "x_m": tr["x_m"],
                    "y_m": tr["y_m"] + cfg.step_length_m,
                    "heading_rad": 0.0,
                }
            )
        }

    @stage("floor_count", version=1, scope="floor", inputs=("track",), config="gpmap")
    def floor_count(ctx, cfg):
        return {"floor_count": pd.DataFrame({"walks": [len(ctx.refs("track"))]})}

    FAIL.clear()
    yield
    FAIL.clear()


def _two_buildings(tmp_path: Path) -> tuple[Path, Path]:
    a, b = tmp_path / "A", tmp_path / "B"
    make_building(a, walks=("w1", "w2"), bid="alpha")
    make_building(b, walks=("v1",), bid="beta")
    return a, b


def test_a_plugin_stage_in_one_module_is_published_and_scored(tiny_building, tmp_path, monkeypatch):
    monkeypatch.setenv("PFSURVEY_STAGE_MODULES", "offset_track")
    monkeypatch.syspath_prepend(str(PLUGINS))
    monkeypatch.setattr(
        registry, "STAGES", dict(registry.STAGES)
    )  # the plugin leaves with the test
    art = tmp_path / "art"
    res = run_pipeline([tiny_building], art, scheduler="sync", stages=["offset_track"])
    assert res.ok
    view = RunView(art)
    path = view.published("offset_tracks", "tiny", walk="w1")
    assert path == art / "offset_tracks" / "tiny" / "F1" / "w1.parquet" and path.exists()
    assert list(pd.read_parquet(path).columns) == ["t_ms", "x_m", "y_m"]
    walks = {(e["walk"], e["method"]): e for e in evaluate(art)["walks"]}
    assert set(walks) == {("w1", "offset"), ("w2", "offset")}
    assert walks[("w1", "offset")]["error_p50_m"] == pytest.approx(0.5)
    assert walks[("w1", "offset")]["room_accuracy"] is None  # the tiny truth has no rooms
    assert view.read("offset_track", "tiny", walk="w1")["start_x_m"].iloc[0] == 1.0


def test_two_buildings_run_one_after_the_other_are_both_current(tmp_path, toy):
    a, b = _two_buildings(tmp_path)
    art = tmp_path / "art"
    assert run_pipeline([a], art, scheduler="sync").ok
    assert run_pipeline([b], art, scheduler="sync").ok
    doc = json.loads((art / "run.json").read_text())
    assert {t["building"] for t in doc["tasks"]} == {"beta"}  # run.json: the last invocation
    view = RunView(art)
    assert view.buildings == ["alpha", "beta"]
    st = artefact_status(art)
    assert {(t["building"], t["stage"], t["state"]) for t in st} == {
        (bb, s, "cached") for bb in ("alpha", "beta") for s in ("ingest", "track", "floor_count")
    }
    ev = evaluate(art)
    assert {(e["building"], e["walk"]) for e in ev["walks"]} == {
        ("alpha", "w1"),
        ("alpha", "w2"),
        ("beta", "v1"),
    }
    assert all(e["error_p50_m"] == pytest.approx(0.75) for e in ev["walks"])
    hist = [json.loads(ln) for ln in (art / "runs.jsonl").read_text().splitlines()]
    assert [h["buildings"] for h in hist] == [["alpha"], ["beta"]]
    # a changed raw input shows as missing in status, for that building only
    toml = walk_dir(a, "w1") / "walk.toml"
    toml.write_text(toml.read_text().replace("start_x_m = 1.0", "start_x_m = 1.5"))
    st = {(t["building"], t["stage"], t["walk"]): t["state"] for t in artefact_status(art)}
    assert st[("alpha", "ingest", "w1")] == "missing" and st[("alpha", "ingest", "w2")] == "cached"
    assert st[("beta", "ingest", "v1")] == "cached"
    r = CliRunner().invoke(app, ["status", str(art)])
    assert r.exit_code == 0 and "building alpha" in r.output and "building beta" in r.output
    from pfsurvey.report.collect import collect

    _, buildings = collect(art)  # what the report shows
    assert [(b.id, b.source, sorted(w.walk for w in b.floors["F1"].walks)) for b in buildings] == [
        ("alpha", "index", ["w1", "w2"]),
        ("beta", "index", ["v1"]),
    ]
    assert buildings[0].floors["F1"].walks[0].published["trajectories"].exists()
    r = CliRunner().invoke(app, ["evaluate", str(art), "--json"])
    assert r.exit_code == 0 and len(json.loads(r.output)["walks"]) == 3


def test_a_walk_run_keeps_the_other_walks_current(tmp_path, toy):
    a, _ = _two_buildings(tmp_path)
    art = tmp_path / "art"
    run_pipeline([a], art, scheduler="sync")
    run_pipeline([a], art, scheduler="sync", walks=["w1"])
    e = RunView(art).entry("alpha")
    assert e["walks"] is None  # a full run was merged in: status re-plans every walk
    assert sorted((t["stage"], t.get("walk")) for t in e["tasks"]) == [
        ("floor_count", None),
        ("ingest", "w1"),
        ("ingest", "w2"),
        ("track", "w1"),
        ("track", "w2"),
    ]
    assert sum("trajectories" in t["published"] for t in e["tasks"]) == 2


def test_history_keeps_the_last_runs(tmp_path):
    for i in range(HISTORY + 5):
        append_history(tmp_path, {"finished": str(i), "tasks": [{"building": "b", "stage": "x"}]})
    lines = (tmp_path / "runs.jsonl").read_text().splitlines()
    assert len(lines) == HISTORY and json.loads(lines[-1])["finished"] == str(HISTORY + 4)
    assert json.loads(lines[0])["finished"] == "5"


def test_later_stages_read_the_walk_meta_from_ingest_not_walk_toml(tiny_building, tmp_path, toy):
    from pfsurvey.config import Config
    from pfsurvey.io.building import read_building, read_walk_toml
    from pfsurvey.pipeline.context import InputRef, StageContext

    art = tmp_path / "art"
    run_pipeline([tiny_building], art, scheduler="sync")
    view = RunView(art)
    rec = view.find("ingest", "tiny", walk="w1")
    meta = read_walk_toml(walk_dir(tiny_building, "w1") / "walk.toml")
    assert meta_from_table(meta_table(meta)) == meta
    building = read_building(tiny_building)
    (walk_dir(tiny_building, "w1") / "walk.toml").unlink()
    ctx = StageContext(
        stage="track",
        bdir=tiny_building,
        building=building,
        floor="F1",
        walk="w1",
        config=Config(),
        inputs={"ingest": [InputRef("ingest", "w1", "F1", view.dir(rec))]},
    )
    assert ctx.walk_meta() == meta
    assert view.walk_meta("tiny", "w1") == meta


def test_gc_drops_only_what_no_index_references(tmp_path, toy):
    from pfsurvey.config import load_config

    a, b = _two_buildings(tmp_path)
    art = tmp_path / "art"
    run_pipeline([a], art, scheduler="sync", config=load_config(sets=["steps.step_length_m=0.5"]))
    old = {d for s in ("track", "floor_count") for d in (art / "cache").glob(f"{s}/*/*")}
    run_pipeline([a], art, scheduler="sync")  # new config: new track (so floor) keys for alpha
    run_pipeline([b], art, scheduler="sync")
    view = RunView(art)
    current = {view.dir(r) for r in view.records()}
    dry = collect_garbage(art, dry_run=True)
    assert set(dry.removed) == old and all(d.exists() for d in old)  # dry run: nothing removed
    res = collect_garbage(art)
    assert set(res.removed) == old and not any(d.exists() for d in old)
    assert all(d.exists() for d in current)
    st = artefact_status(art)
    assert {t["state"] for t in st} == {"cached"}  # both buildings intact after gc
    assert collect_garbage(art).removed == []
    r = CliRunner().invoke(app, ["gc", str(art), "--dry-run"])
    assert r.exit_code == 0 and "would drop 0 cache entries" in r.output


def test_gc_keeps_everything_without_an_index(tmp_path):
    (tmp_path / "cache" / "s" / "ab").mkdir(parents=True)
    with pytest.raises(NoRunError, match="no index"):
        collect_garbage(tmp_path)
    r = CliRunner().invoke(app, ["gc", str(tmp_path)])
    assert r.exit_code == 2 and "no index" in r.output


def test_show_lists_artefacts_and_prints_a_table_head(tmp_path, toy):
    a, b = _two_buildings(tmp_path)
    art = tmp_path / "art"
    run_pipeline([a, b], art, scheduler="sync")
    r = CliRunner().invoke(app, ["show", str(art), "--building", "beta", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    assert {x["stage"] for x in doc["artefacts"]} == {"ingest", "track", "floor_count"}
    assert all(Path(x["path"]).is_dir() for x in doc["artefacts"])
    assert [p["product"] for p in doc["published"]] == ["trajectories"]
    assert Path(doc["published"][0]["path"]).exists()
    r = CliRunner().invoke(
        app,
        [
            "show",
            str(art),
            "--building",
            "alpha",
            "--walk",
            "w2",
            "--stage",
            "track",
            "--table",
            "track",
            "--rows",
            "3",
        ],
    )
    assert r.exit_code == 0 and len(r.output.strip().splitlines()) == 4  # header + 3 rows
    r = CliRunner().invoke(app, ["show", str(art), "--stage", "track", "--table", "track"])
    assert r.exit_code == 2 and "has 3" in r.output
    r = CliRunner().invoke(app, ["show", str(art), "--building", "gamma"])
    assert r.exit_code == 2 and "known: alpha, beta" in r.output
    r = CliRunner().invoke(app, ["show", str(tmp_path / "nothing")])
    assert r.exit_code == 2 and "no such artefact root" in r.output


def test_api_reads_published_and_cached_tables(tmp_path, toy):
    from pfsurvey import api

    a, b = _two_buildings(tmp_path)
    art = tmp_path / "art"
    run_pipeline([a], art, scheduler="sync")
    run_pipeline([b], art, scheduler="sync")
    root = api.open(art)
    assert root.buildings == ["alpha", "beta"] and root.walks("alpha") == {"w1": "F1", "w2": "F1"}
    tr = root.trajectory("beta", "v1")
    assert list(tr.columns) == ["t_ms", "x_m", "y_m", "heading_rad"]
    truth = root.table("ingest", "beta", walk="v1", table="truth")
    assert np.allclose(tr["y_m"] - truth["y_m"], 0.75)
    assert root.table("floor_count", "alpha", floor="F1")["walks"].iloc[0] == 2
    assert "meta" in root.tables("ingest", "alpha", walk="w1")
    with pytest.raises(KeyError, match="no published maps"):
        root.map("alpha", "F1")
    with pytest.raises(KeyError, match="unknown stage"):
        root.table("nope", "alpha")


def test_stages_sharing_a_command_get_one_source_option(tiny_building, tmp_path):
    r = CliRunner().invoke(app, ["gpmap", "--help"])
    assert r.exit_code == 0 and "survey | reference | both" in r.output
    r = CliRunner().invoke(
        app, ["gpmap", str(tiny_building), "--out", str(tmp_path / "a"), "--source", "bogus"]
    )
    assert r.exit_code == 2 and "--source must be survey, reference or both" in r.output
    r = CliRunner().invoke(app, ["--help"])
    assert "gpmap-ref" not in r.output  # offered through gpmap --source only


def test_a_damaged_index_entry_hides_only_its_building(tmp_path, toy, caplog):
    a, b = _two_buildings(tmp_path)
    art = tmp_path / "art"
    run_pipeline([a, b], art, scheduler="sync")
    (art / "index" / "alpha.json").write_text("{not json")
    assert RunView(art).buildings == ["beta"]
    assert "alpha.json: unreadable index entry" in caplog.text
    run_pipeline([a], art, scheduler="sync")  # the next run of that building rewrites it
    assert RunView(art).buildings == ["alpha", "beta"]


def test_a_root_older_than_the_index_is_read_from_its_run_json(tmp_path, toy):
    a, _ = _two_buildings(tmp_path)
    art = tmp_path / "art"
    run_pipeline([a], art, scheduler="sync")
    for p in (art / "index").iterdir():
        p.unlink()
    (art / "index").rmdir()
    view = RunView(art)
    assert view.source == "run.json" and view.buildings == ["alpha"]
    assert view.published("trajectories", "alpha", walk="w2").exists()  # the registry's rule
    assert {e["walk"] for e in evaluate(art)["walks"]} == {"w1", "w2"}
    assert {t["state"] for t in artefact_status(art)} == {"cached"}


def test_the_report_warns_of_a_walk_whose_trajectory_is_not_current(tmp_path, toy):
    from pfsurvey.report.checks import walk_warnings
    from pfsurvey.report.collect import collect

    a, _ = _two_buildings(tmp_path)
    art = tmp_path / "art"
    run_pipeline([a], art, scheduler="sync")
    FAIL.add("w1")
    run_pipeline([a], art, scheduler="sync", config=load_config(sets=["steps.step_length_m=0.5"]))
    (trajectory,) = [p for p in (art / "trajectories").rglob("w1.parquet")]
    assert trajectory.exists()  # the earlier run's file, no longer current
    _, (b,) = collect(art)
    w1, w2 = b.floors["F1"].walks
    assert "trajectories" not in w1.published and "trajectories" in w2.published
    assert ("error", "no published trajectory") in walk_warnings(w1, [], 10)
    assert ("error", "no published trajectory") not in walk_warnings(w2, [], 10)


def test_a_stage_writes_only_the_tables_it_declares(tiny_building, tmp_path, toy):
    with pytest.raises(ValueError, match="tables nope are not among its outputs"):
        stage("bad", version=1, inputs=("ingest",), scores=(Score("nope"),), outputs=("bad",))

    @stage("typo", version=1, scope="walk", inputs=("ingest",), outputs=("typo",))
    def typo(ctx, cfg):
        return {"typo": pd.DataFrame({"a": [1]}), "tpyo_extra": pd.DataFrame({"a": [1]})}

    res = run_pipeline([tiny_building], tmp_path / "art", scheduler="sync", stages=["typo"])
    (err,) = {r["error"] for r in res.failed}
    assert "stage typo returned tables it does not declare: tpyo_extra" in err
