"""Drawing a floor as pfsurvey will use it: ``pfsurvey floorplan`` and the report's floor pages.

`draw_floorplan` draws onto a matplotlib axes, in floor metres: the source image underneath
(when there is one), the walkable area, obstacles, room outlines with their names, walls,
doors, a scale bar and a north arrow. `plot_floor` adds what a floor's directory knows (its
image and placement, north from building.toml) and `render_floor` writes the PNG.

Where the image underneath comes from (`image_placement`, `pfsurvey.floorplan.files`), first
found wins:

* ``floors/<F>/source_image.png`` placed by the floorplan's ``properties.image_affine``
  ``[a, b, c, d, e, f]``: pixel ``(u, v)`` (u to the right, v downward, pixels; ``(0, 0)``
  the image's top-left corner) lies at floor ``x = a*u + b*v + c``, ``y = d*u + e*v + f``
  metres (written by the image importer, `pfsurvey.io.floorplan_import`);
* ``floors/<F>/floor_image.png`` (an ILC20 import) spanning ``(0, width) x (0, height)``
  metres of the floor frame, from ``properties.floor_info_width_m`` / ``_height_m`` (else
  ``width_m`` / ``height_m``), as the data set's ``floor_info.json`` gives it.

North: the floor's georeference (`Georef.true_north_deg`, "true north"), else building.toml's
``north_deg`` ("magnetic north"), else no arrow.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import PathPatch  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402
from matplotlib.transforms import Affine2D  # noqa: E402

from pfsurvey.errors import InputError  # noqa: E402
from pfsurvey.floorplan.files import image_affine  # noqa: E402
from pfsurvey.floorplan.geojson import FloorGeometry, read_floorplan  # noqa: E402
from pfsurvey.floorplan.raster import walls_from_geometry  # noqa: E402

__all__ = [
    "geom_path",
    "draw_floorplan",
    "image_placement",
    "nice_length",
    "plot_floor",
    "render_floor",
    "floor_north",
]

WALL_COLOR = "#222222"
DOOR_COLOR = "#1a9850"
WALKABLE_COLOR = "#dfe9f5"
OBSTACLE_COLOR = "#bbbbbb"
ROOM_COLOR = "#4a6fa5"


def geom_path(geom) -> MplPath | None:
    """A shapely (Multi)Polygon as one matplotlib compound path (holes included; rings of
    fewer than 3 points skipped); None when nothing is left."""
    polys = getattr(geom, "geoms", [geom])
    verts, codes = [], []
    for p in polys:
        if p.is_empty or p.geom_type != "Polygon":
            continue
        for ring in [p.exterior, *p.interiors]:
            xy = np.asarray(ring.coords)[:, :2]
            if len(xy) < 3:
                continue
            verts.append(xy)
            codes.append(
                np.r_[MplPath.MOVETO, np.full(len(xy) - 2, MplPath.LINETO), MplPath.CLOSEPOLY]
            )
    if not verts:
        return None
    return MplPath(np.concatenate(verts), np.concatenate(codes).astype(np.uint8))


def _fill(ax, geom, **kw) -> None:
    """One compound patch for a (Multi)Polygon or a list of them; no data-limit update."""
    geoms = geom if isinstance(geom, (list, tuple)) else [geom]
    paths = [p for p in (geom_path(g) for g in geoms) if p is not None]
    if paths:
        patch = PathPatch(MplPath.make_compound_path(*paths), **kw)
        patch.set_transform(ax.transData)
        ax.add_artist(patch)


def nice_length(span_m: float) -> float:
    """A round scale-bar length (1, 2 or 5 x 10^k m) of about a fifth of ``span_m``."""
    target = max(span_m / 5.0, 1e-6)
    k = math.floor(math.log10(target))
    for m in (5, 2, 1):
        if m * 10**k <= target:
            return float(m * 10**k)
    return float(10**k)


def image_placement(floorplan: str | Path, properties: dict) -> tuple[Path, np.ndarray] | None:
    """The image under a floor and its pixel -> metre affine (2, 3), or None
    (`pfsurvey.floorplan.files.image_affine`)."""
    return image_affine(floorplan, properties)


def floor_north(bdir: str | Path, floor: str) -> tuple[float, str] | None:
    """North in the floor frame (deg counter-clockwise from +x) and which north, or None."""
    from pfsurvey.io.building import read_building

    try:
        meta = read_building(bdir)
    except (InputError, OSError):
        return None
    g = meta.georef_of(floor)
    if g is not None:
        return g.true_north_deg, "true north"
    n = meta.north_of(floor)
    return (n, "magnetic north") if n is not None else None


def _draw_image(ax, path: Path, affine: np.ndarray, alpha: float) -> None:
    img = plt.imread(str(path))
    h, w = img.shape[:2]
    a, b, c, d, e, f = affine.ravel()
    tr = Affine2D(np.array([[a, b, c], [d, e, f], [0.0, 0.0, 1.0]])) + ax.transData
    ax.imshow(
        img,
        extent=(0, w, h, 0),
        origin="upper",
        transform=tr,
        alpha=alpha,
        zorder=0,
        interpolation="bilinear",
        cmap="gray" if img.ndim == 2 else None,
    )


def _scale_bar(ax, bounds) -> None:
    x0, y0, x1, y1 = bounds
    L = nice_length(x1 - x0)
    bx, by = x0 + 0.03 * (x1 - x0), y0 + 0.025 * (y1 - y0)
    tick = 0.012 * max(x1 - x0, y1 - y0)
    ax.plot([bx, bx + L], [by, by], color="k", lw=3, solid_capstyle="butt", zorder=8)
    ax.plot([bx, bx], [by - tick, by + tick], color="k", lw=1, zorder=8)
    ax.plot([bx + L, bx + L], [by - tick, by + tick], color="k", lw=1, zorder=8)
    ax.text(
        bx + L / 2,
        by + 1.5 * tick,
        f"{L:g} m",
        ha="center",
        va="bottom",
        fontsize=9,
        zorder=8,
        bbox=dict(facecolor="white", edgecolor="none", alpha=0.7, pad=1),
    )


def _north_arrow(ax, north_deg: float, which: str) -> None:
    r = math.radians(north_deg)
    size = 28.0  # points
    ax.annotate(
        "",
        xy=(0.975, 0.86),
        xycoords="axes fraction",
        xytext=(-size * math.cos(r), -size * math.sin(r)),
        textcoords="offset points",
        arrowprops=dict(arrowstyle="-|>,head_width=0.5,head_length=0.8", color="k", lw=2),
        zorder=9,
    )
    ax.annotate(
        "N",
        xy=(0.975, 0.86),
        xycoords="axes fraction",
        xytext=(8 * math.cos(r), 8 * math.sin(r)),
        textcoords="offset points",
        ha="center",
        va="center",
        fontsize=11,
        weight="bold",
        zorder=9,
    )
    ax.text(0.975, 0.97, which, transform=ax.transAxes, ha="center", va="top", fontsize=7)


def draw_floorplan(
    ax,
    geom: FloorGeometry,
    *,
    image: tuple[Path, np.ndarray] | None = None,
    north: tuple[float, str] | None = None,
    labels: bool = True,
    image_alpha: float = 0.6,
    scale_bar: bool = True,
) -> tuple[float, float, float, float]:
    """Draw a floor in metres; returns the axes' limits ``(x0, y0, x1, y1)``, m.

    Parameters
    ----------
    ax : matplotlib Axes
    geom : FloorGeometry
    image : (path, (2, 3) affine), optional
        An image underneath and its pixel -> metre placement (`image_placement`).
    north : (deg, str), optional
        North's direction, degrees counter-clockwise from +x, and its kind (`floor_north`).
    labels : bool
        Write each room's name at its representative point.
    """
    walls = walls_from_geometry(geom)
    xs = [geom.walkable.bounds[0], geom.walkable.bounds[2]]
    ys = [geom.walkable.bounds[1], geom.walkable.bounds[3]]
    if walls.size:
        xs += [walls[:, [0, 2]].min(), walls[:, [0, 2]].max()]
        ys += [walls[:, [1, 3]].min(), walls[:, [1, 3]].max()]
    pad = 0.04 * max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    # room below the plan for the scale bar, at the right for the north arrow
    bounds = (min(xs) - pad, min(ys) - 2.5 * pad, max(xs) + 2.5 * pad, max(ys) + pad)
    if image is not None:
        _draw_image(ax, image[0], image[1], image_alpha)
    _fill(
        ax,
        geom.walkable,
        facecolor=WALKABLE_COLOR,
        edgecolor="none",
        alpha=0.55 if image is not None else 1.0,
        zorder=1,
    )
    if geom.obstacles:
        _fill(
            ax,
            list(geom.obstacles),
            facecolor=OBSTACLE_COLOR if image is None else "none",
            edgecolor="#777777",
            lw=0.0,
            alpha=0.6,
            hatch="//",
            zorder=1.5,
        )
    if geom.rooms:
        _fill(
            ax,
            [p for _, p in geom.rooms],
            facecolor="none",
            edgecolor=ROOM_COLOR,
            lw=0.5,
            ls=":",
            zorder=2,
        )
    if walls.size:
        ax.add_collection(
            LineCollection(
                list(walls.reshape(-1, 2, 2)), colors=WALL_COLOR, linewidths=1.2, zorder=3
            )
        )
    if geom.doors:
        ax.add_collection(
            LineCollection(
                [np.asarray(d.coords)[:, :2] for d, _ in geom.doors],
                colors=DOOR_COLOR,
                linewidths=3.0,
                zorder=4,
            )
        )
    if labels and geom.rooms:
        n = len(geom.rooms)
        fs = float(np.clip(11 - 1.5 * math.log10(max(n, 1)) * 2, 5, 9))
        import shapely

        blocked = shapely.union_all(list(geom.obstacles)) if geom.obstacles else None
        for name, poly in geom.rooms:
            free = poly
            if blocked is not None and poly.intersects(blocked):
                free = shapely.make_valid(poly.difference(blocked))
            p = (free if not free.is_empty else poly).representative_point()
            ax.text(
                p.x,
                p.y,
                name,
                ha="center",
                va="center",
                fontsize=fs,
                color=ROOM_COLOR,
                zorder=5,
                clip_on=True,
            )
    ax.set_xlim(bounds[0], bounds[2])
    ax.set_ylim(bounds[1], bounds[3])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if scale_bar:
        _scale_bar(ax, bounds)
    if north is not None:
        _north_arrow(ax, *north)
    return bounds


def plot_floor(ax, floorplan: str | Path, **kw) -> FloorGeometry:
    """`draw_floorplan` of a building's ``floors/<F>/floorplan.geojson`` with its image and
    north (from ``building.toml`` two folders up); returns the geometry drawn."""
    floorplan = Path(floorplan)
    geom = read_floorplan(floorplan)
    fdir = floorplan.parent
    kw.setdefault("image", image_placement(floorplan, geom.properties))
    kw.setdefault("north", floor_north(fdir.parent.parent, fdir.name))
    draw_floorplan(ax, geom, **kw)
    return geom


def render_floor(bdir: str | Path, floor: str, out: str | Path | None = None) -> Path:
    """Write the drawing of ``floor`` of building ``bdir`` to ``out`` (PNG); returns it.

    Default ``out``: ``floorplan_<building dir name>_<floor>.png`` in the working directory,
    not in the building directory, whose floor files are the pipeline's inputs (a new file
    there would change every floor task's cache key).

    Raises
    ------
    InputError
        For a floor without a readable floorplan.
    """
    from pfsurvey.io.building import floor_dir, validate_id

    bdir = Path(bdir)
    validate_id(floor, "floor", bdir)
    fp = floor_dir(bdir, floor) / "floorplan.geojson"
    out = Path(out) if out is not None else Path(f"floorplan_{bdir.resolve().name}_{floor}.png")
    geom = read_floorplan(fp)
    w0, h0, w1, h1 = geom.walkable.bounds
    ratio = (h1 - h0) / max(w1 - w0, 1e-9)
    fig, ax = plt.subplots(figsize=(11, float(np.clip(11 * ratio, 3.0, 11.0)) + 0.8))
    try:
        plot_floor(ax, fp)
        ax.set_title(
            f"{bdir.name} / floor {floor}: {geom.walkable.area:.0f} m² walkable, "
            f"{walls_from_geometry(geom).shape[0]} walls, {len(geom.doors)} doors, "
            f"{len(geom.rooms)} rooms, {len(geom.obstacles)} obstacles"
        )
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.tight_layout()
        fig.savefig(out, dpi=100)
    finally:
        plt.close(fig)
    return out
