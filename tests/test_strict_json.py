"""What pfsurvey writes as JSON is strict JSON: NaN and inf are null, never ``NaN``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from pfsurvey.cli import app
from pfsurvey.files import finite, json_text
from pfsurvey.trajectory_accuracy import floor_lines


def _strict(text: str):
    def fail(name):
        raise AssertionError(f"not JSON: {name}")

    return json.loads(text, parse_constant=fail)


RES = {
    "walks": [
        {
            "building": "B",
            "floor": "F1",
            "walk": "w1",
            "method": "pf2",
            "truth": "waypoints",
            "n": 0,
            "error_p50_m": float("nan"),
            "error_p90_m": np.float64("inf"),
            "room_accuracy": None,
            "room_accuracy_door_tol": None,
        }
    ],
    "floors": [
        {
            "building": "B",
            "floor": "F1",
            "rss90_db": np.float32("nan"),
            "positioning": [{"method": "pf2", "p50_m": 1.25, "p90_m": float("-inf")}],
        }
    ],
}


def test_json_text_writes_null_for_nan_and_inf():
    doc = _strict(json_text({"a": math.nan, "b": [np.float32("inf"), 2.5], "c": (np.int64(3),)}))
    assert doc == {"a": None, "b": [None, 2.5], "c": [3]}
    assert finite({"x": -math.inf}) == {"x": None}


class _View:
    def __init__(self, out):
        pass

    def records(self):
        return []


@pytest.fixture
def nan_evaluate(monkeypatch):
    """``evaluate`` over a root whose figures are NaN and inf."""
    import pfsurvey.pipeline.view
    import pfsurvey.trajectory_accuracy

    monkeypatch.setattr(pfsurvey.pipeline.view, "RunView", _View)
    monkeypatch.setattr(pfsurvey.trajectory_accuracy, "evaluate_tasks", lambda *a, **k: RES)


def test_evaluate_json_is_strict_json(nan_evaluate, tmp_path):
    r = CliRunner().invoke(app, ["evaluate", str(tmp_path), "--json"])
    assert r.exit_code == 0, r.output
    doc = _strict(r.output)
    assert doc["walks"][0]["error_p50_m"] is None and doc["walks"][0]["error_p90_m"] is None
    assert doc["floors"][0]["rss90_db"] is None
    assert doc["floors"][0]["positioning"][0] == {"method": "pf2", "p50_m": 1.25, "p90_m": None}


def test_evaluate_text_is_tables_without_json(nan_evaluate, tmp_path):
    r = CliRunner().invoke(app, ["evaluate", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert "{" not in r.output and "NaN" not in r.output and "nan" not in r.output
    assert "floor B/F1" in r.output and "positioning:" in r.output


def test_floor_lines_align_a_table_under_its_name():
    lines = floor_lines(RES["floors"][0])
    assert lines[0] == "floor B/F1"
    assert lines[1].split() == ["rss90_db", "-"]
    assert lines[2] == "  positioning:"
    assert lines[3].split() == ["method", "p50_m", "p90_m"]
    assert lines[4].split() == ["pf2", "1.25", "-"]
