"""The Python API: the published and cached tables of an artefact root.

After ``pfsurvey demo`` (building ``sim-small-7``, walks ``F1_w01`` and ``F2_w01``):

>>> from pfsurvey import api
>>> art = api.open("pfsurvey-demo/art")
>>> art.buildings
['sim-small-7']
>>> art.walks("sim-small-7")["F1_w01"]  # a dict: walk id -> floor id
'F1'
>>> traj = art.trajectory("sim-small-7", "F1_w01")
>>> list(traj.columns)
['t_ms', 'x_m', 'y_m', 'heading_rad']
>>> str(traj["t_ms"].dtype)
'int64'

Everything is read through the root's index (`pfsurvey.pipeline.view.RunView`): the
current artefacts of every building ever run into the root. Positions are metres in the
floor frame; headings radians, 0 = +x, counter-clockwise; times ``t_ms`` in the input
clock (docs/contract.md).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from pfsurvey.pipeline.registry import Role, load_all_stages, product_for
from pfsurvey.pipeline.view import RunView

__all__ = ["open", "Artefacts"]


class Artefacts:
    """An opened artefact root (`open`).

    Attributes
    ----------
    view : RunView
        The index behind it (records, manifests, paths).
    """

    def __init__(self, art: str | Path):
        self.view = RunView(art)
        self.root = self.view.art

    @property
    def buildings(self) -> list[str]:
        """Ids of every building run into the root."""
        return self.view.buildings

    def walks(self, building: str) -> dict[str, str]:
        """The building's walks, as a dict: walk id -> floor id (its current artefacts).

        Returns
        -------
        dict of str to str
            E.g. ``{"F1_w01": "F1", "F2_w01": "F2"}`` after ``pfsurvey demo``.
        """
        return {r["walk"]: r["floor"] for r in self.view.records(building) if r.get("walk")}

    def floors(self, building: str) -> list[str]:
        return sorted({r["floor"] for r in self.view.records(building) if r.get("floor")})

    def _published(
        self, product: str, building: str, floor: str | None, walk: str | None
    ) -> pd.DataFrame:
        from pfsurvey.files import read_table

        path = self.view.published(product, building, floor, walk)
        if path is None or not path.exists():
            where = "/".join(x for x in (building, floor, walk) if x)
            raise KeyError(f"{self.root}: no published {product} for {where}")
        return read_table(path)

    def trajectory(self, building: str, walk: str) -> pd.DataFrame:
        """The walk's published trajectory: t_ms (int64), x_m, y_m (m), heading_rad."""
        return self._published("trajectories", building, None, walk)

    def survey_points(self, building: str, walk: str) -> pd.DataFrame:
        """The walk's labelled WiFi readings: t_ms, bssid, rssi_dbm (dBm), x_m, y_m (m)."""
        return self._published(str(product_for(Role.SURVEY_POINTS)), building, None, walk)

    def map(self, building: str, floor: str) -> pd.DataFrame:
        """The floor's signal map: x_m, y_m (m), bssid, mean_dbm (dBm), var_db2 (dB^2)."""
        return self._published(str(product_for(Role.MAP)), building, floor, None)

    def fingerprints(self, building: str) -> dict[str, pd.DataFrame]:
        """The building's fingerprint database, table name -> DataFrame (``maps``,
        ``survey_points``, ``provenance``; `pfsurvey.pipeline.fingerprint_db`)."""
        from pfsurvey.pipeline.fingerprint_db import read_database

        db = read_database(self.root)
        out = {}
        for name, df in db.items():
            if "building" in df:
                df = df[df["building"].astype(str) == building].reset_index(drop=True)
            out[name] = df
        if not any(len(df) for df in out.values()):
            raise KeyError(f"{self.root}: no fingerprints for building {building!r}")
        return out

    def table(
        self,
        stage: str,
        building: str,
        floor: str | None = None,
        walk: str | None = None,
        table: str | None = None,
    ) -> pd.DataFrame:
        """Any table of any stage's current artefact (default: the stage's main table),
        e.g. ``table("steps", "demo", walk="F1_w00", table="heading")``."""
        if stage not in load_all_stages():
            raise KeyError(f"unknown stage {stage!r} (known: {', '.join(load_all_stages())})")
        return self.view.read(stage, building, floor, walk, table)

    def tables(
        self, stage: str, building: str, floor: str | None = None, walk: str | None = None
    ) -> tuple[str, ...]:
        """Names of the tables one current artefact holds."""
        rec = self.view.find(stage, building, floor, walk)
        return self.view.tables(rec) if rec is not None else ()


def open(art: str | Path) -> Artefacts:  # noqa: A001 - api.open reads like io.open
    """Open an artefact root (``pfsurvey run --out``) for reading."""
    return Artefacts(art)
