"""``pfsurvey gc``: drop the cache entries that no current index references.

Kept: every (stage, key) a building's index entry references (its latest run's tasks,
partial keys and the planned keys behind them), every key of the last invocation's
``run.json``, and any entry written after the newest index file (a run still in progress
owns it). Each dropped entry is first renamed out of place in one ``os.rename``, so that a
reader never sees half of it, then removed.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from pfsurvey.pipeline.index import index_dir
from pfsurvey.pipeline.view import NoRunError, RunView

__all__ = ["collect_garbage", "GCResult"]


@dataclass
class GCResult:
    """What `collect_garbage` dropped (or would drop) and kept."""

    removed: list[Path] = field(default_factory=list)
    kept: int = 0
    freed_bytes: int = 0


def _size(d: Path) -> int:
    return sum(p.stat().st_size for p in d.rglob("*") if p.is_file())


def _referenced(view: RunView) -> set[tuple[str, str]]:
    keys = set(view.keys())
    for e in view.entries.values():
        keys |= {(r["stage"], r["planned_key"]) for r in e["tasks"] if r.get("planned_key")}
    try:
        run = json.loads((view.art / "run.json").read_text())
        keys |= {(r["stage"], r["key"]) for r in run.get("tasks", ()) if r.get("key")}
    except (OSError, ValueError, AttributeError):
        pass
    return keys


def collect_garbage(art: str | Path, dry_run: bool = False) -> GCResult:
    """Remove (``dry_run``: list) the unreferenced entries of ``<art>/cache``.

    Raises
    ------
    NoRunError
        The root has no index (written by `pfsurvey run` since the index exists): without
        it every entry would look unreferenced.
    """
    art = Path(art)
    idx = sorted(index_dir(art).glob("*.json")) if index_dir(art).is_dir() else []
    if not idx:
        raise NoRunError(
            f"{index_dir(art)}: no index; run `pfsurvey run` into {art} first "
            "(gc keeps what the index references and would otherwise drop all)"
        )
    view = RunView(art)
    keep = _referenced(view)
    newest = max(p.stat().st_mtime for p in idx)
    res = GCResult()
    cache = art / "cache"
    for d in sorted(cache.glob("*/*/*")):
        stage, key = d.parts[-3], d.name
        if not d.is_dir() or key.startswith(".") or d.parent.name.startswith("."):
            continue
        if (stage, key) in keep or d.stat().st_mtime > newest:
            res.kept += 1
            continue
        res.freed_bytes += _size(d)
        res.removed.append(d)
        if dry_run:
            continue
        gone = d.with_name(f".gc-{uuid.uuid4().hex[:8]}-{key[:12]}")
        try:
            os.rename(d, gone)
        except FileNotFoundError:
            continue
        shutil.rmtree(gone, ignore_errors=True)
    return res
