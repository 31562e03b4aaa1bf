"""The images beside a floor's ``floorplan.geojson`` and where they lie (no matplotlib).

A floor may have an image under it (first found wins):

* ``source_image.png``, the image the floor was imported from, placed by the floorplan's
  ``properties.image_affine`` ``[a, b, c, d, e, f]``: pixel ``(u, v)`` (``u`` to the right,
  ``v`` downward, pixels; ``(0, 0)`` the image's top-left corner) lies at floor
  ``x = a*u + b*v + c``, ``y = d*u + e*v + f`` metres; ``properties.image_size_px``
  ``[width, height]`` saves opening the image to learn its size;
* ``floor_image.png``, an ILC20 import's rendering, spanning ``(0, width) x (0, height)``
  metres, from ``properties.floor_info_width_m`` / ``_height_m`` (else ``width_m`` /
  ``height_m``), as the data set's ``floor_info.json`` gives it.

`image_affine` gives any placement (`pfsurvey.floorplan.draw` draws rotated images);
`floor_image` the axis-aligned extent the report's other figures use.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["IMAGE_NAMES", "floor_image", "image_affine", "plan_inputs", "plan_properties"]

#: the images a floor may have under it: an imported source image, an ILC20 floor image
IMAGE_NAMES = ("source_image.png", "floor_image.png")


def plan_inputs(floorplan: str | Path) -> list[str]:
    """``building.toml`` (north, georeference) and the floor's images that exist: what a
    drawing of ``floorplan`` depends on besides the file itself."""
    fp = Path(floorplan)
    out = [str(fp.parents[2] / "building.toml")]
    return out + [str(fp.parent / n) for n in IMAGE_NAMES if (fp.parent / n).is_file()]


def plan_properties(floorplan: str | Path) -> dict[str, Any]:
    """The floorplan GeoJSON's top-level properties ({} when unreadable)."""
    try:
        props = json.loads(Path(floorplan).read_text()).get("properties") or {}
    except (OSError, ValueError, AttributeError):
        return {}
    return props if isinstance(props, dict) else {}


def _size_px(path: Path, props: dict[str, Any]) -> tuple[int, int] | None:
    size = props.get("image_size_px")
    if isinstance(size, (list, tuple)) and len(size) == 2:
        return int(size[0]), int(size[1])
    from PIL import Image

    try:
        with Image.open(path) as im:
            return im.size
    except OSError:
        return None


def _ilc_extent(props: dict[str, Any]) -> tuple[float, float] | None:
    w = props.get("floor_info_width_m", props.get("width_m"))
    h = props.get("floor_info_height_m", props.get("height_m"))
    return (float(w), float(h)) if w and h else None


def image_affine(
    floorplan: str | Path, props: dict[str, Any] | None = None
) -> tuple[Path, np.ndarray] | None:
    """The image under a floor and its pixel -> metre affine, shape (2, 3), or None."""
    fdir = Path(floorplan).parent
    props = plan_properties(floorplan) if props is None else props
    src = fdir / IMAGE_NAMES[0]
    aff = props.get("image_affine")
    if src.is_file() and isinstance(aff, (list, tuple)) and len(aff) == 6:
        m = np.asarray(aff, dtype=float).reshape(2, 3)
        if np.isfinite(m).all():
            return src, m
    ilc, wh = fdir / IMAGE_NAMES[1], _ilc_extent(props)
    if ilc.is_file() and wh is not None:
        size = _size_px(ilc, {})
        if size is None:
            return None
        return ilc, np.array([[wh[0] / size[0], 0.0, 0.0], [0.0, -wh[1] / size[1], wh[1]]])
    return None


def floor_image(
    floorplan: str | Path,
) -> tuple[Path, tuple[float, float, float, float]] | None:
    """The image under a floor and its extent ``(left, right, bottom, top)`` in metres (for
    ``imshow(..., extent=, origin="upper")``), or None when there is none or it is rotated."""
    fdir = Path(floorplan).parent
    props = plan_properties(floorplan)
    src = fdir / IMAGE_NAMES[0]
    aff = props.get("image_affine")
    if src.is_file() and isinstance(aff, (list, tuple)) and len(aff) == 6:
        a, b, c, d, e, f = (float(v) for v in aff)
        size = _size_px(src, props)
        if b == 0.0 and d == 0.0 and a > 0 and e < 0 and size is not None:
            return src, (c, c + a * size[0], f + e * size[1], f)
        return None
    ilc, wh = fdir / IMAGE_NAMES[1], _ilc_extent(props)
    if ilc.is_file() and wh is not None:
        return ilc, (0.0, wh[0], 0.0, wh[1])
    return None
