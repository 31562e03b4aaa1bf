"""Floorplan GeoJSON in local metres: the on-disk form of a floor.

A ``FeatureCollection`` whose features carry ``properties.kind``:

=========== ============================ ===========================================
kind        geometry                     meaning
=========== ============================ ===========================================
walkable    Polygon / MultiPolygon       where the surveyor can be (one feature)
wall        LineString / MultiLineString wall segments; a move may not cross them
room        Polygon (``name`` required)  a named room or area (corridor, open plan)
door        LineString (``rooms`` list)  a door opening (a gap in the walls)
obstacle    Polygon                      non-walkable area inside the outline (shops)
=========== ============================ ===========================================

Coordinates are metres in the floor frame (x east, y north). Top-level
``properties`` may hold ``floor`` and ``width_m``/``height_m``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString, MultiLineString, MultiPolygon, Polygon, mapping, shape

from pfsurvey.errors import InputError
from pfsurvey.files import atomic_write_bytes, read_document

__all__ = ["write_geometry", "FloorGeometry", "write_floorplan", "read_floorplan", "KINDS"]

KINDS = ("walkable", "wall", "room", "door", "obstacle")


@dataclass(frozen=True)
class FloorGeometry:
    """Raw geometry of a floor as read from GeoJSON (shapely objects, metres)."""

    walkable: Polygon | MultiPolygon
    walls: tuple[LineString, ...]
    rooms: tuple[tuple[str, Polygon], ...]
    doors: tuple[tuple[LineString, tuple[str, ...]], ...]
    obstacles: tuple[Polygon, ...]
    properties: dict[str, Any]


def _lines(geom) -> list[LineString]:
    if isinstance(geom, LineString):
        return [geom]
    if isinstance(geom, MultiLineString):
        return list(geom.geoms)
    raise TypeError(geom.geom_type)


def write_floorplan(
    path: str | Path,
    walkable,
    walls,
    rooms=(),
    doors=(),
    obstacles=(),
    properties: dict[str, Any] | None = None,
) -> None:
    """Write a floorplan GeoJSON atomically.

    Parameters
    ----------
    walkable : Polygon or MultiPolygon
    walls : iterable of LineString / MultiLineString, or an (n, 4) array of x0, y0, x1, y1 (m)
    rooms : iterable of (name, Polygon)
    doors : iterable of (LineString, rooms tuple)
    obstacles : iterable of Polygon
    """
    feats = [{"type": "Feature", "properties": {"kind": "walkable"}, "geometry": mapping(walkable)}]
    wall_geoms = []
    for w in walls:
        if isinstance(w, (LineString, MultiLineString)):
            wall_geoms.append(w)
        else:
            x0, y0, x1, y1 = (float(v) for v in w)
            wall_geoms.append(LineString([(x0, y0), (x1, y1)]))
    if wall_geoms:
        feats.append(
            {
                "type": "Feature",
                "properties": {"kind": "wall"},
                "geometry": mapping(MultiLineString([ls for g in wall_geoms for ls in _lines(g)])),
            }
        )
    for name, poly in rooms:
        feats.append(
            {
                "type": "Feature",
                "properties": {"kind": "room", "name": str(name)},
                "geometry": mapping(poly),
            }
        )
    for line, names in doors:
        feats.append(
            {
                "type": "Feature",
                "properties": {"kind": "door", "rooms": list(names)},
                "geometry": mapping(line),
            }
        )
    for poly in obstacles:
        feats.append(
            {"type": "Feature", "properties": {"kind": "obstacle"}, "geometry": mapping(poly)}
        )
    doc = {"type": "FeatureCollection", "properties": dict(properties or {}), "features": feats}
    atomic_write_bytes(path, json.dumps(doc, separators=(",", ":")).encode())


def write_geometry(path: str | Path, geom: FloorGeometry, properties: dict[str, Any] | None = None):
    """`write_floorplan` of a whole `FloorGeometry` (walkable, walls, rooms, doors,
    obstacles), with ``properties`` in place of its own."""
    write_floorplan(
        path,
        geom.walkable,
        geom.walls,
        rooms=geom.rooms,
        doors=geom.doors,
        obstacles=geom.obstacles,
        properties=properties,
    )


def read_floorplan(path: str | Path) -> FloorGeometry:
    """Read and validate a floorplan GeoJSON.

    Raises
    ------
    InputError
        Naming the file and the feature index, for malformed JSON, an unknown kind, a
        geometry of the wrong type, or an invalid polygon (self-intersection etc.).
    """
    path = Path(path)
    doc = read_document(path, "json", missing="floorplan not found")
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise InputError(path, "not a GeoJSON FeatureCollection")
    walkable = None
    walls: list[LineString] = []
    rooms, doors, obstacles = [], [], []
    features = doc.get("features", [])
    if not isinstance(features, list):
        raise InputError(path, f"features must be a list, got {type(features).__name__}")
    if not isinstance(doc.get("properties") or {}, dict):
        raise InputError(path, "properties must be an object")
    for i, feat in enumerate(features):
        if not isinstance(feat, dict):
            raise InputError(
                path, f"feature {i}: must be a GeoJSON Feature object, got {feat!r:.60}"
            )
        props = feat.get("properties") or {}
        if not isinstance(props, dict):
            raise InputError(path, f"feature {i}: properties must be an object, got {props!r:.60}")
        kind = props.get("kind")
        if kind not in KINDS:
            raise InputError(path, f"feature {i}: unknown kind {kind!r} (expected one of {KINDS})")
        try:
            geom = shape(feat["geometry"])
        except Exception as exc:  # shapely raises several types for bad coordinates
            raise InputError(path, f"feature {i} ({kind}): invalid geometry: {exc}") from None
        if geom.is_empty:
            raise InputError(path, f"feature {i} ({kind}): empty geometry")
        if not np.isfinite(shapely.get_coordinates(geom)).all():
            raise InputError(path, f"feature {i} ({kind}): non-finite coordinates")
        if kind in ("walkable", "room", "obstacle"):
            if not isinstance(geom, (Polygon, MultiPolygon)):
                raise InputError(
                    path, f"feature {i} ({kind}): expected a polygon, got {geom.geom_type}"
                )
            if not geom.is_valid:
                raise InputError(
                    path, f"feature {i} ({kind}): invalid polygon: {shapely.is_valid_reason(geom)}"
                )
        if kind == "walkable":
            if walkable is not None:
                raise InputError(path, f"feature {i}: more than one walkable feature")
            walkable = geom
        elif kind == "wall":
            if not isinstance(geom, (LineString, MultiLineString)):
                raise InputError(path, f"feature {i} (wall): expected a line, got {geom.geom_type}")
            walls.extend(_lines(geom))
        elif kind == "room":
            name = props.get("name")
            if not name or not isinstance(name, str) or not isinstance(geom, Polygon):
                raise InputError(path, f"feature {i} (room): needs a name and a single Polygon")
            rooms.append((str(name), geom))
        elif kind == "door":
            if not isinstance(geom, LineString):
                raise InputError(path, f"feature {i} (door): expected a LineString")
            door_rooms = props.get("rooms", [])
            if not isinstance(door_rooms, list) or not all(isinstance(r, str) for r in door_rooms):
                raise InputError(path, f"feature {i} (door): rooms must be a list of room names")
            doors.append((geom, tuple(door_rooms)))
        else:
            obstacles.append(geom)
    if walkable is None:
        raise InputError(path, "no walkable feature")
    return FloorGeometry(
        walkable=walkable,
        walls=tuple(walls),
        rooms=tuple(rooms),
        doors=tuple(doors),
        obstacles=tuple(obstacles),
        properties=dict(doc.get("properties") or {}),
    )
