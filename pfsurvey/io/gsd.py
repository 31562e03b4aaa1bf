"""Parse one GetSensorData log (LOPSI / CAR-CSIC's Android logger, text format v2.x).

A log is ``%`` header lines (the phone's manufacturer and model, the record formats), then
one ``;``-separated record a line, its 4-letter type first. Records used (`KEPT`):

====== ======================================================= ===================
type   fields after the type                                   goes to
====== ======================================================= ===================
ACCE   app s; sensor s; x; y; z (m/s^2); accuracy              accel.parquet
GYRO   app s; sensor s; x; y; z (rad/s); accuracy              gyro.parquet
MAGN   app s; sensor s; x; y; z (uT); accuracy                 mag.parquet
AHRS   app s; sensor s; pitch; roll; yaw (deg); q2; q3; q4;    rotvec.parquet
       accuracy                                                (q2, q3, q4)
PRES   app s; sensor s; pressure (hPa); accuracy               the floor-change cut
WIFI   app s; sensor s; SSID; BSSID; frequency MHz; RSS dBm    wifi.parquet
POSI   app s; counter; lat; lon (deg); floor; building         taps (truth, check-ins)
====== ======================================================= ===================

Every other type (GNSS, BLE4, SOUN, LIGH, ...) is skipped and counted.

Clocks. Sensor rows carry the sensor clock (SensorTimestamp: Android's elapsed time since
boot, an accurate sampling time) and the app clock (when the app read the row, seconds since
the log started). Every table uses the sensor clock, ``t_ms = round(SensorTimestamp *
1000)``. POSI lines carry only the app clock: they are mapped onto the sensor clock by the
offset ``sensor - app`` fitted on the ACCE rows (the median, robust to the app's read
delays; `ClockFit` reports its spread). A WiFi reading's ``t_ms`` is its own sensor
timestamp (when the access point was last seen), ``scan_t_ms`` the line's app time mapped
the same way (when the app got the scan).

AHRS. GetSensorData logs Android's TYPE_ROTATION_VECTOR: q2, q3, q4 are the x, y, z
components of the unit quaternion from the phone frame to east-north-up (magnetic north),
exactly the ``rotvec`` table's convention (`pfsurvey.io.building.ORIENTATION`). Checked on
the IPIN 2023 logs (SM-A520F, SM-G930F): the azimuth of the phone's +y axis from q2-q4
agrees with the tilt-compensated magnetometer's to a median of 0.2 deg, and the logged
YawZ is minus that azimuth (counter-clockwise degrees), to 1e-3 deg.

Decisions: a malformed kept line (too few or too many fields, a number that does not
parse or is not finite) is skipped and counted; the log fails when they exceed
``max_bad_line_share`` of its data lines. Sensor timestamps going backwards: sorted with a
warning when fewer than 1 % of a type's rows do, else an error naming the line. Rows of
one type with the same millisecond keep the first (the building format needs strictly
increasing time). No ACCE or no GYRO rows is an error; no MAGN, AHRS, WIFI or PRES rows is
valid (a warning for MAGN and WIFI).
"""

from __future__ import annotations

import io
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pfsurvey.errors import InputError, not_utf8
from pfsurvey.io.building import empty_wifi

__all__ = ["KEPT", "ClockFit", "GsdLog", "read_gsd", "fit_clock", "order_rows"]

log = logging.getLogger("pfsurvey")

#: numeric record type -> (number of ``;`` fields after the type without / with accuracy)
_NUMERIC = {"ACCE": (5, 6), "GYRO": (5, 6), "MAGN": (5, 6), "AHRS": (8, 9), "PRES": (3, 4)}
KEPT = (*_NUMERIC, "WIFI", "POSI")
#: the share of a type's rows allowed to go back in time (they are sorted, with a warning)
MAX_BACKWARDS_SHARE = 0.01


@dataclass(frozen=True)
class ClockFit:
    """The app clock -> sensor clock offset fitted on the ACCE rows.

    Attributes
    ----------
    offset_ms : float
        Median of ``sensor - app`` over the ACCE rows, ms; ``sensor = app + offset``.
    mad_ms : float
        Median absolute deviation of the residuals, ms.
    p99_ms : float
        99th percentile of the absolute residuals, ms.
    n : int
        Rows fitted.
    """

    offset_ms: float
    mad_ms: float
    p99_ms: float
    n: int

    def to_sensor_ms(self, app_s: np.ndarray) -> np.ndarray:
        """App clock (s, shape (n,)) -> sensor clock t_ms (n,) int64."""
        return np.round(np.asarray(app_s, dtype=np.float64) * 1000.0 + self.offset_ms).astype(
            np.int64
        )


def fit_clock(app_s: np.ndarray, sensor_s: np.ndarray) -> ClockFit:
    """Fit the offset ``sensor - app`` (median) of rows carrying both clocks (s, shape (n,))."""
    d = (np.asarray(sensor_s, np.float64) - np.asarray(app_s, np.float64)) * 1000.0
    off = float(np.median(d))
    r = np.abs(d - off)
    return ClockFit(off, float(np.median(r)), float(np.percentile(r, 99)), int(d.size))


@dataclass(frozen=True)
class GsdLog:
    """One parsed GetSensorData log.

    Attributes
    ----------
    path : Path
    header : dict of str
        ``manufacturer``, ``model``, ``android``, ``app_version`` and ``created`` where the
        header gives them.
    accel, gyro : (t_ms, xyz)
        ``t_ms`` (n,) int64 strictly increasing (sensor clock, ms); ``xyz`` (n, 3) float64.
    mag, rotvec : (t_ms, xyz) or None
        Magnetometer (uT) and AHRS quaternion components q2-q4 (see the module docstring).
    pressure : (t_ms, hpa) or None
        (n,) int64 and (n,) float64, hPa.
    wifi : DataFrame
        `pfsurvey.io.building.WIFI_COLUMNS`, sorted by scan_t_ms (stable).
    taps : DataFrame
        The POSI lines in file order: t_ms (int64, sensor clock), app_s, counter (int64),
        lat, lon (deg), floor, building (str, as logged), line (1-based).
    clock : ClockFit
    n_data, n_bad : int
        Data lines, and malformed kept lines skipped.
    n_skipped : dict
        Record type -> lines of types not kept.
    warnings : tuple of str
    """

    path: Path
    header: dict[str, str]
    accel: tuple[np.ndarray, np.ndarray]
    gyro: tuple[np.ndarray, np.ndarray]
    mag: tuple[np.ndarray, np.ndarray] | None
    rotvec: tuple[np.ndarray, np.ndarray] | None
    pressure: tuple[np.ndarray, np.ndarray] | None
    wifi: pd.DataFrame
    taps: pd.DataFrame
    clock: ClockFit
    n_data: int
    n_bad: int
    n_skipped: dict[str, int]
    warnings: tuple[str, ...] = ()


_HEADER_KEYS = {
    "Manufacturer": "manufacturer",
    "Model": "model",
    "Android version Release": "android",
    "Version": "app_version",
    "Date of creation": "created",
}


def _header(lines: list[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for line in lines:
        body = line.lstrip("%").strip()
        if body.startswith("Version "):
            out.setdefault("app_version", body[len("Version ") :].strip())
            continue
        key, sep, val = body.partition(":")
        name = _HEADER_KEYS.get(key.strip())
        if sep and name and name not in out:
            out[name] = val.strip()
    return out


def _numeric(
    lines: list[str], idx: list[int], n_min: int, n_max: int
) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Parse numeric records (all fields after the type) of the lines ``idx``.

    Returns
    -------
    vals : (k, n_min) float64, the fields after the type (accuracy dropped)
    line_no : (k,) int64, 1-based
    bad : 1-based line numbers of the malformed rows (dropped)
    """
    if not idx:
        return np.zeros((0, n_min)), np.zeros(0, np.int64), []
    counts = np.fromiter((lines[i].rstrip(";").count(";") for i in idx), np.int64, len(idx))
    ok = (counts >= n_min) & (counts <= n_max)
    good = [i for i, g in zip(idx, ok) if g]
    bad = [i + 1 for i, g in zip(idx, ok) if not g]
    if not good:
        return np.zeros((0, n_min)), np.zeros(0, np.int64), bad
    text = "\n".join(lines[i].rstrip(";") for i in good)
    kw: dict[str, Any] = dict(
        sep=";", header=None, names=list(range(n_max + 1)), usecols=list(range(1, n_min + 1))
    )
    try:  # the C parser straight to float64; a bad number makes it raise
        vals = pd.read_csv(io.StringIO(text), dtype=np.float64, **kw).to_numpy(np.float64)
    except ValueError:  # find the rows: the bad numbers become NaN (dropped below)
        df = pd.read_csv(io.StringIO(text), dtype=str, na_filter=False, **kw)
        vals = np.column_stack(
            [pd.to_numeric(df[c], errors="coerce").to_numpy(np.float64) for c in df.columns]
        )
    fin = np.isfinite(vals).all(axis=1)
    line_no = np.asarray(good, np.int64) + 1
    if not fin.all():
        bad += line_no[~fin].tolist()
        vals, line_no = vals[fin], line_no[fin]
    return vals, line_no, bad


def order_rows(
    path: Path, ty: str, t_ms: np.ndarray, line_no: np.ndarray
) -> tuple[np.ndarray, list[str]]:
    """Indices putting one record type's rows in strictly increasing time.

    Backward steps are sorted (stable) with a warning when fewer than
    `MAX_BACKWARDS_SHARE` of the rows take one, else an error naming the first; later rows
    with the millisecond of an earlier one are dropped (counted in the warning).

    Parameters
    ----------
    t_ms, line_no : (n,) int64

    Returns
    -------
    keep : (k,) int64 indices into the rows, in time order
    warnings : list of str
    """
    warnings: list[str] = []
    n = t_ms.size
    order = np.arange(n)
    back = np.flatnonzero(np.diff(t_ms) < 0)
    if back.size:
        share = back.size / max(n, 1)
        i = int(back[0]) + 1
        if share >= MAX_BACKWARDS_SHARE:
            raise InputError(
                path,
                f"{ty} sensor timestamps go backwards {back.size} times ({share:.1%} of the rows, "
                f"{MAX_BACKWARDS_SHARE:.0%} allowed): {int(t_ms[i - 1])} ms (line "
                f"{int(line_no[i - 1])}) then {int(t_ms[i])} ms",
                line=int(line_no[i]),
            )
        warnings.append(
            f"{path}: {ty} sensor timestamps go backwards {back.size} times (first at line "
            f"{int(line_no[i])}); the rows were sorted by sensor time"
        )
        order = np.argsort(t_ms, kind="stable")
    ts = t_ms[order]
    keep = np.ones(n, dtype=bool)
    keep[1:] = np.diff(ts) > 0
    if not keep.all():
        warnings.append(
            f"{path}: {ty}: dropped {int((~keep).sum())} rows with the millisecond of an "
            "earlier one (first kept)"
        )
    return order[keep], warnings


def _wifi(path: Path, lines: list[str], idx: list[int], clock: ClockFit):
    """WIFI lines -> WiFi table and the malformed line numbers.

    The SSID may itself hold ``;``: the fields are taken from both ends.
    """
    rows, bad, line_no = [], [], []
    for i in idx:
        parts = lines[i].rstrip(";").split(";")
        if len(parts) < 7:
            bad.append(i + 1)
            continue
        try:
            app, sensor = float(parts[1]), float(parts[2])
            freq, rss = float(parts[-2]), float(parts[-1])
        except ValueError:
            bad.append(i + 1)
            continue
        bssid = parts[-3].strip().lower()
        if not bssid or not np.isfinite([app, sensor, freq, rss]).all():
            bad.append(i + 1)
            continue
        rows.append((app, sensor, ";".join(parts[3:-3]), bssid, freq, rss))
        line_no.append(i + 1)
    if not rows:
        empty = empty_wifi()
        return empty, bad
    apps, sensors, ssids, bssids, freqs, rsss = zip(*rows)
    scan_t = clock.to_sensor_ms(np.asarray(apps))
    lno = np.asarray(line_no, np.int64)
    back = np.flatnonzero(np.diff(scan_t) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise InputError(
            path,
            f"WIFI app timestamps go backwards: {apps[i - 1]} s (line {int(lno[i - 1])}) "
            f"then {apps[i]} s",
            line=int(lno[i]),
        )
    df = pd.DataFrame(
        {
            "t_ms": np.round(np.asarray(sensors) * 1000.0).astype(np.int64),
            "scan_t_ms": scan_t,
            "bssid": list(bssids),
            "ssid": list(ssids),
            "rssi_dbm": np.asarray(rsss, np.float64),
            "freq_mhz": np.asarray(freqs, np.float64),
        }
    )
    return df, bad


def _posi(path: Path, lines: list[str], idx: list[int], clock: ClockFit):
    """POSI lines -> taps table (file order) and the malformed line numbers."""
    rows, bad = [], []
    for i in idx:
        parts = [p.strip() for p in lines[i].rstrip(";").split(";")]
        if len(parts) < 5:
            bad.append(i + 1)
            continue
        try:
            app, counter = float(parts[1]), int(float(parts[2]))
            lat, lon = float(parts[3]), float(parts[4])
        except ValueError:
            bad.append(i + 1)
            continue
        if not np.isfinite([app, lat, lon]).all():
            bad.append(i + 1)
            continue
        floor = parts[5] if len(parts) > 5 else ""
        building = parts[6] if len(parts) > 6 else ""
        rows.append((app, counter, lat, lon, floor, building, i + 1))
    cols = ["app_s", "counter", "lat", "lon", "floor", "building", "line"]
    taps = pd.DataFrame(rows, columns=cols)
    taps = taps.astype({"app_s": "float64", "counter": "int64", "lat": "float64"})
    taps = taps.astype({"lon": "float64", "line": "int64", "floor": str, "building": str})
    taps.insert(0, "t_ms", clock.to_sensor_ms(taps["app_s"].to_numpy()))
    back = np.flatnonzero(np.diff(taps["app_s"].to_numpy()) <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise InputError(
            path,
            f"POSI timestamps do not increase: {taps['app_s'].iloc[i - 1]} s (line "
            f"{int(taps['line'].iloc[i - 1])}) then {taps['app_s'].iloc[i]} s",
            line=int(taps["line"].iloc[i]),
        )
    return taps, bad


def read_gsd(path: str | Path, max_bad_line_share: float = 0.01, warn_lines: int = 3) -> GsdLog:
    """Parse one GetSensorData log (see the module docstring for the decisions).

    Parameters
    ----------
    path : path
        The ``.txt`` log.
    max_bad_line_share : float
        Largest allowed share of malformed kept lines among the data lines.
    warn_lines : int
        How many malformed line numbers the warning quotes.

    Returns
    -------
    GsdLog
        Its ``warnings`` are not logged here.

    Raises
    ------
    InputError
        Naming the file (and line): unreadable, empty or not UTF-8; no ACCE or no GYRO
        records; too many malformed lines; sensor time going backwards too often; WIFI or
        POSI times going backwards.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(path, f"cannot read log file: {exc.strerror or exc}") from None
    if not raw.strip():
        raise InputError(path, "empty file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(path, not_utf8(raw, exc)) from None
    if "\x00" in text[:4096]:
        raise InputError(path, not_utf8(raw))
    lines = text.splitlines()
    groups: dict[str, list[int]] = {}
    header_lines: list[str] = []
    other: list[int] = []
    for i, line in enumerate(lines):
        if line[4:5] == ";":
            groups.setdefault(line[:4], []).append(i)
        elif line.startswith("%"):
            header_lines.append(line)
        elif line.strip():
            other.append(i)
    n_data = sum(len(v) for v in groups.values()) + len(other)
    if n_data == 0:
        raise InputError(path, "no records (header only)")
    header = _header(header_lines)
    n_skipped = {k: len(v) for k, v in sorted(groups.items()) if k not in KEPT}
    bad: list[int] = [i + 1 for i in other]
    warnings: list[str] = []
    num: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for ty, (n_min, n_max) in _NUMERIC.items():
        vals, lno, b = _numeric(lines, groups.get(ty, []), n_min, n_max)
        bad += b
        num[ty] = (vals, lno)
    for ty in ("ACCE", "GYRO"):
        if num[ty][0].shape[0] == 0:
            raise InputError(
                path,
                f"no {ty} records: GetSensorData's accelerometer (ACCE) and gyroscope (GYRO) "
                "are required",
            )
    acc_vals = num["ACCE"][0]
    clock = fit_clock(acc_vals[:, 0], acc_vals[:, 1])
    wifi, b = _wifi(path, lines, groups.get("WIFI", []), clock)
    bad += b
    taps, b = _posi(path, lines, groups.get("POSI", []), clock)
    bad += b
    if bad:
        bad.sort()
        share = len(bad) / n_data
        shown = "; ".join(f"line {ln}: {lines[ln - 1][:120]!r}" for ln in bad[:warn_lines])
        if share > max_bad_line_share:
            raise InputError(
                path,
                f"{len(bad)} of {n_data} data lines malformed ({share:.2%}, more than the "
                f"allowed {max_bad_line_share:.2%}); {shown}",
                line=bad[0],
            )
        warnings.append(f"{path}: skipped {len(bad)} malformed line(s) of {n_data}: {shown}")

    tables: dict[str, tuple[np.ndarray, np.ndarray] | None] = {}
    for ty, cols in (("ACCE", (2, 5)), ("GYRO", (2, 5)), ("MAGN", (2, 5)), ("AHRS", (5, 8))):
        vals, lno = num[ty]
        if vals.shape[0] == 0:
            tables[ty] = None
            continue
        t = np.round(vals[:, 1] * 1000.0).astype(np.int64)
        keep, w = order_rows(path, ty, t, lno)
        warnings += w
        tables[ty] = (t[keep], np.ascontiguousarray(vals[keep, cols[0] : cols[1]]))
    pressure = None
    pv, plno = num["PRES"]
    if pv.shape[0]:
        t = np.round(pv[:, 1] * 1000.0).astype(np.int64)
        keep, w = order_rows(path, "PRES", t, plno)
        warnings += w
        pressure = (t[keep], pv[keep, 2].copy())
    if tables["MAGN"] is None:
        warnings.append(f"{path}: no MAGN records; stages needing the magnetometer skip the walk")
    if len(wifi) == 0:
        warnings.append(f"{path}: no WIFI records; stages needing WiFi skip the walk")
    acc, gyr = tables["ACCE"], tables["GYRO"]
    assert acc is not None and gyr is not None  # checked above
    return GsdLog(
        path=path,
        header=header,
        accel=acc,
        gyro=gyr,
        mag=tables["MAGN"],
        rotvec=tables["AHRS"],
        pressure=pressure,
        wifi=wifi.sort_values("scan_t_ms", kind="stable").reset_index(drop=True),
        taps=taps,
        clock=clock,
        n_data=n_data,
        n_bad=len(bad),
        n_skipped=n_skipped,
        warnings=tuple(warnings),
    )


def describe(lg: GsdLog) -> dict[str, Any]:
    """A few facts of a parsed log for walk.toml's ``extra`` (JSON/TOML-safe values)."""
    h = lg.header
    out: dict[str, Any] = {"device": h.get("model", "unknown")}
    for k in ("manufacturer", "android", "app_version"):
        if k in h:
            out[k] = h[k]
    out["log_file"] = lg.path.name
    out["clock_offset_ms"] = round(lg.clock.offset_ms, 3)
    out["clock_mad_ms"] = round(lg.clock.mad_ms, 3)
    out["clock_p99_ms"] = round(lg.clock.p99_ms, 3)
    return out
