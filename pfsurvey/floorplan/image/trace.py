"""A walkable mask traced into polygons in floor metres (see `pfsurvey.floorplan.image`)."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from pfsurvey.floorplan.image.calibration import ImageCalibration

__all__ = ["vectorise"]


# --------------------------------------------------------------------------- vectorising


def vectorise(
    mask: np.ndarray,
    calibration: ImageCalibration,
    tol_px: float = 0.5,
    offset_px: float = 0.0,
) -> Polygon | MultiPolygon:
    """Trace a walkable mask into polygons in floor metres.

    Parameters
    ----------
    mask : (H, W) bool
    calibration : ImageCalibration
    tol_px : float
        Douglas-Peucker tolerance, px.
    offset_px : float
        Grow every walkable piece by this much, px (mitred), towards the middle of the
        drawn lines round it; where two grown pieces would meet, their overlap (and a margin) is cut from both.

    Returns
    -------
    Polygon or MultiPolygon, m (empty when the mask is)
    """
    from skimage.measure import find_contours

    if not mask.any():
        return MultiPolygon()
    padded = np.pad(mask, 1).view(np.uint8)
    # walkable 4-connected, background 8-connected ("low" fully connected), as the holes
    contours = find_contours(padded, 0.5, fully_connected="low")
    rings = []
    for c in contours:
        if len(c) < 4:
            continue
        # (row, col) of the padded array -> edge-based pixel coordinates (px, py)
        ring = np.column_stack([c[:, 1] - 0.5, c[:, 0] - 0.5])
        rings.append(ring)
    if not rings:
        return MultiPolygon()
    idx = np.repeat(np.arange(len(rings)), [len(r) for r in rings])
    polys = shapely.polygons(shapely.linearrings(np.vstack(rings), indices=idx))
    # a ring's orientation tells exterior from hole: the sign of its shoelace area in pixel
    # coordinates, compared with the largest ring's, which is always an exterior
    signed = np.array([_signed_area(r) for r in rings])
    outer_sign = np.sign(signed[np.argmax(np.abs(signed))])
    is_ext = np.sign(signed) == outer_sign
    ext, holes = polys[is_ext], polys[~is_ext]
    areas = shapely.area(ext)
    children: list[list] = [[] for _ in range(len(ext))]
    if len(holes):
        tree = shapely.STRtree(ext)
        hi, ei = tree.query(holes, predicate="within")
        best: dict[int, int] = {}
        for h, e in zip(hi.tolist(), ei.tolist()):
            if h not in best or areas[e] < areas[best[h]]:
                best[h] = e
        for h, e in best.items():
            children[e].append(holes[h].exterior)
    # the pieces are disjoint by construction (walkable 4-connected, the rest 8-connected):
    # simplify them together so that no two come to touch (GEOS's topology-preserving
    # simplifier checks every ring against every other)
    multi = MultiPolygon([Polygon(p.exterior, children[e]) for e, p in enumerate(ext)])
    if tol_px > 0:
        multi = shapely.simplify(multi, tol_px, preserve_topology=True)
    parts = [q for p in _polygons(multi) for q in _polygons(shapely.make_valid(p))]
    if offset_px > 0:
        # each piece on its own, then together: pieces closer than 2 offset_px would merge
        grown = [p.buffer(offset_px, join_style="mitre", mitre_limit=2.0) for p in parts]
        parts = _separate(grown, 0.05)
    a, b, c, d, e, f = calibration.affine
    mat = np.array([[a, d], [b, e]])
    off = np.array([c, f])
    parts = [shapely.transform(p, lambda xy: xy @ mat + off) for p in parts]
    return parts[0] if len(parts) == 1 else MultiPolygon(parts)


def _separate(polys: list[Polygon], gap: float) -> list[Polygon]:
    """``polys`` less, for every two that overlap, their overlap grown by ``gap`` (so that
    the pieces stay apart, as the pixels they came from were)."""
    if len(polys) < 2:
        return polys
    tree = shapely.STRtree(polys)
    a, b = tree.query(polys, predicate="intersects")
    keep = a < b
    cut: dict[int, list] = {}
    for i, j in zip(a[keep].tolist(), b[keep].tolist()):
        lens = polys[i].intersection(polys[j]).buffer(gap)
        cut.setdefault(i, []).append(lens)
        cut.setdefault(j, []).append(lens)
    out = []
    for i, p in enumerate(polys):
        q = p.difference(shapely.union_all(cut[i])) if i in cut else p
        out.extend(_polygons(shapely.make_valid(q)))
    return out


def _signed_area(c: np.ndarray) -> float:
    x, y = c[:, 0], c[:, 1]
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


def _polygons(g) -> list[Polygon]:
    if isinstance(g, Polygon):
        return [g] if not g.is_empty else []
    if hasattr(g, "geoms"):
        return [p for sub in g.geoms for p in _polygons(sub)]
    return []
