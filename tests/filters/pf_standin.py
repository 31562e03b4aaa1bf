"""A tiny shapely-based floorplan with the `Floorplan` query API (crosses, contains), for tests."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon, box


class ShapelyPlan:
    """walkable polygon + wall segments; exact shapely predicates (slow, test oracle)."""

    def __init__(self, walkable: Polygon, walls: np.ndarray):
        self.walkable = walkable
        self.walls = np.asarray(walls, dtype=np.float64).reshape(-1, 4)
        self._lines = shapely.linestrings(self.walls.reshape(-1, 2, 2))
        self._tree = shapely.STRtree(self._lines)
        shapely.prepare(walkable)

    def crosses(self, x0, y0, x1, y1) -> np.ndarray:
        a, b, c, d = (np.asarray(v, dtype=np.float64).ravel() for v in (x0, y0, x1, y1))
        geoms = shapely.linestrings(np.stack([np.c_[a, b], np.c_[c, d]], axis=1))
        out = np.zeros(a.size, bool)
        idx = self._tree.query(geoms, predicate="intersects")
        out[idx[0]] = True
        return out

    def contains(self, x, y) -> np.ndarray:
        return shapely.intersects_xy(self.walkable, np.asarray(x, float), np.asarray(y, float))


def rooms_plan() -> ShapelyPlan:
    """A 20 m x 10 m floor: a corridor y in [0, 3] and two rooms above it, with 1 m doors.

    Walls: the outline, the corridor wall y = 3 with doors at x in [4, 5] and [14, 15], and
    the wall x = 10 between the rooms.
    """
    walkable = box(0, 0, 20, 10)
    walls = [
        (0, 0, 20, 0),
        (20, 0, 20, 10),
        (20, 10, 0, 10),
        (0, 10, 0, 0),
        (0, 3, 4, 3),
        (5, 3, 14, 3),
        (15, 3, 20, 3),
        (10, 3, 10, 10),
    ]
    return ShapelyPlan(walkable, np.array(walls, dtype=float))


def corridor_plan(length: float = 60.0, width: float = 3.0) -> ShapelyPlan:
    walkable = box(0, 0, length, width)
    walls = np.array(
        [
            (0, 0, length, 0),
            (length, 0, length, width),
            (length, width, 0, width),
            (0, width, 0, 0),
        ],
        dtype=float,
    )
    return ShapelyPlan(walkable, walls)
