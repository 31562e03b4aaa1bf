"""IMDF (Indoor Mapping Data Format, OGC Community Standard 20-094) -> floors in metres.

An IMDF archive is a folder or a ``.zip`` holding ``manifest.json`` and one RFC 7946 GeoJSON
``FeatureCollection`` per feature type (``venue.geojson``, ``level.geojson``,
``unit.geojson``, ``opening.geojson``, ``fixture.geojson``, ...), in WGS-84 lon/lat. Every
feature has an ``id``, a ``feature_type``, a ``geometry`` and ``properties``.

What becomes of it (`read_imdf`), one floor per ``level``:

* the floor id: the level's ``short_name`` (its first label, the manifest's language first),
  else ``L<ordinal>``, sanitised to ``[A-Za-z0-9_.-]+``; a clash takes ``_<first 8 characters
  of the level id>``. The same archive always gives the same ids.
* walkable area: the union of the units whose ``category`` is walkable
  (``floorplan_import.walkable_categories``), less fixtures and non-walkable units;
* rooms: every walkable unit, named by its ``name`` label or else its id (made unique);
* walls: unit boundaries (the boundary between two "open" units, e.g. two walkway pieces,
  dissolved), with every ``opening`` cut out (a flat-ended buffer of
  ``floorplan_import.opening_cut_m`` around its line), plus fixture outlines
  (``fixture_walls``);
* doors: the openings, each with the rooms it touches;
* obstacles: fixtures and non-walkable units;
* georeference: origin at the venue's bounding-box bottom-left (``imdf_origin = "venue"``,
  one frame for all levels) or the level's own, rotation 0 (+x east, +y north), metres by
  the exact ENU plane of `pfsurvey.io.georef.Georef`.

Every other feature file (building, footprint, amenity, anchor, ...) is skipped and counted.
Everything is checked before anything is returned: a missing manifest, a feature on an
unknown level, a geometry of the wrong type or a floor with under ``min_walkable_m2`` of
walkable area raise `InputError` naming the file and the feature.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from pfsurvey.config.floorplan import FloorplanImportConfig
from pfsurvey.errors import InputError
from pfsurvey.floorplan.geojson import FloorGeometry
from pfsurvey.io.georef import Georef
from pfsurvey.io.imdf_files import (
    POLY,
    UNIT_CATEGORIES,
    Archive,
    category_matcher,
    features,
    floor_id_for,
    geom_of,
    label,
    polygon_parts,
    polygonal,
)

__all__ = ["ImdfFloor", "ImdfResult", "read_imdf", "category_matcher", "floor_id_for"]

#: the feature files read; every other ``*.geojson`` is skipped with a count
READ_FILES = ("venue", "level", "unit", "opening", "fixture")
_ID_BAD = re.compile(r"[^A-Za-z0-9_.-]+")


@dataclass(frozen=True)
class ImdfFloor:
    """One IMDF level as a floor.

    Attributes
    ----------
    floor : str
        Floor id (see the module docstring).
    geometry : FloorGeometry
        Metres in the floor frame.
    georef : Georef
    level_id : str
    ordinal : int
    """

    floor: str
    geometry: FloorGeometry
    georef: Georef
    level_id: str
    ordinal: int


@dataclass
class ImdfResult:
    """What `read_imdf` found: the floors, the venue's name and what was dropped and why."""

    floors: list[ImdfFloor]
    venue_name: str | None = None
    dropped: list[tuple[str, int, str]] = field(default_factory=list)  # (what, count, why)


# --------------------------------------------------------------------------- levels


@dataclass
class _Level:
    id: str
    ordinal: int
    short_name: str | None
    name: str | None
    geom: Any
    floor: str = ""
    units: list[tuple[str, str | None, str | None, Any]] = field(default_factory=list)
    openings: list[tuple[str, Any]] = field(default_factory=list)
    fixtures: list[tuple[str, Any]] = field(default_factory=list)


def _levels(arc: Archive, language: str | None) -> dict[str, _Level]:
    feats = features(arc, "level")
    where = arc.where("level.geojson")
    if not feats:
        raise InputError(where, "no level features: an IMDF archive needs level.geojson")
    levels: dict[str, _Level] = {}
    for f in feats:
        p = f.get("properties") or {}
        lid = str(f["id"])
        if lid in levels:
            raise InputError(where, f"feature {lid} (level): id used twice")
        ordinal = p.get("ordinal")
        if (
            isinstance(ordinal, bool)
            or not isinstance(ordinal, (int, float))
            or ordinal != int(ordinal)
        ):
            raise InputError(where, f"feature {lid} (level): ordinal must be an integer")
        geom = geom_of(arc, "level", f, POLY)
        levels[lid] = _Level(
            lid,
            int(ordinal),
            label(p.get("short_name"), language),
            label(p.get("name"), language),
            geom,
        )
    taken: set[str] = set()
    for lv in sorted(levels.values(), key=lambda lv: (lv.ordinal, lv.id)):
        fid = floor_id_for(lv.short_name, lv.ordinal)
        if fid in taken:
            fid = f"{fid}_{_ID_BAD.sub('_', lv.id)[:8]}"
        taken.add(fid)
        lv.floor = fid
    return levels


def _level_of(arc: Archive, stem: str, f: dict[str, Any], levels: dict[str, _Level]) -> _Level:
    lid = (f.get("properties") or {}).get("level_id")
    if lid is None or str(lid) not in levels:
        raise InputError(
            arc.where(f"{stem}.geojson"),
            f"feature {f['id']} ({stem}): level_id {lid!r} is not a level of level.geojson",
        )
    return levels[str(lid)]


# --------------------------------------------------------------------------- reading


def read_imdf(
    src: str | Path,
    cfg: FloorplanImportConfig | None = None,
    floor: str | None = None,
) -> ImdfResult:
    """Read an IMDF archive (folder or .zip) into one floor per level, in metres.

    Parameters
    ----------
    src : path
        The archive: a folder with ``manifest.json`` (or one sub-folder holding it), or a zip.
    cfg : FloorplanImportConfig, optional
        Category tables, opening cut, minimum walkable area, frame origin.
    floor : str, optional
        Only the level with this floor id (or level id); all others are skipped (counted).

    Returns
    -------
    ImdfResult

    Raises
    ------
    InputError
        Naming the file and feature: no manifest, unreadable JSON, a feature without an id, a
        unit / opening / fixture on an unknown level, a geometry that is not a polygon
        (venue, level, unit, fixture) or a line (opening) where one is required, a level
        without walkable area (under ``cfg.min_walkable_m2``), or ``floor`` naming no level.
    """
    cfg = cfg or FloorplanImportConfig()
    src = Path(src)
    arc = Archive(src)
    if "manifest.json" not in arc.names():
        raise InputError(src, "no manifest.json: not an IMDF archive (a folder or .zip with one)")
    manifest = arc.read_json("manifest.json")
    if not isinstance(manifest, dict):
        raise InputError(arc.where("manifest.json"), "not a JSON object")
    language = manifest.get("language") if isinstance(manifest.get("language"), str) else None
    res = ImdfResult(floors=[])
    for n in arc.names():
        if n.endswith(".geojson") and n[: -len(".geojson")] not in READ_FILES:
            k = len(features(arc, n[: -len(".geojson")]))
            res.dropped.append((n, k, "feature type not used by pfsurvey"))

    venues = features(arc, "venue")
    venue_geoms = [geom_of(arc, "venue", v, POLY) for v in venues]
    if venues:
        res.venue_name = label((venues[0].get("properties") or {}).get("name"), language)
    levels = _levels(arc, language)

    walkable_cat = category_matcher(cfg.walkable_categories)
    open_cat = category_matcher(cfg.open_categories)
    for u in features(arc, "unit"):
        lv = _level_of(arc, "unit", u, levels)
        p = u.get("properties") or {}
        cat = p.get("category")
        lv.units.append(
            (
                str(u["id"]),
                cat if isinstance(cat, str) else None,
                label(p.get("name"), language),
                geom_of(arc, "unit", u, POLY),
            )
        )
    for o in features(arc, "opening"):
        lv = _level_of(arc, "opening", o, levels)
        lv.openings.append((str(o["id"]), geom_of(arc, "opening", o, ("LineString",))))
    for x in features(arc, "fixture"):
        lv = _level_of(arc, "fixture", x, levels)
        lv.fixtures.append((str(x["id"]), geom_of(arc, "fixture", x, POLY)))

    chosen = list(levels.values())
    if floor is not None:
        chosen = [lv for lv in chosen if floor in (lv.floor, lv.id)]
        if not chosen:
            raise InputError(
                arc.where("level.geojson"),
                f"--floor {floor!r} names no level (floor ids: "
                f"{', '.join(sorted(lv.floor for lv in levels.values()))})",
            )
        skipped = len(levels) - 1
        if skipped:
            res.dropped.append(("level", skipped, f"not --floor {floor}"))

    if cfg.imdf_origin == "venue" and venue_geoms:
        vb = shapely.union_all(venue_geoms).bounds
    elif cfg.imdf_origin == "venue":
        vb = shapely.union_all([lv.geom for lv in levels.values()]).bounds
    else:
        vb = None
    unknown: dict[str, int] = {}
    for lv in sorted(chosen, key=lambda lv: (lv.ordinal, lv.id)):
        b = vb if vb is not None else lv.geom.bounds
        georef = Georef(origin_lat=float(b[1]), origin_lon=float(b[0]), rotation_deg=0.0)
        geom, notes = _build_floor(arc, lv, georef, cfg, walkable_cat, open_cat, unknown)
        for what, k, why in notes:
            res.dropped.append((f"{lv.floor}: {what}", k, why))
        res.floors.append(ImdfFloor(lv.floor, geom, georef, lv.id, lv.ordinal))
    for cat, k in sorted(unknown.items()):
        kind = "walkable" if walkable_cat(cat) else "non-walkable (an obstacle)"
        what = "no category" if cat == "None" else f"category {cat!r} is no IMDF unit category"
        res.dropped.append(("units", k, f"{what}: taken as {kind}"))
    return res


def _to_floor(georef: Georef, geoms: np.ndarray) -> np.ndarray:
    """lon/lat geometries -> floor metres, all coordinates in one vectorised call."""
    if geoms.size == 0:
        return geoms

    def fn(c):
        x, y = georef.to_floor(c[:, 1], c[:, 0])
        return np.column_stack([x, y])

    return shapely.transform(geoms, fn)


def _shrunk(lines: np.ndarray, eps_m: float = 1e-3) -> np.ndarray:
    """Each line shortened by ``eps_m`` at both ends, so that the flat-ended cut around it
    leaves a wall meeting the opening's end at a right angle (a door jamb) whole."""
    from shapely.ops import substring

    out = np.array(lines, dtype=object)
    n = shapely.get_num_coordinates(out)
    two = np.flatnonzero((n == 2) & (shapely.length(out) > 4 * eps_m))
    if two.size:
        c = shapely.get_coordinates(out[two]).reshape(-1, 2, 2)
        u = c[:, 1] - c[:, 0]
        u /= np.hypot(u[:, 0], u[:, 1])[:, None]
        c[:, 0] += eps_m * u
        c[:, 1] -= eps_m * u
        out[two] = shapely.linestrings(c)
    for i in np.flatnonzero(n != 2):
        ln = out[i]
        if ln.length > 4 * eps_m:
            out[i] = substring(ln, eps_m, ln.length - eps_m)
    return out


def _unique_names(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        k = seen.get(n, 0)
        seen[n] = k + 1
        out.append(n if k == 0 else f"{n} ({k + 1})")
    return out


def _build_floor(
    arc: Archive,
    lv: _Level,
    georef: Georef,
    cfg: FloorplanImportConfig,
    walkable_cat: Callable[[str | None], bool],
    open_cat: Callable[[str | None], bool],
    unknown: dict[str, int],
) -> tuple[FloorGeometry, list[tuple[str, int, str]]]:
    notes: list[tuple[str, int, str]] = []
    ids = [u[0] for u in lv.units]
    cats = [u[1] for u in lv.units]
    for c in cats:
        if c is None or c not in UNIT_CATEGORIES:
            unknown[str(c)] = unknown.get(str(c), 0) + 1
    units = _to_floor(georef, np.array([u[3] for u in lv.units], dtype=object))
    fixtures = _to_floor(georef, np.array([f[1] for f in lv.fixtures], dtype=object))
    openings = _to_floor(georef, np.array([o[1] for o in lv.openings], dtype=object))

    valid = shapely.is_valid(units) if units.size else np.zeros(0, bool)
    n_fixed = int((~valid).sum()) + int((~shapely.is_valid(fixtures)).sum() if fixtures.size else 0)
    if n_fixed:
        notes.append(("polygons", n_fixed, "invalid (self-intersecting): repaired with make_valid"))
    units = np.array([polygonal(g) for g in units], dtype=object)
    fixtures = np.array([polygonal(g) for g in fixtures], dtype=object)
    empty_u = np.array([g is None for g in units], bool)
    if empty_u.any():
        notes.append(("units", int(empty_u.sum()), "no area left after repair"))
    walk = np.array([walkable_cat(c) for c in cats], bool) & ~empty_u
    opn = np.array([open_cat(c) for c in cats], bool) & walk
    blocked = ~walk & ~empty_u
    fixtures = fixtures[[g is not None for g in fixtures]] if fixtures.size else fixtures

    walk_union = shapely.union_all(units[walk]) if walk.any() else Polygon()
    obstacles = list(units[blocked]) + list(fixtures)
    block_union = shapely.union_all(obstacles) if obstacles else Polygon()
    walkable = shapely.make_valid(shapely.difference(walk_union, block_union))
    walkable = polygonal(walkable) if not walkable.is_empty else None
    area = 0.0 if walkable is None else float(walkable.area)
    if area < cfg.min_walkable_m2:
        found = sorted({str(c) for c in cats})
        raise InputError(
            arc.where("unit.geojson"),
            f"level {lv.id} (floor {lv.floor}): walkable area {area:.1f} m² is under "
            f"{cfg.min_walkable_m2:g} m² (unit categories on it: {', '.join(found) or 'none'}; "
            "walkable ones: floorplan_import.walkable_categories; --floor imports one level)",
        )
    assert walkable is not None

    # walls: unit boundaries, open units' shared edges dissolved, openings cut out
    lines = [shapely.boundary(shapely.union_all(units[opn]))] if opn.any() else []
    lines += list(shapely.boundary(units[~opn & ~empty_u]))
    if cfg.fixture_walls and fixtures.size:
        lines += list(shapely.boundary(fixtures))
    walls = shapely.union_all(lines) if lines else LineString()
    n_open_unused = 0
    if openings.size and not walls.is_empty:
        # only the wall pieces an opening touches are cut (an STRtree finds them)
        cuts = shapely.buffer(_shrunk(openings), cfg.opening_cut_m, cap_style="flat")
        parts = shapely.get_parts(walls)
        ci, pi = shapely.STRtree(parts).query(cuts, predicate="intersects")
        n_open_unused = int(len(openings) - np.unique(ci).size)
        hit = np.unique(pi)
        if hit.size:
            rest = np.delete(parts, hit)
            cut_parts = shapely.get_parts(
                shapely.difference(shapely.multilinestrings(parts[hit]), shapely.union_all(cuts))
            )
            walls = shapely.multilinestrings(np.concatenate([rest, cut_parts]))
    elif openings.size:
        n_open_unused = len(openings)
    if n_open_unused:
        notes.append(("openings", n_open_unused, "on no unit boundary (nothing to cut)"))
    wall_lines = (
        [g for g in shapely.get_parts(shapely.line_merge(walls)) if g.geom_type == "LineString"]
        if not walls.is_empty
        else []
    )

    # rooms: walkable units by name or id; doors: openings with the rooms they touch
    room_polys, room_names = [], []
    for i in np.flatnonzero(walk):
        base = lv.units[i][2] or ids[i]
        parts = polygon_parts(units[i])
        for k, p in enumerate(parts):
            room_polys.append(p)
            room_names.append(base if len(parts) == 1 else f"{base} #{k + 1}")
    room_names = _unique_names(room_names)
    doors = []
    if openings.size:
        touching: list[list[str]] = [[] for _ in range(len(openings))]
        if room_polys:
            tree = shapely.STRtree(room_polys)
            oi, ri = tree.query(
                shapely.buffer(openings, cfg.opening_cut_m, cap_style="flat"),
                predicate="intersects",
            )
            for a, r in zip(oi.tolist(), ri.tolist()):
                touching[a].append(room_names[r])
        doors = [(openings[i], tuple(touching[i])) for i in range(len(openings))]

    props = {
        "floor": lv.floor,
        "source": "imdf",
        "imdf_level_id": lv.id,
        "imdf_ordinal": lv.ordinal,
    }
    if lv.name:
        props["name"] = lv.name
    geom = FloorGeometry(
        walkable=walkable,
        walls=tuple(wall_lines),
        rooms=tuple(zip(room_names, room_polys)),
        doors=tuple(doors),
        obstacles=tuple(p for g in obstacles for p in polygon_parts(g)),
        properties=props,
    )
    return geom, notes
