"""Stage ``ingest``: read and validate one walk's raw tables from the building directory.

Outputs (tables): ``accel``, ``gyro`` (required), ``mag``, ``rotvec`` and ``wifi`` (when the
walk has them), ``truth`` (when present), ``ingest``, a one-row summary (sample counts, rates,
duration), and ``meta``, walk.toml as one row (`pfsurvey.pipeline.context.META_COLUMNS`: the
start pose in the floor frame, m and rad, 0 = +x, counter-clockwise; NaN/null where walk.toml
gives none), from which later stages take the walk's metadata instead of re-reading walk.toml
(`StageContext.walk_meta`). The manifest notes list the sensors present; stages that need a missing one
(declared with ``requires=``) are skipped for this walk, not failed.

The tables are checked by `read_walk_tables`: an IMU table that is no phone's measurement
(`pfsurvey.io.plausible`: sample rate outside 5-1000 Hz, impossible accelerations, accel and
gyro not recorded together) fails the walk naming the file and column; WiFi readings with an
RSSI outside [-120, 0] dBm or a null BSSID are dropped with a warning in the walk's notes
that counts them (`pfsurvey.io.building.read_wifi`).

``checkins`` (when the walk has ``checkins.parquet``, `pfsurvey.io.checkins`): the surveyor's
check-ins, validated, for PF2 to weigh. Like every raw file of the walk directory, its bytes
are part of the task's cache key. A check-in before the walk's first accelerometer sample is
an input error (one after its end is kept: a chained walk's end check-in may be a moment
later; PF2 weighs it at the last step it can).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from pfsurvey.config import IngestConfig
from pfsurvey.errors import InputError
from pfsurvey.io.building import ORIENTATION, SENSORS, read_sensor, read_truth, read_wifi
from pfsurvey.io.checkins import CHECKINS_FILE, read_checkins
from pfsurvey.io.plausible import check_imu
from pfsurvey.pipeline.context import StageContext, meta_table
from pfsurvey.pipeline.registry import Role, Table, stage

__all__ = ["ingest", "STAGE_VERSION", "read_walk_tables"]

# 3: the meta table; 4: implausible IMU tables refused, implausible WiFi readings dropped;
# 5: the checkins table
STAGE_VERSION = 5


def _rate_hz(t_ms: np.ndarray) -> float:
    if t_ms.size < 2:
        return 0.0
    return float(1000.0 / np.median(np.diff(t_ms)))


def read_walk_tables(
    wdir: Path, warn: Callable[[str], None]
) -> tuple[dict[str, pd.DataFrame], list[str]]:
    """Read and check a walk directory's sensor, WiFi and truth tables.

    Each table is read by its `pfsurvey.io.building` reader (columns, types, time order);
    the IMU tables then get the plausibility checks of `pfsurvey.io.plausible.check_imu`
    (sample rate, magnitudes, time overlap). The nightly inbox runs the same checks.

    Parameters
    ----------
    wdir : Path
        The walk directory.
    warn : callable
        Told what is missing (no magnetometer, no WiFi) and what was dropped (implausible
        WiFi readings).

    Returns
    -------
    (dict, list)
        Table name -> DataFrame, and the sensors present.

    Raises
    ------
    InputError
        Naming the file (and column) of the first table that fails.
    """
    tables: dict[str, pd.DataFrame] = {}
    sensors = []
    paths = {}
    for name, (fname, _unit) in SENSORS.items():
        path = paths[name] = wdir / fname
        if not path.exists():
            if name == "mag":
                warn(f"{path}: no magnetometer; loop closures are skipped for this walk")
                continue
            raise InputError(path, f"required {name} table not found")
        tables[name] = read_sensor(path, name)
        sensors.append(name)
    check_imu(paths, tables)
    for name, (fname, _unit) in ORIENTATION.items():  # optional, no warning when absent
        if (wdir / fname).exists():
            tables[name] = read_sensor(wdir / fname, name)
            sensors.append(name)
    wifi_path = wdir / "wifi.parquet"
    if wifi_path.exists() and len(wifi := read_wifi(wifi_path, warn)):
        tables["wifi"] = wifi
        sensors.append("wifi")
    else:
        warn(f"{wifi_path}: no WiFi readings; survey points are skipped for this walk")
    truth_path = wdir / "truth.parquet"
    if truth_path.exists():
        tables["truth"] = read_truth(truth_path)
    return tables, sensors


@stage(
    "ingest",
    version=STAGE_VERSION,
    scope="walk",
    inputs=(),
    config="ingest",
    outputs=(
        *(
            Table(
                n, None, ("t_ms", "x", "y", "z"), units={c: u for c in "xyz"}, doc=f"a {n} sample"
            )
            for n, (_, u) in {**SENSORS, **ORIENTATION}.items()
        ),
        Table(
            "wifi",
            Role.WIFI,
            ("t_ms", "scan_t_ms", "bssid", "ssid", "rssi_dbm", "freq_mhz"),
            doc="one access point heard in one scan",
        ),
        Table("truth", Role.TRUTH, ("t_ms", "x_m", "y_m", "room"), doc="a true position"),
        Table(
            "checkins",
            Role.CHECKINS,
            ("t_ms", "x_m", "y_m", "sigma_m", "source"),
            doc="a surveyor's tap on the floorplan",
        ),
        Table(
            "ingest",
            None,
            ("walk", "floor", "t_start_ms", "t_end_ms", "duration_s", "accel_n", "accel_hz"),
            units={"walk": "", "floor": "", "accel_n": "1"},
            doc="what the walk holds: spans, counts and rates (one row)",
        ),
        Table(
            "meta",
            Role.WALK_META,
            ("id", "floor", "start_x_m", "start_y_m", "start_heading_rad", "truth_kind"),
            units={"id": "", "floor": "", "truth_kind": ""},
            doc="walk.toml as read (one row)",
        ),
    ),
)
def ingest(ctx: StageContext, cfg: IngestConfig) -> dict[str, pd.DataFrame]:
    """Validate the walk's raw inputs and copy them into the artefact store."""
    wdir = ctx.walk_dir
    if not wdir.is_dir():
        raise InputError(wdir, "walk directory not found")
    meta = ctx.walk_meta()
    if meta.id != ctx.walk:
        raise InputError(
            wdir / "walk.toml", f"id {meta.id!r} does not match directory {ctx.walk!r}"
        )
    if meta.floor != ctx.floor:
        raise InputError(
            wdir / "walk.toml", f"floor {meta.floor!r} differs from building.toml's {ctx.floor!r}"
        )
    tables, sensors = read_walk_tables(wdir, ctx.warn)
    acc = tables["accel"]["t_ms"].to_numpy()
    ck_path = wdir / CHECKINS_FILE
    if ck_path.exists():
        ck = read_checkins(ck_path)
        early = ck["t_ms"].to_numpy() < acc[0]
        if early.any():
            i = int(np.flatnonzero(early)[0])
            raise InputError(
                ck_path,
                f"row {i}: check-in at t_ms {int(ck['t_ms'].iloc[i])} is before the walk's start"
                f" ({int(acc[0])} ms, the first accelerometer sample)",
            )
        if len(ck):
            tables["checkins"] = ck
            ctx.note("checkins", len(ck))
    summary = {
        "walk": ctx.walk,
        "floor": ctx.floor,
        "t_start_ms": int(acc[0]),
        "t_end_ms": int(acc[-1]),
        "duration_s": float(acc[-1] - acc[0]) / 1000.0,
        "accel_n": len(tables["accel"]),
        "accel_hz": _rate_hz(acc),
        "gyro_n": len(tables["gyro"]),
        "gyro_hz": _rate_hz(tables["gyro"]["t_ms"].to_numpy()),
        "mag_n": len(tables.get("mag", ())),
        "wifi_n": len(tables.get("wifi", ())),
        "wifi_scans": int(tables["wifi"]["scan_t_ms"].nunique()) if "wifi" in tables else 0,
        "truth_n": len(tables.get("truth", ())),
    }
    tables["ingest"] = pd.DataFrame([summary])
    tables["meta"] = meta_table(meta)
    ctx.note("sensors", sensors)
    return tables
