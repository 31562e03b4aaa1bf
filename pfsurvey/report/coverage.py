"""Floor coverage: how much of the walkable area the published walks cover.

And which rooms no walk entered.

>>> from shapely.geometry import box
>>> cov = floor_coverage(box(0, 0, 10, 4), [("r", box(6, 0, 10, 4))],
...                      [np.array([[0.0, 2.0], [4.0, 2.0]])], radius_m=2.0)
>>> round(cov.share, 3), cov.unvisited_rooms
(0.5, ['r'])
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, MultiLineString, Point
from shapely.geometry.base import BaseGeometry

__all__ = [
    "Coverage",
    "floor_coverage",
    "path_geometry",
    "rooms_entered",
    "COVER_RADIUS_M",
    "MIN_ROOM_M2",
]

#: A walkable point counts as covered within this distance of a published path.
COVER_RADIUS_M = 2.0
#: Rooms smaller than this (m²) are slivers of a floor's outline, not rooms one can enter
#: (ILC20 floors carry such zero-area "areas").
MIN_ROOM_M2 = 1.0


@dataclass(frozen=True)
class Coverage:
    """Coverage of one floor.

    Attributes
    ----------
    share : float
        Area of (walkable ∩ paths buffered by radius_m) / area of walkable, in [0, 1].
    covered : shapely geometry
        walkable ∩ buffered paths.
    walkable_m2, covered_m2 : float
    unvisited_rooms : list of str
        Rooms (floorplan order, at least `MIN_ROOM_M2`) that no path point lies in.
    n_rooms : int
        Rooms of at least `MIN_ROOM_M2`.
    radius_m : float
    """

    share: float
    covered: BaseGeometry
    walkable_m2: float
    covered_m2: float
    unvisited_rooms: list[str]
    radius_m: float
    n_rooms: int


def path_geometry(xy: np.ndarray) -> BaseGeometry:
    """A path's (n, 2) points as a LineString (a Point for one point, empty for none)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    xy = xy[np.isfinite(xy).all(axis=1)]
    if len(xy) == 0:
        return LineString()
    if len(xy) == 1 or np.all(xy == xy[0]):
        return Point(xy[0])
    return LineString(xy)


def rooms_entered(
    rooms: Sequence[tuple[str, BaseGeometry]], paths: Iterable[np.ndarray]
) -> set[str]:
    """Names of the rooms holding at least one point of some path (boundary included)."""
    parts = [np.asarray(p, dtype=float).reshape(-1, 2) for p in paths]
    pts = np.concatenate(parts) if parts else np.zeros((0, 2))
    out = set()
    for name, poly in rooms:
        if len(pts) and shapely.intersects_xy(poly, pts[:, 0], pts[:, 1]).any():
            out.add(name)
    return out


def floor_coverage(
    walkable: BaseGeometry,
    rooms: Sequence[tuple[str, BaseGeometry]],
    paths: Iterable[np.ndarray],
    radius_m: float = COVER_RADIUS_M,
) -> Coverage:
    """Coverage of a floor by paths.

    Parameters
    ----------
    walkable : Polygon or MultiPolygon, m
    rooms : sequence of (name, Polygon)
    paths : iterable of (n, 2) arrays of x, y (m), e.g. the published trajectories
    radius_m : float
        A walkable point within this distance of a path is covered.
    """
    paths = [np.asarray(p, dtype=float).reshape(-1, 2) for p in paths]
    geoms = [path_geometry(p) for p in paths]
    geoms = [g for g in geoms if not g.is_empty]
    if geoms:
        lines = [g for g in geoms if isinstance(g, LineString)]
        points = [g for g in geoms if isinstance(g, Point)]
        parts = []
        if lines:
            parts.append(MultiLineString(lines).buffer(radius_m))
        parts += [p.buffer(radius_m) for p in points]
        halo = shapely.union_all(parts)
        covered = walkable.intersection(halo)
    else:
        covered = walkable.intersection(Point(0, 0).buffer(0))
    wa = float(walkable.area)
    ca = float(covered.area)
    rooms = [(n, r) for n, r in rooms if r.area >= MIN_ROOM_M2]
    entered = rooms_entered(rooms, paths)
    return Coverage(
        share=ca / wa if wa > 0 else 0.0,
        covered=covered,
        walkable_m2=wa,
        covered_m2=ca,
        unvisited_rooms=[n for n, _ in rooms if n not in entered],
        radius_m=radius_m,
        n_rooms=len(rooms),
    )
