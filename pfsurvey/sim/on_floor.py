"""Simulate surveyor walks on the floors of an existing building (``simulate --on``).

The floors come from another building directory (imported from IMDF, an image or ILC20, or
simulated): its ``floors/<F>/floorplan.geojson`` is read as `pfsurvey.floorplan.model.
Floorplan` geometry and turned into a `pfsurvey.sim.layout.FloorLayout` (no furniture,
rooms as they are). Sensors, WiFi, the magnetic field and the manual survey are then drawn
as for a simulated office (`pfsurvey.sim.build`); only the route differs.

The route runs on the **walkable skeleton** (`skeleton_graph`): the floor is rasterised
(``on_cell_m``), every wall drawn into the raster, the free space's medial axis found by
`skimage.morphology.skeletonize` and its clearance by `scipy.ndimage.distance_transform_edt`;
skeleton cells with at least ``on_min_clearance_m`` to the nearest wall are the nodes, joined
to their 8 neighbours. Doors are gaps in walls, so the skeleton passes through them: a floor
with rooms is walked room to room (each room's most open skeleton cell is a stop, visited in
nearest-first order by path length), a floor of one walkable area (ILC20's) gets corridor
walks through stops spread ``on_stop_spacing_m`` apart along the skeleton. Walk ``k`` of a
floor starts at another stop and runs the tour the other way round from walk ``k - 1``.

The polyline is simplified (Douglas-Peucker, ``on_simplify_m``) only where the chord keeps
clear of the walls; vertices with less than ``on_wide_clearance_m`` of clearance are marked
as doors, so that `pfsurvey.sim.surveyor.walk_route` puts no sideways drift and only tight
corner rounding there. Every walk is checked against the floorplan's crossing test
(`Floorplan.crosses`) before it is written; one that crosses a wall is an error.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from pfsurvey.config.sim import SimConfig
from pfsurvey.errors import InputError
from pfsurvey.floorplan.geojson import FloorGeometry, read_floorplan
from pfsurvey.floorplan.model import Floorplan
from pfsurvey.floorplan.raster import walls_from_geometry
from pfsurvey.sim.layout import FloorLayout, Room
from pfsurvey.sim.surveyor import Route

__all__ = [
    "SkeletonGraph",
    "SkeletonPlanner",
    "crossings",
    "layout_from_geometry",
    "make_floors_on",
    "plan_skeleton_route",
    "read_floors",
    "skeleton_graph",
]


@dataclass(frozen=True)
class SkeletonGraph:
    """The walkable skeleton as a graph.

    Attributes
    ----------
    nodes : (n, 2) float, m
    clearance : (n,) float, m
        Distance from each node to the nearest wall or edge of the walkable area.
    graph : scipy.sparse.csr_matrix, (n, n)
        Edge lengths, m (8-neighbour cells; the largest connected component only).
    stops : (s,) int
        Node indices the tour visits.
    stop_rooms : tuple of str
        The room of each stop ("" for a corridor stop).
    """

    nodes: np.ndarray
    clearance: np.ndarray
    graph: object
    stops: np.ndarray
    stop_rooms: tuple[str, ...]


def layout_from_geometry(g: FloorGeometry, floor: str) -> FloorLayout:
    """A `FloorLayout` of a floor read from a floorplan (no furniture, no doors list: the
    skeleton finds the door gaps)."""
    walls = walls_from_geometry(g)
    rooms = tuple(Room(name, "room", poly) for name, poly in g.rooms)
    if not rooms:
        polys = list(g.walkable.geoms) if hasattr(g.walkable, "geoms") else [g.walkable]
        rooms = tuple(
            Room("floor" if len(polys) == 1 else f"area{i}", "open", p) for i, p in enumerate(polys)
        )
    minx, miny, maxx, maxy = g.walkable.bounds
    c = g.walkable.representative_point()
    return FloorLayout(
        layout="on",
        floor=floor,
        width_m=float(maxx),
        height_m=float(maxy),
        walkable=g.walkable,
        walls=np.ascontiguousarray(walls, dtype=float),
        rooms=rooms,
        doors=(),
        furniture=np.zeros((0, 3)),
        centreline=np.zeros((0, 2)),
        open_rows=(),
        portals=np.zeros((0, 2)),
        centre=np.array([c.x, c.y]),
        extra={"source": str(g.properties.get("source", ""))},
    )


def _free_raster(lay: FloorLayout, cell: float):
    minx, miny, maxx, maxy = lay.walkable.bounds
    x0, y0 = minx - cell, miny - cell
    nx = int(np.ceil((maxx - x0) / cell)) + 2
    ny = int(np.ceil((maxy - y0) / cell)) + 2
    xs = x0 + (np.arange(nx) + 0.5) * cell
    ys = y0 + (np.arange(ny) + 0.5) * cell
    X, Y = np.meshgrid(xs, ys)
    free = shapely.contains_xy(lay.walkable, X, Y)
    w = lay.walls
    if len(w):
        # every wall drawn into the raster: points at most a quarter cell apart
        lengths = np.hypot(w[:, 2] - w[:, 0], w[:, 3] - w[:, 1])
        n = np.maximum(2, np.ceil(lengths / (cell / 4)).astype(int) + 1)
        seg = np.repeat(np.arange(len(w)), n)
        t = np.concatenate([np.linspace(0, 1, k) for k in n])
        px = w[seg, 0] + t * (w[seg, 2] - w[seg, 0])
        py = w[seg, 1] + t * (w[seg, 3] - w[seg, 1])
        ix = np.clip(((px - x0) / cell).astype(int), 0, nx - 1)
        iy = np.clip(((py - y0) / cell).astype(int), 0, ny - 1)
        free[iy, ix] = False
    return free, x0, y0


def skeleton_graph(lay: FloorLayout, cfg: SimConfig, rng: np.random.Generator) -> SkeletonGraph:
    """The walkable skeleton of ``lay`` and the tour's stops (see the module docstring).

    Raises
    ------
    ValueError
        When no skeleton cell has ``cfg.on_min_clearance_m`` of clearance (a floor too narrow
        to walk).
    """
    from skimage.morphology import skeletonize

    cell = cfg.on_cell_m
    free, x0, y0 = _free_raster(lay, cell)
    clear = ndimage.distance_transform_edt(free) * cell
    skel = skeletonize(free) & (clear >= cfg.on_min_clearance_m)
    iy, ix = np.nonzero(skel)
    if len(iy) < 2:
        raise ValueError(
            f"floor {lay.floor}: no walkable skeleton with {cfg.on_min_clearance_m:g} m of "
            "clearance (a floor too narrow to walk)"
        )
    index = -np.ones(skel.shape, np.int64)
    index[iy, ix] = np.arange(len(iy))
    rows, cols, wts = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        jy, jx = iy + dy, ix + dx
        ok = (jy < skel.shape[0]) & (jx >= 0) & (jx < skel.shape[1])
        a = np.flatnonzero(ok)
        b = index[jy[a], jx[a]]
        keep = b >= 0
        rows.append(a[keep])
        cols.append(b[keep])
        wts.append(np.full(int(keep.sum()), cell * np.hypot(dx, dy)))
    r, c, wt = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
    n = len(iy)
    g = coo_matrix((np.r_[wt, wt], (np.r_[r, c], np.r_[c, r])), shape=(n, n)).tocsr()
    ncomp, labels = connected_components(g, directed=False)
    big = np.argmax(np.bincount(labels))
    keep_idx = np.flatnonzero(labels == big)
    g = g[keep_idx][:, keep_idx]
    nodes = np.column_stack([x0 + (ix[keep_idx] + 0.5) * cell, y0 + (iy[keep_idx] + 0.5) * cell])
    clearance = clear[iy[keep_idx], ix[keep_idx]]
    room_of = lay.room_of(nodes[:, 0], nodes[:, 1])
    stops: list[int] = []
    stop_rooms: list[str] = []
    real_rooms = [r for r in lay.rooms if r.kind == "room"]
    if len(real_rooms) > 1:
        for room in real_rooms:
            inside = np.flatnonzero(room_of == room.name)
            if len(inside):
                stops.append(int(inside[np.argmax(clearance[inside])]))
                stop_rooms.append(room.name)
    if len(stops) < 2:
        # corridor stops: farthest-point sampling of the skeleton, on_stop_spacing_m apart
        stops, stop_rooms = [], []
        first = int(rng.integers(len(nodes)))
        d = np.hypot(*(nodes - nodes[first]).T)
        stops.append(first)
        while True:
            j = int(np.argmax(d))
            if d[j] < cfg.on_stop_spacing_m:
                break
            stops.append(j)
            d = np.minimum(d, np.hypot(*(nodes - nodes[j]).T))
        stop_rooms = [""] * len(stops)
    return SkeletonGraph(
        nodes=nodes,
        clearance=clearance,
        graph=g,
        stops=np.asarray(stops, dtype=np.int64),
        stop_rooms=tuple(stop_rooms),
    )


def _tour(sg: SkeletonGraph, start: int) -> list[int]:
    """Stops in nearest-first order (by path length) from stop ``start``."""
    order = [start]
    left = set(range(len(sg.stops))) - {start}
    cur = start
    while left:
        dist = dijkstra(sg.graph, indices=int(sg.stops[cur]))
        cand = sorted(left, key=lambda s: dist[sg.stops[s]])
        cur = cand[0]
        order.append(cur)
        left.discard(cur)
    return order


def _path(sg: SkeletonGraph, a: int, b: int) -> np.ndarray:
    _, pred = dijkstra(sg.graph, indices=int(a), return_predecessors=True)
    out = [int(b)]
    while out[-1] != a:
        k = int(pred[out[-1]])
        if k < 0:
            raise ValueError("skeleton nodes not connected")
        out.append(k)
    return np.asarray(out[::-1])


def _simplify(idx: np.ndarray, sg: SkeletonGraph, walls, cfg: SimConfig) -> list[int]:
    """Douglas-Peucker on the node path ``idx``, a chord accepted only where it keeps clear
    of the walls (its distance to them at least the wide or the narrow clearance)."""
    pts = sg.nodes[idx]
    keep = np.zeros(len(idx), bool)
    keep[[0, -1]] = True
    stack = [(0, len(idx) - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        a, b = pts[i], pts[j]
        ab = b - a
        L = float(np.hypot(*ab))
        seg = pts[i + 1 : j]
        if L < 1e-9:
            dev = np.hypot(*(seg - a).T)
        else:
            dev = np.abs(ab[0] * (seg[:, 1] - a[1]) - ab[1] * (seg[:, 0] - a[0])) / L
        k = int(np.argmax(dev))
        ok = dev[k] <= cfg.on_simplify_m
        if ok:
            need = min(cfg.on_wide_clearance_m, float(sg.clearance[idx[i : j + 1]].min())) - 0.05
            chord = shapely.LineString([tuple(a), tuple(b)])
            ok = walls is None or shapely.distance(chord, walls) >= need
        if not ok:
            m = i + 1 + k
            keep[m] = True
            stack += [(i, m), (m, j)]
    return [int(v) for v in idx[keep]]


def plan_skeleton_route(
    sg: SkeletonGraph,
    lay: FloorLayout,
    walk_index: int,
    n_walks: int,
    length_m: float,
    cfg: SimConfig,
) -> Route:
    """A tour of the stops at least ``length_m`` long (laps repeat, alternating direction).

    Walk ``walk_index`` starts at stop ``walk_index * s // n_walks`` and runs the
    nearest-first tour forwards for even, backwards for odd walk indices.
    """
    s = len(sg.stops)
    start = (walk_index * s) // max(n_walks, 1)
    order = _tour(sg, start % s)
    if walk_index % 2:
        order = [order[0]] + order[1:][::-1]
    walls = (
        shapely.MultiLineString(lay.walls.reshape(-1, 2, 2).tolist()) if len(lay.walls) else None
    )
    pts = [sg.nodes[sg.stops[order[0]]]]
    door = [bool(sg.clearance[sg.stops[order[0]]] < cfg.on_wide_clearance_m)]
    total = 0.0
    lap = 0
    seq = order
    while total < length_m:
        for a, b in zip(seq[:-1], seq[1:]):
            idx = _path(sg, int(sg.stops[a]), int(sg.stops[b]))
            kept = _simplify(idx, sg, walls, cfg)
            # narrow stretches: vertices at most 0.5 m apart, all marked as doors
            for u, v in zip(kept[:-1], kept[1:]):
                p, q = sg.nodes[u], sg.nodes[v]
                narrow = min(sg.clearance[u], sg.clearance[v]) < cfg.on_wide_clearance_m
                n_sub = int(np.ceil(np.hypot(*(q - p)) / 0.5)) if narrow else 1
                for t in np.linspace(0, 1, n_sub + 1)[1:]:
                    pts.append(p + t * (q - p))
                    door.append(bool(narrow or sg.clearance[v] < cfg.on_wide_clearance_m))
                total += float(np.hypot(*(q - p)))
            if total >= length_m:
                break
        lap += 1
        seq = seq[::-1] if lap % 2 else seq
        if lap > 1000:
            raise ValueError(f"floor {lay.floor}: the skeleton tour is too short to walk")
    pts_a = np.asarray(pts)
    keep = np.r_[True, np.hypot(*np.diff(pts_a, axis=0).T) > 1e-6]
    return Route(pts=pts_a[keep], door=np.asarray(door)[keep], pause_s=np.zeros(int(keep.sum())))


def read_floors(src: str | Path, floors: list[str] | None = None):
    """The floor ids and `FloorGeometry` of the building at ``src`` (all floors or ``floors``).

    Raises
    ------
    InputError
        For a floor the building does not have.
    """
    from pfsurvey.io.building import floor_dir, read_building

    meta = read_building(src)
    want = list(meta.floors) if not floors else list(floors)
    for f in want:
        if f not in meta.floors:
            raise InputError(
                Path(src) / "building.toml",
                f"no floor {f!r} (the building has {', '.join(meta.floors)})",
            )
    return meta, [(f, read_floorplan(floor_dir(src, f) / "floorplan.geojson")) for f in want]


def crossings(fp: Floorplan, xy: np.ndarray) -> int:
    """How many consecutive moves of the path ``xy`` (n, 2) cross a wall of ``fp``."""
    if len(xy) < 2:
        return 0
    return int(fp.crosses(xy[:-1, 0], xy[:-1, 1], xy[1:, 0], xy[1:, 1]).sum())


class SkeletonPlanner:
    """The route planner `pfsurvey.sim.build.SimFloor` calls for a floor simulated ``--on``
    another building: routes by `plan_skeleton_route`, walks checked by `crossings`."""

    def __init__(self, sg: SkeletonGraph, lay: FloorLayout, fp: Floorplan, cfg: SimConfig):
        self.sg, self.lay, self.fp, self.cfg = sg, lay, fp, cfg

    def route(self, walk_index: int, n_walks: int, length_m: float) -> Route:
        return plan_skeleton_route(self.sg, self.lay, walk_index, n_walks, length_m, self.cfg)

    def check(self, xy: np.ndarray, walk_index: int) -> None:
        """Raise `RuntimeError` when the walk ``xy`` (n, 2) crosses a wall of the floor."""
        n = crossings(self.fp, xy)
        if n:
            raise RuntimeError(
                f"floor {self.lay.floor}: simulated walk {walk_index + 1} crosses a wall "
                f"{n} times (a planner bug)"
            )


def make_floors_on(src: str | Path, floors: list[str] | None, seed: int, cfg: SimConfig):
    """The `SimFloor` of each floor of the building at ``src`` (all, or ``floors``).

    Magnetic north is the source building's ``north_deg`` where it has one, else drawn
    from the seed as for an office.

    Returns
    -------
    building_id : str
        ``sim-on-<source id>-<seed>``.
    floors : list of SimFloor
    """
    from pfsurvey.sim.magnetic import draw_magnetic_map
    from pfsurvey.sim.streams import SimFloor, stream

    meta, geoms = read_floors(src, floors)
    drawn_north = float(stream(seed, "north").uniform(0, 2 * np.pi))
    out = []
    for fi, (fid, g) in enumerate(geoms):
        lay = layout_from_geometry(g, fid)
        lay.extra["doors"] = list(g.doors)
        lay.extra["properties"] = {
            "sim_on": f"{meta.id}/{fid}",
            "floor_source": lay.extra["source"],
        }
        north_deg = meta.north_of(fid)
        north = drawn_north if north_deg is None else float(np.radians(north_deg))
        sg = skeleton_graph(lay, cfg, stream(seed, "route", fi, 0))
        fp = Floorplan.from_geometry(g)
        mag = draw_magnetic_map(
            stream(seed, "mag", fi),
            north,
            cfg,
            (lay.width_m, lay.height_m),
            stream(seed, "dipoles", fi),
        )
        out.append(SimFloor(lay, None, mag, fi, north, planner=SkeletonPlanner(sg, lay, fp, cfg)))  # type: ignore[arg-type]
    return f"sim-on-{meta.id}-{int(seed)}", out
