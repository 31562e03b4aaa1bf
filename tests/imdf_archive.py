"""A small IMDF archive (OGC 20-094) written from local-metre geometry, for the tests and
benchmarks/speed/bench_floorplan_import.py.

Features follow the standard: each is a GeoJSON Feature with ``id`` (a UUID),
``feature_type``, ``geometry`` (RFC 7946, WGS-84 lon/lat) and ``properties``; levels carry
``ordinal``, ``short_name`` and ``name`` (LABELS objects), units ``category``, ``level_id``
and ``name``, openings a LineString with ``category`` and ``level_id``, fixtures a polygon
with ``category`` and ``level_id``. Metres are placed on the Earth by `GEOREF` (the ENU
plane of `pfsurvey.io.georef`).
"""

from __future__ import annotations

import json
import uuid
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from pfsurvey.io.georef import Georef

#: where the archive's metres lie: Nuremberg, +x east
GEOREF = Georef(49.4478, 11.0847, 0.0)
_NS = uuid.UUID("6ba7b811-9dad-11d1-80b4-00c04fd430c8")


def fid(name: str) -> str:
    """A stable UUID for a feature name."""
    return str(uuid.uuid5(_NS, name))


def lonlat(xy, georef: Georef = GEOREF) -> list[list[float]]:
    xy = np.asarray(xy, float).reshape(-1, 2)
    lat, lon = georef.to_wgs84(xy[:, 0], xy[:, 1])
    return [[float(a), float(b)] for a, b in zip(lon, lat)]


def rect(x0, y0, x1, y1, georef: Georef = GEOREF) -> dict[str, Any]:
    """A GeoJSON Polygon of the rectangle (m), counter-clockwise, closed."""
    ring = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
    return {"type": "Polygon", "coordinates": [lonlat(ring, georef)]}


def line(x0, y0, x1, y1, georef: Georef = GEOREF) -> dict[str, Any]:
    return {"type": "LineString", "coordinates": lonlat([(x0, y0), (x1, y1)], georef)}


def feature(kind: str, key: str, geometry, **props) -> dict[str, Any]:
    return {
        "id": fid(key),
        "type": "Feature",
        "feature_type": kind,
        "geometry": geometry,
        "properties": props,
    }


def collection(feats) -> dict[str, Any]:
    return {"type": "FeatureCollection", "features": list(feats)}


def level_feats(tag: str, ordinal: int, short: str, georef: Georef = GEOREF):
    """One 20 m x 10 m level of the test venue, in metres::

    y=10 +-----------+-----------+
         | Room 101  | Room 102  |   office, room (a desk fixture 15..17 x 8..9)
    y=6  +--d--------+----d------+   doors at x 4..5 and 14..15
         |        Corridor       |   walkway (two pieces: x 0..10 and 10..20)
    y=4  +--d-----+--+-----d-----+   doors at x 4..5 and 15..16
         |   WC   |EL|  (unnamed) |   restroom, elevator (non-walkable), office
    y=0  +--------+--+-----------+
         x=0     10 12           20
    """
    lid = fid(f"level-{tag}")
    u = [
        ("walkway", "Corridor", (0, 4, 10, 6)),
        ("walkway", "Corridor", (10, 4, 20, 6)),
        ("office", "Room 101", (0, 6, 10, 10)),
        ("room", "Room 102", (10, 6, 20, 10)),
        ("restroom.unisex", "WC", (0, 0, 10, 4)),
        ("elevator", "Lift", (10, 0, 12, 4)),
        ("office", None, (12, 0, 20, 4)),
    ]
    units = [
        feature(
            "unit",
            f"unit-{tag}-{i}",
            rect(*b, georef=georef),
            category=c,
            level_id=lid,
            name={"en": n} if n else None,
            restriction=None,
            display_point=None,
        )
        for i, (c, n, b) in enumerate(u)
    ]
    doors = [(4, 6, 5, 6), (14, 6, 15, 6), (4, 4, 5, 4), (15, 4, 16, 4)]
    openings = [
        feature(
            "opening",
            f"opening-{tag}-{i}",
            line(*d, georef=georef),
            category="pedestrian",
            level_id=lid,
            door=None,
            name=None,
        )
        for i, d in enumerate(doors)
    ]
    fixtures = [
        feature(
            "fixture",
            f"fixture-{tag}-0",
            rect(15, 8, 17, 9, georef=georef),
            category="furniture",
            level_id=lid,
            name=None,
            anchor_id=None,
        )
    ]
    level = feature(
        "level",
        f"level-{tag}",
        rect(0, 0, 20, 10, georef=georef),
        category="unspecified",
        restriction=None,
        outdoor=False,
        ordinal=ordinal,
        name={"en": f"Level {short}"},
        short_name={"en": short},
        display_point=None,
        address_id=None,
        building_ids=None,
    )
    return level, units, openings, fixtures


def write_imdf(root: Path, as_zip: bool = False, edit=None) -> Path:
    """Write the two-level test venue (levels "EG", ordinal 0, and "1.OG", ordinal 1) to
    the folder ``root`` (or ``root.zip``); returns its path.

    ``edit(files)`` may change the dict of file name -> document before writing (a missing
    manifest, a unit on an unknown level, ...).
    """
    levels, units, openings, fixtures = [], [], [], []
    for tag, ordinal, short in (("eg", 0, "EG"), ("og1", 1, "1.OG")):
        lv, u, o, f = level_feats(tag, ordinal, short)
        levels.append(lv)
        units += u
        openings += o
        fixtures += f
    venue = feature(
        "venue",
        "venue",
        rect(0, 0, 20, 10),
        category="businesscampus",
        name={"en": "Test Campus"},
        restriction=None,
        address_id=None,
        display_point={"type": "Point", "coordinates": lonlat([(10, 5)])[0]},
    )
    files: dict[str, Any] = {
        "manifest.json": {
            "version": "1.0.0",
            "created": "2026-12-01T00:00:00Z",
            "generated_by": "pfsurvey tests",
            "language": "en",
            "extensions": None,
        },
        "venue.geojson": collection([venue]),
        "level.geojson": collection(levels),
        "unit.geojson": collection(units),
        "opening.geojson": collection(openings),
        "fixture.geojson": collection(fixtures),
        "amenity.geojson": collection(
            [
                feature(
                    "amenity",
                    "amenity-0",
                    {"type": "Point", "coordinates": lonlat([(5, 2)])[0]},
                    category="restroom",
                    unit_ids=[units[4]["id"]],
                )
            ]
        ),
    }
    if edit is not None:
        edit(files)
    return write_files(root, files, as_zip)


def write_files(root: Path, files: dict[str, Any], as_zip: bool = False) -> Path:
    """Write ``files`` (name -> JSON document) as a folder or a zip."""
    if as_zip:
        path = root.with_suffix(".zip")
        with zipfile.ZipFile(path, "w") as z:
            for name, doc in files.items():
                z.writestr(name, json.dumps(doc))
        return path
    root.mkdir(parents=True, exist_ok=True)
    for name, doc in files.items():
        (root / name).write_text(json.dumps(doc))
    return root
