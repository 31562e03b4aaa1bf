"""Locating a walk's WiFi scans on a floor map the pipeline published (`pfsurvey locate`).

The positioning itself is `pfsurvey.maps.locate`; this module finds the published map of
the floor under an artefact root, which is the pipeline's layout, not the map algorithm's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pfsurvey.maps.locate import locate_scans

__all__ = ["locate_walk"]


def locate_walk(
    art: str | Path, bdir: str | Path, walk: str, floor: str | None = None, config=None
) -> pd.DataFrame:
    """`pfsurvey locate`: position a walk's WiFi scans on a published floor map.

    Parameters
    ----------
    art : path
        Artefact root holding ``maps/<building>/<floor>.parquet``.
    bdir : path
        Building directory holding ``walks/<walk>/wifi.parquet`` (and optional truth).
    walk : str
        Walk id (any walk, surveyed or not).
    floor : str, optional
        The map's floor (default: the walk's floor from its walk.toml).
    config : Config, optional
        Uses ``gpmap.unheard_dbm``, ``locate.*`` and ``survey_points.max_age_ms``.

    Returns
    -------
    DataFrame ``t_ms, x_m, y_m, scan_t_ms, n_heard`` and, when the walk has
    ``truth.parquet``, ``error_m`` (distance to the truth at ``t_ms``).

    Raises
    ------
    InputError
        When the map, the walk or its WiFi table is missing or malformed.
    """
    from pfsurvey.config import Config
    from pfsurvey.errors import InputError
    from pfsurvey.io.building import (
        read_building,
        read_table,
        read_truth,
        read_walk_toml,
        read_wifi,
        validate_id,
        walk_dir,
    )
    from pfsurvey.maps.survey import interpolate_xy
    from pfsurvey.pipeline.registry import Role, product_for

    cfg = config or Config()
    validate_id(walk, "walk", bdir)  # an id, never a path out of the building
    if floor is not None:
        validate_id(floor, "floor", bdir)
    meta = read_building(bdir)
    wdir = walk_dir(bdir, walk)
    wmeta = read_walk_toml(wdir / "walk.toml")
    floor = floor or wmeta.floor
    map_path = Path(art) / str(product_for(Role.MAP)) / meta.id / f"{floor}.parquet"
    if not map_path.exists():
        raise InputError(map_path, "no published map for this floor (run `pfsurvey run` first)")
    mp = read_table(map_path)
    missing = {"x_m", "y_m", "bssid", "mean_dbm", "var_db2"} - set(mp.columns)
    if missing:
        raise InputError(map_path, f"missing columns {sorted(missing)}")
    wifi_path = wdir / "wifi.parquet"
    if not wifi_path.exists():
        raise InputError(wifi_path, "walk has no WiFi table")
    out = locate_scans(
        mp,
        read_wifi(wifi_path),
        cfg.gpmap.unheard_dbm,
        cfg.locate.unheard_std_db,
        cfg.locate.estimator,
        cfg.survey_points.max_age_ms,
    )
    out = out[["t_ms", "x_m", "y_m", "scan_t_ms", "n_heard"]]
    tp = wdir / "truth.parquet"
    if tp.exists():
        tr = read_truth(tp).sort_values("t_ms")
        x, y, ok = interpolate_xy(
            out["t_ms"].to_numpy(),
            tr["t_ms"].to_numpy(),
            tr["x_m"].to_numpy(float),
            tr["y_m"].to_numpy(float),
        )
        out = out.assign(error_m=np.where(ok, np.hypot(out["x_m"] - x, out["y_m"] - y), np.nan))
    return out
