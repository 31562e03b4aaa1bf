"""The Dask graph over buildings, floors and walks, and its schedulers.

`run_pipeline` plans every task (cache keys first), settles the cached ones in the driver
without starting a scheduler, then builds a Dask graph of the rest: one node per task,
holding only a `TaskSpec` (paths and ids) and its dependencies' small result records.
Schedulers: ``sync`` (in-process, for debugging), ``threads``, ``processes`` and
``distributed`` (default: a `LocalCluster` of worker processes bound to 127.0.0.1, or an
existing scheduler given by ``address``). The graph builder knows nothing about particular
stages: they come from the registry.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import tempfile
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pfsurvey import __version__
from pfsurvey.compute.executor import SCHEDULERS, ClusterError, open_client  # noqa: F401 - re-exported
from pfsurvey.compute.forkserver import START_METHODS, start_worker_server  # noqa: F401 - re-exported
from pfsurvey.config import Config, config_json
from pfsurvey.files import json_text
from pfsurvey.io.building import atomic_write_bytes
from pfsurvey.pipeline.index import append_history, read_index, update_index
from pfsurvey.pipeline.lease import OutputError, live_leases, reader_lease  # noqa: F401
from pfsurvey.pipeline.plan import Plan, TaskSpec, check_bdirs, check_walks, make_plan
from pfsurvey.pipeline.publish import prune_published
from pfsurvey.pipeline.runner import Done, result_record, run_task
from pfsurvey.pipeline.store import MANIFEST, ArtefactStore

__all__ = ["run_pipeline", "RunResult", "SCHEDULERS"]

log = logging.getLogger("pfsurvey")


@dataclass
class RunResult:
    records: list[dict[str, Any]]
    run_json: Path
    elapsed_s: float
    counts: dict[str, int] = field(default_factory=dict)
    #: seconds spent planning, settling cached tasks, starting/stopping a cluster, executing
    phases: dict[str, float] = field(default_factory=dict)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.records if r["status"] == "failed"]

    @property
    def ok(self) -> bool:
        return not self.failed


def _settle_cached(plan: Plan, store: ArtefactStore) -> dict[str, dict[str, Any]]:
    """Result records of tasks whose artefact is complete in the cache (and whose
    upstream is settled too), computed in the driver. Publishing happens in `run_task`."""
    done: dict[str, dict[str, Any]] = {}
    for spec in plan.tasks:  # plan order is topological
        if spec.force or not all(d in done for d in spec.deps):
            continue
        m = store.lookup(spec.stage, spec.key)
        if m is None:
            continue
        done[spec.id] = run_task(spec, *[done[d] for d in spec.deps])
    return done


@dataclass(frozen=True)
class Unit:
    """One node of the Dask graph: a walk's chain of pending walk tasks (run back to back
    in one worker, each still cached on its own), or a single floor/building task.

    Fusing a walk's chain cuts the scheduler's per-task round trips by the number of walk
    stages; the chain is sequential anyway. ``ext`` are the ids of the dependencies outside
    the unit, in the order their sources are passed to `run_unit`.
    """

    key: str
    specs: tuple[TaskSpec, ...]
    ext: tuple[str, ...]


def make_units(todo: list[TaskSpec]) -> list[Unit]:
    """Group pending tasks into units, in a dependency-respecting order."""
    pending = {t.id for t in todo}
    chains: dict[tuple, list[TaskSpec]] = {}
    closed: set[tuple] = set()
    singles: list[TaskSpec] = []
    for t in todo:  # plan order is topological
        if t.walk is None:
            singles.append(t)
            continue
        wk = (t.building, t.walk)
        chain = chains.setdefault(wk, [])
        ids = {c.id for c in chain}
        if wk in closed or any(d in pending and d not in ids for d in t.deps):
            closed.add(wk)  # depends on pending work outside the walk: no fusion past here
            singles.append(t)
        else:
            chain.append(t)
    groups = [tuple(c) for c in chains.values() if c] + [(t,) for t in singles]
    unit_of = {sp.id: g[0].id for g in groups for sp in g}
    units = []
    for g in groups:
        ids = {sp.id for sp in g}
        ext = tuple(dict.fromkeys(d for sp in g for d in sp.deps if d not in ids))
        units.append(Unit(key=f"unit|{g[0].id}", specs=g, ext=ext))
    # order: a unit after every unit it depends on
    by_first = {u.specs[0].id: u for u in units}
    order, seen = [], set()

    def visit(u: Unit) -> None:
        if u.key in seen:
            return
        seen.add(u.key)
        for d in u.ext:
            if d in unit_of:
                visit(by_first[unit_of[d]])
        order.append(u)

    for u in units:
        visit(u)
    return order


def bottom_levels(units: list[Unit]) -> dict[str, int]:
    """Each unit's priority: its task count plus the longest chain of tasks that waits on it.

    Scheduling the longest remaining chains first keeps non-critical work (an earlier
    floor's map comparisons, say) for the end, where it fills the workers that would
    otherwise idle while the last floor's chain runs alone.
    """
    unit_of = {sp.id: u.key for u in units for sp in u.specs}
    children: dict[str, set[str]] = {u.key: set() for u in units}
    for u in units:
        for d in u.ext:
            if d in unit_of:
                children[unit_of[d]].add(u.key)
    level: dict[str, int] = {}
    for u in reversed(units):  # units are in dependency order: children come later
        level[u.key] = len(u.specs) + max((level[c] for c in children[u.key]), default=0)
    return level


def run_unit(unit: Unit, *sources: Any) -> dict[str, dict[str, Any]]:
    """Run a unit's tasks in order; ``sources`` give the records of ``unit.ext`` (a record,
    a `Done`, or another unit's result dict). Returns task id -> record."""
    known: dict[str, dict[str, Any]] = {}
    for dep_id, src in zip(unit.ext, sources):
        if isinstance(src, Done):
            known[dep_id] = src.record
        elif isinstance(src, dict) and "stage" in src:
            known[dep_id] = src
        else:
            known[dep_id] = src[dep_id]
    out: dict[str, dict[str, Any]] = {}
    for spec in unit.specs:
        out[spec.id] = run_task(spec, *[out.get(d) or known[d] for d in spec.deps])
        _tell_progress(spec.id, out[spec.id])
    return out


#: the dask event topic on which a worker reports each task of a unit as it finishes
PROGRESS_TOPIC = "pfsurvey-progress"
#: the record keys the progress display reads (`pfsurvey.pipeline.progress`)
PROGRESS_KEYS = ("stage", "building", "floor", "walk", "status", "elapsed_s", "error", "reason")


def _tell_progress(tid: str, rec: dict[str, Any]) -> None:
    """On a dask worker, publish the finished task's progress fields (`PROGRESS_TOPIC`), so
    the driver shows each stage as it ends rather than each unit; elsewhere nothing."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):  # not on a distributed worker
        return
    with contextlib.suppress(Exception):  # progress is best effort, never a task failure
        worker.log_event(PROGRESS_TOPIC, {"tid": tid} | {k: rec.get(k) for k in PROGRESS_KEYS})


class _Reported:
    """Which tasks the progress display has been told about (from events or results)."""

    def __init__(self, on_done: Callable[[dict], None]):
        self.on_done = on_done
        self.seen: set[str] = set()
        self.lock = threading.Lock()

    def tell(self, tid: str, rec: dict[str, Any]) -> None:
        with self.lock:
            if tid in self.seen:
                return
            self.seen.add(tid)
            self.on_done(rec)

    def event(self, event: Any) -> None:
        """A `PROGRESS_TOPIC` event: ``(time, message)``."""
        msg = event[1] if isinstance(event, tuple) else event
        if isinstance(msg, dict) and "tid" in msg:
            self.tell(msg["tid"], msg)


def _sources(unit: Unit, unit_of: dict[str, str], settled: dict[str, dict], ref):
    return [ref(unit_of[d]) if d in unit_of else Done(settled[d]) for d in unit.ext]


def _run_local(
    todo: list[TaskSpec],
    settled: dict[str, dict],
    scheduler: str,
    workers: int,
    on_done: Callable[[dict], None],
) -> dict[str, dict]:
    import dask
    from dask.callbacks import Callback

    units = make_units(todo)
    unit_of = {sp.id: u.key for u in units for sp in u.specs}
    # pending dependencies are referenced by unit key; settled ones enter as opaque literals
    dsk: dict[str, Any] = {
        u.key: (run_unit, u, *_sources(u, unit_of, settled, lambda k: k)) for u in units
    }

    class Progress(Callback):
        def _posttask(self, key, result, dsk_, state, worker_id):
            for rec in result.values():
                on_done(rec)

    get = {"sync": dask.get, "threads": dask.threaded.get, "processes": dask.multiprocessing.get}[
        scheduler
    ]
    kwargs = {} if scheduler == "sync" else {"num_workers": workers}
    keys = [u.key for u in units]
    with Progress():
        results = get(dsk, keys, **kwargs)
    return {tid: rec for res in results for tid, rec in res.items()}


def _run_distributed(
    todo: list[TaskSpec],
    settled: dict[str, dict],
    workers: int,
    address: str | None,
    on_done: Callable[[dict], None],
    phases: dict[str, float],
    method: str | None = None,
    dashboard: str | None = None,
) -> dict[str, dict]:
    """Run on the scheduler at ``address``, or on an own LocalCluster whose workers start
    with ``method`` (as resolved by `start_worker_server`; None: spawn)."""
    from distributed import as_completed

    with open_client(workers, address, dashboard or None, method, phases) as client:
        units = make_units(todo)
        unit_of = {sp.id: u.key for u in units for sp in u.specs}
        level = bottom_levels(units)
        futures: dict[str, Any] = {}
        for u in units:
            args = _sources(u, unit_of, settled, lambda k: futures[k])
            # retries cover a lost worker; run_unit itself never raises
            futures[u.key] = client.submit(
                run_unit,
                u,
                *args,
                key=f"{u.key}#{u.specs[0].key[:8]}",
                pure=False,
                retries=2,
                priority=level[u.key],
            )
        out: dict[str, dict] = {}
        reported = _Reported(on_done)
        with contextlib.suppress(Exception):  # an older scheduler: progress per unit only
            client.subscribe_topic(PROGRESS_TOPIC, reported.event)
        by_future = {f.key: u for u, f in zip(units, futures.values())}
        for fut in as_completed(list(futures.values())):
            u = by_future[fut.key]
            try:
                res = fut.result()
            except Exception as exc:  # worker died more often than retries allow
                res = {
                    sp.id: result_record(sp, "failed", 0.0, f"worker lost: {exc}") for sp in u.specs
                }
            for tid, rec in res.items():
                out[tid] = rec
                reported.tell(tid, rec)
        return out


def run_pipeline(
    bdirs: Iterable[str | Path],
    art: str | Path,
    config: Config | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    address: str | None = None,
    stages: Iterable[str] | None = None,
    walks: Iterable[str] | None = None,
    progress=None,
    force: Iterable[str] | None = None,
) -> RunResult:
    """Run the pipeline over building directories into the artefact root.

    Parameters
    ----------
    bdirs : building directories (docs/contract.md)
    art : artefact root (any path every worker can reach)
    config : Config (default: the paper's parameters)
    scheduler : {"sync", "threads", "processes", "distributed"}; default from config.run
    workers : worker count for the parallel schedulers
    address : ``tcp://host:port`` of an existing dask.distributed scheduler (implies distributed)
    stages : run only these stages (and their upstream)
    walks : run walk stages for these walk ids only
    progress : object with ``start(plan_tasks)``, ``update(record)``, ``finish()``; see
        `pfsurvey.pipeline.progress`
    force : stages whose tasks are recomputed even when cached, with every task downstream
        of them in this run (`pfsurvey.pipeline.plan.make_plan`)

    Returns
    -------
    RunResult
        Every task's record, also written to ``<art>/run.json``.
    """
    t0 = time.perf_counter()
    config = config or Config()
    scheduler = scheduler or ("distributed" if address else config.run.scheduler)
    if scheduler not in SCHEDULERS:
        raise ValueError(f"unknown scheduler {scheduler!r} (choose from {', '.join(SCHEDULERS)})")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
    workers = workers or config.run.workers
    bdirs_list = list(bdirs)
    check_bdirs(bdirs_list)  # before any work and the earlier run's record (exit 2)
    art = Path(art)
    check_writable(art)
    with reader_lease(art, "run") as lease:
        return _run_leased(
            bdirs_list,
            art,
            config,
            scheduler,
            workers,
            address,
            stages,
            walks,
            progress,
            force,
            lease,
            t0,
        )


def _run_leased(
    bdirs_list,
    art,
    config,
    scheduler,
    workers,
    address,
    stages,
    walks,
    progress,
    force,
    lease,
    t0,
) -> RunResult:
    """`run_pipeline` once the run holds its lease on ``art`` (`pfsurvey.pipeline.lease`)."""
    store = ArtefactStore(art)
    store.clean_temp()
    plan = make_plan(bdirs_list, art, config, stages=stages, walks=walks, store=store, force=force)
    check_walks(plan, walks, bdirs_list)
    # The forkserver's imports (dask, distributed, pandas: ~1 s of CPU) overlap settling
    # the cached tasks; a run that finds every artefact in the cache starts none.
    own_cluster = scheduler == "distributed" and not address
    method = (
        start_worker_server(config.run.start_method)
        if own_cluster and _may_need_workers(plan, store)
        else None
    )
    phases = {"plan_s": time.perf_counter() - t0}
    if progress is not None:
        progress.start(plan.tasks)
    settled = _settle_cached(plan, store)
    phases["settle_s"] = time.perf_counter() - t0 - phases["plan_s"]
    if progress is not None:
        for r in settled.values():
            progress.update(r)
    todo = [t for t in plan.tasks if t.id not in settled]
    on_done = progress.update if progress is not None else (lambda r: None)
    t_exec = time.perf_counter()
    if todo:
        if own_cluster and method is None:  # a cached artefact turned out damaged
            method = start_worker_server(config.run.start_method)
        if scheduler == "distributed":
            fresh = _run_distributed(
                todo, settled, workers, address, on_done, phases, method, config.run.dashboard
            )
        else:
            fresh = _run_local(todo, settled, scheduler, workers, on_done)
    else:
        fresh = {}
    phases["execute_s"] = time.perf_counter() - t_exec
    if progress is not None:
        progress.finish()
    records = plan.failures + [settled.get(t.id) or fresh[t.id] for t in plan.tasks]
    elapsed = time.perf_counter() - t0
    counts: dict[str, int] = {}
    for r in records:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    run_json = art / "run.json"
    doc = {
        "version": __version__,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "scheduler": scheduler,
        "workers": workers,
        "elapsed_s": round(elapsed, 3),
        "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "counts": counts,
        "phases_s": {k: round(v, 3) for k, v in phases.items()},
        "bdirs": [str(Path(b).resolve()) for b in bdirs_list],
        "stages": list(stages) if stages else None,
        "walks": list(walks) if walks else None,
        "force": sorted(force) if force else None,
        "config": config_json(config),  # inf as "inf": strict JSON (docs/contract.md)
        "tasks": records,
    }
    atomic_write_bytes(run_json, json_text(doc, indent=1, default=str).encode())
    update_index(art, plan, records, doc)
    append_history(art, doc)
    if not live_leases(art, exclude=lease):  # alone: no other run publishing right now
        try:
            prune_published(art, read_index(art, buildings=plan.buildings))
        except OSError as exc:  # the outputs are written; gc tries again
            log.warning("published files of walks no longer indexed not removed: %s", exc)
    return RunResult(
        records=records, run_json=run_json, elapsed_s=elapsed, counts=counts, phases=phases
    )


def _may_need_workers(plan: Plan, store: ArtefactStore) -> bool:
    """False when every task has a manifest in the cache and none is forced (a ``stat``
    each; `_settle_cached` then checks the artefacts themselves)."""
    return any(
        t.force or not (store.dir_for(t.stage, t.key) / MANIFEST).exists() for t in plan.tasks
    )


def check_writable(art: Path) -> None:
    """Create ``art`` (and its cache) if needed and write a probe file there.

    Raises
    ------
    OutputError
        One line naming the folder, for a read-only or full disk, a path through a file,
        missing permissions.
    """
    probe_dir = art / "cache"
    try:
        probe_dir.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-probe-", dir=probe_dir)
        try:
            os.write(fd, b"ok")
        finally:
            os.close(fd)
            os.unlink(probe)
    except OSError as exc:
        where = exc.filename or art
        raise OutputError(
            f"{where}: cannot write the artefact folder ({exc.strerror or exc})"
        ) from None
