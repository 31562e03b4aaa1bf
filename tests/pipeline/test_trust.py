"""Results a user can trust (issue 13): no partial result cached as complete, damaged
artefacts caught and recomputed, bad values refused up front."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pfsurvey.pipeline import registry
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.publish import published_path
from pfsurvey.pipeline.registry import stage
from pfsurvey.pipeline.store import MANIFEST, ArtefactStore

FAIL: set[str] = set()  # walks whose toy pf1 fails (a transient failure: disk full, ...)


@pytest.fixture
def toy(monkeypatch):
    """ingest -> pf1 (walk) -> floor_toy (floor) -> bld_toy (building)."""
    import pfsurvey.tasks.ingest as ing

    monkeypatch.setattr(registry, "STAGES", {})
    monkeypatch.setattr(registry, "STAGE_MODULES", ())
    stage("ingest", version=1, scope="walk", inputs=(), config="ingest")(ing.ingest)

    @stage(
        "pf1",
        version=1,
        scope="walk",
        inputs=("ingest",),
        config="steps",
        publish=registry.TRAJECTORIES,
    )
    def toy_track(ctx, cfg):
        if ctx.walk in FAIL:
            raise OSError(28, "No space left on device (simulated)")
        t = ctx.read("ingest", "accel")["t_ms"].to_numpy()[::50]
        return {
            "pf1": pd.DataFrame(
                {"t_ms": t, "x_m": np.linspace(1, 2, t.size), "y_m": 2.5, "heading_rad": 0.0}
            )
        }

    @stage("floor_toy", version=1, scope="floor", inputs=("pf1",), config="gpmap")
    def toy_floor(ctx, cfg):
        return {"floor_toy": pd.DataFrame({"walk": [r.walk for r in ctx.refs("pf1")]})}

    @stage("bld_toy", version=1, scope="building", inputs=("floor_toy",), config="fingerprints")
    def toy_bld(ctx, cfg):
        return {"bld_toy": pd.concat([ctx.read("floor_toy", walk=None)])}

    FAIL.clear()
    yield
    FAIL.clear()


def _rec(res, stage_name):
    return next(r for r in res.records if r["stage"] == stage_name)


def _floor_walks(art, rec, name="floor_toy"):
    d = ArtefactStore(art).dir_for(name, rec["key"])
    return sorted(pd.read_parquet(d / f"{name}.parquet")["walk"])


# ---------------------------------------------------------------- 1. cache correctness


def test_floor_task_with_failed_upstream_is_not_cached_as_complete(tiny_building, tmp_path, toy):
    art = tmp_path / "art"
    FAIL.add("w2")
    r1 = run_pipeline([tiny_building], art, scheduler="sync")
    fl1, b1 = _rec(r1, "floor_toy"), _rec(r1, "bld_toy")
    assert fl1["status"] == "ok" and fl1["partial"] and fl1["missing_upstream"]
    assert b1["partial"]  # partial upstream: partial too
    assert _floor_walks(art, fl1) == ["w1"]
    # the same failure again: the partial result is reused (it records what it used)
    r2 = run_pipeline([tiny_building], art, scheduler="sync")
    assert _rec(r2, "floor_toy")["status"] == "cached"
    assert _rec(r2, "floor_toy")["key"] == fl1["key"]
    # the walk succeeds now (nothing in its inputs changed): floor and building recompute
    FAIL.clear()
    r3 = run_pipeline([tiny_building], art, scheduler="sync")
    fl3, b3 = _rec(r3, "floor_toy"), _rec(r3, "bld_toy")
    assert fl3["status"] == "ok" and not fl3.get("partial") and b3["status"] == "ok"
    assert _floor_walks(art, fl3) == ["w1", "w2"]
    assert sorted(
        pd.read_parquet(ArtefactStore(art).dir_for("bld_toy", b3["key"]) / "bld_toy.parquet")[
            "walk"
        ]
    ) == ["w1", "w2"]
    r4 = run_pipeline([tiny_building], art, scheduler="sync")
    assert {r["status"] for r in r4.records} == {"cached"}


# ---------------------------------------------------------------- 2. integrity


def _flip(path, pos=None, seed=0):
    data = bytearray(path.read_bytes())
    i = len(data) // 2 if pos is None else pos % len(data)
    data[i] ^= 0x01 << (seed % 8)
    path.write_bytes(bytes(data))


def _published(art):
    p = published_path(art, "trajectories", "tiny", "F1", "w1")
    return pd.read_parquet(p)


def test_damaged_cached_artefacts_are_recomputed_with_a_warning(
    tiny_building, tmp_path, toy, caplog
):
    art = tmp_path / "art"
    r1 = run_pipeline([tiny_building], art, scheduler="sync")
    clean = _published(art)
    pf1 = next(r for r in r1.records if r["stage"] == "pf1" and r["walk"] == "w1")
    f = ArtefactStore(art).dir_for("pf1", pf1["key"]) / "pf1.parquet"
    rng = np.random.default_rng(3)
    for i, how in enumerate(["flip", "truncate", "flip", "delete", "manifest"]):
        if how == "flip":
            _flip(f, int(rng.integers(1 << 30)), seed=i)
        elif how == "truncate":
            f.write_bytes(f.read_bytes()[:-7])
        elif how == "delete":
            f.unlink()
        else:
            _flip(f.parent / MANIFEST, int(rng.integers(1 << 30)), seed=i)
        caplog.clear()
        r = run_pipeline([tiny_building], art, scheduler="sync")
        again = next(x for x in r.records if x["id"] == pf1["id"])
        assert again["status"] == "ok", how  # recomputed, not read as good
        assert any(str(f.parent) in w and "damaged" in w for w in again["warnings"]), how
        assert "damaged" in caplog.text
        pd.testing.assert_frame_equal(_published(art), clean)
        assert all(x["status"] == "cached" for x in r.records if x["id"] != pf1["id"])
    # untouched files are trusted by their stat signature: no hashing on a no-op rerun
    import pfsurvey.pipeline.store as store_mod

    calls = []
    orig = store_mod.hash_file
    store_mod.hash_file = lambda p: calls.append(p) or orig(p)
    try:
        r = run_pipeline([tiny_building], art, scheduler="sync")
    finally:
        store_mod.hash_file = orig
    assert {x["status"] for x in r.records} == {"cached"} and calls == []


def test_damaged_published_files_are_republished(tiny_building, tmp_path, toy):
    art = tmp_path / "art"
    run_pipeline([tiny_building], art, scheduler="sync")
    clean = _published(art)
    p = published_path(art, "trajectories", "tiny", "F1", "w1")
    for how in ("magic", "flip", "truncate", "delete"):
        if how == "magic":
            p.write_bytes(b"XXXX" + p.read_bytes()[4:])
        elif how == "flip":
            _flip(p)
        elif how == "truncate":
            p.write_bytes(p.read_bytes()[:100])
        else:
            p.unlink()
        r = run_pipeline([tiny_building], art, scheduler="sync")
        assert r.ok and {x["status"] for x in r.records} == {"cached"}, how
        pd.testing.assert_frame_equal(_published(art), clean)
        if how != "delete":
            rec = next(x for x in r.records if x["stage"] == "pf1" and x["walk"] == "w1")
            assert any(str(p) in w for w in rec["warnings"]), how


def test_damaged_fingerprint_database_is_published_again(tmp_path):
    from pfsurvey.pipeline.fingerprint_db import publish_fingerprints, read_database

    t = {
        "maps": pd.DataFrame(
            {
                "floor": ["F1", "F2"],
                "x_m": [0.0, 1.0],
                "y_m": [0.0, 1.0],
                "bssid": ["a", "b"],
                "mean_dbm": [-50.0, -60.0],
                "var_db2": [4.0, 5.0],
            }
        ),
        "provenance": pd.DataFrame({"floor": ["F1", "F2"], "n_walks": [1, 2]}),
    }
    v1 = publish_fingerprints(tmp_path, "B", t, key="k1")
    clean = read_database(tmp_path)["maps"]
    assert publish_fingerprints(tmp_path, "B", t, key="k1") == v1  # intact: kept
    part = v1 / "maps" / "floor=F2" / "part-0.parquet"
    _flip(part)
    v2 = publish_fingerprints(tmp_path, "B", t, key="k1")
    assert v2 != v1
    pd.testing.assert_frame_equal(read_database(tmp_path)["maps"], clean)
    (v2 / "maps" / "floor=F1" / "part-0.parquet").unlink()
    v3 = publish_fingerprints(tmp_path, "B", t, key="k1")
    assert v3 != v2
    pd.testing.assert_frame_equal(read_database(tmp_path)["maps"], clean)


# ---------------------------------------------------------------- 7. any current directory


def test_distributed_run_from_a_folder_holding_another_pfsurvey(tiny_building, tmp_path):
    """Workers import the driver's pfsurvey, not ./pfsurvey (issue 13, case 7).

    The package is made importable the way an editable install does it (a finder after
    the path finder, here from a sitecustomize), and the run starts in the parent of a
    clone named ``pfsurvey``: for a process with the current directory on its path (the
    forkserver), ``./pfsurvey`` is then a namespace package that shadows the real one.
    """
    import os
    import subprocess
    import sys
    from pathlib import Path

    import pfsurvey

    root = Path(pfsurvey.__file__).resolve().parents[1]
    parent = tmp_path / "parent"
    (parent / "pfsurvey" / "pfsurvey").mkdir(parents=True)  # a clone named pfsurvey
    (parent / "pfsurvey" / "pfsurvey" / "__init__.py").write_text("raise ImportError('wrong')\n")
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(
        "import importlib.util, sys\n"
        "from importlib.machinery import PathFinder\n"
        "class _Editable:\n"
        "    @classmethod\n"
        "    def find_spec(cls, name, path=None, target=None):\n"
        "        if name != 'pfsurvey':\n"
        "            return None\n"
        "        return importlib.util.spec_from_file_location(\n"
        f"            'pfsurvey', {str(root / 'pfsurvey' / '__init__.py')!r},\n"
        f"            submodule_search_locations=[{str(root / 'pfsurvey')!r}])\n"
        "sys.meta_path.insert(sys.meta_path.index(PathFinder) + 1, _Editable)\n"
    )
    drv = tmp_path / "bin" / "drive.py"
    drv.parent.mkdir()
    drv.write_text(
        "import sys\nfrom pfsurvey.cli import main\n"
        "if __name__ == '__main__':\n    sys.exit(main())\n"
    )
    env = dict(os.environ, PYTHONPATH=str(site))
    env.pop("PYTHONSAFEPATH", None)
    art = tmp_path / "art"
    r = subprocess.run(
        [
            sys.executable,
            str(drv),
            "ingest",
            str(tiny_building),
            "--out",
            str(art),
            "--scheduler",
            "distributed",
            "--workers",
            "1",
            "-q",
        ],
        cwd=parent,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    doc = json.loads((art / "run.json").read_text())
    assert {t["status"] for t in doc["tasks"]} == {"ok"}


def test_a_cluster_that_cannot_start_gives_one_line_and_exit_2(
    tiny_building, tmp_path, monkeypatch
):
    import distributed
    from typer.testing import CliRunner

    from pfsurvey.cli import app

    def broken(*a, **k):
        raise RuntimeError("Nanny failed to start.\n(and 200 more lines)")

    monkeypatch.setattr(distributed, "LocalCluster", broken)
    art = tmp_path / "art"
    r = CliRunner().invoke(
        app, ["ingest", str(tiny_building), "--out", str(art), "--scheduler", "distributed", "-q"]
    )
    assert r.exit_code == 2, r.output
    assert (
        "cannot start a local dask cluster" in r.output and len(r.output.strip().splitlines()) == 1
    )
    assert not (art / "run.json").exists()


# ---------------------------------------------------------------- 8. filesystem, exit codes


def _cli(*args):
    from typer.testing import CliRunner

    from pfsurvey.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def test_walk_matching_nothing_and_missing_building_exit_2_keeping_run_json(
    tiny_building, tmp_path, toy
):
    art = tmp_path / "art"
    assert _cli("pf1", tiny_building, "--out", art, "-q").exit_code == 0
    before = (art / "run.json").read_bytes()
    r = _cli("pf1", tiny_building, "--out", art, "--walk", "nope", "-q")
    assert r.exit_code == 2 and "--walk 'nope'" in r.output and "no such walk" in r.output
    r = _cli("pf1", tmp_path / "missing", "--out", art, "-q")
    assert r.exit_code == 2 and str(tmp_path / "missing") in r.output and "not found" in r.output
    assert (art / "run.json").read_bytes() == before
    assert len(r.output.strip().splitlines()) == 1


def test_unwritable_output_folder_is_caught_before_work(tiny_building, tmp_path, toy, monkeypatch):
    f = tmp_path / "a-file"
    f.write_text("x")
    r = _cli("pf1", tiny_building, "--out", f / "art", "-q")
    assert r.exit_code == 2 and "cannot write the artefact folder" in r.output
    assert str(f) in r.output and len(r.output.strip().splitlines()) == 1
    # a read-only folder (simulated: the suite may run as root, which chmod does not stop)
    import errno
    import tempfile

    ro = tmp_path / "ro"
    real = tempfile.mkstemp

    def mkstemp(*a, dir=None, **k):
        if dir is not None and str(dir).startswith(str(ro)):
            raise OSError(errno.EROFS, "Read-only file system", str(dir))
        return real(*a, dir=dir, **k)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    r = _cli("pf1", tiny_building, "--out", ro, "-q")
    assert r.exit_code == 2 and "Read-only file system" in r.output and str(ro) in r.output
    assert not list(ro.glob("cache/*/*"))  # no work done


def test_disk_full_mid_run_fails_cleanly_and_a_rerun_completes(
    tiny_building, tmp_path, toy, monkeypatch
):
    import errno
    import os

    clean_art = tmp_path / "clean"
    run_pipeline([tiny_building], clean_art, scheduler="sync")
    art = tmp_path / "art"
    real = os.fsync

    def fsync(fd):  # the disk is full while PF1 writes (run.json, written last, fits again)
        if "/cache/pf1/" in os.readlink(f"/proc/self/fd/{fd}"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    res = run_pipeline([tiny_building], art, scheduler="sync")
    monkeypatch.setattr(os, "fsync", real)
    assert not res.ok
    errs = [r["error"] for r in res.failed if not r.get("upstream_failed")]
    assert errs and all("No space left on device" in e and str(art) in e for e in errs), errs
    # nothing partial visible: temp files and dirs removed, every manifest complete
    assert not [p for p in art.rglob("*") if p.name.startswith(".") and ".tmp" in p.name]
    for m in art.glob("cache/*/*/*/" + MANIFEST):
        assert ArtefactStore(art).lookup(m.parts[-4], m.parts[-2]) is not None
    r2 = run_pipeline([tiny_building], art, scheduler="sync")
    assert r2.ok
    for p in clean_art.glob("trajectories/**/*.parquet"):
        q = art / p.relative_to(clean_art)
        pd.testing.assert_frame_equal(pd.read_parquet(q), pd.read_parquet(p))


def test_disk_full_when_writing_run_json_is_one_line_exit_1(
    tiny_building, tmp_path, toy, monkeypatch
):
    import errno

    import pfsurvey.pipeline.graph as g

    real = g.atomic_write_bytes

    def full(path, data):
        if str(path).endswith("run.json"):
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, data)

    monkeypatch.setattr(g, "atomic_write_bytes", full)
    r = _cli("pf1", tiny_building, "--out", tmp_path / "art", "-q")
    assert r.exit_code == 1 and "run.json: No space left on device" in r.output
    assert len(r.output.strip().splitlines()) == 1


# ---------------------------------------------------------------- the invariant, a few faults


def test_published_tables_survive_random_faults(tiny_building, tmp_path, toy):
    """benchmarks/diagnostics/faults.py in small: after each fault and a rerun, every published table
    equals the clean run's (here: bit flips, truncations, deleted files and manifests)."""
    import os
    import random

    art = tmp_path / "art"
    run_pipeline([tiny_building], art, scheduler="sync")

    def tables():
        return {
            str(p.relative_to(art)): pd.read_parquet(p)
            for p in sorted(art.glob("trajectories/**/*.parquet"))
        }

    clean = tables()
    assert clean
    rng = random.Random(13)
    for i in range(16):
        pool = ["cache"] if i % 2 else ["trajectories"]
        files = sorted(
            p
            for top in pool
            for p in (art / top).rglob("*")
            if p.is_file() and not os.path.islink(p)
        )
        f = rng.choice(files)
        data = f.read_bytes()
        how = rng.choice(["flip", "truncate", "delete"])
        if how == "flip" and data:
            b = bytearray(data)
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
            f.write_bytes(bytes(b))
        elif how == "truncate":
            f.write_bytes(data[: rng.randrange(len(data) or 1)])
        else:
            f.unlink()
        res = run_pipeline([tiny_building], art, scheduler="sync")
        assert res.ok, (i, how, f, res.failed)
        got = tables()
        assert set(got) == set(clean), (i, how, f)
        for k in clean:
            pd.testing.assert_frame_equal(got[k], clean[k], obj=f"{k} after {how} {f}")


def test_a_copied_cache_is_hashed_once_then_trusted(tiny_building, tmp_path, toy):
    import shutil

    import pfsurvey.pipeline.store as store_mod

    art = tmp_path / "art"
    run_pipeline([tiny_building], art, scheduler="sync")
    moved = tmp_path / "moved"
    shutil.copytree(art, moved, symlinks=True)  # new inodes and ctimes: signatures differ
    calls = []
    orig = store_mod.hash_file
    store_mod.hash_file = lambda p: calls.append(p) or orig(p)
    try:
        r1 = run_pipeline([tiny_building], moved, scheduler="sync")
        n1 = len(calls)
        r2 = run_pipeline([tiny_building], moved, scheduler="sync")
    finally:
        store_mod.hash_file = orig
    for r in (r1, r2):
        assert {x["status"] for x in r.records} == {"cached"}
        assert not any("damaged" in w for x in r.records for w in x.get("warnings") or [])
    assert n1 > 0 and len(calls) == n1  # the second rerun hashes nothing
