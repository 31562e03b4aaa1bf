"""Nightly re-survey: take each building's inbox of new walks, rerun what changed, publish.

A nightly manifest (TOML, see ``workflows/buildings.example.toml``)::

    art = "/srv/pfsurvey/art"          # artefact root, on a filesystem every worker reaches
    scheduler = "distributed"          # optional; or address = "tcp://scheduler:8786"
    workers = 2

    [[building]]
    bdir = "/srv/pfsurvey/buildings/hq"
    inbox = "/srv/pfsurvey/inbox/hq"    # optional

An inbox holds new or re-delivered walks, each a walk directory of the building format
(``walk.toml`` + sensor tables) named by its walk id. Each is validated, moved into the
building (a re-delivered id replaces the old walk whole) and recorded in
``building.toml``; the inbox entry then moves to ``<inbox>/.done/<stamp>/``. A walk that
fails validation moves to ``<inbox>/.rejected/<stamp>/`` with a ``REJECTED.txt`` saying
why, and the others go on. The pipeline then runs over every building: the cache keys
make it recompute only the new or changed walks and the floors and buildings they touch,
and the fingerprint database is republished per building as a new version behind
atomically switched links (`pfsurvey.maps.fingerprints`).
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pfsurvey.config import Config
from pfsurvey.errors import InputError
from pfsurvey.files import atomic_write_bytes, read_document, replace_dir
from pfsurvey.io.building import (
    BuildingMeta,
    read_building,
    read_walk_toml,
    validate_id,
    walk_dir,
    write_building_toml,
)

__all__ = ["NightlyManifest", "read_manifest", "absorb_inbox", "run_nightly"]

log = logging.getLogger("pfsurvey")


@dataclass(frozen=True)
class NightlyManifest:
    art: Path
    buildings: tuple[tuple[Path, Path | None], ...]  # (bdir, inbox)
    scheduler: str | None = None
    workers: int | None = None
    address: str | None = None


def read_manifest(path: str | Path) -> NightlyManifest:
    """Read and validate a nightly manifest; relative paths are taken from its folder."""
    path = Path(path)
    d = read_document(path, "toml", missing="manifest not found")
    unknown = set(d) - {"art", "scheduler", "workers", "address", "building"}
    if unknown:
        raise InputError(path, f"unknown keys {sorted(unknown)}")
    if "art" not in d or not d.get("building"):
        raise InputError(path, "needs art = ... and at least one [[building]]")
    base = path.parent

    def p(v):
        return (base / v).resolve() if not Path(v).is_absolute() else Path(v)

    blds = []
    for i, b in enumerate(d["building"]):
        if "bdir" not in b or set(b) - {"bdir", "inbox"}:
            raise InputError(path, f"building[{i}] needs bdir (and optionally inbox), nothing else")
        blds.append((p(b["bdir"]), p(b["inbox"]) if b.get("inbox") else None))
    return NightlyManifest(
        art=p(d["art"]),
        buildings=tuple(blds),
        scheduler=d.get("scheduler"),
        workers=d.get("workers"),
        address=d.get("address"),
    )


@dataclass
class InboxReport:
    building: str
    added: list[str] = field(default_factory=list)
    replaced: list[str] = field(default_factory=list)
    rejected: list[tuple[str, str]] = field(default_factory=list)


def absorb_inbox(bdir: str | Path, inbox: str | Path, stamp: str | None = None) -> InboxReport:
    """Move the inbox's walks into the building directory (see module docstring)."""
    bdir, inbox = Path(bdir), Path(inbox)
    meta = read_building(bdir)
    rep = InboxReport(building=meta.id)
    if not inbox.is_dir():
        return rep
    stamp = stamp or time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    walks = dict(meta.walks)
    for entry in sorted(p for p in inbox.iterdir() if p.is_dir() and not p.name.startswith(".")):
        try:
            wid = validate_id(entry.name, "walk", entry)
            wm = read_walk_toml(entry / "walk.toml")
            if wm.id != wid:
                raise InputError(entry / "walk.toml", f"id {wm.id!r} differs from folder {wid!r}")
            if wm.floor not in meta.floors:
                raise InputError(
                    entry / "walk.toml",
                    f"unknown floor {wm.floor!r} (building has {', '.join(meta.floors)})",
                )
            for req in ("accel.parquet", "gyro.parquet"):
                if not (entry / req).exists():
                    raise InputError(entry / req, "required table missing")
        except InputError as exc:
            dest = inbox / ".rejected" / stamp / entry.name
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.move(str(entry), dest)
            (dest / "REJECTED.txt").write_text(str(exc) + "\n")
            rep.rejected.append((entry.name, str(exc)))
            continue
        target = walk_dir(bdir, wid)
        staging = target.with_name(f".in-{wid}-{stamp}")
        shutil.copytree(entry, staging)
        if replace_dir(staging, target, old=target.with_name(f".old-{wid}-{stamp}")):
            rep.replaced.append(wid)
        else:
            rep.added.append(wid)
        walks[wid] = wm.floor
        done = inbox / ".done" / stamp / entry.name
        done.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(entry), done)
    if rep.added or rep.replaced:
        write_building_toml(
            bdir,
            BuildingMeta(
                id=meta.id, floors=meta.floors, walks=tuple(walks.items()), north_deg=meta.north_deg
            ),
        )
    return rep


def run_nightly(
    manifest: str | Path, config: Config | None = None, progress=None
) -> dict[str, Any]:
    """Absorb every inbox, run the pipeline over all buildings, write ``<art>/nightly.json``.

    Returns
    -------
    dict
        ``{"inbox": [...], "counts": {...}, "failed": [...], "elapsed_s": ...}``.
    """
    from pfsurvey.pipeline.graph import run_pipeline

    t0 = time.perf_counter()
    m = read_manifest(manifest)
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    inbox_reports = []
    for bdir, inbox in m.buildings:
        if inbox is not None:
            try:
                r = absorb_inbox(bdir, inbox, stamp)
                inbox_reports.append(
                    {
                        "building": r.building,
                        "added": r.added,
                        "replaced": r.replaced,
                        "rejected": r.rejected,
                    }
                )
            except InputError as exc:  # the building itself is broken: reported by the run
                inbox_reports.append({"building": str(bdir), "error": str(exc)})
    res = run_pipeline(
        [b for b, _ in m.buildings],
        m.art,
        config,
        scheduler=m.scheduler,
        workers=m.workers,
        address=m.address,
        progress=progress,
    )
    doc = {
        "stamp": stamp,
        "inbox": inbox_reports,
        "counts": res.counts,
        "failed": [
            {k: r.get(k) for k in ("stage", "building", "floor", "walk", "error")}
            for r in res.failed
            if not r.get("upstream_failed")
        ],
        "elapsed_s": round(time.perf_counter() - t0, 3),
    }
    atomic_write_bytes(m.art / "nightly.json", json.dumps(doc, indent=1).encode())
    return doc
