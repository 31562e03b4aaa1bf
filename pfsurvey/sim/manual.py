"""The manual reference survey: a grid of reference points, several scans at each.

Like the paper's manual survey, a surveyor stands at grid points ``manual_grid_m`` apart
(those inside the floor, ``manual_wall_margin_m`` clear of walls and clear of furniture),
facing one random direction per point, and takes ``manual_scans`` scans 3 s apart.

Written to ``floors/<floor>/reference.parquet`` with columns:

========= ====== =================================================
point     int64  reference point number (0-based, per floor)
x_m, y_m  float  point position, m (floor frame)
bssid     str
rssi_dbm  float  dBm (integer-valued), only readings above the cut-off
scan      int64  scan number at the point (0-based)
t_ms      int64  scan time, ms (20 s per point, 3 s between scans)
========= ====== =================================================
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import shapely

from pfsurvey.config.sim import SimConfig
from pfsurvey.sim.layout import FloorLayout
from pfsurvey.sim.wifi import AccessPoints, rss

__all__ = ["REFERENCE_COLUMNS", "reference_points", "manual_survey"]

REFERENCE_COLUMNS = ["point", "x_m", "y_m", "bssid", "rssi_dbm", "scan", "t_ms"]


def reference_points(layout: FloorLayout, cfg: SimConfig | None = None) -> np.ndarray:
    """Grid points (p, 2) m of the manual survey."""
    cfg = cfg or SimConfig()
    g = cfg.manual_grid_m
    minx, miny, maxx, maxy = layout.walkable.bounds
    xs = np.arange(minx + g / 2, maxx, g)
    ys = np.arange(miny + g / 2, maxy, g)
    X, Y = np.meshgrid(xs, ys)
    pts = np.column_stack([X.ravel(), Y.ravel()])
    ok = shapely.contains_xy(layout.walkable, pts[:, 0], pts[:, 1])
    geo = shapely.points(pts)
    walls = shapely.MultiLineString(layout.walls.reshape(-1, 2, 2).tolist())
    ok &= shapely.distance(geo, walls) > cfg.manual_wall_margin_m
    for cx, cy, r in layout.furniture:
        ok &= np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) > r + 0.3
    return pts[ok]


def manual_survey(
    layout: FloorLayout,
    floor_index: int,
    aps: AccessPoints,
    rng: np.random.Generator,
    t0_ms: int,
    cfg: SimConfig | None = None,
) -> pd.DataFrame:
    """Simulate the manual grid survey of one floor; columns `REFERENCE_COLUMNS`."""
    cfg = cfg or SimConfig()
    pts = reference_points(layout, cfg)
    k = cfg.manual_scans
    heading = np.repeat(rng.uniform(0, 2 * np.pi, len(pts)), k)
    xy = np.repeat(pts, k, axis=0)
    vals = rss(aps, xy, floor_index, heading, layout.walls, rng, cfg)
    i, j = np.nonzero(~np.isnan(vals))
    point = i // k
    scan = i % k
    return pd.DataFrame(
        {
            "point": point.astype(np.int64),
            "x_m": xy[i, 0],
            "y_m": xy[i, 1],
            "bssid": aps.bssid[j],
            "rssi_dbm": vals[i, j].astype(float),
            "scan": scan.astype(np.int64),
            "t_ms": (t0_ms + point * 20000 + scan * 3000).astype(np.int64),
        }
    )
