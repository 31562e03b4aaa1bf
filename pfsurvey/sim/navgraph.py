"""Navigation graph of a simulated floor: where the surveyor can walk in straight lines.

Nodes are corridor centreline points, door-front points, opening centres and the
open-plan grid. Two nodes within ``graph_radius_m`` are joined when the straight segment
between them keeps ``edge_clearance_m`` from every wall and table. Doors are narrower
than twice that clearance, so no generic edge passes a door: rooms are entered only by
the explicit door-front -> door -> inside moves of the planner (`pfsurvey.sim.surveyor`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, shortest_path
from scipy.spatial import cKDTree

from pfsurvey.config.sim import SimConfig
from pfsurvey.sim.layout import FloorLayout

__all__ = ["NavGraph", "build_navgraph"]


@dataclass(frozen=True)
class NavGraph:
    """Nodes (n, 2) m, all-pairs distances (n, n) m and predecessors (n, n)."""

    nodes: np.ndarray
    dist: np.ndarray
    pred: np.ndarray
    door_front: np.ndarray  # (n_doors,) node index of the corridor point in front of each door
    open_rows: tuple[np.ndarray, ...]  # node indices of each open-plan grid row
    corridor: np.ndarray  # node indices of corridor centreline nodes

    def path(self, i: int, j: int) -> list[int]:
        """Node indices of a shortest path from ``i`` to ``j`` (inclusive)."""
        if i == j:
            return [i]
        out = [j]
        while out[-1] != i:
            k = self.pred[i, out[-1]]
            if k < 0:
                raise ValueError(f"nodes {i} and {j} are not connected")
            out.append(int(k))
        return out[::-1]

    def nearest(self, xy: np.ndarray) -> int:
        return int(np.argmin(np.hypot(*(self.nodes - np.asarray(xy)).T)))


def build_navgraph(layout: FloorLayout, cfg: SimConfig | None = None) -> NavGraph:
    """Build the graph of straight, clear moves between waypoints of ``layout``.

    Raises
    ------
    RuntimeError
        If the graph is not connected (a layout bug).
    """
    cfg = cfg or SimConfig()
    corridor_pts = layout.centreline
    door_front = np.array([_nearest(corridor_pts, d.centre - d.normal * 0.0) for d in layout.doors])
    # snap each door's front node exactly onto the door's normal line through the corridor
    corridor_pts = corridor_pts.copy()
    for k, d in enumerate(layout.doors):
        p = corridor_pts[door_front[k]]
        along = p - d.centre
        corridor_pts[door_front[k]] = d.centre + d.normal * float(np.dot(along, d.normal))
    open_pts = np.vstack(layout.open_rows)
    nodes = np.vstack([corridor_pts, layout.portals, open_pts])
    nodes, inverse = np.unique(np.round(nodes, 6), axis=0, return_inverse=True)
    inverse = inverse.ravel()
    n_c = len(corridor_pts)
    n_p = len(layout.portals)
    corridor = np.unique(inverse[:n_c])
    door_front = inverse[door_front]
    rows, off = [], n_c + n_p
    for r in layout.open_rows:
        rows.append(inverse[off : off + len(r)])
        off += len(r)

    pairs = np.array(sorted(cKDTree(nodes).query_pairs(cfg.graph_radius_m)), dtype=np.int64)
    lines = shapely.linestrings(np.stack([nodes[pairs[:, 0]], nodes[pairs[:, 1]]], axis=1))
    obstacles = (
        list(shapely.linestrings(layout.walls.reshape(-1, 2, 2))) + layout.furniture_polygons()
    )
    tree = shapely.STRtree(obstacles)
    hit = tree.query(lines, predicate="dwithin", distance=cfg.edge_clearance_m)
    blocked = np.zeros(len(pairs), bool)
    blocked[hit[0]] = True
    # an edge must stay inside the floor (nodes next to an outer wall gap are impossible,
    # but be safe)
    blocked |= ~shapely.within(lines, layout.walkable)
    ok = pairs[~blocked]
    w = np.hypot(*(nodes[ok[:, 0]] - nodes[ok[:, 1]]).T)
    n = len(nodes)
    g = coo_matrix(
        (np.r_[w, w], (np.r_[ok[:, 0], ok[:, 1]], np.r_[ok[:, 1], ok[:, 0]])), shape=(n, n)
    ).tocsr()
    ncomp, labels = connected_components(g, directed=False)
    if ncomp != 1:
        sizes = np.bincount(labels)
        bad = nodes[labels != np.argmax(sizes)][:5]
        raise RuntimeError(
            f"navigation graph of floor {layout.floor} is disconnected near {bad.tolist()}"
        )
    dist, pred = shortest_path(g, directed=False, return_predecessors=True)
    return NavGraph(
        nodes=nodes,
        dist=dist,
        pred=pred,
        door_front=door_front,
        open_rows=tuple(rows),
        corridor=corridor,
    )


def _nearest(pts: np.ndarray, p: np.ndarray) -> int:
    return int(np.argmin(np.hypot(*(pts - p).T)))
