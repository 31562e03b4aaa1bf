"""The `pfsurvey.api` docstring example runs, on a root with the demo's building and walk
ids (a tiny hand-made building under those ids: the simulated demo takes minutes)."""

from __future__ import annotations

import doctest

from bldfixtures import make_building

import pfsurvey.api
from pfsurvey.pipeline.graph import run_pipeline


def test_the_api_example_runs(tmp_path, monkeypatch):
    bdir = tmp_path / "pfsurvey-demo" / "building"
    make_building(bdir, walks=("F1_w01",), bid="sim-small-7")
    assert run_pipeline([bdir], tmp_path / "pfsurvey-demo" / "art", scheduler="sync").ok
    monkeypatch.chdir(tmp_path)
    res = doctest.testmod(pfsurvey.api)
    assert res.attempted >= 5 and res.failed == 0
