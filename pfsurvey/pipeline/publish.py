"""Published outputs, copied out of the cache after a stage runs.

    <art>/trajectories/<building>/<floor>/<walk>.parquet   t_ms, x_m, y_m, heading_rad
    <art>/survey_points/<building>/<floor>/<walk>.parquet  t_ms, bssid, rssi_dbm, x_m, y_m
    <art>/maps/<building>/<floor>.parquet                  x_m, y_m, bssid, mean_dbm, var_db2
    <art>/fingerprints/{maps,survey_points,provenance}/building=<b>/floor=<f>/part-0.parquet
        the hive-partitioned database (`pfsurvey.pipeline.fingerprint_db`): each building's
        tables are a new version directory behind an atomically replaced link

What each stage publishes is declared in its ``@stage(publish=Publish(...))``
(`pfsurvey.pipeline.registry.Publish`); this module names no stage.

Each published file carries the producing task's cache key in its Parquet metadata
(``pfsurvey_key``); it is rewritten (atomically) only when that key changes. When several
stages publish one product, the last in pipeline order wins (PF2 supersedes PF1).

Integrity: when a file is published, its size, content hash and stat signature go into
``published-<product>.json`` beside the producing task's artefact in the cache. A later run
checks the published file against that record (a ``stat`` when it is untouched, a hash
otherwise) and re-publishes it from the cache when it is missing or damaged, with a
warning naming it. The fingerprint database keeps the same record per version
(``FILES.json``, see `pfsurvey.pipeline.fingerprint_db`).

Mirror: the files of walks and floors that a building's index entry no longer holds (a
walk removed from building.toml) are removed after a run and by gc (`prune_published`),
one ``unlink`` each, never through a link.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from pfsurvey.files import atomic_write_bytes, read_table, write_table
from pfsurvey.pipeline.registry import get_stage
from pfsurvey.pipeline.store import check_file, file_record

log = logging.getLogger("pfsurvey")

__all__ = ["publish", "published_path", "orphaned_published", "prune_published"]

UNITS = {
    "t_ms": "ms",
    "x_m": "m",
    "y_m": "m",
    "heading_rad": "rad",
    "rssi_dbm": "dBm",
    "mean_dbm": "dBm",
    "var_db2": "dB^2",
}


def published_path(
    art: str | Path, product: str, building: str, floor: str | None, walk: str | None
) -> Path:
    """Where a walk's (``walk`` given) or a floor's product is published."""
    if floor is None:
        raise ValueError(f"{product}: a published file belongs to a floor (building {building})")
    base = Path(art) / product / building
    return base / f"{floor}.parquet" if walk is None else base / floor / f"{walk}.parquet"


def _current_key(path: Path) -> str | None:
    try:
        md = pq.read_schema(path).metadata or {}
    except Exception:  # noqa: BLE001 - missing, truncated, not Parquet: not current
        return None
    v = md.get(b"pfsurvey_key")
    return v.decode() if v else None


def _rel(dest: Path, spec) -> str:
    """The published file's path relative to the artefact root (a moved root stays valid)."""
    try:
        return str(Path(dest).relative_to(spec.art))
    except ValueError:
        return str(dest)


def _record_path(store, spec, product: str) -> Path:
    return store.dir_for(spec.stage, spec.key) / f"published-{product}.json"


def _is_current(dest: Path, spec, store, product: str) -> bool:
    """True when ``dest`` is the intact copy this task published; warns when it is damaged."""
    try:
        rec = json.loads(_record_path(store, spec, product).read_bytes())
        ok_rec = isinstance(rec, dict) and rec.get("path") == _rel(dest, spec)
    except (OSError, ValueError):
        rec, ok_rec = None, False
    if ok_rec:
        problem = check_file(dest, rec, memo=store._verified())
        if problem is None:
            return True
    elif not dest.exists():
        return False
    else:
        problem = "no integrity record"
    if problem != "missing" and _current_key(dest) in (spec.key, None):
        # ours (or unreadable) yet not as published: damaged, not merely superseded
        msg = f"published file {dest} is damaged ({problem}): re-publishing it from the cache"
        store.damaged.append(msg)
        log.warning("%s", msg)
    return False


class CachedTables(Mapping):
    """Table name -> DataFrame, each read from its cache file on first access: checking
    that an unchanged database is current needs only the names (a no-op rerun read the
    building's three tables for nothing, 0.2 s of a 100-walk building's 1 s)."""

    def __init__(self, paths: dict[str, Path]):
        self._paths = paths
        self._read: dict[str, Any] = {}

    def __getitem__(self, name: str) -> Any:
        if name not in self._read:
            self._read[name] = read_table(self._paths[name])
        return self._read[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._paths)

    def __len__(self) -> int:
        return len(self._paths)


def publish(product: str, spec, store, force: bool = False) -> Path | None:
    """Copy the task's main table to its published place unless an intact copy is there
    (``force``: the task's output changed under the same key, so publish it regardless)."""
    manifest = store.lookup(spec.stage, spec.key)
    if manifest is None or manifest.status != "ok":
        return None
    spec_pub = get_stage(spec.stage).publish
    if spec_pub is None or spec_pub.product != product:
        raise ValueError(f"stage {spec.stage} does not publish {product!r}")
    if spec_pub.writer is not None:
        d = store.dir_for(spec.stage, spec.key)
        tables = CachedTables(
            {
                t: d / f"{t}.parquet"
                for t in manifest.tables
                if (not spec_pub.tables or t in spec_pub.tables) and (d / f"{t}.parquet").exists()
            }
        )
        return spec_pub.writer(spec.art, spec.building, tables, key=spec.key, force=force)
    dest = published_path(spec.art, product, spec.building, spec.floor, spec.walk)
    if not force and _is_current(dest, spec, store, product):
        return dest
    df = read_table(store.dir_for(spec.stage, spec.key) / f"{spec.stage}.parquet")
    write_table(
        dest,
        df[list(spec_pub.columns)],
        units=UNITS,
        metadata={"pfsurvey_key": spec.key, "pfsurvey_stage": spec.stage},
    )
    rec = dict(file_record(dest), path=_rel(dest, spec))
    try:
        atomic_write_bytes(_record_path(store, spec, product), json.dumps(rec).encode())
    except OSError:
        pass  # a read-only cache: the next run re-publishes instead of trusting the file
    return dest


def _layouts() -> dict[str, str]:
    """Product -> ``walk`` or ``floor``: the published trees laid out by `published_path`
    (a product with its own writer keeps its own layout)."""
    from pfsurvey.pipeline.registry import load_all_stages

    out: dict[str, str] = {}
    for st in load_all_stages().values():
        if st.publish is not None and st.publish.writer is None and st.scope in ("walk", "floor"):
            out.setdefault(st.publish.product, st.scope)
    return out


def _scan(d: Path, links: list[Path]) -> tuple[list[os.DirEntry], list[os.DirEntry]]:
    """(real sub-folders, real files) of ``d``; links are listed in ``links``, never
    followed. A missing ``d``, or ``d`` a link itself, has neither."""
    try:
        if os.path.islink(d):
            links.append(d)
            return [], []
        entries = sorted(os.scandir(d), key=lambda e: e.name)
    except (FileNotFoundError, NotADirectoryError):
        return [], []
    dirs, files = [], []
    for e in entries:
        if e.is_symlink():
            links.append(Path(e.path))
        elif e.is_dir(follow_symlinks=False):
            dirs.append(e)
        elif e.is_file(follow_symlinks=False):
            files.append(e)
    return dirs, files


def orphaned_published(
    art: str | Path, entries: Mapping[str, dict[str, Any]]
) -> tuple[list[Path], list[Path]]:
    """The published files of walks and floors that a building's index entry no longer
    holds (a walk removed from building.toml), for each building in ``entries``.

    Only real ``*.parquet`` files under ``<art>/<product>/<building>/`` are candidates; a
    link is never followed nor removed, only listed. A building whose entry holds no walk
    (or floor) at all keeps its files: that is a building.toml gone wrong rather than a
    survey emptied on purpose.

    Returns
    -------
    (orphans, links)
    """
    art = Path(art)
    orphans: list[Path] = []
    links: list[Path] = []
    for product, scope in _layouts().items():
        top = art / product
        if os.path.islink(top):
            links.append(top)
            continue
        for b, entry in entries.items():
            recs = [r for r in entry.get("tasks", ()) if isinstance(r, dict)]
            floors = {r.get("floor") for r in recs if r.get("floor")}
            walks = {(r.get("floor"), r.get("walk")) for r in recs if r.get("walk")}
            if not (floors if scope == "floor" else walks):
                continue  # an entry of no walk at all: a broken building.toml, not a survey
            sub, files = _scan(top / b, links)
            if scope == "floor":
                orphans += [
                    Path(f.path)
                    for f in files
                    if f.name.endswith(".parquet") and f.name[: -len(".parquet")] not in floors
                ]
                continue
            for fd in sub:
                _, wfiles = _scan(Path(fd.path), links)
                orphans += [
                    Path(f.path)
                    for f in wfiles
                    if f.name.endswith(".parquet")
                    and (fd.name, f.name[: -len(".parquet")]) not in walks
                ]
    return orphans, links


def prune_published(
    art: str | Path, entries: Mapping[str, dict[str, Any]], dry_run: bool = False
) -> list[Path]:
    """Remove (``dry_run``: list) `orphaned_published`, then the floor folders left empty,
    so that the published tree mirrors the index. Each file goes in one ``unlink``.

    Returns
    -------
    list of Path
        The files removed (or that would be).
    """
    orphans, _ = orphaned_published(art, entries)
    if dry_run:
        return orphans
    gone = []
    for p in orphans:
        try:
            os.unlink(p)
        except FileNotFoundError:
            continue
        gone.append(p)
        with contextlib.suppress(OSError):  # only when empty: never a folder with files
            os.rmdir(p.parent)
    return gone
