"""The report's PNG figures, one job each, rendered by worker processes.

A job is a plain dict (paths and small arrays, no DataFrames) naming its ``kind``; `render`
draws it to ``job["out"]`` and returns a small dict of figures the pages print (e.g. the
floor's coverage share).
"""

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
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import PathPatch  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402

__all__ = ["render", "method_colors", "CORE_COLORS", "DPI"]

DPI = 80
CORE_COLORS = {"truth": "#000000", "pdr": "#7f7f7f", "pf1": "#1f77b4", "pf2": "#d62728"}
_PALETTE = ["#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#bcbd22", "#17becf", "#2ca02c",
            "#393b79", "#ad494a", "#637939", "#e7ba52", "#7b4173"]
_LABELS = {"truth": "truth", "pdr": "PDR", "pf1": "PF1", "pf2": "PF2 (published)"}


#: baselines and ablations the pipeline names (pf1.baselines, pf2.ablations), in colour order
KNOWN_METHODS = ("pf1-none", "pf1-fl", "pf1-ffbsi", "pf1-ffbsm", "pf2-noclosures",
                 "pf2-nostraight", "pf2-nowalls")


def method_colors(methods=()) -> dict[str, str]:
    """A distinct colour for every method: the core ones fixed, the known baselines and
    ablations next, any other in sorted order (same method, same colour in every figure)."""
    out = dict(CORE_COLORS)
    others = list(KNOWN_METHODS) + sorted(set(methods) - set(KNOWN_METHODS) - set(CORE_COLORS))
    for i, m in enumerate(others):
        out[m] = _PALETTE[i % len(_PALETTE)]
    return out


def _color(colors: dict[str, str], m: str) -> str:
    if m in colors:
        return colors[m]
    import zlib

    return _PALETTE[zlib.crc32(m.encode()) % len(_PALETTE)]


# ----------------------------------------------------------------------------- helpers

@lru_cache(maxsize=8)
def _floor(path: str):
    from pfsurvey.floorplan.geojson import read_floorplan

    geo = read_floorplan(path)
    segs = [np.asarray(w.coords)[:, :2] for w in geo.walls if len(w.coords) >= 2]
    return geo, segs


@lru_cache(maxsize=8)
def _wall_boxes(path: str) -> np.ndarray:
    """(m, 4) x0, y0, x1, y1 of every wall polyline of `_floor`."""
    _, segs = _floor(path)
    if not segs:
        return np.zeros((0, 4))
    return np.array([(s[:, 0].min(), s[:, 1].min(), s[:, 0].max(), s[:, 1].max()) for s in segs])


@lru_cache(maxsize=4)
def _image(path: str):
    return plt.imread(path)


def _read(path: str | None, columns=None) -> pd.DataFrame | None:
    if not path:
        return None
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path, columns=columns).to_pandas()
    except (FileNotFoundError, OSError):
        return None


def _gp_blocks(path: str, value: str):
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


def _geom_path(geom) -> MplPath | None:
    """A shapely (Multi)Polygon as one matplotlib compound path (holes included)."""
    polys = getattr(geom, "geoms", [geom])
    verts, codes = [], []
    for p in polys:
        if p.is_empty or p.geom_type != "Polygon":
            continue
        for ring in [p.exterior, *p.interiors]:
            xy = np.asarray(ring.coords)[:, :2]
            verts.append(xy)
            codes.append(np.r_[MplPath.MOVETO, np.full(len(xy) - 2, MplPath.LINETO),
                               MplPath.CLOSEPOLY])
    if not verts:
        return None
    return MplPath(np.concatenate(verts), np.concatenate(codes).astype(np.uint8))


def _fill(ax, geom, **kw) -> None:
    """Fill a (Multi)Polygon; the axes' limits are the caller's (no data-limit update,
    which walks every vertex of a large floor outline)."""
    p = _geom_path(geom)
    if p is not None:
        patch = PathPatch(p, **kw)
        patch.set_transform(ax.transData)
        ax.add_artist(patch)


def _draw_plan(ax, job: dict[str, Any], bbox=None, fill: bool = True,
               wall_color="0.25", image_alpha=0.55, image: bool = True) -> None:
    """Floor image (when there is one), walkable area and walls; limits from ``bbox``."""
    geo, segs = _floor(job["floorplan"])
    if not image:
        job = dict(job, image=None)
    if job.get("image"):
        try:
            ax.imshow(_image(job["image"]), extent=job["image_extent"], origin="upper",
                      alpha=image_alpha, zorder=0, interpolation="bilinear")
        except (OSError, ValueError):
            pass
    if fill and not job.get("image"):
        _fill(ax, geo.walkable, facecolor="0.95", edgecolor="none", zorder=0)
    if bbox is not None and segs:
        x0, y0, x1, y1 = bbox
        wb = _wall_boxes(job["floorplan"])
        keep = np.flatnonzero((wb[:, 2] >= x0) & (wb[:, 0] <= x1) & (wb[:, 3] >= y0)
                              & (wb[:, 1] <= y1))
        segs = [segs[i] for i in keep]
    ax.add_collection(LineCollection(segs, colors=wall_color, linewidths=0.7, zorder=1))
    b = bbox or _plan_bounds(job)
    ax.set_xlim(b[0], b[2])
    ax.set_ylim(b[1], b[3])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _plan_bounds(job) -> tuple[float, float, float, float]:
    geo, segs = _floor(job["floorplan"])
    x0, y0, x1, y1 = geo.walkable.bounds
    if segs:
        allxy = np.concatenate(segs)
        x0, y0 = min(x0, allxy[:, 0].min()), min(y0, allxy[:, 1].min())
        x1, y1 = max(x1, allxy[:, 0].max()), max(y1, allxy[:, 1].max())
    pad = 0.02 * max(x1 - x0, y1 - y0)
    return x0 - pad, y0 - pad, x1 + pad, y1 + pad


def _figsize(job, width: float = 11.0, extra_h: float = 1.2, cols: int = 1,
             rows: int = 1) -> tuple[float, float]:
    """A figure size whose panels follow the floor's aspect ratio."""
    b = _plan_bounds(job)
    ratio = (b[3] - b[1]) / max(b[2] - b[0], 1e-9)
    ph = float(np.clip(width / cols * ratio, 2.2, 9.0))
    return width, rows * ph + extra_h


def _bbox(arrays, margin_frac=0.08, min_margin_m=4.0, min_span_m=12.0):
    """Bounding box of (n, 2) arrays with a margin, at least ``min_span_m`` wide."""
    xy = np.concatenate([a for a in arrays if a is not None and len(a)] or [np.zeros((1, 2))])
    xy = xy[np.isfinite(xy).all(axis=1)]
    (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    hw, hh = max((x1 - x0) / 2, min_span_m / 2), max((y1 - y0) / 2, min_span_m / 2)
    m = max(min_margin_m, margin_frac * 2 * max(hw, hh))
    return cx - hw - m, cy - hh - m, cx + hw + m, cy + hh + m


def _corner(box, arrays, w: float = 0.42, h: float = 0.36) -> str:
    """The legend corner of ``box`` (x0, y0, x1, y1) holding the fewest points of
    ``arrays`` ((n, 2) each): matplotlib's "best" at a fraction of its cost."""
    xy = [a for a in arrays if a is not None and len(a)]
    if not xy:
        return "upper right"
    xy = np.concatenate(xy)
    x0, y0, x1, y1 = box
    u = (xy[:, 0] - x0) / max(x1 - x0, 1e-9)
    v = (xy[:, 1] - y0) / max(y1 - y0, 1e-9)
    counts = {"upper right": ((u > 1 - w) & (v > 1 - h)).sum(),
              "upper left": ((u < w) & (v > 1 - h)).sum(),
              "lower right": ((u > 1 - w) & (v < h)).sum(),
              "lower left": ((u < w) & (v < h)).sum()}
    return min(counts, key=lambda k: (counts[k], k != "upper right"))


def _xy(df: pd.DataFrame | None) -> np.ndarray | None:
    if df is None or not len(df):
        return None
    return df[["x_m", "y_m"]].to_numpy(float)


def _grid(x: np.ndarray, y: np.ndarray, v: np.ndarray):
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


def _save(fig, out: str, tight: bool = True, rect=(0, 0, 1, 1)) -> None:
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
    buf = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    # crop the white margins (what bbox_inches="tight" does, without a second draw)
    ink = np.flatnonzero((buf < 250).any(axis=2).any(axis=1)), \
        np.flatnonzero((buf < 250).any(axis=2).any(axis=0))
    if ink[0].size and ink[1].size:
        pad = 8
        r0, r1 = max(0, ink[0][0] - pad), min(buf.shape[0], ink[0][-1] + pad + 1)
        c0, c1 = max(0, ink[1][0] - pad), min(buf.shape[1], ink[1][-1] + pad + 1)
        buf = buf[r0:r1, c0:c1]
    img = Image.fromarray(np.ascontiguousarray(buf))
    img = img.quantize(colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    img.save(out, format="PNG", optimize=False, compress_level=6)
    plt.close(fig)


# ----------------------------------------------------------------------------- walk

def _walk(job: dict[str, Any]) -> dict[str, Any]:
    t = job["tables"]
    colors = job["colors"]
    truth = _read(t.get("truth"))
    steps = _read(t.get("steps"), ["t_ms", "x_m", "y_m"])
    pf1 = _read(t.get("pf1"), ["step", "t_ms", "x_m", "y_m"])
    pf2 = _read(t.get("pf2"), ["step", "t_ms", "x_m", "y_m"])
    bbox = _bbox([_xy(truth), _xy(pf1), _xy(pf2)] if any(
        d is not None for d in (truth, pf1, pf2)) else [_xy(steps)])
    waypoints = job.get("truth_kind") == "waypoints"
    ratio = (bbox[3] - bbox[1]) / max(bbox[2] - bbox[0], 1e-9)
    ph = float(np.clip(6.2 * ratio, 3.0, 5.8))
    fig, axes = plt.subplots(2, 2, figsize=(13, 2 * ph + 1.6))
    a_traj, a_base, a_clo, a_cloud = axes.ravel()

    def draw_truth(ax, lw=1.6):
        if truth is not None and len(truth):
            ax.plot(truth["x_m"], truth["y_m"], "-o" if waypoints else "-", color=colors["truth"],
                    lw=lw, ms=3.5, label="truth" + (" (surveyor waypoints)" if waypoints else ""),
                    zorder=5)

    # (a) the trajectories
    _draw_plan(a_traj, job, bbox)
    draw_truth(a_traj)
    if steps is not None:
        a_traj.plot(steps["x_m"], steps["y_m"], "--", color=colors["pdr"], lw=1.1, label="PDR",
                    zorder=3)
    for name, df, lw in (("pf1", pf1, 1.2), ("pf2", pf2, 1.8)):
        if df is not None:
            a_traj.plot(df["x_m"], df["y_m"], color=colors[name], lw=lw, label=_LABELS[name],
                        zorder=4)
    st = _read(t.get("straight"))
    main = pf2 if pf2 is not None else pf1
    if st is not None and main is not None and "straight" in st and st["straight"].any():
        sel = main.merge(st.loc[st["straight"], ["step"]], on="step")
        a_traj.scatter(sel["x_m"], sel["y_m"], s=7, color="#2ca02c", zorder=6,
                       label=f"straight-line steps ({len(sel)})")
    start = job.get("start")
    if start:
        a_traj.plot(*start, marker="^", color="#ffbf00", mec="k", ms=10, ls="none", zorder=7,
                    label="given start")
    pts_a = [_xy(truth), _xy(steps), _xy(pf1), _xy(pf2)]
    a_traj.legend(loc=_corner(bbox, pts_a), fontsize=8, framealpha=0.85)
    a_traj.set_title("Trajectories (PDR drawn as is; it may leave the view)")

    # (b) baselines and ablations
    _draw_plan(a_base, job, bbox, image=False)
    draw_truth(a_base, lw=1.2)
    n_base = 0
    base_xy = []
    for key in ("baselines", "ablations"):
        df = _read(t.get(key))
        if df is None or not len(df):
            continue
        for meth, g in df.groupby("method", sort=True):
            a_base.plot(g["x_m"], g["y_m"], color=_color(colors, str(meth)), lw=1.1,
                        label=str(meth), zorder=3)
            base_xy.append(_xy(g))
            n_base += 1
    if pf2 is not None:
        a_base.plot(pf2["x_m"], pf2["y_m"], color=colors["pf2"], lw=1.0, alpha=0.7,
                    label=_LABELS["pf2"], zorder=4)
    if n_base == 0:
        a_base.text(0.5, 0.5, "no baselines or ablations were run\n(pf1.baselines, pf2.ablations)",
                    transform=a_base.transAxes, ha="center", va="center", fontsize=10,
                    bbox=dict(fc="white", ec="0.6"))
    a_base.legend(loc=_corner(bbox, pts_a + base_xy), fontsize=8, framealpha=0.85)
    a_base.set_title(f"Baselines and ablations ({n_base})")

    # (c) loop closures on PF1
    _draw_plan(a_clo, job, bbox, image=False)
    pairs = _read(t.get("closures_all"))
    cands = _read(t.get("closure_candidates"))
    n_ok = n_bad = 0
    if pf1 is not None:
        a_clo.plot(pf1["x_m"], pf1["y_m"], color=colors["pf1"], lw=0.9, alpha=0.6, zorder=2)
        tt, xx, yy = pf1["t_ms"].to_numpy(float), pf1["x_m"].to_numpy(), pf1["y_m"].to_numpy()
        if pairs is not None and len(pairs):
            valid = pairs["valid"].to_numpy(bool) if "valid" in pairs else np.ones(len(pairs), bool)
            a = pairs["t_ms"].to_numpy(float)
            b = pairs["partner_t_ms"].to_numpy(float)
            seg = np.stack([np.c_[np.interp(a, tt, xx), np.interp(a, tt, yy)],
                            np.c_[np.interp(b, tt, xx), np.interp(b, tt, yy)]], axis=1)
            n_ok, n_bad = int(valid.sum()), int((~valid).sum())
            if n_bad:
                a_clo.add_collection(LineCollection(seg[~valid], colors="#ff7f0e", linewidths=0.8,
                                                    alpha=0.8, zorder=3))
            if n_ok:
                a_clo.add_collection(LineCollection(seg[valid], colors="#d62728", linewidths=1.2,
                                                    zorder=4))
    nc = len(cands) if cands is not None else 0
    nv = int(cands["valid"].sum()) if cands is not None and "valid" in cands else 0
    handles = [Line2D([], [], color=colors["pf1"], alpha=0.6, label="PF1 trajectory"),
               Line2D([], [], color="#ff7f0e", label=f"step pairs rejected by validation ({n_bad})"),
               Line2D([], [], color="#d62728", lw=1.5, label=f"validated loop closures ({n_ok})")]
    a_clo.legend(handles=handles, loc=_corner(bbox, [_xy(pf1)]), fontsize=8, framealpha=0.85)
    if nc == 0:
        a_clo.text(0.5, 0.06, "no closure candidates on this walk", transform=a_clo.transAxes,
                   ha="center", fontsize=9, bbox=dict(fc="white", ec="0.6"))
    a_clo.set_title(f"Loop closures: {nv} of {nc} candidate segment pairs valid")

    # (d) the particle cloud
    cloud_src = "pf2" if t.get("pf2_cloud") else "pf1"
    cloud = _read(t.get(f"{cloud_src}_cloud"), ["step", "t_ms", "x_m", "y_m", "survives"])
    cbox = bbox
    if cloud is not None and len(cloud):
        q = cloud[["x_m", "y_m"]].quantile([0.01, 0.99]).to_numpy()
        cbox = (min(bbox[0], q[0, 0]), min(bbox[1], q[0, 1]), max(bbox[2], q[1, 0]),
                max(bbox[3], q[1, 1]))
    _draw_plan(a_cloud, job, cbox, image=False)
    main_label = f"{'PF2' if pf2 is not None else 'PF1'} trajectory"
    if main is not None:
        a_cloud.plot(main["x_m"], main["y_m"], color="0.4", lw=0.8, zorder=2)
    if cloud is not None and len(cloud):
        steps_c = np.sort(cloud["step"].unique())
        cmap = plt.get_cmap("viridis")
        rng = np.random.default_rng(0)
        t0 = float(main["t_ms"].iloc[0]) if main is not None else float(cloud["t_ms"].min())
        legend_steps = []
        for k, s in enumerate(steps_c):
            c = cloud[cloud["step"] == s]
            if len(c) > 1000:
                c = c.iloc[rng.choice(len(c), 1000, replace=False)]
            col = cmap(k / max(1, len(steps_c) - 1))
            tm = float(c["t_ms"].iloc[0])
            a_cloud.scatter(c["x_m"], c["y_m"], s=3, color=col, alpha=0.5, lw=0, zorder=3,
                            rasterized=True)
            legend_steps.append((col, f"step {s} (t = {(tm - t0) / 1000:.0f} s, "
                                      f"{int((cloud['step'] == s).sum())} particles)"))
            if truth is not None and len(truth) > 1:
                a_cloud.plot(np.interp(tm, truth["t_ms"], truth["x_m"]),
                             np.interp(tm, truth["t_ms"], truth["y_m"]), "*", color=col,
                             mec="k", ms=13, zorder=6)
        handles, _ = a_cloud.get_legend_handles_labels()
        handles = [Line2D([], [], color="0.4", lw=0.8, label=main_label)] if main is not None else []
        handles += [Line2D([], [], marker="o", ls="none", color=c, ms=6, label=lab)
                    for c, lab in legend_steps]
        if truth is not None and len(truth) > 1:
            handles.append(Line2D([], [], marker="*", ls="none", color="w", mec="k", ms=11,
                                  label="truth at that step"))
        a_cloud.legend(handles=handles, loc=_corner(cbox, [_xy(main), _xy(cloud)]), fontsize=8,
                       framealpha=0.85)
        a_cloud.set_title(f"{cloud_src.upper()} particle cloud at {len(steps_c)} steps "
                          f"(up to 1000 particles shown per step)")
    else:
        a_cloud.text(0.5, 0.5, "no particle cloud stored", transform=a_cloud.transAxes,
                     ha="center", va="center")
        a_cloud.set_title("Particle cloud")
    fig.suptitle(job["title"], fontsize=12)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.05, top=0.92, wspace=0.16, hspace=0.2)
    _save(fig, job["out"], tight=False)
    return {}


# ----------------------------------------------------------------------------- floor

def _paths(job) -> list[tuple[str, np.ndarray]]:
    out = []
    for w, p in job["paths"]:
        d = _read(p, ["x_m", "y_m"])
        if d is not None and len(d):
            out.append((w, d.to_numpy(float)))
    return out


def _floor_walks(job):
    fig, ax = plt.subplots(figsize=_figsize(job))
    _draw_plan(ax, job)
    paths = _paths(job)
    cmap = plt.get_cmap("tab20")
    for i, (w, xy) in enumerate(paths):
        n = job["numbers"].get(w, i + 1)
        col = cmap(i % 20)
        ax.plot(xy[:, 0], xy[:, 1], color=col, lw=1.3, zorder=3)
        ax.plot(xy[0, 0], xy[0, 1], "o", color=col, mec="k", ms=5, zorder=4)
        ax.annotate(str(n), xy[0], xytext=(3, 3), textcoords="offset points", fontsize=7,
                    zorder=5)
    ax.set_title(f"All {len(paths)} published walks (numbers as in the walk table; "
                 "dot = start)" + (", over the floor image" if job.get("image") else ""))
    _save(fig, job["out"])
    return {}


def _floor_coverage(job):
    from pfsurvey.report.coverage import floor_coverage

    geo, _ = _floor(job["floorplan"])
    paths = _paths(job)
    cov = floor_coverage(geo.walkable, geo.rooms, [xy for _, xy in paths], job["radius_m"])
    truth_unvisited = None
    if job.get("truth_paths"):
        tp = [d.to_numpy(float) for d in (_read(p, ["x_m", "y_m"]) for p in job["truth_paths"])
              if d is not None and len(d)]
        truth_unvisited = floor_coverage(geo.walkable, geo.rooms, tp, job["radius_m"]).unvisited_rooms
    fig, ax = plt.subplots(figsize=_figsize(job, extra_h=2.0))
    _draw_plan(ax, job, fill=False, image_alpha=0.3)
    _fill(ax, geo.walkable, facecolor="#f4cccc", edgecolor="none", zorder=0.5)
    _fill(ax, cov.covered, facecolor="#6aa84f", edgecolor="none", alpha=0.75, zorder=0.6)
    rooms = dict(geo.rooms)
    for name in cov.unvisited_rooms:
        _fill(ax, rooms[name], facecolor="none", edgecolor="#cc0000", hatch="///", lw=1.0,
              zorder=2)
    for _, xy in paths:
        ax.plot(xy[:, 0], xy[:, 1], color="k", lw=0.4, alpha=0.6, zorder=3)
    handles = [PathPatch(MplPath([[0, 0]]), facecolor="#6aa84f", alpha=0.75,
                         label=f"covered: within {cov.radius_m:g} m of a published path "
                               f"({100 * cov.share:.1f} %)"),
               PathPatch(MplPath([[0, 0]]), facecolor="#f4cccc",
                         label="walkable, not covered"),
               PathPatch(MplPath([[0, 0]]), facecolor="none", edgecolor="#cc0000", hatch="///",
                         label=f"rooms no published path entered ({len(cov.unvisited_rooms)} "
                               f"of {cov.n_rooms})"),
               Line2D([], [], color="k", lw=0.6, label="published paths")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0, -0.1), fontsize=8, ncol=2)
    ax.set_title(f"Coverage: {100 * cov.share:.1f} % of {cov.walkable_m2:.0f} m² walkable area")
    _save(fig, job["out"])
    return {"coverage_share": cov.share, "walkable_m2": cov.walkable_m2,
            "covered_m2": cov.covered_m2, "unvisited_rooms": cov.unvisited_rooms,
            "unvisited_rooms_truth": truth_unvisited, "n_rooms": cov.n_rooms,
            "radius_m": cov.radius_m}


def _floor_density(job):
    pts = [d for d in (_read(p, ["x_m", "y_m"]) for _, p in job["points"]) if d is not None]
    fig, ax = plt.subplots(figsize=_figsize(job, width=12.5))
    _draw_plan(ax, job, image_alpha=0.3)
    b = _plan_bounds(job)
    cell = job.get("cell_m", 2.0)
    n = 0
    if pts:
        d = pd.concat(pts)
        n = len(d)
        xe = np.arange(b[0], b[2] + cell, cell)
        ye = np.arange(b[1], b[3] + cell, cell)
        h, _, _ = np.histogram2d(d["x_m"], d["y_m"], bins=[xe, ye])
        h = np.where(h > 0, h, np.nan).T
        if np.isfinite(h).any():
            im = ax.imshow(h, extent=(xe[0], xe[-1], ye[0], ye[-1]), origin="lower",
                           cmap="viridis", norm=LogNorm(vmin=1, vmax=max(2, np.nanmax(h))),
                           zorder=2, alpha=0.9, interpolation="nearest")
            fig.colorbar(im, ax=ax, shrink=0.7,
                         label=f"WiFi readings per {cell:g} m × {cell:g} m cell (log scale)")
        ax.set_xlim(b[0], b[2])
        ax.set_ylim(b[1], b[3])
    ax.set_title(f"Survey-point density: {n} labelled WiFi readings")
    _save(fig, job["out"])
    return {"n_readings": n}


def _spots(walkable, gx, gy, gsd, sx, sy, k=5, min_sep_m=15.0, cell_m=2.0):
    """Up to k walkable spots where the maps know least, at least ``min_sep_m`` apart.

    Candidates: a ``cell_m`` grid over the walkable area. A candidate on the GP grid takes
    its sd there; one beyond the grid (no map at all) the largest sd of the floor. Highest
    sd first (to 0.1 dB); among equal sd the farthest from any survey point first.
    Returns (x, y, sd, distance to the nearest survey point) tuples.
    """
    import shapely
    from scipy.spatial import cKDTree

    x0, y0, x1, y1 = walkable.bounds
    X, Y = np.meshgrid(np.arange(x0 + cell_m / 2, x1, cell_m), np.arange(y0 + cell_m / 2, y1, cell_m))
    X, Y = X.ravel(), Y.ravel()
    inside = shapely.contains_xy(walkable, X, Y)
    X, Y = X[inside], Y[inside]
    if not X.size:
        return []
    step = max(_grid_step(gx), _grid_step(gy))
    d, j = cKDTree(np.c_[gx, gy]).query(np.c_[X, Y], distance_upper_bound=1.5 * step)
    sd = np.where(np.isfinite(d), gsd[np.minimum(j, len(gsd) - 1)], gsd.max())
    dist = cKDTree(np.c_[sx, sy]).query(np.c_[X, Y])[0] if len(sx) else np.zeros(X.size)
    order = np.lexsort((-dist, -np.round(sd, 1)))
    out: list[tuple[float, float, float, float]] = []
    for i in order:
        if all(np.hypot(X[i] - a, Y[i] - b) >= min_sep_m for a, b, *_ in out):
            out.append((float(X[i]), float(Y[i]), float(sd[i]), float(dist[i])))
            if len(out) == k:
                break
    return out


def _grid_step(a) -> float:
    u = np.unique(a)
    d = np.diff(u)
    d = d[d > 1e-9]
    return float(d.min()) if d.size else 1.0


def _floor_confidence(job):
    blocks = _gp_blocks(job["gpmap"], "var_db2")
    if blocks is not None:
        bx, by, var, _ = blocks
        per = pd.DataFrame({"x_m": bx, "y_m": by,
                            "sd": np.median(np.sqrt(np.clip(var, 0, None)), axis=0)})
    else:
        g = _read(job["gpmap"], ["x_m", "y_m", "var_db2"])
        per = None
        if g is not None and len(g):
            g["sd"] = np.sqrt(g["var_db2"].clip(lower=0))
            per = g.groupby(["x_m", "y_m"], sort=False)["sd"].median().reset_index()
    geo, _ = _floor(job["floorplan"])
    fig, ax = plt.subplots(figsize=_figsize(job, width=12.5, extra_h=1.8))
    _draw_plan(ax, job, image_alpha=0.3)
    spots = []
    n_aps = job.get("n_aps")
    cmap = plt.get_cmap("RdYlGn_r")
    if per is not None and len(per):
        img, ext = _grid(per["x_m"].to_numpy(), per["y_m"].to_numpy(), per["sd"].to_numpy())
        _fill(ax, geo.walkable, facecolor="#7a0403", edgecolor="none", alpha=0.55, zorder=1.5)
        im = ax.imshow(img, extent=ext, origin="lower", cmap=cmap, zorder=2, alpha=0.9,
                       interpolation="nearest")
        fig.colorbar(im, ax=ax, shrink=0.7,
                     label="GP posterior sd, median over access points (dB)")
        pts = [d for d in (_read(p, ["x_m", "y_m"]) for _, p in job["points"]) if d is not None]
        sp = pd.concat(pts) if pts else pd.DataFrame({"x_m": [], "y_m": []})
        spots = _spots(geo.walkable, per["x_m"].to_numpy(), per["y_m"].to_numpy(),
                       per["sd"].to_numpy(), sp["x_m"].to_numpy(), sp["y_m"].to_numpy())
        for i, (x, y, s, _) in enumerate(spots, 1):
            ax.plot(x, y, "o", ms=16, mfc="white", mec="k", zorder=5)
            ax.text(x, y, str(i), ha="center", va="center", fontsize=9, weight="bold", zorder=6)
        for _, xy in _paths(job):
            ax.plot(xy[:, 0], xy[:, 1], color="k", lw=0.4, alpha=0.5, zorder=3)
        handles = [PathPatch(MplPath([[0, 0]]), facecolor="#7a0403", alpha=0.55,
                             label="walkable, beyond the map's grid: no map at all"),
                   Line2D([], [], marker="o", ls="none", ms=10, mfc="white", mec="k",
                          label="suggested next spots (least certain first, ≥ 15 m apart)"),
                   Line2D([], [], color="k", lw=0.6, label="published paths")]
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0, -0.08), fontsize=8,
                  ncol=3)
    else:
        ax.text(0.5, 0.5, "no GP map for this floor", transform=ax.transAxes, ha="center")
    ax.set_title("Map confidence: walk here next (red = least certain)"
                 + (f", {n_aps} APs" if n_aps else ""))
    _save(fig, job["out"])
    return {"spots": spots}


def _floor_aps(job):
    blocks = _gp_blocks(job["gpmap"], "mean_dbm")
    if blocks is not None:
        bx, by, mean, names = blocks
        order = np.argsort(-mean.max(axis=1), kind="stable")[:job["k"]]
        maps = {str(names[i]): (bx, by, mean[i]) for i in order}
    else:
        g = _read(job["gpmap"], ["x_m", "y_m", "bssid", "mean_dbm"])
        if g is None or not len(g):
            return {}
        top_ = g.groupby("bssid")["mean_dbm"].max().sort_values(ascending=False).index[:job["k"]]
        maps = {str(ap): (a["x_m"].to_numpy(), a["y_m"].to_numpy(), a["mean_dbm"].to_numpy())
                for ap in top_ for a in [g[g["bssid"] == ap]]}
    if not maps:
        return {}
    top = list(maps)
    allv = np.concatenate([v for _, _, v in maps.values()])
    vmin, vmax = float(np.quantile(allv, 0.02)), float(allv.max())
    pts = [d for d in (_read(p, ["x_m", "y_m", "bssid"]) for _, p in job["points"]) if d is not None]
    sp = pd.concat(pts) if pts else None
    ncol = 3
    nrow = int(np.ceil(len(top) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=_figsize(job, width=15, cols=ncol, rows=nrow,
                                                          extra_h=0.6 + 0.3 * nrow),
                             squeeze=False)
    im = None
    for ax, ap in zip(axes.ravel(), top):
        img, ext = _grid(*maps[ap])
        _draw_plan(ax, job, fill=False, image_alpha=0.0)
        im = ax.imshow(img, extent=ext, origin="lower", cmap="viridis", vmin=vmin, vmax=vmax,
                       zorder=0.5, interpolation="nearest")
        n = 0
        if sp is not None:
            s = sp[sp["bssid"] == ap]
            n = len(s)
            ax.scatter(s["x_m"], s["y_m"], s=3, color="w", edgecolors="k", linewidths=0.3,
                       zorder=3)
        ax.set_title(f"{ap} ({n} readings)", fontsize=10)
    for ax in axes.ravel()[len(top):]:
        ax.axis("off")
    if im is not None:
        cax = fig.add_axes([0.89, 0.15, 0.015, 0.7])
        fig.colorbar(im, cax=cax, label="GP mean RSS (dBm)")
    fig.suptitle(f"GP mean maps of the {len(top)} strongest access points "
                 "(dots: the AP's labelled readings)")
    fig.subplots_adjust(left=0.05, right=0.86, bottom=0.06, top=0.9, wspace=0.25, hspace=0.3)
    _save(fig, job["out"], tight=False)
    return {"aps": [str(a) for a in top]}


def _floor_rss90(job):
    heat = _read(job["heat"])
    cdf = _read(job["cdf"])
    fig, axes = plt.subplots(1, 2, figsize=(15, max(5.0, _figsize(job, width=9)[1])),
                             gridspec_kw={"width_ratios": [1.6, 1]})
    _draw_plan(axes[0], job, image_alpha=0.3)
    ref = job["reference"]
    if heat is not None and len(heat):
        img, ext = _grid(heat["x_m"].to_numpy(), heat["y_m"].to_numpy(),
                         heat["rss90_median_db"].to_numpy())
        im = axes[0].imshow(img, extent=ext, origin="lower", cmap="magma_r", zorder=2,
                            interpolation="nearest")
        fig.colorbar(im, ax=axes[0], shrink=0.8, label="RSS90, median over APs (dB)")
    axes[0].set_title("RSS90: PFSurvey map vs reference map")
    if cdf is not None and len(cdf):
        axes[1].plot(cdf["rss90_db"], cdf["quantile"], color="#d62728",
                     label=f"PFSurvey map vs reference map built from {ref}")
        axes[1].legend(loc="lower right", fontsize=8)
    axes[1].set_xlabel("RSS90 (dB): |difference| the two maps stay within with 90 % probability")
    axes[1].set_ylabel("share of grid points and APs")
    axes[1].grid(alpha=0.3)
    axes[1].set_title("RSS90 CDF")
    _save(fig, job["out"])
    return {}


def _floor_positioning(job):
    loc = _read(job["points"])
    fig, ax = plt.subplots(figsize=(8, 5.5))
    ref = job["reference"]
    names = {"pfs": "PFSurvey map", "ref": f"reference map (from {ref})"}
    colors = {"pfs": "#d62728", "ref": "#000000"}
    title = "One-shot WiFi positioning on each map"
    if loc is not None and len(loc):
        kind = np.where(loc["test"].to_numpy() == "manual", "manual survey points",
                        "the walks' own scans at their true positions")
        kinds = sorted(set(kind))
        for (m, k), g in loc.groupby([loc["map"], kind]):
            v = np.sort(g["error_m"].to_numpy())
            ax.plot(v, np.arange(1, v.size + 1) / v.size, color=colors.get(m),
                    ls="-" if k.startswith("the") else "--",
                    label=f"{names.get(m, m)}" + (f"; test: {k}" if len(kinds) > 1 else "")
                          + f" (n = {v.size}, median {np.median(v):.1f} m)")
        if len(kinds) == 1:
            title += f"\ntest scans: {kinds[0]}"
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0, -0.12), ncol=1)
    ax.set_xlabel("positioning error (m)")
    ax.set_ylabel("CDF")
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    _save(fig, job["out"])
    return {}


def _error_cdf(job):
    fig, ax = plt.subplots(figsize=(8, 5.5))
    colors = job["colors"]
    for meth, v in job["errors"].items():
        v = np.sort(np.asarray(v, float))
        if v.size:
            ax.plot(v, np.arange(1, v.size + 1) / v.size, color=_color(colors, meth),
                    lw=2.0 if meth in CORE_COLORS else 1.2,
                    label=f"{_LABELS.get(meth, meth)} (median {np.median(v):.1f} m, n = {v.size})")
    ax.set_xlabel("position error against truth (m)")
    ax.set_ylabel("CDF")
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(job["title"])
    _save(fig, job["out"])
    return {}


_KINDS = {"walk": _walk, "floor_walks": _floor_walks, "floor_coverage": _floor_coverage,
          "floor_density": _floor_density, "floor_confidence": _floor_confidence,
          "floor_aps": _floor_aps, "floor_rss90": _floor_rss90,
          "floor_positioning": _floor_positioning, "error_cdf": _error_cdf}


def render(job: dict[str, Any]) -> dict[str, Any]:
    """Draw one job; returns ``{"out", "ok", "error", **figures}``."""
    import time

    t0 = time.perf_counter()
    try:
        res = _KINDS[job["kind"]](job) or {}
        return {"out": job["out"], "ok": Path(job["out"]).exists(), "error": None,
                "seconds": time.perf_counter() - t0, **res}
    except Exception as exc:  # noqa: BLE001 - one broken figure must not stop the report
        import traceback

        plt.close("all")
        return {"out": job["out"], "ok": False,
                "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}
