"""map_jobs: the same results, in item order, on every kind of executor `run` has."""

from __future__ import annotations

import os
import threading

import pytest

from pfsurvey.compute.executor import map_jobs


def _square_and_pid(x: int) -> tuple[int, int]:
    return x * x, os.getpid()


@pytest.mark.parametrize("scheduler", ["sync", "threads", "processes"])
def test_results_in_item_order_whatever_the_submission_order(scheduler):
    # processes fork only while this process runs no other thread (fork is unsafe then)
    forks = scheduler == "processes" and threading.active_count() == 1
    seen = []
    got = map_jobs(
        _square_and_pid,
        list(range(6)),
        scheduler,
        workers=2,
        order=[5, 4, 3, 2, 1, 0],
        on_result=lambda i, r: seen.append(i),
    )
    assert [r for r, _ in got] == [x * x for x in range(6)]
    assert sorted(seen) == list(range(6))
    pids = {p for _, p in got}
    assert (pids != {os.getpid()}) == forks


def test_one_worker_or_one_job_runs_in_process():
    assert {p for _, p in map_jobs(_square_and_pid, [1, 2, 3], "processes", workers=1)} == {
        os.getpid()
    }
    assert map_jobs(_square_and_pid, [3], "processes", workers=2)[0] == (9, os.getpid())
    assert map_jobs(_square_and_pid, [], "threads") == []


def test_bad_scheduler_and_worker_count_are_refused():
    with pytest.raises(ValueError, match="unknown scheduler 'dask'"):
        map_jobs(_square_and_pid, [1], "dask")
    with pytest.raises(ValueError, match="workers"):
        map_jobs(_square_and_pid, [1], "threads", workers=0)
