"""Import Indoor Location Competition 2.0 (ILC20) walks into a building directory.

An ILC20 floor directory holds ``geojson_map.json`` (lon/lat), ``floor_info.json`` and
``path_data_files/<walk>.txt``. A trace file is tab-separated: ``#`` header lines, then
one record per line, ``t_ms TYPE_X fields...``. Kept record types:

======================== ============================================ ===============
type                     fields after the type                        goes to
======================== ============================================ ===============
TYPE_ACCELEROMETER       x y z accuracy (m/s^2)                       accel.parquet
TYPE_GYROSCOPE           x y z accuracy (rad/s)                       gyro.parquet
TYPE_MAGNETIC_FIELD      x y z accuracy (uT)                          mag.parquet
TYPE_ROTATION_VECTOR     x y z accuracy (unit quaternion, w implied)  rotvec.parquet
TYPE_WIFI                ssid bssid rssi_dbm freq_mhz last_seen_ms    wifi.parquet
TYPE_WAYPOINT            x_m y_m (floor frame)                        truth.parquet
======================== ============================================ ===============

Every other ``TYPE_`` token (game rotation vector, ``*_UNCALIBRATED``, BEACON, DIST1/2, BLUE,
BLU4, accuracy changes, and unknown types) is skipped and counted, not parsed.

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

Speed: a clean file is parsed by a vectorised pass over its bytes (`_records_fast`); at
the first sign of anything unusual that pass declines and the line-by-line parser
(`_records_slow`), which is exact for any input and numbers every bad line, decides.
"""

from __future__ import annotations

import hashlib
import logging
import multiprocessing
import os
import shutil
import threading
import time
import warnings as _warnings
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from itertools import chain
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
import pandas as pd
from shapely.geometry import Point

from pfsurvey.config import IngestConfig
from pfsurvey.errors import InputError, not_utf8
from pfsurvey.floorplan.geojson import read_floorplan, write_floorplan
from pfsurvey.io.building import (
    WIFI_COLUMNS,
    BuildingMeta,
    WalkMeta,
    floor_dir as building_floor_dir,
    read_building,
    validate_id,
    walk_dir,
    write_building_toml,
    write_sensor,
    write_truth,
    write_walk_toml,
    write_wifi,
)
from pfsurvey.io.ilc_floor import read_ilc_floor

__all__ = [
    "IlcTrace",
    "ImportReport",
    "KEPT_TYPES",
    "parse_trace",
    "import_ilc",
    "list_traces",
    "check_import_id",
]

log = logging.getLogger("pfsurvey")

#: record type -> number of tab-separated fields on its line (timestamp and type included)
KEPT_TYPES: dict[str, int] = {
    "TYPE_ACCELEROMETER": 6,
    "TYPE_GYROSCOPE": 6,
    "TYPE_MAGNETIC_FIELD": 6,
    "TYPE_ROTATION_VECTOR": 6,
    "TYPE_WIFI": 7,
    "TYPE_WAYPOINT": 4,
}
#: magnetic north in the ILC20 floor frame (x east, y north), deg counter-clockwise from +x
ILC_NORTH_DEG = 90.0

_IMU = {"accel": "TYPE_ACCELEROMETER", "gyro": "TYPE_GYROSCOPE", "mag": "TYPE_MAGNETIC_FIELD",
        "rotvec": "TYPE_ROTATION_VECTOR"}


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
        Columns `WIFI_COLUMNS`: t_ms (last-seen, int64 ms), scan_t_ms (scan completion,
        int64 ms), bssid (lower case), ssid, rssi_dbm, freq_mhz (float64); sorted by
        scan_t_ms (stable). Empty (with those columns) when there is no WiFi.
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


@dataclass(frozen=True)
class ImportReport:
    """Result of `import_ilc`.

    Attributes
    ----------
    building, floor : str
        Ids written to the building directory.
    imported : list of str
        Walk ids written (in file order).
    failed : list of (walk, error)
        Walks that could not be imported, with a one-line error naming the file (and line).
    warnings : list of str
        Per-walk warnings (bad lines, missing magnetometer/WiFi, start off the floor ...).
    n_bad_lines : int
        Malformed lines skipped over all imported walks.
    n_bytes : int
        Size of the trace files read, bytes.
    elapsed_s : float
        Wall-clock time of the import, s.
    """

    building: str
    floor: str
    imported: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    n_bad_lines: int = 0
    n_bytes: int = 0
    elapsed_s: float = 0.0


# --------------------------------------------------------------------------- ids


def check_import_id(value: str, what: str, path: str | Path) -> str:
    """`validate_id`, and also refuse any id containing ``..`` (issue 2)."""
    validate_id(value, what, path)
    if ".." in value:
        raise InputError(path, f"invalid {what} id {value!r}: ids may not contain '..'")
    return value


# --------------------------------------------------------------------------- parsing


def _header_line(line: str, header: dict[str, Any]) -> None:
    parts = [p for p in line[1:].strip().split("\t") if p]
    kv = {}
    for p in parts:
        k, sep, v = p.partition(":")
        if sep:
            kv[k.strip()] = v.strip()
    if "type" in kv and "name" in kv:
        header.setdefault("sensors", []).append(kv)
    else:
        header.update(kv)


#: record type -> (float field indices, int field indices other than the timestamp)
_SPEC = {
    "TYPE_ACCELEROMETER": ((2, 3, 4), ()),
    "TYPE_GYROSCOPE": ((2, 3, 4), ()),
    "TYPE_MAGNETIC_FIELD": ((2, 3, 4), ()),
    "TYPE_ROTATION_VECTOR": ((2, 3, 4), ()),
    "TYPE_WIFI": ((4, 5), (6,)),
    "TYPE_WAYPOINT": ((2, 3), ()),
}


def _row_ok(r: list[str], fcols: tuple[int, ...], icols: tuple[int, ...]) -> bool:
    try:
        int(r[0])
        for c in icols:
            int(r[c])
        return all(np.isfinite(float(r[c])) for c in fcols)
    except (ValueError, OverflowError):
        return False


def _convert(ty: str, rows: list[list[str]], lines: list[int]):
    """Convert one record type's rows to arrays: one numpy call per column group.

    Returns
    -------
    t : (n,) int64
    vals : (n, k) float64
    ints : (n, m) int64, the other integer fields
    lines : (n,) int64, 1-based line numbers
    rows : the rows kept
    bad : line numbers of rows that did not parse (unparsable or non-finite number)
    """
    fcols, icols = _SPEC[ty]

    lo, hi = fcols[0], fcols[-1] + 1
    n_f = hi - lo

    def arrays(rows):
        # map(float/int) over the strings is several times faster than numpy's str parsing
        try:
            t = np.fromiter(map(int, [r[0] for r in rows]), np.int64, len(rows))
            ints = [np.fromiter(map(int, [r[c] for r in rows]), np.int64, len(rows))
                    for c in icols]
            vals = np.fromiter(map(float, chain.from_iterable(r[lo:hi] for r in rows)),
                               np.float64, len(rows) * n_f).reshape(-1, n_f)
        except (ValueError, OverflowError):
            return None
        if not np.isfinite(vals).all():
            return None
        return t, vals, np.stack(ints, axis=1) if ints else np.zeros((len(rows), 0), np.int64)

    bad: list[int] = []
    if ty == "TYPE_WIFI" and not all(r[3].strip() for r in rows):  # a reading needs its BSSID
        ok = [bool(r[3].strip()) for r in rows]
        bad = [ln for ln, good in zip(lines, ok) if not good]
        rows = [r for r, good in zip(rows, ok) if good]
        lines = [ln for ln, good in zip(lines, ok) if good]
    res = arrays(rows)
    if res is None:  # slow path, only for a file with bad numbers: find the rows
        ok = [_row_ok(r, fcols, icols) for r in rows]
        bad += [ln for ln, good in zip(lines, ok) if not good]
        rows = [r for r, good in zip(rows, ok) if good]
        lines = [ln for ln, good in zip(lines, ok) if good]
        res = arrays(rows)
    t, vals, ints = res
    return t, vals, ints, np.asarray(lines, dtype=np.int64), rows, bad


def _check_order(path: Path, ty: str, t: np.ndarray, lines: np.ndarray, strict: bool):
    """Raise on time going backwards; return a mask dropping exact duplicates if strict."""
    d = np.diff(t)
    back = np.flatnonzero(d < 0)
    if back.size:
        i = int(back[0]) + 1
        raise InputError(path, f"{ty} timestamp goes backwards: {int(t[i - 1])} ms "
                               f"(line {int(lines[i - 1])}) then {int(t[i])} ms", line=int(lines[i]))
    keep = np.ones(t.size, dtype=bool)
    if strict:
        keep[1:] = d > 0
    return keep


#: byte -> may appear in a number field (digits . e E + -), or end one (tab, newline)
_NUMBER_BYTES = np.zeros(256, dtype=bool)
_NUMBER_BYTES[np.frombuffer(b"0123456789.eE+-\t\n", np.uint8)] = True
_DIGIT = np.zeros(256, dtype=bool)
_DIGIT[np.frombuffer(b"0123456789", np.uint8)] = True


def _ranges(start: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """Indices of the ranges [start, stop), concatenated."""
    lens = stop - start
    if lens.size == 0:
        return np.zeros(0, np.int64)
    base = np.repeat(start - (np.cumsum(lens) - lens), lens)
    return base + np.arange(int(lens.sum()))


def _gather(b: np.ndarray, start: np.ndarray, stop: np.ndarray) -> bytes:
    """The byte ranges [start, stop) of ``b``, concatenated."""
    return b[_ranges(start, stop)].tobytes()


def _numbers(blob: bytes, dtype, n: int) -> np.ndarray | None:
    """Parse ``n`` tab-terminated numbers; None unless exactly n parse."""
    if n == 0:
        return np.zeros(0, dtype)
    with _warnings.catch_warnings():
        _warnings.simplefilter("error")
        try:
            out = np.fromstring(blob, dtype=dtype, sep="\t")
        except (ValueError, DeprecationWarning):
            return None
    return out if out.size == n else None


def _records_fast(raw: bytes):
    """Vectorised parse of a clean file; None at the first sign of anything unusual.

    Splits lines and fields with numpy on the raw bytes and converts each record type's
    numbers in one call. It declines (returns None, and `_records_slow` decides with line
    numbers) for CR line ends, any line that is not empty, a ``#`` header or
    ``digits TAB TYPE_... TAB fields``, a kept record with the wrong field count, a line
    with two ``TAB TYPE_`` tokens, an empty number field or one holding other bytes than
    ``0-9 . e E + -``, a number that does not parse as exactly one number, an integer of
    more than 18 digits, or an empty BSSID. On files it accepts, the result equals
    `_records_slow`'s (tested on every sample file and on edited ones).
    """
    if b"\r" in raw:
        return None
    b = np.frombuffer(raw, np.uint8)
    bpad = np.frombuffer(raw + b"\n", np.uint8)
    n = b.size
    nl = np.flatnonzero(b == 10)
    starts = np.concatenate(([0], nl + 1))
    ends = np.concatenate((nl, [n]))
    if starts[-1] == n:  # the file ends with a newline
        starts, ends = starts[:-1], ends[:-1]
    n_lines = starts.size
    empty = ends == starts
    first = b[np.minimum(starts, n - 1)]
    is_header = ~empty & (first == ord("#"))
    data = ~(empty | is_header)
    header: dict[str, Any] = {}
    for i in np.flatnonzero(is_header):
        _header_line(raw[starts[i]:ends[i]].decode("utf-8", errors="replace"), header)
    line_no = np.flatnonzero(data) + 1
    ds, de = starts[data], ends[data]
    tabs = np.flatnonzero(b == 9)
    k0 = np.searchsorted(tabs, ds)
    ntab = np.searchsorted(tabs, de) - k0
    if np.any(ntab < 2):
        return None
    t1, t2 = tabs[k0], tabs[k0 + 1]
    if np.any(t1 == ds) or np.any(t1 - ds > 18) or not _DIGIT[bpad[_ranges(ds, t1)]].all():
        return None
    # exactly one "\tTYPE_" per record (two records run together carry two)
    cand = tabs[tabs + 5 < n]
    hit = cand[(b[cand + 1] == 84) & (b[cand + 2] == 89) & (b[cand + 3] == 80)
               & (b[cand + 4] == 69) & (b[cand + 5] == 95)]
    first_hit = np.searchsorted(hit, ds)
    if np.any(np.searchsorted(hit, de) - first_hit != 1) or np.any(hit[first_hit] != t1):
        return None
    # group the type tokens by length and a few bytes, then check every token byte by
    # byte against its group's first (a key shared by two types makes this decline)
    tok_len = t2 - t1 - 1
    key = tok_len.astype(np.uint64)
    for off in (6, 7, 8, 9):  # the bytes after "TYPE_"
        key = (key << np.uint64(8)) | bpad[np.minimum(t1 + off, t2)].astype(np.uint64)
    for back in (1, 2):  # and the last two
        key = (key << np.uint64(8)) | bpad[np.maximum(t2 - back, t1)].astype(np.uint64)
    _, first_of, code = np.unique(key, return_index=True, return_inverse=True)
    rep = first_of[code]
    if np.any(tok_len != tok_len[rep]) or np.any(
            bpad[_ranges(t1 + 1, t2)] != bpad[_ranges(t1[rep] + 1, t2[rep])]):
        return None
    try:
        names = [raw[t1[r] + 1:t2[r]].decode("ascii") for r in first_of]
    except UnicodeDecodeError:
        return None
    counts = np.bincount(code, minlength=len(names))
    skipped = {nm: int(c) for nm, c in zip(names, counts) if nm not in KEPT_TYPES}
    parsed = {}
    for ty, nf in KEPT_TYPES.items():
        sel = np.flatnonzero(code == names.index(ty)) if ty in names else np.zeros(0, np.int64)
        if np.any(ntab[sel] != nf - 1):
            return None
        k = k0[sel]
        m = sel.size
        # field j spans [fstart[j], fstop[j]); fstop is its tab or the line's newline, so
        # ranges [fstart, fstop + 1) of the padded buffer are tab/newline-terminated
        fstart = [ds[sel]] + [tabs[k + j - 1] + 1 for j in range(1, nf)]
        fstop = [tabs[k + j] for j in range(nf - 1)] + [de[sel]]
        fcols, icols = _SPEC[ty]
        if any(np.any(fstart[c] == fstop[c]) for c in fcols + icols):
            return None  # an empty number field
        t = _numbers(_gather(bpad, fstart[0], fstop[0] + 1), np.int64, m)
        blob = _gather(bpad, fstart[fcols[0]], fstop[fcols[-1]] + 1)
        if not _NUMBER_BYTES[np.frombuffer(blob, np.uint8)].all():
            return None
        vals = _numbers(blob, np.float64, m * len(fcols))
        if t is None or vals is None or not np.isfinite(vals).all():
            return None
        ints = []
        for c in icols:
            a, z = fstart[c], fstop[c]
            if np.any(z - a > 18) or not _DIGIT[bpad[_ranges(a, z)]].all():
                return None  # int64 holds any 18 digits
            iv = _numbers(_gather(bpad, a, z + 1), np.int64, m)
            if iv is None:
                return None
            ints.append(iv)
        strs = None
        if ty == "TYPE_WIFI":
            sb = _gather(bpad, fstart[2], fstop[3] + 1).decode("utf-8", errors="replace")
            parts = sb.split("\t")[:-1]
            ssids = parts[0::2]
            bssids = [x.strip().lower() for x in parts[1::2]]
            if len(bssids) != m or len(ssids) != m or not all(bssids):
                return None
            strs = (ssids, bssids)
        parsed[ty] = (t, vals.reshape(m, len(fcols)),
                      np.stack(ints, axis=1) if ints else np.zeros((m, 0), np.int64),
                      line_no[sel], strs)
    return header, parsed, skipped, n_lines, int(data.sum())


def _records_slow(raw: bytes):
    """Line-by-line parse: exact for any input, with line numbers for every bad line.

    Returns (header, parsed, skipped, bad, lines, n_data): ``parsed`` maps each kept type
    to (t_ms, values, other ints, line numbers, (ssids, bssids) or None).
    """
    text = raw.decode("utf-8", errors="replace")
    if "\r" in text:
        text = text.replace("\r\n", "\n")
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    header: dict[str, Any] = {}
    rows: dict[str, list[list[str]]] = {k: [] for k in KEPT_TYPES}
    row_lines: dict[str, list[int]] = {k: [] for k in KEPT_TYPES}
    skipped_types: list[str] = []
    bad: list[int] = []
    n_meta = 0  # header and blank lines
    kept_nf = KEPT_TYPES.get
    # The hot loop (most of the parse time): kept records first, the rare cases at the end.
    for ln, line in enumerate(lines, 1):
        head = line.split("\t", 2)  # the skipped majority is never split further
        if len(head) > 1:
            ty = head[1]
            nf = kept_nf(ty)
            if nf is not None:
                parts = line.split("\t")
                if nf == len(parts):
                    rows[ty].append(parts)
                    row_lines[ty].append(ln)
                else:
                    bad.append(ln)
                continue
            # a record has fields after its type: "t\tTYPE_ACCEL" is a truncated line
            if ty[:5] == "TYPE_" and len(head) == 3 and head[0].isdigit():
                skipped_types.append(ty)
                continue
        if not line or line.isspace():
            n_meta += 1
        elif line[0] == "#":
            n_meta += 1
            _header_line(line, header)
        else:
            bad.append(ln)
    n_data = len(lines) - n_meta
    skipped = dict(Counter(skipped_types))
    n_typed = len(skipped_types) + sum(len(r) for r in rows.values()) + len(bad)
    # Records run together ("...\t31574559495401\tTYPE_GYROSCOPE\t...") carry a second
    # "\tTYPE_" token. Cheap global test first; search line by line only when it fires.
    if text.count("\tTYPE_") > n_typed:
        runs = set()
        for ln, line in enumerate(lines, 1):
            if line and line[0] != "#" and line.count("\tTYPE_") > 1:
                parts = line.split("\t")
                # a WiFi SSID may itself start with "TYPE_"
                rest = parts[3:] if len(parts) > 1 and parts[1] == "TYPE_WIFI" else parts[2:]
                if any(p.startswith("TYPE_") for p in rest):
                    runs.add(ln)
        bad_set = set(bad)
        for ty in KEPT_TYPES:
            if runs.intersection(row_lines[ty]):
                keep = [i for i, ln in enumerate(row_lines[ty]) if ln not in runs]
                rows[ty] = [rows[ty][i] for i in keep]
                row_lines[ty] = [row_lines[ty][i] for i in keep]
        for ln in sorted(runs - bad_set):
            ty = lines[ln - 1].split("\t")[1]
            if ty not in KEPT_TYPES:  # it had been counted as a skipped record
                skipped[ty] -= 1
                if not skipped[ty]:
                    del skipped[ty]
            bad.append(ln)

    parsed = {}
    for ty in KEPT_TYPES:
        t, vals, ints, lno, kept, more_bad = _convert(ty, rows[ty], row_lines[ty])
        strs = ([r[2] for r in kept], [r[3].strip().lower() for r in kept]) \
            if ty == "TYPE_WIFI" else None
        parsed[ty] = (t, vals, ints, lno, strs)
        bad.extend(more_bad)
    return header, parsed, skipped, bad, lines, n_data


def _parse(path: Path, max_bad_line_share: float, warn_lines: int) -> IlcTrace:
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(path, f"cannot read trace file: {exc.strerror or exc}") from None
    if not raw.strip():
        raise InputError(path, "empty file")
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff") or b"\x00" in raw[:4096]:
        raise InputError(path, not_utf8(raw))
    fast = _records_fast(raw)
    if fast is not None:
        header, parsed, skipped, n_lines, n_data = fast
        bad, lines = [], []
    else:
        header, parsed, skipped, bad, lines, n_data = _records_slow(raw)
        n_lines = len(lines)
    if n_data == 0:
        raise InputError(path, "no records (header only)")

    bad.sort()
    n_bad = len(bad)
    examples = [(ln, lines[ln - 1][:200]) for ln in bad[:max(warn_lines, 0)]]
    warnings: list[str] = []
    if n_bad:
        share = n_bad / n_data
        shown = "; ".join(f"line {ln}: {txt!r}" for ln, txt in examples)
        if share > max_bad_line_share:
            raise InputError(path, f"{n_bad} of {n_data} data lines malformed ({share:.2%}, "
                                   f"more than the allowed {max_bad_line_share:.2%}); {shown}",
                             line=bad[0])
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
            raise InputError(path, f"no {_IMU[key]} records: an accelerometer and a gyroscope "
                                   "are required")
    if out["mag"] is None:
        warnings.append(f"{path}: no magnetometer records; stages needing it will skip this walk")

    t, v, ints, lno, (ssids, bssids) = parsed["TYPE_WIFI"]
    _check_order(path, "TYPE_WIFI", t, lno, strict=False)
    if t.size:
        wifi = pd.DataFrame({
            "t_ms": ints[:, 0],
            "scan_t_ms": t,
            "bssid": bssids,
            "ssid": ssids,
            "rssi_dbm": v[:, 0],
            "freq_mhz": v[:, 1],
        })
    else:
        wifi = pd.DataFrame({"t_ms": np.zeros(0, np.int64), "scan_t_ms": np.zeros(0, np.int64),
                             "bssid": pd.Series([], dtype=object), "ssid": pd.Series([], dtype=object),
                             "rssi_dbm": np.zeros(0), "freq_mhz": np.zeros(0)})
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
            raise InputError(path, "the first TYPE_WAYPOINT record (the start position) is "
                                   f"malformed: {lines[ln - 1][:200]!r}", line=ln)
    if dups:
        warnings.append(f"{path}: dropped records with a duplicate timestamp (first kept): "
                        + ", ".join(f"{k} {n}" for k, n in dups.items()))
    return IlcTrace(path=path, header=header, accel=out["accel"], gyro=out["gyro"], mag=out["mag"],
                    wifi=wifi, waypoints=waypoints, n_lines=n_lines, n_data=n_data, n_bad=n_bad,
                    bad_examples=examples, n_skipped=skipped, n_duplicates=dups,
                    warnings=tuple(warnings), rotvec=out["rotvec"])


def parse_trace(path: str | Path, max_bad_line_share: float = 0.01, warn_lines: int = 3) -> IlcTrace:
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
    tr = _parse(Path(path), max_bad_line_share, warn_lines)
    for w in tr.warnings:
        log.warning(w)
    return tr


# --------------------------------------------------------------------------- import


def list_traces(floor_dir: str | Path) -> list[Path]:
    """The trace files of an ILC20 floor directory, sorted by name."""
    d = Path(floor_dir) / "path_data_files"
    if not d.is_dir():
        raise InputError(d, "no path_data_files directory in the ILC20 floor directory")
    return sorted(p for p in d.iterdir() if p.suffix == ".txt" and p.is_file())


@dataclass(frozen=True)
class _WalkResult:
    walk: str
    error: str | None
    warnings: tuple[str, ...] = ()
    start: tuple[float, float] | None = None
    n_bad: int = 0
    n_bytes: int = 0


def _write_walk(tr: IlcTrace, wdir: Path, meta: WalkMeta) -> None:
    write_sensor(wdir / "accel.parquet", "accel", *tr.accel)
    write_sensor(wdir / "gyro.parquet", "gyro", *tr.gyro)
    if tr.mag is not None:
        write_sensor(wdir / "mag.parquet", "mag", *tr.mag)
    if tr.rotvec is not None:
        write_sensor(wdir / "rotvec.parquet", "rotvec", *tr.rotvec)
    if len(tr.wifi):
        write_wifi(wdir / "wifi.parquet", tr.wifi)
    write_truth(wdir / "truth.parquet", tr.waypoints)
    write_walk_toml(wdir / "walk.toml", meta)


def _replace_dir(staging: Path, target: Path) -> None:
    """Put ``staging`` at ``target``, so the walk directory is never a mix of two imports."""
    old = None
    if target.exists():
        old = target.with_name(f".{target.name}.old-{os.getpid()}")
        os.replace(target, old)
    os.replace(staging, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _import_one(path: Path, bdir: Path, floor: str, cfg: IngestConfig) -> _WalkResult:
    walk = path.stem
    staging = None
    try:
        n_bytes = path.stat().st_size
        check_import_id(walk, "walk", path)
        tr = _parse(path, cfg.max_bad_line_share, cfg.warn_lines)
        if len(tr.waypoints) == 0:
            raise InputError(path, "no TYPE_WAYPOINT record: the walk has no start position")
        wp = tr.waypoints
        h = tr.header
        extra = {"trace_file": path.name, "n_waypoints": len(wp), "n_bad_lines": tr.n_bad}
        for key, name in (("SiteID", "ilc_site_id"), ("FloorId", "ilc_floor_id"),
                          ("FloorName", "ilc_floor_name"), ("Model", "phone_model"),
                          ("startTime", "start_time_ms"), ("endTime", "end_time_ms")):
            if key in h:
                v = h[key]
                extra[name] = int(v) if name.endswith("_ms") and v.isdigit() else v
        meta = WalkMeta(id=walk, floor=floor, start_x_m=float(wp["x_m"].iloc[0]),
                        start_y_m=float(wp["y_m"].iloc[0]), truth_kind="waypoints",
                        source="ilc20", extra=extra)
        target = walk_dir(bdir, walk)
        staging = target.with_name(f".{walk}.staging-{os.getpid()}")
        if staging.exists():
            shutil.rmtree(staging)
        _write_walk(tr, staging, meta)
        _replace_dir(staging, target)
        staging = None
        return _WalkResult(walk, None, tr.warnings, (meta.start_x_m, meta.start_y_m),
                           tr.n_bad, n_bytes)
    except InputError as exc:
        return _WalkResult(walk, str(exc))
    except Exception as exc:  # one broken walk must never stop the others
        return _WalkResult(walk, f"{path}: {type(exc).__name__}: {exc}")
    finally:
        if staging is not None and staging.exists():
            shutil.rmtree(staging, ignore_errors=True)


def _run_job(job: tuple) -> _WalkResult:
    return _import_one(*job)  # looked up at call time, in the worker


def _file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def import_ilc(floor_dir: str | Path, bdir: str | Path, building_id: str | None = None,
               floor_id: str | None = None, cfg: IngestConfig | None = None,
               walks: Iterable[str] | None = None,
               progress: Callable[[int, int, str], None] | None = None,
               workers: int | None = None) -> ImportReport:
    """Import one ILC20 floor directory into the building directory ``bdir``.

    Writes ``floors/<floor>/floorplan.geojson`` (floor metres; walkable = outline minus
    shops), ``walks/<walk>/`` (accel, gyro, [mag], [wifi], truth Parquet and walk.toml)
    and ``building.toml``, merged with one already in ``bdir`` so that several floors
    (of one site or not) share a building directory. Re-importing a walk replaces its
    directory as a whole; a walk that fails keeps whatever an earlier import left.

    Parameters
    ----------
    floor_dir : path
        ``.../<site>/<floor>`` with ``geojson_map.json`` and ``path_data_files/``.
    bdir : path
        Building directory (created if missing).
    building_id : str, optional
        Default: the id in an existing ``bdir/building.toml``, else the site directory's
        name (``site1``).
    floor_id : str, optional
        Default: the floor directory's name (``F1``).
    cfg : IngestConfig, optional
        ``max_bad_line_share`` and ``warn_lines``.
    walks : iterable of str, optional
        Walk ids (trace file stems) to import; default all. An id with no trace file
        fails alone.
    progress : callable(done, total, walk), optional
        Called after each walk finishes.
    workers : int, optional
        Worker processes; default ``min(2, os.cpu_count())``. 1 runs in-process.

    Returns
    -------
    ImportReport

    Raises
    ------
    InputError
        For what stops the whole floor: bad building/floor id, missing or invalid floor
        GeoJSON, no ``path_data_files``, an unreadable ``building.toml`` in ``bdir``, a
        building id other than the one ``bdir`` holds, or a floor id that ``bdir``
        already uses for a different floorplan. Per-walk problems go to ``report.failed``.
    """
    t0 = time.perf_counter()
    cfg = cfg or IngestConfig()
    floor_dir = Path(floor_dir)
    bdir = Path(bdir)
    if not floor_dir.is_dir():
        raise InputError(floor_dir, "ILC20 floor directory not found")
    fid = check_import_id(floor_id if floor_id is not None else floor_dir.resolve().name,
                          "floor", floor_dir)
    existing: BuildingMeta | None = None
    btoml = bdir / "building.toml"
    if btoml.exists():
        existing = read_building(bdir)
    if building_id is None:
        building_id = existing.id if existing else floor_dir.resolve().parent.name
    bid = check_import_id(building_id, "building", floor_dir)
    if existing is not None and existing.id != bid:
        raise InputError(btoml, f"holds building {existing.id!r}; cannot import into it as "
                                f"building {bid!r} (use another directory or that id)")

    geom, info = read_ilc_floor(floor_dir)
    gj_hash = _file_sha256(floor_dir / "geojson_map.json")
    fp_path = building_floor_dir(bdir, fid) / "floorplan.geojson"
    if existing is not None and fid in existing.floors and fp_path.exists():
        old = read_floorplan(fp_path).properties.get("ilc_geojson_sha256")
        if old != gj_hash:
            raise InputError(fp_path, f"floor {fid!r} already holds a different floorplan; "
                                      "import this floor under another floor id")
    traces = list_traces(floor_dir)
    imported: list[str] = []
    failed: list[tuple[str, str]] = []
    warnings: list[str] = []
    if not traces:
        warnings.append(f"{floor_dir / 'path_data_files'}: no trace files (*.txt)")
        log.warning(warnings[-1])
    if walks is not None:
        wanted = list(dict.fromkeys(walks))
        by_stem = {p.stem: p for p in traces}
        for w in wanted:
            if w not in by_stem:
                failed.append((w, str(InputError(floor_dir / "path_data_files" / f"{w}.txt",
                                                 "no such trace file"))))
        traces = [by_stem[w] for w in wanted if w in by_stem]

    props = {"floor": fid, "width_m": info["width_m"], "height_m": info["height_m"],
             "source": "ilc20", "ilc_geojson_sha256": gj_hash,
             "ilc_floor_dir": f"{floor_dir.resolve().parent.name}/{floor_dir.resolve().name}"}
    for k in ("floor_info_width_m", "floor_info_height_m"):
        if k in info:
            props[k] = info[k]
    write_floorplan(fp_path, geom.walkable, geom.walls, rooms=geom.rooms, doors=geom.doors,
                    obstacles=geom.obstacles, properties=props)
    if (floor_dir / "floor_image.png").is_file():  # the floor's picture, for the report
        shutil.copyfile(floor_dir / "floor_image.png", fp_path.parent / "floor_image.png")
    (bdir / "walks").mkdir(parents=True, exist_ok=True)

    n_workers = workers if workers is not None else min(2, os.cpu_count() or 1)
    jobs = [(p, bdir, fid, cfg) for p in traces]
    done: dict[int, _WalkResult] = {}

    def _done(i: int, res: _WalkResult):
        done[i] = res
        if progress is not None:
            progress(len(done), len(jobs), res.walk)

    # Processes only by fork: spawning costs seconds of imports per worker, and fork is
    # unsafe once the caller runs threads (e.g. inside Dask), so then work in-process.
    if n_workers > 1 and len(jobs) > 1 and threading.active_count() == 1:
        # largest files first, so that no big walk is left running alone at the end
        order = sorted(range(len(jobs)), key=lambda i: -jobs[i][0].stat().st_size)
        try:
            ctx = multiprocessing.get_context("fork")
            with ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx) as ex:
                futs = {ex.submit(_run_job, jobs[i]): i for i in order}
                for fut in as_completed(futs):
                    _done(futs[fut], fut.result())
        except BrokenProcessPool as exc:  # a worker died (e.g. out of memory)
            warnings.append(f"worker process died ({exc}); importing the remaining "
                            f"{len(jobs) - len(done)} walks in-process")
            log.warning(warnings[-1])
    for i, job in enumerate(jobs):
        if i not in done:
            _done(i, _import_one(*job))
    results = [done[i] for i in range(len(jobs))]

    walkable = geom.walkable
    old_floor = dict(existing.walks) if existing else {}
    n_bad = n_bytes = 0

    def warn(msg: str) -> None:
        log.warning(msg)
        warnings.append(msg)

    for res in results:
        for w in res.warnings:
            warn(w)
        if res.error is not None:
            log.error("walk %s failed: %s", res.walk, res.error)
            failed.append((res.walk, res.error))
            if res.walk in old_floor:
                warn(f"walk {res.walk}: re-import failed; the earlier import is kept")
            continue
        imported.append(res.walk)
        n_bad += res.n_bad
        n_bytes += res.n_bytes
        if res.walk in old_floor and old_floor[res.walk] != fid:
            warn(f"walk {res.walk}: moved from floor {old_floor[res.walk]} to {fid}")
        d = walkable.distance(Point(res.start))
        if d > 1.0:
            warn(f"walk {res.walk}: first waypoint ({res.start[0]:.2f}, {res.start[1]:.2f}) m "
                 f"is {d:.1f} m outside the walkable area")

    floors = list(existing.floors) if existing else []
    if fid not in floors:
        floors.append(fid)
    done = set(imported)
    walk_list = [(w, f) for w, f in (existing.walks if existing else ()) if w not in done]
    walk_list += [(w, fid) for w in imported]
    # the ILC20 frame is x east, y north: magnetic north at 90 deg (the local declination,
    # a few degrees, is left to the heading estimate's uncertainty)
    north = dict(existing.north_deg) if existing else {}
    north[fid] = ILC_NORTH_DEG
    write_building_toml(bdir, BuildingMeta(id=bid, floors=tuple(floors), walks=tuple(walk_list),
                                           north_deg=tuple(north.items())))
    return ImportReport(building=bid, floor=fid, imported=imported, failed=failed,
                        warnings=warnings, n_bad_lines=n_bad, n_bytes=n_bytes,
                        elapsed_s=time.perf_counter() - t0)
