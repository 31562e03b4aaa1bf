"""Where work runs: the dask client of `run`, and a job map for work outside the graph.

`open_client` starts (or reaches) the dask.distributed scheduler that ``run --scheduler
distributed`` and ``--address`` use; `pfsurvey.pipeline.graph` submits its graph to it.
`map_jobs` runs independent jobs (one per walk of an ILC20 import, say) on the same kinds
of executor: ``sync`` (in-process), ``threads``, ``processes`` (forked workers) or
``distributed`` (an own LocalCluster, or the scheduler at ``address``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from pfsurvey.compute.forkserver import NOT_PRE_SPAWNED, start_worker_server
from pfsurvey.errors import PFSurveyError

__all__ = [
    "ClusterError",
    "open_client",
    "map_jobs",
    "check_executor",
    "quiet_loggers",
    "SCHEDULERS",
    "SHUTDOWN_LOGGERS",
]

#: what an own cluster's shutdown logs as a warning on success: the scheduler's "Removing
#: worker ... lose already computed task(s)" (results the run has already gathered) and
#: the nannies' and workers' closing chatter
SHUTDOWN_LOGGERS = ("distributed.scheduler", "distributed.nanny", "distributed.worker")

log = logging.getLogger("pfsurvey")

SCHEDULERS = ("sync", "threads", "processes", "distributed")


class ClusterError(PFSurveyError):
    """The dask cluster could not be started or reached (exit 2, before any work)."""


@contextlib.contextmanager
def quiet_loggers(names: Sequence[str], level: int = logging.ERROR) -> Iterator[None]:
    """Raise the loggers ``names`` to ``level`` for the block, then restore their levels."""
    loggers = [logging.getLogger(n) for n in names]
    before = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(max(level, lg.getEffectiveLevel()))
    try:
        yield
    finally:
        for lg, lv in zip(loggers, before, strict=True):
            lg.setLevel(lv)


def _worker_env() -> dict[str, str]:
    """Variables a worker must see as they are now (a forked worker has the server's)."""
    return {k: v for k, v in os.environ.items() if k.startswith(("PFSURVEY_", "NUMBA_"))}


@contextlib.contextmanager
def open_client(
    workers: int,
    address: str | None = None,
    dashboard: str | None = None,
    method: str | None = None,
    phases: dict[str, float] | None = None,
) -> Iterator[Any]:
    """A dask.distributed ``Client``: on the scheduler at ``address``, or on an own cluster.

    Parameters
    ----------
    workers : int
        Worker processes of an own `LocalCluster` (one thread each, bound to 127.0.0.1).
    address : str, optional
        ``tcp://host:port`` of a running scheduler; the client connects and closes, the
        cluster stays.
    dashboard : str, optional
        Dashboard address of an own cluster (None: no dashboard, and the workers run
        without dask's statistical profiler, which samples the task's stack every 10 ms:
        3-11 % of a pf1 task's CPU, issue 25).
    method : str, optional
        Start method of an own cluster's workers (as resolved by
        `pfsurvey.compute.forkserver.start_worker_server`); None: spawn.
    phases : dict, optional
        Receives ``cluster_start_s`` and, for an own cluster, ``cluster_stop_s`` (s).

    Raises
    ------
    ClusterError
        One line, when the cluster cannot be started or the scheduler reached.
    """
    import dask
    from distributed import Client, LocalCluster

    phases = phases if phases is not None else {}
    t0 = time.perf_counter()
    cluster = None
    with contextlib.ExitStack() as stack:
        if not address:  # the nanny reads these whenever it (re)starts a worker
            own: dict[str, str | bool | None] = {
                "distributed.worker.multiprocessing-method": method or "spawn"
            }
            # what a spawned worker must not get either (forked ones never see the nanny's)
            own.update({f"distributed.nanny.pre-spawn-environ.{k}": None for k in NOT_PRE_SPAWNED})
            if not dashboard:  # the statistical profiler's samples only show on a dashboard
                own["distributed.worker.profile.enabled"] = False
            stack.enter_context(dask.config.set(own))
        try:
            if address:
                client = Client(address, timeout="30s")
            else:
                cluster = LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=dashboard,
                    # without a dashboard the scheduler still serves its HTTP routes, on
                    # 8787 unless told otherwise (dask/distributed#8136): a second cluster
                    # on the box then warns "Port 8787 is already in use"; any free port
                    scheduler_kwargs=None if dashboard else {"dashboard_address": ":0"},
                    silence_logs=logging.ERROR,
                    env=_worker_env(),
                )
                client = Client(cluster)
        except Exception as exc:  # noqa: BLE001 - one line for the user, not a traceback
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close()
            where = f"the dask scheduler at {address}" if address else "a local dask cluster"
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            raise ClusterError(f"cannot start {where}: {type(exc).__name__}: {first}") from None
        phases["cluster_start_s"] = time.perf_counter() - t0
        try:
            yield client
        finally:
            if cluster is not None:
                t1 = time.perf_counter()
                # our own cluster: shut scheduler and workers down together instead of the
                # nannies' one-by-one close, which waits seconds for busy worker processes
                with quiet_loggers(SHUTDOWN_LOGGERS):
                    client.shutdown()
                    cluster.close()
                phases["cluster_stop_s"] = time.perf_counter() - t1
            else:
                client.close()


def map_jobs(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    scheduler: str | None = None,
    workers: int | None = None,
    address: str | None = None,
    *,
    order: Sequence[int] | None = None,
    on_result: Callable[[int, Any], None] | None = None,
    warn: Callable[[str], None] | None = None,
    start_method: str = "forkserver",
) -> list[Any]:
    """Run ``fn(item)`` for every item on one of `run`'s kinds of executor.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled for processes and distributed workers);
        it should report failures in its result rather than raise.
    items : sequence
        One job each.
    scheduler : {"sync", "threads", "processes", "distributed"}, optional
        Default ``distributed`` with an ``address``, else ``processes``. ``processes``
        forks its workers (spawning would cost seconds of imports each) and works
        in-process instead when the caller already runs threads (fork is unsafe then).
    workers : int, optional
        Workers; default ``min(2, os.cpu_count())``. With one worker or one job (and no
        ``address``) the jobs run in-process.
    address : str, optional
        ``tcp://host:port`` of a running dask scheduler (implies ``distributed``).
    order : sequence of int, optional
        Submission order (indices into ``items``), e.g. the largest jobs first.
    on_result : callable(index, result), optional
        Called in this process as each job finishes.
    warn : callable(str), optional
        Told when a worker died and the jobs it left run in-process instead.
    start_method : {"forkserver", "spawn"}
        How an own LocalCluster starts its workers (``run.start_method``).

    Returns
    -------
    list
        The results in the order of ``items``.

    Raises
    ------
    ValueError
        For an unknown scheduler or a worker count below 1.
    ClusterError
        When the distributed cluster cannot be started or reached.
    """
    scheduler, n_workers = check_executor(scheduler, workers, address)
    items = list(items)
    order = list(order) if order is not None else list(range(len(items)))
    done: dict[int, Any] = {}

    def finish(i: int, res: Any) -> None:
        done[i] = res
        if on_result is not None:
            on_result(i, res)

    try:
        if scheduler == "distributed" and (address or _parallel(n_workers, len(items))):
            _map_distributed(fn, items, order, n_workers, address, start_method, finish)
        elif (pool := _local_pool(scheduler, n_workers, len(items))) is not None:
            with pool as ex:
                futs = {ex.submit(fn, items[i]): i for i in order}
                for fut in as_completed(futs):
                    finish(futs[fut], fut.result())
    except (BrokenProcessPool, _WorkerLost) as exc:  # a worker died (e.g. out of memory)
        if warn is not None:
            warn(
                f"worker process died ({exc}); running the remaining "
                f"{len(items) - len(done)} jobs in-process"
            )
    for i in order:
        if i not in done:
            finish(i, fn(items[i]))
    return [done[i] for i in range(len(items))]


def check_executor(
    scheduler: str | None, workers: int | None, address: str | None = None
) -> tuple[str, int]:
    """The scheduler and worker count `map_jobs` will use; ValueError when they are bad."""
    scheduler = scheduler or ("distributed" if address else "processes")
    if scheduler not in SCHEDULERS:
        raise ValueError(f"unknown scheduler {scheduler!r} (choose from {', '.join(SCHEDULERS)})")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
    return scheduler, workers if workers is not None else min(2, os.cpu_count() or 1)


class _WorkerLost(Exception):
    """A distributed job failed more often than its retries (its worker kept dying)."""


def _parallel(n_workers: int, n_jobs: int) -> bool:
    return n_workers > 1 and n_jobs > 1


def _local_pool(scheduler: str, n_workers: int, n_jobs: int):
    """A thread or forked-process pool for a local scheduler, or None to work in-process."""
    if scheduler == "threads" and _parallel(n_workers, n_jobs):
        return ThreadPoolExecutor(max_workers=n_workers)
    # fork is unsafe once the caller runs threads (e.g. inside Dask): then in-process
    if scheduler == "processes" and _parallel(n_workers, n_jobs) and threading.active_count() == 1:
        import multiprocessing

        return ProcessPoolExecutor(
            max_workers=n_workers, mp_context=multiprocessing.get_context("fork")
        )
    return None


@contextlib.contextmanager
def _env(name: str, value: str) -> Iterator[None]:
    """``os.environ[name] = value`` for the block."""
    saved = os.environ.get(name)
    os.environ[name] = value
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = saved


def _map_distributed(fn, items, order, n_workers, address, start_method, finish) -> None:
    from distributed import as_completed as dask_completed

    method = None
    if not address:
        # these jobs need none of the stages' imports: a server started here stays cold
        # (`pfsurvey.pipeline.preload`); one already running is used as it is
        with _env("PFSURVEY_NO_WARM", "1"):
            method = start_worker_server(start_method)
    with open_client(n_workers, address, method=method) as client:
        index, futures = {}, []
        for rank, i in enumerate(order):
            # retries cover a lost worker; the earliest submitted runs first
            fut = client.submit(fn, items[i], pure=False, retries=2, priority=len(order) - rank)
            index[fut.key] = i
            futures.append(fut)
        for fut in dask_completed(futures):
            try:
                res = fut.result()
            except Exception as exc:  # noqa: BLE001 - the worker died more than retries allow
                raise _WorkerLost(f"{type(exc).__name__}: {exc}") from None
            finish(index[fut.key], res)
