"""Reading an IMDF archive's files for `pfsurvey.io.imdf`.

A folder or a zip (`Archive`), its feature collections (`features`), LABELS objects
(`label`), category tables (`category_matcher`), floor ids (`floor_id_for`) and checked
geometries (`geom_of`)."""

from __future__ import annotations

import json
import re
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import shapely
from shapely.geometry import MultiPolygon, Polygon, shape

from pfsurvey.errors import InputError, not_utf8

__all__ = [
    "Archive",
    "POLY",
    "UNIT_CATEGORIES",
    "category_matcher",
    "features",
    "floor_id_for",
    "geom_of",
    "label",
    "polygon_parts",
    "polygonal",
]

_ID_BAD = re.compile(r"[^A-Za-z0-9_.-]+")

# --------------------------------------------------------------------------- archive


class Archive:
    """A folder or a zip: ``names()`` (base names of the root's files), ``read(name)``."""

    def __init__(self, src: Path):
        self.src = src
        self._zip: zipfile.ZipFile | None = None
        self._prefix = ""
        if src.is_dir():
            root = src
            if not (root / "manifest.json").is_file():
                subs = [d for d in src.iterdir() if d.is_dir() and (d / "manifest.json").is_file()]
                if len(subs) == 1:
                    root = subs[0]
            self._root: Path | None = root
            self._names = sorted(p.name for p in root.iterdir() if p.is_file())
        elif src.is_file():
            try:
                self._zip = zipfile.ZipFile(src)
            except (zipfile.BadZipFile, OSError) as exc:
                raise InputError(src, f"not a folder or a readable .zip: {exc}") from None
            self._root = None
            files = [n for n in self._zip.namelist() if not n.endswith("/")]
            tops = [n for n in files if n.rsplit("/", 1)[-1] == "manifest.json"]
            if tops:
                top = min(tops, key=lambda n: n.count("/"))
                self._prefix = top[: -len("manifest.json")]
            self._names = sorted(
                n[len(self._prefix) :]
                for n in files
                if n.startswith(self._prefix) and "/" not in n[len(self._prefix) :]
            )
        else:
            raise InputError(src, "IMDF archive not found (a folder or a .zip)")

    def where(self, name: str) -> str:
        if self._root is not None:
            return str(self._root / name)
        return f"{self.src}!{self._prefix}{name}"

    def names(self) -> list[str]:
        return self._names

    def read_json(self, name: str) -> Any:
        where = self.where(name)
        try:
            if self._root is not None:
                data = (self._root / name).read_bytes()
            else:
                assert self._zip is not None
                data = self._zip.read(self._prefix + name)
        except (OSError, KeyError) as exc:
            raise InputError(where, f"cannot read: {exc}") from None
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise InputError(where, not_utf8(data, exc)) from None
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(where, f"malformed JSON: {exc.msg}", line=exc.lineno) from None


def features(arc: Archive, stem: str) -> list[dict[str, Any]]:
    name = f"{stem}.geojson"
    if name not in arc.names():
        return []
    doc = arc.read_json(name)
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise InputError(arc.where(name), "not a GeoJSON FeatureCollection")
    feats = doc.get("features") or []
    for i, f in enumerate(feats):
        if not isinstance(f, dict) or not isinstance(f.get("id"), (str, int)):
            raise InputError(arc.where(name), f"feature {i}: no 'id' (IMDF features need one)")
        if not isinstance(f.get("properties") or {}, dict):
            raise InputError(arc.where(name), f"feature {f['id']}: properties is not an object")
    return feats


# --------------------------------------------------------------------------- helpers


def category_matcher(table: str) -> Callable[[str | None], bool]:
    """``table`` (comma-separated categories, ``x.*`` for x's sub-categories) as a test."""
    exact, prefixes = set(), []
    for c in (t.strip() for t in table.split(",")):
        if c.endswith(".*"):
            prefixes.append(c[:-1])
        elif c:
            exact.add(c)

    def match(cat: str | None) -> bool:
        return cat is not None and (cat in exact or any(cat.startswith(p) for p in prefixes))

    return match


def label(value: Any, language: str | None = None) -> str | None:
    """The text of an IMDF LABELS object (``{"en": "Room 101"}``): the manifest language's
    entry, else its base language's, else the first; None when empty."""
    if isinstance(value, str):
        return value.strip() or None
    if not isinstance(value, dict) or not value:
        return None
    keys = []
    if language:
        keys += [language, language.split("-")[0]]
    for k in keys:
        if isinstance(value.get(k), str) and value[k].strip():
            return value[k].strip()
    for v in value.values():
        if isinstance(v, str) and v.strip():
            return v.strip()
    return None


def floor_id_for(short_name: str | None, ordinal: int) -> str:
    """Floor id of a level: its short name sanitised to ``[A-Za-z0-9_.-]+``, else ``L<ordinal>``."""
    fid = _ID_BAD.sub("_", short_name).strip("_.") if short_name else ""
    fid = fid.replace("..", "_")
    return fid or f"L{ordinal}"


def geom_of(arc: Archive, stem: str, feat: dict[str, Any], kinds: tuple[str, ...]):
    where = arc.where(f"{stem}.geojson")
    fid = feat["id"]
    g = feat.get("geometry")
    if g is None:
        raise InputError(where, f"feature {fid} ({stem}): no geometry; expected {'/'.join(kinds)}")
    try:
        geom = shape(g)
    except Exception as exc:  # shapely raises several types for bad coordinates
        raise InputError(where, f"feature {fid} ({stem}): invalid geometry: {exc}") from None
    if geom.geom_type not in kinds:
        raise InputError(
            where, f"feature {fid} ({stem}): expected {' or '.join(kinds)}, got {geom.geom_type}"
        )
    if geom.is_empty:
        raise InputError(where, f"feature {fid} ({stem}): empty geometry")
    return geom


POLY = ("Polygon", "MultiPolygon")


def polygon_parts(g) -> list[Polygon]:
    if isinstance(g, Polygon):
        return [g] if not g.is_empty else []
    if hasattr(g, "geoms"):
        return [p for q in g.geoms for p in polygon_parts(q)]
    return []


def polygonal(g):
    """``g`` made valid, keeping only its polygons (None when nothing is left)."""
    if not g.is_valid:
        g = shapely.make_valid(g)
    parts = [p for p in polygon_parts(g) if p.area > 0]
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else MultiPolygon(parts)


#: every IMDF 1.0 unit category (OGC 20-094 "Unit categories"), to flag unknown ones
UNIT_CATEGORIES = frozenset(
    "auditorium brick classroom column concrete conferenceroom drywall elevator escalator "
    "fieldofplay firstaid fitnessroom foodservice footbridge glass huddleroom kitchen "
    "laboratory library lobby lounge mailroom mothersroom movietheater movingwalkway "
    "nonpublic office opentobelow parking phoneroom platform privatelounge ramp recreation "
    "restroom restroom.family restroom.female restroom.female.wheelchair restroom.male "
    "restroom.male.wheelchair restroom.transgender restroom.transgender.wheelchair "
    "restroom.unisex restroom.unisex.wheelchair restroom.wheelchair road room serverroom "
    "shower smokingarea stairs steps storage structure terrace theater unenclosedarea "
    "unspecified vegetation waitingroom walkway walkway.island wood".split()
)
