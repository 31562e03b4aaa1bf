"""The simulator's seeded random streams (`stream`) and its floor record (`SimFloor`).

Shared by `pfsurvey.sim.build` (simulated offices) and `pfsurvey.sim.on_floor` (``simulate
--on`` an existing building), which both import this and not each other.
"""

from __future__ import annotations

import numpy as np

from pfsurvey.sim.layout import FloorLayout
from pfsurvey.sim.magnetic import MagneticMap
from pfsurvey.sim.navgraph import NavGraph

__all__ = ["SimFloor", "stream"]

_TAGS = {
    "outline": 1,
    "floor": 2,
    "mag": 3,
    "aps": 4,
    "manual": 5,
    "route": 6,
    "walk": 7,
    "pose": 8,
    "imu": 9,
    "magnoise": 10,
    "wifi": 11,
    "north": 12,
    "dipoles": 13,
    "taps": 22,  # issue 22 (a number of its own, so other new streams keep theirs)
}


def stream(seed: int, purpose: str, *idx: int) -> np.random.Generator:
    """Independent random stream for ``purpose`` (and floor/walk indices) of ``seed``."""
    return np.random.default_rng(
        np.random.SeedSequence([int(seed), _TAGS[purpose], *map(int, idx)])
    )


class SimFloor:
    """One simulated floor: layout, navigation graph and magnetic map."""

    def __init__(
        self,
        layout: FloorLayout,
        graph: NavGraph,
        mag: MagneticMap,
        index: int,
        north_rad: float = 0.0,
        planner=None,
    ):
        self.layout, self.graph, self.mag, self.index = layout, graph, mag, index
        # an own route planner (``simulate --on``: `pfsurvey.sim.on_floor.SkeletonPlanner`)
        # with ``route(walk_index, n_walks, length_m)`` and ``check(xy, walk_index)``
        self.planner = planner
        self.north_rad = (
            north_rad  # magnetic north in the floor frame, rad counter-clockwise from +x
        )
