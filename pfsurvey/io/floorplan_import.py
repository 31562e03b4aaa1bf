"""``pfsurvey import-floorplan``: write or update a building's floors from a floorplan source.

`import_floorplan` dispatches on the format to a *reader* (`READERS`), then writes what it
returns. A reader is a function::

    reader(src: Path, floor: str | None, cfg: Config, **options) -> FormatResult

that reads and checks everything and writes nothing; `FormatResult.floors` is a list of
`FloorImport` ``(floor, geometry, georef, source_image)`` tuples:

* ``floor``: the floor id (``[A-Za-z0-9_.-]+``);
* ``geometry``: a `pfsurvey.floorplan.geojson.FloorGeometry` in floor metres;
* ``georef``: a `pfsurvey.io.georef.Georef` or None (then an existing ``[georef.<floor>]`` is
  kept, or ``--georef`` gives one);
* ``source_image``: the image the floor was drawn from, or None. It is copied to
  ``floors/<floor>/source_image.png`` (PNG; other formats are converted) and placed by the
  geometry's ``properties["image_affine"]``: six numbers ``[a, b, c, d, e, f]`` taking a
  pixel position (``u`` to the right, ``v`` downward, in pixels, ``(0, 0)`` the top-left
  corner of the top-left pixel) to floor metres: ``x = a*u + b*v + c``, ``y = d*u + e*v + f``,
  and optionally ``properties["image_size_px"]`` ``[width, height]``
  (`pfsurvey.floorplan.files`). `pfsurvey.floorplan.draw` draws it under the plan so placed;
  the report's other figures use it when it is axis-aligned (``b == d == 0``).

Formats: ``imdf`` (`pfsurvey.io.imdf`), ``geojson`` (a floorplan already in the building
contract, `pfsurvey.floorplan.geojson`) and ``image`` (a calibrated floorplan image,
`pfsurvey.floorplan.image`).

Writing (`write_floors`): every floor's ``floorplan.geojson`` (atomic), its source image and
last ``building.toml``, merged with the one ``bdir`` holds: its walks, other floors and their
``north_deg`` / georeference are kept. A floor with a georeference gets ``north_deg`` =
its true north (`Georef.true_north_deg`; magnetic declination is left to the heading
estimate, as for ILC20). Nothing is written when a reader or the checks before writing raise.
"""

from __future__ import annotations

import dataclasses
import re
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pfsurvey.config import Config
from pfsurvey.errors import InputError
from pfsurvey.floorplan.geojson import (
    read_floorplan,
    write_geometry,
)
from pfsurvey.floorplan.raster import walls_from_geometry
from pfsurvey.floorplan.readers import FloorImport, FormatResult
from pfsurvey.io.building import (
    BuildingMeta,
    floor_dir,
    read_building,
    validate_id,
    write_building_toml,
)
from pfsurvey.io.georef import Georef

__all__ = [
    "FORMATS",
    "READERS",
    "FloorImport",
    "FloorStats",
    "FormatResult",
    "FloorplanImportReport",
    "import_floorplan",
    "read_geojson_floors",
    "read_image_floors",
    "read_imdf_floors",
    "write_floors",
    "SOURCE_IMAGE",
]

#: the name under floors/<floor>/ of the image a floor was imported from
SOURCE_IMAGE = "source_image.png"
_ID_BAD = re.compile(r"[^A-Za-z0-9_.-]+")


@dataclass(frozen=True)
class FloorStats:
    """Summary of one written floor: walkable m², wall segments, doors, rooms, obstacles."""

    floor: str
    walkable_m2: float
    walls: int
    doors: int
    rooms: int
    obstacles: int
    replaced: bool
    walks_kept: int
    georef: Georef | None


@dataclass
class FloorplanImportReport:
    """Result of `import_floorplan`; `lines` is the printed summary."""

    building: str
    bdir: Path
    fmt: str
    floors: list[FloorStats]
    dropped: list[tuple[str, int, str]]
    notes: list[str]
    elapsed_s: float = 0.0

    def lines(self) -> list[str]:
        """The summary: one line per floor, then what was dropped and why."""
        out = [
            f"imported {len(self.floors)} floor(s) from {self.fmt} into building "
            f"{self.building} ({self.bdir}) in {self.elapsed_s:.2f} s"
        ]
        for s in self.floors:
            geo = (
                f", origin {s.georef.origin_lat:.6f}, {s.georef.origin_lon:.6f}, "
                f"rotation {s.georef.rotation_deg:g} deg"
                if s.georef
                else ", no georeference"
            )
            out.append(
                f"  floor {s.floor}: walkable {s.walkable_m2:.1f} m², {s.walls} walls, "
                f"{s.doors} doors, {s.rooms} rooms, {s.obstacles} obstacles{geo}"
                + (
                    f"; replaced the earlier plan ({s.walks_kept} walks on it kept)"
                    if s.replaced
                    else ""
                )
            )
        if self.dropped:
            out.append("dropped:")
            out += [f"  {what}: {k} ({why})" for what, k, why in self.dropped]
        out += self.notes
        return out


# --------------------------------------------------------------------------- readers


def read_imdf_floors(src: Path, floor: str | None, cfg: Config, **options: Any) -> FormatResult:
    """The ``imdf`` reader: `pfsurvey.io.imdf.read_imdf`, one floor per level."""
    from pfsurvey.io.imdf import read_imdf

    if options:
        raise ValueError(f"--format imdf takes no options {sorted(options)}")
    res = read_imdf(src, cfg.floorplan_import, floor=floor)
    return FormatResult(
        floors=[FloorImport(f.floor, f.geometry, f.georef, None) for f in res.floors],
        name=res.venue_name,
        dropped=res.dropped,
    )


def read_geojson_floors(src: Path, floor: str | None, cfg: Config, **options: Any) -> FormatResult:
    """The ``geojson`` reader: a floorplan GeoJSON already in local metres (the building
    contract, `pfsurvey.floorplan.geojson`), validated by `read_floorplan`.

    The floor id: ``floor``, else the file's ``properties.floor``, else its name (the
    folder's name for a file called ``floorplan.geojson``).
    """
    if options:
        raise ValueError(f"--format geojson takes no options {sorted(options)}")
    geom = read_floorplan(src)
    fid = floor or geom.properties.get("floor")
    if not fid:
        stem = src.parent.name if src.stem == "floorplan" else src.stem
        fid = _ID_BAD.sub("_", stem).strip("_.") or "F1"
    validate_id(str(fid), "floor", src)
    props = {
        **geom.properties,
        "floor": str(fid),
        "source": geom.properties.get("source", "geojson"),
    }
    return FormatResult(
        floors=[FloorImport(str(fid), dataclasses.replace(geom, properties=props), None, None)]
    )


def read_image_floors(src: Path, floor: str | None, cfg: Config, **options: Any) -> FormatResult:
    """The ``image`` reader: `pfsurvey.floorplan.image.read_image_floors` (a calibrated
    floorplan image; its options are `pfsurvey.floorplan.image.IMAGE_OPTIONS`)."""
    from pfsurvey.floorplan import image

    return image.read_image_floors(src, floor, cfg, **options)


Reader = Callable[..., FormatResult]

#: format name -> reader
READERS: dict[str, Reader] = {
    "imdf": read_imdf_floors,
    "geojson": read_geojson_floors,
    "image": read_image_floors,
}
FORMATS = tuple(READERS)


# --------------------------------------------------------------------------- checks


def _check_floor(f: FloorImport, src: Path, min_walkable_m2: float) -> None:
    validate_id(f.floor, "floor", src)
    if ".." in f.floor:
        raise InputError(src, f"invalid floor id {f.floor!r}: ids may not contain '..'")
    area = float(f.geometry.walkable.area)
    if area < min_walkable_m2:
        x0, y0, x1, y1 = f.geometry.walkable.bounds
        degrees = -180 <= x0 <= x1 <= 180 and -90 <= y0 <= y1 <= 90 and max(x1 - x0, y1 - y0) < 0.1
        why = (
            "its coordinates look like lon/lat degrees; this format takes floor metres"
            if degrees and area > 0 and (x0, y0) != (0.0, 0.0)
            else "a wrong category table or colour choice, or not metres?"
        )
        raise InputError(
            src,
            f"floor {f.floor}: walkable area {area:.1f} m² is under {min_walkable_m2:g} m² ({why})",
        )
    if f.source_image is not None and not Path(f.source_image).is_file():
        raise InputError(f.source_image, "source image not found")


def _building_id(
    building: str | None, existing: BuildingMeta | None, res: FormatResult, src: Path, bdir: Path
) -> str:
    if building is None:
        if existing is not None:
            building = existing.id
        else:
            cands = [res.name, bdir.resolve().name, src.stem]
            building = next(
                (c for c in (_ID_BAD.sub("_", str(x)).strip("_.") for x in cands if x) if c),
                "building",
            )
    bid = validate_id(building, "building", src)
    if existing is not None and existing.id != bid:
        raise InputError(
            bdir / "building.toml",
            f"holds building {existing.id!r}; cannot import into it as building {bid!r} "
            "(use another directory or that id)",
        )
    return bid


# --------------------------------------------------------------------------- import


def import_floorplan(
    src: str | Path,
    bdir: str | Path,
    fmt: str,
    floor: str | None = None,
    cfg: Config | None = None,
    building: str | None = None,
    georef: Georef | None = None,
    **format_options: Any,
) -> FloorplanImportReport:
    """Import floors from ``src`` into the building directory ``bdir``.

    Parameters
    ----------
    src : path
        The source: an IMDF folder or .zip, a floorplan GeoJSON, an image.
    bdir : path
        Building directory, created when missing; an existing one keeps its walks, other
        floors and their north / georeference.
    fmt : {"imdf", "geojson", "image"}
    floor : str, optional
        The floor to import (IMDF: one level by floor id or level id) or to write as
        (geojson, image).
    cfg : Config, optional
        ``floorplan_import`` (and the readers' own sections).
    building : str, optional
        Building id; default the existing one, else the IMDF venue's name, else ``bdir``'s
        name.
    georef : Georef, optional
        The georeference of every imported floor (geojson / image; IMDF has its own).
    **format_options
        Passed to the reader (the image calibration options).

    Returns
    -------
    FloorplanImportReport

    Raises
    ------
    InputError
        Naming the file (and feature) for bad input; nothing is written.
    ValueError
        For an unknown format or options the format does not take; nothing is written.
    """
    t0 = time.perf_counter()
    cfg = cfg or Config()
    src, bdir = Path(src), Path(bdir)
    if fmt not in READERS:
        raise ValueError(f"--format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    if not src.exists():
        raise InputError(src, "not found")
    if georef is not None and fmt == "imdf":
        raise ValueError("--georef does not apply to --format imdf (IMDF is in WGS-84 already)")
    btoml = bdir / "building.toml"
    existing = read_building(bdir) if btoml.exists() else None
    res = READERS[fmt](src, floor, cfg, **format_options)
    if not res.floors:
        raise InputError(src, "no floor to import")
    seen: set[str] = set()
    for f in res.floors:
        _check_floor(f, src, cfg.floorplan_import.min_walkable_m2)
        if f.floor in seen:
            raise InputError(src, f"floor {f.floor!r} twice in one import")
        seen.add(f.floor)
    if georef is not None:
        res.floors = [f._replace(georef=georef) for f in res.floors]
    bid = _building_id(building, existing, res, src, bdir)
    stats = write_floors(bdir, bid, res.floors, existing)
    return FloorplanImportReport(
        building=bid,
        bdir=bdir,
        fmt=fmt,
        floors=stats,
        dropped=res.dropped,
        notes=res.notes,
        elapsed_s=time.perf_counter() - t0,
    )


def _copy_image(src: Path, dst: Path) -> None:
    if src.suffix.lower() == ".png":
        tmp = dst.with_name(dst.name + ".tmp")
        shutil.copyfile(src, tmp)
        tmp.replace(dst)
        return
    from PIL import Image

    tmp = dst.with_name(dst.name + ".tmp")
    with Image.open(src) as im:
        im.save(tmp, format="PNG")
    tmp.replace(dst)


def write_floors(
    bdir: Path, bid: str, floors: list[FloorImport], existing: BuildingMeta | None
) -> list[FloorStats]:
    """Write each floor's floorplan (and source image), then the merged building.toml."""
    stats = []
    north = dict(existing.north_deg) if existing else {}
    geo = dict(existing.georef) if existing else {}
    names = list(existing.floors) if existing else []
    for f in floors:
        fd = floor_dir(bdir, f.floor)
        fd.mkdir(parents=True, exist_ok=True)
        g = f.geometry
        props = {**g.properties, "floor": f.floor}
        img = fd / SOURCE_IMAGE
        if f.source_image is not None:
            _copy_image(Path(f.source_image), img)
            props["source_image"] = SOURCE_IMAGE
        else:
            props.pop("source_image", None)
            props.pop("image_affine", None)
            if img.exists():  # an earlier import's picture: no longer this plan's
                img.unlink()
        write_geometry(fd / "floorplan.geojson", g, props)
        replaced = f.floor in names
        if not replaced:
            names.append(f.floor)
        if f.georef is not None:
            geo[f.floor] = f.georef
            north[f.floor] = f.georef.true_north_deg
        stats.append(
            FloorStats(
                floor=f.floor,
                walkable_m2=float(g.walkable.area),
                walls=int(walls_from_geometry(g).shape[0]),
                doors=len(g.doors),
                rooms=len(g.rooms),
                obstacles=len(g.obstacles),
                replaced=replaced,
                walks_kept=len(existing.walks_on(f.floor)) if existing else 0,
                georef=geo.get(f.floor),
            )
        )
    meta = BuildingMeta(
        id=bid,
        floors=tuple(names),
        walks=existing.walks if existing else (),
        north_deg=tuple(north.items()),
        georef=tuple(geo.items()),
    )
    if existing is not None:
        meta = dataclasses.replace(
            existing, floors=meta.floors, north_deg=meta.north_deg, georef=meta.georef, root=None
        )
    (bdir / "walks").mkdir(parents=True, exist_ok=True)
    write_building_toml(bdir, meta)
    return stats
