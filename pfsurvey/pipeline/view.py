"""One view of an artefact root: its buildings, their current tasks, tables and products.

`RunView` reads the cumulative index (`pfsurvey.pipeline.index`) and answers, for every
building ever run into the root, which artefact is current for each stage, walk and floor,
where its tables and published copies lie, and the walk metadata and floorplan behind them.
``status``, ``evaluate``, ``report``, ``show``, ``gc`` and `pfsurvey.api` read through it.

A root written before the index existed is read from its ``run.json`` (the buildings of
that last invocation only).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from functools import cached_property
from pathlib import Path
from typing import Any

import pandas as pd

from pfsurvey.errors import PFSurveyError
from pfsurvey.pipeline.index import read_index
from pfsurvey.pipeline.store import ArtefactStore, Manifest

__all__ = ["RunView", "NoRunError", "DONE"]

DONE = ("ok", "cached")


class NoRunError(PFSurveyError):
    """The artefact root holds no run (no index, no run.json)."""


def _legacy_entries(art: Path) -> dict[str, dict[str, Any]]:
    """Index entries rebuilt from ``run.json`` (a root written before the index)."""
    path = art / "run.json"
    if not path.exists():
        return {}
    try:
        run = json.loads(path.read_text())
        tasks = run["tasks"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise NoRunError(f"{path}: unreadable run record ({type(exc).__name__}: {exc})") from None
    out: dict[str, dict[str, Any]] = {}
    for r in tasks:
        if r.get("stage") == "plan" or not r.get("building") or not r.get("key"):
            continue
        e = out.setdefault(
            r["building"],
            {
                "building": r["building"],
                "bdir": None,
                "finished": run.get("finished"),
                "config": run.get("config"),
                "stages": run.get("stages"),
                "walks": run.get("walks"),
                "tasks": [],
            },
        )
        e["tasks"].append(dict(r))
    for e in out.values():
        _claim_products(e["tasks"])
    return out


def _claim_products(tasks: list[dict[str, Any]]) -> None:
    """Set ``published`` on records that lack it, by the registry's rule (the last
    finished stage in pipeline order that publishes a product at a place)."""
    from pfsurvey.pipeline.registry import last_publisher, load_all_stages

    stages = load_all_stages()
    places: dict[tuple, list[dict[str, Any]]] = {}
    for r in tasks:
        st = stages.get(r["stage"])
        r.setdefault("published", [])
        if st is not None and st.publish is not None and r["status"] in DONE:
            places.setdefault((st.publish.product, r.get("floor"), r.get("walk")), []).append(r)
    for (product, _f, _w), recs in places.items():
        win = last_publisher(product, [r["stage"] for r in recs])
        for r in recs:
            if r["stage"] == win and product not in r["published"]:
                r["published"].append(product)


def _is_place(rec: dict[str, Any], floor: str | None, walk: str | None) -> bool:
    if walk is not None:
        return rec.get("walk") == walk and (floor is None or rec.get("floor") == floor)
    return not rec.get("walk") and rec.get("floor") == floor


class RunView:
    """What is current under an artefact root.

    Parameters
    ----------
    art : path
        The artefact root (``pfsurvey run --out``).

    Raises
    ------
    NoRunError
        The root does not exist or holds no run.
    """

    def __init__(self, art: str | Path):
        self.art = Path(art)
        if not self.art.is_dir():
            raise NoRunError(f"{self.art}: no such artefact root")
        self.entries: dict[str, dict[str, Any]] = read_index(self.art)
        #: where the records come from: "index", or "run.json" for a root older than it
        self.source = "index" if self.entries else "run.json"
        if not self.entries:
            self.entries = _legacy_entries(self.art)
        if not self.entries and not (self.art / "run.json").exists():
            raise NoRunError(
                f"{self.art}: no index and no run.json (has `pfsurvey run` been run here?)"
            )
        self._manifests: dict[tuple[str, str], Manifest | None] = {}
        self._meta: dict[tuple[str, str], Any] = {}

    @cached_property
    def store(self) -> ArtefactStore:
        return ArtefactStore(self.art)

    # ---- buildings and records
    @property
    def buildings(self) -> list[str]:
        return sorted(self.entries)

    def entry(self, building: str) -> dict[str, Any]:
        try:
            return self.entries[building]
        except KeyError:
            raise KeyError(
                f"{self.art}: no building {building!r} (known: "
                f"{', '.join(self.buildings) or 'none'})"
            ) from None

    def bdir(self, building: str) -> str | None:
        """The building directory of its latest run (from the index or its manifests)."""
        e = self.entry(building)
        if e.get("bdir"):
            return e["bdir"]
        for r in e["tasks"]:
            m = self.manifest(r)
            if m is not None and m.identity.get("bdir"):
                e["bdir"] = m.identity["bdir"]
                return e["bdir"]
        return None

    def records(
        self,
        building: str | None = None,
        floor: str | None = None,
        walk: str | None = None,
        stage: str | None = None,
        done: bool = False,
    ) -> Iterator[dict[str, Any]]:
        """Task records (as in run.json) of the current artefacts, filtered; ``done``
        keeps the finished ones (ok or cached)."""
        for b in [building] if building else self.buildings:
            for r in self.entry(b)["tasks"]:
                if (
                    (floor is None or r.get("floor") == floor)
                    and (walk is None or r.get("walk") == walk)
                    and (stage is None or r["stage"] == stage)
                    and (not done or r["status"] in DONE)
                ):
                    yield r

    def find(
        self, stage: str, building: str, floor: str | None = None, walk: str | None = None
    ) -> dict[str, Any] | None:
        """The current record of one task, None when there is none: a walk's (``walk``
        given; ``floor`` optional), a floor's (``floor`` only) or the building's (neither)."""
        for r in self.records(building, stage=stage):
            if _is_place(r, floor, walk):
                return r
        return None

    def keys(self) -> set[tuple[str, str]]:
        """(stage, key) of every artefact a current index entry references."""
        return {
            (r["stage"], r["key"])
            for e in self.entries.values()
            for r in e["tasks"]
            if r.get("key")
        }

    # ---- artefacts
    def manifest(self, rec: dict[str, Any]) -> Manifest | None:
        """The manifest of a record's artefact when it is complete and intact."""
        if not rec.get("key"):
            return None
        k = (rec["stage"], rec["key"])
        if k not in self._manifests:
            self._manifests[k] = self.store.lookup(*k)
        return self._manifests[k]

    def dir(self, rec: dict[str, Any]) -> Path:
        return self.store.dir_for(rec["stage"], rec["key"])

    def table_path(self, rec: dict[str, Any], table: str | None = None) -> Path:
        return self.dir(rec) / f"{table or rec['stage']}.parquet"

    def tables(self, rec: dict[str, Any]) -> tuple[str, ...]:
        m = self.manifest(rec)
        return m.tables if m is not None else ()

    def read(
        self,
        stage: str,
        building: str,
        floor: str | None = None,
        walk: str | None = None,
        table: str | None = None,
    ) -> pd.DataFrame:
        """One table of a current artefact (default: the stage's main table).

        Raises
        ------
        KeyError
            No current artefact of that task, or it has no such table.
        """
        from pfsurvey.files import read_table

        rec = self.find(stage, building, floor, walk)
        where = "/".join(x for x in (building, floor, walk) if x)
        if rec is None or rec["status"] not in DONE:
            raise KeyError(f"{self.art}: no current {stage} artefact for {where}")
        table = table or stage
        if table not in self.tables(rec):
            raise KeyError(
                f"{self.art}: the {stage} artefact of {where} has no table {table!r} "
                f"(tables: {', '.join(self.tables(rec)) or 'none'})"
            )
        return read_table(self.table_path(rec, table))

    def published(
        self, product: str, building: str, floor: str | None = None, walk: str | None = None
    ) -> Path | None:
        """The published file of a walk or floor (for a building-wide product such as the
        fingerprint database, its folder) that a current record claims; None when none does."""
        for p, f, w, path in self.products(building):
            if p == product and (f is None or _is_place({"floor": f, "walk": w}, floor, walk)):
                return path
        return None

    def products(self, building: str) -> list[tuple[str, str | None, str | None, Path]]:
        """(product, floor, walk, path) of every published output a current record claims."""
        from pfsurvey.pipeline.publish import published_path

        out = []
        for r in self.records(building):
            for p in r.get("published", ()):
                path = (
                    self.art / p
                    if r.get("floor") is None
                    else published_path(self.art, p, building, r.get("floor"), r.get("walk"))
                )
                out.append((p, r.get("floor"), r.get("walk"), path))
        return out

    # ---- raw inputs behind the artefacts
    def walk_meta(self, building: str, walk: str):
        """The walk's `WalkMeta`, from the current ``walk_meta`` table (ingest's ``meta``),
        else from its walk.toml."""
        from pfsurvey.files import read_table
        from pfsurvey.io.building import read_walk_toml, walk_dir
        from pfsurvey.pipeline.context import meta_from_table
        from pfsurvey.pipeline.registry import Role, provider

        k = (building, walk)
        if k not in self._meta:
            prov = provider(Role.WALK_META)
            rec = self.find(prov[0], building, walk=walk) if prov is not None else None
            if prov is not None and rec is not None and prov[1] in self.tables(rec):
                self._meta[k] = meta_from_table(read_table(self.table_path(rec, prov[1])))
            else:
                bdir = self.bdir(building)
                self._meta[k] = read_walk_toml(walk_dir(bdir, walk) / "walk.toml") if bdir else None
        return self._meta[k]

    def floorplan(self, building: str, floor: str):
        """The floor's `Floorplan` (cached per process), None when it cannot be loaded."""
        from pfsurvey.io.building import floor_dir
        from pfsurvey.pipeline.context import load_floorplan_cached

        bdir = self.bdir(building)
        if bdir is None:
            return None
        try:
            return load_floorplan_cached(
                str((floor_dir(bdir, floor) / "floorplan.geojson").resolve())
            )
        except Exception:  # noqa: BLE001 - a missing or broken floorplan: no room lookups
            return None
