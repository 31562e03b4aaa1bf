"""Issue 24 item 17: a grid spacing the run cannot hold fails the floor's map task with the
key, the estimated size and the smallest spacing allowed, before the lattice is allocated."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from shapely.geometry import box

from pfsurvey.config import load_config
from pfsurvey.maps.grid import GridTooLarge, check_grid_size, map_grid
from pfsurvey.pipeline.graph import run_pipeline


def test_check_grid_size_names_key_and_size():
    assert check_grid_size((0, 0, 10, 10), 1.0) == 121
    with pytest.raises(
        GridTooLarge, match=r"gpmap\.grid_m = 0\.001 m .*2e\+09 lattice points .*GiB"
    ):
        check_grid_size((0, 0, 50, 40), 0.001)
    with pytest.raises(GridTooLarge, match=r"set gpmap\.grid_m to 0\.045 m or more"):
        check_grid_size((0, 0, 50, 40), 0.01)


def test_map_grid_refuses_before_allocating():
    tracemalloc.start()
    try:
        with pytest.raises(GridTooLarge):
            map_grid(box(0, 0, 50, 40), [np.array([[1.0, 5.0], [45.0, 35.0]])], 0.001, 5.0)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20


def test_a_too_fine_grid_fails_the_floor_task_with_the_reason(tiny_building, tmp_path):
    cfg = load_config(sets=["gpmap.grid_m=0.0001"])
    res = run_pipeline([tiny_building], tmp_path / "art", cfg, scheduler="sync", stages=["gpmap"])
    failed = [r for r in res.failed if not r.get("upstream_failed")]
    assert [(r["stage"], r["floor"]) for r in failed] == [("gpmap", "F1")]
    assert "gpmap.grid_m = 0.0001 m" in failed[0]["error"] and "GiB" in failed[0]["error"]
