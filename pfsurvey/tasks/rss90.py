"""Stages ``rss90`` and ``positioning``: how good a floor's survey map is.

``rss90``: agreement of the floor's survey map with its reference map.

Inputs: ``gpmap`` and ``gpmap_ref`` of the same floor. At every grid point and AP of both
maps (the area covered by both surveys), RSS90 is the 0.9 quantile of ``|X1 - X2|`` for
the two maps' Gaussians (`pfsurvey.maps.rss90`, our reading of the paper's metric).

Outputs: ``rss90`` (``x_m, y_m, bssid, mean1_dbm, var1_db2, mean2_dbm, var2_db2,
rss90_db, rss90_latent_db``; 1 = survey map, 2 = reference; ``rss90_latent_db`` uses the
field variances without the maps' fitted reading noise), ``rss90_summary`` (one row:
``floor, n, n_points, n_aps, median_db, p90_db, mean_db, median_latent_db,
p90_latent_db``), ``rss90_heat`` (per grid point median and
mean over APs: the heat map) and ``rss90_cdf`` (``quantile, rss90_db``: the CDF).

``positioning`` (config ``locate``): one-shot positioning of test scans on the survey map
(``pfs``) and the reference map (``ref``, when there is one): every walk of the floor that
has WiFi and truth, and the manual survey's scans when the floor has ``reference.parquet``
(the paper's PFS_path, MS_path, PFS_MS). Outputs ``positioning`` (per map and test kind
``walks_in_map`` / ``walks_held_out`` / ``manual``: ``n, error_p50_m, error_p90_m,
error_mean_m``) and ``positioning_points`` (every test point with its error and its
distance to the survey path; `pfsurvey.maps.positioning_accuracy`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pfsurvey.config import LocateConfig, RSS90Config
from pfsurvey.errors import StageSkipped
from pfsurvey.io.building import read_table
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import Figure, Score, Table, stage

__all__ = ["rss90", "positioning", "STAGE_VERSION"]

STAGE_VERSION = 1


@stage(
    "rss90",
    version=STAGE_VERSION,
    scope="floor",
    inputs=("gpmap", "gpmap_ref"),
    config="rss90",
    scores=(Score("rss90_summary", kind="floor_row", name="rss90"),),
    outputs=(
        Table(
            "rss90",
            None,
            ("x_m", "y_m", "bssid", "mean1_dbm", "var1_db2", "mean2_dbm", "var2_db2", "rss90_db"),
            doc="RSS90 of one AP at one grid point both maps share (1: survey, 2: reference)",
        ),
        Table(
            "rss90_summary",
            None,
            ("floor", "n", "n_points", "n_aps", "median_db", "p90_db", "mean_db"),
            units={"floor": "", "n": "1", "n_points": "1", "n_aps": "1"},
            doc="the floor's RSS90 figures (one row)",
        ),
        Table(
            "rss90_heat",
            None,
            ("x_m", "y_m", "rss90_median_db", "rss90_mean_db", "n_aps"),
            units={"n_aps": "1"},
            doc="a grid point's RSS90 over its APs",
        ),
        Table("rss90_cdf", None, ("quantile", "rss90_db"), units={"quantile": "1"}, doc="the CDF"),
    ),
    figures=(
        Figure(
            "rss90",
            "pfsurvey.report.figures_floor:floor_rss90",
            title="RSS90",
            caption="Agreement of the PFSurvey map with the reference map: the "
            "RSS90 heat map (median over APs) and its CDF.",
            tables={"heat": "rss90_heat", "cdf": "rss90_cdf"},
        ),
    ),
)
def rss90(ctx: StageContext, cfg: RSS90Config) -> dict[str, pd.DataFrame]:
    """RSS90 between the PFSurvey map and the reference map of this floor."""
    from pfsurvey.maps.rss90 import compare_maps, summarise  # lazy: fast planning
    from pfsurvey.maps.rss90 import rss90 as rss90_fn

    for s in ("gpmap", "gpmap_ref"):
        if not ctx.has(s):
            raise StageSkipped(f"no {s} map for this floor")
    per = compare_maps(
        ctx.read("gpmap"), ctx.read("gpmap_ref"), ctx.config.gpmap.grid_m, cfg.quantile
    )
    if not len(per):
        ctx.warn("the survey and reference maps share no grid point and access point")
    # the same with the field (latent) variances only: the maps' var_db2 includes each
    # map's fitted reading noise when gpmap.include_noise is set
    if ctx.config.gpmap.include_noise and len(per):
        n1 = ctx.read("gpmap", "gpmap_params").set_index("bssid")["noise_std_db"]
        n2 = ctx.read("gpmap_ref", "gpmap_ref_params").set_index("bssid")["noise_std_db"]
        b = per["bssid"].astype(str)
        v1 = per["var1_db2"] - b.map(n1.rename(index=str)).to_numpy(float) ** 2
        v2 = per["var2_db2"] - b.map(n2.rename(index=str)).to_numpy(float) ** 2
        per["rss90_latent_db"] = rss90_fn(
            per["mean1_dbm"].to_numpy(),
            np.maximum(v1, 0.0),
            per["mean2_dbm"].to_numpy(),
            np.maximum(v2, 0.0),
            cfg.quantile,
        )
    else:
        per["rss90_latent_db"] = per["rss90_db"]
    summary, heat, cdf = summarise(per, cfg.cdf_points)
    lat = per["rss90_latent_db"].to_numpy(float)
    summary["median_latent_db"] = float(np.median(lat)) if lat.size else float("nan")
    summary["p90_latent_db"] = float(np.quantile(lat, 0.9)) if lat.size else float("nan")
    summary.insert(0, "floor", ctx.floor)
    ctx.note("median_db", float(summary["median_db"].iloc[0]))
    ctx.note("p90_db", float(summary["p90_db"].iloc[0]))
    for grid in (per, heat):  # on the maps' lattice: its spacing goes into the frame metadata
        grid.attrs["grid_m"] = float(ctx.config.gpmap.grid_m)
    return {"rss90": per, "rss90_summary": summary, "rss90_heat": heat, "rss90_cdf": cdf}


@stage(
    "positioning",
    version=STAGE_VERSION,
    scope="floor",
    inputs=("ingest", "gpmap", "?gpmap_ref", "survey_points"),
    config="locate",
    scores=(Score("positioning", kind="floor_rows"),),
    outputs=(
        Table(
            "positioning",
            None,
            ("floor", "map", "test", "n", "error_p50_m", "error_p90_m", "error_mean_m"),
            units={"floor": "", "map": "", "test": "", "n": "1"},
            doc="positioning errors of one map on one kind of test scans",
        ),
        Table(
            "positioning_points",
            None,
            ("map", "test", "t_ms", "x_m", "y_m", "true_x_m", "true_y_m", "error_m"),
            units={"map": "", "test": ""},
            doc="one test scan's estimate and error",
        ),
    ),
    figures=(
        Figure(
            "positioning",
            "pfsurvey.report.figures_floor:floor_positioning",
            title="Positioning",
            caption="One-shot positioning error CDFs on both maps.",
            tables={"points": "positioning_points"},
            nav="positioning",
            html="pfsurvey.report.stage_figures:positioning_html",
        ),
    ),
)
def positioning(ctx: StageContext, cfg: LocateConfig) -> dict[str, pd.DataFrame]:
    """Positioning errors of the floor's maps on its walks and manual survey."""
    from pfsurvey.maps.positioning_accuracy import (  # lazy
        evaluate_positioning,
        summarise_positioning,
    )

    maps = {}
    if ctx.has("gpmap"):
        maps["pfs"] = ctx.read("gpmap")
    if ctx.has("gpmap_ref"):
        maps["ref"] = ctx.read("gpmap_ref")
    if not maps:
        raise StageSkipped("no map for this floor")
    walks = {}
    for r in ctx.refs("ingest"):
        if r.walk is None:
            raise ValueError(f"ingest artefact {r.path} has no walk (ingest is walk-scope)")
        tp, wp = r.table_path("truth"), r.table_path("wifi")
        if tp.exists() and wp.exists():
            walks[r.walk] = (read_table(wp), read_table(tp))
    ref_path = ctx.floor_dir / "reference.parquet"
    manual = read_table(ref_path) if ref_path.exists() else None
    sp = [
        read_table(r.table_path("survey_points"), columns=["x_m", "y_m"])
        for r in ctx.refs("survey_points")
    ]
    survey_xy = pd.concat(sp).to_numpy(float) if sp else None
    if not walks and manual is None:
        raise StageSkipped("no test scans with known positions (no truth, no manual survey)")
    pts = evaluate_positioning(
        maps,
        walks,
        ctx.config.gpmap.unheard_dbm,
        cfg.unheard_std_db,
        cfg.estimator,
        ctx.config.survey_points.max_age_ms,
        manual,
        survey_xy,
    )
    summ = summarise_positioning(pts, [r.walk for r in ctx.refs("survey_points")])
    summ.insert(0, "floor", ctx.floor)
    for row in summ.itertuples():
        ctx.note(f"{row.map}_{row.test}_p50_m", float(row.error_p50_m))
    return {"positioning": summ, "positioning_points": pts}
