"""Positioning evaluation of a floor's maps (the paper's PFS_path, MS_path and PFS_MS).

`evaluate_positioning` locates test scans on one or more maps and measures the error
against the truth: each test walk's WiFi scans (truth interpolated at the scan's median
reading time) and, when given, the manual survey's scans at their known points. Every
error also gets the test point's distance to the nearest survey path point (the paper's
breakdown of PFS_MS by distance from the survey path).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from pfsurvey.maps.locate import MapArrays, locate_scans, map_arrays
from pfsurvey.maps.survey import interpolate_xy

__all__ = ["evaluate_positioning", "summarise_positioning"]


def evaluate_positioning(
    maps: dict[str, pd.DataFrame],
    walks: dict[str, tuple[pd.DataFrame, pd.DataFrame]],
    unheard_dbm: float,
    unheard_std_db: float = 6.0,
    estimator: str = "mean",
    max_age_ms: int | None = None,
    manual: pd.DataFrame | None = None,
    survey_xy: np.ndarray | None = None,
) -> pd.DataFrame:
    """Per test point errors of every map.

    Parameters
    ----------
    maps : dict name -> map table (``x_m, y_m, bssid, mean_dbm, var_db2``)
        E.g. ``{"pfs": gpmap, "ref": gpmap_ref}``.
    walks : dict walk id -> (wifi table, truth table ``t_ms, x_m, y_m``)
    manual : DataFrame, optional
        Manual survey (``point, x_m, y_m, bssid, rssi_dbm`` [, ``scan``]): each (point, scan)
        is a test scan at a known position (test "manual").
    survey_xy : (k, 2) array, optional
        Survey path points, for ``dist_to_path_m``.

    Returns
    -------
    DataFrame ``map, test, t_ms, x_m, y_m, true_x_m, true_y_m, error_m, dist_to_path_m``
    (``test`` = walk id or ``"manual"``).
    """
    arrays: dict[str, MapArrays] = {k: map_arrays(v) for k, v in maps.items() if len(v)}
    tests: list[tuple[str, pd.DataFrame, pd.DataFrame | None]] = [
        (w, wifi, truth) for w, (wifi, truth) in sorted(walks.items())
    ]
    if manual is not None and len(manual):
        scan = manual["scan"] if "scan" in manual else 0
        key = (
            pd.factorize(
                pd.MultiIndex.from_arrays(
                    [manual["point"].to_numpy(), np.broadcast_to(np.asarray(scan), len(manual))]
                ),
                sort=True,
            )[0].astype(np.int64)
            * 1000
        )
        mw = pd.DataFrame(
            {
                "t_ms": key,
                "scan_t_ms": key,
                "bssid": manual["bssid"].astype(str),
                "rssi_dbm": manual["rssi_dbm"].to_numpy(float),
            }
        )
        mt = (
            pd.DataFrame(
                {
                    "t_ms": key,
                    "x_m": manual["x_m"].to_numpy(float),
                    "y_m": manual["y_m"].to_numpy(float),
                }
            )
            .groupby("t_ms")
            .first()
            .reset_index()
        )
        tests.append(("manual", mw, mt))
    tree = cKDTree(survey_xy) if survey_xy is not None and len(survey_xy) else None
    rows = []
    for name, m in arrays.items():
        for test, wifi, truth in tests:
            if truth is None or not len(wifi):
                continue
            out = locate_scans(
                m,
                wifi,
                unheard_dbm,
                unheard_std_db,
                estimator,
                None if test == "manual" else max_age_ms,
            )
            tr = truth.sort_values("t_ms")
            tx, ty, ok = interpolate_xy(
                out["t_ms"].to_numpy(),
                tr["t_ms"].to_numpy(),
                tr["x_m"].to_numpy(float),
                tr["y_m"].to_numpy(float),
            )
            ok &= np.isfinite(out["x_m"].to_numpy())
            if not ok.any():
                continue
            d = (
                tree.query(np.c_[tx[ok], ty[ok]])[0]
                if tree is not None
                else np.full(int(ok.sum()), np.nan)
            )
            rows.append(
                pd.DataFrame(
                    {
                        "map": name,
                        "test": test,
                        "t_ms": out["t_ms"].to_numpy()[ok],
                        "x_m": out["x_m"].to_numpy()[ok],
                        "y_m": out["y_m"].to_numpy()[ok],
                        "true_x_m": tx[ok],
                        "true_y_m": ty[ok],
                        "error_m": np.hypot(
                            out["x_m"].to_numpy()[ok] - tx[ok], out["y_m"].to_numpy()[ok] - ty[ok]
                        ),
                        "dist_to_path_m": d,
                    }
                )
            )
    cols = [
        "map",
        "test",
        "t_ms",
        "x_m",
        "y_m",
        "true_x_m",
        "true_y_m",
        "error_m",
        "dist_to_path_m",
    ]
    return pd.concat(rows, ignore_index=True)[cols] if rows else pd.DataFrame(columns=cols)


def summarise_positioning(points: pd.DataFrame, survey_walks=()) -> pd.DataFrame:
    """Per map and test kind: n, p50, p90, mean error (m).

    Kinds: ``manual`` (the manual survey's scans), ``walks_in_map`` (walks of
    ``survey_walks``: in-sample for a map built from them), ``walks_held_out`` (the rest).
    """
    if not len(points):
        return pd.DataFrame(
            columns=["map", "test", "n", "error_p50_m", "error_p90_m", "error_mean_m"]
        )
    inmap = points["test"].isin(list(survey_walks))
    p = points.assign(
        kind=np.where(
            points["test"] == "manual", "manual", np.where(inmap, "walks_in_map", "walks_held_out")
        )
    )
    g = p.groupby(["map", "kind"], sort=True)["error_m"]
    out = pd.DataFrame(
        {
            "n": g.size(),
            "error_p50_m": g.quantile(0.5),
            "error_p90_m": g.quantile(0.9),
            "error_mean_m": g.mean(),
        }
    ).reset_index()
    return out.rename(columns={"kind": "test"})
