"""ILC20 floor GeoJSON (lon/lat) -> the floor's metre frame (docs/contract.md).

The waypoint frame of the data set: metres, x east, y north, origin at the bottom-left of
the floor outline's bounding box. Longitude/latitude are converted by the equirectangular
projection on a sphere of radius 6,378,137 m at the bounding box's mid latitude; this
reproduces ``floor_info.json``'s width and height to well under 1 cm on the sample floors.
Walkable space = outline (feature 0) minus the shop polygons (the other features); walls
are every boundary ring of the walkable space.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon, shape

from pfsurvey.errors import InputError, not_utf8
from pfsurvey.floorplan.geojson import FloorGeometry

__all__ = ["EARTH_RADIUS_M", "lonlat_to_floor", "read_ilc_floor"]

EARTH_RADIUS_M = 6378137.0


def lonlat_to_floor(lon, lat, bounds: tuple[float, float, float, float]):
    """Convert lon/lat (deg) to floor metres.

    Parameters
    ----------
    lon, lat : array_like, deg
    bounds : (lon_min, lat_min, lon_max, lat_max) of the floor outline, deg

    Returns
    -------
    x, y : ndarray, m (x east, y north, origin at the bounding box's bottom-left)
    """
    lon0, lat0, _, lat1 = bounds
    latc = math.radians((lat0 + lat1) / 2.0)
    x = np.radians(np.asarray(lon, float) - lon0) * EARTH_RADIUS_M * math.cos(latc)
    y = np.radians(np.asarray(lat, float) - lat0) * EARTH_RADIUS_M
    return x, y


def _rings(poly: Polygon | MultiPolygon):
    polys = poly.geoms if isinstance(poly, MultiPolygon) else [poly]
    for p in polys:
        yield p.exterior
        yield from p.interiors


def read_ilc_floor(floor_dir: str | Path) -> tuple[FloorGeometry, dict[str, float]]:
    """Read an ILC20 floor directory's ``geojson_map.json`` into floor metres.

    Returns
    -------
    geometry : FloorGeometry
        walkable area, walls (boundary segments), the walkable area as one room named
        ``"floor"``, shops as obstacles.
    info : dict
        ``width_m``/``height_m`` computed from the outline, ``origin_lon``/``origin_lat``
        (deg: the frame's origin, the outline's bottom-left corner), and ``floor_info``
        width/height when ``floor_info.json`` exists.

    Raises
    ------
    InputError
        For a missing or malformed file, or an invalid outline geometry.
    """
    floor_dir = Path(floor_dir)
    path = floor_dir / "geojson_map.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        feats = doc["features"]
    except FileNotFoundError:
        raise InputError(path, "floor GeoJSON not found") from None
    except UnicodeDecodeError as exc:
        raise InputError(path, not_utf8(path.read_bytes(), exc)) from None
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise InputError(path, f"not a GeoJSON FeatureCollection: {exc}") from None
    if not feats:
        raise InputError(path, "no features (feature 0 must be the floor outline)")
    geoms = []
    for i, f in enumerate(feats):
        try:
            g = shape(f["geometry"])
        except Exception as exc:
            raise InputError(path, f"feature {i}: invalid geometry: {exc}") from None
        if not isinstance(g, (Polygon, MultiPolygon)):
            raise InputError(path, f"feature {i}: expected a polygon, got {g.geom_type}")
        geoms.append(g)
    outline = geoms[0]
    if outline.is_empty or not outline.is_valid:
        raise InputError(
            path, f"feature 0 (floor outline): invalid polygon: {shapely.is_valid_reason(outline)}"
        )
    bounds = outline.bounds

    def to_m(g):
        def fn(c):
            x, y = lonlat_to_floor(c[:, 0], c[:, 1], bounds)
            return np.column_stack([x, y])

        return shapely.transform(g, fn)

    outline_m = to_m(outline)
    # shop polygons in real data can be slightly self-intersecting: make_valid keeps their area
    shops = [to_m(shapely.make_valid(g)) for g in geoms[1:]]
    shops = [s for s in shops if not s.is_empty and s.area > 0]
    walkable = outline_m.difference(shapely.union_all(shops)) if shops else outline_m
    walkable = shapely.make_valid(walkable)
    if isinstance(walkable, shapely.GeometryCollection):
        walkable = MultiPolygon(
            [
                p
                for g in walkable.geoms
                for p in (g.geoms if isinstance(g, MultiPolygon) else [g])
                if isinstance(p, Polygon)
            ]
        )
    walls: list[LineString] = []
    for ring in _rings(walkable):
        c = np.asarray(ring.coords)
        walls.extend(
            LineString([tuple(a), tuple(b)]) for a, b in zip(c[:-1], c[1:]) if not np.allclose(a, b)
        )
    minx, miny, maxx, maxy = outline_m.bounds
    # the frame's origin on WGS-84: the outline's bottom-left corner (x east, y north)
    info = {
        "width_m": maxx - minx,
        "height_m": maxy - miny,
        "origin_lon": float(bounds[0]),
        "origin_lat": float(bounds[1]),
    }
    fi = floor_dir / "floor_info.json"
    if fi.exists():
        try:
            mi = json.loads(fi.read_text())["map_info"]
            info["floor_info_width_m"] = float(mi["width"])
            info["floor_info_height_m"] = float(mi["height"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise InputError(fi, f"malformed floor_info.json: {exc}") from None
    polys = list(walkable.geoms) if isinstance(walkable, MultiPolygon) else [walkable]
    rooms = tuple(("floor" if len(polys) == 1 else f"area{i}", p) for i, p in enumerate(polys))
    geom = FloorGeometry(
        walkable=walkable,
        walls=tuple(walls),
        rooms=rooms,
        doors=(),
        obstacles=tuple(
            p
            for s in shops
            for p in (s.geoms if hasattr(s, "geoms") else [s])
            if isinstance(p, Polygon)
        ),
        properties=info,
    )
    return geom, info
