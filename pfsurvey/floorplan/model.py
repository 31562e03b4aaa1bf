"""`Floorplan`: a floor's walls, rooms and walkable area with fast vectorised queries.

Built once per floor (``Floorplan.from_geojson`` / ``Floorplan.from_geometry``) and then
only read: the particle filters ask it, for every particle and step, whether a move crosses
a wall (`Floorplan.crosses`), which room a point is in (`Floorplan.room_index`) and how far a
move is from being parallel to a wall (`Floorplan.parallel_angle`).

Examples
--------
>>> from shapely.geometry import box
>>> from pfsurvey.floorplan.geojson import FloorGeometry
>>> g = FloorGeometry(walkable=box(0, 0, 10, 4), walls=(), rooms=(("hall", box(0, 0, 10, 4)),),
...                   doors=(), obstacles=(), properties={})
>>> fp = Floorplan.from_geometry(g)
>>> fp.crosses([1.0, 1.0], [1.0, 1.0], [2.0, 1.0], [1.0, 5.0]).tolist()
[False, True]
>>> fp.room_of([5.0, 20.0], [2.0, 2.0]).tolist()
['hall', None]
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import shapely

from pfsurvey.errors import InputError
from pfsurvey.floorplan import kernels as _k
from pfsurvey.floorplan.geojson import FloorGeometry, read_floorplan
from pfsurvey.floorplan.raster import (
    LabelRaster,
    as_1d,
    readonly,
    walls_from_geometry,
)

__all__ = ["Floorplan", "walls_from_geometry", "wall_free"]

_MAX_GRID_CELLS = 1_000_000


class Floorplan:
    """A floor's geometry with vectorised, numba-backed queries (immutable in use).

    Build with `from_geojson` or `from_geometry`. All coordinates are metres in the floor
    frame; query arguments are array_like of one (broadcast) shape ``S`` and results have
    shape ``S``.

    Attributes
    ----------
    walls : (m, 4) float64, read-only
        Wall segments ``x0, y0, x1, y1`` (m); zero-length ones are dropped. Doors are gaps
        between walls: `doors` is carried for callers, the queries use `walls` only.
    rooms : tuple of (str, Polygon)
    room_names : tuple of str
    doors : tuple of (LineString, tuple of str)
    walkable : Polygon or MultiPolygon
    obstacles : tuple of Polygon
    bounds : (minx, miny, maxx, maxy), m
        Of the walkable area, walls and rooms together.
    cell_m : float
        Side of the wall-grid cells (m).
    cell_start, cell_walls : int64 arrays, read-only
        The wall grid in CSR form (see `pfsurvey.floorplan.kernels`).
    cell_segs : (k, 4) float64, read-only
        ``walls[cell_walls]``.
    grid_origin : (gx0, gy0), grid_shape : (nx, ny)
    min_wall_m : float
        Walls shorter than this are ignored by `parallel_angle` (door jambs).
    room_wall_tol_m : float
        A wall belongs to a room when at least ``max(min_wall_m, 2.5 * room_wall_tol_m)`` of
        it lies within this distance of the room's boundary.
    properties : dict
        The GeoJSON's top-level properties.
    source : str or None
        The file it was read from.
    """

    def __init__(
        self,
        walkable,
        walls,
        rooms=(),
        doors=(),
        obstacles=(),
        properties=None,
        *,
        cell_m: float | None = None,
        min_wall_m: float = 0.3,
        room_wall_tol_m: float = 0.1,
        raster_cell_m: float = 0.5,
        source: str | None = None,
    ):
        where = source or "<floor geometry>"
        walls = np.asarray(walls, dtype=np.float64).reshape(-1, 4)
        if not np.all(np.isfinite(walls)):
            raise InputError(where, "wall coordinates must be finite")
        walls = np.ascontiguousarray(
            walls[(walls[:, 0] != walls[:, 2]) | (walls[:, 1] != walls[:, 3])]
        )
        if cell_m is not None and not cell_m > 0:
            raise ValueError(f"wall grid cell size must be positive, got {cell_m}")
        if walkable is None or walkable.is_empty:
            raise InputError(where, "empty walkable area")
        self.source = source
        self.walkable = walkable
        self.walls = readonly(walls)
        self.rooms = tuple((str(n), p) for n, p in rooms)
        self.room_names = tuple(n for n, _ in self.rooms)
        self.doors = tuple(doors)
        self.obstacles = tuple(obstacles)
        self.properties = dict(properties or {})
        self.min_wall_m = float(min_wall_m)
        self.room_wall_tol_m = float(room_wall_tol_m)
        self.raster_cell_m = float(raster_cell_m)

        boxes = [walkable.bounds] + [p.bounds for _, p in self.rooms]
        if len(walls):
            boxes.append(
                (
                    walls[:, [0, 2]].min(),
                    walls[:, [1, 3]].min(),
                    walls[:, [0, 2]].max(),
                    walls[:, [1, 3]].max(),
                )
            )
        bb = np.array(boxes)
        self.bounds = (
            float(bb[:, 0].min()),
            float(bb[:, 1].min()),
            float(bb[:, 2].max()),
            float(bb[:, 3].max()),
        )
        minx, miny, maxx, maxy = self.bounds
        cell_m = max(
            2.0 if cell_m is None else float(cell_m),
            max(maxx - minx, maxy - miny) / math.sqrt(_MAX_GRID_CELLS),
        )
        gx0, gy0, nx, ny, cell_start, cell_walls, cell_segs = _k.build_wall_grid(
            self.walls, cell_m, self.bounds
        )
        self.cell_m = float(cell_m)
        self.grid_origin = (float(gx0), float(gy0))
        self.grid_shape = (int(nx), int(ny))
        self.cell_start = readonly(cell_start)
        self.cell_walls = readonly(cell_walls)
        self.cell_segs = readonly(cell_segs)

        lengths = np.hypot(walls[:, 2] - walls[:, 0], walls[:, 3] - walls[:, 1])
        self.wall_ok = readonly(lengths >= self.min_wall_m)
        self._room_sets: tuple[np.ndarray, ...] | None = None
        self._tree: shapely.STRtree | None = None
        self._room_raster: LabelRaster | None = None
        self._walk_raster: LabelRaster | None = None
        self._clearance: tuple | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_geometry(cls, g: FloorGeometry, **kwargs) -> Floorplan:
        """Build from a `FloorGeometry`; walls from `walls_from_geometry`.

        Keyword arguments go to the constructor: ``cell_m`` (wall-grid cell, m; default 2,
        enlarged so the grid has at most 10^6 cells), ``min_wall_m`` (0.3),
        ``room_wall_tol_m`` (0.1), ``raster_cell_m`` (0.5), ``source``.
        """
        return cls(
            g.walkable,
            walls_from_geometry(g),
            g.rooms,
            g.doors,
            g.obstacles,
            g.properties,
            **kwargs,
        )

    @classmethod
    def from_geojson(cls, path: str | Path, **kwargs) -> Floorplan:
        """Read a floorplan GeoJSON (`read_floorplan`) and build; raises `InputError`."""
        kwargs.setdefault("source", str(path))
        return cls.from_geometry(read_floorplan(path), **kwargs)

    def _room_wall_sets(self):
        if self._room_sets is not None:
            return self._room_sets
        n_rooms, m = len(self.rooms), self.walls.shape[0]
        member = np.zeros((n_rooms, m), np.bool_)
        if n_rooms and m:
            lines = self.wall_lines
            tree = shapely.STRtree(lines)
            # a wall merely crossing the boundary band (perpendicular) has <= 2 tol inside it
            need = max(self.min_wall_m, 2.5 * self.room_wall_tol_m)
            for r, (_, poly) in enumerate(self.rooms):
                band = poly.boundary.buffer(self.room_wall_tol_m)
                cand = tree.query(band, predicate="intersects")
                cand = cand[self.wall_ok[cand]]
                if cand.size:
                    inside = shapely.length(shapely.intersection(lines[cand], band))
                    member[r, cand[inside >= need]] = True
        counts = member.sum(axis=1)
        w = self.walls
        theta = np.arctan2(w[:, 3] - w[:, 1], w[:, 2] - w[:, 0]) % np.pi
        theta[theta >= np.pi] = 0.0
        rows, cols = np.nonzero(member)
        order = np.lexsort((theta[cols], rows))  # by room, then by direction angle
        cols = cols[order]
        self._room_sets = (
            readonly(member),
            readonly(np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)),
            readonly(cols.astype(np.int64)),
            readonly(np.ascontiguousarray(theta[cols])),
        )
        return self._room_sets

    @property
    def room_member(self) -> np.ndarray:
        """(n_rooms, m) bool: wall ``w`` is one of room ``r``'s walls (built on first use)."""
        return self._room_wall_sets()[0]

    @property
    def room_start(self) -> np.ndarray:
        """(n_rooms + 1,) int64: room ``r``'s walls are
        ``room_walls[room_start[r]:room_start[r + 1]]``."""
        return self._room_wall_sets()[1]

    @property
    def room_walls(self) -> np.ndarray:
        """(k,) int64 wall indices grouped by room (see `room_start`), by direction angle."""
        return self._room_wall_sets()[2]

    @property
    def room_angles(self) -> np.ndarray:
        """(k,) float64 direction angle (rad, mod pi, in [0, pi)) of each `room_walls` entry."""
        return self._room_wall_sets()[3]

    def kernel_args(self):
        """``(walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny)``: the wall
        grid for the njit kernels, e.g. ``crosses_kernel(x0, y0, x1, y1, *fp.kernel_args(),
        out)`` (`pfsurvey.floorplan.kernels`)."""
        return (
            self.walls,
            self.cell_start,
            self.cell_walls,
            self.cell_segs,
            self.grid_origin[0],
            self.grid_origin[1],
            self.cell_m,
            self.grid_shape[0],
            self.grid_shape[1],
        )

    def clearance_args(self):
        """``(clear, cx0, cy0, cres, cnx, cny, near_start, near_walls, near_h2)``: the
        clearance raster and near-wall lists (built on first use, ~20 ms for a 65 m x 25 m
        floor; `pfsurvey.floorplan.kernels.build_clearance`) for ``crosses_clear_kernel(x0,
        y0, x1, y1, *fp.kernel_args(), *fp.clearance_args(), out)``, exact `crosses` with
        early-outs."""
        if self._clearance is None:
            self._clearance = _k.build_clearance(self.kernel_args(), self.bounds)
            readonly(self._clearance[0])
        return self._clearance

    def parallel_args(self):
        """``(walls, wall_ok, room_start, room_walls, room_angles, room_member, cell_start,
        cell_walls, gx0, gy0, cell_m, nx, ny)`` for ``parallel_angle_kernel(x0, y0, x1, y1,
        room, *fp.parallel_args(), radius_m, room_radius_m, out)`` with ``room`` an int64
        array (`room_index` of the end points)."""
        return (
            self.walls,
            self.wall_ok,
            self.room_start,
            self.room_walls,
            self.room_angles,
            self.room_member,
            self.cell_start,
            self.cell_walls,
            self.grid_origin[0],
            self.grid_origin[1],
            self.cell_m,
            self.grid_shape[0],
            self.grid_shape[1],
        )

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_tree"] = state["_room_raster"] = state["_walk_raster"] = None
        state["_clearance"] = None
        return state

    def __repr__(self):
        return (
            f"Floorplan({self.walls.shape[0]} walls, {len(self.rooms)} rooms, "
            f"{len(self.doors)} doors, bounds={tuple(round(b, 2) for b in self.bounds)})"
        )

    # ------------------------------------------------------------------ wall crossing
    def crosses(self, x0, y0, x1, y1) -> np.ndarray:
        """Does each move ``(x0, y0) -> (x1, y1)`` intersect a wall (touching counts)?

        Exact (robust orientation predicates); agrees with shapely's ``intersects`` of the
        move segment and the wall segments (`crosses_shapely`). A zero-length move is a
        point. Moves may leave the floor's bounds. A move with a NaN or infinite coordinate
        counts as crossing, so that a filter drops the particle. ~35-40 ns a move for 16k
        short moves on ILC20 site1/F1 (benchmarks/results/floorplan.md) with the wall grid
        alone; the clearance raster's early-outs (`clearance_args`) bring PF2's moves on the
        simulated office from ~30 to ~17 ns (benchmarks/results/speed.md).

        In a numba-jitted loop call the kernel instead:
        ``kernels.crosses_kernel(x0, y0, x1, y1, *fp.kernel_args(), out)``.

        Parameters
        ----------
        x0, y0, x1, y1 : array_like, shape S, m

        Returns
        -------
        ndarray of bool, shape S
        """
        shape, (a, b, c, d) = as_1d(x0, y0, x1, y1)
        out = np.empty(a.shape[0], np.bool_)
        _k.crosses_clear_kernel(a, b, c, d, *self.kernel_args(), *self.clearance_args(), out)
        return out.reshape(shape)

    @property
    def wall_lines(self) -> np.ndarray:
        """The walls as an (m,) array of shapely LineStrings."""
        return shapely.linestrings(self.walls.reshape(-1, 2, 2))

    def crosses_shapely(self, x0, y0, x1, y1) -> np.ndarray:
        """`crosses` computed by shapely (an STRtree of wall LineStrings): the test oracle."""
        shape, (a, b, c, d) = as_1d(x0, y0, x1, y1)
        if self._tree is None:
            self._tree = shapely.STRtree(self.wall_lines)
        pts = (a == c) & (b == d)
        geoms = np.empty(a.shape[0], dtype=object)
        if (~pts).any():
            geoms[~pts] = shapely.linestrings(np.stack([np.c_[a, b], np.c_[c, d]], axis=1)[~pts])
        if pts.any():
            geoms[pts] = shapely.points(a[pts], b[pts])
        out = np.zeros(a.shape[0], np.bool_)
        if self.walls.shape[0]:
            idx = self._tree.query(geoms, predicate="intersects")
            out[idx[0]] = True
        return out.reshape(shape)

    # ------------------------------------------------------------------ rooms, walkable
    def room_index(self, x, y) -> np.ndarray:
        """Index into `room_names` of the room holding each point, -1 outside every room.

        A point on a room's boundary is in it (shapely ``intersects``); where rooms overlap
        the first listed wins. Exact: a raster (``raster_cell_m``, built on first use) answers
        for cells certainly inside one room or outside all, shapely ``intersects_xy`` (bbox
        prefiltered) for points in cells a room boundary may touch.

        Parameters
        ----------
        x, y : array_like, shape S, m

        Returns
        -------
        ndarray of int32, shape S
        """
        shape, (a, b) = as_1d(x, y)
        if not self.rooms:
            return np.full(shape, -1, np.int32)
        if self._room_raster is None:
            self._room_raster = LabelRaster(
                [p for _, p in self.rooms], self.bounds, self.raster_cell_m
            )
        return self._room_raster.lookup(a, b).reshape(shape)

    def room_of(self, x, y) -> np.ndarray:
        """Room name (str) holding each point, or None outside every room; object array."""
        idx = self.room_index(x, y)
        names = np.array(list(self.room_names) + [None], dtype=object)
        return names[idx]

    def contains(self, x, y) -> np.ndarray:
        """Is each point in the walkable area (boundary included)? Exact, as `room_index`.

        Returns
        -------
        ndarray of bool, shape S
        """
        shape, (a, b) = as_1d(x, y)
        if self._walk_raster is None:
            self._walk_raster = LabelRaster([self.walkable], self.bounds, self.raster_cell_m)
        return (self._walk_raster.lookup(a, b) == 0).reshape(shape)

    def start_problem(self, x: float, y: float, radius_m: float) -> str | None:
        """Why a surveyor's start at (x, y) cannot be used, or None when it can.

        The start must lie inside the floor outline (the walkable area with its holes
        filled) and have walkable space within ``radius_m`` (the initial cloud's radius):
        a start inside a wall or an obstacle with free space that close is kept, as the
        filter's initial cloud then reaches it.
        """
        from shapely.geometry import Point, Polygon

        if not (math.isfinite(x) and math.isfinite(y)):
            return f"start ({x}, {y}) is not finite"
        polys = getattr(self.walkable, "geoms", [self.walkable])
        pt = Point(x, y)
        if not any(Polygon(p.exterior).covers(pt) for p in polys):
            b = self.bounds
            return (
                f"start ({x:.2f}, {y:.2f}) m is outside the floor outline "
                f"(x {b[0]:.1f}..{b[2]:.1f}, y {b[1]:.1f}..{b[3]:.1f} m)"
            )
        if self.walkable.distance(pt) > max(float(radius_m), 0.0):
            return (
                f"start ({x:.2f}, {y:.2f}) m is inside a wall or obstacle with no free "
                f"space within the initial radius ({radius_m:g} m)"
            )
        return None

    def nearest_wall_distance(self, x, y) -> np.ndarray:
        """Distance (m) from each point to the nearest wall segment (inf without walls).

        Parameters
        ----------
        x, y : array_like, shape S, m

        Returns
        -------
        ndarray of float64, shape S, m
        """
        shape, (a, b) = as_1d(x, y)
        out = np.empty(a.shape[0])
        _k.nearest_wall_kernel(a, b, *self.kernel_args(), out)
        return out.reshape(shape)

    # ------------------------------------------------------------------ straight-line weight
    def parallel_angle(
        self, x0, y0, x1, y1, radius_m: float = 5.0, room_radius_m: float = math.inf, room=None
    ) -> np.ndarray:
        """Acute angle between each move and the candidate wall closest to parallel to it.

        PF2's straight-line weight (paper, PF2 step 3): "find the room/area wall that is
        closest to parallel to the step direction"; alpha in [0, pi/2] rad. Our reading of
        the candidates, for the room holding the move's END point:

        * the room's walls (walls with at least ``max(min_wall_m, 2.5 * room_wall_tol_m)``
          of their length within ``room_wall_tol_m`` of its boundary; built on first use),
          restricted to those within ``room_radius_m`` of the end point when that is finite
          (advisable for very large areas such as ILC20's mall floors, where some wall of
          the area is almost always parallel to any move);
        * where the end point is in no room, or its room gives no candidate: all walls
          within ``radius_m`` of the end point.

        Walls shorter than ``min_wall_m`` (door jambs) never count. Cost: ~120 ns a move with
        ``room_radius_m=inf`` (binary search over the room's wall directions), a grid disc
        search otherwise (~0.2-0.5 us for a 10 m radius on ILC20 site1/F1).

        Parameters
        ----------
        x0, y0, x1, y1 : array_like, shape S, m
        radius_m : float
        room_radius_m : float
        room : array_like of int, shape S, optional
            Precomputed `room_index` of the end points.

        Returns
        -------
        ndarray of float64, shape S, rad
            NaN where there is no candidate wall or the move has zero length: the caller
            treats NaN as "no constraint" (weight factor 1).
        """
        shape, (a, b, c, d) = as_1d(x0, y0, x1, y1)
        if room is None:
            rid = self.room_index(c, d).astype(np.int64)
        else:
            rid = np.ascontiguousarray(
                np.broadcast_to(np.asarray(room, np.int64), shape).reshape(-1)
            )
        out = np.empty(a.shape[0])
        _k.parallel_angle_kernel(
            a, b, c, d, rid, *self.parallel_args(), float(radius_m), float(room_radius_m), out
        )
        return out.reshape(shape)


def wall_free(fp: Floorplan, tol_m: float = 1e-6) -> bool:
    """Whether no wall can stop a walk inside the floor: the walkable area is convex and
    every wall lies on its outline (import-gsd ``--no-floorplan``'s bounding box, a plan not
    drawn yet). A walk there is positioned by its taps alone.

    Parameters
    ----------
    fp : Floorplan
    tol_m : float, m
        How far a wall's end points may lie from the outline, and the convex hull's area may
        exceed the walkable area's (in m^2).

    Examples
    --------
    >>> import shapely
    >>> open_box = shapely.box(0.0, 0.0, 10.0, 5.0)
    >>> wall_free(Floorplan.from_geometry(FloorGeometry(open_box, (), (), (), (), {})))
    True
    """
    area = getattr(fp, "walkable", None)
    if area is None:  # a stand-in without geometry (tests): walls assumed
        return False
    if area.convex_hull.area - area.area > tol_m:
        return False
    if len(fp.walls) == 0:
        return True
    ends = shapely.points(np.asarray(fp.walls, np.float64).reshape(-1, 2))
    return bool((shapely.distance(ends, area.boundary) <= tol_m).all())
