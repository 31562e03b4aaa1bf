"""The whole image import, and the ``import-floorplan --format image`` reader.

See `pfsurvey.floorplan.image`."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from shapely.geometry import LineString, Polygon

from pfsurvey.config.floorplan import ImageConfig
from pfsurvey.errors import InputError
from pfsurvey.floorplan.geojson import FloorGeometry
from pfsurvey.floorplan.image.calibration import (
    ImageCalibration,
    parse_cal,
    parse_color,
    parse_control_points,
    parse_pixel,
)
from pfsurvey.floorplan.image.pixels import ImageReport, read_image, walkable_mask
from pfsurvey.floorplan.image.trace import _polygons, vectorise
from pfsurvey.io.georef import Georef

__all__ = [
    "IMAGE_OPTIONS",
    "calibration_from_options",
    "image_size",
    "read_image_floors",
    "read_floorplan_image",
]


# --------------------------------------------------------------------------- the whole import


def read_floorplan_image(
    path: str | Path,
    calibration: ImageCalibration,
    walkable_color: tuple[int, int, int] | None = None,
    wall_color: tuple[int, int, int] | None = None,
    tol: float | None = None,
    cfg: ImageConfig | None = None,
) -> tuple[FloorGeometry, ImageReport]:
    """Read a calibrated floorplan image into a floor's geometry.

    Parameters
    ----------
    path : path
        PNG or JPEG (any mode; transparency is composited over white).
    calibration : ImageCalibration
    walkable_color, wall_color : (r, g, b), optional
        See `walkable_mask`; neither: Otsu's threshold.
    tol : float, optional
        Colour tolerance (RGB distance); default ``cfg.color_tol``.
    cfg : ImageConfig, optional

    Returns
    -------
    geometry : FloorGeometry
        walkable area, walls (every boundary segment, as LineStrings), one room per
        connected walkable piece (``floor`` or ``area0``..), the holes as obstacles, no
        doors; ``properties`` holds ``width_m``/``height_m`` of the walkable bounds and
        ``image`` (``width_px``, ``height_px``, ``affine``, ``m_per_px``).
    report : ImageReport

    Raises
    ------
    InputError
        Naming the image: unreadable, or a walkable area under ``cfg.min_walkable_m2``
        (naming the colour choice).
    """
    cfg = cfg or ImageConfig()
    if tol is not None:
        from dataclasses import replace

        cfg = replace(cfg, color_tol=float(tol))
    path = Path(path)
    colour = walkable_color is not None or wall_color is not None
    pixels = read_image(path, "RGB" if colour else "L")
    s = calibration.m_per_px
    if not s > 0:
        raise InputError(path, "calibration has zero scale")
    h, w = pixels.shape[:2]
    mask, selection, dropped = walkable_mask(pixels, s, walkable_color, wall_color, cfg)
    del pixels
    simplify_px = min(cfg.simplify_px, cfg.door_min_m / 2.0 / s)
    walkable = vectorise(mask, calibration, simplify_px, cfg.edge_offset_px)
    del mask
    area = float(walkable.area)
    if area < cfg.min_walkable_m2:
        raise InputError(
            path,
            f"walkable area {area:.1f} m^2 is under {cfg.min_walkable_m2:g} m^2 with walkable "
            f"pixels by {selection}: almost always a wrong colour choice (check "
            "--walkable-color / --wall-color and the tolerance, or the scale)",
        )
    polys = _polygons(walkable)
    walls: list[LineString] = []
    for p in polys:
        for ring in [p.exterior, *p.interiors]:
            c = np.asarray(ring.coords)
            walls.extend(
                LineString([tuple(a), tuple(b)])
                for a, b in zip(c[:-1], c[1:])
                if not np.allclose(a, b)
            )
    obstacles = tuple(Polygon(r) for p in polys for r in p.interiors)
    rooms = tuple(("floor" if len(polys) == 1 else f"area{i}", p) for i, p in enumerate(polys))
    minx, miny, maxx, maxy = walkable.bounds
    props = {
        "width_m": round(maxx, 6),
        "height_m": round(maxy, 6),
        "source": "image",
        "image": {
            "file": path.name,
            "width_px": int(w),
            "height_px": int(h),
            "affine": [round(v, 12) for v in calibration.affine],
            "m_per_px": round(s, 9),
            "calibration": calibration.method,
            "residual_m": round(calibration.residual_m, 6),
        },
    }
    geom = FloorGeometry(
        walkable=walkable,
        walls=tuple(walls),
        rooms=rooms,
        doors=(),
        obstacles=obstacles,
        properties=props,
    )
    report = ImageReport(
        size_px=(int(w), int(h)),
        m_per_px=s,
        selection=selection,
        walkable_m2=area,
        walls=len(walls),
        rooms=len(rooms),
        obstacles=len(obstacles),
        residual_m=calibration.residual_m,
        dropped=tuple(dropped),
    )
    return geom, report


# --------------------------------------------------------------------------- command line


def image_size(path: str | Path) -> tuple[int, int]:
    """``(W, H)`` px of an image, from its header only.

    Raises
    ------
    InputError
        When the file is missing or not an image.
    """
    from PIL import Image

    path = Path(path)
    Image.MAX_IMAGE_PIXELS = None
    try:
        with Image.open(path) as im:
            return int(im.size[0]), int(im.size[1])
    except FileNotFoundError:
        raise InputError(path, "floorplan image not found") from None
    except Exception as exc:
        raise InputError(path, f"cannot read the image: {exc}") from None


def calibration_from_options(
    path: str | Path,
    scale_m_per_px: float | None = None,
    origin_px: str | None = None,
    rotation_deg: float = 0.0,
    control_points: str | None = None,
    cal: str | None = None,
    georef: Georef | None = None,
    cfg: ImageConfig | None = None,
) -> tuple[ImageCalibration, Georef | None]:
    """The calibration the command line's options give, exactly one way.

    Parameters
    ----------
    path : path
        The image (its size places the default origin and the ``--cal`` centre).
    scale_m_per_px, origin_px, rotation_deg
        ``--scale-m-per-px``, ``--origin-px "px,py"`` (default the bottom-left corner
        ``0,H``), ``--rotation-deg``.
    control_points : str
        ``--control-points "px,py,x,y;..."``.
    cal : str
        ``--cal "lat,lon,rotation_deg,m_per_px"``.
    georef : Georef, optional
        The floor's georeference, for ``--cal`` (building.toml ``[georef.<floor>]``).
    cfg : ImageConfig, optional

    Returns
    -------
    calibration : ImageCalibration
    georef : Georef or None
        For ``--cal``: the georeference used (the floor's, or a new one at the image
        centre, to be written); otherwise ``georef`` as given.

    Raises
    ------
    InputError
        Naming the image and the option: none or more than one of the three ways, or any
        error of the chosen one (see `ImageCalibration`).
    """
    cfg = cfg or ImageConfig()
    path = Path(path)
    given = [
        n
        for n, v in (
            ("--scale-m-per-px", scale_m_per_px),
            ("--control-points", control_points),
            ("--cal", cal),
        )
        if v is not None
    ]
    if len(given) != 1:
        raise InputError(
            path,
            "give exactly one calibration: --scale-m-per-px [--origin-px --rotation-deg], "
            f"--control-points or --cal (got {', '.join(given) or 'none'})",
        )
    if control_points is not None:
        where = f"{path} (--control-points)"
        pts = parse_control_points(control_points, where)
        return ImageCalibration.from_control_points(pts, cfg.max_residual_m, where), georef
    w, h = image_size(path)
    if cal is not None:
        where = f"{path} (--cal)"
        return ImageCalibration.from_cal(parse_cal(cal, where), (w, h), georef, where)
    where = f"{path} (--scale-m-per-px)"
    origin = parse_pixel(origin_px, f"{path} (--origin-px)") if origin_px else (0.0, float(h))
    assert scale_m_per_px is not None
    return ImageCalibration.from_scale(scale_m_per_px, origin, rotation_deg, where), georef


#: the calibration and colour options `read_image_floors` takes (the CLI's, snake_case)
IMAGE_OPTIONS = (
    "scale_m_per_px",
    "origin_px",
    "rotation_deg",
    "control_points",
    "cal",
    "cal_georef",
    "walkable_color",
    "wall_color",
    "color_tol",
)


def read_image_floors(src: Path, floor: str | None, cfg, **options):
    """The ``import-floorplan --format image`` reader (`pfsurvey.io.floorplan_import`).

    Parameters
    ----------
    src : Path
        The image.
    floor : str, optional
        The floor id to write (default the image's name, sanitised, else ``F1``).
    cfg : pfsurvey.config.Config
        ``floorplan_image`` is used.
    **options
        `IMAGE_OPTIONS`: ``scale_m_per_px`` (float), ``origin_px`` ("px,py"),
        ``rotation_deg`` (float), ``control_points`` ("px,py,x,y;..."), ``cal``
        ("lat,lon,rotation_deg,m_per_px"), ``cal_georef`` (Georef for ``cal``: the floor's
        own), ``walkable_color`` / ``wall_color`` ("#rrggbb" or "r,g,b"), ``color_tol``.

    Returns
    -------
    pfsurvey.floorplan.readers.FormatResult
        One floor with the image as its source image (placed by ``image_affine``), the
        georeference ``--cal`` implies (else None), and the calibration residual and what
        the cleaning dropped as notes.

    Raises
    ------
    InputError
        Naming the image (and the option): see `calibration_from_options` and
        `read_floorplan_image`.
    ValueError
        For an option this format does not take.
    """
    import re

    from pfsurvey.floorplan.readers import FloorImport, FormatResult

    bad = sorted(set(options) - set(IMAGE_OPTIONS))
    if bad:
        raise ValueError(f"--format image takes no options {bad}")
    src = Path(src)
    icfg = cfg.floorplan_image
    rot = options.get("rotation_deg")
    calib, georef = calibration_from_options(
        src,
        scale_m_per_px=options.get("scale_m_per_px"),
        origin_px=options.get("origin_px"),
        rotation_deg=0.0 if rot is None else float(rot),
        control_points=options.get("control_points"),
        cal=options.get("cal"),
        georef=options.get("cal_georef"),
        cfg=icfg,
    )
    if options.get("cal") is None:
        georef = None  # only --cal places the floor on the Earth; --georef does otherwise
    walk_c = options.get("walkable_color")
    wall_c = options.get("wall_color")
    geom, rep = read_floorplan_image(
        src,
        calib,
        walkable_color=None if walk_c is None else parse_color(walk_c, "--walkable-color"),
        wall_color=None if wall_c is None else parse_color(wall_c, "--wall-color"),
        tol=options.get("color_tol"),
        cfg=icfg,
    )
    fid = floor or (re.sub(r"[^A-Za-z0-9_.-]+", "_", src.stem).strip("_.") or "F1")
    w, h = rep.size_px
    props = {
        **geom.properties,
        "floor": fid,
        "image_affine": [float(v) for v in calib.affine],
        "image_size_px": [w, h],
    }
    notes = [
        f"calibration ({calib.method}): {calib.m_per_px:.4g} m/px, image +x at "
        f"{calib.rotation_deg:.2f} deg from floor +x, control-point residual max "
        f"{calib.residual_m:.3f} m, rms {calib.rms_m:.3f} m",
        f"walkable pixels by {rep.selection}",
    ] + [f"dropped: {d}" for d in rep.dropped]
    return FormatResult(
        floors=[FloorImport(fid, dataclasses.replace(geom, properties=props), georef, src)],
        notes=notes,
    )
