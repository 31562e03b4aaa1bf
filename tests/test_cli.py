"""The command line: exit codes, stage commands, status, config errors."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from pfsurvey.cli import app
from pfsurvey.io.building import walk_dir

runner = CliRunner()


def test_ingest_command_and_status(tiny_building, tmp_path):
    art = tmp_path / "art"
    r = runner.invoke(app, ["ingest", str(tiny_building), "--out", str(art), "-q"])
    assert r.exit_code == 0, r.output
    doc = json.loads((art / "run.json").read_text())
    assert {t["stage"] for t in doc["tasks"]} == {"ingest"}
    assert all(t["status"] == "ok" for t in doc["tasks"])
    r = runner.invoke(app, ["status", str(art)])
    assert r.exit_code == 0 and "ingest" in r.output and "cached 2" in r.output
    r = runner.invoke(app, ["ingest", str(tiny_building), "--out", str(art), "-q"])
    assert "cached 2" in r.output
    # a new walk appears in the building: status sees it missing before any run
    from bldfixtures import make_building

    make_building(tiny_building, walks=("w1", "w2", "w3"))
    r = runner.invoke(app, ["status", str(art), "--json"])
    states = {t["walk"]: t["state"] for t in json.loads(r.output)["tasks"]}
    assert states["w3"] == "missing"


def test_failed_walk_gives_exit_1_and_names_file(tiny_building, tmp_path):
    (walk_dir(tiny_building, "w2") / "gyro.parquet").unlink()
    r = runner.invoke(app, ["ingest", str(tiny_building), "--out", str(tmp_path / "a"), "-q"])
    assert r.exit_code == 1
    assert "gyro.parquet" in r.output and "FAILED ingest" in r.output
    r = runner.invoke(app, ["status", str(tmp_path / "a")])
    assert "FAILED ingest tiny/F1/w2" in r.output and "cached 1" in r.output


def test_bad_config_gives_exit_2(tiny_building, tmp_path):
    r = runner.invoke(
        app, ["ingest", str(tiny_building), "--out", str(tmp_path / "a"), "--set", "ingest.nope=1"]
    )
    assert r.exit_code == 2 and "unknown key ingest.nope" in r.output
    r = runner.invoke(
        app, ["ingest", str(tiny_building), "--out", str(tmp_path / "a"), "--smoother", "fl"]
    )
    assert r.exit_code == 2 and "does not apply" in r.output
