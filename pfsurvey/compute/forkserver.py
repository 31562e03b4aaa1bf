"""The forkserver that forks ``run``'s and the importers' dask workers warm.

An own LocalCluster's workers fork from one server process that has imported dask and
pfsurvey's task runner once (`WORKER_PRELOAD`), so each starts without re-importing the
driver's ``__main__``. `pfsurvey.compute.executor` and `pfsurvey.pipeline.graph` both
start it through `start_worker_server`; it lives here, below both, so neither imports
the other (docs/architecture.md).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from pathlib import Path

__all__ = [
    "START_METHODS",
    "WORKER_PRELOAD",
    "FORKSERVER_PRELOAD",
    "NOT_PRE_SPAWNED",
    "start_worker_server",
    "worker_pre_spawn_environ",
]

log = logging.getLogger("pfsurvey")


START_METHODS = ("forkserver", "spawn")


def _worker_start_method(method: str) -> str:
    """The multiprocessing start method for an own LocalCluster's workers.

    ``forkserver`` (where the platform has it) forks every worker from one clean server
    process that has imported dask and pfsurvey's task runner once; the workers then start
    without re-importing the driver's ``__main__`` and exit in a fraction of a second (a
    forked child skips interpreter teardown). ``spawn`` starts a fresh interpreter each.
    """
    import multiprocessing

    if method not in START_METHODS:
        raise ValueError(
            f"run.start_method: unknown start method {method!r} "
            f"(choose from {', '.join(START_METHODS)})"
        )
    if method == "forkserver" and "forkserver" not in multiprocessing.get_all_start_methods():
        return "spawn"
    return method


#: what the forkserver imports before it forks workers; the last one calls
#: `pfsurvey.pipeline.warm.warm`. Module names only: nothing here imports the pipeline.
WORKER_PRELOAD = (
    "distributed",
    "numpy",
    "pandas",
    "pyarrow",
    "pfsurvey.pipeline.graph",
    "pfsurvey.pipeline.preload",
)

#: the same, as the list multiprocessing takes
FORKSERVER_PRELOAD = list(WORKER_PRELOAD)


_server_sys_path: list[str] | None = None

#: the nanny's pre-spawn variables our workers do not get (`worker_pre_spawn_environ`)
NOT_PRE_SPAWNED = ("MALLOC_TRIM_THRESHOLD_",)


def worker_pre_spawn_environ() -> dict[str, str]:
    """The nanny's pre-spawn environment (``distributed.nanny.pre-spawn-environ``) that an
    own cluster's workers start with, less `NOT_PRE_SPAWNED`.

    Dask sets ``MALLOC_TRIM_THRESHOLD_=65536`` so that a long-lived worker hands freed
    memory back to the OS. Setting it also turns off glibc's dynamic mmap threshold, which
    then stays at 128 KiB: every array above it (a 60,000-sample sensor column, a
    16,433-particle float64 array) is a fresh ``mmap``, page-faulted in and unmapped again.
    That made a worker's steps task cost 0.09-0.10 s of CPU against 0.05 s in one process,
    and its pf2 task a quarter more (issue 25). Our workers live for one run, so they keep
    glibc's defaults, as ``--scheduler sync`` does; a variable the driver's own environment
    sets still reaches them.
    """
    import dask
    import distributed  # noqa: F401 - registers the nanny's config

    cfg = dask.config.get("distributed.nanny.pre-spawn-environ") or {}
    return {k: str(v) for k, v in cfg.items() if v is not None and k not in NOT_PRE_SPAWNED}


def start_worker_server(start_method: str) -> str:
    """Start the forkserver now (idempotent), so that its imports overlap planning.

    The nanny's pre-spawn environment (one BLAS thread per worker; `worker_pre_spawn_environ`)
    goes into the server's environment first: forked workers inherit it, not the nanny's.

    Returns
    -------
    str
        The start method to use: ``spawn`` where the platform has no forkserver, where it
        fails to start, or where ``sys.path`` changed since this process started its server
        (forked workers would not find modules on the new path).
    """
    global _server_sys_path
    method = _worker_start_method(start_method)
    if method != "forkserver":
        return method
    if _server_sys_path is not None:
        return method if _server_sys_path == sys.path else "spawn"
    import multiprocessing
    from multiprocessing import forkserver

    for k, v in worker_pre_spawn_environ().items():
        os.environ.setdefault(k, v)
    multiprocessing.get_context("forkserver").set_forkserver_preload(FORKSERVER_PRELOAD)
    try:
        with _server_import_path():
            forkserver.ensure_running()
    except OSError as exc:  # e.g. no room for its socket: workers can still be spawned
        log.warning("forkserver did not start (%s); starting workers with spawn", exc)
        return "spawn"
    _server_sys_path = list(sys.path)
    return method


@contextlib.contextmanager
def _server_import_path():
    """The environment the forkserver starts in: it must import this very pfsurvey.

    The server runs ``python -c ...`` and (Python 3.11) ignores the driver's ``sys.path``:
    its ``sys.path[0]`` is the current directory, so a ``pfsurvey/`` folder there (the
    clone's parent, an old copy) would be preloaded instead of the installed package and
    inherited by every worker. ``PYTHONSAFEPATH`` keeps the current directory off its path
    and ``PYTHONPATH`` starts with the folder holding the driver's own package.
    """
    import pfsurvey

    root = str(Path(pfsurvey.__file__).resolve().parents[1])
    saved = {k: os.environ.get(k) for k in ("PYTHONSAFEPATH", "PYTHONPATH")}
    os.environ["PYTHONSAFEPATH"] = "1"
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [root] + ([saved["PYTHONPATH"]] if saved["PYTHONPATH"] else [])
    )
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
