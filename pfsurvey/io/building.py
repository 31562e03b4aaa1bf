"""The building directory format: readers, writers, validation.

Layout::

    <bdir>/building.toml                     id, floors, walks [, north_deg table: floor -> deg]
    <bdir>/floors/<floor>/floorplan.geojson  local metres (see `pfsurvey.floorplan.geojson`)
    <bdir>/floors/<floor>/reference.parquet  optional manual grid survey: point, x_m, y_m, bssid,
                                             rssi_dbm, scan, t_ms (several scans per point)
    <bdir>/walks/<walk>/walk.toml            floor, start_x_m, start_y_m [, start_heading_rad, start_room]
    <bdir>/walks/<walk>/accel.parquet        t_ms int64, x, y, z  (m/s^2, phone frame)
    <bdir>/walks/<walk>/gyro.parquet         t_ms int64, x, y, z  (rad/s)
    <bdir>/walks/<walk>/mag.parquet          t_ms int64, x, y, z  (uT)            optional
    <bdir>/walks/<walk>/rotvec.parquet       t_ms int64, x, y, z  (rotation vector quaternion
                                             components, phone -> east-north-up)  optional
    <bdir>/walks/<walk>/wifi.parquet         t_ms, scan_t_ms, bssid, ssid, rssi_dbm, freq_mhz  optional
    <bdir>/walks/<walk>/truth.parquet        t_ms int64, x_m, y_m [, room]       optional

The simulator also writes floors/<floor>/aps.parquet (true access points),
floors/<floor>/furniture.parquet (obstacles not in the floorplan) and
walks/<walk>/truth_steps.parquet (true steps); the pipeline does not read them.

Units are stored in each Parquet field's metadata under the key ``unit`` (and with the
floor frame in the schema metadata, see `pfsurvey.files`). In the WiFi
table ``t_ms`` is the reading's own time (ILC20: the last-seen time of that BSSID) and
``scan_t_ms`` the time the scan completed.
"""

from __future__ import annotations

import datetime
import difflib
import json
import logging
import math
import re
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pfsurvey.errors import InputError

# the Parquet and atomic-write plumbing lives on the ground floor; re-exported here for the
# many readers that import it with the building format
from pfsurvey.files import atomic_write_bytes, field_units, read_document, read_table, write_table
from pfsurvey.io.georef import Georef, georef_from_table

__all__ = [
    "ID_RE",
    "SENSORS",
    "ORIENTATION",
    "BuildingMeta",
    "WalkMeta",
    "validate_id",
    "atomic_write_bytes",
    "write_table",
    "read_table",
    "write_sensor",
    "read_sensor",
    "write_wifi",
    "empty_wifi",
    "read_wifi",
    "drop_implausible_wifi",
    "RSSI_RANGE_DBM",
    "write_truth",
    "read_truth",
    "write_walk_toml",
    "read_walk_toml",
    "write_building_toml",
    "read_building",
    "walk_dir",
    "floor_dir",
    "dumps_toml",
    "BUILDING_TOML_KEYS",
    "BUILDING_WALK_KEYS",
    "WALK_TOML_KEYS",
    "toml_number",
    "toml_text",
    "reject_unknown",
]

ID_RE = re.compile(r"\A[A-Za-z0-9_.-]+\Z")  # full match: "$" would let a final "\n" through

#: sensor name -> (file name, unit of x/y/z)
SENSORS: dict[str, tuple[str, str]] = {
    "accel": ("accel.parquet", "m/s^2"),
    "gyro": ("gyro.parquet", "rad/s"),
    "mag": ("mag.parquet", "uT"),
}

#: optional orientation tables: name -> (file name, unit of x/y/z). ``rotvec``: Android's
#: rotation vector as logged, the x, y, z components of the unit quaternion rotating the
#: phone frame into east-north-up (magnetic north); w = sqrt(1 - x^2 - y^2 - z^2).
ORIENTATION: dict[str, tuple[str, str]] = {
    "rotvec": ("rotvec.parquet", "1"),
}

WIFI_UNITS = {"t_ms": "ms", "scan_t_ms": "ms", "rssi_dbm": "dBm", "freq_mhz": "MHz"}


def empty_wifi() -> pd.DataFrame:
    """A WiFi table of no readings, with the columns and dtypes `write_wifi` expects."""
    return pd.DataFrame(
        {
            "t_ms": np.zeros(0, np.int64),
            "scan_t_ms": np.zeros(0, np.int64),
            "bssid": pd.Series([], dtype=object),
            "ssid": pd.Series([], dtype=object),
            "rssi_dbm": np.zeros(0),
            "freq_mhz": np.zeros(0),
        }
    )


TRUTH_UNITS = {"t_ms": "ms", "x_m": "m", "y_m": "m"}


def validate_id(value: str, what: str, path: str | Path) -> str:
    """Check an id (building, floor, walk) is ``[A-Za-z0-9_.-]+`` and not ``.``/``..``.

    Raises
    ------
    InputError
        Naming ``path`` when the id could escape its directory or is malformed.
    """
    if not isinstance(value, str) or not ID_RE.fullmatch(value) or ".." in value or value == ".":
        raise InputError(
            path,
            f"invalid {what} id {value!r}: ids must match [A-Za-z0-9_.-]+ "
            "and may not be '.' or contain '..' (no path separators)",
        )
    return value


# --------------------------------------------------------------------------- sensors


def _check_time(path: Path, t: np.ndarray, strict: bool) -> None:
    if t.size == 0:
        raise InputError(path, "table is empty")
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0) if strict else np.flatnonzero(d < 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise InputError(
            path, f"timestamps go backwards at row {i}: {int(t[i - 1])} ms then {int(t[i])} ms"
        )


def _numeric_column(path: Path, df: pd.DataFrame, col: str, integer: bool = False) -> None:
    """Raise an `InputError` naming ``path`` and ``col`` unless the column is numeric (a
    bool is not a number; ``integer`` asks for an integer dtype)."""
    dt = df[col].dtype
    ok = pd.api.types.is_integer_dtype(dt) if integer else pd.api.types.is_numeric_dtype(dt)
    if not ok or pd.api.types.is_bool_dtype(dt):
        want = "integers" if integer else "numbers"
        raise InputError(path, f"column {col} must hold {want}, got {dt}")


def write_sensor(path: str | Path, sensor: str, t_ms: np.ndarray, xyz: np.ndarray) -> None:
    """Write one IMU/magnetometer table.

    Parameters
    ----------
    sensor : {"accel", "gyro", "mag", "rotvec"}
    t_ms : (n,) int64, ms, strictly increasing
    xyz : (n, 3) float, in the unit of `SENSORS` [sensor] (or `ORIENTATION`), phone frame
    """
    unit = {**SENSORS, **ORIENTATION}[sensor][1]
    t_ms = np.asarray(t_ms, dtype=np.int64)
    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    _check_time(Path(path), t_ms, strict=True)
    df = pd.DataFrame({"t_ms": t_ms, "x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]})
    write_table(
        path, df, units={"t_ms": "ms", "x": unit, "y": unit, "z": unit}, metadata={"sensor": sensor}
    )


def read_sensor(path: str | Path, sensor: str) -> pd.DataFrame:
    """Read and validate a sensor table: columns, dtypes, strictly increasing time, finite values."""
    path = Path(path)
    df = read_table(path)
    missing = {"t_ms", "x", "y", "z"} - set(df.columns)
    if missing:
        raise InputError(path, f"missing columns {sorted(missing)}")
    if df["t_ms"].dtype != np.int64:
        raise InputError(path, f"column t_ms must be int64 ms, got {df['t_ms'].dtype}")
    _check_time(path, df["t_ms"].to_numpy(), strict=True)
    for c in ("x", "y", "z"):
        _numeric_column(path, df, c)
    vals = df[["x", "y", "z"]].to_numpy(dtype=float)
    if not np.isfinite(vals).all():
        row = int(np.flatnonzero(~np.isfinite(vals).all(axis=1))[0])
        col = "xyz"[int(np.flatnonzero(~np.isfinite(vals[row]))[0])]
        raise InputError(path, f"column {col}: non-finite value at row {row}")
    unit = field_units(path).get("x")
    want = {**SENSORS, **ORIENTATION}[sensor][1]
    if unit is not None and unit != want:
        raise InputError(path, f"{sensor} unit is {unit!r}, expected {want!r}")
    return df


WIFI_COLUMNS = ["t_ms", "scan_t_ms", "bssid", "ssid", "rssi_dbm", "freq_mhz"]


def write_wifi(path: str | Path, df: pd.DataFrame) -> None:
    """Write the WiFi table (columns `WIFI_COLUMNS`), sorted by scan time then BSSID."""
    df = df.copy()
    if "scan_t_ms" not in df:
        df["scan_t_ms"] = df["t_ms"]
    df = df[WIFI_COLUMNS].astype(
        {
            "t_ms": "int64",
            "scan_t_ms": "int64",
            "bssid": str,
            "ssid": str,
            "rssi_dbm": "float64",
            "freq_mhz": "float64",
        }
    )
    df = df.sort_values(["scan_t_ms", "bssid"], kind="stable")
    write_table(path, df, units=WIFI_UNITS)


def read_wifi(path: str | Path, warn: Callable[[str], None] | None = None) -> pd.DataFrame:
    """Read and validate the WiFi table.

    Columns must have their types (times integer ms, rssi_dbm and freq_mhz numbers, bssid
    and ssid text): a table that does not is refused, naming the file and column. Readings
    no receiver can give (`drop_implausible_wifi`: RSSI outside [-120, 0] dBm, a null
    BSSID) are dropped, and ``warn`` (e.g. the ingest stage's ``ctx.warn``, which puts it in
    the walk's notes; default: the ``pfsurvey`` logger) is told how many.
    """
    path = Path(path)
    df = read_table(path)
    if "scan_t_ms" not in df and "t_ms" in df:
        df["scan_t_ms"] = df["t_ms"]
    missing = set(WIFI_COLUMNS) - set(df.columns)
    if missing:
        raise InputError(path, f"missing columns {sorted(missing)}")
    for c in ("t_ms", "scan_t_ms"):
        _numeric_column(path, df, c, integer=True)
    for c in ("rssi_dbm", "freq_mhz"):
        _numeric_column(path, df, c)
    for c in ("bssid", "ssid"):
        if not (pd.api.types.is_string_dtype(df[c].dtype) or df[c].isna().all()):
            raise InputError(path, f"column {c} must hold text, got {df[c].dtype}")
    if len(df) and not np.isfinite(df["rssi_dbm"].to_numpy(float)).all():
        raise InputError(path, "column rssi_dbm: non-finite value")
    df, dropped = drop_implausible_wifi(df)
    if dropped:
        (warn or logging.getLogger("pfsurvey").warning)(f"{path}: {dropped}")
    return df


#: RSSI a WiFi receiver can report, dBm: readings outside are not measurements
RSSI_RANGE_DBM = (-120.0, 0.0)


def drop_implausible_wifi(df: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """Drop WiFi readings no receiver can give: RSSI outside `RSSI_RANGE_DBM`, null or
    empty BSSID.

    Returns
    -------
    (DataFrame, str)
        The kept rows (index reset) and what was dropped, in words ("" when nothing).
    """
    lo, hi = RSSI_RANGE_DBM
    rssi = df["rssi_dbm"].to_numpy(float)
    bad_rssi = (rssi < lo) | (rssi > hi)
    bssid = df["bssid"]
    bad_bssid = (bssid.isna() | (bssid.astype(str).str.strip() == "")).to_numpy(bool)
    if not (bad_rssi.any() or bad_bssid.any()):
        return df, ""
    parts = []
    if bad_rssi.any():
        parts.append(
            f"{int(bad_rssi.sum())} reading(s) with rssi_dbm outside [{lo:g}, {hi:g}] dBm "
            f"(e.g. {rssi[bad_rssi][0]:g})"
        )
    if bad_bssid.any():
        parts.append(f"{int(bad_bssid.sum())} reading(s) with a null or empty bssid")
    kept = df.loc[~(bad_rssi | bad_bssid)].reset_index(drop=True)
    return kept, "dropped " + " and ".join(parts) + f" of {len(df)}"


def write_truth(path: str | Path, df: pd.DataFrame) -> None:
    """Write ground truth: t_ms int64, x_m, y_m and optionally room (str)."""
    cols = ["t_ms", "x_m", "y_m"] + (["room"] if "room" in df else [])
    df = df[cols].astype({"t_ms": "int64", "x_m": "float64", "y_m": "float64"})
    write_table(path, df, units=TRUTH_UNITS)


def read_truth(path: str | Path) -> pd.DataFrame:
    path = Path(path)
    df = read_table(path)
    missing = {"t_ms", "x_m", "y_m"} - set(df.columns)
    if missing:
        raise InputError(path, f"missing columns {sorted(missing)}")
    _numeric_column(path, df, "t_ms", integer=True)
    for c in ("x_m", "y_m"):
        _numeric_column(path, df, c)
    _check_time(path, df["t_ms"].to_numpy(), strict=False)
    return df


# --------------------------------------------------------------------------- TOML


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):  # JSON's escapes are TOML's; TOML also wants DEL escaped
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, (datetime.date, datetime.time)):  # TOML's own date and time syntax
        return v.isoformat()
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _toml_value(k)


def _toml_table(name: str, body: dict[str, Any]) -> list[str]:
    """``[name]`` and its keys, then its sub-tables as ``[name.sub]`` (nested tables such
    as ``[georef.F1]`` survive a rewrite)."""
    lines = ["", f"[{name}]"]
    subs = []
    for kk, vv in body.items():
        if vv is None:
            continue
        if isinstance(vv, dict):
            subs.append((f"{name}.{_toml_key(kk)}", vv))
        else:
            lines.append(f"{_toml_key(kk)} = {_toml_value(vv)}")
    for sub, sbody in subs:
        lines += _toml_table(sub, sbody)
    return lines


def dumps_toml(data: dict[str, Any]) -> str:
    """Serialise flat keys, nested tables and arrays of flat tables to TOML."""
    lines, tables, arrays = [], [], []
    for k, v in data.items():
        if v is None:
            continue
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            arrays.append((k, v))
        else:
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, body in tables:
        lines += _toml_table(_toml_key(k), body)
    for k, items in arrays:
        for body in items:
            lines += ["", f"[[{_toml_key(k)}]]"] + [
                f"{_toml_key(kk)} = {_toml_value(vv)}" for kk, vv in body.items() if vv is not None
            ]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class WalkMeta:
    """Contents of ``walk.toml``.

    Attributes
    ----------
    id, floor : str
    start_x_m, start_y_m : float
        Surveyor-given start position in the floor frame, m.
    start_heading_rad : float or None
        Start heading (0 = +x/east, counter-clockwise), rad.
    start_room : str or None
    truth_kind : {"dense", "waypoints", None}
        What truth.parquet holds, if present.
    source : str
        Where the walk came from ("ilc20", "sim", ...).
    """

    id: str
    floor: str
    start_x_m: float
    start_y_m: float
    start_heading_rad: float | None = None
    start_room: str | None = None
    truth_kind: str | None = None
    source: str = "unknown"
    extra: dict[str, Any] = field(default_factory=dict)


def write_walk_toml(path: str | Path, meta: WalkMeta) -> None:
    d = asdict(meta)
    extra = d.pop("extra") or None
    if extra:
        d["extra"] = extra
    atomic_write_bytes(path, dumps_toml(d).encode())


#: the keys walk.toml may hold (`WalkMeta`'s fields), in the order of the ingest stage's
#: ``meta`` table
WALK_TOML_KEYS = (
    "id",
    "floor",
    "start_x_m",
    "start_y_m",
    "start_heading_rad",
    "start_room",
    "truth_kind",
    "source",
    "extra",
)


#: what ``truth_kind`` may say (see `WalkMeta`)
TRUTH_KINDS = ("dense", "waypoints")


def toml_number(path: Path, d: dict[str, Any], key: str, where: str = "") -> float | None:
    """``d[key]`` as a finite float, None when absent.

    Raises
    ------
    InputError
        Naming ``path`` and the key (``where`` prefixes it, e.g. ``"walks[2]."``) when the
        value is not a finite number; a bool (``true``) is not a number.
    """
    if key not in d:
        return None
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(path, f"{where}{key} must be a number, got {type(v).__name__} {v!r}")
    try:
        f = float(v)
    except OverflowError:
        f = math.inf
    if not math.isfinite(f):
        raise InputError(path, f"{where}{key} is not finite, got {v!r}")
    return f


def toml_text(
    path: Path, d: dict[str, Any], key: str, choices: tuple[str, ...] | None = None
) -> str | None:
    """``d[key]`` as a string (one of ``choices`` where given), None when absent.

    Raises
    ------
    InputError
        Naming ``path`` and the key when the value is not a string or not a choice.
    """
    if key not in d:
        return None
    v = d[key]
    if not isinstance(v, str):
        raise InputError(path, f"{key} must be a string, got {type(v).__name__} {v!r}")
    if choices is not None and v not in choices:
        raise InputError(path, f"{key} must be one of {', '.join(choices)}, got {v!r}")
    return v


def reject_unknown(path: Path, d: dict[str, Any], known: Iterable[str], where: str = "") -> None:
    """Raise an `InputError` naming ``path`` and every key of ``d`` not in ``known`` (with
    the closest known key, for a typo such as ``[[walk]]``)."""
    known = tuple(known)
    unknown = sorted(set(d) - set(known))
    if not unknown:
        return
    hints = []
    for k in unknown:
        close = difflib.get_close_matches(k, known, n=1)
        hints.append(f"{where}{k!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    raise InputError(path, f"unknown keys {', '.join(hints)}; known: {', '.join(sorted(known))}")


def _or(v: str | None, default: str) -> str:
    return default if v is None else v


def read_walk_toml(path: str | Path) -> WalkMeta:
    """Read and validate ``walk.toml`` (`WALK_TOML_KEYS`).

    Raises
    ------
    InputError
        Naming the file and the key: a missing or unknown key, a bad id, a value of the
        wrong type (a string heading, a bool position, a list for ``truth_kind``).
    """
    path = Path(path)
    d = read_document(path, "toml")
    for key in ("id", "floor", "start_x_m", "start_y_m"):
        if key not in d:
            raise InputError(path, f"missing key {key!r}")
    reject_unknown(path, d, WALK_TOML_KEYS)
    validate_id(d["id"], "walk", path)
    validate_id(d["floor"], "floor", path)
    sx, sy = toml_number(path, d, "start_x_m"), toml_number(path, d, "start_y_m")
    assert sx is not None and sy is not None  # present, checked above
    extra = d.get("extra", {})
    if not isinstance(extra, dict):
        raise InputError(path, f"extra must be a table, got {type(extra).__name__}")
    return WalkMeta(
        id=d["id"],
        floor=d["floor"],
        start_x_m=sx,
        start_y_m=sy,
        start_heading_rad=toml_number(path, d, "start_heading_rad"),
        start_room=toml_text(path, d, "start_room"),
        truth_kind=toml_text(path, d, "truth_kind", TRUTH_KINDS),
        source=_or(toml_text(path, d, "source"), "unknown"),
        extra=extra,
    )


@dataclass(frozen=True)
class BuildingMeta:
    """Contents of ``building.toml``: id, floor ids, walk id -> floor id, and north per floor.

    ``north_deg`` maps a floor id to the direction of magnetic north in that floor's frame,
    degrees counter-clockwise from the floor's +x axis (written as a ``[north_deg]`` table,
    ``F1 = 90.0``); a floor without it gets no compass heading.
    """

    id: str
    floors: tuple[str, ...]
    walks: tuple[tuple[str, str], ...]  # (walk id, floor id)
    root: Path | None = None
    north_deg: tuple[tuple[str, float], ...] = ()  # (floor id, deg)
    georef: tuple[tuple[str, Georef], ...] = ()  # (floor id, where its frame lies on WGS-84)

    def north_of(self, floor: str) -> float | None:
        """Magnetic north of ``floor`` (deg counter-clockwise from +x), None when unknown."""
        return dict(self.north_deg).get(floor)

    def georef_of(self, floor: str) -> Georef | None:
        """The georeference of ``floor`` (`pfsurvey.io.georef.Georef`), None when unknown."""
        return dict(self.georef).get(floor)

    def walks_on(self, floor: str) -> list[str]:
        return [w for w, f in self.walks if f == floor]


#: the keys building.toml may hold at its top level; another is refused, naming it (a
#: ``[[walk]]`` typo would otherwise give a building of no walks). ``georef`` (a table per
#: floor) is accepted here and validated by its reader.
BUILDING_TOML_KEYS: tuple[str, ...] = ("id", "floors", "walks", "north_deg", "georef")

#: the keys of one ``[[walks]]`` entry of building.toml
BUILDING_WALK_KEYS: tuple[str, ...] = ("id", "floor")


def write_building_toml(bdir: str | Path, meta: BuildingMeta) -> None:
    d = {
        "id": meta.id,
        "floors": list(meta.floors),
        "north_deg": {f: float(v) for f, v in meta.north_deg} or None,
        "georef": {f: g.to_table() for f, g in meta.georef} or None,
        "walks": [{"id": w, "floor": f} for w, f in meta.walks],
    }
    atomic_write_bytes(Path(bdir) / "building.toml", dumps_toml(d).encode())


def read_building(bdir: str | Path) -> BuildingMeta:
    """Read and validate ``building.toml`` and the presence of each floor and walk.

    Raises
    ------
    InputError
        Naming the file, for a malformed TOML, a bad id, an unknown floor or a missing
        floorplan. Missing walk directories are reported per walk at ingest, not here,
        so that one broken walk fails alone.
    """
    bdir = Path(bdir)
    path = bdir / "building.toml"
    d = read_document(path, "toml")
    reject_unknown(path, d, BUILDING_TOML_KEYS)
    if "id" not in d:
        raise InputError(path, "missing key 'id'")
    bid = validate_id(d["id"], "building", path)
    raw_floors = d.get("floors", [])
    if not isinstance(raw_floors, list):
        raise InputError(path, f"floors must be a list of floor ids, got {raw_floors!r}")
    floors = tuple(validate_id(f, "floor", path) for f in raw_floors)
    if not floors:
        raise InputError(path, "no floors listed")
    if len(set(floors)) != len(floors):
        raise InputError(path, "floors lists a floor twice")
    raw_walks = d.get("walks", [])
    if not isinstance(raw_walks, list):
        raise InputError(path, "walks must be an array of tables ([[walks]] with id, floor)")
    walks = []
    seen = set()
    for i, w in enumerate(raw_walks):
        if not isinstance(w, dict) or "id" not in w or "floor" not in w:
            raise InputError(path, f"walks[{i}] needs id and floor")
        reject_unknown(path, w, BUILDING_WALK_KEYS, where=f"walks[{i}].")
        wid = validate_id(w["id"], "walk", path)
        fid = validate_id(w["floor"], "floor", path)
        if fid not in floors:
            raise InputError(path, f"walk {wid!r} is on unknown floor {fid!r}")
        if wid in seen:
            raise InputError(path, f"walk {wid!r} listed twice")
        seen.add(wid)
        walks.append((wid, fid))
    for f in floors:
        fp = floor_dir(bdir, f) / "floorplan.geojson"
        if not fp.exists():
            raise InputError(fp, "floorplan not found")
    north = d.get("north_deg", {})
    if not isinstance(north, dict):
        raise InputError(path, "north_deg must be a table: floor id = degrees")
    for f, v in north.items():
        if f not in floors:
            raise InputError(path, f"north_deg names unknown floor {f!r}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise InputError(path, f"north_deg.{f} must be a finite number of degrees, got {v!r}")
    geo = d.get("georef", {})
    if not isinstance(geo, dict):
        raise InputError(path, "georef must hold one table per floor: [georef.<floor>]")
    for f in geo:
        if f not in floors:
            raise InputError(path, f"georef names unknown floor {f!r}")
    return BuildingMeta(
        id=bid,
        floors=floors,
        walks=tuple(walks),
        root=bdir.resolve(),
        north_deg=tuple((f, float(v)) for f, v in north.items()),
        georef=tuple((f, georef_from_table(g, path, f)) for f, g in geo.items()),
    )


def walk_dir(bdir: str | Path, walk: str) -> Path:
    return Path(bdir) / "walks" / walk


def floor_dir(bdir: str | Path, floor: str) -> Path:
    return Path(bdir) / "floors" / floor
