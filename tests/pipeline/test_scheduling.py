"""Scheduling on an own LocalCluster: priorities, the forkserver, workers' environment."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from pfsurvey.compute.forkserver import start_worker_server
from pfsurvey.config import Config
from pfsurvey.pipeline.graph import bottom_levels, make_units, run_pipeline
from pfsurvey.pipeline.plan import make_plan

PLUGINS = Path(__file__).resolve().parents[1] / "plugins"

#: the shell's setting, read before any test here starts a forkserver or a nanny
SHELL_MALLOC_TRIM = os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_bottom_levels_run_walk_chains_first_and_building_tasks_last(tiny_building, tmp_path):
    plan = make_plan([tiny_building], tmp_path / "art", Config())
    units = make_units(plan.tasks)
    level = bottom_levels(units)
    walk_units = [u for u in units if u.specs[0].walk is not None]
    floor_units = [u for u in units if u.specs[0].walk is None and u.specs[0].floor is not None]
    building_units = [u for u in units if u.specs[0].floor is None]
    assert walk_units and floor_units and building_units
    assert min(level[u.key] for u in walk_units) > max(level[u.key] for u in floor_units)
    # a unit nothing waits on has its own task count; others exceed every unit waiting on them
    unit_of = {sp.id: u.key for u in units for sp in u.specs}
    for u in units:
        waiting = [v for v in units if any(unit_of.get(d) == u.key for d in v.ext)]
        if not waiting:
            assert level[u.key] == len(u.specs)
        for v in waiting:
            assert level[u.key] >= level[v.key] + len(u.specs)


def test_worker_start_method_validation_and_sys_path_fallback(monkeypatch):
    with pytest.raises(ValueError, match="start method 'fork'"):
        start_worker_server("fork")
    assert start_worker_server("spawn") == "spawn"
    first = start_worker_server("forkserver")
    if first != "forkserver":  # no forkserver on this platform, or the path changed before
        pytest.skip(f"forkserver not usable here ({first})")
    monkeypatch.syspath_prepend(str(PLUGINS / "not-there"))
    # forked workers could not import from a path added after their server started
    assert start_worker_server("forkserver") == "spawn"


def test_own_local_cluster_runs_a_plugin_stage_in_worker_processes(
    tiny_building, tmp_path, monkeypatch
):
    monkeypatch.setenv("PFSURVEY_STAGE_MODULES", "slow_stage")
    monkeypatch.setenv("SLOWTOY_S", "0.05")
    monkeypatch.syspath_prepend(str(PLUGINS))
    art = tmp_path / "art"
    res = run_pipeline([tiny_building], art, scheduler="distributed", workers=2, stages=["slowtoy"])
    assert res.ok and {r["status"] for r in res.records} == {"ok"}
    assert all(r["pid"] != os.getpid() for r in res.records)
    doc = json.loads((art / "run.json").read_text())
    assert {"plan_s", "cluster_start_s", "cluster_stop_s", "execute_s"} <= set(doc["phases_s"])
    assert all(isinstance(r["started"], float) for r in doc["tasks"])
    # cpu_s is the worker's CPU time, not its wall time: a task that sleeps uses less
    assert all(0.0 <= r["cpu_s"] < r["elapsed_s"] for r in doc["tasks"] if r["stage"] == "slowtoy")
    store_dirs = list((art / "cache" / "slowtoy").glob("*/*"))
    assert len(store_dirs) == sum(r["stage"] == "slowtoy" for r in res.records) == 2
    # the nanny's pre-spawn environment less dask's malloc trimming, which pins glibc's
    # mmap threshold at 128 KiB (worker_pre_spawn_environ): only the shell's own setting
    for d in store_dirs:
        notes = json.loads((d / "manifest.json").read_text())["notes"]
        assert notes["env_OMP_NUM_THREADS"] == "1"
        assert notes["env_MALLOC_TRIM_THRESHOLD_"] == SHELL_MALLOC_TRIM
        assert notes["dask_profile"] is False  # no dashboard: no stack sampling either
    assert os.environ.get("MALLOC_TRIM_THRESHOLD_") == SHELL_MALLOC_TRIM  # nor the driver


def test_a_forkserver_that_fails_to_start_falls_back_to_spawn(monkeypatch):
    from multiprocessing import forkserver

    from pfsurvey.compute import forkserver as server

    def broken():
        raise OSError("no space left for the forkserver socket")

    monkeypatch.setattr(server, "_server_sys_path", None)
    monkeypatch.setattr(forkserver, "ensure_running", broken)
    if server._worker_start_method("forkserver") != "forkserver":
        pytest.skip("no forkserver on this platform")
    assert start_worker_server("forkserver") == "spawn"
    assert server._server_sys_path is None  # tried again next time
