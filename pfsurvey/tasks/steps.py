"""Stage ``steps``: step detection and PDR for one walk.

Output table ``steps`` (`pfsurvey.steps.pdr.STEP_COLUMNS`): one leading row for the
start (step 0 at the first IMU time, at the surveyor's start position, ``dtheta_rad`` 0)
and one row per detected step: step int64, t_ms int64 (input clock), dtheta_rad (heading
change since the previous row), heading_rad (heading of the move into this row; the PDR
frame starts at the given start heading, or 0 when none is given), x_m, y_m (the PDR
position, m), t_event_ms int64 (the detection time; ``t_ms`` lags it by
``steps.position_lag_steps`` of a step, see `pfsurvey.steps.pdr`), compass_rad (the
compass heading of the row's interval in the floor frame from the source the heading
estimate used, NaN where the field check failed or no compass estimate was made). PF1 and PF2 produce one
row per row of this table. When walk.toml gives no start heading and the compass gives one
(``steps.heading_source``, `pfsurvey.steps.compass`), the PDR starts from that heading, so
the PDR track is in the floor frame.

Output table ``stride`` (one row): weinberg_m, the walk's stride by Weinberg's model
(`pfsurvey.steps.stride`, ``steps.weinberg_k``; NaN when off or too few steps).

A walk in which no step is detected fails this stage (an `InputError` naming its
accelerometer table): it cannot be positioned, and every stage after it is skipped as
upstream-failed instead of producing a trajectory at the start position.

Output table ``heading`` (one row): source (given / rotvec / compass / none),
start_heading_rad (floor frame; NaN for none), sigma_rad, drift_rads (fitted residual gyro
drift), usable_share (share of steps agreeing with the compass), spread_rad, reason (why
"none"). PF1 and PF2 start from it. The manifest notes repeat it: heading_source,
heading_start_deg, heading_sigma_deg, heading_usable_share.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from pfsurvey.config import StepsConfig
from pfsurvey.errors import InputError
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import Role, Score, Table, stage
from pfsurvey.steps.accel_grid import AccelGrid
from pfsurvey.steps.heading import heading_table
from pfsurvey.steps.pdr import pdr_table

__all__ = ["steps", "STAGE_VERSION", "steps_from_tables", "steps_from_arrays", "read_sensor"]

STAGE_VERSION = 6  # 6: a walk of no steps fails

#: a sensor stream: (t_ms (n,) int64, ms; xyz (n, 3) float64)
Sensor = tuple[np.ndarray, np.ndarray]


def read_sensor(path: Path) -> Sensor:
    """An ingest sensor table (t_ms, x, y, z) as arrays, without a DataFrame in between
    (a third less time than `pfsurvey.files.read_table` and ``to_numpy``: ~4 against ~6 ms
    for 60,000 rows); errors as `pfsurvey.files.read_table` gives them."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not path.exists():
        raise InputError(path, "file not found")
    try:
        tab = pq.read_table(path, columns=["t_ms", "x", "y", "z"])
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(path, f"not a readable Parquet file: {exc}") from None
    t = np.array(tab.column("t_ms").to_numpy(), dtype=np.int64)  # a writable copy
    xyz = np.column_stack([tab.column(c).to_numpy().astype(np.float64) for c in "xyz"])
    return t, xyz


def steps_from_tables(
    acc: pd.DataFrame,
    gyr: pd.DataFrame,
    cfg: StepsConfig,
    x0: float = 0.0,
    y0: float = 0.0,
    heading0: float | None = None,
    grid: AccelGrid | None = None,
) -> pd.DataFrame:
    """The step table from accel/gyro tables (t_ms, x, y, z) and the start pose; ``grid``
    (`pfsurvey.steps.accel_grid.AccelGrid`) is the accelerometer's, when the caller has it."""
    return steps_from_arrays(
        (acc["t_ms"].to_numpy(), acc[["x", "y", "z"]].to_numpy(float)),
        (gyr["t_ms"].to_numpy(), gyr[["x", "y", "z"]].to_numpy(float)),
        cfg,
        x0,
        y0,
        heading0,
        grid,
    )


def steps_from_arrays(
    accel: Sensor,
    gyro: Sensor,
    cfg: StepsConfig,
    x0: float = 0.0,
    y0: float = 0.0,
    heading0: float | None = None,
    grid: AccelGrid | None = None,
) -> pd.DataFrame:
    """`steps_from_tables` from the sensors' arrays (`Sensor`: t_ms, xyz)."""
    return pdr_table(
        accel[0],
        accel[1],
        gyro[0],
        gyro[1],
        step_length_m=cfg.step_length_m,
        lowpass_hz=cfg.lowpass_hz,
        min_step_interval_s=cfg.min_step_interval_s,
        min_peak_height_ms2=cfg.min_peak_height_ms2,
        min_prominence_ms2=cfg.min_prominence_ms2,
        gravity_tau_s=cfg.gravity_tau_s,
        x0=x0,
        y0=y0,
        heading0=heading0,
        gyro_bias_at_rest=cfg.gyro_bias_at_rest,
        rest_accel_std_ms2=cfg.rest_accel_std_ms2,
        rest_min_s=cfg.rest_min_s,
        position_lag_steps=cfg.position_lag_steps,
        grid=grid,
    )


@stage(
    "steps",
    version=STAGE_VERSION,
    scope="walk",
    inputs=("ingest",),
    config="steps",
    scores=(Score("steps", method="pdr", label="PDR", color="#7f7f7f"),),
    summary_notes=(
        "heading_source",
        "heading_start_deg",
        "heading_sigma_deg",
        "heading_usable_share",
        "heading_reason",
    ),
    outputs=(
        Table(
            "steps",
            Role.DEAD_RECKONING,
            ("step", "t_ms", "dtheta_rad", "heading_rad", "x_m", "y_m", "t_event_ms"),
            units={"step": ""},
            doc="a detected step (row 0: the start) and its PDR position",
        ),
        Table(
            "heading",
            Role.START_HEADING,
            ("source", "start_heading_rad", "sigma_rad", "usable_share", "reason"),
            units={"source": "", "usable_share": "1", "reason": ""},
            doc="the start heading estimate (one row)",
        ),
        Table("stride", None, ("weinberg_m",), doc="the walk's Weinberg stride (one row)"),
    ),
)
def steps(ctx: StageContext, cfg: StepsConfig) -> dict[str, pd.DataFrame]:
    """Detect steps and dead-reckon from the surveyor's start pose (the compass heading
    when walk.toml gives none)."""
    from pfsurvey.steps.compass import walk_heading
    from pfsurvey.steps.pdr import pdr_track
    from pfsurvey.steps.stride import weinberg_stride

    accel = read_sensor(ctx.path("ingest", "accel"))
    meta = ctx.walk_meta()
    # one resampled accelerometer and its filtered signals for the detection, the PDR's
    # up vector, the rest mask, the compass's tilt compensation and the stride
    grid = AccelGrid(*accel)
    table = steps_from_arrays(
        accel,
        read_sensor(ctx.path("ingest", "gyro")),
        cfg,
        meta.start_x_m,
        meta.start_y_m,
        meta.start_heading_rad,
        grid,
    )
    n = len(table) - 1
    ctx.note("steps", n)
    if n == 0:  # nothing to filter: the walk fails here rather than get a verdict "ok"
        raise InputError(
            ctx.walk_dir / "accel.parquet",
            "no steps detected in the accelerometer log (columns x, y, z): the walk cannot "
            "be positioned",
        )
    if n < 2:
        ctx.warn(f"only {n} steps detected; check the accelerometer log")

    def sensor(name: str) -> Sensor | None:
        path = ctx.path("ingest", name)
        return read_sensor(path) if path.exists() else None

    north = ctx.building.north_of(ctx.floor) if ctx.floor is not None else None
    t_events = table["t_event_ms"].to_numpy()
    est, per_row = walk_heading(
        t_events,
        table["dtheta_rad"].to_numpy(),
        north,
        accel=accel,
        mag=sensor("mag"),
        rotvec=sensor("rotvec"),
        prefer=cfg.heading_source,
        gravity_tau_s=cfg.gravity_tau_s,
        grid=grid,
        sigma_floor_deg=cfg.compass_sigma_floor_deg,
        max_field_dev=cfg.compass_max_field_dev,
        min_usable_share=cfg.compass_min_usable_share,
        max_spread_deg=cfg.compass_max_spread_deg,
    )
    table["compass_rad"] = per_row
    stride = weinberg_stride(*accel, t_events[1:], cfg.weinberg_k, cfg.lowpass_hz, grid=grid)
    ctx.note("weinberg_stride_m", None if not np.isfinite(stride) else round(stride, 4))
    head = heading_table(est, meta.start_heading_rad)
    src = str(head["source"].iloc[0])
    if src not in ("given", "none"):  # dead-reckon in the floor frame
        x, y, h = pdr_track(
            table["dtheta_rad"].to_numpy(),
            cfg.step_length_m,
            meta.start_x_m,
            meta.start_y_m,
            est.start_rad,
        )
        table = table.assign(x_m=x, y_m=y, heading_rad=h)
    ctx.note("heading_source", src)
    r = head.iloc[0]
    ctx.note(
        "heading_start_deg",
        None if src == "none" else round(math.degrees(float(r["start_heading_rad"])), 2),
    )
    ctx.note(
        "heading_sigma_deg",
        None if src in ("none", "given") else round(math.degrees(float(r["sigma_rad"])), 2),
    )
    ctx.note(
        "heading_usable_share",
        None if not np.isfinite(r["usable_share"]) else round(float(r["usable_share"]), 3),
    )
    if src == "none" and meta.start_heading_rad is None:
        ctx.note("heading_reason", est.reason)
        if north is None:
            ctx.note("compass", "not used: the floor has no north_deg in building.toml")
    return {"steps": table, "heading": head, "stride": pd.DataFrame([{"weinberg_m": stride}])}
