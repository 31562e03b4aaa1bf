"""What the report shows: every building, floor and walk under an artefact root, with the
stage records, manifests and published files behind them.

Buildings of the last invocation (``run.json``) come with its task records; a building
that only has published artefacts from an earlier invocation (``<art>/trajectories/<b>``
or ``<art>/maps/<b>``) is rebuilt from the cache: per stage and walk/floor the manifest
whose key the published file names, else the newest one.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from pfsurvey.pipeline.store import ArtefactStore, Manifest

__all__ = ["WalkInfo", "FloorInfo", "BuildingInfo", "collect", "walk_notes", "DASH",
           "provenance", "config_changes"]

DASH = "—"
DONE = ("ok", "cached")


@dataclass
class WalkInfo:
    building: str
    floor: str
    walk: str
    stages: dict[str, dict[str, Any]] = field(default_factory=dict)  # stage -> record

    def manifest(self, stage: str) -> Manifest | None:
        r = self.stages.get(stage)
        return r.get("manifest") if r else None

    def table(self, stage: str, table: str | None = None) -> Path | None:
        """Path of a stage's table when the stage finished and the table exists."""
        return _stage_table(self.stages, stage, table)


def _stage_table(stages: dict[str, dict[str, Any]], stage: str, table: str | None) -> Path | None:
    r = stages.get(stage)
    if not r or r["status"] not in DONE or r.get("dir") is None:
        return None
    p = Path(r["dir"]) / f"{table or stage}.parquet"
    return p if p.exists() else None


@dataclass
class FloorInfo:
    building: str
    floor: str
    floorplan: Path
    image: Path | None
    stages: dict[str, dict[str, Any]] = field(default_factory=dict)
    walks: list[WalkInfo] = field(default_factory=list)

    def table(self, stage: str, table: str | None = None) -> Path | None:
        """Path of a floor stage's table when the stage finished and the table exists."""
        return _stage_table(self.stages, stage, table)


@dataclass
class BuildingInfo:
    id: str
    bdir: str | None
    source: str  # "run.json" or "cache"
    floors: dict[str, FloorInfo] = field(default_factory=dict)
    stages: dict[str, dict[str, Any]] = field(default_factory=dict)  # building-wide stages

    def records(self) -> list[dict[str, Any]]:
        out = list(self.stages.values())
        for f in self.floors.values():
            out += list(f.stages.values())
            for w in f.walks:
                out += list(w.stages.values())
        return out


def walk_notes(walk: WalkInfo) -> dict[str, Any]:
    """The walk's heading source and quality verdict, from the stage manifests' notes.

    `pfsurvey.evaluate.walk_info`: ``steps`` notes heading_source ("given", "rotvec",
    "compass", "none"), heading_start_deg, heading_sigma_deg, heading_usable_share; the
    ``quality`` stage's notes quality ("ok", "ambiguous", "lost") and quality_reasons. Also
    heading_reason (steps), and the verdict from ``pf2`` notes where an older pipeline put
    it there. Keys the manifests do not carry are None (the report prints a dash);
    quality_reasons is always a list.
    """
    from pfsurvey.evaluate import walk_info

    v = dict(walk_info(walk.stages))
    pf2 = walk.manifest("pf2")
    if v.get("quality") is None and pf2 is not None:
        v["quality"] = pf2.notes.get("quality")
        v["quality_reasons"] = pf2.notes.get("quality_reasons")
    reasons = v.get("quality_reasons")
    if isinstance(reasons, str):
        reasons = [reasons]
    v["quality_reasons"] = list(reasons) if reasons else []
    steps = walk.manifest("steps")
    v["heading_reason"] = steps.notes.get("heading_reason") if steps else None
    return v


def _published_key(path: Path) -> str | None:
    try:
        md = pq.read_schema(path).metadata or {}
    except (FileNotFoundError, OSError):
        return None
    v = md.get(b"pfsurvey_key")
    return v.decode() if v else None


def _attach(store: ArtefactStore, r: dict[str, Any]) -> dict[str, Any]:
    r = dict(r)
    m = store.lookup(r["stage"], r["key"]) if r.get("key") else None
    r["manifest"] = m
    r["dir"] = str(store.dir_for(r["stage"], r["key"])) if m is not None else None
    if m is None and r["status"] in DONE:
        r["status"] = "missing"  # the record names an artefact the cache no longer holds
    return r


def _from_cache(art: Path, store: ArtefactStore, wanted: set[str]) -> list[dict[str, Any]]:
    """Task records rebuilt from the cache manifests of the ``wanted`` buildings."""
    best: dict[tuple, Manifest] = {}
    for mf in store.cache.glob("*/*/*/manifest.json"):
        try:
            m = Manifest.from_json(mf.read_bytes())
        except (OSError, ValueError, KeyError):
            continue
        ident = m.identity
        b = ident.get("building")
        if b not in wanted:
            continue
        k = (m.stage, b, ident.get("floor"), ident.get("walk"))
        if k not in best or m.created > best[k].created:
            best[k] = m
    # the published file names its producing key: prefer that manifest
    for (stage, b, f, w), m in list(best.items()):
        if stage in ("pf1", "pf2") and w:
            key = _published_key(art / "trajectories" / b / f / f"{w}.parquet")
        elif stage == "survey_points" and w:
            key = _published_key(art / "survey_points" / b / f / f"{w}.parquet")
        elif stage == "gpmap" and f and not w:
            key = _published_key(art / "maps" / b / f"{f}.parquet")
        else:
            continue
        if key and key != m.key:
            alt = store.lookup(stage, key)
            if alt is not None:
                best[(stage, b, f, w)] = alt
    out = []
    for (stage, b, f, w), m in best.items():
        out.append({"stage": stage, "building": b, "floor": f, "walk": w,
                    "status": "cached" if m.status == "ok" else m.status, "key": m.key,
                    "elapsed_s": 0.0, "warnings": list(m.notes.get("warnings") or []),
                    "error": None, "reason": m.notes.get("reason")})
    return out


def collect(art: str | Path) -> tuple[dict[str, Any], list[BuildingInfo]]:
    """The last invocation's run.json and every building under ``art``."""
    art = Path(art)
    store = ArtefactStore(art)
    run = json.loads((art / "run.json").read_text())
    records = [r for r in run["tasks"] if r.get("stage") != "plan" and r.get("building")]
    in_run = {r["building"] for r in records}
    published = set()
    for product in ("trajectories", "maps"):
        d = art / product
        if d.is_dir():
            published |= {p.name if p.is_dir() else p.stem for p in d.iterdir()
                          if not p.name.startswith(".")}
    others = published - in_run
    sources = {b: "run.json" for b in in_run}
    if others:
        records += _from_cache(art, store, others)
        sources.update({b: "cache" for b in others})
    buildings: dict[str, BuildingInfo] = {}
    for r in records:
        r = _attach(store, r)
        b = buildings.setdefault(r["building"], BuildingInfo(r["building"], None,
                                                             sources[r["building"]]))
        m = r["manifest"]
        if b.bdir is None and m is not None:
            b.bdir = m.identity.get("bdir")
        f = r.get("floor")
        if not f:
            b.floors.setdefault("", FloorInfo(b.id, "", Path(), None)).stages[r["stage"]] = r
            continue
        fl = b.floors.setdefault(f, FloorInfo(b.id, f, Path(), None))
        if r.get("walk"):
            w = next((x for x in fl.walks if x.walk == r["walk"]), None)
            if w is None:
                w = WalkInfo(b.id, f, r["walk"])
                fl.walks.append(w)
            w.stages[r["stage"]] = r
        else:
            fl.stages[r["stage"]] = r
    out = []
    for b in sorted(buildings.values(), key=lambda b: b.id):
        bstages = b.floors.pop("", None)
        b.stages = bstages.stages if bstages else {}
        for f in b.floors.values():
            base = Path(b.bdir or ".") / "floors" / f.floor
            f.floorplan = base / "floorplan.geojson"
            img = base / "floor_image.png"
            f.image = img if img.is_file() else None
            f.walks.sort(key=lambda w: w.walk)
        b.floors = dict(sorted(b.floors.items()))
        out.append(b)
    return run, out


def _utc(t: float | None) -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(t)) if t else DASH


def config_changes(run: dict[str, Any]) -> list[str] | None:
    """``section.key=value`` for every setting of the run's config that differs from the
    defaults (None when run.json holds no config)."""
    from pfsurvey.config import Config

    cfg = run.get("config")
    if not cfg:
        return None
    default = Config().to_dict()
    out = []
    for sec, vals in cfg.items():
        dsec = default.get(sec, {})
        if not isinstance(vals, dict):
            if vals != dsec:
                out.append(f"{sec}={vals!r}")
            continue
        for k, v in vals.items():
            if not isinstance(dsec, dict) or dsec.get(k) != v:
                out.append(f"{sec}.{k}={json.dumps(v, default=str)}")
    return out


def provenance(records: list[dict[str, Any]]) -> dict[str, Any]:
    """When the artefacts behind ``records`` were made and how long each stage took then.

    From the manifests (``created``, ``elapsed_s``), not from the invocation that found
    them cached.
    """
    created = [r["manifest"].created for r in records if r.get("manifest") is not None]
    per_stage: dict[str, list[float]] = {}
    for r in records:
        m = r.get("manifest")
        if m is not None:
            per_stage.setdefault(r["stage"], []).append(float(m.elapsed_s))
    counts: dict[str, int] = {}
    for r in records:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    return {"first": _utc(min(created)) if created else DASH,
            "last": _utc(max(created)) if created else DASH,
            "stage_s": {s: (len(v), sum(v)) for s, v in per_stage.items()},
            "total_s": sum(sum(v) for v in per_stage.values()),
            "counts": counts}
