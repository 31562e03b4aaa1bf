"""Parse and validate one ILC20 trace file (Indoor Location Competition 2.0).

The record format and its tokenisers are `pfsurvey.io.ilc_records`; this module turns
their output into an `IlcTrace`, checking it on the way.

Decisions (issue 2):

* A malformed line (wrong field count, unparsable or non-finite number, no type token,
  or two records run together without a newline) is skipped and counted as bad; the walk
  fails when bad lines exceed ``max_bad_line_share`` of its data lines.
* Timestamps going backwards within one record type are an error naming the file and
  line. An exact duplicate timestamp within IMU/magnetometer/waypoint records keeps the
  first record and drops the later one (counted in ``IlcTrace.n_duplicates``): the
  building format needs strictly increasing sensor time. WiFi lines of one scan share the
  scan's timestamp, so for WiFi only a decrease is an error.
* WiFi: ``scan_t_ms`` is the line's timestamp (when the scan completed, which is when
  the line was written); ``t_ms`` is the reading's own last-seen time. One BSSID may
  appear twice in one scan on two channels (seen in the sample): both rows are kept.
* No magnetometer or no WiFi records: valid, with a warning; the file is not written
  and only the stages that need it skip the walk. No accelerometer or gyroscope
  records, an empty file, or no waypoint (no start position) is an error.
* Only the first waypoint feeds the pipeline (``walk.toml`` start position); all go to
  ``truth.parquet`` (``truth_kind = "waypoints"``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pfsurvey.errors import InputError, not_utf8
from pfsurvey.io.building import empty_wifi
from pfsurvey.io.ilc_records import records_fast, records_slow

__all__ = ["IlcTrace", "read_trace", "parse_trace"]

log = logging.getLogger("pfsurvey")

_IMU = {
    "accel": "TYPE_ACCELEROMETER",
    "gyro": "TYPE_GYROSCOPE",
    "mag": "TYPE_MAGNETIC_FIELD",
    "rotvec": "TYPE_ROTATION_VECTOR",
}


@dataclass(frozen=True)
class IlcTrace:
    """One parsed ILC20 trace file.

    Attributes
    ----------
    path : Path
    header : dict
        ``key -> value`` strings from the ``#`` lines (``startTime``, ``SiteID``,
        ``FloorName``, ``Model`` ...); sensor description lines go to ``header["sensors"]``,
        a list of dicts.
    accel, gyro : (t_ms, xyz)
        ``t_ms`` (n,) int64 strictly increasing, ms; ``xyz`` (n, 3) float64 (m/s^2, rad/s).
    mag : (t_ms, xyz) or None
        uT; None when the file has no magnetometer records.
    rotvec : (t_ms, xyz) or None
        Rotation vector (x, y, z of the unit quaternion from the phone frame to
        east-north-up, as logged); None when the file has none.
    wifi : DataFrame
        Columns `pfsurvey.io.building.WIFI_COLUMNS`: t_ms (last-seen, int64 ms),
        scan_t_ms (scan completion, int64 ms), bssid (lower case), ssid, rssi_dbm,
        freq_mhz (float64); sorted by scan_t_ms (stable). Empty (with those columns) when there is no WiFi.
    waypoints : DataFrame
        t_ms (int64, strictly increasing), x_m, y_m (floor frame, m).
    n_lines : int
        Lines in the file (header included).
    n_data : int
        Non-empty, non-header lines.
    n_bad : int
        Malformed lines skipped.
    bad_examples : list of (line_no, text)
        The first few bad lines (1-based line numbers), text cut to 200 characters.
    n_skipped : dict
        Record type -> count of lines of types not kept.
    n_duplicates : dict
        Record type -> count of later records dropped for an exact duplicate timestamp.
    warnings : tuple of str
        What `parse_trace` logged for this file.
    """

    path: Path
    header: dict[str, Any]
    accel: tuple[np.ndarray, np.ndarray]
    gyro: tuple[np.ndarray, np.ndarray]
    mag: tuple[np.ndarray, np.ndarray] | None
    wifi: pd.DataFrame
    waypoints: pd.DataFrame
    n_lines: int
    n_data: int
    n_bad: int
    bad_examples: list[tuple[int, str]]
    n_skipped: dict[str, int]
    n_duplicates: dict[str, int]
    warnings: tuple[str, ...] = ()
    rotvec: tuple[np.ndarray, np.ndarray] | None = None


def _check_order(path: Path, ty: str, t: np.ndarray, lines: np.ndarray, strict: bool):
    """Raise on time going backwards; return a mask dropping exact duplicates if strict."""
    d = np.diff(t)
    back = np.flatnonzero(d < 0)
    if back.size:
        i = int(back[0]) + 1
        raise InputError(
            path,
            f"{ty} timestamp goes backwards: {int(t[i - 1])} ms "
            f"(line {int(lines[i - 1])}) then {int(t[i])} ms",
            line=int(lines[i]),
        )
    keep = np.ones(t.size, dtype=bool)
    if strict:
        keep[1:] = d > 0
    return keep


def read_trace(path: str | Path, max_bad_line_share: float = 0.01, warn_lines: int = 3) -> IlcTrace:
    """`parse_trace` without logging: the warnings stay in ``IlcTrace.warnings``."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(path, f"cannot read trace file: {exc.strerror or exc}") from None
    if not raw.strip():
        raise InputError(path, "empty file")
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff") or b"\x00" in raw[:4096]:
        raise InputError(path, not_utf8(raw))
    fast = records_fast(raw)
    if fast is not None:
        header, parsed, skipped, n_lines, n_data = fast
        bad, lines = [], []
    else:
        header, parsed, skipped, bad, lines, n_data = records_slow(raw)
        n_lines = len(lines)
    if n_data == 0:
        raise InputError(path, "no records (header only)")

    bad.sort()
    n_bad = len(bad)
    examples = [(ln, lines[ln - 1][:200]) for ln in bad[: max(warn_lines, 0)]]
    warnings: list[str] = []
    if n_bad:
        share = n_bad / n_data
        shown = "; ".join(f"line {ln}: {txt!r}" for ln, txt in examples)
        if share > max_bad_line_share:
            raise InputError(
                path,
                f"{n_bad} of {n_data} data lines malformed ({share:.2%}, "
                f"more than the allowed {max_bad_line_share:.2%}); {shown}",
                line=bad[0],
            )
        warnings.append(f"{path}: skipped {n_bad} malformed line(s) of {n_data}: {shown}")

    dups: dict[str, int] = {}
    out: dict[str, Any] = {}
    for key, ty in _IMU.items():
        t, v, _, lno, _ = parsed[ty]
        if t.size == 0:
            out[key] = None
            continue
        keep = _check_order(path, ty, t, lno, strict=True)
        if not keep.all():
            dups[ty] = int((~keep).sum())
        out[key] = (t[keep], np.ascontiguousarray(v[keep]))
    for key in ("accel", "gyro"):
        if out[key] is None:
            raise InputError(
                path, f"no {_IMU[key]} records: an accelerometer and a gyroscope are required"
            )
    if out["mag"] is None:
        warnings.append(f"{path}: no magnetometer records; stages needing it will skip this walk")

    t, v, ints, lno, (ssids, bssids) = parsed["TYPE_WIFI"]
    _check_order(path, "TYPE_WIFI", t, lno, strict=False)
    if t.size:
        wifi = pd.DataFrame(
            {
                "t_ms": ints[:, 0],
                "scan_t_ms": t,
                "bssid": bssids,
                "ssid": ssids,
                "rssi_dbm": v[:, 0],
                "freq_mhz": v[:, 1],
            }
        )
    else:
        wifi = empty_wifi()
        warnings.append(f"{path}: no WiFi records; stages needing WiFi will skip this walk")

    t, v, _, lno, _ = parsed["TYPE_WAYPOINT"]
    keep = _check_order(path, "TYPE_WAYPOINT", t, lno, strict=True)
    if not keep.all():
        dups["TYPE_WAYPOINT"] = int((~keep).sum())
    waypoints = pd.DataFrame({"t_ms": t[keep], "x_m": v[keep, 0], "y_m": v[keep, 1]})
    # the first waypoint is the walk's start: a malformed one before it would silently
    # move the start to the next waypoint, so the walk fails instead (naming the line)
    first_ok = int(lno[0]) if lno.size else None
    for ln in bad:
        if first_ok is not None and ln > first_ok:
            break
        if "TYPE_WAYPOINT" in lines[ln - 1]:
            raise InputError(
                path,
                "the first TYPE_WAYPOINT record (the start position) is "
                f"malformed: {lines[ln - 1][:200]!r}",
                line=ln,
            )
    if dups:
        warnings.append(
            f"{path}: dropped records with a duplicate timestamp (first kept): "
            + ", ".join(f"{k} {n}" for k, n in dups.items())
        )
    return IlcTrace(
        path=path,
        header=header,
        accel=out["accel"],
        gyro=out["gyro"],
        mag=out["mag"],
        wifi=wifi,
        waypoints=waypoints,
        n_lines=n_lines,
        n_data=n_data,
        n_bad=n_bad,
        bad_examples=examples,
        n_skipped=skipped,
        n_duplicates=dups,
        warnings=tuple(warnings),
        rotvec=out["rotvec"],
    )


def parse_trace(
    path: str | Path, max_bad_line_share: float = 0.01, warn_lines: int = 3
) -> IlcTrace:
    """Parse one ILC20 trace file.

    Parameters
    ----------
    path : path
        ``path_data_files/<walk>.txt``.
    max_bad_line_share : float
        Largest allowed share of malformed data lines; above it the file is an error.
    warn_lines : int
        How many malformed lines (number and text) the warning quotes.

    Returns
    -------
    IlcTrace
        Its ``warnings`` are also logged on the ``pfsurvey`` logger.

    Raises
    ------
    InputError
        Naming the file (and line): unreadable or empty file, too many malformed lines,
        a timestamp going backwards within one record type, no accelerometer or gyroscope.
    """
    tr = read_trace(path, max_bad_line_share, warn_lines)
    for w in tr.warnings:
        log.warning(w)
    return tr
