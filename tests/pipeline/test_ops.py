"""Operations: resume after SIGKILL, concurrent runs, a real dask.distributed cluster."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from bldfixtures import make_building

from pfsurvey.pipeline.store import MANIFEST

PLUGINS = Path(__file__).resolve().parents[1] / "plugins"
WALKS = tuple(f"w{i}" for i in range(8))


def _env(**kw):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PLUGINS), env.get("PYTHONPATH", "")])
    env["PFSURVEY_STAGE_MODULES"] = "slow_stage"
    env.update(kw)
    return env


def _cmd(bdir, art, *extra):
    return [sys.executable, "-m", "pfsurvey", "slowtoy", str(bdir), "--out", str(art), "-q", *extra]


def _check_store(art: Path) -> int:
    """Every artefact dir is complete and readable; returns how many there are."""
    n = 0
    for mdir in (art / "cache").glob("*/*/*"):
        if mdir.name.startswith("."):
            continue  # temp dir of a killed run: never looked at by readers
        m = json.loads((mdir / MANIFEST).read_text())
        for t in m["tables"]:
            pd.read_parquet(mdir / f"{t}.parquet")
        n += 1
    return n


@pytest.fixture
def eight_walks(tmp_path):
    bdir = tmp_path / "b8"
    make_building(bdir, walks=WALKS)
    return bdir


@pytest.mark.parametrize("kill_after_manifests", [1, 5])
def test_resume_after_sigkill(eight_walks, tmp_path, kill_after_manifests):
    art = tmp_path / "art"
    proc = subprocess.Popen(
        _cmd(eight_walks, art, "--scheduler", "processes", "--workers", "2"),
        env=_env(),
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 60
    while time.time() < deadline:
        if len(list((art / "cache").glob("slowtoy/*/*/" + MANIFEST))) >= kill_after_manifests:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(list((art / "cache").glob("slowtoy/*/*/" + MANIFEST)))
    assert done_before < len(WALKS), "run finished before it could be killed"
    _check_store(art)
    r = subprocess.run(
        _cmd(eight_walks, art, "--scheduler", "sync"),
        env=_env(SLOWTOY_S="0.05"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads((art / "run.json").read_text())
    st = [t for t in doc["tasks"] if t["stage"] == "slowtoy"]
    assert sum(t["status"] == "cached" for t in st) == done_before
    assert sum(t["status"] == "ok" for t in st) == len(WALKS) - done_before
    assert _check_store(art) == 2 * len(WALKS)


def test_two_concurrent_runs_do_not_corrupt_or_duplicate(eight_walks, tmp_path):
    art = tmp_path / "art"
    procs = [
        subprocess.Popen(
            _cmd(eight_walks, art, "--scheduler", "threads", "--workers", "2"),
            env=_env(SLOWTOY_S="0.1"),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    assert _check_store(art) == 2 * len(WALKS)  # one artefact per task, not two
    assert not [d for d in (art / "cache").glob("*/*/.*")]  # no temp dir left over
    r = subprocess.run(
        _cmd(eight_walks, art, "--scheduler", "sync"),
        env=_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0 and "cached 16" in r.stderr


def test_real_distributed_scheduler_with_two_workers(tiny_building, tmp_path):
    from pfsurvey.pipeline.graph import run_pipeline

    sfile = tmp_path / "scheduler.json"
    env = _env()
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(sfile),
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        deadline = time.time() + 60
        while not sfile.exists() and time.time() < deadline:
            time.sleep(0.1)
        address = json.loads(sfile.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "distributed.cli.dask_worker",
                        "--scheduler-file",
                        str(sfile),
                        "--nthreads",
                        "1",
                        "--no-dashboard",
                    ],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        from distributed import Client

        with Client(address, timeout="60s") as c:
            c.wait_for_workers(2, timeout=60)
        os.environ["PFSURVEY_STAGE_MODULES"] = "slow_stage"
        sys.path.insert(0, str(PLUGINS))
        try:
            res = run_pipeline(
                [tiny_building], tmp_path / "art", address=address, stages=["slowtoy"]
            )
        finally:
            del os.environ["PFSURVEY_STAGE_MODULES"]
            sys.path.remove(str(PLUGINS))
        assert res.ok and {r["status"] for r in res.records} == {"ok"}
        assert len(res.records) == 4
        doc = json.loads((tmp_path / "art" / "run.json").read_text())
        assert doc["scheduler"] == "distributed"
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
