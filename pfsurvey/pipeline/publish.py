"""Published outputs (DESIGN.md section 3), copied out of the cache after a stage runs.

    <art>/trajectories/<building>/<floor>/<walk>.parquet   t_ms, x_m, y_m, heading_rad
    <art>/survey_points/<building>/<floor>/<walk>.parquet  t_ms, bssid, rssi_dbm, x_m, y_m
    <art>/maps/<building>/<floor>.parquet                  x_m, y_m, bssid, mean_dbm, var_db2
    <art>/fingerprints/{maps,survey_points,provenance}/building=<b>/floor=<f>/part-0.parquet
        the hive-partitioned database (`pfsurvey.maps.fingerprints`): each building's
        tables are a new version directory behind an atomically replaced link

Each published file carries the producing task's cache key in its Parquet metadata
(``pfsurvey_key``); it is rewritten (atomically) only when that key changes. When several
stages publish one product, the last in pipeline order wins (PF2 supersedes PF1).
"""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq

from pfsurvey.io.building import read_table, write_table

__all__ = ["PUBLISHERS", "publish", "published_path"]

#: stage -> (product, columns of its main table to publish)
PUBLISHERS: dict[str, tuple[str, tuple[str, ...]]] = {
    "pf1": ("trajectories", ("t_ms", "x_m", "y_m", "heading_rad")),
    "pf2": ("trajectories", ("t_ms", "x_m", "y_m", "heading_rad")),
    "survey_points": ("survey_points", ("t_ms", "bssid", "rssi_dbm", "x_m", "y_m")),
    "gpmap": ("maps", ("x_m", "y_m", "bssid", "mean_dbm", "var_db2")),
    "fingerprints": ("fingerprints", ()),  # the versioned database, see below
}

UNITS = {"t_ms": "ms", "x_m": "m", "y_m": "m", "heading_rad": "rad", "rssi_dbm": "dBm",
         "mean_dbm": "dBm", "var_db2": "dB^2"}


def published_path(art: str | Path, product: str, building: str, floor: str | None,
                   walk: str | None) -> Path:
    base = Path(art) / product / building
    return base / f"{floor}.parquet" if walk is None else base / floor / f"{walk}.parquet"


def _current_key(path: Path) -> str | None:
    try:
        md = pq.read_schema(path).metadata or {}
    except (FileNotFoundError, OSError):
        return None
    v = md.get(b"pfsurvey_key")
    return v.decode() if v else None


def publish(product: str, spec, store) -> Path | None:
    """Copy the task's main table to its published place if not already current."""
    manifest = store.lookup(spec.stage, spec.key)
    if manifest is None or manifest.status != "ok":
        return None
    _, columns = PUBLISHERS[spec.stage]
    if product == "fingerprints":
        from pfsurvey.maps.fingerprints import TABLES, publish_fingerprints

        d = store.dir_for(spec.stage, spec.key)
        tables = {t: read_table(d / f"{t}.parquet") for t in TABLES
                  if (d / f"{t}.parquet").exists()}
        return publish_fingerprints(spec.art, spec.building, tables, key=spec.key)
    dest = published_path(spec.art, product, spec.building, spec.floor, spec.walk)
    if _current_key(dest) == spec.key:
        return dest
    df = read_table(store.dir_for(spec.stage, spec.key) / f"{spec.stage}.parquet")
    write_table(dest, df[list(columns)], units=UNITS,
                metadata={"pfsurvey_key": spec.key, "pfsurvey_stage": spec.stage})
    return dest
