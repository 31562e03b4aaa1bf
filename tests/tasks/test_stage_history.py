"""The pf1 and pf2 stages pick path storage when only the pruning smoother is asked for, and
their tables are the same as with the full history."""

from __future__ import annotations

import pytest

import pfsurvey.filters.paths as paths
import pfsurvey.filters.run as run
from pfsurvey.config import load_config
from pfsurvey.io.building import read_table
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.store import ArtefactStore

SMALL = ["pf2.n_min=600", "pf2.n_max=2000"]


def _tables(art, res, stage, names):
    rec = next(r for r in res.records if r["stage"] == stage and r.get("walk") == "w1")
    d = ArtefactStore(art).dir_for(stage, rec["key"])
    return {n: read_table(d / f"{n}.parquet") for n in names}


def _run(bdir, art, sets, stage, monkeypatch, force_full):
    seen: list[str] = []
    real = run.run_filter

    def spy(*a, history="full", **k):
        seen.append(history)
        return real(*a, history=history, **k)

    monkeypatch.setattr(run, "run_filter", spy)
    if force_full:
        monkeypatch.setattr(paths, "history_mode", lambda names: "full")
    res = run_pipeline(
        [bdir], art, config=load_config(sets=sets), scheduler="sync", stages=[stage], walks=["w1"]
    )
    monkeypatch.undo()
    assert res.ok, res.failed
    return res, seen


@pytest.mark.parametrize(
    "stage,sets,names,mode",
    [
        ("pf2", SMALL, ["pf2", "pf2_cloud"], "paths"),
        ("pf1", ['pf1.baselines=""'], ["pf1", "pf1_cloud"], "paths"),
        ("pf1", ['pf1.baselines="none,fl"'], ["pf1", "pf1_cloud", "baselines"], "full"),
    ],
)
def test_stage_history_mode_and_same_tables(
    tiny_building, tmp_path, monkeypatch, stage, sets, names, mode
):
    a, seen_a = _run(tiny_building, tmp_path / "a", sets, stage, monkeypatch, False)
    b, seen_b = _run(tiny_building, tmp_path / "b", sets, stage, monkeypatch, True)
    assert seen_a[-1] == mode and seen_b[-1] == "full"
    ta, tb = _tables(tmp_path / "a", a, stage, names), _tables(tmp_path / "b", b, stage, names)
    for n in names:
        assert len(ta[n]) and ta[n].equals(tb[n]), n
