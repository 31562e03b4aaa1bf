"""Same seed -> identical bytes; different seed -> different building."""

from __future__ import annotations

import pytest

from pfsurvey.io.building import read_building
from pfsurvey.sim import simulate_building


def _files(root):
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def test_same_seed_identical_bytes(tmp_path):
    a = tmp_path / "a" / "B"
    b = tmp_path / "b" / "B"
    for d in (a, b):
        simulate_building(d, seed=13, floors=2, walks_per_floor=1, duration_s=60.0, layout="small")
    fa, fb = _files(a), _files(b)
    assert set(fa) == set(fb) and len(fa) > 10
    assert all(fa[k] == fb[k] for k in fa)
    c = tmp_path / "c" / "B"
    simulate_building(c, seed=14, floors=2, walks_per_floor=1, duration_s=60.0, layout="small")
    fc = _files(c)
    assert fc["walks/F1_w01/accel.parquet"] != fa["walks/F1_w01/accel.parquet"]
    meta = read_building(a)
    assert meta.id == "sim-small-13" and meta.floors == ("F1", "F2")


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="rate_hz"):
        simulate_building(tmp_path / "x", seed=1, rate_hz=30)
    with pytest.raises(ValueError, match="layout"):
        simulate_building(tmp_path / "x", seed=1, layout="castle")
