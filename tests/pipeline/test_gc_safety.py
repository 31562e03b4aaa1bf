"""gc under an adversary (issue 24): it never follows a link, never deletes what an
unreadable index cannot prove dead, never races a run (leases), and keeps the published
tree a mirror of the index; killed reports' temp folders are cleared."""

from __future__ import annotations

import json
import os
import subprocess
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
from bldfixtures import make_building
from typer.testing import CliRunner

from pfsurvey.cli import app
from pfsurvey.config import load_config
from pfsurvey.pipeline import registry
from pfsurvey.pipeline.gc import collect_garbage
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.index import BadIndexError
from pfsurvey.pipeline.lease import LEASES, RootBusy, acquire, live_leases
from pfsurvey.pipeline.registry import TRAJECTORIES, stage
from pfsurvey.pipeline.status import artefact_status
from pfsurvey.pipeline.store import ArtefactStore

DURING: list = []  # what the toy floor stage saw when it ran gc mid-run


@pytest.fixture
def toy(monkeypatch):
    """The real ingest, a toy published trajectory ``track`` and a floor stage that may
    run gc in the middle of the run (``DURING``)."""
    real = dict(registry.load_all_stages())
    monkeypatch.setattr(registry, "STAGES", {"ingest": real["ingest"]})
    monkeypatch.setattr(registry, "STAGE_MODULES", ())

    @stage(
        "track", version=1, scope="walk", inputs=("ingest",), config="steps", publish=TRAJECTORIES
    )
    def track(ctx, cfg):
        tr = ctx.read("ingest", "truth")
        y = tr["y_m"] + cfg.step_length_m
        return {
            "track": pd.DataFrame(
                {"t_ms": tr["t_ms"], "x_m": tr["x_m"], "y_m": y, "heading_rad": 0.0}
            )
        }

    @stage("floor_count", version=1, scope="floor", inputs=("track",), config="gpmap")
    def floor_count(ctx, cfg):
        if DURING and DURING[0] == "gc":
            try:
                collect_garbage(ctx.refs("track")[0].path.parents[3])
                DURING.append("gc ran")
            except RootBusy as exc:
                DURING.append(str(exc))
        return {"floor_count": pd.DataFrame({"walks": [len(ctx.refs("track"))]})}

    DURING.clear()
    yield
    DURING.clear()


def _built(tmp_path: Path, walks=("w1", "w2")) -> tuple[Path, Path]:
    bdir = tmp_path / "bld"
    make_building(bdir, walks=walks, bid="alpha")
    art = tmp_path / "art"
    # an earlier config leaves dead entries behind, then the current run
    run_pipeline(
        [bdir], art, scheduler="sync", config=load_config(sets=["steps.step_length_m=0.5"])
    )
    run_pipeline([bdir], art, scheduler="sync")
    return bdir, art


def _entries(art: Path) -> set[Path]:
    return {p.parent for p in (art / "cache").glob("*/*/*/manifest.json")}


def _all_cached(art: Path) -> bool:
    return {t["state"] for t in artefact_status(art)} == {"cached"}


def _dead_pid() -> int:
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


def test_gc_never_follows_a_link_out_of_the_root(tmp_path, toy):
    _, art = _built(tmp_path)
    outside = tmp_path / "outside"
    (outside / "ab" / "k").mkdir(parents=True)
    (outside / "ab" / "k" / "precious.txt").write_text("keep me")
    (outside / "loose").write_text("x")
    for d in (outside / "ab" / "k", outside / "ab", outside):
        os.utime(d, (1, 1))  # older than the index: gc's mtime rule does not keep them
    os.symlink(outside, art / "cache" / "evil")  # a stage folder that is a link
    os.symlink(outside, art / "cache" / "track" / "zz")  # a shard folder that is a link
    shard = next((art / "cache" / "track").glob("??"))
    os.symlink(outside / "ab" / "k", shard / ("f" * 32))  # an entry that is a link
    before = _entries(art)
    res = collect_garbage(art)
    assert (outside / "ab" / "k" / "precious.txt").read_text() == "keep me"
    assert (outside / "loose").exists()
    assert {art / "cache" / "evil", art / "cache" / "track" / "zz", shard / ("f" * 32)} <= set(
        res.links
    )
    assert all(os.path.islink(p) for p in res.links)  # the links themselves are left alone
    assert res.removed and set(res.removed) < before  # the dead entries still go
    assert _all_cached(art)
    r = CliRunner().invoke(app, ["gc", str(art)])
    assert r.exit_code == 0 and "is a symbolic link: not followed" in r.output


def test_a_link_loop_in_the_cache_costs_no_live_shard(tmp_path, toy):
    _, art = _built(tmp_path)
    os.symlink(".", art / "cache" / "track" / "loop")
    os.symlink("..", art / "cache" / "loop2")
    live = {p for p in _entries(art)}
    collect_garbage(art)
    assert _all_cached(art)
    assert all(p.exists() for p in live if p.parent.parent.name == "ingest")
    assert os.path.islink(art / "cache" / "track" / "loop")


def test_cache_temp_cleaning_never_goes_through_a_link(tmp_path):
    outside = tmp_path / "outside" / "ab" / ".tmp-old"
    outside.mkdir(parents=True)
    os.utime(outside, (0, 0))
    store = ArtefactStore(tmp_path / "art")
    os.symlink(tmp_path / "outside", store.cache / "pf1")
    assert store.clean_temp() == 0 and outside.exists()


@pytest.mark.parametrize("damage", ["truncate", "not_an_entry", "run_json", "copy"])
def test_an_unreadable_index_makes_gc_refuse_and_remove_nothing(tmp_path, toy, damage):
    _, art = _built(tmp_path)
    idx = art / "index" / "alpha.json"
    bad = idx
    if damage == "truncate":
        idx.write_bytes(idx.read_bytes()[:200])
    elif damage == "not_an_entry":
        idx.write_text(json.dumps({"building": "alpha", "tasks": [{"key": "x"}]}))
    elif damage == "copy":  # a second file claiming the building would hide one's keys
        bad = art / "index" / "alpha-old.json"
        bad.write_bytes(idx.read_bytes())
    else:
        bad = art / "run.json"
        bad.write_bytes(bad.read_bytes()[:100])
    before = _entries(art)
    with pytest.raises(BadIndexError, match=str(bad)):
        collect_garbage(art)
    r = CliRunner().invoke(app, ["gc", str(art)])
    assert r.exit_code == 2 and str(bad) in r.output
    assert len(r.output.strip().splitlines()) == 1
    assert _entries(art) == before
    assert list((art / "trajectories").rglob("*.parquet"))  # nothing unpublished either


def test_gc_refuses_while_a_run_holds_its_lease(tmp_path, toy):
    _, art = _built(tmp_path)
    before = _entries(art)
    lease = acquire(art, "run")
    try:
        with pytest.raises(RootBusy, match=f"pid {os.getpid()}"):
            collect_garbage(art)
        r = CliRunner().invoke(app, ["gc", str(art)])
        assert r.exit_code == 2 and "run (pid" in r.output
        assert len(r.output.strip().splitlines()) == 1
        assert _entries(art) == before
    finally:
        lease.release()
    assert collect_garbage(art).removed  # once the run is over
    assert not list((art / LEASES).glob("*.json"))  # gc released its own lease


def test_gc_started_inside_a_run_is_refused_and_the_run_completes(tmp_path, toy):
    bdir, art = _built(tmp_path)
    DURING.append("gc")
    res = run_pipeline([bdir], art, scheduler="sync", config=load_config(sets=["gpmap.grid_m=0.7"]))
    assert res.ok
    assert len(DURING) == 2 and "in use by run" in DURING[1], DURING


def test_a_stale_lease_of_a_gone_process_is_cleared(tmp_path, toy):
    _, art = _built(tmp_path)
    lease = acquire(art, "run")
    doc = json.loads(lease.path.read_bytes())
    doc["pid"] = _dead_pid()
    lease.path.write_text(json.dumps(doc))
    reused = acquire(art, "report")  # a live pid that started later than its lease says
    doc = json.loads(reused.path.read_bytes())
    doc["proc"] = "linux:1" if doc["proc"].startswith("linux:") else "psutil:1.00"
    reused.path.write_text(json.dumps(doc))
    assert collect_garbage(art).removed
    assert not lease.path.exists() and not reused.path.exists()


def test_a_run_waits_for_a_gc_in_progress(tmp_path, toy):
    bdir, art = _built(tmp_path)
    held = acquire(art, "gc")
    threading.Timer(0.6, held.release).start()
    t0 = time.monotonic()
    res = run_pipeline([bdir], art, scheduler="sync")
    assert res.ok and time.monotonic() - t0 >= 0.5
    assert not live_leases(art)


def test_the_published_tree_follows_the_index(tmp_path, toy):
    bdir, art = _built(tmp_path)
    pub = art / "trajectories" / "alpha" / "F1"
    assert {p.name for p in pub.iterdir()} == {"w1.parquet", "w2.parquet"}
    make_building(bdir, walks=("w1",), bid="alpha")  # w2 removed from building.toml
    run_pipeline([bdir], art, scheduler="sync")
    assert {p.name for p in pub.iterdir()} == {"w1.parquet"}
    # a file of a walk no index holds (an older version's leftover): gc removes it
    (pub / "w9.parquet").write_bytes((pub / "w1.parquet").read_bytes())
    (art / "trajectories" / "alpha" / "F9").mkdir()
    (art / "trajectories" / "alpha" / "F9" / "w1.parquet").write_bytes(b"x")
    outside = tmp_path / "outside.parquet"
    outside.write_bytes(b"keep")
    os.symlink(outside, pub / "w8.parquet")
    dry = collect_garbage(art, dry_run=True)
    assert set(dry.unpublished) == {pub / "w9.parquet", art / "trajectories/alpha/F9/w1.parquet"}
    assert (pub / "w9.parquet").exists()
    res = collect_garbage(art)
    assert set(res.unpublished) == set(dry.unpublished)
    assert not (pub / "w9.parquet").exists() and not (art / "trajectories/alpha/F9").exists()
    assert os.path.islink(pub / "w8.parquet") and outside.read_bytes() == b"keep"
    assert pub / "w8.parquet" in res.links
    assert (pub / "w1.parquet").exists() and _all_cached(art)


def test_gc_clears_the_temp_folders_of_killed_reports_and_gcs(tmp_path, toy):
    import socket

    _, art = _built(tmp_path)
    dead = _dead_pid()
    gone = [
        art / f".report-tmp-{dead}",  # named before the host was added
        art / f".report-tmp-{dead}-{socket.gethostname()}",
        art / f".report-old-{dead}-{socket.gethostname()}",
    ]
    kept = [
        art / f".report-tmp-{os.getpid()}-{socket.gethostname()}",  # a live report's
        art / f".report-tmp-{dead}-another-host",  # cannot be checked from here
    ]
    for d in gone + kept:
        (d / "F1").mkdir(parents=True)
    shard = next((art / "cache" / "track").glob("??"))
    killed_gc = shard / ".gc-0123abcd-deadbeef"
    killed_gc.mkdir()
    res = collect_garbage(art)
    assert set(res.temps) == set(gone) | {killed_gc}
    assert not any(d.exists() for d in gone) and not killed_gc.exists()
    assert all(d.exists() for d in kept)


def test_a_building_of_no_walks_keeps_its_published_files(tmp_path, toy):
    bdir, art = _built(tmp_path)
    make_building(bdir, walks=(), bid="alpha")  # a building.toml gone wrong
    run_pipeline([bdir], art, scheduler="sync")
    collect_garbage(art)
    pub = art / "trajectories" / "alpha" / "F1"
    assert {p.name for p in pub.iterdir()} == {"w1.parquet", "w2.parquet"}
