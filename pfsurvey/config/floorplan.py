"""The floorplan importers' config sections.

The floorplan importers' config sections: ``[floorplan_image]`` (`ImageConfig`, read by
`pfsurvey.floorplan.image`) and ``[floorplan_import]`` (`FloorplanImportConfig`, read by
`pfsurvey.io.floorplan_import` and `pfsurvey.io.imdf`), every key declared once (see
`pfsurvey.config.sections` for the form).

Category tables are comma-separated IMDF unit categories (OGC 20-094, "Unit categories"); an
entry ending in ``.*`` also matches every sub-category (``restroom.*``: ``restroom.female``,
...).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pfsurvey.config.keys import key
from pfsurvey.config.rules import COUNT, FREE, NONNEG, POS, Num, OneOf

__all__ = ["ImageConfig", "FloorplanImportConfig", "IMDF_WALKABLE", "IMDF_OPEN"]

#: IMDF unit categories a surveyor walks through (the standard's own names). Not walkable,
#: hence obstacles: wall materials (brick, column, concrete, drywall, glass, wood),
#: structure, elevator, escalator, movingwalkway, stairs, steps, opentobelow, nonpublic,
#: serverroom, storage, vegetation, road, parking, fieldofplay, walkway.island, unspecified.
IMDF_WALKABLE = (
    "auditorium,classroom,conferenceroom,firstaid,fitnessroom,foodservice,footbridge,"
    "huddleroom,kitchen,laboratory,library,lobby,lounge,mailroom,mothersroom,movietheater,"
    "office,phoneroom,platform,privatelounge,ramp,recreation,restroom,restroom.*,room,shower,"
    "smokingarea,terrace,theater,unenclosedarea,waitingroom,walkway"
)

#: walkable categories that are open space: the boundary between two such units (a
#: corridor drawn in pieces, a lobby opening onto a walkway) is no wall
IMDF_OPEN = "walkway,lobby,unenclosedarea"


@dataclass(frozen=True)
class ImageConfig:
    """``[floorplan_image]``: how a floorplan image becomes a floor (`pfsurvey.floorplan.image`)."""

    NOTE: ClassVar[str] = (
        "Floorplan images -> floors (issue 23; pfsurvey/floorplan/image.py, import-floorplan --format image)."
    )

    color_tol: float = key(
        40.0,
        Num(0, 442),
        "",
        ("largest RGB distance of a pixel that matches --walkable-color / --wall-color"),
        note=(
            "ours: a pixel matches --walkable-color / --wall-color when its RGB distance "
            "(0-255 per channel) is at most this."
        ),
    )
    border_outside: bool = key(
        True,
        FREE,
        "",
        "walkable-coloured pieces touching the image border are the outside",
        note=(
            "ours: walkable-coloured pieces that touch the image border are the outside of "
            "the building (a floorplan has a margin round it, often the colour of its "
            "corridors); transparency counts as white."
        ),
    )
    text_max_area_m2: float = key(
        1.0,
        NONNEG,
        "m^2",
        ("non-walkable blobs inside walkable space smaller than this are labels (made walkable)"),
        note=(
            "ours: non-walkable blobs wholly inside walkable space and smaller than this, "
            "m^2, are text labels or marks and become walkable (a drawn pillar is larger)."
        ),
    )
    text_max_px: int = key(
        32,
        COUNT,
        "px",
        "such blobs are labels only when at most this many pixels long and wide",
        note=(
            "ours: ... and no more than this many pixels long or wide (a glyph of a label is "
            "drawn some 8-20 px tall at any plan scale; a free-standing wall piece is longer,"
            " and stays)."
        ),
    )
    mark_max_width_px: int = key(
        2,
        NONNEG,
        "px",
        ("label strokes touching a drawn shape at most this wide become walkable (0 = off)"),
        note=(
            "ours: a label's strokes that touch a drawn shape (a shop's edge) are the "
            "non-walkable parts at most this many pixels wide, no longer than text_max_px and"
            " smaller than text_max_area_m2; they become walkable (0: off). Walls drawn this "
            "thin and this short would go too."
        ),
    )
    min_island_m2: float = key(
        4.0,
        NONNEG,
        "m^2",
        "walkable pieces smaller than this are specks and are dropped",
        note=(
            "ours: walkable pieces smaller than this, m^2, are specks (gaps between drawn "
            "shapes, the white halo round a label) and are dropped."
        ),
    )
    simplify_px: float = key(
        1.0,
        NONNEG,
        "px",
        "Douglas-Peucker tolerance of the traced boundary",
        note=(
            "ours: Douglas-Peucker tolerance of the traced boundary, px (a slanted line "
            "traced on the pixel grid zigzags by up to 0.7 px; 1 px gives walls as long as "
            "the GeoJSON's on ILC20); at most half of door_min_m."
        ),
    )
    edge_offset_px: float = key(
        0.75,
        Num(0, 5),
        "px",
        ("each traced walkable piece is grown by this towards the drawn line round it"),
        note=(
            "ours: the traced walkable boundary lies on the edge of the walkable pixels; each"
            " piece is grown by this many pixels towards the middle of the drawn line round "
            "it (half a typical anti-aliased 1.5 px line); where two grown pieces would meet,"
            " the overlap is cut from both, so a thin wall between them stays."
        ),
    )
    door_min_m: float = key(
        0.6,
        POS,
        "m",
        "the narrowest door the import keeps open",
        note=(
            "ours: the narrowest door the import keeps open, m: no cleaning step closes a "
            "gap, and the simplification moves no boundary by more than half of this."
        ),
    )
    min_walkable_m2: float = key(
        10.0,
        NONNEG,
        "m^2",
        "a walkable area under this is refused",
        note=(
            "issue 23: a walkable area under this, m^2, is refused (almost always a wrong "
            "colour choice)."
        ),
    )
    max_residual_m: float = key(
        1.0,
        POS,
        "m",
        (
            "control points that disagree with the fitted similarity by more than this, m, "
            "are refused"
        ),
        note=(
            "issue 23: control points that disagree with the fitted similarity by more than "
            "this, m, are refused."
        ),
    )


@dataclass(frozen=True)
class FloorplanImportConfig:
    """``[floorplan_import]``: ``pfsurvey import-floorplan`` (`pfsurvey.io.floorplan_import`)."""

    NOTE: ClassVar[str] = "`pfsurvey import-floorplan` (issue 23; pfsurvey/io/floorplan_import.py)."

    walkable_categories: str = key(
        IMDF_WALKABLE,
        FREE,
        "",
        (
            "IMDF unit categories a surveyor walks through (comma-separated; x.* matches "
            "sub-categories)"
        ),
        note=(
            "IMDF (OGC 20-094) unit categories a surveyor walks through: their union is the "
            "floor's walkable area and each is a room; every other unit is an obstacle. "
            'Comma-separated; an entry ending in ".*" matches the sub-categories too '
            "(restroom.* -> restroom.female, ...)."
        ),
    )
    open_categories: str = key(
        IMDF_OPEN,
        FREE,
        "",
        ("walkable categories that are open space: no wall between two adjacent such units"),
        note=(
            "ours: walkable categories that are open space: no wall between two adjacent such"
            " units."
        ),
    )
    opening_cut_m: float = key(
        0.1,
        POS,
        "m",
        ("an opening (door) cuts the unit boundaries within this distance of its line"),
        note=(
            "ours: an opening (door) cuts the unit boundaries within this distance of its "
            "line, m (flat ends: the gap is exactly as long as the opening)."
        ),
    )
    fixture_walls: bool = key(
        True,
        FREE,
        "",
        "a fixture's outline (desk, counter, kiosk) is also a wall",
        note=(
            "ours: a fixture's outline (desk, counter, kiosk) is also a wall the walker "
            "cannot cross."
        ),
    )
    min_walkable_m2: float = key(
        10.0,
        NONNEG,
        "m^2",
        "a floor whose walkable area is smaller than this is refused",
        note=(
            "issue 23: a floor whose walkable area is smaller than this is refused (a wrong "
            "category table or colour choice), m^2."
        ),
    )
    imdf_origin: str = key(
        "venue",
        OneOf(("venue", "level")),
        "",
        "origin of an IMDF floor frame: the venue's (floors stack) or each level's",
        note=(
            "ours: where an IMDF floor frame's origin lies: \"venue\" (the venue's bounding-box"
            ' bottom-left, one frame for every level, so that floors stack) or "level" (each '
            "level's own)."
        ),
    )
