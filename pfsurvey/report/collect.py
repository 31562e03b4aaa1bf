"""What the report shows: every building, floor and walk under an artefact root.

With the stage records, manifests and published files behind them.

Every building of the root's index comes with the task records of its latest run, read
through `pfsurvey.pipeline.view.RunView` (a building run before the last invocation is as
current as the one run last).
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pfsurvey.pipeline.registry import Role, table_for, tables_for, trajectory_method
from pfsurvey.pipeline.store import Manifest
from pfsurvey.pipeline.view import DONE, RunView

__all__ = [
    "final_method",
    "WalkInfo",
    "FloorInfo",
    "BuildingInfo",
    "collect",
    "walk_notes",
    "lost_walks",
    "LOST",
    "DASH",
    "DONE",
    "provenance",
    "config_changes",
]

DASH = "—"
#: the quality verdict of a walk the filters lost: drawn apart, never counted as coverage
LOST = "lost"
#: the walk notes the report's pages read (`walk_notes`)
NOTE_KEYS = (
    "heading_source",
    "heading_start_deg",
    "heading_sigma_deg",
    "heading_usable_share",
    "heading_reason",
    "quality",
    "quality_reasons",
)


@dataclass
class WalkInfo:
    building: str
    floor: str
    walk: str
    stages: dict[str, dict[str, Any]] = field(default_factory=dict)  # stage -> record
    #: product -> the published file the walk's current records claim (`RunView.products`)
    published: dict[str, Path] = field(default_factory=dict)
    view: RunView | None = field(default=None, repr=False)

    def walk_meta(self):
        """The walk's walk.toml fields (`RunView.walk_meta`: ingest's ``meta`` table), None
        when neither that nor walk.toml can be read (a figure then loses its start marker)."""
        if self.view is None:
            return None
        try:
            return self.view.walk_meta(self.building, self.walk)
        except Exception:  # noqa: BLE001 - a missing or damaged table: no marker, no page lost
            return None

    def manifest(self, stage: str) -> Manifest | None:
        r = self.stages.get(stage)
        return r.get("manifest") if r else None

    def table(self, stage: str, table: str | None = None) -> Path | None:
        """Path of a stage's table when the stage finished and the table exists."""
        return _stage_table(self.stages, stage, table)

    def role_table(self, role: Role) -> Path | None:
        """Path of the table playing ``role`` (`table_for`: the last stage providing it)."""
        return _role_table(self.stages, role)

    def role_manifest(self, role: Role) -> Manifest | None:
        """The manifest of the last stage providing ``role`` (None when it did not run)."""
        got = table_for(role, self.stages)
        return self.manifest(got[0]) if got else None

    def role_tables(self, role: Role) -> list[tuple[str, Path]]:
        """(stage, path) of every finished table playing ``role``, in pipeline order."""
        return [
            (s, p) for s, t in tables_for(role, self.stages) if (p := self.table(s, t)) is not None
        ]


def _role_table(stages: dict[str, dict[str, Any]], role: Role) -> Path | None:
    got = table_for(role, stages)
    return _stage_table(stages, *got) if got else None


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

    def role_manifest(self, role: Role) -> Manifest | None:
        """The manifest of the floor stage providing ``role`` (None when it did not run)."""
        got = table_for(role, self.stages)
        r = self.stages.get(got[0]) if got else None
        return r.get("manifest") if r else None


@dataclass
class BuildingInfo:
    id: str
    bdir: str | None
    source: str  # "index" (the root's index) or "run.json" (a root older than the index)
    config: dict[str, Any] | None = None  # the config of the building's latest run
    finished: str | None = None  # when that run finished (UTC)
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
    """The walk's summary notes (heading source, quality verdict) from its stage manifests.

    `pfsurvey.trajectory_accuracy.walk_info`: heading_source ("given", "rotvec", "compass", "none"),
    heading_start_deg, heading_sigma_deg, heading_usable_share, heading_reason, quality
    ("ok", "ambiguous", "lost") and quality_reasons. Keys the manifests do not carry are
    None (the report prints a dash); quality_reasons is always a list.
    """
    from pfsurvey.trajectory_accuracy import walk_info

    v: dict[str, Any] = {k: None for k in NOTE_KEYS}  # present even where no stage reports them
    v.update(walk_info(walk.stages))
    reasons = v.get("quality_reasons")
    if isinstance(reasons, str):
        reasons = [reasons]
    v["quality_reasons"] = list(reasons) if reasons else []
    return v


def lost_walks(walks: Iterable[WalkInfo]) -> set[str]:
    """Ids of the walks whose quality verdict is `LOST` (their paths are not coverage)."""
    return {w.walk for w in walks if walk_notes(w)["quality"] == LOST}


def _attach(view: RunView, r: dict[str, Any]) -> dict[str, Any]:
    r = dict(r)
    m = view.manifest(r)
    r["manifest"] = m
    r["dir"] = str(view.dir(r)) if m is not None else None
    if m is None and r["status"] in DONE:
        r["status"] = "missing"  # the record names an artefact the cache no longer holds
    return r


def collect(
    art: str | Path, view: RunView | None = None
) -> tuple[dict[str, Any], list[BuildingInfo]]:
    """The last invocation's run.json (empty when there is none) and every building of
    the artefact root's index, each with the config of its own latest run."""
    art = Path(art)
    view = view or RunView(art)
    try:
        run = json.loads((art / "run.json").read_text())
    except (OSError, ValueError):
        run = {}
    buildings: dict[str, BuildingInfo] = {}
    for bid in view.buildings:
        e = view.entry(bid)
        buildings[bid] = BuildingInfo(
            bid, view.bdir(bid), view.source, config=e.get("config"), finished=e.get("finished")
        )
    for r in view.records():
        r = _attach(view, r)
        b = buildings[r["building"]]
        f = r.get("floor")
        if not f:
            b.floors.setdefault("", FloorInfo(b.id, "", Path(), None)).stages[r["stage"]] = r
            continue
        fl = b.floors.setdefault(f, FloorInfo(b.id, f, Path(), None))
        if r.get("walk"):
            w = next((x for x in fl.walks if x.walk == r["walk"]), None)
            if w is None:
                w = WalkInfo(b.id, f, r["walk"], view=view)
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
            got = _floor_image(f.floorplan) if f.floorplan.is_file() else None
            f.image = got[0] if got else None  # source_image.png or ILC20's floor_image.png
            f.walks.sort(key=lambda w: w.walk)
        b.floors = dict(sorted(b.floors.items()))
        walks = {(fi.floor, w.walk): w for fi in b.floors.values() for w in fi.walks}
        for product, fid, wid, path in view.products(b.id):
            if fid is not None and wid is not None and (fid, wid) in walks:
                walks[(fid, wid)].published[product] = path
        out.append(b)
    return run, out


def _floor_image(floorplan: Path):
    # imported here: pfsurvey.floorplan's package init loads numba
    from pfsurvey.floorplan.files import floor_image

    return floor_image(floorplan)


def _utc(t: float | None) -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(t)) if t else DASH


def config_changes(run: dict[str, Any]) -> list[str] | None:
    """``section.key=value`` for every setting of the run's config that differs from the
    defaults (None when run.json holds no config)."""
    from pfsurvey.config import Config
    from pfsurvey.config.jsonform import json_value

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
            # "inf" (run.json's spelling) and an old run.json's Infinity both equal inf
            if not isinstance(dsec, dict) or json_value(dsec.get(k)) != json_value(v):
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
    return {
        "first": _utc(min(created)) if created else DASH,
        "last": _utc(max(created)) if created else DASH,
        "stage_s": {s: (len(v), sum(v)) for s, v in per_stage.items()},
        "total_s": sum(sum(v) for v in per_stage.values()),
        "counts": counts,
    }


def final_method() -> str | None:
    """The method of the final trajectory (the last stage providing `Role.TRAJECTORY`)."""
    got = table_for(Role.TRAJECTORY)
    if got is None:
        return None
    return trajectory_method(*got) or got[1]
