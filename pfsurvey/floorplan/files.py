"""The files beside a floor's ``floorplan.geojson`` that its drawing reads
(`pfsurvey.floorplan.draw`), without importing matplotlib."""

from __future__ import annotations

from pathlib import Path

__all__ = ["IMAGE_NAMES", "plan_inputs"]

#: the images a floor may have under it: an imported source image, an ILC20 floor image
IMAGE_NAMES = ("source_image.png", "floor_image.png")


def plan_inputs(floorplan: str | Path) -> list[str]:
    """``building.toml`` (north, georeference) and the floor's images that exist: what a
    drawing of ``floorplan`` depends on besides the file itself."""
    fp = Path(floorplan)
    out = [str(fp.parents[2] / "building.toml")]
    return out + [str(fp.parent / n) for n in IMAGE_NAMES if (fp.parent / n).is_file()]
