"""run.json, the index and runs.jsonl are strict JSON; the config's inf round-trips as "inf",
and a root written before (with a bare ``Infinity``) is still read (docs/contract.md)."""

from __future__ import annotations

import json

from pfsurvey.config import Config, load_config
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.status import artefact_status
from pfsurvey.report.collect import config_changes


def _strict(text: str):
    def fail(name):
        raise AssertionError(f"not JSON: {name}")

    return json.loads(text, parse_constant=fail)


def _written(art):
    files = [art / "run.json", *sorted((art / "index").glob("*.json"))]
    docs = [_strict(p.read_text()) for p in files]
    docs += [_strict(ln) for ln in (art / "runs.jsonl").read_text().splitlines()]
    return files, docs


def test_run_json_and_index_are_strict_json_with_inf_as_a_string(tiny_building, tmp_path):
    art = tmp_path / "art"
    cfg = load_config(sets=["pf2.checkin_outlier_sigmas=inf"])
    run_pipeline([tiny_building], art, cfg, scheduler="sync", stages=["ingest"])
    files, docs = _written(art)
    assert len(files) >= 2
    run, index = docs[0], docs[1]
    for doc in (run, index):
        assert doc["config"]["pf2"]["parallel_room_radius_m"] == "inf"
        assert doc["config"]["pf2"]["checkin_outlier_sigmas"] == "inf"
    # read back: status re-plans with the recorded config, the report sees one change
    states = [r["state"] for r in artefact_status(art)]
    assert states and set(states) == {"cached"}  # the recorded config gives the same keys
    assert config_changes(run) == ['pf2.checkin_outlier_sigmas="inf"']


def test_an_old_root_with_infinity_is_still_read_and_rewritten_strict(tiny_building, tmp_path):
    art = tmp_path / "art"
    run_pipeline([tiny_building], art, scheduler="sync", stages=["ingest"])
    # what the pipeline wrote before: the config as Config().to_dict(), inf as Infinity
    for p in [art / "run.json", *(art / "index").glob("*.json")]:
        doc = json.loads(p.read_text())
        doc["config"] = Config().to_dict()
        p.write_text(json.dumps(doc, indent=1))
        assert "Infinity" in p.read_text()
    before = artefact_status(art)
    assert before and all(r["state"] == "cached" for r in before)
    assert config_changes(json.loads((art / "run.json").read_text())) == []
    res = run_pipeline([tiny_building], art, scheduler="sync", stages=["ingest"])
    assert {r["status"] for r in res.records} == {"cached"}  # same config, same cache keys
    _written(art)  # every file strict again
