"""Floorplan images (PNG/JPEG) -> a floor's geometry, in floor metres.

Three steps, each a pure function:

1. **Calibration** (`ImageCalibration`): an affine map from pixel coordinates to floor
   metres. Pixel coordinates ``(px, py)`` are edge-based (the image spans ``[0, W] x [0,
   H]``; pixel ``(c, r)`` has its centre at ``(c + 0.5, r + 0.5)``), with rows growing
   downward; floor y grows upward (GIS convention), so every calibration is a similarity of
   the *flipped* image. It comes from a scale, origin and rotation (`ImageCalibration.
   from_scale`), from two or more control points (`ImageCalibration.from_control_points`, a
   least-squares similarity whose residual is reported), or from an IPIN-style ``--cal``
   line (`CalLine`, `ImageCalibration.from_cal`) through a `pfsurvey.io.georef.Georef`.
2. **Walkable pixels** (`walkable_mask`): by colour (``walkable_color`` / ``wall_color``
   within ``color_tol``) or, by default, Otsu's threshold on the luminance
   (`skimage.filters.threshold_otsu`; the bright side is walkable), after compositing any
   transparency over white. Walkable pieces that touch the image border are the outside of
   the building (``border_outside``). Then cleaned: non-walkable blobs wholly inside walkable space
   and smaller than ``text_max_area_m2`` and ``text_max_px`` across (text labels, thin
   marks) become walkable, and so do the strokes of labels that touch a drawn shape (the
   thin parts of the non-walkable pixels, at most ``mark_max_width_px`` wide, that an
   opening removes, when as short and small as a glyph), and
   walkable specks under ``min_island_m2`` are dropped (connected components by
   `scipy.ndimage.label`: non-walkable 8-connected, walkable 4-connected, as the tracing
   below sees them). Neither step
   can close a gap in a wall, so doors stay open; the only step that moves a boundary, the
   simplification, is held to half of ``door_min_m``.
3. **Vectorising** (`vectorise`): the mask's boundary is traced on the pixel edges by
   marching squares (`skimage.measure.find_contours` at level 0.5), each ring simplified
   by Douglas-Peucker (`shapely.simplify`, topology kept), holes assigned to the smallest
   ring holding them (`shapely.STRtree`), mapped to floor metres (`shapely.transform`).
   Walls are then every boundary segment of the walkable area, as the ILC20 GeoJSON path
   (`pfsurvey.io.ilc_floor`) makes them, so the filters see one floorplan model; each
   connected walkable piece is a room (``floor``, or ``area0``.. when there are several),
   the holes are obstacles.

`read_floorplan_image` runs the three and returns the `FloorGeometry` with an
`ImageReport` of what was kept and dropped. `parse_control_points`, `parse_cal`,
`parse_pixel` and `parse_color` parse the command line's option strings, and
`calibration_from_options` turns the options into one calibration.

Examples
--------
>>> cal = ImageCalibration.from_control_points([(0, 100, 0, 0), (200, 0, 20, 10)])
>>> [round(v, 6) for v in cal.to_floor([0, 200], [100, 0])[0]]
[0.0, 20.0]
>>> round(cal.m_per_px, 6)
0.1
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon

from pfsurvey.config_image import ImageConfig
from pfsurvey.errors import InputError
from pfsurvey.floorplan.geojson import FloorGeometry
from pfsurvey.io.georef import Georef

__all__ = [
    "CalLine",
    "ImageCalibration",
    "IMAGE_OPTIONS",
    "calibration_from_options",
    "image_size",
    "read_image_floors",
    "parse_pixel",
    "ImageReport",
    "parse_cal",
    "parse_color",
    "parse_control_points",
    "read_floorplan_image",
    "read_image",
    "vectorise",
    "walkable_mask",
]


# --------------------------------------------------------------------------- calibration


@dataclass(frozen=True)
class CalLine:
    """An IPIN-style calibration line: where the image centre lies and how it is turned.

    Attributes
    ----------
    lat, lon : float, deg
        WGS-84 position of the image centre (pixel ``(W/2, H/2)``).
    rotation_deg : float
        Bearing of the image's up direction (towards row 0), degrees clockwise from true
        north (0: north up).
    m_per_px : float
        Metres per pixel (> 0).
    """

    lat: float
    lon: float
    rotation_deg: float
    m_per_px: float


@dataclass(frozen=True)
class ImageCalibration:
    """Pixel -> floor metres: ``x = a px + b py + c``, ``y = d px + e py + f``.

    Attributes
    ----------
    affine : (a, b, c, d, e, f)
        The map above; for a similarity of the flipped image ``d == b`` and ``e == -a``.
    residual_m : float
        Largest distance between a control point's floor position and where the fit puts
        it, m (0 for the exact calibrations).
    rms_m : float
        Root mean square of those distances, m.
    method : str
        ``scale``, ``control-points`` or ``cal``.
    """

    affine: tuple[float, float, float, float, float, float]
    residual_m: float = 0.0
    rms_m: float = 0.0
    method: str = "scale"

    @property
    def m_per_px(self) -> float:
        """Scale, metres per pixel (the square root of the affine's |determinant|)."""
        a, b, _, d, e, _ = self.affine
        return math.sqrt(abs(a * e - b * d))

    @property
    def rotation_deg(self) -> float:
        """Direction of the image's +px axis, degrees counter-clockwise from floor +x."""
        a, _, _, d, _, _ = self.affine
        return math.degrees(math.atan2(d, a))

    def to_floor(self, px, py) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (array_like of one shape) -> floor x, y (m)."""
        a, b, c, d, e, f = self.affine
        px = np.asarray(px, dtype=float)
        py = np.asarray(py, dtype=float)
        return a * px + b * py + c, d * px + e * py + f

    def to_pixel(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Floor metres (array_like of one shape) -> pixel coordinates ``px, py``."""
        a, b, c, d, e, f = self.affine
        det = a * e - b * d
        x = np.asarray(x, dtype=float) - c
        y = np.asarray(y, dtype=float) - f
        return (e * x - b * y) / det, (a * y - d * x) / det

    # ---------------------------------------------------------------- constructors
    @classmethod
    def from_scale(
        cls,
        m_per_px: float,
        origin_px: tuple[float, float],
        rotation_deg: float = 0.0,
        where: str = "--scale-m-per-px",
    ) -> ImageCalibration:
        """A scale, the pixel of the floor origin, and a rotation.

        Parameters
        ----------
        m_per_px : float
            Metres per pixel, > 0.
        origin_px : (px, py)
            Pixel coordinates of floor ``(0, 0)`` (the CLI's default is the image's
            bottom-left corner ``(0, H)``).
        rotation_deg : float
            Direction of the image's +px axis (to the right), degrees counter-clockwise
            from floor +x.
        where : str
            Named in the error.

        Raises
        ------
        InputError
            For a scale that is zero, negative or not finite.
        """
        s = float(m_per_px)
        if not math.isfinite(s) or s <= 0:
            raise InputError(where, f"scale must be a positive number of m/px, got {m_per_px!r}")
        u0, v0 = (float(v) for v in origin_px)
        th = math.radians(float(rotation_deg))
        p, q = s * math.cos(th), s * math.sin(th)
        return cls((p, q, -p * u0 - q * v0, q, -p, -q * u0 + p * v0), method="scale")

    @classmethod
    def from_control_points(
        cls,
        points,
        max_residual_m: float = 1.0,
        where: str = "--control-points",
    ) -> ImageCalibration:
        """Least-squares similarity of the flipped image through control points.

        Parameters
        ----------
        points : (n, 4) array_like
            ``px, py, x, y`` per point: pixel coordinates and floor metres; n >= 2.
        max_residual_m : float
            Refuse a fit that misses any point by more than this, m.
        where : str
            Named in the error.

        Returns
        -------
        ImageCalibration
            With ``residual_m`` (largest miss) and ``rms_m``; exact for two points.

        Raises
        ------
        InputError
            Fewer than two points, two that coincide (in pixels or in metres), three or
            more on one line (they cannot tell a mirrored or sheared image from a true one:
            give one off the line, or only two), or a miss over ``max_residual_m``.
        """
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 4 or len(pts) < 2:
            raise InputError(where, "need at least two control points px,py,x,y")
        if not np.all(np.isfinite(pts)):
            raise InputError(where, "control points must be finite numbers")
        uv, xy = pts[:, :2], pts[:, 2:]
        for name, cp, unit in (("pixel", uv, "px"), ("floor", xy, "m")):
            d = np.hypot(*(cp[:, None, :] - cp[None, :, :]).transpose(2, 0, 1))
            np.fill_diagonal(d, np.inf)
            if d.min() < (1.0 if unit == "px" else 1e-3):
                i, j = np.unravel_index(np.argmin(d), d.shape)
                raise InputError(
                    where,
                    f"control points {i + 1} and {j + 1} coincide in {name} coordinates "
                    f"({d[i, j]:.3g} {unit} apart)",
                )
            if len(cp) >= 3:
                c = cp - cp.mean(axis=0)
                sv = np.linalg.svd(c, compute_uv=False)
                if sv[1] <= 1e-6 * sv[0] + 1e-9:
                    raise InputError(
                        where,
                        f"the {len(cp)} control points are collinear in {name} coordinates: "
                        "they cannot tell a mirrored or sheared image from a true one; "
                        "give one off the line, or only two",
                    )
        # unknowns p, q, tx, ty: x = p u + q v + tx, y = q u - p v + ty
        u, v = uv[:, 0], uv[:, 1]
        n = len(pts)
        A = np.zeros((2 * n, 4))
        A[0::2] = np.column_stack([u, v, np.ones(n), np.zeros(n)])
        A[1::2] = np.column_stack([-v, u, np.zeros(n), np.ones(n)])
        rhs = xy.reshape(-1)
        sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
        p, q, tx, ty = (float(val) for val in sol)
        cal = cls((p, q, tx, q, -p, ty), method="control-points")
        fx, fy = cal.to_floor(u, v)
        miss = np.hypot(fx - xy[:, 0], fy - xy[:, 1])
        worst = int(np.argmax(miss))
        if miss[worst] > max_residual_m:
            raise InputError(
                where,
                f"control point {worst + 1} disagrees with the fitted similarity by "
                f"{miss[worst]:.2f} m (> {max_residual_m:g} m; residuals "
                f"{', '.join(f'{m:.2f}' for m in miss)} m): a mistyped point, or an image "
                "that is not to scale",
            )
        return cls(
            cal.affine,
            residual_m=float(miss.max()),
            rms_m=float(np.sqrt(np.mean(miss**2))),
            method="control-points",
        )

    @classmethod
    def from_cal(
        cls,
        cal: CalLine,
        image_size_px: tuple[int, int],
        georef: Georef | None = None,
        where: str = "--cal",
    ) -> tuple[ImageCalibration, Georef]:
        """An IPIN-style calibration line, through the floor's georeference.

        Parameters
        ----------
        cal : CalLine
        image_size_px : (W, H)
            Image width and height, px.
        georef : Georef, optional
            The floor's georeference (building.toml ``[georef.<floor>]``); without one the
            floor frame is put at the image centre, +x east, and that georeference returned.
        where : str
            Named in the error.

        Returns
        -------
        calibration : ImageCalibration
        georef : Georef
            The one used (to be written for a new floor).
        """
        if not math.isfinite(cal.m_per_px) or cal.m_per_px <= 0:
            raise InputError(where, f"scale must be a positive number of m/px, got {cal.m_per_px}")
        if georef is None:
            georef = Georef(cal.lat, cal.lon, 0.0)
        xc, yc = georef.to_floor(cal.lat, cal.lon)
        # image up at bearing beta (clockwise from north) is 90 - beta counter-clockwise from
        # east, and 90 - beta - georef.rotation_deg from floor +x; image right is 90 deg less
        rot = -cal.rotation_deg - georef.rotation_deg
        w, h = image_size_px
        base = cls.from_scale(cal.m_per_px, (w / 2.0, h / 2.0), rot, where=where)
        a, b, c, d, e, f = base.affine
        return cls((a, b, c + float(xc), d, e, f + float(yc)), method="cal"), georef


# --------------------------------------------------------------------------- option parsing


def _numbers(text: str, n: int | None, where: str, what: str) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise InputError(
            where, f"{what}: expected numbers separated by commas, got {text!r}"
        ) from None
    if n is not None and len(vals) != n:
        raise InputError(where, f"{what}: expected {n} numbers, got {len(vals)} in {text!r}")
    if not all(math.isfinite(v) for v in vals):
        raise InputError(where, f"{what}: numbers must be finite, got {text!r}")
    return vals


def parse_control_points(text: str, where: str = "--control-points") -> np.ndarray:
    """Parse ``"px,py,x,y;px,py,x,y[;...]"`` into an ``(n, 4)`` float array.

    Raises
    ------
    InputError
        For a point without four numbers, or fewer than two points.
    """
    items = [t for t in (s.strip() for s in str(text).split(";")) if t]
    pts = [_numbers(t, 4, where, f"control point {i + 1}") for i, t in enumerate(items)]
    if len(pts) < 2:
        raise InputError(where, f"need at least two control points px,py,x,y; got {len(pts)}")
    return np.asarray(pts, dtype=float)


def parse_cal(text: str, where: str = "--cal") -> CalLine:
    """Parse the IPIN-style line ``"lat,lon,rotation_deg,m_per_px"`` (see `CalLine`).

    Raises
    ------
    InputError
        For anything but four numbers, a latitude outside [-90, 90], a longitude outside
        [-180, 180], or a scale that is zero or negative.
    """
    lat, lon, rot, s = _numbers(str(text), 4, where, "calibration lat,lon,rotation_deg,m_per_px")
    if not -90 <= lat <= 90 or not -180 <= lon <= 180:
        raise InputError(where, f"latitude/longitude out of range: {lat}, {lon}")
    if s <= 0:
        raise InputError(where, f"scale must be a positive number of m/px, got {s:g}")
    return CalLine(lat, lon, rot, s)


def parse_pixel(text: str, where: str = "--origin-px") -> tuple[float, float]:
    """Parse ``"px,py"``."""
    u, v = _numbers(str(text), 2, where, "pixel px,py")
    return u, v


def parse_color(text: str, where: str = "--walkable-color") -> tuple[int, int, int]:
    """Parse ``"#rrggbb"``, ``"rrggbb"`` or ``"r,g,b"`` (0-255) into an RGB triple."""
    t = str(text).strip()
    h = t[1:] if t.startswith("#") else t
    if len(h) == 6 and all(ch in "0123456789abcdefABCDEF" for ch in h):
        return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)
    vals = _numbers(t, 3, where, "colour (#rrggbb or r,g,b)")
    if not all(0 <= v <= 255 for v in vals):
        raise InputError(where, f"colour components must be 0-255, got {t!r}")
    r, g, b = (int(round(v)) for v in vals)
    return r, g, b


def _hex(c: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*c)


# --------------------------------------------------------------------------- pixels


def read_image(path: str | Path, mode: str = "RGB") -> np.ndarray:
    """Read a PNG/JPEG (any mode), transparency composited over white.

    Parameters
    ----------
    path : path
    mode : {"RGB", "L"}
        ``RGB``: an ``(H, W, 3)`` uint8 array; ``L``: the ``(H, W)`` uint8 luminance
        (ITU-R 601: ``(299 R + 587 G + 114 B) / 1000``, Pillow's).

    Raises
    ------
    InputError
        When the file is missing or is not an image Pillow can decode.
    """
    from PIL import Image

    path = Path(path)
    Image.MAX_IMAGE_PIXELS = None  # a large floorplan is not a decompression bomb
    try:
        with Image.open(path) as im:
            im.load()
            if im.mode in ("RGBA", "LA", "PA", "RGBa", "La") or "transparency" in im.info:
                rgba = im.convert("RGBA")
                im = Image.alpha_composite(Image.new("RGBA", rgba.size, "white"), rgba)  # type: ignore[assignment]
                del rgba
            out = im.convert(mode)
    except FileNotFoundError:
        raise InputError(path, "floorplan image not found") from None
    except Exception as exc:  # Pillow raises several types for a bad file
        raise InputError(path, f"cannot read the image: {exc}") from None
    return np.asarray(out)


@dataclass(frozen=True)
class ImageReport:
    """What `read_floorplan_image` kept and dropped (areas in m^2).

    Attributes
    ----------
    size_px : (W, H)
    m_per_px : float
    selection : str
        How walkable pixels were chosen (colour and tolerance, or the Otsu threshold).
    walkable_m2 : float
    walls, rooms, obstacles : int
    residual_m : float
        The calibration's largest control-point miss, m.
    dropped : tuple of str
        One line per cleaning step that changed something.
    """

    size_px: tuple[int, int]
    m_per_px: float
    selection: str
    walkable_m2: float
    walls: int
    rooms: int
    obstacles: int
    residual_m: float
    dropped: tuple[str, ...] = field(default_factory=tuple)

    def lines(self) -> list[str]:
        """The summary a command prints."""
        w, h = self.size_px
        out = [
            f"image {w} x {h} px at {self.m_per_px:.4g} m/px; walkable pixels by {self.selection}",
            f"walkable {self.walkable_m2:.1f} m^2, {self.walls} walls, {self.rooms} rooms, "
            f"0 doors, {self.obstacles} obstacles; calibration residual {self.residual_m:.3f} m",
        ]
        return out + [f"dropped: {d}" for d in self.dropped]


def _luma(rgb: np.ndarray) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.fromarray(np.ascontiguousarray(rgb), "RGB").convert("L"))


def _near(rgb: np.ndarray, color: tuple[int, int, int], tol: float) -> np.ndarray:
    """Pixels within RGB distance ``tol`` of ``color`` (bool ``(H, W)``)."""
    acc = np.zeros(rgb.shape[:2], np.int32)
    for k in range(3):
        d = rgb[..., k].astype(np.int32)
        d -= int(color[k])
        d *= d
        acc += d
    return acc <= tol * tol


def walkable_mask(
    pixels: np.ndarray,
    m_per_px: float,
    walkable_color: tuple[int, int, int] | None = None,
    wall_color: tuple[int, int, int] | None = None,
    cfg: ImageConfig | None = None,
) -> tuple[np.ndarray, str, list[str]]:
    """Walkable pixels of an image, cleaned.

    Parameters
    ----------
    pixels : (H, W, 3) uint8 RGB, or (H, W) uint8 luminance (Otsu only)
        As `read_image` gives them (transparency already composited over white).
    m_per_px : float
        Metres per pixel (turns the m^2 thresholds into pixel counts).
    walkable_color, wall_color : (r, g, b), optional
        ``walkable_color``: walkable pixels are those within ``cfg.color_tol`` of it (and,
        with ``wall_color`` too, not within it of that). ``wall_color`` alone: every
        opaque pixel not near it is walkable. Neither: Otsu's threshold on the luminance
        of the pixels, the bright side walkable. Transparent pixels are composited over white
        first; with ``cfg.border_outside``, walkable pieces touching the image border are
        the outside of the building and are dropped.
    cfg : ImageConfig, optional

    Returns
    -------
    mask : (H, W) bool
    selection : str
        How the pixels were chosen, for messages.
    dropped : list of str
        What the cleaning changed.
    """
    from scipy import ndimage
    from skimage.filters import threshold_otsu

    cfg = cfg or ImageConfig()
    if (walkable_color is not None or wall_color is not None) and pixels.ndim != 3:
        raise ValueError("a colour choice needs RGB pixels")
    rgb = pixels
    if walkable_color is not None:
        mask = _near(rgb, walkable_color, cfg.color_tol)
        selection = f"colour {_hex(walkable_color)} within {cfg.color_tol:g}"
        if wall_color is not None:
            mask &= ~_near(rgb, wall_color, cfg.color_tol)
            selection += f", not wall colour {_hex(wall_color)}"
    elif wall_color is not None:
        mask = ~_near(rgb, wall_color, cfg.color_tol)
        selection = f"not wall colour {_hex(wall_color)} within {cfg.color_tol:g}"
    else:
        lum = pixels if pixels.ndim == 2 else _luma(pixels)
        hist = ndimage.histogram(lum, 0, 255, 256).astype(np.int64)
        if np.count_nonzero(hist) < 2:
            thr = 127.0
        else:
            thr = float(threshold_otsu(hist=hist))
        mask = lum > thr
        del lum
        selection = f"Otsu threshold {thr:.0f} on luminance (bright walkable)"
    del rgb
    dropped: list[str] = []
    px_area = m_per_px * m_per_px
    if cfg.border_outside:
        # walkable pieces (4-connected, as traced) joined to the image border: the outside
        lab, n = ndimage.label(mask)
        if n:
            border = np.zeros(n + 1, bool)
            border[np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))] = True
            border[0] = False
            if border.any():
                out = border[lab]
                n_out = int(out.sum())
                mask &= ~out
                del out
                dropped.append(
                    f"{n_out * px_area:.1f} m^2 of walkable-coloured pixels joined to the image "
                    "border taken as outside the building (floorplan_image.border_outside)"
                )
        del lab
    hole_px = int(cfg.text_max_area_m2 / px_area)
    if hole_px >= 1:
        # non-walkable blobs 8-connected (a one-pixel diagonal wall stays whole), not
        # touching the image border, of at most hole_px pixels and text_max_px across:
        # text and marks (a free-standing wall piece is longer)
        small = _small_components(
            ~mask, hole_px, eight=True, keep_border=True, max_extent_px=cfg.text_max_px
        )
        if small.any():
            n_small = int(small.sum())
            mask |= small
            dropped.append(
                f"{n_small * px_area:.2f} m^2 of small non-walkable marks inside walkable "
                f"space (text labels, marks: blobs under {cfg.text_max_area_m2:g} m^2 and "
                f"{cfg.text_max_px} px across) made walkable"
            )
        del small
    if hole_px >= 1 and cfg.mark_max_width_px > 0:
        # strokes of labels that touch a drawn shape: the thin parts of the non-walkable
        # pixels (what an opening by a (w+1)-square removes), short and small as a glyph is
        k = int(cfg.mark_max_width_px) + 1
        solid = ~mask
        thick = ndimage.binary_opening(solid, structure=np.ones((k, k), bool), border_value=1)
        thin = solid & ~thick
        del solid, thick
        strokes = _small_components(
            thin, hole_px, eight=True, keep_border=True, max_extent_px=cfg.text_max_px
        )
        del thin
        if strokes.any():
            n_small = int(strokes.sum())
            mask |= strokes
            # what is left of such a label may now stand alone in walkable space
            rest = _small_components(
                ~mask, hole_px, eight=True, keep_border=True, max_extent_px=cfg.text_max_px
            )
            n_small += int(rest.sum())
            mask |= rest
            dropped.append(
                f"{n_small * px_area:.2f} m^2 of thin strokes (at most "
                f"{cfg.mark_max_width_px} px wide and {cfg.text_max_px} px long: labels "
                "touching a drawn shape, and what they leave alone) made walkable"
            )
        del strokes
    island_px = int(cfg.min_island_m2 / px_area)
    if island_px >= 1:
        specks = _small_components(mask, island_px, eight=False, keep_border=False)
        if specks.any():
            n_sp = int(specks.sum())
            mask &= ~specks
            dropped.append(
                f"{n_sp * px_area:.2f} m^2 of walkable specks (pieces under "
                f"{cfg.min_island_m2:g} m^2) dropped"
            )
    return mask, selection, dropped


def _small_components(
    m: np.ndarray, max_px: int, eight: bool, keep_border: bool, max_extent_px: int = 0
) -> np.ndarray:
    """Pixels of the connected components of ``m`` with at most ``max_px`` pixels (bool);
    with ``max_extent_px`` > 0 also no longer or wider than that; with ``keep_border``,
    components touching the image border are never "small"."""
    from scipy import ndimage

    structure = np.ones((3, 3), bool) if eight else None
    lab, n = ndimage.label(m, structure=structure)
    if n == 0:
        return np.zeros(m.shape, bool)
    sizes = np.zeros(n + 1, np.int64)
    sizes[1:] = ndimage.histogram(lab, 1, n, n)
    small = sizes <= max_px
    small[0] = False
    if max_extent_px > 0 and small.any():
        for k, sl in enumerate(ndimage.find_objects(lab), start=1):
            if small[k] and sl is not None:
                ext = max(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start)
                small[k] = ext <= max_extent_px
    if keep_border:
        edge = np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])
        small[np.unique(edge)] = False
    return small[lab]


# --------------------------------------------------------------------------- vectorising


def vectorise(
    mask: np.ndarray,
    calibration: ImageCalibration,
    tol_px: float = 0.5,
    offset_px: float = 0.0,
) -> Polygon | MultiPolygon:
    """Trace a walkable mask into polygons in floor metres.

    Parameters
    ----------
    mask : (H, W) bool
    calibration : ImageCalibration
    tol_px : float
        Douglas-Peucker tolerance, px.
    offset_px : float
        Grow every walkable piece by this much, px (mitred), towards the middle of the
        drawn lines round it; where two grown pieces would meet, their overlap (and a margin) is cut from both.

    Returns
    -------
    Polygon or MultiPolygon, m (empty when the mask is)
    """
    from skimage.measure import find_contours

    if not mask.any():
        return MultiPolygon()
    padded = np.pad(mask, 1).view(np.uint8)
    # walkable 4-connected, background 8-connected ("low" fully connected), as the holes
    contours = find_contours(padded, 0.5, fully_connected="low")
    rings = []
    for c in contours:
        if len(c) < 4:
            continue
        # (row, col) of the padded array -> edge-based pixel coordinates (px, py)
        ring = np.column_stack([c[:, 1] - 0.5, c[:, 0] - 0.5])
        rings.append(ring)
    if not rings:
        return MultiPolygon()
    idx = np.repeat(np.arange(len(rings)), [len(r) for r in rings])
    polys = shapely.polygons(shapely.linearrings(np.vstack(rings), indices=idx))
    # a ring's orientation tells exterior from hole: the sign of its shoelace area in pixel
    # coordinates, compared with the largest ring's, which is always an exterior
    signed = np.array([_signed_area(r) for r in rings])
    outer_sign = np.sign(signed[np.argmax(np.abs(signed))])
    is_ext = np.sign(signed) == outer_sign
    ext, holes = polys[is_ext], polys[~is_ext]
    areas = shapely.area(ext)
    children: list[list] = [[] for _ in range(len(ext))]
    if len(holes):
        tree = shapely.STRtree(ext)
        hi, ei = tree.query(holes, predicate="within")
        best: dict[int, int] = {}
        for h, e in zip(hi.tolist(), ei.tolist()):
            if h not in best or areas[e] < areas[best[h]]:
                best[h] = e
        for h, e in best.items():
            children[e].append(holes[h].exterior)
    # the pieces are disjoint by construction (walkable 4-connected, the rest 8-connected):
    # simplify them together so that no two come to touch (GEOS's topology-preserving
    # simplifier checks every ring against every other)
    multi = MultiPolygon([Polygon(p.exterior, children[e]) for e, p in enumerate(ext)])
    if tol_px > 0:
        multi = shapely.simplify(multi, tol_px, preserve_topology=True)
    parts = [q for p in _polygons(multi) for q in _polygons(shapely.make_valid(p))]
    if offset_px > 0:
        # each piece on its own, then together: pieces closer than 2 offset_px would merge
        grown = [p.buffer(offset_px, join_style="mitre", mitre_limit=2.0) for p in parts]
        parts = _separate(grown, 0.05)
    a, b, c, d, e, f = calibration.affine
    mat = np.array([[a, d], [b, e]])
    off = np.array([c, f])
    parts = [shapely.transform(p, lambda xy: xy @ mat + off) for p in parts]
    return parts[0] if len(parts) == 1 else MultiPolygon(parts)


def _separate(polys: list[Polygon], gap: float) -> list[Polygon]:
    """``polys`` less, for every two that overlap, their overlap grown by ``gap`` (so that
    the pieces stay apart, as the pixels they came from were)."""
    if len(polys) < 2:
        return polys
    tree = shapely.STRtree(polys)
    a, b = tree.query(polys, predicate="intersects")
    keep = a < b
    cut: dict[int, list] = {}
    for i, j in zip(a[keep].tolist(), b[keep].tolist()):
        lens = polys[i].intersection(polys[j]).buffer(gap)
        cut.setdefault(i, []).append(lens)
        cut.setdefault(j, []).append(lens)
    out = []
    for i, p in enumerate(polys):
        q = p.difference(shapely.union_all(cut[i])) if i in cut else p
        out.extend(_polygons(shapely.make_valid(q)))
    return out


def _signed_area(c: np.ndarray) -> float:
    x, y = c[:, 0], c[:, 1]
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


def _polygons(g) -> list[Polygon]:
    if isinstance(g, Polygon):
        return [g] if not g.is_empty else []
    if hasattr(g, "geoms"):
        return [p for sub in g.geoms for p in _polygons(sub)]
    return []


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
    pfsurvey.io.floorplan_import.FormatResult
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

    from pfsurvey.io.floorplan_import import FloorImport, FormatResult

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
