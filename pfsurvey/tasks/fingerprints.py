"""Stage ``fingerprints``: the building-wide fingerprint database.

Inputs: every floor's ``gpmap`` and every walk's ``survey_points``. Output tables (each
with ``building`` and ``floor`` columns): ``maps`` (``x_m, y_m, bssid, mean_dbm,
var_db2``), ``survey_points`` (``walk, t_ms, scan_t_ms, bssid, rssi_dbm, x_m, y_m``) and
``provenance`` (one row per floor: ``walks`` (comma-separated ids), ``n_walks``,
``config_hash`` (of the survey_points and gpmap sections), ``code_version``,
``created_utc``, ``schema_version``, ``n_points``, ``n_aps``), plus ``fingerprints``, the
per-floor summary. `pfsurvey.pipeline.fingerprint_db.publish_fingerprints` writes them as
hive-partitioned Parquet under ``<art>/fingerprints/`` (the pipeline's publish step calls
it with these tables).
"""

from __future__ import annotations

import hashlib
import json
import time

import pandas as pd

from pfsurvey import __version__
from pfsurvey.config import FingerprintsConfig, section_hash
from pfsurvey.errors import StageSkipped
from pfsurvey.io.building import read_table
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import Publish, Table, stage

__all__ = ["fingerprints", "STAGE_VERSION", "SP_COLUMNS"]

STAGE_VERSION = 1
SP_COLUMNS = ["walk", "t_ms", "scan_t_ms", "bssid", "rssi_dbm", "x_m", "y_m"]


def publish_database(art, building: str, tables, key: str, force: bool = False):
    """Publish the database tables (`pfsurvey.pipeline.fingerprint_db.publish_fingerprints`)."""
    from pfsurvey.pipeline.fingerprint_db import publish_fingerprints

    return publish_fingerprints(art, building, tables, key=key, force=force)


@stage(
    "fingerprints",
    version=STAGE_VERSION,
    scope="building",
    inputs=("gpmap", "survey_points"),
    config="fingerprints",
    publish=Publish(
        "fingerprints", writer=publish_database, tables=("maps", "survey_points", "provenance")
    ),
    outputs=(
        Table(
            "fingerprints",
            None,
            ("building", "floor", "n_points", "n_aps", "n_walks"),
            units={"building": "", "floor": "", "n_points": "1", "n_aps": "1", "n_walks": "1"},
            doc="one floor's counts in the database",
        ),
        Table(
            "maps",
            None,
            ("x_m", "y_m", "bssid", "mean_dbm", "var_db2", "building", "floor"),
            doc="the database's maps: an AP's RSS at a grid point of a floor",
        ),
        Table(
            "survey_points",
            None,
            ("walk", "t_ms", "scan_t_ms", "bssid", "rssi_dbm", "x_m", "y_m", "building", "floor"),
            doc="the database's labelled readings",
        ),
        Table(
            "provenance",
            None,
            ("building", "floor", "walks", "n_walks", "config_hash", "code_version"),
            units={"building": "", "floor": "", "walks": "", "n_walks": "1"},
            doc="what each floor's entries were made from",
        ),
    ),
)
def fingerprints(ctx: StageContext, cfg: FingerprintsConfig) -> dict[str, pd.DataFrame]:
    """Collect the building's maps and labelled survey points with their provenance."""
    b = ctx.building.id
    maps, points = [], []
    for r in ctx.refs("gpmap"):
        m = read_table(r.table_path("gpmap"))
        if len(m):  # a floor whose map is empty (no AP heard often enough) has nothing to publish
            maps.append(m.assign(building=b, floor=r.floor))
    for r in ctx.refs("survey_points"):
        sp = read_table(r.table_path("survey_points")).assign(walk=r.walk)
        points.append(sp[SP_COLUMNS].assign(building=b, floor=r.floor))
    if not maps:
        raise StageSkipped(
            "no floor of this building has a non-empty map (gpmap's warning says why, "
            "naming gpmap.min_points; so does the report's floor page)"
        )
    maps_df = pd.concat(maps, ignore_index=True)
    sp_df = (
        pd.concat(points, ignore_index=True)
        if points
        else pd.DataFrame(columns=SP_COLUMNS + ["building", "floor"])
    )
    cfg_hash = hashlib.sha256(
        json.dumps(
            {
                "survey_points": section_hash(ctx.config.survey_points, "survey_points"),
                "gpmap": section_hash(ctx.config.gpmap, "gpmap"),
            },
            sort_keys=True,
        ).encode()
    ).hexdigest()[:16]
    created = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    rows = []
    for floor, m in maps_df.groupby("floor", sort=True):
        walks = sorted(sp_df.loc[sp_df["floor"] == floor, "walk"].astype(str).unique())
        rows.append(
            {
                "building": b,
                "floor": floor,
                "walks": ",".join(walks),
                "n_walks": len(walks),
                "config_hash": cfg_hash,
                "code_version": __version__,
                "created_utc": created,
                "schema_version": int(cfg.schema_version),
                "n_points": int(m[["x_m", "y_m"]].drop_duplicates().shape[0]),
                "n_aps": int(m["bssid"].nunique()),
            }
        )
    prov = pd.DataFrame(rows)
    ctx.note("floors", prov["floor"].tolist())
    return {
        "fingerprints": prov[["building", "floor", "n_points", "n_aps", "n_walks"]],
        "maps": maps_df,
        "survey_points": sp_df,
        "provenance": prov,
    }
