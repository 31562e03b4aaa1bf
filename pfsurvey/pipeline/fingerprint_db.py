"""The building-wide fingerprint database: hive-partitioned Parquet, readable with pandas.

Layout under ``<art>/fingerprints/`` (one dataset per table)::

    maps/building=<b>/floor=<f>/part-0.parquet           x_m, y_m, bssid, mean_dbm, var_db2
    survey_points/building=<b>/floor=<f>/part-0.parquet  walk, t_ms, scan_t_ms, bssid, rssi_dbm, x_m, y_m
    provenance/building=<b>/floor=<f>/part-0.parquet     walks, n_walks, config_hash, code_version,
                                                         created_utc, schema_version, n_points, n_aps
    .versions/<b>/<version>/<table>/floor=<f>/...        the files; building=<b> is a symlink here
    .versions/<b>/<version>/KEY, FILES.json              producing cache key; each file's size,
                                                         content hash and stat signature
    LAYOUT.json                                          this layout: each table's folder,
                                                         columns, units, the frame

Each table is its own dataset: ``pandas.read_parquet("<art>/fingerprints/maps")`` gives
every building and floor, with ``building`` and ``floor`` columns from the partition names
(pyarrow skips the hidden ``.versions``). The root itself is not one dataset: reading it
would mix three tables, so ``LAYOUT.json`` stands there in plain view, and
``pandas.read_parquet("<art>/fingerprints")`` fails naming it instead of returning rows
of NaN. A building is published by writing a new version directory completely and
then atomically replacing each table's ``building=<b>`` symlink (``os.replace``); a reader
sees either the old or the new version of a table, never a partial one. A version whose
files or links do not match its ``FILES.json`` (a damaged or deleted file) is not current:
the building is published again as a new version.

Examples
--------
>>> import tempfile, pandas as pd
>>> t = {"maps": pd.DataFrame({"floor": ["F1"], "x_m": [0.0], "y_m": [0.0], "bssid": ["a"],
...                            "mean_dbm": [-50.0], "var_db2": [4.0]})}
>>> with tempfile.TemporaryDirectory() as d:
...     _ = publish_fingerprints(d, "B", t)
...     read_database(d)["maps"][["building", "floor", "bssid"]].values.tolist()
[['B', 'F1', 'a']]
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import time
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from pfsurvey.files import FRAME, atomic_write_bytes, column_units, write_table
from pfsurvey.io.building import validate_id
from pfsurvey.pipeline.store import check_file, file_record

log = logging.getLogger("pfsurvey")

__all__ = [
    "TABLES",
    "LAYOUT",
    "write_partitions",
    "publish_fingerprints",
    "published_key",
    "read_database",
    "layout_doc",
]

#: the file at the root of ``<art>/fingerprints/`` that documents (and guards) the layout
LAYOUT = "LAYOUT.json"

#: the database's table of floor maps
MAPS_TABLE = "maps"
#: database tables (each a hive-partitioned dataset) and their unit metadata
TABLES = {
    "maps": {"x_m": "m", "y_m": "m", "mean_dbm": "dBm", "var_db2": "dB^2"},
    "survey_points": {"t_ms": "ms", "scan_t_ms": "ms", "rssi_dbm": "dBm", "x_m": "m", "y_m": "m"},
    "provenance": {},
}


def write_partitions(
    root: str | Path, table: str, df: pd.DataFrame, metadata: dict[str, str] | None = None
) -> list[Path]:
    """Write ``df`` (with a ``floor`` column) as ``root/floor=<f>/part-0.parquet`` files."""
    root = Path(root)
    written = []
    for floor, part in df.groupby("floor", sort=True):
        validate_id(str(floor), "floor", root)
        path = root / f"floor={floor}" / "part-0.parquet"
        write_table(
            path, part.drop(columns=["floor"]), units=TABLES.get(table, {}), metadata=metadata
        )
        written.append(path)
    return written


def published_key(art_root: str | Path, building: str) -> str | None:
    """The ``key`` the building's current database version was published with, if any."""
    link = Path(art_root) / "fingerprints" / "provenance" / f"building={building}"
    if not link.is_symlink():
        return None
    kf = Path(os.path.realpath(link)).parent / "KEY"
    return kf.read_text().strip() if kf.exists() else None


def publish_fingerprints(
    art_root: str | Path,
    building: str,
    tables: Mapping[str, pd.DataFrame],
    keep_versions: int = 2,
    key: str | None = None,
    force: bool = False,
) -> Path:
    """Publish one building's database tables under ``<art_root>/fingerprints/``.

    Parameters
    ----------
    art_root : path
        The artefact root (``pfsurvey run --out``).
    building : str
        Building id.
    tables : mapping table name -> DataFrame
        Any of `TABLES`, each with a ``floor`` column (the ``fingerprints`` stage's
        output; its ``building`` column, if any, is dropped: the partition carries it).
        Only the names are used when the current version has the same ``key``.
    keep_versions : int
        Version directories kept per building (the newest; older ones are removed).
    key : str, optional
        The producing task's cache key, stored with the version; when the current version
        has the same key nothing is written.
    force : bool
        Write a new version even when the current one has the same ``key`` (``run
        --force`` found the producing task's output changed under that key).

    Returns
    -------
    Path of the new (or, with an unchanged ``key``, the current) version directory.
    """
    validate_id(building, "building", art_root)
    base = Path(art_root) / "fingerprints"
    if key is not None and not force and published_key(art_root, building) == key:
        current = Path(os.path.realpath(base / "provenance" / f"building={building}")).parent
        problem = version_problem(base, building, current, tables)
        if problem is None:
            # a current version needs only the tables' names (a no-op rerun reads none);
            # LAYOUT.json is made here for a root published before it existed
            if not (base / LAYOUT).is_file():
                atomic_write_bytes(base / LAYOUT, layout_doc(tables))
            return current
        log.warning(
            "published fingerprint database %s is damaged (%s): publishing it again",
            current,
            problem,
        )
    layout = layout_doc(tables)
    if not (base / LAYOUT).is_file() or (base / LAYOUT).read_bytes() != layout:
        atomic_write_bytes(base / LAYOUT, layout)
    vroot = base / ".versions" / building
    ns = time.time_ns()
    version = (
        time.strftime("%Y%m%dT%H%M%S", time.gmtime(ns // 10**9))
        + f".{ns % 10**9:09d}-{uuid.uuid4().hex[:8]}"
    )  # sorts by time
    tmp = vroot / f".tmp-{version}"
    final = vroot / version
    prov = tables.get("provenance")
    meta = None
    if prov is not None and len(prov):
        meta = {
            "pfsurvey_provenance": json.dumps(
                prov.drop(columns=["building"], errors="ignore").to_dict("records"), default=str
            )
        }
    try:
        for name, df in tables.items():
            if name not in TABLES:
                raise ValueError(f"unknown fingerprint table {name!r} (known: {', '.join(TABLES)})")
            df = df.drop(columns=["building"], errors="ignore")
            (tmp / name).mkdir(parents=True, exist_ok=True)
            write_partitions(tmp / name, name, df, meta)
        if key is not None:
            (tmp / "KEY").write_text(key + "\n")
        files = {str(p.relative_to(tmp)): file_record(p) for p in sorted(tmp.rglob("*.parquet"))}
        (tmp / "FILES.json").write_text(json.dumps(files))
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    for name in tables:
        link = base / name / f"building={building}"
        link.parent.mkdir(parents=True, exist_ok=True)
        if link.exists() and not link.is_symlink():
            shutil.rmtree(link)  # an older non-versioned layout
        tmp_link = link.parent / f".building={building}.{uuid.uuid4().hex[:8]}"
        os.symlink(os.path.relpath(final / name, link.parent), tmp_link)
        os.replace(tmp_link, link)
    old = sorted(p for p in vroot.iterdir() if p.is_dir() and not p.name.startswith("."))
    for p in old[: -max(1, keep_versions)]:
        if p != final:
            shutil.rmtree(p, ignore_errors=True)
    return final


def layout_doc(tables: Mapping[str, pd.DataFrame]) -> bytes:
    """The ``LAYOUT.json`` text for the tables published: folder, columns, units, frame.

    Its name has no leading dot or underscore on purpose: pyarrow's dataset discovery
    then meets it when asked to read the root as one dataset, and fails naming it.
    """
    doc: dict[str, Any] = {
        "layout": "one dataset folder per table, hive-partitioned by building and floor; "
        "read each with pandas.read_parquet('<art>/fingerprints/<table>'). "
        "This folder itself is not one dataset.",
        "tables": {},
        "frame": FRAME,
    }
    for name in TABLES:
        if name not in tables:
            continue
        cols = [c for c in tables[name].columns if c not in ("building", "floor")]
        doc["tables"][name] = {
            "path": name,
            "partitioning": ["building", "floor"],
            "columns": cols + ["building", "floor"],
            "units": column_units(cols, TABLES[name]),
        }
    return (json.dumps(doc, indent=1) + "\n").encode()


def version_problem(base: Path, building: str, version: Path, tables) -> str | None:
    """None when a published version's links and files match its ``FILES.json``."""
    try:
        files = json.loads((version / "FILES.json").read_text())
        if not isinstance(files, dict):
            raise ValueError("not a table")
    except (OSError, ValueError) as exc:
        return f"FILES.json: {exc}"
    for name in tables:
        link = base / name / f"building={building}"
        if os.path.realpath(link) != os.path.realpath(version / name):
            return f"{link} does not point at {version / name}"
    for rel, rec in files.items():
        problem = check_file(version / rel, rec if isinstance(rec, dict) else {})
        if problem is not None:
            return f"{version / rel}: {problem}"
    return None


def read_database(
    art_root: str | Path, tables: tuple[str, ...] = tuple(TABLES)
) -> dict[str, pd.DataFrame]:
    """Read the database with plain ``pandas.read_parquet``; building/floor come back as str."""
    base = Path(art_root) / "fingerprints"
    out = {}
    for name in tables:
        path = base / name
        if not path.exists():
            continue
        df = pd.read_parquet(path)
        for c in ("building", "floor"):
            if c in df:
                df[c] = df[c].astype(str)
        out[name] = df
    return out
