"""Knobs of ``pfsurvey import-floorplan`` (the ``[floorplan_import]`` section) and their rules.

Category tables are comma-separated IMDF unit categories (OGC 20-094, "Unit categories"); an
entry ending in ``.*`` also matches every sub-category (``restroom.*``: ``restroom.female``,
...). This module sits on the config floor beside `pfsurvey.config`, which adds it as the
``floorplan_import`` section; `pfsurvey.io.floorplan_import` reads it.
"""

from __future__ import annotations

from dataclasses import dataclass

from pfsurvey.config_rules import FREE, NONNEG, POS, OneOf

__all__ = ["FloorplanImportConfig", "FLOORPLAN_RULES", "IMDF_WALKABLE", "IMDF_OPEN"]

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
class FloorplanImportConfig:
    """``import-floorplan`` configuration (units in the field names)."""

    walkable_categories: str = IMDF_WALKABLE
    open_categories: str = IMDF_OPEN
    opening_cut_m: float = 0.1
    fixture_walls: bool = True
    min_walkable_m2: float = 10.0
    imdf_origin: str = "venue"


FLOORPLAN_RULES = {
    ("floorplan_import", "walkable_categories"): FREE,
    ("floorplan_import", "open_categories"): FREE,
    ("floorplan_import", "opening_cut_m"): POS,
    ("floorplan_import", "fixture_walls"): FREE,
    ("floorplan_import", "min_walkable_m2"): NONNEG,
    ("floorplan_import", "imdf_origin"): OneOf(("venue", "level")),
}
