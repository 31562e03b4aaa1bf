"""Array helpers of `pfsurvey.floorplan.model.Floorplan`: rings, wall segments, label rasters.

Polygon rings and wall segments as ``(m, 4)`` float64 arrays ``x0, y0, x1, y1`` (m),
broadcasting of query coordinates, and `LabelRaster`, the exact point -> polygon lookup
behind ``room_index`` and ``contains``."""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import MultiLineString, MultiPolygon

from pfsurvey.floorplan import kernels as _k
from pfsurvey.floorplan.geojson import FloorGeometry

__all__ = [
    "LabelRaster",
    "MAX_RASTER_CELLS",
    "as_1d",
    "readonly",
    "rings",
    "segments",
    "walls_from_geometry",
]

MAX_RASTER_CELLS = 2_000_000


def rings(poly):
    polys = poly.geoms if isinstance(poly, MultiPolygon) else [poly]
    for p in polys:
        yield p.exterior
        yield from p.interiors


def segments(coords: np.ndarray) -> np.ndarray:
    c = np.asarray(coords, dtype=np.float64)[:, :2]
    seg = np.hstack([c[:-1], c[1:]])
    return seg[(seg[:, 0] != seg[:, 2]) | (seg[:, 1] != seg[:, 3])]


def walls_from_geometry(g: FloorGeometry) -> np.ndarray:
    """Wall segments of a floor as an ``(m, 4)`` float64 array ``x0, y0, x1, y1`` (m).

    The explicit wall features, split at every vertex; without any, the boundary rings of
    the walkable area. Zero-length pieces are dropped.
    """
    parts = []
    if g.walls:
        for w in g.walls:
            for ls in w.geoms if isinstance(w, MultiLineString) else [w]:
                parts.append(segments(ls.coords))
    else:
        for ring in rings(g.walkable):
            parts.append(segments(ring.coords))
    if not parts:
        return np.empty((0, 4))
    return np.ascontiguousarray(np.vstack(parts), dtype=np.float64)


def as_1d(*arrays):
    arrs = np.broadcast_arrays(*[np.asarray(a, dtype=np.float64) for a in arrays])
    shape = arrs[0].shape
    return shape, [np.ascontiguousarray(a.reshape(-1)) for a in arrs]


def readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


class LabelRaster:
    """Exact point -> polygon label (first polygon covering the point, -1 for none).

    A raster of square cells: a cell that no polygon-boundary segment's bounding box touches
    (in the same monotone cell function used for look-ups) lies wholly on one side of every
    boundary, so its centre's label is every one of its points' label; the other cells
    (label -2) send their points to shapely ``intersects_xy``, bounding-box prefiltered.
    """

    def __init__(self, polys, bounds, cell_m: float):
        minx, miny, maxx, maxy = bounds
        span = max(maxx - minx, maxy - miny, 1e-9)
        cell_m = max(cell_m, span / math.sqrt(MAX_RASTER_CELLS))
        self.x0, self.y0 = minx - cell_m, miny - cell_m
        self.nx = int(math.floor((maxx - self.x0) / cell_m)) + 2
        self.ny = int(math.floor((maxy - self.y0) / cell_m)) + 2
        self.cell_m = cell_m
        self.polys = list(polys)
        for p in self.polys:
            shapely.prepare(p)
        self.bboxes = np.array([p.bounds for p in self.polys]).reshape(-1, 4)
        parts = [segments(r.coords) for p in self.polys for r in rings(p)]
        segs = np.vstack(parts) if parts else np.empty((0, 4))
        cell_start, _ = _k._fill_grid(
            np.ascontiguousarray(segs), self.x0, self.y0, cell_m, self.nx, self.ny
        )
        mixed = np.diff(cell_start) > 0
        flat = np.flatnonzero(~mixed)
        cx = self.x0 + (flat % self.nx + 0.5) * cell_m
        cy = self.y0 + (flat // self.nx + 0.5) * cell_m
        labels = np.full(self.nx * self.ny, -2, np.int32)
        labels[flat] = self._exact(cx, cy)
        self.labels = readonly(labels)

    def _exact(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        res = np.full(x.size, -1, np.int32)
        for r, poly in enumerate(self.polys):
            bx0, by0, bx1, by1 = self.bboxes[r]
            sel = np.flatnonzero((res < 0) & (x >= bx0) & (x <= bx1) & (y >= by0) & (y <= by1))
            if sel.size:
                hit = shapely.intersects_xy(poly, x[sel], y[sel])
                res[sel[hit]] = r
        return res

    def lookup(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        out = np.empty(x.shape[0], np.int32)
        _k.raster_lookup_kernel(
            x, y, self.labels, self.x0, self.y0, self.cell_m, self.nx, self.ny, np.int32(-1), out
        )
        mixed = np.flatnonzero(out == -2)
        if mixed.size:
            out[mixed] = self._exact(x[mixed], y[mixed])
        return out
