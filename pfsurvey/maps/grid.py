"""The map grid: lattice points of the walkable area within a distance of the survey paths.

Grid points are integer multiples of the spacing (``x = i * grid_m``), so two maps of one
floor made with the same spacing share their points exactly; `lattice_index` turns
coordinates back into integer keys for joining maps (RSS90).

Examples
--------
>>> import numpy as np
>>> from shapely.geometry import box
>>> xy = map_grid(box(0, 0, 10, 10), [np.array([[1.0, 5.0], [9.0, 5.0]])], 1.0, 1.0)
>>> int(xy.shape[0]), float(xy[:, 1].min()), float(xy[:, 1].max())
(29, 4.0, 6.0)
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPoint, Point

__all__ = [
    "coverage_area",
    "map_grid",
    "lattice_index",
    "check_grid_size",
    "GridTooLarge",
    "MAX_GRID_POINTS",
]


def coverage_area(
    paths: Iterable[np.ndarray], max_dist_m: float, walkable=None, simplify_m: float = 0.1
):
    """Union of the ``max_dist_m`` buffers of the paths, clipped to ``walkable``.

    Parameters
    ----------
    paths : iterable of (n_i, 2) float arrays, m
        Survey paths (trajectories in time order) or scattered survey points (a path of one
        point, or of unordered points, is buffered as points).
    max_dist_m : float
    walkable : shapely geometry, optional
    simplify_m : float
        Tolerance for simplifying long paths before buffering (speed), m.
    """
    parts = []
    for p in paths:
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        p = p[np.isfinite(p).all(axis=1)]
        if len(p) == 0:
            continue
        if len(p) == 1:
            parts.append(Point(p[0]).buffer(max_dist_m))
        else:
            parts.append(LineString(p).simplify(simplify_m).buffer(max_dist_m))
    if not parts:
        return shapely.Polygon()
    area = shapely.union_all(parts)
    if walkable is not None:
        area = area.intersection(walkable)
    return area


#: the most lattice points a map's grid may span (its covered area's bounding box): about
#: 40 MiB to build the lattice and, with a few hundred access points, up to a GiB of map
MAX_GRID_POINTS = 1_000_000

#: bytes per lattice point of the bounding box while `map_grid` builds it (x, y, the inside
#: test, the kept points)
_BYTES_PER_LATTICE_POINT = 41


class GridTooLarge(ValueError):
    """The grid spacing asks for more lattice points than a run can hold."""


def check_grid_size(
    bounds: tuple[float, float, float, float],
    grid_m: float,
    max_points: int | None = None,
    key: str = "gpmap.grid_m",
) -> int:
    """The number of lattice points of spacing ``grid_m`` over ``bounds``, checked before
    any is allocated.

    Parameters
    ----------
    bounds : (minx, miny, maxx, maxy), m
        The covered area's bounding box.
    grid_m : float, m
    max_points : int, optional
        Default `MAX_GRID_POINTS`.
    key : str
        The configuration key ``grid_m`` comes from, for the message.

    Raises
    ------
    GridTooLarge
        Naming ``key``, the estimated count and memory, and the smallest spacing allowed.
    """
    limit = MAX_GRID_POINTS if max_points is None else int(max_points)
    minx, miny, maxx, maxy = bounds
    w, h = maxx - minx, maxy - miny
    n = (math.floor(w / grid_m) + 1) * (math.floor(h / grid_m) + 1)
    if n > limit:
        smallest = math.sqrt(max(w * h, 1e-12) / limit)
        gib = n * _BYTES_PER_LATTICE_POINT / 2**30
        raise GridTooLarge(
            f"{key} = {grid_m:g} m over the floor's covered area ({w:.1f} x {h:.1f} m) "
            f"gives about {n:.3g} lattice points (about {gib:.3g} GiB for the grid alone, "
            f"more for the map); at most {limit:,} are allowed: set {key} to {smallest:.2g} "
            "m or more"
        )
    return n


def map_grid(
    walkable,
    paths: Iterable[np.ndarray],
    grid_m: float,
    max_dist_m: float,
    points: np.ndarray | None = None,
    max_points: int | None = None,
    key: str = "gpmap.grid_m",
) -> np.ndarray:
    """Lattice points (multiples of ``grid_m``) in ``walkable`` within ``max_dist_m`` of a path.

    Parameters
    ----------
    walkable : shapely Polygon/MultiPolygon or None
        The floor's walkable area (None: no clipping).
    paths : iterable of (n_i, 2) arrays, m
        Survey trajectories.
    grid_m : float
        Spacing, m.
    max_dist_m : float
        Coverage distance from the paths, m.
    points : (k, 2) array, optional
        Scattered survey points (a manual survey), buffered as points.
    max_points, key : int, str
        See `check_grid_size` (checked before the lattice is allocated).

    Returns
    -------
    (G, 2) float array, m, sorted by y then x.

    Raises
    ------
    GridTooLarge
        When the lattice over the covered area would exceed ``max_points``.
    """
    if not grid_m > 0:
        raise ValueError(f"grid spacing must be positive, got {grid_m}")
    paths = list(paths)
    if points is not None and len(points):
        pts = np.asarray(points, float).reshape(-1, 2)
        area = shapely.union_all(
            [coverage_area(paths, max_dist_m), MultiPoint(pts).buffer(max_dist_m)]
        )
        if walkable is not None:
            area = area.intersection(walkable)
    else:
        area = coverage_area(paths, max_dist_m, walkable)
    if area.is_empty:
        return np.empty((0, 2))
    minx, miny, maxx, maxy = area.bounds
    check_grid_size(area.bounds, grid_m, max_points, key)
    ix = np.arange(np.ceil(minx / grid_m), np.floor(maxx / grid_m) + 1)
    iy = np.arange(np.ceil(miny / grid_m), np.floor(maxy / grid_m) + 1)
    mx, my = np.meshgrid(ix * grid_m, iy * grid_m)
    gx, gy = mx.ravel(), my.ravel()
    shapely.prepare(area)
    inside = shapely.intersects_xy(area, gx, gy)  # boundary included
    return np.c_[gx[inside], gy[inside]]


def lattice_index(x: np.ndarray, y: np.ndarray, grid_m: float) -> np.ndarray:
    """Integer lattice key of grid coordinates, shape (n, 2) int64 (for joins)."""
    return np.c_[
        np.rint(np.asarray(x, float) / grid_m), np.rint(np.asarray(y, float) / grid_m)
    ].astype(np.int64)
