"""What a stage function sees: its inputs as artefact paths, the walk/floor, helpers.

Raw inputs are read once: the walk's metadata comes from the ``meta`` table its ingest
artefact holds (`walk_meta`; walk.toml only for the stage that provides it), the floorplan
from a per-process cache (`floorplan`).
"""

from __future__ import annotations

import hashlib
import json
import logging
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pfsurvey.config import Config
from pfsurvey.files import read_table
from pfsurvey.io.building import (
    WALK_TOML_KEYS,
    BuildingMeta,
    WalkMeta,
    floor_dir,
    read_walk_toml,
    walk_dir,
)

__all__ = [
    "StageContext",
    "InputRef",
    "load_floorplan_cached",
    "meta_table",
    "meta_from_table",
    "META_COLUMNS",
]

#: the ``meta`` table: walk.toml's fields (`pfsurvey.io.building.WalkMeta`) as one row;
#: ``extra`` is its JSON text
META_COLUMNS = WALK_TOML_KEYS


def meta_table(meta: WalkMeta) -> pd.DataFrame:
    """walk.toml as a one-row table (start pose in m and rad; NaN/null where not given)."""
    row = {
        "id": meta.id,
        "floor": meta.floor,
        "start_x_m": float(meta.start_x_m),
        "start_y_m": float(meta.start_y_m),
        "start_heading_rad": (
            np.nan if meta.start_heading_rad is None else float(meta.start_heading_rad)
        ),
        "start_room": meta.start_room,
        "truth_kind": meta.truth_kind,
        "source": meta.source,
        "extra": json.dumps(meta.extra or {}, sort_keys=True, default=str),
    }
    df = pd.DataFrame([row], columns=list(META_COLUMNS))
    for c in ("start_room", "truth_kind"):
        df[c] = df[c].astype(object)
    return df


def meta_from_table(df: pd.DataFrame) -> WalkMeta:
    """The `WalkMeta` a `meta_table` holds."""
    r = df.iloc[0]

    def text(v):
        return None if v is None or (isinstance(v, float) and np.isnan(v)) else str(v)

    h = float(r["start_heading_rad"])
    return WalkMeta(
        id=str(r["id"]),
        floor=str(r["floor"]),
        start_x_m=float(r["start_x_m"]),
        start_y_m=float(r["start_y_m"]),
        start_heading_rad=None if np.isnan(h) else h,
        start_room=text(r["start_room"]),
        truth_kind=text(r["truth_kind"]),
        source=str(r["source"]),
        extra=json.loads(r["extra"] or "{}"),
    )


log = logging.getLogger("pfsurvey")


@dataclass(frozen=True)
class InputRef:
    """One upstream artefact: its stage, walk (None for floor/building scope) and directory."""

    stage: str
    walk: str | None
    floor: str | None
    path: Path  # artefact directory holding <table>.parquet files and manifest.json
    skipped: bool = False

    def table_path(self, table: str | None = None) -> Path:
        return self.path / f"{table or self.stage}.parquet"


@lru_cache(maxsize=32)
def load_floorplan_cached(path: str):
    """Load a `pfsurvey.floorplan.Floorplan` once per process (it holds numba-ready arrays)."""
    from pfsurvey.floorplan.model import Floorplan

    return Floorplan.from_geojson(path)


@dataclass
class StageContext:
    """Inputs and helpers of one task.

    Attributes
    ----------
    stage : str
    bdir : Path
        Building directory (raw inputs).
    building : BuildingMeta
    floor, walk : str or None
        The task's floor and walk (walk is None for floor/building scope).
    inputs : dict of str -> list of InputRef
        Upstream artefacts by stage name: one for a walk-scope input, one per walk for a
        floor-scope task reading walk artefacts.
    config : Config
        The whole config (a stage's cache key covers only its own section).
    """

    stage: str
    bdir: Path
    building: BuildingMeta
    floor: str | None
    walk: str | None
    inputs: dict[str, list[InputRef]]
    config: Config
    notes: dict[str, Any] = field(default_factory=dict)
    _meta: dict[str | None, WalkMeta] = field(default_factory=dict, repr=False)

    # ---- inputs
    def has(self, stage: str, walk: str | None = None) -> bool:
        """True when ``stage`` produced an artefact (it may have been skipped)."""
        return any(
            not r.skipped and (walk is None or r.walk == walk) for r in self.inputs.get(stage, [])
        )

    def ref(self, stage: str, walk: str | None = None) -> InputRef:
        refs = [r for r in self.inputs.get(stage, []) if walk is None or r.walk == walk]
        if not refs:
            raise KeyError(
                f"{self.stage}: no input {stage!r}" + (f" for walk {walk}" if walk else "")
            )
        return refs[0]

    def path(self, stage: str, table: str | None = None, walk: str | None = None) -> Path:
        return self.ref(stage, walk).table_path(table)

    def read(self, stage: str, table: str | None = None, walk: str | None = None) -> pd.DataFrame:
        """Read an upstream table (default: the stage's main table)."""
        return read_table(self.path(stage, table, walk))

    def refs(self, stage: str) -> list[InputRef]:
        """All non-skipped artefacts of ``stage`` (floor scope: one per walk)."""
        return [r for r in self.inputs.get(stage, []) if not r.skipped]

    # ---- raw inputs
    @property
    def walk_dir(self) -> Path:
        assert self.walk is not None
        return walk_dir(self.bdir, self.walk)

    @property
    def floor_dir(self) -> Path:
        assert self.floor is not None
        return floor_dir(self.bdir, self.floor)

    def walk_meta(self, walk: str | None = None) -> WalkMeta:
        """The walk's walk.toml contents, from the ``walk_meta`` table of the input that
        provides it (ingest's ``meta``); walk.toml itself only for a task without one."""
        from pfsurvey.pipeline.registry import Role, provider

        walk = walk or self.walk
        assert walk is not None, "walk_meta: a floor or building task must name the walk"
        cache = self._meta
        if walk not in cache:
            prov = provider(Role.WALK_META, self.inputs)
            if prov is None:
                cache[walk] = read_walk_toml(walk_dir(self.bdir, walk) / "walk.toml")
            else:
                cache[walk] = meta_from_table(self.read(prov[0], prov[1], walk=walk))
        return cache[walk]

    def final(self, product: str) -> str:
        """The input stage whose ``product`` wins among the artefacts this task has (the
        final trajectory: `pfsurvey.pipeline.registry.last_publisher`)."""
        from pfsurvey.pipeline.registry import last_publisher

        name = last_publisher(product, [s for s in self.inputs if self.has(s)])
        if name is None:
            raise KeyError(f"{self.stage}: no input publishes {product!r}")
        return name

    def floorplan(self, floor: str | None = None):
        """The floor's `pfsurvey.floorplan.model.Floorplan` (cached per process)."""
        floor = floor or self.floor
        assert floor is not None, "floorplan: a building task must name the floor"
        fdir = floor_dir(self.bdir, floor)
        p = (fdir / "floorplan.geojson").resolve()
        return load_floorplan_cached(str(p))

    # ---- helpers
    def rng(self, seed: int, salt: str = "") -> np.random.Generator:
        """A generator seeded by ``seed`` and this task's identity (stable across runs)."""
        ident = f"{self.building.id}/{self.floor}/{self.walk}/{self.stage}/{salt}".encode()
        digest = int.from_bytes(hashlib.sha256(ident).digest()[:8], "little")
        return np.random.default_rng([int(seed) & 0xFFFFFFFF, digest])

    def warn(self, msg: str) -> None:
        """Record a warning (kept in the manifest and run.json) and log it."""
        self.notes.setdefault("warnings", []).append(msg)
        log.warning("%s %s/%s: %s", self.stage, self.building.id, self.walk or self.floor, msg)

    def note(self, key: str, value: Any) -> None:
        """Record a JSON-able figure in the manifest (e.g. depletion recoveries)."""
        self.notes[key] = value
