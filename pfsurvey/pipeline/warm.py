"""Warm start for pipeline workers: the stages' imports and numba kernels, loaded once.

The stage modules import their heavy dependencies (numba, scipy, shapely and pfsurvey's
filter, closure, floorplan and map modules) inside the stage functions, so that planning
and ``status`` stay cheap. A worker process then paid them in its first task: about 1 s of
imports and of loading numba's compiled kernels from the on-disk cache (``NUMBA_CACHE_DIR``,
set by `pfsurvey` to the user cache directory).

`warm` does that work ahead of time. The forkserver imports `pfsurvey.pipeline.preload`,
which calls it, before it forks any worker (`pfsurvey.compute.forkserver.WORKER_PRELOAD`):
every forked worker inherits the imported modules and the loaded kernels, and its first
task starts warm. Kernels are only loaded from the cache, never compiled here (a kernel
without a fresh cache entry compiles in the task that first calls it, as before), and
``parallel=True`` kernels are left alone (their thread pool must not start before a fork).
Warming never raises: a failure only means a cold first task.
"""

from __future__ import annotations

import hashlib
import importlib
import logging
import os
import sys
import time
from pathlib import Path

from pfsurvey.compute.forkserver import WORKER_PRELOAD

__all__ = [
    "WORKER_PRELOAD",
    "WARM_MODULES",
    "KERNEL_PACKAGES",
    "warm",
    "load_cached_kernels",
    "kernels_cold",
]

log = logging.getLogger(__name__)

#: what the stage functions import when they run (their modules import these lazily)
WARM_MODULES = (
    "pyarrow.parquet",
    "pyarrow.dataset",
    "pyarrow.pandas_compat",
    "numba",
    "scipy.signal",
    "scipy.ndimage",
    "scipy.optimize",
    "scipy.sparse",
    "shapely",
    "pfsurvey.floorplan.model",
    "pfsurvey.floorplan.kernels",
    "pfsurvey.steps.compass",
    "pfsurvey.steps.stride",
    "pfsurvey.filters.run",
    "pfsurvey.filters.smoothers",
    "pfsurvey.filters.tables",
    "pfsurvey.filters.pf2_hooks",
    "pfsurvey.filters.compass_hook",
    "pfsurvey.filters.recovery",
    "pfsurvey.closures.detect",
    "pfsurvey.closures.dtw",
    "pfsurvey.closures.truth",
    "pfsurvey.filters.quality",
    "pfsurvey.maps.build",
    "pfsurvey.maps.positioning_accuracy",
    "pfsurvey.pipeline.fingerprint_db",
    "pfsurvey.maps.locate",
    "pfsurvey.maps.rss90",
    "pfsurvey.pipeline.publish",
)


def warm(kernels: bool = True) -> dict[str, float]:
    """Import every stage module, `WARM_MODULES`, and (``kernels``) load the cached numba
    kernels of pfsurvey's modules. Returns the seconds of each part and the kernel count."""
    from pfsurvey.pipeline.registry import load_all_stages

    out: dict[str, float] = {}
    t0 = time.perf_counter()
    try:
        load_all_stages()
        for mod in WARM_MODULES:
            try:
                importlib.import_module(mod)
            except ImportError:  # an optional dependency: its stage imports it (or fails)
                pass
    except Exception as exc:  # noqa: BLE001 - warming is best effort
        log.debug("warm: imports failed: %s", exc)
    out["imports_s"] = time.perf_counter() - t0
    if kernels:
        t1 = time.perf_counter()
        out["kernels"] = float(load_cached_kernels())
        out["kernels_s"] = time.perf_counter() - t1
    return out


#: the subpackages whose numba kernels a first run compiles (most of its first minutes)
KERNEL_PACKAGES = ("filters", "floorplan")


def kernels_cold(cache_dir: str | Path | None = None, package: str | Path | None = None) -> bool:
    """Whether this run's filter tasks will compile numba kernels rather than load them.

    Numba caches a source folder's kernels in ``<cache_dir>/<folder name>_<sha1 of the
    folder's absolute path>/`` and rewrites a kernel's index (``*.nbi``) whenever it saves
    one, so a fresh index is newer than its source. Cold: some folder of `KERNEL_PACKAGES`
    has no index newer than its newest source file (a first run, a new clone or numba).
    Cheap (no imports, no numba) and never raises; a heuristic for the progress message.

    Parameters
    ----------
    cache_dir : path, optional
        Numba's cache folder; default ``$NUMBA_CACHE_DIR`` (set by `pfsurvey`).
    package : path, optional
        The pfsurvey package folder; default the imported one.
    """
    try:
        cache = Path(cache_dir or os.environ.get("NUMBA_CACHE_DIR") or "")
        if not str(cache):
            return False
        pkg = Path(package) if package else Path(__file__).resolve().parents[1]
        for sub in KERNEL_PACKAGES:
            src = (pkg / sub).resolve()
            newest = max((p.stat().st_mtime for p in src.glob("*.py")), default=0.0)
            here = cache / f"{src.name}_{hashlib.sha1(str(src).encode()).hexdigest()}"
            fresh = [p for p in here.glob("*.nbi") if p.stat().st_mtime >= newest]
            if not fresh:
                return True
        return False
    except OSError:
        return False


def _dispatchers() -> list:
    """The numba dispatchers defined in pfsurvey's imported modules."""
    from numba.core.registry import CPUDispatcher

    found = []
    for name, mod in list(sys.modules.items()):
        if not name.startswith("pfsurvey.") or mod is None:
            continue
        for obj in list(vars(mod).values()):
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == name:
                found.append(obj)
    return found


def load_cached_kernels() -> int:
    """Load, for every pfsurvey numba kernel, each overload its on-disk cache holds for this
    very source, machine and numba (the cache's own index key); nothing is compiled.

    Returns the number of overloads loaded.
    """
    if "numba" not in sys.modules:
        return 0
    n = 0
    for disp in _dispatchers():
        if disp.targetoptions.get("parallel"):
            continue
        try:
            n += _load_dispatcher(disp)
        except Exception as exc:  # noqa: BLE001 - a cold kernel only costs its first call
            log.debug("warm: %s not loaded: %s", disp.py_func.__qualname__, exc)
    return n


def _load_dispatcher(disp) -> int:
    """What `numba.core.dispatcher.Dispatcher.compile` does on a cache hit, for every entry
    of the kernel's cache index that matches this process; no compilation on a miss."""
    from numba.core import sigutils
    from numba.core.compiler_lock import global_compiler_lock

    cache = disp._cache
    if not getattr(cache, "_enabled", False):
        return 0
    codegen = disp.targetctx.codegen()
    n = 0
    with global_compiler_lock:
        for key in list(cache._cache_file._load_index()):
            sig = key[0]
            if key != cache._index_key(sig, codegen):
                continue  # another machine, numba or source: its entry is stale here
            args, _ = sigutils.normalize_signature(sig)
            if disp.overloads.get(tuple(args)) is not None:
                continue
            cres = cache.load_overload(sig, disp.targetctx)
            if cres is None:
                continue
            disp._cache_hits[sig] += 1
            if not cres.objectmode:
                disp.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
            disp.add_overload(cres)
            n += 1
    return n
