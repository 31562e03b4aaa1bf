"""benchmarks/diagnostics/compare_outputs.py, the before/after check of issue 14, on small tables.

The script's full run (two simulated buildings, ~1 min) is the check itself; these tests
pin what it calls a difference: values bit for bit, NaN equal to NaN, metadata ignored,
fingerprint tables found by name whatever their folder layout.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import benchmarks.diagnostics.compare_outputs as co


def _write(path: Path, table: pa.Table, meta: dict | None = None) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table.replace_schema_metadata(meta), path)


def _traj(x1: float = 1.0) -> pa.Table:
    return pa.table(
        {"t_ms": pa.array([0, 500], pa.int64()), "x_m": [0.0, x1], "y_m": [np.nan, 2.0]}
    )


def _maps(floor: str) -> pa.Table:
    return pa.table(
        {
            "x_m": [0.0, 0.5],
            "bssid": ["a", "b"],
            "mean_dbm": [-50.0, np.nan if floor == "F1" else -60.0],
        }
    )


def _art(root: Path, x1: float = 1.0, layout: str = "hive", key: str = "k1") -> Path:
    _write(root / "trajectories" / "B" / "F1" / "w1.parquet", _traj(x1), {"pfsurvey_key": key})
    for f in ("F1", "F2"):
        if layout == "hive":  # the layout of today: a link per building into .versions
            real = root / "fingerprints" / ".versions" / "B" / "v1" / "maps" / f"floor={f}"
            _write(real / "part-0.parquet", _maps(f), {"pfsurvey_key": key})
    if layout == "hive":
        link = root / "fingerprints" / "maps" / "building=B"
        link.parent.mkdir(parents=True, exist_ok=True)
        os.symlink(
            os.path.relpath(root / "fingerprints" / ".versions" / "B" / "v1" / "maps", link.parent),
            link,
        )
    else:  # one file per building and table, partition values as columns
        t = pa.concat_tables(
            [_maps(f).append_column("floor", pa.array([f, f])) for f in ("F1", "F2")]
        )
        _write(
            root / "fingerprints" / "B" / "maps.parquet",
            t.append_column("building", pa.array(["B"] * 4)),
        )
    return root


def test_identical_outputs_pass_whatever_their_metadata(tmp_path):
    a = co.published(_art(tmp_path / "a", key="k1"))
    b = co.published(_art(tmp_path / "b", key="k2"))
    assert set(a) == {"trajectories/B/F1/w1.parquet", "fingerprints/maps"}
    assert co.compare(a, b) == []


def test_one_ulp_is_a_difference_naming_file_column_and_row(tmp_path):
    a = co.published(_art(tmp_path / "a"))
    b = co.published(_art(tmp_path / "b", x1=float(np.nextafter(1.0, 2.0))))
    diffs = co.compare(a, b)
    assert len(diffs) == 1
    assert "trajectories/B/F1/w1.parquet" in diffs[0] and "'x_m'" in diffs[0]
    assert "1 of 2 rows differ, first row 1" in diffs[0]


def test_columns_types_rows_and_files_are_compared(tmp_path):
    base = {"t": pa.table({"a": pa.array([1, 2], pa.int64())})}
    assert (
        "columns differ"
        in co.compare(base, {"t": pa.table({"a": pa.array([1, 2], pa.int32())})})[0]
    )
    assert "rows" in co.compare(base, {"t": pa.table({"a": pa.array([1], pa.int64())})})[0]
    assert co.compare(base, {}) == ["t: missing now"]
    assert co.compare({}, base) == ["t: new (not in the baseline)"]
    strings = {"s": pa.table({"s": ["x", None]})}
    assert co.compare(strings, {"s": pa.table({"s": ["x", None]})}) == []
    assert "'s'" in co.compare(strings, {"s": pa.table({"s": ["x", "y"]})})[0]


def test_ignored_column(tmp_path):
    a = {"fingerprints/provenance": pa.table({"n": [1], "created_utc": ["08:00"]})}
    b = {"fingerprints/provenance": pa.table({"n": [1], "created_utc": ["09:00"]})}
    assert co.compare(a, b) == []
    assert co.compare(a, b, ignore=()) != []


def test_fingerprint_tables_compare_by_name_across_layouts(tmp_path):
    hive = co.published(_art(tmp_path / "a", layout="hive"))
    flat = co.published(_art(tmp_path / "b", layout="flat"))
    assert hive["fingerprints/maps"].column_names == [
        "bssid",
        "building",
        "floor",
        "mean_dbm",
        "x_m",
    ]
    assert co.compare(hive, flat) == []


def test_record_round_trip(tmp_path):
    now = co.published(_art(tmp_path / "a"))
    co.record(now, tmp_path / "rec", {"commit": None})
    assert co.compare(co.load_record(tmp_path / "rec"), now) == []
    with pytest.raises(SystemExit, match="no baseline.json"):
        co.load_record(tmp_path / "nothing")
