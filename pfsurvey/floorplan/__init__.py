"""Floorplans: GeoJSON I/O (`geojson`), the queryable `Floorplan` model (`model`) and its
numba kernels (`kernels`)."""

from pfsurvey.floorplan.geojson import KINDS, FloorGeometry, read_floorplan, write_floorplan
from pfsurvey.floorplan.model import Floorplan, walls_from_geometry

__all__ = [
    "Floorplan",
    "FloorGeometry",
    "KINDS",
    "read_floorplan",
    "walls_from_geometry",
    "write_floorplan",
]
