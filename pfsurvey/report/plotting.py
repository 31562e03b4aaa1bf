"""Drawing helpers shared by the report's figures (`pfsurvey.report.figures`).

Colours, cached floorplan geometry, table reading, the floor underlay, bounding boxes, grids
and the PNG writer."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import PathPatch  # noqa: E402

from pfsurvey.floorplan.draw import geom_path  # noqa: E402

__all__ = [
    "TRUTH_COLOR",
    "core_colors",
    "method_labels",
    "DPI",
    "bbox_of",
    "draw_plan",
    "fill_geom",
    "floor_geometry",
    "geom_path",
    "gp_blocks",
    "grid_image",
    "legend_corner",
    "load_image",
    "method_color",
    "method_colors",
    "plan_bounds",
    "plan_figsize",
    "read_parquet",
    "save_png",
    "wall_boxes",
    "xy_of",
]

DPI = 80
TRUTH_COLOR = "#000000"
PALETTE = [
    "#9467bd",
    "#ff7f0e",
    "#8c564b",
    "#e377c2",
    "#bcbd22",
    "#17becf",
    "#2ca02c",
    "#393b79",
    "#ad494a",
    "#637939",
    "#e7ba52",
    "#7b4173",
]


@lru_cache(maxsize=1)
def core_colors() -> dict[str, str]:
    """Method -> fixed colour of the methods the stages label (`Score.color`: PDR, the
    filters) and the truth (key `Role.TRUTH`)."""
    from pfsurvey.pipeline.registry import Role, trajectory_methods

    out = {str(Role.TRUTH): TRUTH_COLOR}
    for sc in trajectory_methods():
        if sc.color:
            out[str(sc.method_name())] = sc.color
    return out


@lru_cache(maxsize=1)
def method_labels() -> dict[str, str]:
    """Method -> how the report names it (`Score.label`, "(published)" added for the final
    trajectory's; the truth: "truth")."""
    from pfsurvey.pipeline.registry import (
        STAGES,
        Role,
        get_stage,
        last_publisher,
        product_for,
        trajectory_methods,
    )

    out = {str(Role.TRUTH): "truth"}
    for sc in trajectory_methods():
        out[str(sc.method_name())] = sc.label
    product = product_for(Role.TRAJECTORY)
    final = last_publisher(product, STAGES) if product is not None else None
    for sc in get_stage(final).scores if final else ():
        if sc.label:
            out[str(sc.method_name())] = f"{sc.label} (published)"
    return out


#: baselines and ablations the pipeline names (pf1.baselines, pf2.ablations), in colour order
KNOWN_METHODS = (
    "pf1-none",
    "pf1-fl",
    "pf1-ffbsi",
    "pf1-ffbsm",
    "pf2-noclosures",
    "pf2-nostraight",
    "pf2-nowalls",
)


def method_colors(methods=()) -> dict[str, str]:
    """A distinct colour for every method: the core ones fixed, the known baselines and
    ablations next, any other in sorted order (same method, same colour in every figure)."""
    core = core_colors()
    out = dict(core)
    others = list(KNOWN_METHODS) + sorted(set(methods) - set(KNOWN_METHODS) - set(core))
    for i, m in enumerate(others):
        out[m] = PALETTE[i % len(PALETTE)]
    return out


def method_color(colors: dict[str, str], m: str) -> str:
    if m in colors:
        return colors[m]
    import zlib

    return PALETTE[zlib.crc32(m.encode()) % len(PALETTE)]


@lru_cache(maxsize=8)
def floor_geometry(path: str):
    from pfsurvey.floorplan.geojson import read_floorplan

    geo = read_floorplan(path)
    segs = [np.asarray(w.coords)[:, :2] for w in geo.walls if len(w.coords) >= 2]
    return geo, segs


@lru_cache(maxsize=8)
def wall_boxes(path: str) -> np.ndarray:
    """(m, 4) x0, y0, x1, y1 of every wall polyline of `floor_geometry`."""
    _, segs = floor_geometry(path)
    if not segs:
        return np.zeros((0, 4))
    return np.array([(s[:, 0].min(), s[:, 1].min(), s[:, 0].max(), s[:, 1].max()) for s in segs])


@lru_cache(maxsize=4)
def load_image(path: str):
    return plt.imread(path)


def read_parquet(path: str | None, columns=None) -> pd.DataFrame | None:
    if not path:
        return None
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path, columns=columns).to_pandas()
    except (FileNotFoundError, OSError):
        return None


def gp_blocks(path: str, value: str):
    """A GP map table as blocks: every AP on one shared grid, AP after AP (how `gpmap`
    writes it). Returns (x (n,), y (n,), values (n_ap, n), bssids (n_ap,)), or None when
    the table is not laid out so (the callers then group with pandas)."""
    import pyarrow.parquet as pq

    try:
        t = pq.read_table(path, columns=["x_m", "y_m", "bssid", value], read_dictionary=["bssid"])
    except (OSError, ValueError):
        return None
    if t.num_rows == 0:
        return None
    b = t.column("bssid").combine_chunks()
    codes = b.indices.to_numpy(zero_copy_only=False)
    starts = np.flatnonzero(np.r_[True, codes[1:] != codes[:-1]])
    n = t.num_rows // len(starts)
    if n * len(starts) != t.num_rows or not np.array_equal(starts, np.arange(len(starts)) * n):
        return None
    x = t.column("x_m").to_numpy().reshape(len(starts), n)
    y = t.column("y_m").to_numpy().reshape(len(starts), n)
    if not ((x == x[0]).all() and (y == y[0]).all()):
        return None
    names = np.asarray(b.dictionary.to_pylist(), dtype=object)[codes[starts]]
    return x[0], y[0], t.column(value).to_numpy().reshape(len(starts), n), names


def fill_geom(ax, geom, **kw) -> None:
    """Fill a (Multi)Polygon; the axes' limits are the caller's (no data-limit update,
    which walks every vertex of a large floor outline)."""
    p = geom_path(geom)
    if p is not None:
        patch = PathPatch(p, **kw)
        patch.set_transform(ax.transData)
        ax.add_artist(patch)


def draw_plan(
    ax,
    job: dict[str, Any],
    bbox=None,
    fill: bool = True,
    wall_color="0.25",
    image_alpha=0.55,
    image: bool = True,
) -> None:
    """Floor image (when there is one), walkable area and walls; limits from ``bbox``."""
    geo, segs = floor_geometry(job["floorplan"])
    if not image:
        job = dict(job, image=None)
    if job.get("image"):
        try:
            ax.imshow(
                load_image(job["image"]),
                extent=job["image_extent"],
                origin="upper",
                alpha=image_alpha,
                zorder=0,
                interpolation="bilinear",
            )
        except (OSError, ValueError):
            pass
    if fill and not job.get("image"):
        fill_geom(ax, geo.walkable, facecolor="0.95", edgecolor="none", zorder=0)
    if bbox is not None and segs:
        x0, y0, x1, y1 = bbox
        wb = wall_boxes(job["floorplan"])
        keep = np.flatnonzero(
            (wb[:, 2] >= x0) & (wb[:, 0] <= x1) & (wb[:, 3] >= y0) & (wb[:, 1] <= y1)
        )
        segs = [segs[i] for i in keep]
    ax.add_collection(LineCollection(segs, colors=wall_color, linewidths=0.7, zorder=1))
    b = bbox or plan_bounds(job)
    ax.set_xlim(b[0], b[2])
    ax.set_ylim(b[1], b[3])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def plan_bounds(job) -> tuple[float, float, float, float]:
    geo, segs = floor_geometry(job["floorplan"])
    x0, y0, x1, y1 = geo.walkable.bounds
    if segs:
        allxy = np.concatenate(segs)
        x0, y0 = min(x0, allxy[:, 0].min()), min(y0, allxy[:, 1].min())
        x1, y1 = max(x1, allxy[:, 0].max()), max(y1, allxy[:, 1].max())
    pad = 0.02 * max(x1 - x0, y1 - y0)
    return x0 - pad, y0 - pad, x1 + pad, y1 + pad


def plan_figsize(
    job, width: float = 11.0, extra_h: float = 1.2, cols: int = 1, rows: int = 1
) -> tuple[float, float]:
    """A figure size whose panels follow the floor's aspect ratio."""
    b = plan_bounds(job)
    ratio = (b[3] - b[1]) / max(b[2] - b[0], 1e-9)
    ph = float(np.clip(width / cols * ratio, 2.2, 9.0))
    return width, rows * ph + extra_h


def bbox_of(arrays, margin_frac=0.08, min_margin_m=4.0, min_span_m=12.0):
    """Bounding box of (n, 2) arrays with a margin, at least ``min_span_m`` wide."""
    xy = np.concatenate([a for a in arrays if a is not None and len(a)] or [np.zeros((1, 2))])
    xy = xy[np.isfinite(xy).all(axis=1)]
    (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    hw, hh = max((x1 - x0) / 2, min_span_m / 2), max((y1 - y0) / 2, min_span_m / 2)
    m = max(min_margin_m, margin_frac * 2 * max(hw, hh))
    return cx - hw - m, cy - hh - m, cx + hw + m, cy + hh + m


def legend_corner(box, arrays, w: float = 0.42, h: float = 0.36) -> str:
    """The legend corner of ``box`` (x0, y0, x1, y1) holding the fewest points of
    ``arrays`` ((n, 2) each): matplotlib's "best" at a fraction of its cost."""
    parts = [a for a in arrays if a is not None and len(a)]
    if not parts:
        return "upper right"
    xy = np.concatenate(parts)
    x0, y0, x1, y1 = box
    u = (xy[:, 0] - x0) / max(x1 - x0, 1e-9)
    v = (xy[:, 1] - y0) / max(y1 - y0, 1e-9)
    counts = {
        "upper right": ((u > 1 - w) & (v > 1 - h)).sum(),
        "upper left": ((u < w) & (v > 1 - h)).sum(),
        "lower right": ((u > 1 - w) & (v < h)).sum(),
        "lower left": ((u < w) & (v < h)).sum(),
    }
    return min(counts, key=lambda k: (counts[k], k != "upper right"))


def xy_of(df: pd.DataFrame | None) -> np.ndarray | None:
    if df is None or not len(df):
        return None
    return df[["x_m", "y_m"]].to_numpy(float)


def grid_image(x: np.ndarray, y: np.ndarray, v: np.ndarray):
    """Scattered values on a regular grid as an image (NaN where no value) and extent."""

    def step(a):
        u = np.unique(a)
        d = np.diff(u)
        d = d[d > 1e-9]
        return float(d.min()) if d.size else 1.0

    sx, sy = step(x), step(y)
    x0, y0 = x.min(), y.min()
    i = np.rint((x - x0) / sx).astype(int)
    j = np.rint((y - y0) / sy).astype(int)
    img = np.full((j.max() + 1, i.max() + 1), np.nan)
    img[j, i] = v
    ext = (x0 - sx / 2, x0 + sx * (i.max() + 0.5), y0 - sy / 2, y0 + sy * (j.max() + 0.5))
    return img, ext


def save_png(fig, out: str, tight: bool = True, rect=(0, 0, 1, 1)) -> None:
    """Draw once and write a 256-colour PNG (a third of the bytes of RGBA, same look).

    ``tight``: lay the figure out with `Figure.tight_layout` first (one extra draw);
    otherwise the caller has set fixed margins.
    """
    from PIL import Image

    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.set_dpi(DPI)
    if tight:
        fig.tight_layout(rect=rect)
    fig.canvas.draw()
    buf: np.ndarray = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    # crop the white margins (what bbox_inches="tight" does, without a second draw)
    dark = np.less(buf, 250).any(axis=2)
    ink = np.flatnonzero(dark.any(axis=1)), np.flatnonzero(dark.any(axis=0))
    if ink[0].size and ink[1].size:
        pad = 8
        r0, r1 = max(0, ink[0][0] - pad), min(buf.shape[0], ink[0][-1] + pad + 1)
        c0, c1 = max(0, ink[1][0] - pad), min(buf.shape[1], ink[1][-1] + pad + 1)
        buf = buf[r0:r1, c0:c1]
    img = Image.fromarray(np.ascontiguousarray(buf))
    img = img.quantize(colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    img.save(out, format="PNG", optimize=False, compress_level=6)
    plt.close(fig)
