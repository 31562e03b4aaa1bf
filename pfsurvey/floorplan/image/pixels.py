"""Walkable pixels of a floorplan image, cleaned (see `pfsurvey.floorplan.image`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pfsurvey.config.floorplan import ImageConfig
from pfsurvey.errors import InputError
from pfsurvey.floorplan.image.calibration import _hex

__all__ = ["ImageReport", "read_image", "walkable_mask"]


# --------------------------------------------------------------------------- pixels


def read_image(path: str | Path, mode: str = "RGB") -> np.ndarray:
    """Read a PNG/JPEG (any mode), transparency composited over white.

    Parameters
    ----------
    path : path
    mode : {"RGB", "L"}
        ``RGB``: an ``(H, W, 3)`` uint8 array; ``L``: the ``(H, W)`` uint8 luminance
        (ITU-R 601: ``(299 R + 587 G + 114 B) / 1000``, Pillow's).

    Raises
    ------
    InputError
        When the file is missing or is not an image Pillow can decode.
    """
    from PIL import Image

    path = Path(path)
    Image.MAX_IMAGE_PIXELS = None  # a large floorplan is not a decompression bomb
    try:
        with Image.open(path) as im:
            im.load()
            if im.mode in ("RGBA", "LA", "PA", "RGBa", "La") or "transparency" in im.info:
                rgba = im.convert("RGBA")
                im = Image.alpha_composite(Image.new("RGBA", rgba.size, "white"), rgba)  # type: ignore[assignment]
                del rgba
            out = im.convert(mode)
    except FileNotFoundError:
        raise InputError(path, "floorplan image not found") from None
    except Exception as exc:  # Pillow raises several types for a bad file
        raise InputError(path, f"cannot read the image: {exc}") from None
    return np.asarray(out)


@dataclass(frozen=True)
class ImageReport:
    """What `read_floorplan_image` kept and dropped (areas in m^2).

    Attributes
    ----------
    size_px : (W, H)
    m_per_px : float
    selection : str
        How walkable pixels were chosen (colour and tolerance, or the Otsu threshold).
    walkable_m2 : float
    walls, rooms, obstacles : int
    residual_m : float
        The calibration's largest control-point miss, m.
    dropped : tuple of str
        One line per cleaning step that changed something.
    """

    size_px: tuple[int, int]
    m_per_px: float
    selection: str
    walkable_m2: float
    walls: int
    rooms: int
    obstacles: int
    residual_m: float
    dropped: tuple[str, ...] = field(default_factory=tuple)

    def lines(self) -> list[str]:
        """The summary a command prints."""
        w, h = self.size_px
        out = [
            f"image {w} x {h} px at {self.m_per_px:.4g} m/px; walkable pixels by {self.selection}",
            f"walkable {self.walkable_m2:.1f} m^2, {self.walls} walls, {self.rooms} rooms, "
            f"0 doors, {self.obstacles} obstacles; calibration residual {self.residual_m:.3f} m",
        ]
        return out + [f"dropped: {d}" for d in self.dropped]


def _luma(rgb: np.ndarray) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.fromarray(np.ascontiguousarray(rgb), "RGB").convert("L"))


def _near(rgb: np.ndarray, color: tuple[int, int, int], tol: float) -> np.ndarray:
    """Pixels within RGB distance ``tol`` of ``color`` (bool ``(H, W)``)."""
    acc = np.zeros(rgb.shape[:2], np.int32)
    for k in range(3):
        d = rgb[..., k].astype(np.int32)
        d -= int(color[k])
        d *= d
        acc += d
    return acc <= tol * tol


def walkable_mask(
    pixels: np.ndarray,
    m_per_px: float,
    walkable_color: tuple[int, int, int] | None = None,
    wall_color: tuple[int, int, int] | None = None,
    cfg: ImageConfig | None = None,
) -> tuple[np.ndarray, str, list[str]]:
    """Walkable pixels of an image, cleaned.

    Parameters
    ----------
    pixels : (H, W, 3) uint8 RGB, or (H, W) uint8 luminance (Otsu only)
        As `read_image` gives them (transparency already composited over white).
    m_per_px : float
        Metres per pixel (turns the m^2 thresholds into pixel counts).
    walkable_color, wall_color : (r, g, b), optional
        ``walkable_color``: walkable pixels are those within ``cfg.color_tol`` of it (and,
        with ``wall_color`` too, not within it of that). ``wall_color`` alone: every
        opaque pixel not near it is walkable. Neither: Otsu's threshold on the luminance
        of the pixels, the bright side walkable. Transparent pixels are composited over white
        first; with ``cfg.border_outside``, walkable pieces touching the image border are
        the outside of the building and are dropped.
    cfg : ImageConfig, optional

    Returns
    -------
    mask : (H, W) bool
    selection : str
        How the pixels were chosen, for messages.
    dropped : list of str
        What the cleaning changed.
    """
    from scipy import ndimage
    from skimage.filters import threshold_otsu

    cfg = cfg or ImageConfig()
    if (walkable_color is not None or wall_color is not None) and pixels.ndim != 3:
        raise ValueError("a colour choice needs RGB pixels")
    rgb = pixels
    if walkable_color is not None:
        mask = _near(rgb, walkable_color, cfg.color_tol)
        selection = f"colour {_hex(walkable_color)} within {cfg.color_tol:g}"
        if wall_color is not None:
            mask &= ~_near(rgb, wall_color, cfg.color_tol)
            selection += f", not wall colour {_hex(wall_color)}"
    elif wall_color is not None:
        mask = ~_near(rgb, wall_color, cfg.color_tol)
        selection = f"not wall colour {_hex(wall_color)} within {cfg.color_tol:g}"
    else:
        lum = pixels if pixels.ndim == 2 else _luma(pixels)
        hist = ndimage.histogram(lum, 0, 255, 256).astype(np.int64)
        if np.count_nonzero(hist) < 2:
            thr = 127.0
        else:
            thr = float(threshold_otsu(hist=hist))
        mask = lum > thr
        del lum
        selection = f"Otsu threshold {thr:.0f} on luminance (bright walkable)"
    del rgb
    dropped: list[str] = []
    px_area = m_per_px * m_per_px
    if cfg.border_outside:
        # walkable pieces (4-connected, as traced) joined to the image border: the outside
        lab, n = ndimage.label(mask)
        if n:
            border = np.zeros(n + 1, bool)
            border[np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))] = True
            border[0] = False
            if border.any():
                out = border[lab]
                n_out = int(out.sum())
                mask &= ~out
                del out
                dropped.append(
                    f"{n_out * px_area:.1f} m^2 of walkable-coloured pixels joined to the image "
                    "border taken as outside the building (floorplan_image.border_outside)"
                )
        del lab
    hole_px = int(cfg.text_max_area_m2 / px_area)
    if hole_px >= 1:
        # non-walkable blobs 8-connected (a one-pixel diagonal wall stays whole), not
        # touching the image border, of at most hole_px pixels and text_max_px across:
        # text and marks (a free-standing wall piece is longer)
        small = _small_components(
            ~mask, hole_px, eight=True, keep_border=True, max_extent_px=cfg.text_max_px
        )
        if small.any():
            n_small = int(small.sum())
            mask |= small
            dropped.append(
                f"{n_small * px_area:.2f} m^2 of small non-walkable marks inside walkable "
                f"space (text labels, marks: blobs under {cfg.text_max_area_m2:g} m^2 and "
                f"{cfg.text_max_px} px across) made walkable"
            )
        del small
    if hole_px >= 1 and cfg.mark_max_width_px > 0:
        # strokes of labels that touch a drawn shape: the thin parts of the non-walkable
        # pixels (what an opening by a (w+1)-square removes), short and small as a glyph is
        k = int(cfg.mark_max_width_px) + 1
        solid = ~mask
        thick = ndimage.binary_opening(solid, structure=np.ones((k, k), bool), border_value=1)
        thin = solid & ~thick
        del solid, thick
        strokes = _small_components(
            thin, hole_px, eight=True, keep_border=True, max_extent_px=cfg.text_max_px
        )
        del thin
        if strokes.any():
            n_small = int(strokes.sum())
            mask |= strokes
            # what is left of such a label may now stand alone in walkable space
            rest = _small_components(
                ~mask, hole_px, eight=True, keep_border=True, max_extent_px=cfg.text_max_px
            )
            n_small += int(rest.sum())
            mask |= rest
            dropped.append(
                f"{n_small * px_area:.2f} m^2 of thin strokes (at most "
                f"{cfg.mark_max_width_px} px wide and {cfg.text_max_px} px long: labels "
                "touching a drawn shape, and what they leave alone) made walkable"
            )
        del strokes
    island_px = int(cfg.min_island_m2 / px_area)
    if island_px >= 1:
        specks = _small_components(mask, island_px, eight=False, keep_border=False)
        if specks.any():
            n_sp = int(specks.sum())
            mask &= ~specks
            dropped.append(
                f"{n_sp * px_area:.2f} m^2 of walkable specks (pieces under "
                f"{cfg.min_island_m2:g} m^2) dropped"
            )
    return mask, selection, dropped


def _small_components(
    m: np.ndarray, max_px: int, eight: bool, keep_border: bool, max_extent_px: int = 0
) -> np.ndarray:
    """Pixels of the connected components of ``m`` with at most ``max_px`` pixels (bool);
    with ``max_extent_px`` > 0 also no longer or wider than that; with ``keep_border``,
    components touching the image border are never "small"."""
    from scipy import ndimage

    structure = np.ones((3, 3), bool) if eight else None
    lab, n = ndimage.label(m, structure=structure)
    if n == 0:
        return np.zeros(m.shape, bool)
    sizes = np.zeros(n + 1, np.int64)
    sizes[1:] = ndimage.histogram(lab, 1, n, n)
    small = sizes <= max_px
    small[0] = False
    if max_extent_px > 0 and small.any():
        for k, sl in enumerate(ndimage.find_objects(lab), start=1):
            if small[k] and sl is not None:
                ext = max(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start)
                small[k] = ext <= max_extent_px
    if keep_border:
        edge = np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])
        small[np.unique(edge)] = False
    return small[lab]
