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

from pfsurvey.floorplan.image.calibration import (
    CalLine,
    ImageCalibration,
    parse_cal,
    parse_color,
    parse_control_points,
    parse_pixel,
)
from pfsurvey.floorplan.image.pixels import (
    ImageReport,
    read_image,
    walkable_mask,
)
from pfsurvey.floorplan.image.reader import (
    IMAGE_OPTIONS,
    calibration_from_options,
    image_size,
    read_floorplan_image,
    read_image_floors,
)
from pfsurvey.floorplan.image.trace import (
    vectorise,
)

__all__ = [
    "CalLine",
    "IMAGE_OPTIONS",
    "ImageCalibration",
    "ImageReport",
    "calibration_from_options",
    "image_size",
    "parse_cal",
    "parse_color",
    "parse_control_points",
    "parse_pixel",
    "read_floorplan_image",
    "read_image",
    "read_image_floors",
    "vectorise",
    "walkable_mask",
]
