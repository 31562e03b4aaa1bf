"""Planning: buildings x registered stages -> task specs with their cache keys.

Every cache key is computed before anything runs, from: stage name, its explicit
STAGE_VERSION, the package version, the stage's config section, the keys of its upstream
tasks, and the hashes of the raw inputs it reads (walk files for a stage with no upstream,
the floor directory for every stage: floorplan and reference survey). Keys do not depend
on outputs, so a no-op rerun is decided without starting a scheduler.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from pfsurvey import __version__
from pfsurvey.config import Config, cache_section
from pfsurvey.errors import InputError
from pfsurvey.io.building import BuildingMeta, floor_dir, read_building, walk_dir
from pfsurvey.pipeline.registry import Stage, last_publisher, load_all_stages, topo_order
from pfsurvey.pipeline.store import ArtefactStore

__all__ = ["TaskSpec", "Plan", "make_plan", "task_id", "check_force", "check_bdirs", "check_walks"]


def task_id(stage: str, building: str, floor: str | None, walk: str | None) -> str:
    return f"{stage}|{building}|{floor or '-'}|{walk or '-'}"


@dataclass(frozen=True)
class TaskSpec:
    """One task of the graph. Small and picklable: paths and ids, never tables."""

    id: str
    stage: str
    building: str
    floor: str | None
    walk: str | None
    bdir: str
    art: str
    key: str
    deps: tuple[str, ...]
    config: Config
    publish: tuple[str, ...] = ()  # products this task publishes (e.g. "trajectories")
    #: recompute even when cached (``run --force``): the task's stage was named, or an
    #: upstream task is forced
    force: bool = False


@dataclass
class Plan:
    tasks: list[TaskSpec]
    failures: list[dict]  # buildings that could not be planned (bad building.toml ...)
    buildings: dict[str, BuildingMeta]

    def by_id(self) -> dict[str, TaskSpec]:
        return {t.id: t for t in self.tasks}


def _key(parts: dict) -> str:
    blob = json.dumps(parts, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:32]


def _files(d: Path) -> list[Path]:
    return (
        sorted(p for p in d.iterdir() if p.is_file() and not p.name.startswith("."))
        if d.is_dir()
        else []
    )


def _select(stages: dict[str, Stage], wanted: Iterable[str] | None) -> list[Stage]:
    order = topo_order(stages)
    if not wanted:
        return order
    need: set[str] = set()

    def add(n: str) -> None:
        if n in need or n not in stages:
            return
        need.add(n)
        for u in stages[n].upstream:
            add(u)

    for w in wanted:
        if w not in stages:
            raise KeyError(f"unknown stage {w!r} (known: {', '.join(stages)})")
        add(w)
    return [s for s in order if s.name in need]


def check_bdirs(bdirs: list[str | Path]) -> None:
    """InputError naming the first of ``bdirs`` that is not a directory."""
    for b in bdirs:
        if not Path(b).is_dir():
            raise InputError(
                b,
                "building directory not found"
                if not Path(b).exists()
                else "not a directory (expected a building directory)",
            )


def check_walks(plan: Plan, walks: Iterable[str] | None, bdirs: list[str | Path]) -> None:
    """InputError naming the ``--walk`` ids that no planned building has."""
    if not walks:
        return
    known = {w for meta in plan.buildings.values() for w, _ in meta.walks}
    unknown = [w for w in dict.fromkeys(walks) if w not in known]
    if unknown:
        raise InputError(
            ", ".join(str(b) for b in bdirs),
            f"--walk {', '.join(map(repr, unknown))}: no such walk "
            f"(known: {', '.join(sorted(known)[:10])}"
            f"{', ...' if len(known) > 10 else ''})",
        )


def check_force(force: Iterable[str] | None, selected: list[Stage]) -> frozenset[str]:
    """The stages named by ``run --force``; ValueError naming any that this run does not run."""
    names = {s.name for s in selected}
    wanted = frozenset(force or ())
    bad = sorted(wanted - names)
    if bad:
        raise ValueError(
            f"--force {', '.join(bad)}: not among the stages this run runs "
            f"({', '.join(s.name for s in selected)})"
        )
    return wanted


def publishers(selected: list[Stage]) -> dict[str, str]:
    """Product -> the last selected stage that publishes it (PF2 supersedes PF1)."""
    names = [s.name for s in selected]
    products = {s.publish.product for s in selected if s.publish is not None}
    return {p: st for p in sorted(products) if (st := last_publisher(p, names)) is not None}


def make_plan(
    bdirs: Iterable[str | Path],
    art: str | Path,
    config: Config,
    stages: Iterable[str] | None = None,
    walks: Iterable[str] | None = None,
    store: ArtefactStore | None = None,
    force: Iterable[str] | None = None,
) -> Plan:
    """Build task specs for every building, floor and walk.

    Parameters
    ----------
    bdirs : building directories
    art : artefact root
    config : Config
    stages : stage names to run (with their upstream); default all registered
    walks : run walk-scope stages for these walk ids only (floor/building stages are not run)
    store : the artefact store whose raw-input hash memo planning uses
    force : stage names whose tasks are recomputed even when cached; every task downstream
        of a forced one is forced too (its key is unchanged, but its input may not be)
    """
    registry = load_all_stages()
    selected = _select(registry, stages)
    forced = check_force(force, selected)
    pub = publishers(selected)
    store = store or ArtefactStore(art)
    walk_filter = set(walks) if walks else None
    tasks: list[TaskSpec] = []
    failures: list[dict] = []
    buildings: dict[str, BuildingMeta] = {}
    for bdir in bdirs:
        bdir = Path(bdir)
        try:
            meta = read_building(bdir)
        except InputError as exc:
            failures.append(
                {
                    "stage": "plan",
                    "building": str(bdir),
                    "floor": None,
                    "walk": None,
                    "status": "failed",
                    "elapsed_s": 0.0,
                    "error": str(exc),
                }
            )
            continue
        if meta.id in buildings:
            failures.append(
                {
                    "stage": "plan",
                    "building": meta.id,
                    "floor": None,
                    "walk": None,
                    "status": "failed",
                    "elapsed_s": 0.0,
                    "error": f"{bdir}: building id {meta.id!r} given twice",
                }
            )
            continue
        buildings[meta.id] = meta
        floor_hash = {f: store.hash_inputs(_files(floor_dir(bdir, f))) for f in meta.floors}
        for fl, north in meta.north_deg:  # building.toml's north is a floor input too
            floor_hash[fl] += f"@north={north!r}"
        raw_hash: dict[str, str] = {}
        keys: dict[str, str] = {}
        forced_ids: set[str] = set()
        for st in selected:
            section = cache_section(st.config, config.section(st.config)) if st.config else None
            base = {
                "stage": st.name,
                "version": st.version,
                "package": __version__,
                "config": section,
            }
            if walk_filter is not None and st.scope != "walk":
                continue  # a walk selection runs walk stages only
            units: list[tuple[str | None, str | None]]
            if st.scope == "walk":
                units = [(w, f) for w, f in meta.walks if walk_filter is None or w in walk_filter]
            elif st.scope == "floor":
                units = [(None, f) for f in meta.floors]
            else:
                units = [(None, None)]
            for w, f in units:
                deps = []
                for u in st.upstream:
                    if u not in registry or registry[u] not in selected:
                        continue
                    us = registry[u]
                    if us.scope == "walk" and w is not None:
                        cand = [task_id(u, meta.id, f, w)]
                    elif us.scope == "walk":
                        cand = [
                            task_id(u, meta.id, ff, ww)
                            for ww, ff in meta.walks
                            if f is None or ff == f
                        ]
                    elif us.scope == "floor":
                        cand = [
                            task_id(u, meta.id, ff, None)
                            for ff in meta.floors
                            if f is None or ff == f
                        ]
                    else:
                        cand = [task_id(u, meta.id, None, None)]
                    deps += [c for c in cand if c in keys]
                parts = dict(base, upstream=sorted(keys[d] for d in deps))
                if not st.upstream and w is not None:
                    if w not in raw_hash:
                        raw_hash[w] = store.hash_inputs(_files(walk_dir(bdir, w)))
                    parts["raw"] = raw_hash[w]
                parts["floors"] = sorted(
                    floor_hash[ff] for ff in meta.floors if f is None or ff == f
                )
                tid = task_id(st.name, meta.id, f, w)
                keys[tid] = _key(parts)
                if st.name in forced or any(d in forced_ids for d in deps):
                    forced_ids.add(tid)
                tasks.append(
                    TaskSpec(
                        id=tid,
                        stage=st.name,
                        building=meta.id,
                        floor=f,
                        walk=w,
                        bdir=str(bdir.resolve()),
                        art=str(Path(art).resolve()),
                        key=keys[tid],
                        deps=tuple(deps),
                        config=config,
                        publish=tuple(p for p, s in pub.items() if s == st.name),
                        force=tid in forced_ids,
                    )
                )
    store.save_hashes()
    return Plan(tasks=tasks, failures=failures, buildings=buildings)
