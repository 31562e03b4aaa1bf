"""Vectorised segment geometry used by the simulator (numpy, no shapely in hot paths)."""

from __future__ import annotations

import numpy as np

__all__ = ["count_crossings", "segments_from_lines"]


def count_crossings(
    p: np.ndarray, q: np.ndarray, walls: np.ndarray, chunk: int = 4000
) -> np.ndarray:
    """Number of wall segments properly crossed by each segment ``p[i] -> q[i]``.

    Parameters
    ----------
    p, q : (m, 2) float, m
        Segment end points.
    walls : (w, 4) float, m
        Wall segments x0, y0, x1, y1.

    Returns
    -------
    (m,) int
    """
    p = np.asarray(p, float).reshape(-1, 2)
    q = np.asarray(q, float).reshape(-1, 2)
    out = np.zeros(p.shape[0], dtype=np.int64)
    if walls.size == 0 or p.shape[0] == 0:
        return out
    a = walls[None, :, 0:2]
    b = walls[None, :, 2:4]
    ab = b - a
    for i in range(0, p.shape[0], chunk):
        pp = p[i : i + chunk, None, :]
        qq = q[i : i + chunk, None, :]
        pq = qq - pp
        o1 = pq[..., 0] * (a[..., 1] - pp[..., 1]) - pq[..., 1] * (a[..., 0] - pp[..., 0])
        o2 = pq[..., 0] * (b[..., 1] - pp[..., 1]) - pq[..., 1] * (b[..., 0] - pp[..., 0])
        o3 = ab[..., 0] * (pp[..., 1] - a[..., 1]) - ab[..., 1] * (pp[..., 0] - a[..., 0])
        o4 = ab[..., 0] * (qq[..., 1] - a[..., 1]) - ab[..., 1] * (qq[..., 0] - a[..., 0])
        out[i : i + chunk] = ((o1 * o2 < 0) & (o3 * o4 < 0)).sum(axis=1)
    return out


def segments_from_lines(geom) -> np.ndarray:
    """(n, 4) array of the straight pieces of a (Multi)LineString (or collection)."""
    parts = getattr(geom, "geoms", [geom])
    segs = []
    for g in parts:
        if g.is_empty:
            continue
        if hasattr(g, "geoms"):
            segs.append(segments_from_lines(g))
            continue
        c = np.asarray(g.coords, float)[:, :2]
        if len(c) >= 2:
            segs.append(np.hstack([c[:-1], c[1:]]))
    if not segs:
        return np.zeros((0, 4))
    s = np.vstack(segs)
    keep = np.hypot(s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]) > 1e-9
    return s[keep]
