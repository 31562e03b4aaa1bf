"""A floor's georeference: WGS-84 latitude/longitude <-> floor metres.

The floor frame is a local tangent plane (east-north-up, ENU) at the floor's origin on the
WGS-84 ellipsoid, turned so that the floor's +x axis points ``rotation_deg`` counter-clockwise
from east (GIS convention: y grows upward, i.e. northward at rotation 0). The conversion is
the exact geodetic -> ECEF -> ENU transform, not a spherical approximation; the ENU up
component is dropped (a floor is flat: 1 km from the origin it is 8 cm below the plane).

Stored per floor in ``building.toml``::

    [georef.F1]
    origin_lat = 49.4478
    origin_lon = 11.0847
    rotation_deg = 12.5

True north then lies at ``90 - rotation_deg`` degrees counter-clockwise from the floor's +x
axis (`Georef.true_north_deg`); magnetic north (``north_deg``) differs from it by the local
declination only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pfsurvey.errors import InputError

__all__ = ["Georef", "WGS84_A", "WGS84_F", "parse_georef", "georef_from_table"]

#: WGS-84 semi-major axis (m) and flattening
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
_E2 = WGS84_F * (2.0 - WGS84_F)

_KEYS = ("origin_lat", "origin_lon", "rotation_deg")


def _ecef(lat_rad: np.ndarray | float, lon_rad: np.ndarray | float, h: np.ndarray | float = 0.0):
    """Geodetic (rad, rad, m) -> ECEF (m), shapes broadcast."""
    s = np.sin(lat_rad)
    n = WGS84_A / np.sqrt(1.0 - _E2 * s * s)
    c = np.cos(lat_rad)
    return (n + h) * c * np.cos(lon_rad), (n + h) * c * np.sin(lon_rad), (n * (1 - _E2) + h) * s


def _geodetic(x: np.ndarray, y: np.ndarray, z: np.ndarray):
    """ECEF (m) -> geodetic latitude, longitude (rad), by Bowring's iteration (exact to 1e-12 rad)."""
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1.0 - _E2))
    for _ in range(6):
        s = np.sin(lat)
        n = WGS84_A / np.sqrt(1.0 - _E2 * s * s)
        lat = np.arctan2(z + _E2 * n * s, p)
    return lat, lon


@dataclass(frozen=True)
class Georef:
    """Where a floor frame lies on the Earth.

    Attributes
    ----------
    origin_lat, origin_lon : float
        WGS-84 latitude and longitude of the floor frame's origin, degrees.
    rotation_deg : float
        The floor's +x axis, degrees counter-clockwise from east.
    """

    origin_lat: float
    origin_lon: float
    rotation_deg: float = 0.0

    def _basis(self):
        la, lo = math.radians(self.origin_lat), math.radians(self.origin_lon)
        east = np.array([-math.sin(lo), math.cos(lo), 0.0])
        north = np.array([-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)])
        o = np.array(_ecef(la, lo), dtype=float)
        r = math.radians(self.rotation_deg)
        ex = math.cos(r) * east + math.sin(r) * north  # the floor's +x axis in ECEF
        ey = -math.sin(r) * east + math.cos(r) * north
        return o, ex, ey

    def to_floor(self, lat, lon) -> tuple[np.ndarray, np.ndarray]:
        """WGS-84 (deg, deg; arrays of one shape, on the ellipsoid) -> floor x, y (m)."""
        lat_r = np.radians(np.asarray(lat, dtype=float))
        lon_r = np.radians(np.asarray(lon, dtype=float))
        o, ex, ey = self._basis()
        px, py, pz = _ecef(lat_r, lon_r)
        d = (px - o[0], py - o[1], pz - o[2])
        return (
            d[0] * ex[0] + d[1] * ex[1] + d[2] * ex[2],
            d[0] * ey[0] + d[1] * ey[1] + d[2] * ey[2],
        )

    def to_wgs84(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Floor x, y (m; arrays of one shape) -> WGS-84 latitude, longitude (deg).

        The point of the floor plane is taken to the ellipsoid along its normal, so
        ``to_floor(*to_wgs84(x, y))`` gives back ``x, y`` to well under a millimetre within
        a few kilometres of the origin.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        o, ex, ey = self._basis()
        px, py, pz = (o[k] + x * ex[k] + y * ey[k] for k in range(3))
        lat, lon = _geodetic(px, py, pz)
        lat_d, lon_d = np.degrees(lat), np.degrees(lon)
        # one Newton correction: the plane point lies above the ellipsoid; move lat/lon so
        # that their projection onto the plane hits (x, y) exactly
        fx, fy = self.to_floor(lat_d, lon_d)
        m_per_deg_lat = math.radians(1.0) * WGS84_A * (1 - _E2)
        m_per_deg_lon = math.radians(1.0) * WGS84_A * math.cos(math.radians(self.origin_lat))
        r = math.radians(self.rotation_deg)
        de = math.cos(r) * (x - fx) - math.sin(r) * (y - fy)
        dn = math.sin(r) * (x - fx) + math.cos(r) * (y - fy)
        return lat_d + dn / m_per_deg_lat, lon_d + de / m_per_deg_lon

    @property
    def true_north_deg(self) -> float:
        """True north in the floor frame, degrees counter-clockwise from +x, in [0, 360)."""
        return (90.0 - self.rotation_deg) % 360.0

    def to_table(self) -> dict[str, float]:
        """The ``[georef.<floor>]`` table of building.toml."""
        return {k: float(getattr(self, k)) for k in _KEYS}


def georef_from_table(d: Any, path: str | Path, floor: str) -> Georef:
    """Validate a ``[georef.<floor>]`` table of ``path``.

    Raises
    ------
    InputError
        Naming the file and key, for a missing, unknown or non-numeric key, or a latitude
        outside [-90, 90] / longitude outside [-180, 180].
    """
    where = f"georef.{floor}"
    if not isinstance(d, dict):
        raise InputError(path, f"{where} must be a table of {', '.join(_KEYS)}")
    unknown = sorted(set(d) - set(_KEYS))
    if unknown:
        raise InputError(path, f"{where}: unknown key(s) {unknown}; expected {list(_KEYS)}")
    vals = {}
    for k in _KEYS:
        if k not in d:
            if k == "rotation_deg":
                vals[k] = 0.0
                continue
            raise InputError(path, f"{where}: missing key {k!r}")
        v = d[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(path, f"{where}.{k} must be a finite number of degrees, got {v!r}")
        vals[k] = float(v)
    if not -90.0 <= vals["origin_lat"] <= 90.0:
        raise InputError(path, f"{where}.origin_lat {vals['origin_lat']} is not in [-90, 90]")
    if not -180.0 <= vals["origin_lon"] <= 180.0:
        raise InputError(path, f"{where}.origin_lon {vals['origin_lon']} is not in [-180, 180]")
    return Georef(**vals)


def parse_georef(text: str, what: str = "--georef") -> Georef:
    """Parse ``LAT,LON[,ROT_DEG]`` (degrees) as given on the command line.

    Raises
    ------
    ValueError
        Naming ``what``, for anything but two or three finite numbers in range.
    """
    parts = [p.strip() for p in str(text).split(",")]
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"{what}: expected LAT,LON,ROT_DEG (degrees), got {text!r}") from None
    if len(nums) not in (2, 3) or not all(math.isfinite(v) for v in nums):
        raise ValueError(f"{what}: expected LAT,LON,ROT_DEG (degrees), got {text!r}")
    try:
        return georef_from_table(dict(zip(_KEYS, nums)), what, "cli")
    except InputError as exc:
        raise ValueError(f"{what}: {exc.problem}") from None
