"""Before/after check of every published output (issue 14: outputs stay table-identical).

    python benchmarks/diagnostics/compare_outputs.py --record DIR     # run, then save the outputs in DIR
    python benchmarks/diagnostics/compare_outputs.py --against DIR    # run, then compare with DIR
    python benchmarks/diagnostics/compare_outputs.py --against DIR --art ART   # compare an existing ART

The run: ``pfsurvey demo`` (seed 7: a small 2-floor building, one 180 s walk per floor),
then ``pfsurvey simulate`` of a 2-floor office (seed 11, 2 walks of 300 s per floor), and
``pfsurvey run`` of both buildings into the demo's artefact root, all through the command
line in child processes (so the check does not depend on library signatures), run in the
work folder so that ``PYTHONPATH`` (or the installed package) decides which pfsurvey runs,
never a checkout in the current directory. Published
outputs then depend on the seed only, not on the scheduler or the worker count, once BLAS
runs one thread per process: the children get ``OMP_NUM_THREADS=1`` (and the OpenBLAS/MKL
equivalents). Without it the GP maps of the office floors differ in their last bits
between ``--scheduler processes`` (BLAS threads unpinned) and ``distributed`` (whose nanny
pins one thread per worker): a multi-threaded BLAS sums in another order.

What is compared, table by table (pyarrow): the column names, their Arrow types and every
value, exactly (floats bit for bit, NaN equal to NaN). Parquet key-value and field metadata
(units, cache keys) are ignored, and so is the provenance table's ``created_utc``
(the wall-clock time of publication; more columns with ``--ignore table.column``).

- ``trajectories/``, ``survey_points/``, ``maps/``: each file, by its path below the root.
- ``fingerprints/``: by table name, whatever the layout. Every ``*.parquet`` below
  ``fingerprints/`` (following links, skipping hidden folders such as ``.versions``)
  belongs to the table named by the first path component that is a known table name
  (``maps``, ``survey_points``, ``provenance``; else the file's stem). Path components (and
  a file stem) of the form ``key=value`` (hive partitions, e.g. ``building=B``) become string
  columns, unless the file holds that column itself (then it is cast to string). A table
  is its files' rows, files in the order of their partition values, and its columns in
  sorted order, so that a move to another folder layout compares equal.

Prints PASS or FAIL with the first differences; exit code 0 on PASS, 1 on FAIL.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from benchmarks.common.artefacts import database, published_products

#: products published one file per walk or floor, compared by path
FILE_PRODUCTS = published_products()
#: the fingerprint database's folder and tables
DATABASE, FINGERPRINT_TABLES = database()
DEFAULT_IGNORE = ("provenance.created_utc",)
#: BLAS thread pins for the child processes (see the module docstring)
ONE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
SIM_BUILDING = ["--seed", "11", "--floors", "2", "--walks-per-floor", "2", "--duration-s", "300"]


def _pfsurvey(*args: str, cwd: Path) -> None:
    """Run the command in ``cwd`` (the work folder): ``python -m`` puts the current
    directory first on the path, so a checkout there would win over ``PYTHONPATH``."""
    cmd = [sys.executable, "-m", "pfsurvey", *args]
    done = subprocess.run(
        cmd, capture_output=True, text=True, cwd=cwd, env={**os.environ, **ONE_THREAD}
    )
    if done.returncode != 0:
        sys.exit(f"error: {' '.join(cmd)} exited {done.returncode}:\n{done.stderr[-3000:]}")


def build(work: Path, scheduler: str, workers: int) -> Path:
    """Simulate the demo and the 2-floor building and run both into one ART; returns it."""
    sched = ["--scheduler", scheduler, "--workers", str(workers)]
    work = work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    _pfsurvey("demo", "--dir", str(work / "demo"), *sched, cwd=work)
    _pfsurvey("simulate", str(work / "sim2"), *SIM_BUILDING, cwd=work)
    art = work / "demo" / "art"
    _pfsurvey(
        "run",
        str(work / "demo" / "building"),
        str(work / "sim2"),
        "--out",
        str(art),
        *sched,
        "-q",
        cwd=work,
    )
    return art


def _visible_parquet(root: Path) -> list[Path]:
    """``*.parquet`` files below ``root``, following links, skipping hidden folders."""
    out = []
    for d, dirs, files in os.walk(root, followlinks=True):
        dirs[:] = sorted(x for x in dirs if not x.startswith("."))
        out += [Path(d) / f for f in files if f.endswith(".parquet") and not f.startswith(".")]
    return sorted(out)


def _strip(table: pa.Table) -> pa.Table:
    """The table without schema or field metadata."""
    fields = [pa.field(f.name, f.type, f.nullable) for f in table.schema]
    return pa.Table.from_arrays(table.columns, schema=pa.schema(fields))


def file_tables(art: Path) -> dict[str, pa.Table]:
    """``product/relative/path.parquet`` -> table, for the per-file products."""
    out = {}
    for product in FILE_PRODUCTS:
        for p in _visible_parquet(art / product):
            out[str(p.relative_to(art))] = _strip(pq.read_table(p))
    return out


def fingerprint_tables(art: Path) -> dict[str, pa.Table]:
    """``fingerprints/<table>`` -> the table's rows over all its files (see the module doc)."""
    base = art / DATABASE
    parts: dict[str, list[tuple[tuple, pa.Table]]] = {}
    for p in _visible_parquet(base):
        comps = p.relative_to(base).parts[:-1] + (p.stem,)
        name = next((c for c in comps[:-1] if c in FINGERPRINT_TABLES), p.stem)
        hive = dict(c.split("=", 1) for c in comps if "=" in c)
        t = _strip(pq.read_table(p, partitioning=None))
        for k, v in sorted(hive.items()):
            if k in t.column_names:
                i = t.column_names.index(k)
                t = t.set_column(i, k, t.column(k).cast(pa.string()))
            else:
                t = t.append_column(k, pa.array([v] * t.num_rows, pa.string()))
        t = t.select(sorted(t.column_names))
        parts.setdefault(name, []).append((tuple(sorted(hive.items())), t))
    out = {}
    for name, items in parts.items():
        items.sort(key=lambda x: x[0])
        try:
            out[f"fingerprints/{name}"] = pa.concat_tables([t for _, t in items])
        except pa.ArrowInvalid as exc:
            raise SystemExit(
                f"error: {base}: the files of table {name!r} disagree on their schema ({exc})"
            ) from None
    return out


def published(art: Path) -> dict[str, pa.Table]:
    """Every published table of an artefact root, by its comparison name."""
    if not (art / "trajectories").is_dir():
        raise SystemExit(f"error: {art}: no trajectories/ (not an artefact root of a full run?)")
    return {**file_tables(art), **fingerprint_tables(art)}


def _column_diff(name: str, col: str, a: pa.ChunkedArray, b: pa.ChunkedArray) -> str | None:
    """None when the columns hold identical values, else where they first differ."""
    if a.equals(b):
        return None
    x, y = a.to_numpy(zero_copy_only=False), b.to_numpy(zero_copy_only=False)
    if x.dtype.kind == "f" and y.dtype.kind == "f" and x.dtype == y.dtype:
        both_nan = np.isnan(x) & np.isnan(y)
        bits = x.view(f"u{x.itemsize}") == y.view(f"u{y.itemsize}")
        bad = ~(bits | both_nan)
    else:
        bad = np.array([not (u == v or (u != u and v != v)) for u, v in zip(x, y)], dtype=bool)
    if not bad.any():
        return None
    i = int(np.flatnonzero(bad)[0])
    return (
        f"{name}: column {col!r}: {int(bad.sum())} of {len(x)} rows differ, first row {i}: "
        f"{x[i]!r} (baseline) != {y[i]!r} (now)"
    )


def compare(
    base: dict[str, pa.Table], now: dict[str, pa.Table], ignore: tuple[str, ...] = DEFAULT_IGNORE
) -> list[str]:
    """Differences between two sets of published tables (empty: identical).

    Parameters
    ----------
    base, now : dict name -> pyarrow.Table
        As returned by `published` (or read back from a recorded baseline).
    ignore : ``table.column`` names left out, ``table`` being the name's last component
        without ``.parquet`` (e.g. ``provenance.created_utc``).
    """
    diffs = [f"{n}: missing now" for n in sorted(set(base) - set(now))]
    diffs += [f"{n}: new (not in the baseline)" for n in sorted(set(now) - set(base))]
    for name in sorted(set(base) & set(now)):
        short = Path(name).name.removesuffix(".parquet")
        drop = {c.split(".", 1)[1] for c in ignore if c.split(".", 1)[0] == short}
        a, b = base[name], now[name]
        a = a.drop_columns([c for c in a.column_names if c in drop])
        b = b.drop_columns([c for c in b.column_names if c in drop])
        sa = [(f.name, str(f.type)) for f in a.schema]
        sb = [(f.name, str(f.type)) for f in b.schema]
        if sa != sb:
            diffs.append(f"{name}: columns differ: {sa} (baseline) != {sb} (now)")
            continue
        if a.num_rows != b.num_rows:
            diffs.append(f"{name}: {a.num_rows} rows (baseline) != {b.num_rows} rows (now)")
            continue
        for col in a.column_names:
            d = _column_diff(name, col, a.column(col), b.column(col))
            if d is not None:
                diffs.append(d)
    return diffs


def record(tables: dict[str, pa.Table], out: Path, info: dict) -> None:
    """Write the tables under ``out`` (names as paths; fingerprints/<table>.parquet)."""
    if out.exists():
        shutil.rmtree(out)
    for name, t in tables.items():
        dest = out / (name if name.endswith(".parquet") else f"{name}.parquet")
        dest.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(t, dest)
    (out / "baseline.json").write_text(json.dumps(info, indent=1) + "\n")


def load_record(d: Path) -> dict[str, pa.Table]:
    if not (d / "baseline.json").exists():
        raise SystemExit(f"error: {d}: no baseline.json (record one with --record {d})")
    out = {}
    for p in sorted(d.rglob("*.parquet")):
        rel = str(p.relative_to(d))
        out[rel.removesuffix(".parquet") if rel.startswith("fingerprints/") else rel] = (
            pq.read_table(p)
        )
    return out


def _git_head() -> str | None:
    try:
        return subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parent,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--record", type=Path, metavar="DIR", help="save the outputs here")
    mode.add_argument("--against", type=Path, metavar="DIR", help="compare with this record")
    ap.add_argument("--art", type=Path, help="use this artefact root instead of running")
    ap.add_argument("--work", type=Path, help="where to build (default: a temp dir, removed)")
    ap.add_argument("--scheduler", default="processes")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--ignore",
        action="append",
        default=[],
        metavar="TABLE.COLUMN",
        help=f"also ignore this column (always: {', '.join(DEFAULT_IGNORE)})",
    )
    a = ap.parse_args(argv)
    tmp = None
    t0 = time.perf_counter()
    try:
        if a.art is not None:
            art = a.art
        else:
            work = a.work or Path(tempfile.mkdtemp(prefix="pfs-compare-"))
            tmp = None if a.work else work
            art = build(work, a.scheduler, a.workers)
        now = published(art)
        rows = sum(t.num_rows for t in now.values())
        if a.record is not None:
            record(
                now,
                a.record,
                {
                    "commit": _git_head(),
                    "art": str(art),
                    "scheduler": a.scheduler,
                    "workers": a.workers,
                    "recorded_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                },
            )
            print(
                f"recorded {len(now)} tables ({rows} rows) from {art} into {a.record} "
                f"in {time.perf_counter() - t0:.0f} s"
            )
            return 0
        diffs = compare(load_record(a.against), now, DEFAULT_IGNORE + tuple(a.ignore))
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    if diffs:
        print(f"FAIL: {len(diffs)} differences against {a.against}; the first:")
        for d in diffs[:20]:
            print(f"  {d}")
        return 1
    print(
        f"PASS: {len(now)} tables ({rows} rows) identical to {a.against} "
        f"({time.perf_counter() - t0:.0f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
