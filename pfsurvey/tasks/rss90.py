"""Stage ``rss90``: agreement of the floor's survey map with its reference map.

Inputs: ``gpmap`` and ``gpmap_ref`` of the same floor. At every grid point and AP of both
maps (the area covered by both surveys), RSS90 is the 0.9 quantile of ``|X1 - X2|`` for
the two maps' Gaussians (`pfsurvey.maps.rss90`, our reading of the paper's metric).

Outputs: ``rss90`` (``x_m, y_m, bssid, mean1_dbm, var1_db2, mean2_dbm, var2_db2,
rss90_db``; 1 = survey map, 2 = reference), ``rss90_summary`` (one row: ``floor, n,
n_points, n_aps, median_db, p90_db, mean_db``), ``rss90_heat`` (per grid point median and
mean over APs: the heat map) and ``rss90_cdf`` (``quantile, rss90_db``: the CDF).
"""

from __future__ import annotations

import pandas as pd

from pfsurvey.config import RSS90Config
from pfsurvey.errors import StageSkipped
from pfsurvey.maps.rss90 import compare_maps, summarise
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import stage

__all__ = ["rss90", "STAGE_VERSION"]

STAGE_VERSION = 1


@stage("rss90", version=STAGE_VERSION, scope="floor", inputs=("gpmap", "gpmap_ref"),
       config="rss90")
def rss90(ctx: StageContext, cfg: RSS90Config) -> dict[str, pd.DataFrame]:
    """RSS90 between the PFSurvey map and the reference map of this floor."""
    for s in ("gpmap", "gpmap_ref"):
        if not ctx.has(s):
            raise StageSkipped(f"no {s} map for this floor")
    per = compare_maps(ctx.read("gpmap"), ctx.read("gpmap_ref"), ctx.config.gpmap.grid_m,
                       cfg.quantile)
    if not len(per):
        ctx.warn("the survey and reference maps share no grid point and access point")
    summary, heat, cdf = summarise(per, cfg.cdf_points)
    summary.insert(0, "floor", ctx.floor)
    ctx.note("median_db", float(summary["median_db"].iloc[0]))
    ctx.note("p90_db", float(summary["p90_db"].iloc[0]))
    return {"rss90": per, "rss90_summary": summary, "rss90_heat": heat, "rss90_cdf": cdf}
