"""The ``[floorplan_image]`` config section: how a floorplan image becomes a floor.

Used by `pfsurvey.floorplan.image`. Its value rules stand here, as the simulator's stand with
`SimConfig`; ``configs/default.toml`` documents every key."""

from __future__ import annotations

from dataclasses import dataclass

from pfsurvey.config_rules import COUNT, FREE, POS, Num

__all__ = ["ImageConfig", "IMAGE_RULES"]


@dataclass(frozen=True)
class ImageConfig:
    """Thresholds of the image import (see configs/default.toml's ``[floorplan_image]``)."""

    color_tol: float = 40.0
    border_outside: bool = True
    text_max_area_m2: float = 1.0
    text_max_px: int = 32
    mark_max_width_px: int = 2
    min_island_m2: float = 4.0
    simplify_px: float = 1.0
    edge_offset_px: float = 0.75
    door_min_m: float = 0.6
    min_walkable_m2: float = 10.0
    max_residual_m: float = 1.0


IMAGE_RULES = {
    ("floorplan_image", "color_tol"): Num(0, 442),
    ("floorplan_image", "border_outside"): FREE,
    ("floorplan_image", "text_max_area_m2"): Num(0),
    ("floorplan_image", "text_max_px"): COUNT,
    ("floorplan_image", "mark_max_width_px"): Num(0),
    ("floorplan_image", "min_island_m2"): Num(0),
    ("floorplan_image", "simplify_px"): Num(0),
    ("floorplan_image", "edge_offset_px"): Num(0, 5),
    ("floorplan_image", "door_min_m"): POS,
    ("floorplan_image", "min_walkable_m2"): Num(0),
    ("floorplan_image", "max_residual_m"): POS,
}
