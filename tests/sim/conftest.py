"""Shared simulated buildings for the simulator tests (built once per session)."""

from __future__ import annotations

import pytest

from pfsurvey.config.sim import SimConfig
from pfsurvey.sim import simulate_building
from pfsurvey.sim.build import make_floors, simulate_walk, stream
from pfsurvey.sim.wifi import place_aps


@pytest.fixture(scope="session")
def office(tmp_path_factory):
    """Two floors, two 10-minute walks each, office layout, seed 5."""
    bdir = tmp_path_factory.mktemp("sim") / "office"
    meta = simulate_building(
        bdir, seed=5, floors=2, walks_per_floor=2, duration_s=600.0, layout="office"
    )
    return bdir, meta


@pytest.fixture(scope="session")
def loop(tmp_path_factory):
    """One floor, one 5-minute walk, loop layout, seed 7."""
    bdir = tmp_path_factory.mktemp("sim") / "loop"
    meta = simulate_building(
        bdir, seed=7, floors=1, walks_per_floor=1, duration_s=300.0, layout="loop"
    )
    return bdir, meta


@pytest.fixture(scope="session")
def walk10():
    """In-memory 10-minute office walk with its trajectory (seed 3), plus its floor."""
    cfg = SimConfig()
    floors = make_floors(3, 1, "office", cfg)
    aps = place_aps([f.layout for f in floors], stream(3, "aps"), cfg)
    w = simulate_walk(floors[0], aps, 3, 0, 1, 600.0, 100, 0, cfg)
    return floors[0], w
