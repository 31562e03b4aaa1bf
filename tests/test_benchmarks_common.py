"""benchmarks.common: data paths from --data or the environment with a clear error, and the
artefact root read by role."""

from __future__ import annotations

import pytest
from bldfixtures import make_building

from benchmarks.common import artefacts, data
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.registry import Role


def test_data_dir_says_what_to_set_when_absent(monkeypatch, tmp_path):
    monkeypatch.delenv(data.ILC20.env, raising=False)
    with pytest.raises(SystemExit, match=r"give --data DIR .* or set \$PFSURVEY_ILC20"):
        data.data_dir(None, data.ILC20)
    with pytest.raises(SystemExit, match="FLOOR_DIR"):
        data.floor_dir(None)
    with pytest.raises(SystemExit, match="not a directory"):
        data.data_dir(tmp_path / "nope", data.ILC20)
    monkeypatch.setenv(data.ILC20.env, str(tmp_path))
    (tmp_path / "site1" / "F1").mkdir(parents=True)
    assert data.data_dir(None, data.ILC20) == tmp_path
    assert data.floor_dir(None) == tmp_path / "site1" / "F1"
    assert data.data_dir(tmp_path / "site1", data.ILC20) == tmp_path / "site1"  # --data wins


def test_artefacts_by_role(tmp_path):
    bdir = tmp_path / "b"
    make_building(bdir, walks=("w1",))
    art = tmp_path / "art"
    dr = artefacts.stage_for(Role.DEAD_RECKONING)
    res = run_pipeline([bdir], art, scheduler="sync", stages=[dr])
    assert res.ok
    recs = artefacts.role_records(res.records, Role.DEAD_RECKONING)
    assert [r["walk"] for r in recs] == ["w1"]
    steps = artefacts.read_role(art, recs[0], Role.DEAD_RECKONING)
    assert {"step", "t_ms", "x_m", "y_m"} <= set(steps.columns)
    rec = artefacts.record_for(res.records, Role.DEAD_RECKONING, walk="w1")
    assert rec is recs[0] and artefacts.record_for(res.records, Role.TRAJECTORY) is None
    assert artefacts.record_for(res.records, Role.DEAD_RECKONING, walk="nope") is None
    assert artefacts.role_path(art, rec, Role.DEAD_RECKONING).is_file()
    assert artefacts.role_rows(art, rec, Role.DEAD_RECKONING) == len(steps)  # the footer's count
    assert set(artefacts.walk_tables(art, artefacts.run_records(art), [Role.WALK_META])) == {"w1"}
    assert artefacts.final_stage() == artefacts.filter_stages()[-1]
    assert artefacts.final_method() == artefacts.filter_methods()[-1]
    assert artefacts.chain_to(artefacts.final_stage())[-1] == artefacts.final_stage()
    assert artefacts.published_products() == ("trajectories", "survey_points", "maps")
    db, tables = artefacts.database()
    assert db == "fingerprints" and "provenance" in tables


def test_the_roles_the_benchmarks_ask_for_are_declared():
    """bench_closure_cost reads the MSPs beside the closures; accuracy_real runs up to the
    stage of the walk's verdict, after the final trajectory."""
    from pfsurvey.pipeline.registry import get_stage

    assert artefacts.stage_for(Role.MATCHING_SEGMENTS) == artefacts.stage_for(Role.CLOSURES)
    assert artefacts.stage_for(Role.CLOSURE_CANDIDATES) == artefacts.stage_for(Role.CLOSURES)
    verdict = get_stage(artefacts.stage_for(Role.VERDICT))
    assert artefacts.final_stage() in verdict.upstream
    assert "verdict" in verdict.table(artefacts.table_name(Role.VERDICT)).columns
