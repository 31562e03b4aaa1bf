"""`run` options of issue 14: --dry-run, --walk, --force; `--version`; `pfsurvey config`."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pfsurvey import __version__
from pfsurvey.cli import app
from pfsurvey.config import Config, load_config
from pfsurvey.io.building import read_table
from pfsurvey.pipeline import registry
from pfsurvey.pipeline.store import ArtefactStore

runner = CliRunner()


def _tree(root: Path) -> dict[str, tuple[int, int]]:
    """Every file and folder under ``root`` with its size and mtime (ns)."""
    return {
        str(p.relative_to(root)): (p.lstat().st_size, p.lstat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
    }


def _invoke(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def _records(art: Path) -> dict[str, dict]:
    doc = json.loads((art / "run.json").read_text())
    return {f"{t['stage']}/{t['walk']}": t for t in doc["tasks"]}


def test_dry_run_writes_nothing_and_counts_per_stage(tiny_building, tmp_path):
    art = tmp_path / "art"
    r = _invoke("run", tiny_building, "--out", art, "--dry-run")
    assert r.exit_code == 0, r.output
    assert not art.exists()  # not even the artefact root is made
    assert "to run" in r.output and "run     pf2 tiny/F1/w1" in r.output
    assert _invoke("straight", tiny_building, "--out", art, "-q").exit_code == 0
    before = _tree(art)
    r = _invoke("straight", tiny_building, "--out", art, "--dry-run")
    assert r.exit_code == 0, r.output
    assert "0 to run" in r.output
    assert [ln.split() for ln in r.output.splitlines() if ln.strip().startswith("steps")] == [
        ["steps", "2", "0", "0"]
    ]
    # a changed config section: that stage and its downstream run, upstream stays cached
    r = _invoke(
        "straight",
        tiny_building,
        "--out",
        art,
        "--dry-run",
        "--set",
        "steps.lowpass_hz=2.5",
        "--walk",
        "w1",
    )
    rows = {ln.split()[0]: ln.split()[1:4] for ln in r.output.splitlines()[2:5]}
    assert rows == {
        "ingest": ["1", "0", "0"],
        "steps": ["0", "1", "0"],
        "straight": ["0", "1", "0"],
    }, r.output
    assert "run     steps tiny/F1/w1" in r.output and "w2" not in r.output
    r = _invoke("straight", tiny_building, "--out", art, "--dry-run", "-v")
    assert "cached  ingest tiny/F1/w1 " in r.output  # --verbose: every task with its key
    assert _tree(art) == before  # no run.json change, no cache or memo write


def test_dry_run_and_run_refuse_unknown_walk_and_force(tiny_building, tmp_path):
    art = tmp_path / "art"
    for extra in ([], ["--dry-run"]):
        r = _invoke("run", tiny_building, "--out", art, "--walk", "nope", *extra)
        assert r.exit_code == 2 and "--walk 'nope': no such walk" in r.output
        r = _invoke("steps", tiny_building, "--out", art, "--force", "pf2", *extra)
        assert r.exit_code == 2 and "--force pf2: not among the stages" in r.output
    assert not (art / "run.json").exists()


def test_run_walk_with_stage_selection(tiny_building, tmp_path):
    art = tmp_path / "art"
    r = _invoke(
        "run",
        tiny_building,
        "--out",
        art,
        "--walk",
        "w2",
        "--scheduler",
        "sync",
        "-q",
        "--set",
        "pf1.n_min=50",
        "--set",
        "pf1.n_max=100",
        "--set",
        "pf2.n_min=50",
        "--set",
        "pf2.n_max=100",
    )
    assert r.exit_code == 0, r.output
    recs = _records(art)
    assert {w for w in (k.split("/")[1] for k in recs)} == {"w2"}
    assert {k.split("/")[0] for k in recs} == {
        s.name for s in registry.topo_order() if s.scope == "walk"
    }
    assert (art / "trajectories" / "tiny" / "F1" / "w2.parquet").exists()
    assert not (art / "trajectories" / "tiny" / "F1" / "w1.parquet").exists()


def _shifted(fn):
    def wrapped(ctx, cfg):
        tables = fn(ctx, cfg)
        return {k: v.assign(x_m=v["x_m"] + 1.0) if k == "pf1" else v for k, v in tables.items()}

    return wrapped


def test_force_recomputes_stage_and_downstream_and_keeps_cache_consistent(
    tiny_building, tmp_path, monkeypatch
):
    art = tmp_path / "art"
    sets = ["--set", "pf1.n_min=50", "--set", "pf1.n_max=100", "-q"]
    assert _invoke("pf1", tiny_building, "--out", art, *sets).exit_code == 0
    store = ArtefactStore(art)
    key = _records(art)["pf1/w1"]["key"]
    created = store.lookup("pf1", key).created
    published = art / "trajectories" / "tiny" / "F1" / "w1.parquet"
    pub_stat = published.stat().st_mtime_ns
    x0 = read_table(published)["x_m"].to_numpy()

    # identical output: nothing in the cache or the published tree changes
    r = _invoke("pf1", tiny_building, "--out", art, "--force", "steps", *sets)
    assert r.exit_code == 0, r.output
    recs = _records(art)
    assert recs["ingest/w1"]["status"] == "cached" and "forced" not in recs["ingest/w1"]
    assert {recs[f"{s}/w1"]["forced"] for s in ("steps", "pf1")} == {"identical"}
    assert recs["pf1/w1"]["status"] == "ok" and recs["pf1/w1"]["key"] == key
    assert store.lookup("pf1", key).created == created  # the old entry stays in place
    assert published.stat().st_mtime_ns == pub_stat
    assert "damaged" not in r.output
    assert json.loads((art / "run.json").read_text())["force"] == ["steps"]

    # the stage's code changes without a STAGE_VERSION bump: --force replaces the entry
    # under the same key and re-publishes
    monkeypatch.setitem(
        registry.STAGES,
        "pf1",
        dataclasses.replace(registry.STAGES["pf1"], fn=_shifted(registry.STAGES["pf1"].fn)),
    )
    r = _invoke("pf1", tiny_building, "--out", art, "--force", "pf1", *sets)
    assert r.exit_code == 0, r.output
    rec = _records(art)["pf1/w1"]
    assert rec["forced"] == "changed" and "STAGE_VERSION" in " ".join(rec["warnings"])
    assert _records(art)["steps/w1"]["status"] == "cached"  # upstream of the forced stage
    assert store.lookup("pf1", key).created > created
    assert read_table(published)["x_m"].to_numpy() == pytest.approx(x0 + 1.0)
    # a plain rerun trusts the new entry and its published copy, without warnings
    r = _invoke("pf1", tiny_building, "--out", art, *sets)
    assert r.exit_code == 0 and "damaged" not in r.output
    assert set(t["status"] for t in _records(art).values()) == {"cached"}
    assert not any(t.get("warnings") for t in _records(art).values())


def test_version():
    r = _invoke("--version")
    assert r.exit_code == 0 and r.output.strip() == f"pfsurvey {__version__}"


def test_config_prints_toml_that_loads_back(tmp_path):
    cfg_file = tmp_path / "mine.toml"
    cfg_file.write_text('[pf1]\nn_min = 700\n[steps]\nheading_source = "compass"\n')
    sets = [
        "pf2.parallel_room_radius_m=12.5",
        'pf2.ablations="noclosures,nostraight"',
        "steps.gyro_bias_at_rest=false",
    ]
    r = _invoke("config", "--config", cfg_file, *[a for s in sets for a in ("--set", s)])
    assert r.exit_code == 0, r.output
    printed = tmp_path / "printed.toml"
    printed.write_text(r.output)
    want = load_config([cfg_file], sets)
    assert load_config([printed]) == want != Config()
    assert tomllib.loads(r.output)["pf1"]["n_min"] == 700
    assert "n_min = 700  # default: 504" in r.output
    # the defaults, inf included, come back as themselves
    r = _invoke("config")
    printed.write_text(r.output)
    assert load_config([printed]) == Config()
    assert "parallel_room_radius_m = inf" in r.output
    r = _invoke("config", "--set", "pf1.nope=1")
    assert r.exit_code == 2 and "unknown key pf1.nope" in r.output
