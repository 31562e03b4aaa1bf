"""Floorplans: GeoJSON I/O, the queryable `Floorplan` model and its numba kernels.

Modules `geojson`, `model` and `kernels`; where floorplans come from: docs/recording.md."""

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
