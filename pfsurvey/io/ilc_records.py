"""The ILC20 trace format, record by record: tokenising a trace file's bytes.

A trace file is tab-separated: ``#`` header lines, then one record per line,
``t_ms TYPE_X fields...``. Kept record types (`KEPT_TYPES`):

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

Speed: a clean file is parsed by a vectorised pass over its bytes (`records_fast`); at
the first sign of anything unusual that pass declines and the line-by-line parser
(`records_slow`), which is exact for any input and numbers every bad line, decides.
The validation of what they return (time order, required sensors, the bad-line budget)
is `pfsurvey.io.ilc_trace`.
"""

from __future__ import annotations

import warnings as _warnings
from collections import Counter
from itertools import chain
from typing import Any

import numpy as np

__all__ = ["KEPT_TYPES", "records_fast", "records_slow"]

#: record type -> number of tab-separated fields on its line (timestamp and type included)
KEPT_TYPES: dict[str, int] = {
    "TYPE_ACCELEROMETER": 6,
    "TYPE_GYROSCOPE": 6,
    "TYPE_MAGNETIC_FIELD": 6,
    "TYPE_ROTATION_VECTOR": 6,
    "TYPE_WIFI": 7,
    "TYPE_WAYPOINT": 4,
}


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
            ints = [np.fromiter(map(int, [r[c] for r in rows]), np.int64, len(rows)) for c in icols]
            vals = np.fromiter(
                map(float, chain.from_iterable(r[lo:hi] for r in rows)), np.float64, len(rows) * n_f
            ).reshape(-1, n_f)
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


def records_fast(raw: bytes):
    """Vectorised parse of a clean file; None at the first sign of anything unusual.

    Splits lines and fields with numpy on the raw bytes and converts each record type's
    numbers in one call. It declines (returns None, and `records_slow` decides with line
    numbers) for CR line ends, a ``#`` header line holding a ``TAB TYPE_`` token (a header
    run into a record), any line that is not empty, a ``#`` header or
    ``digits TAB TYPE_... TAB fields``, a kept record with the wrong field count, a line
    with two ``TAB TYPE_`` tokens, an empty number field or one holding other bytes than
    ``0-9 . e E + -``, a number that does not parse as exactly one number, an integer of
    more than 18 digits, or an empty BSSID. On files it accepts, the result equals
    `records_slow`'s (tested on every sample file and on edited ones).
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
        line = raw[starts[i] : ends[i]]
        if b"\tTYPE_" in line:  # "#" run into a record: the exact parser calls it malformed
            return None
        _header_line(line.decode("utf-8", errors="replace"), header)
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
    hit = cand[
        (b[cand + 1] == 84)
        & (b[cand + 2] == 89)
        & (b[cand + 3] == 80)
        & (b[cand + 4] == 69)
        & (b[cand + 5] == 95)
    ]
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
        bpad[_ranges(t1 + 1, t2)] != bpad[_ranges(t1[rep] + 1, t2[rep])]
    ):
        return None
    try:
        names = [raw[t1[r] + 1 : t2[r]].decode("ascii") for r in first_of]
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
        parsed[ty] = (
            t,
            vals.reshape(m, len(fcols)),
            np.stack(ints, axis=1) if ints else np.zeros((m, 0), np.int64),
            line_no[sel],
            strs,
        )
    return header, parsed, skipped, n_lines, int(data.sum())


def records_slow(raw: bytes):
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
        strs = (
            ([r[2] for r in kept], [r[3].strip().lower() for r in kept])
            if ty == "TYPE_WIFI"
            else None
        )
        parsed[ty] = (t, vals, ints, lno, strs)
        bad.extend(more_bad)
    return header, parsed, skipped, bad, lines, n_data
