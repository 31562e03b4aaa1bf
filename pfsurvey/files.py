"""File plumbing on the ground floor: atomic writes, Parquet with units, documents, hashing.

Parquet with units and frame, TOML and JSON documents, the directory swap, content hashes.

Nothing here imports the rest of pfsurvey except `pfsurvey.errors`, so every floor above
(building format, floorplans, cache, publishing) may use it.

Every Parquet table written by `write_table` carries, in its schema metadata:

``pfsurvey_units``
    JSON ``{column: unit}``; also each field's own ``unit`` metadata. A column without an
    explicit unit gets one from its name's suffix (`SUFFIX_UNITS`: ``x_m`` -> ``m``,
    ``t_ms`` -> ``ms``, ``heading_rad`` -> ``rad``, ``rssi_dbm`` -> ``dBm`` ...).
``pfsurvey_frame``
    JSON `FRAME`: the floor frame the positions and headings are in (heading convention,
    origin, axes), plus ``grid_m`` for a gridded map (from ``df.attrs["grid_m"]``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import tempfile
import tomllib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pfsurvey.errors import InputError, not_utf8

__all__ = [
    "FRAME",
    "SUFFIX_UNITS",
    "atomic_write_bytes",
    "write_table",
    "dictionary_columns",
    "read_table",
    "field_units",
    "table_frame",
    "column_units",
    "read_document",
    "replace_dir",
    "hash_file",
    "finite",
    "json_text",
]

#: the floor frame every position and heading of every table is in
FRAME: dict[str, str] = {
    "heading": "0 = +x axis, counter-clockwise, radians",
    "origin": "the floorplan's local metres origin: (0, 0) of floors/<floor>/floorplan.geojson",
    "axes": "x_m, y_m in metres; x east, y north where the floor's source says so "
    "(ILC20: x east, y north, origin at the bottom-left of the outline's bounding box)",
}

#: column-name suffix -> unit, for columns written without an explicit unit (longest first)
SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_db2", "dB^2"),
    ("_dbm", "dBm"),
    ("_mhz", "MHz"),
    ("_rad", "rad"),
    ("_deg", "deg"),
    ("_ms2", "m/s^2"),
    ("_m2", "m^2"),
    ("_ms", "ms"),
    ("_db", "dB"),
    ("_hz", "Hz"),
    ("_ut", "uT"),
    ("_s", "s"),
    ("_m", "m"),
)


def column_units(columns: Iterable[str], units: dict[str, str] | None = None) -> dict[str, str]:
    """Column -> unit: ``units`` where given, else from the column name's suffix.

    Parameters
    ----------
    columns : iterable of str
        Column names.
    units : dict, optional
        Explicit units; they win over the suffix rule.

    Returns
    -------
    dict
        Only the columns that have a unit (``walk``, ``bssid`` ... have none).
    """
    units = units or {}
    out = {}
    for c in columns:
        if c in units:
            out[c] = units[c]
            continue
        for suffix, unit in SUFFIX_UNITS:
            if c.endswith(suffix) and len(c) > len(suffix):
                out[c] = unit
                break
    return out


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temp file in the same directory and ``os.replace``.

    A reader sees the old file or the new one, never a partial one.

    Raises
    ------
    OSError
        Naming ``path`` (e.g. no space left on device).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)  # mkstemp creates 0600; artefacts are for other readers too
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError) and exc.errno is not None and not exc.filename:
            # "No space left on device" says which file (issue 13)
            raise OSError(exc.errno, exc.strerror, str(path)) from None
        raise


def dictionary_columns(schema: pa.Schema) -> list[str]:
    """The columns worth Parquet's dictionary encoding: all but the numeric ones.

    Timestamps, sensor readings and coordinates hardly repeat, so a dictionary page only
    costs: on a 60,000-row accelerometer table (t_ms, x, y, z) pyarrow's default (every
    column) writes 1.88 MB in 12.7 ms and reads it in 2.9 ms; without dictionaries on the
    numeric columns 1.43 MB in 2.8 ms, read in 2.2 ms. Strings and categoricals (BSSIDs,
    method names) keep it. The values read back are the same either way.
    """
    return [
        f.name for f in schema if not (pa.types.is_floating(f.type) or pa.types.is_integer(f.type))
    ]


def write_table(
    path: str | Path,
    df: pd.DataFrame,
    units: dict[str, str] | None = None,
    metadata: dict[str, str] | None = None,
) -> None:
    """Write a DataFrame as Parquet atomically, with units and frame metadata.

    Parameters
    ----------
    path : path
        Destination file; written through a temp file and ``os.replace``.
    df : DataFrame
        The table; its index is dropped. ``df.attrs["grid_m"]`` (a gridded map's lattice
        spacing, m) goes into the frame metadata.
    units : dict, optional
        Column name -> unit string, stored as Parquet field metadata ``unit`` and in the
        schema's ``pfsurvey_units``; other columns get their unit from `SUFFIX_UNITS`.
    metadata : dict, optional
        Extra schema-level metadata (strings).
    """
    table = pa.Table.from_pandas(df.reset_index(drop=True), preserve_index=False, nthreads=1)
    col_units = column_units(table.schema.names, units)
    fields = []
    for f in table.schema:
        md = dict(f.metadata or {})
        if f.name in col_units:
            md[b"unit"] = col_units[f.name].encode()
        fields.append(f.with_metadata(md) if md else f)
    frame: dict[str, object] = dict(FRAME)
    if df.attrs.get("grid_m") is not None:
        frame["grid_m"] = float(df.attrs["grid_m"])
    extra = {
        "pfsurvey_units": json.dumps(col_units),
        "pfsurvey_frame": json.dumps(frame),
        **(metadata or {}),
    }
    schema = pa.schema(
        fields,
        metadata={
            **(table.schema.metadata or {}),
            **{k.encode(): v.encode() for k, v in extra.items()},
        },
    )
    table = table.cast(schema)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd", use_dictionary=dictionary_columns(schema))
    atomic_write_bytes(path, sink.getvalue().to_pybytes())


def read_table(path: str | Path, columns: Iterable[str] | None = None) -> pd.DataFrame:
    """Read a Parquet table; a missing or unreadable file is an `InputError` naming it."""
    path = Path(path)
    if not path.exists():
        raise InputError(path, "file not found")
    try:
        return pq.read_table(path, columns=list(columns) if columns else None).to_pandas()
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(path, f"not a readable Parquet file: {exc}") from None


def field_units(path: str | Path) -> dict[str, str]:
    """Column -> unit from a Parquet file's field metadata."""
    schema = pq.read_schema(path)
    return {
        f.name: f.metadata[b"unit"].decode() for f in schema if f.metadata and b"unit" in f.metadata
    }


def table_frame(path: str | Path) -> dict[str, object] | None:
    """The frame metadata (`FRAME`, and ``grid_m`` for maps) of a Parquet file, if any."""
    md = pq.read_schema(path).metadata or {}
    raw = md.get(b"pfsurvey_frame")
    return json.loads(raw) if raw else None


def read_document(path: str | Path, kind: str, missing: str = "file not found") -> Any:
    """Parse a UTF-8 TOML or JSON file.

    Parameters
    ----------
    path : path
    kind : {"toml", "json"}
    missing : str
        The problem reported when the file does not exist (e.g. "manifest not found").

    Raises
    ------
    InputError
        Naming the file: missing, not UTF-8 (saying so, e.g. "UTF-16?"), or invalid.
    """
    path = Path(path)
    parsers: dict[str, tuple[Callable[[str], Any], type[ValueError]]] = {
        "toml": (tomllib.loads, tomllib.TOMLDecodeError),
        "json": (json.loads, json.JSONDecodeError),
    }
    loads, error = parsers[kind]
    try:
        return loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(path, missing) from None
    except UnicodeDecodeError as exc:
        raise InputError(path, not_utf8(path.read_bytes(), exc)) from None
    except error as exc:
        raise InputError(path, f"invalid {kind.upper()}: {exc}") from None


def replace_dir(staging: str | Path, target: str | Path, old: str | Path | None = None) -> bool:
    """Put the finished directory ``staging`` at ``target`` as a whole.

    An existing ``target`` is first renamed aside (to ``old``, default
    ``.<name>.old-<pid>`` beside it) and removed after the swap, so ``target`` is never a
    mix of two versions. Both paths must be on one filesystem.

    Returns
    -------
    bool
        True when ``target`` existed before (it was replaced).
    """
    staging, target = Path(staging), Path(target)
    replaced = target.exists()
    if replaced:
        aside = (
            Path(old) if old is not None else target.with_name(f".{target.name}.old-{os.getpid()}")
        )
        os.replace(target, aside)
    else:
        target.parent.mkdir(parents=True, exist_ok=True)
    os.replace(staging, target)
    if replaced:
        shutil.rmtree(aside, ignore_errors=True)
    return replaced


def hash_file(path: str | Path) -> str:
    """BLAKE2b-128 of a file's bytes, hex."""
    h = hashlib.blake2b(digest_size=16)
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def finite(obj: Any) -> Any:
    """``obj`` with every non-finite number (NaN, inf) as ``None``, numpy scalars as Python's.

    Dicts, lists and tuples are walked (tuples become lists, as JSON has them); anything
    else is returned as it is.
    """
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def json_text(obj: Any, **kwargs: Any) -> str:
    """Strict JSON of ``obj``: NaN and inf written as ``null`` (`finite`), never ``NaN``.

    ``kwargs`` go to `json.dumps` (``indent``, ``default``, ...); ``allow_nan`` is always
    False, so a non-finite number that `finite` cannot reach (one ``default`` returns) is
    an error instead of invalid JSON.
    """
    return json.dumps(finite(obj), allow_nan=False, **kwargs)
