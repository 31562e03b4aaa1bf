"""Synthetic office floors: rooms, corridors, doors, an open-plan area and furniture.

Layouts (all coordinates metres, x east, y north, origin at the bottom-left corner):

``office``
    L-shaped floor: a wing with a long main corridor and a row of rooms on each side,
    joined at its east end to a full-height open-plan area with round tables. Bounding
    box 62-70 m x 25-27 m, about 20 rooms of 3.6-6 m x 6-7.5 m.
``loop``
    Rectangular floor: a loop corridor round a core of two back-to-back room rows, outer
    room rows north and south, and an open-plan area at the east end reached from both
    long corridors. 62-70 m x about 25.5 m, about 30 rooms of 4-7 m (core rooms 3.8-4.5 m deep).
``small``
    The ``office`` plan shrunk for demos and tests: 40 m x 18 m, about 12 rooms. It does
    NOT meet the 60 m x 25 m floor size of issue 3; use it only where speed matters.

The building-wide outline (`make_outline`) is shared by all floors so that floors stack;
partitions, doors and furniture are drawn per floor (`make_floor`), so floors differ.
Walls have zero thickness; doors are 0.9 m gaps in them. Furniture is not part of the
floorplan written to disk but the surveyor avoids it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import LineString, MultiLineString, Polygon, box

from pfsurvey.config.sim import SimConfig
from pfsurvey.sim.geometry import segments_from_lines

__all__ = ["LAYOUTS", "Room", "Door", "FloorLayout", "make_outline", "make_floor", "partition"]

LAYOUTS = ("office", "loop", "small")
DOOR_WIDTH_M = 0.9


@dataclass(frozen=True)
class Room:
    """A named area: kind ``room``, ``corridor`` or ``open``."""

    name: str
    kind: str
    polygon: Polygon


@dataclass(frozen=True)
class Door:
    """A 0.9 m door in a horizontal wall between ``room`` and ``other``.

    Attributes
    ----------
    centre : (2,) float, m
    normal : (2,) float
        Unit vector pointing from the corridor into the room.
    """

    room: str
    other: str
    centre: np.ndarray
    normal: np.ndarray

    @property
    def line(self) -> LineString:
        t = np.array([-self.normal[1], self.normal[0]]) * DOOR_WIDTH_M / 2
        return LineString([tuple(self.centre - t), tuple(self.centre + t)])


@dataclass(frozen=True)
class FloorLayout:
    """Geometry of one simulated floor plus what the surveyor planner needs.

    Attributes
    ----------
    walls : (n, 4) float, m
        Wall segments x0, y0, x1, y1 (door gaps removed).
    furniture : (k, 3) float, m
        Round tables cx, cy, radius (not in the written floorplan).
    centreline : (p, 2) float, m
        Corridor centreline nodes for the navigation graph.
    open_rows : tuple of (q_i, 2) arrays
        Open-plan grid nodes, one array per row (sorted by x), rows sorted by y.
    portals : (r, 2) float
        Centres of wall-less openings between corridor and open plan.
    centre : (2,) float
        Centre the surveyor's tour goes round (corridor centre).
    """

    layout: str
    floor: str
    width_m: float
    height_m: float
    walkable: Polygon
    walls: np.ndarray
    rooms: tuple[Room, ...]
    doors: tuple[Door, ...]
    furniture: np.ndarray
    centreline: np.ndarray
    open_rows: tuple[np.ndarray, ...]
    portals: np.ndarray
    centre: np.ndarray
    extra: dict = field(default_factory=dict)

    @property
    def room_names(self) -> list[str]:
        return [r.name for r in self.rooms if r.kind == "room"]

    def room(self, name: str) -> Room:
        for r in self.rooms:
            if r.name == name:
                return r
        raise KeyError(name)

    def wall_geometry(self) -> MultiLineString:
        return MultiLineString([[(a, b), (c, d)] for a, b, c, d in self.walls])

    def furniture_polygons(self) -> list[Polygon]:
        return [shapely.Point(cx, cy).buffer(r, quad_segs=16) for cx, cy, r in self.furniture]

    def room_of(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Name of the area holding each point (``""`` where none, e.g. exactly on a wall)."""
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        out = np.full(x.shape, "", dtype=object)
        free = np.ones(x.shape, bool)
        for r in self.rooms:
            minx, miny, maxx, maxy = r.polygon.bounds
            cand = free & (x >= minx) & (x <= maxx) & (y >= miny) & (y <= maxy)
            if not cand.any():
                continue
            idx = np.flatnonzero(cand)
            inside = shapely.contains_xy(r.polygon, x[idx], y[idx])
            out[idx[inside]] = r.name
            free[idx[inside]] = False
        return out


def partition(
    length: float,
    rng: np.random.Generator,
    wmin: float = 3.6,
    wmax: float = 6.0,
    target: float = 4.8,
) -> np.ndarray:
    """Random room widths in [wmin, wmax] summing to ``length`` (m)."""
    n = max(1, int(round(length / target)))
    n = min(max(n, int(np.ceil(length / wmax))), int(np.floor(length / wmin)))
    for _ in range(200):
        w = wmin + (length - wmin * n) * rng.dirichlet(np.full(n, 4.0))
        if w.max() <= wmax:
            return w
    return np.full(n, length / n)


def make_outline(layout: str, rng: np.random.Generator) -> dict:
    """Building-wide dimensions of a layout (shared by every floor), m."""
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; known: {', '.join(LAYOUTS)}")
    if layout == "office":
        W = rng.uniform(62.0, 70.0)
        d = dict(
            W=W,
            Xo=W - rng.uniform(14.0, 18.0),
            ds=rng.uniform(6.5, 7.5),
            cw=rng.uniform(2.0, 2.4),
            dn=rng.uniform(6.0, 7.5),
            H=rng.uniform(25.0, 27.0),
        )
    elif layout == "small":
        d = dict(W=40.0, Xo=28.0, ds=6.0, cw=2.2, dn=5.5, H=18.0)
    else:
        W = rng.uniform(62.0, 70.0)
        d = dict(
            W=W,
            Xo=W - rng.uniform(12.0, 16.0),
            ds=rng.uniform(6.0, 7.0),
            cw=rng.uniform(2.0, 2.4),
            c1=rng.uniform(3.8, 4.5),
            c2=rng.uniform(3.8, 4.5),
            dn=rng.uniform(6.0, 7.0),
        )
        d["H"] = d["ds"] + 2 * d["cw"] + d["c1"] + d["c2"] + d["dn"]
    return {**d, "layout": layout}


def _row(
    x0: float,
    x1: float,
    y0: float,
    y1: float,
    door_y: float,
    normal_y: float,
    other: str,
    names: list[str],
    rng: np.random.Generator,
    wide: bool = False,
):
    rooms, doors = [], []
    widths = partition(x1 - x0, rng, 4.0, 7.0, 5.6) if wide else partition(x1 - x0, rng)
    edges = x0 + np.concatenate([[0.0], np.cumsum(widths)])
    edges[-1] = x1
    for a, b in zip(edges[:-1], edges[1:]):
        name = names.pop(0)
        rooms.append(Room(name, "room", box(a, y0, b, y1)))
        xd = rng.uniform(a + 0.8, b - 0.8)
        doors.append(Door(name, other, np.array([xd, door_y]), np.array([0.0, normal_y])))
    return rooms, doors


def _grid(x0: float, x1: float, y0: float, y1: float, spacing: float = 2.5, inset: float = 1.25):
    nx = max(2, int(round((x1 - x0 - 2 * inset) / spacing)) + 1)
    ny = max(2, int(round((y1 - y0 - 2 * inset) / spacing)) + 1)
    return np.linspace(x0 + inset, x1 - inset, nx), np.linspace(y0 + inset, y1 - inset, ny)


def _sample_polyline(
    pts: np.ndarray, spacing: float, extra: np.ndarray | None = None
) -> np.ndarray:
    """Points along a polyline at most ``spacing`` apart, plus its vertices."""
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:]):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / spacing)))
        t = np.linspace(0, 1, n + 1)[1:, None]
        out.append(a + t * (b - a))
    res = np.vstack(out)
    if extra is not None and len(extra):
        res = np.vstack([res, extra])
    return res


def make_floor(
    outline: dict,
    floor_index: int,
    floor_id: str,
    rng: np.random.Generator,
    cfg: SimConfig | None = None,
) -> FloorLayout:
    """Draw one floor's partitions, doors and furniture inside a building outline.

    Parameters
    ----------
    outline : dict
        From `make_outline`.
    floor_index : int
        0-based; room names are ``R<floor_index+1><nn>``.
    floor_id : str
    rng : np.random.Generator
    cfg : SimConfig, optional
    """
    cfg = cfg or SimConfig()
    lay = outline["layout"]
    names = [f"R{floor_index + 1}{k:02d}" for k in range(1, 100)]
    W, H, Xo, ds, cw = outline["W"], outline["H"], outline["Xo"], outline["ds"], outline["cw"]
    rooms: list[Room] = []
    doors: list[Door] = []
    openings: list[Polygon] = []
    portals = []
    if lay in ("office", "small"):
        dn = outline["dn"]
        yc = ds + cw / 2
        r, d = _row(0.0, Xo, 0.0, ds, ds, -1.0, "corridor", names, rng)
        rooms += r
        doors += d
        r, d = _row(0.0, Xo, ds + cw, ds + cw + dn, ds + cw, 1.0, "corridor", names, rng)
        rooms += r
        doors += d
        corridor = box(0.0, ds, Xo, ds + cw)
        rooms.append(Room("corridor", "corridor", corridor))
        openings.append(box(Xo - 0.01, ds, Xo + 0.01, ds + cw))
        portals.append((Xo, yc))
        line = np.array([[1.0, yc], [Xo - 0.6, yc]])
        centre = np.array([Xo / 2, yc])
    else:
        c1, c2, dn = outline["c1"], outline["c2"], outline["dn"]
        yS0, yS1 = ds, ds + cw
        yN0 = yS1 + c1 + c2
        yN1 = yN0 + cw
        r, d = _row(0.0, Xo, 0.0, ds, yS0, -1.0, "corridor", names, rng, True)
        rooms += r
        doors += d
        r, d = _row(cw, Xo - cw, yS1, yS1 + c1, yS1, 1.0, "corridor", names, rng, True)
        rooms += r
        doors += d
        r, d = _row(cw, Xo - cw, yS1 + c1, yN0, yN0, -1.0, "corridor", names, rng, True)
        rooms += r
        doors += d
        r, d = _row(0.0, Xo, yN1, H, yN1, 1.0, "corridor", names, rng, True)
        rooms += r
        doors += d
        ring = box(0.0, yS0, Xo, yN1).difference(box(cw, yS1, Xo - cw, yN0))
        rooms.append(Room("corridor", "corridor", ring))
        openings += [box(Xo - 0.01, yS0, Xo + 0.01, yS1), box(Xo - 0.01, yN0, Xo + 0.01, yN1)]
        portals += [(Xo, (yS0 + yS1) / 2), (Xo, (yN0 + yN1) / 2)]
        h = cw / 2
        line = np.array(
            [[h, yS0 + h], [Xo - h, yS0 + h], [Xo - h, yN1 - h], [h, yN1 - h], [h, yS0 + h]]
        )
        centre = np.array([Xo / 2, (yS0 + yN1) / 2])
    open_poly = box(Xo, 0.0, W, H)
    rooms.append(Room("open_plan", "open", open_poly))

    # corridor nodes: the centreline plus each door's projection onto it
    proj = []
    cl = LineString(line)
    for dr in doors:
        p = cl.interpolate(cl.project(shapely.Point(*dr.centre)))
        proj.append((p.x, p.y))
    centreline = _sample_polyline(line, 2.0, np.array(proj))

    gx, gy = _grid(Xo, W, 0.0, H)
    open_rows = tuple(np.column_stack([gx, np.full_like(gx, yy)]) for yy in gy)
    furniture = np.zeros((0, 3))
    if cfg.furniture:
        cx, cy = np.meshgrid((gx[:-1] + gx[1:]) / 2, (gy[:-1] + gy[1:]) / 2)
        cells = np.column_stack([cx.ravel(), cy.ravel()])
        por = np.asarray(portals)
        far = (
            np.min(
                np.hypot(cells[:, None, 0] - por[None, :, 0], cells[:, None, 1] - por[None, :, 1]),
                axis=1,
            )
            > 2.5
        )
        pick = far & (rng.random(len(cells)) < cfg.furniture_share)
        radius = rng.uniform(0.45, 0.6, size=len(cells))
        furniture = np.column_stack([cells[pick], radius[pick]])

    walkable = shapely.unary_union([r.polygon for r in rooms])
    walkable = shapely.normalize(shapely.make_valid(walkable.buffer(0)))
    lines = shapely.unary_union([r.polygon.boundary for r in rooms])
    gaps = [dr.line.buffer(0.01, cap_style="flat") for dr in doors] + openings
    wall_geom = lines.difference(shapely.unary_union(gaps))
    walls = segments_from_lines(
        shapely.line_merge(wall_geom) if wall_geom.geom_type != "LineString" else wall_geom
    )
    walls = np.round(walls, 6)
    return FloorLayout(
        layout=lay,
        floor=floor_id,
        width_m=float(W),
        height_m=float(H),
        walkable=walkable,
        walls=walls,
        rooms=tuple(rooms),
        doors=tuple(doors),
        furniture=furniture,
        centreline=centreline,
        open_rows=open_rows,
        portals=np.asarray(portals, float),
        centre=centre,
        extra={"outline": {k: v for k, v in outline.items() if k != "layout"}},
    )
