"""``pfsurvey gc``: drop the cache entries that no current index references.

Kept: every (stage, key) a building's index entry references (its latest run's tasks,
partial keys and the planned keys behind them), every key of the last invocation's
``run.json``, and any entry written after the newest index file. Each dropped entry is
first renamed out of place in one ``os.rename``, so that a reader never sees half of it,
then removed.

What gc refuses (`RootBusy`, `BadIndexError`: exit 2, nothing removed):

- a root in use: gc holds the gc lease (`pfsurvey.pipeline.lease`) and removes nothing
  while a run or report holds a lease (stale leases of gone processes are cleared);
- an index file (or ``run.json``) it cannot read: without it, gc cannot tell that an
  entry is dead.

gc works only on real folders inside the root: it never follows a symbolic link (a link
under ``cache/`` or in the published tree is listed in `GCResult.links`, neither followed
nor removed). It also removes the published files of walks and floors no index entry holds
any more (`pfsurvey.pipeline.publish.prune_published`), the temp folders of killed reports
(their process gone) and of killed runs and gcs in the cache.
"""

from __future__ import annotations

import json
import os
import shutil
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pfsurvey.pipeline.index import BadIndexError, index_dir, read_index
from pfsurvey.pipeline.lease import gc_lease, stale_temp_dirs
from pfsurvey.pipeline.publish import orphaned_published, prune_published
from pfsurvey.pipeline.view import NoRunError

__all__ = ["collect_garbage", "GCResult"]

#: a cache temp folder (``.tmp-``, ``.stale-``) older than this is a killed run's
TEMP_AGE_S = 3600.0


@dataclass
class GCResult:
    """What `collect_garbage` dropped (or would drop) and kept."""

    removed: list[Path] = field(default_factory=list)
    kept: int = 0
    freed_bytes: int = 0
    #: published files of walks and floors no longer in the index
    unpublished: list[Path] = field(default_factory=list)
    #: temp folders of killed reports, runs and gcs
    temps: list[Path] = field(default_factory=list)
    #: symbolic links met, neither followed nor removed
    links: list[Path] = field(default_factory=list)


def _size(d: Path) -> int:
    """Bytes of the real files under ``d`` (links not followed)."""
    n = 0
    for root, _dirs, files in os.walk(d):
        for f in files:
            try:
                st = os.lstat(os.path.join(root, f))
            except OSError:
                continue
            n += st.st_size
    return n


def _referenced(entries: dict[str, dict[str, Any]], art: Path) -> set[tuple[str, str]]:
    """Every (stage, key) the index entries and ``run.json`` reference.

    Raises
    ------
    BadIndexError
        ``run.json`` exists but cannot be read.
    """
    keys: set[tuple[str, str]] = set()
    for e in entries.values():
        for r in e["tasks"]:
            keys |= {(r["stage"], r[k]) for k in ("key", "planned_key") if r.get(k)}
    path = art / "run.json"
    try:
        run = json.loads(path.read_text())
    except FileNotFoundError:
        return keys
    except (OSError, ValueError) as exc:
        raise BadIndexError(f"{path}: unreadable run record ({exc})") from None
    tasks = run.get("tasks") if isinstance(run, dict) else None
    if not isinstance(tasks, list):
        raise BadIndexError(f"{path}: not a run record (no task list)")
    for r in tasks:
        if isinstance(r, dict) and isinstance(r.get("key"), str) and r.get("stage"):
            keys.add((str(r["stage"]), r["key"]))
    return keys


def _real_dirs(d: Path, links: list[Path]) -> Iterator[Path]:
    """The real sub-folders of ``d`` not named ``.*`` (temp folders); links go to
    ``links``, never followed."""
    try:
        entries = sorted(os.scandir(d), key=lambda e: e.name)
    except (FileNotFoundError, NotADirectoryError):
        return
    for e in entries:
        if e.is_symlink():
            links.append(Path(e.path))
        elif not e.name.startswith(".") and e.is_dir(follow_symlinks=False):
            yield Path(e.path)


def cache_entries(cache: Path, links: list[Path]) -> Iterator[tuple[str, Path]]:
    """(stage, folder) of every real ``cache/<stage>/<xx>/<key>`` folder."""
    if os.path.islink(cache):
        links.append(cache)
        return
    for stage in _real_dirs(cache, links):
        for shard in _real_dirs(stage, links):
            for d in _real_dirs(shard, links):
                yield stage.name, d


def _cache_temps(cache: Path, now: float) -> list[Path]:
    """Temp folders in the cache's shards: a killed gc's ``.gc-*`` (no reader ever opens
    one), a killed run's ``.tmp-*`` / ``.stale-*`` older than `TEMP_AGE_S`."""
    out: list[Path] = []
    ignore: list[Path] = []
    if os.path.islink(cache):
        return out
    for stage in _real_dirs(cache, ignore):
        for shard in _real_dirs(stage, ignore):
            try:
                entries = list(os.scandir(shard))
            except FileNotFoundError:
                continue
            for e in entries:
                if not e.name.startswith(".") or not e.is_dir(follow_symlinks=False):
                    continue
                try:
                    old = now - e.stat(follow_symlinks=False).st_mtime > TEMP_AGE_S
                except FileNotFoundError:
                    continue
                if e.name.startswith(".gc-") or (e.name.startswith((".tmp-", ".stale-")) and old):
                    out.append(Path(e.path))
    return sorted(out)


def _inside(p: Path, root: Path) -> bool:
    """Whether ``p`` (not followed if a link) lies inside ``root``."""
    real = os.path.realpath(p.parent)
    base = os.path.realpath(root)
    return real == base or real.startswith(base + os.sep)


def _remove_dir(d: Path, root: Path) -> bool:
    """Rename the real folder ``d`` out of place, then remove it; never a link, never
    outside ``root``. False when it was gone already or is not a real folder."""
    if os.path.islink(d) or not d.is_dir() or not _inside(d, root):
        return False
    gone = d.with_name(f".gc-{uuid.uuid4().hex[:8]}-{d.name[:12]}")
    try:
        os.rename(d, gone)
    except FileNotFoundError:
        return False
    shutil.rmtree(gone, ignore_errors=True)  # rmtree unlinks links inside, never follows
    return True


def collect_garbage(art: str | Path, dry_run: bool = False) -> GCResult:
    """Remove (``dry_run``: list) the unreferenced entries of ``<art>/cache``, the
    published files of walks and floors no index entry holds, and stale temp folders.

    Raises
    ------
    NoRunError
        The root has no index (written by `pfsurvey run` since the index exists): without
        it every entry would look unreferenced.
    BadIndexError
        An index file or ``run.json`` is unreadable: nothing is removed.
    RootBusy
        A run or report holds a lease on the root (or another gc does).
    """
    art = Path(art)
    idx = sorted(index_dir(art).glob("*.json")) if index_dir(art).is_dir() else []
    if not idx:
        raise NoRunError(
            f"{index_dir(art)}: no index; run `pfsurvey run` into {art} first "
            "(gc keeps what the index references and would otherwise drop all)"
        )
    if dry_run:  # removes nothing, so it holds no lease (and works on a read-only root)
        return _collect(art, dry_run)
    with gc_lease(art):
        return _collect(art, dry_run)


def _collect(art: Path, dry_run: bool) -> GCResult:
    entries = read_index(art, strict=True)
    idx = sorted(index_dir(art).glob("*.json"))
    keep = _referenced(entries, art)
    newest = max(p.stat().st_mtime for p in idx)
    res = GCResult()
    cache = art / "cache"
    for stage, d in cache_entries(cache, res.links):
        try:
            fresh = os.lstat(d).st_mtime > newest
        except FileNotFoundError:  # gone meanwhile (a dry run holds no lease)
            continue
        if (stage, d.name) in keep or fresh:
            res.kept += 1
            continue
        size = _size(d)
        if dry_run or _remove_dir(d, art):
            res.removed.append(d)
            res.freed_bytes += size
    res.unpublished = prune_published(art, entries, dry_run=dry_run)
    res.links += orphaned_published(art, entries)[1]
    res.temps = stale_temp_dirs(art) + _cache_temps(cache, time.time())
    if not dry_run:
        res.temps = [d for d in res.temps if _remove_dir(d, art)]
    return res
