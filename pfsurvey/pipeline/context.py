"""What a stage function sees: its inputs as artefact paths, the walk/floor, helpers."""

from __future__ import annotations

import hashlib
import logging
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pfsurvey.config import Config
from pfsurvey.io.building import BuildingMeta, WalkMeta, floor_dir, read_table, read_walk_toml, walk_dir

__all__ = ["StageContext", "InputRef", "load_floorplan_cached"]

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

    # ---- inputs
    def has(self, stage: str, walk: str | None = None) -> bool:
        """True when ``stage`` produced an artefact (it may have been skipped)."""
        return any(not r.skipped and (walk is None or r.walk == walk)
                   for r in self.inputs.get(stage, []))

    def ref(self, stage: str, walk: str | None = None) -> InputRef:
        refs = [r for r in self.inputs.get(stage, []) if walk is None or r.walk == walk]
        if not refs:
            raise KeyError(f"{self.stage}: no input {stage!r}" + (f" for walk {walk}" if walk else ""))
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
        return read_walk_toml(walk_dir(self.bdir, walk or self.walk) / "walk.toml")

    def floorplan(self, floor: str | None = None):
        """The floor's `pfsurvey.floorplan.model.Floorplan` (cached per process)."""
        fdir = floor_dir(self.bdir, floor or self.floor)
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
