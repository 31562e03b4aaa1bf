"""Floorplan image calibration: pixel -> floor metres (`ImageCalibration`).

Also the command line's option strings (see `pfsurvey.floorplan.image`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pfsurvey.errors import InputError
from pfsurvey.io.georef import Georef

__all__ = [
    "CalLine",
    "ImageCalibration",
    "parse_pixel",
    "parse_cal",
    "parse_color",
    "parse_control_points",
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
