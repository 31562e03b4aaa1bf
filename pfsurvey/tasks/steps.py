"""Stage ``steps``: step detection and PDR for one walk.

Output table ``steps`` (`pfsurvey.steps.pdr.STEP_COLUMNS`): one leading row for the
start (step 0 at the first IMU time, at the surveyor's start position, ``dtheta_rad`` 0)
and one row per detected step: step int64, t_ms int64 (input clock), dtheta_rad (heading
change since the previous row), heading_rad (heading of the move into this row; the PDR
frame starts at the given start heading, or 0 when none is given), x_m, y_m (the PDR
position, m), t_event_ms int64 (the detection time; ``t_ms`` lags it by
``steps.position_lag_steps`` of a step, see `pfsurvey.steps.pdr`). PF1 and PF2 produce one
row per row of this table.
"""

from __future__ import annotations

import pandas as pd

from pfsurvey.config import StepsConfig
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import stage
from pfsurvey.steps.pdr import pdr_table

__all__ = ["steps", "STAGE_VERSION", "steps_from_tables"]

STAGE_VERSION = 2


def steps_from_tables(acc: pd.DataFrame, gyr: pd.DataFrame, cfg: StepsConfig, x0: float = 0.0,
                      y0: float = 0.0, heading0: float | None = None) -> pd.DataFrame:
    """The step table from accel/gyro tables (t_ms, x, y, z) and the start pose."""
    return pdr_table(acc["t_ms"].to_numpy(), acc[["x", "y", "z"]].to_numpy(float),
                     gyr["t_ms"].to_numpy(), gyr[["x", "y", "z"]].to_numpy(float),
                     step_length_m=cfg.step_length_m, lowpass_hz=cfg.lowpass_hz,
                     min_step_interval_s=cfg.min_step_interval_s,
                     min_peak_height_ms2=cfg.min_peak_height_ms2,
                     min_prominence_ms2=cfg.min_prominence_ms2, gravity_tau_s=cfg.gravity_tau_s,
                     x0=x0, y0=y0, heading0=heading0, gyro_bias_at_rest=cfg.gyro_bias_at_rest,
                     rest_accel_std_ms2=cfg.rest_accel_std_ms2, rest_min_s=cfg.rest_min_s,
                     position_lag_steps=cfg.position_lag_steps)


@stage("steps", version=STAGE_VERSION, scope="walk", inputs=("ingest",), config="steps")
def steps(ctx: StageContext, cfg: StepsConfig) -> dict[str, pd.DataFrame]:
    """Detect steps and dead-reckon from the surveyor's start pose."""
    acc = ctx.read("ingest", "accel")
    gyr = ctx.read("ingest", "gyro")
    meta = ctx.walk_meta()
    table = steps_from_tables(acc, gyr, cfg, meta.start_x_m, meta.start_y_m,
                              meta.start_heading_rad)
    n = len(table) - 1
    ctx.note("steps", n)
    if n < 2:
        ctx.warn(f"only {n} steps detected; check the accelerometer log")
    return {"steps": table}
