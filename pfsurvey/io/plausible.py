"""Physical plausibility of a walk's sensor tables, checked at ingest.

A table can be well formed (columns, dtypes, increasing time, finite values: the readers of
`pfsurvey.io.building` check that) and still not be a phone's measurement: a clock in
microseconds, an IMU logged at 0.1 Hz, accelerations of 1e300 m/s^2, or an accelerometer and
gyroscope recorded at different times. Each of these would give a walk of no steps that
nothing flags, so each is refused here with an `InputError` naming the file and column.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pfsurvey.errors import InputError

__all__ = [
    "IMU_RATE_HZ",
    "ACCEL_MAX_MS2",
    "ACCEL_MEDIAN_MS2",
    "GYRO_MAX_RADS",
    "MIN_OVERLAP",
    "check_rate",
    "check_accel",
    "check_gyro",
    "check_overlap",
    "check_imu",
]

#: sample rates an IMU table may have, Hz (median interval)
IMU_RATE_HZ = (5.0, 1000.0)
#: largest accelerometer magnitude, m/s^2: about 32 g, beyond the range of phone sensors
ACCEL_MAX_MS2 = 320.0
#: the range the median accelerometer magnitude must fall in, m/s^2 (0.5 g to 2 g): gravity
#: dominates a walk; a log in g (median about 1) falls outside
ACCEL_MEDIAN_MS2 = (4.9, 19.6)
#: largest gyroscope magnitude, rad/s (phone gyroscopes top out at 2000 deg/s, 35 rad/s)
GYRO_MAX_RADS = 40.0
#: the share of the shorter IMU table's time span the two tables must have in common
MIN_OVERLAP = 0.5


def _xyz_norm(df: pd.DataFrame) -> np.ndarray:
    """Per-row magnitude; rows whose largest component would overflow the square get that
    component (already far beyond any bound checked here)."""
    xyz = np.abs(df[["x", "y", "z"]].to_numpy(np.float64))
    big = xyz.max(axis=1) if len(xyz) else np.zeros(0)
    safe = big < 1e150
    out = big.copy()
    out[safe] = np.linalg.norm(xyz[safe], axis=1)
    return out


def check_rate(
    path: str | Path, df: pd.DataFrame, rate_hz: tuple[float, float] = IMU_RATE_HZ
) -> float:
    """The table's sample rate (1000 / median interval of ``t_ms``), Hz.

    Raises
    ------
    InputError
        Naming ``path`` and column ``t_ms`` when there are fewer than 2 samples or the
        rate is outside ``rate_hz``.
    """
    t = df["t_ms"].to_numpy(np.int64)
    if t.size < 2:
        raise InputError(path, f"column t_ms: {t.size} sample(s), too few to tell a sample rate")
    hz = 1000.0 / float(np.median(np.diff(t)))
    lo, hi = rate_hz
    if not lo <= hz <= hi:
        hint = " (is t_ms in microseconds?)" if hz < lo else ""
        raise InputError(
            path,
            f"column t_ms: sample rate {hz:.3g} Hz is outside {lo:g}-{hi:g} Hz{hint}",
        )
    return hz


def check_accel(path: str | Path, df: pd.DataFrame) -> None:
    """Refuse an accelerometer table whose magnitudes no phone can measure.

    Raises
    ------
    InputError
        Naming ``path`` and columns x, y, z: a sample above `ACCEL_MAX_MS2`, or a median
        magnitude outside `ACCEL_MEDIAN_MS2` (a log in g, or without gravity).
    """
    m = _xyz_norm(df)
    if m.size == 0:
        return
    if m.max() > ACCEL_MAX_MS2:
        i = int(np.argmax(m))
        raise InputError(
            path,
            f"columns x, y, z: acceleration of {m[i]:.3g} m/s^2 at row {i}, above the "
            f"{ACCEL_MAX_MS2:g} m/s^2 a phone can measure",
        )
    med = float(np.median(m))
    lo, hi = ACCEL_MEDIAN_MS2
    if not lo <= med <= hi:
        raise InputError(
            path,
            f"columns x, y, z: median acceleration {med:.3g} m/s^2 is outside "
            f"{lo:g}-{hi:g} m/s^2 (gravity is 9.81; is the unit g rather than m/s^2?)",
        )


def check_gyro(path: str | Path, df: pd.DataFrame) -> None:
    """Refuse a gyroscope table with a rate of turn above `GYRO_MAX_RADS` (deg/s logged?).

    Raises
    ------
    InputError
        Naming ``path``, columns x, y, z and the row.
    """
    m = _xyz_norm(df)
    if m.size and m.max() > GYRO_MAX_RADS:
        i = int(np.argmax(m))
        raise InputError(
            path,
            f"columns x, y, z: rate of turn {m[i]:.3g} rad/s at row {i}, above the "
            f"{GYRO_MAX_RADS:g} rad/s a phone can measure (is the unit deg/s?)",
        )


def check_overlap(a_path: str | Path, a: pd.DataFrame, b_path: str | Path, b: pd.DataFrame) -> None:
    """Refuse two IMU tables that do not cover the same time (`MIN_OVERLAP` of the shorter).

    Raises
    ------
    InputError
        Naming ``b_path`` (and ``a_path`` in the message) and both tables' time spans.
    """
    ta, tb = a["t_ms"].to_numpy(np.int64), b["t_ms"].to_numpy(np.int64)
    common = min(ta[-1], tb[-1]) - max(ta[0], tb[0])
    shorter = min(ta[-1] - ta[0], tb[-1] - tb[0])
    if common <= 0 or common < MIN_OVERLAP * shorter:
        raise InputError(
            b_path,
            f"column t_ms: {int(tb[0])}-{int(tb[-1])} ms overlaps {Path(a_path).name}'s "
            f"{int(ta[0])}-{int(ta[-1])} ms by {max(int(common), 0)} ms, less than "
            f"{MIN_OVERLAP:.0%} of the shorter table: the two were not recorded together",
        )


def check_imu(paths: dict[str, Path], tables: dict[str, pd.DataFrame]) -> dict[str, float]:
    """Every check above on a walk's ``accel`` and ``gyro`` tables.

    Parameters
    ----------
    paths, tables : dict
        Sensor name -> file and -> table (as read by `pfsurvey.io.building.read_sensor`);
        both need ``accel`` and ``gyro``.

    Returns
    -------
    dict
        ``{"accel": Hz, "gyro": Hz}``.

    Raises
    ------
    InputError
        From the first check that fails, naming the file and column.
    """
    rates = {name: check_rate(paths[name], tables[name]) for name in ("accel", "gyro")}
    check_accel(paths["accel"], tables["accel"])
    check_gyro(paths["gyro"], tables["gyro"])
    check_overlap(paths["accel"], tables["accel"], paths["gyro"], tables["gyro"])
    return rates
