"""The fingerprint database round-trips through plain pandas with its provenance."""

from __future__ import annotations

import os

import numpy as np
import pandas as pd

from pfsurvey.pipeline.fingerprint_db import publish_fingerprints, published_key, read_database


def _tables(building, floors=("F1", "F2"), value=-50.0):
    maps = pd.concat(
        [
            pd.DataFrame(
                {
                    "floor": f,
                    "x_m": [0.0, 1.0],
                    "y_m": [0.0, 0.0],
                    "bssid": ["a", "b"],
                    "mean_dbm": [value, value - 10],
                    "var_db2": [4.0, 5.0],
                }
            )
            for f in floors
        ]
    )
    sp = pd.concat(
        [
            pd.DataFrame(
                {
                    "floor": f,
                    "walk": "w1",
                    "t_ms": np.array([1, 2], np.int64),
                    "scan_t_ms": np.array([2, 2], np.int64),
                    "bssid": ["a", "b"],
                    "rssi_dbm": [-40.0, -60.0],
                    "x_m": [0.5, 0.6],
                    "y_m": [0.1, 0.2],
                }
            )
            for f in floors
        ]
    )
    prov = pd.DataFrame(
        {
            "building": building,
            "floor": list(floors),
            "walks": "w1",
            "n_walks": 1,
            "config_hash": "abc",
            "code_version": "0.1",
            "created_utc": "2026-01-01T00:00:00Z",
            "schema_version": 1,
            "n_points": 2,
            "n_aps": 2,
        }
    )
    return {"maps": maps.assign(building=building), "survey_points": sp, "provenance": prov}


def test_round_trip_with_provenance(tmp_path):
    publish_fingerprints(tmp_path, "B1", _tables("B1"))
    publish_fingerprints(tmp_path, "B2", _tables("B2", floors=("G",)))
    maps = pd.read_parquet(tmp_path / "fingerprints" / "maps")
    assert sorted(set(zip(maps["building"].astype(str), maps["floor"].astype(str)))) == [
        ("B1", "F1"),
        ("B1", "F2"),
        ("B2", "G"),
    ]
    db = read_database(tmp_path)
    prov = db["provenance"].sort_values(["building", "floor"])
    assert prov[["building", "floor", "walks", "config_hash"]].values.tolist() == [
        ["B1", "F1", "w1", "abc"],
        ["B1", "F2", "w1", "abc"],
        ["B2", "G", "w1", "abc"],
    ]
    sp = db["survey_points"]
    assert sp["t_ms"].dtype == np.int64 and len(sp) == 6
    got = db["maps"].query("building == 'B1' and floor == 'F1'").sort_values("bssid")
    assert got["mean_dbm"].tolist() == [-50.0, -60.0]


def test_republish_replaces_a_building_atomically_and_prunes_versions(tmp_path):
    for v in (-50.0, -51.0, -52.0):
        publish_fingerprints(tmp_path, "B1", _tables("B1", value=v))
    maps = read_database(tmp_path)["maps"]
    assert set(maps["mean_dbm"]) == {-52.0, -62.0}
    link = tmp_path / "fingerprints" / "maps" / "building=B1"
    assert link.is_symlink()
    versions = [p for p in (tmp_path / "fingerprints" / ".versions" / "B1").iterdir()]
    assert len(versions) == 2 and not any(p.name.startswith(".tmp") for p in versions)
    assert os.path.realpath(link).startswith(str(max(versions)))


def test_same_key_is_not_republished(tmp_path):
    v1 = publish_fingerprints(tmp_path, "B1", _tables("B1"), key="k1")
    assert published_key(tmp_path, "B1") == "k1"
    assert publish_fingerprints(tmp_path, "B1", _tables("B1", value=-70.0), key="k1") == v1
    assert set(read_database(tmp_path)["maps"]["mean_dbm"]) == {-50.0, -60.0}
    v2 = publish_fingerprints(tmp_path, "B1", _tables("B1", value=-70.0), key="k2")
    assert v2 != v1 and published_key(tmp_path, "B1") == "k2"
    assert set(read_database(tmp_path)["maps"]["mean_dbm"]) == {-70.0, -80.0}


def test_each_table_is_its_own_dataset_and_the_root_is_not_one(tmp_path):
    """Reading the root used to mix maps, survey_points and provenance into NaN rows."""
    import json

    import pyarrow as pa
    import pytest

    publish_fingerprints(tmp_path, "B1", _tables("B1"))
    root = tmp_path / "fingerprints"
    layout = json.loads((root / "LAYOUT.json").read_text())
    assert sorted(layout["tables"]) == ["maps", "provenance", "survey_points"]
    assert layout["tables"]["maps"]["units"]["mean_dbm"] == "dBm"
    assert layout["frame"]["heading"] == "0 = +x axis, counter-clockwise, radians"
    with pytest.raises(pa.ArrowInvalid, match="LAYOUT.json"):
        pd.read_parquet(root)
    for name, want in (("maps", 4), ("survey_points", 4), ("provenance", 2)):
        df = pd.read_parquet(root / layout["tables"][name]["path"])
        assert len(df) == want and not df.isna().all(axis=1).any(), name
        assert set(df.columns) == set(layout["tables"][name]["columns"]), name
