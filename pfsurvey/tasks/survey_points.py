"""Stage ``survey_points``: every WiFi reading of a walk labelled with a position.

Inputs: ``ingest`` (table ``wifi``) and the final trajectory (`StageContext.final`: the
published one, ``pf2`` when it ran, else ``pf1``) (main tables ``step, t_ms, x_m, y_m,
heading_rad``). Each reading is placed at the
trajectory position of its own time (`pfsurvey.maps.survey.label_readings`); readings
older than ``survey_points.max_age_ms`` before their scan, or outside the trajectory's
time span, are dropped.

Outputs: ``survey_points`` (``t_ms, bssid, rssi_dbm, x_m, y_m`` as published, plus
``scan_t_ms, scan_x_m, scan_y_m, freq_mhz, walk``) and ``path`` (the trajectory used:
``t_ms, x_m, y_m``; the map stage buffers it for the map's coverage).
"""

from __future__ import annotations

import pandas as pd

from pfsurvey.config import SurveyPointsConfig
from pfsurvey.errors import StageSkipped
from pfsurvey.maps.survey import label_readings
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import SURVEY_POINTS, Role, Table, stage

__all__ = ["survey_points", "STAGE_VERSION"]

STAGE_VERSION = 1


@stage(
    "survey_points",
    version=STAGE_VERSION,
    scope="walk",
    inputs=("ingest", "?pf2", "pf1"),
    config="survey_points",
    requires=("wifi",),
    publish=SURVEY_POINTS,
    outputs=(
        Table(
            "survey_points",
            Role.SURVEY_POINTS,
            ("walk", "t_ms", "scan_t_ms", "bssid", "rssi_dbm", "x_m", "y_m"),
            doc="a WiFi reading labelled with the trajectory's position at its time",
        ),
        Table(
            "path", None, ("t_ms", "x_m", "y_m"), doc="the trajectory the readings were placed on"
        ),
    ),
)
def survey_points(ctx: StageContext, cfg: SurveyPointsConfig) -> dict[str, pd.DataFrame]:
    """Label the walk's WiFi readings with positions on its final trajectory."""
    src = ctx.final("trajectories")
    traj = ctx.read(src)
    wifi_path = ctx.path("ingest", "wifi")
    if not wifi_path.exists():
        raise StageSkipped("walk has no WiFi table")
    wifi = ctx.read("ingest", "wifi")
    labelled = label_readings(wifi, traj, cfg.max_age_ms)
    labelled.insert(0, "walk", ctx.walk)
    n_stale = int(((wifi["scan_t_ms"] - wifi["t_ms"]) > cfg.max_age_ms).sum())
    ctx.note("trajectory", src)
    ctx.note("readings_in", int(len(wifi)))
    ctx.note("readings_out", int(len(labelled)))
    ctx.note("readings_stale", n_stale)
    # a few readings outside the trajectory's span are normal (scans before the first
    # step); say so only when a real share of the walk's WiFi is lost
    if len(labelled) < 0.8 * len(wifi):
        ctx.warn(
            f"{len(wifi) - len(labelled)} of {len(wifi)} WiFi readings dropped "
            f"({n_stale} older than {cfg.max_age_ms} ms before their scan, the rest "
            f"outside the trajectory's time span)"
        )
    path = traj[["t_ms", "x_m", "y_m"]].sort_values("t_ms", kind="stable").reset_index(drop=True)
    return {"survey_points": labelled, "path": path}
