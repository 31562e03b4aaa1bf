"""Build a floor's signal map from labelled readings: groups, hyperparameters, fit, predict.

`make_map` is what the ``gpmap`` and ``gpmap_ref`` stages call; it returns the map table
(``x_m, y_m, bssid, mean_dbm, var_db2``, one row per grid point and AP) and a parameter
table (one row per AP: group, hyperparameters, points, mean-function parameters).
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from pfsurvey.config import GPMapConfig
from pfsurvey.maps.gp import (
    GPHyper,
    band_of,
    build_observations,
    fit_gp,
    fit_hyperparameters,
    fit_mean,
    predict,
)

__all__ = ["make_map", "MAP_COLUMNS", "PARAM_COLUMNS"]

MAP_COLUMNS = ["x_m", "y_m", "bssid", "mean_dbm", "var_db2"]
PARAM_COLUMNS = [
    "bssid",
    "group",
    "n_heard",
    "n_support",
    "length_scale_m",
    "signal_std_db",
    "noise_std_db",
    "mean_kind",
    "mean_c_dbm",
    "mean_n",
    "ap_x_m",
    "ap_y_m",
    "unheard_dbm",
    "freq_mhz",
    "lml_per_ap",
    "fit_points",
    "fit_aps",
]


def make_map(
    readings: pd.DataFrame, grid: np.ndarray, cfg: GPMapConfig, rng: np.random.Generator
) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    """Fit per-AP GP maps with shared hyperparameters and predict them on ``grid``.

    Parameters
    ----------
    readings : DataFrame
        Labelled readings of all walks of the floor (`pfsurvey.maps.gp.build_observations`).
    grid : (G, 2) float, m
    cfg : GPMapConfig
    rng : np.random.Generator
        Draws the hyperparameter-fit subset of support points.

    Returns
    -------
    map_df : DataFrame, `MAP_COLUMNS` (G * A rows, grouped by AP; ``bssid`` categorical)
    params : DataFrame, `PARAM_COLUMNS`
    info : dict
        Timings (s) and sizes.
    """
    t0 = time.perf_counter()
    obs = build_observations(readings, cfg.unheard_dbm, cfg.support_m, cfg.min_points)
    info = {
        "n_support": int(obs.xy.shape[0]),
        "n_aps": len(obs.bssids),
        "n_grid": int(len(grid)),
        "build_s": time.perf_counter() - t0,
    }
    grid = np.asarray(grid, float).reshape(-1, 2)
    if not obs.bssids or len(grid) == 0:
        return (
            pd.DataFrame(
                {
                    c: pd.Series(dtype=t)
                    for c, t in zip(MAP_COLUMNS, [float, float, str, float, float])
                }
            ),
            pd.DataFrame(columns=PARAM_COLUMNS),
            info,
        )
    if cfg.hyper_groups == "floor":
        groups = np.full(len(obs.bssids), "floor", dtype=object)
    elif cfg.hyper_groups == "band":
        groups = band_of(obs.freq_mhz).astype(object)
    else:
        raise ValueError(f"gpmap.hyper_groups must be 'floor' or 'band', got {cfg.hyper_groups!r}")
    init = GPHyper(cfg.length_scale_m, cfg.signal_std_db, cfg.noise_std_db)
    maps, params = [], []
    t_fit = t_pred = 0.0
    for g in sorted(set(groups)):
        cols = np.flatnonzero(groups == g)
        o = obs.subset(cols)
        mean = fit_mean(o, cfg.mean, cfg.unheard_dbm)
        t1 = time.perf_counter()
        if cfg.fit_hyper:
            hyper, finfo = fit_hyperparameters(
                o,
                mean,
                init,
                rng,
                cfg.fit_points,
                cfg.fit_aps,
                bounds=((0.5, 50.0), (0.5, 60.0), (cfg.min_noise_std_db, 30.0)),
            )
        else:
            hyper, finfo = init, {"lml_per_ap": float("nan"), "n_points": 0, "n_aps": 0}
        gp = fit_gp(o, hyper, mean)
        t2 = time.perf_counter()
        mu, var = predict(gp, grid, cfg.include_noise, cfg.var_neighbours)
        t3 = time.perf_counter()
        t_fit += t2 - t1
        t_pred += t3 - t2
        a = len(o.bssids)
        maps.append(
            pd.DataFrame(
                {
                    "x_m": np.tile(grid[:, 0], a),
                    "y_m": np.tile(grid[:, 1], a),
                    "bssid": pd.Categorical.from_codes(
                        np.repeat(np.arange(a), len(grid)), categories=list(o.bssids)
                    ),
                    "mean_dbm": mu.T.ravel(),
                    "var_db2": np.tile(var, a),
                }
            )
        )
        params.append(
            pd.DataFrame(
                {
                    "bssid": list(o.bssids),
                    "group": g,
                    "n_heard": o.n_heard,
                    "n_support": int(o.xy.shape[0]),
                    "length_scale_m": hyper.length_scale_m,
                    "signal_std_db": hyper.signal_std_db,
                    "noise_std_db": hyper.noise_std_db,
                    "mean_kind": mean.kind,
                    "mean_c_dbm": mean.c,
                    "mean_n": mean.n,
                    "ap_x_m": mean.ap_xy[:, 0],
                    "ap_y_m": mean.ap_xy[:, 1],
                    "unheard_dbm": float(cfg.unheard_dbm),
                    "freq_mhz": o.freq_mhz,
                    "lml_per_ap": finfo["lml_per_ap"],
                    "fit_points": finfo["n_points"],
                    "fit_aps": finfo["n_aps"],
                }
            )
        )
    info.update(fit_s=t_fit, predict_s=t_pred, total_s=time.perf_counter() - t0)
    map_df = pd.concat(maps, ignore_index=True)[MAP_COLUMNS]
    if len(maps) > 1:  # concat of differing categoricals falls back to object
        map_df["bssid"] = map_df["bssid"].astype("category")
    return (map_df, pd.concat(params, ignore_index=True)[PARAM_COLUMNS], info)
