"""The floor page's figures: floorplan, walks, coverage, maps, RSS90 and positioning.

The floorplan, walks, coverage, density, confidence, access points, RSS90, positioning and
the error CDF."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import PathPatch  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402

from pfsurvey.report.plotting import (  # noqa: E402
    core_colors,
    draw_plan,
    fill_geom,
    floor_geometry,
    gp_blocks,
    grid_image,
    method_color,
    method_labels,
    plan_bounds,
    plan_figsize,
    read_parquet,
    save_png,
)

#: how a lost walk is drawn (grey, dashed): it is shown, but is not coverage
LOST_COLOR = "#888888"


def _paths(job) -> list[tuple[str, np.ndarray]]:
    out = []
    for w, p in job["paths"]:
        d = read_parquet(p, ["x_m", "y_m"])
        if d is not None and len(d):
            out.append((w, d.to_numpy(float)))
    return out


def floor_plan(job):
    """What pfsurvey uses of the floor, drawn as ``pfsurvey floorplan`` draws it
    (`pfsurvey.floorplan.draw.plot_floor`: image underneath, scale bar, north arrow)."""
    from pfsurvey.floorplan.draw import plot_floor

    fig, ax = plt.subplots(figsize=plan_figsize(job))
    geo = plot_floor(ax, job["floorplan"])
    ax.set_title(
        f"The floorplan pfsurvey uses: {geo.walkable.area:.0f} m² walkable, "
        f"{len(geo.doors)} doors, {len(geo.rooms)} rooms, {len(geo.obstacles)} obstacles"
    )
    save_png(fig, job["out"])
    return {"walkable_m2": float(geo.walkable.area), "n_doors": len(geo.doors)}


def floor_walks(job):
    fig, ax = plt.subplots(figsize=plan_figsize(job))
    draw_plan(ax, job)
    paths = _paths(job)
    lost = set(job.get("lost", ()))
    cmap = plt.get_cmap("tab20")
    for i, (w, xy) in enumerate(paths):
        n = job["numbers"].get(w, i + 1)
        if w in lost:
            col, style, label = LOST_COLOR, "--", f"{n} lost"
        else:
            col, style, label = cmap(i % 20), "-", str(n)
        ax.plot(xy[:, 0], xy[:, 1], style, color=col, lw=1.3, zorder=3)
        ax.plot(xy[0, 0], xy[0, 1], "o", color=col, mec="k", ms=5, zorder=4)
        ax.annotate(label, xy[0], xytext=(3, 3), textcoords="offset points", fontsize=7, zorder=5)
    n_lost = sum(w in lost for w, _ in paths)
    ax.set_title(
        f"All {len(paths)} published walks (numbers as in the walk table; "
        "dot = start"
        + (f"; {n_lost} lost: grey, dashed" if n_lost else "")
        + ")"
        + (", over the floor image" if job.get("image") else "")
    )
    save_png(fig, job["out"])
    return {"n_lost": n_lost}


def floor_coverage(job):
    from pfsurvey.report.coverage import floor_coverage

    geo, _ = floor_geometry(job["floorplan"])
    paths = _paths(job)
    cov = floor_coverage(geo.walkable, geo.rooms, [xy for _, xy in paths], job["radius_m"])
    truth_unvisited = None
    if job.get("truth_paths"):
        tp = [
            d.to_numpy(float)
            for d in (read_parquet(p, ["x_m", "y_m"]) for p in job["truth_paths"])
            if d is not None and len(d)
        ]
        truth_unvisited = floor_coverage(
            geo.walkable, geo.rooms, tp, job["radius_m"]
        ).unvisited_rooms
    fig, ax = plt.subplots(figsize=plan_figsize(job, extra_h=2.0))
    draw_plan(ax, job, fill=False, image_alpha=0.3)
    fill_geom(ax, geo.walkable, facecolor="#f4cccc", edgecolor="none", zorder=0.5)
    fill_geom(ax, cov.covered, facecolor="#6aa84f", edgecolor="none", alpha=0.75, zorder=0.6)
    rooms = dict(geo.rooms)
    for name in cov.unvisited_rooms:
        fill_geom(
            ax, rooms[name], facecolor="none", edgecolor="#cc0000", hatch="///", lw=1.0, zorder=2
        )
    for _, xy in paths:
        ax.plot(xy[:, 0], xy[:, 1], color="k", lw=0.4, alpha=0.6, zorder=3)
    lost = _paths({"paths": job.get("lost_paths", [])})
    for _, xy in lost:
        ax.plot(xy[:, 0], xy[:, 1], "--", color=LOST_COLOR, lw=0.8, zorder=3)
    handles = [
        PathPatch(
            MplPath([[0, 0]]),
            facecolor="#6aa84f",
            alpha=0.75,
            label=f"covered: within {cov.radius_m:g} m of a published path "
            f"({100 * cov.share:.1f} %)",
        ),
        PathPatch(MplPath([[0, 0]]), facecolor="#f4cccc", label="walkable, not covered"),
        PathPatch(
            MplPath([[0, 0]]),
            facecolor="none",
            edgecolor="#cc0000",
            hatch="///",
            label=f"rooms no published path entered ({len(cov.unvisited_rooms)} of {cov.n_rooms})",
        ),
        Line2D([], [], color="k", lw=0.6, label="published paths"),
    ]
    if lost:
        handles.append(
            Line2D(
                [],
                [],
                ls="--",
                color=LOST_COLOR,
                lw=0.8,
                label=f"lost walks ({len(lost)}): not counted",
            )
        )
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0, -0.1), fontsize=8, ncol=2)
    ax.set_title(f"Coverage: {100 * cov.share:.1f} % of {cov.walkable_m2:.0f} m² walkable area")
    save_png(fig, job["out"])
    return {
        "coverage_share": cov.share,
        "walkable_m2": cov.walkable_m2,
        "covered_m2": cov.covered_m2,
        "unvisited_rooms": cov.unvisited_rooms,
        "unvisited_rooms_truth": truth_unvisited,
        "n_rooms": cov.n_rooms,
        "radius_m": cov.radius_m,
        "lost_walks": [w for w, _ in lost],
    }


def floor_density(job):
    pts = [d for d in (read_parquet(p, ["x_m", "y_m"]) for _, p in job["points"]) if d is not None]
    fig, ax = plt.subplots(figsize=plan_figsize(job, width=12.5))
    draw_plan(ax, job, image_alpha=0.3)
    b = plan_bounds(job)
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
            im = ax.imshow(
                h,
                extent=(xe[0], xe[-1], ye[0], ye[-1]),
                origin="lower",
                cmap="viridis",
                norm=LogNorm(vmin=1, vmax=max(2, np.nanmax(h))),
                zorder=2,
                alpha=0.9,
                interpolation="nearest",
            )
            fig.colorbar(
                im,
                ax=ax,
                shrink=0.7,
                label=f"WiFi readings per {cell:g} m × {cell:g} m cell (log scale)",
            )
        ax.set_xlim(b[0], b[2])
        ax.set_ylim(b[1], b[3])
    ax.set_title(f"Survey-point density: {n} labelled WiFi readings")
    save_png(fig, job["out"])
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
    X, Y = np.meshgrid(
        np.arange(x0 + cell_m / 2, x1, cell_m), np.arange(y0 + cell_m / 2, y1, cell_m)
    )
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


def floor_confidence(job):
    blocks = gp_blocks(job["tables"]["map"], "var_db2")
    if blocks is not None:
        bx, by, var, _ = blocks
        per = pd.DataFrame(
            {"x_m": bx, "y_m": by, "sd": np.median(np.sqrt(np.clip(var, 0, None)), axis=0)}
        )
    else:
        g = read_parquet(job["tables"]["map"], ["x_m", "y_m", "var_db2"])
        per = None
        if g is not None and len(g):
            g["sd"] = np.sqrt(g["var_db2"].clip(lower=0))
            per = g.groupby(["x_m", "y_m"], sort=False)["sd"].median().reset_index()
    geo, _ = floor_geometry(job["floorplan"])
    fig, ax = plt.subplots(figsize=plan_figsize(job, width=12.5, extra_h=1.8))
    draw_plan(ax, job, image_alpha=0.3)
    spots = []
    n_aps = job["notes"].get("n_aps")
    cmap = plt.get_cmap("RdYlGn_r")
    if per is not None and len(per):
        img, ext = grid_image(per["x_m"].to_numpy(), per["y_m"].to_numpy(), per["sd"].to_numpy())
        fill_geom(ax, geo.walkable, facecolor="#7a0403", edgecolor="none", alpha=0.55, zorder=1.5)
        im = ax.imshow(
            img, extent=ext, origin="lower", cmap=cmap, zorder=2, alpha=0.9, interpolation="nearest"
        )
        fig.colorbar(im, ax=ax, shrink=0.7, label="GP posterior sd, median over access points (dB)")
        pts = [
            d for d in (read_parquet(p, ["x_m", "y_m"]) for _, p in job["points"]) if d is not None
        ]
        sp = pd.concat(pts) if pts else pd.DataFrame({"x_m": [], "y_m": []})
        spots = _spots(
            geo.walkable,
            per["x_m"].to_numpy(),
            per["y_m"].to_numpy(),
            per["sd"].to_numpy(),
            sp["x_m"].to_numpy(),
            sp["y_m"].to_numpy(),
        )
        for i, (x, y, _, _) in enumerate(spots, 1):
            ax.plot(x, y, "o", ms=16, mfc="white", mec="k", zorder=5)
            ax.text(x, y, str(i), ha="center", va="center", fontsize=9, weight="bold", zorder=6)
        for _, xy in _paths(job):
            ax.plot(xy[:, 0], xy[:, 1], color="k", lw=0.4, alpha=0.5, zorder=3)
        handles = [
            PathPatch(
                MplPath([[0, 0]]),
                facecolor="#7a0403",
                alpha=0.55,
                label="walkable, beyond the map's grid: no map at all",
            ),
            Line2D(
                [],
                [],
                marker="o",
                ls="none",
                ms=10,
                mfc="white",
                mec="k",
                label="suggested next spots (least certain first, ≥ 15 m apart)",
            ),
            Line2D([], [], color="k", lw=0.6, label="published paths"),
        ]
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0, -0.08), fontsize=8, ncol=3)
    else:
        ax.text(0.5, 0.5, "no GP map for this floor", transform=ax.transAxes, ha="center")
    ax.set_title(
        "Map confidence: walk here next (red = least certain)" + (f", {n_aps} APs" if n_aps else "")
    )
    save_png(fig, job["out"])
    return {"spots": spots}


def floor_aps(job):
    blocks = gp_blocks(job["tables"]["map"], "mean_dbm")
    if blocks is not None:
        bx, by, mean, names = blocks
        order = np.argsort(-mean.max(axis=1), kind="stable")[: job["params"]["k"]]
        maps = {str(names[i]): (bx, by, mean[i]) for i in order}
    else:
        g = read_parquet(job["tables"]["map"], ["x_m", "y_m", "bssid", "mean_dbm"])
        if g is None or not len(g):
            return {}
        top_ = (
            g.groupby("bssid")["mean_dbm"]
            .max()
            .sort_values(ascending=False)
            .index[: job["params"]["k"]]
        )
        maps = {
            str(ap): (a["x_m"].to_numpy(), a["y_m"].to_numpy(), a["mean_dbm"].to_numpy())
            for ap in top_
            for a in [g[g["bssid"] == ap]]
        }
    if not maps:
        return {}
    top = list(maps)
    allv = np.concatenate([v for _, _, v in maps.values()])
    vmin, vmax = float(np.quantile(allv, 0.02)), float(allv.max())
    pts = [
        d
        for d in (read_parquet(p, ["x_m", "y_m", "bssid"]) for _, p in job["points"])
        if d is not None
    ]
    sp = pd.concat(pts) if pts else None
    ncol = 3
    nrow = int(np.ceil(len(top) / ncol))
    fig, axes = plt.subplots(
        nrow,
        ncol,
        figsize=plan_figsize(job, width=15, cols=ncol, rows=nrow, extra_h=0.6 + 0.3 * nrow),
        squeeze=False,
    )
    im = None
    for ax, ap in zip(axes.ravel(), top):
        img, ext = grid_image(*maps[ap])
        draw_plan(ax, job, fill=False, image_alpha=0.0)
        im = ax.imshow(
            img,
            extent=ext,
            origin="lower",
            cmap="viridis",
            vmin=vmin,
            vmax=vmax,
            zorder=0.5,
            interpolation="nearest",
        )
        n = 0
        if sp is not None:
            s = sp[sp["bssid"] == ap]
            n = len(s)
            ax.scatter(s["x_m"], s["y_m"], s=3, color="w", edgecolors="k", linewidths=0.3, zorder=3)
        ax.set_title(f"{ap} ({n} readings)", fontsize=10)
    for ax in axes.ravel()[len(top) :]:
        ax.axis("off")
    if im is not None:
        cax = fig.add_axes([0.89, 0.15, 0.015, 0.7])
        fig.colorbar(im, cax=cax, label="GP mean RSS (dBm)")
    fig.suptitle(
        f"GP mean maps of the {len(top)} strongest access points (dots: the AP's labelled readings)"
    )
    fig.subplots_adjust(left=0.05, right=0.86, bottom=0.06, top=0.9, wspace=0.25, hspace=0.3)
    save_png(fig, job["out"], tight=False)
    return {"aps": [str(a) for a in top]}


def floor_rss90(job):
    heat = read_parquet(job["tables"]["heat"])
    cdf = read_parquet(job["tables"]["cdf"])
    fig, axes = plt.subplots(
        1,
        2,
        figsize=(15, max(5.0, plan_figsize(job, width=9)[1])),
        gridspec_kw={"width_ratios": [1.6, 1]},
    )
    draw_plan(axes[0], job, image_alpha=0.3)
    ref = job["reference"]
    if heat is not None and len(heat):
        img, ext = grid_image(
            heat["x_m"].to_numpy(), heat["y_m"].to_numpy(), heat["rss90_median_db"].to_numpy()
        )
        im = axes[0].imshow(
            img, extent=ext, origin="lower", cmap="magma_r", zorder=2, interpolation="nearest"
        )
        fig.colorbar(im, ax=axes[0], shrink=0.8, label="RSS90, median over APs (dB)")
    axes[0].set_title("RSS90: PFSurvey map vs reference map")
    if cdf is not None and len(cdf):
        axes[1].plot(
            cdf["rss90_db"],
            cdf["quantile"],
            color="#d62728",
            label=f"PFSurvey map vs reference map built from {ref}",
        )
        axes[1].legend(loc="lower right", fontsize=8)
    axes[1].set_xlabel("RSS90 (dB): |difference| the two maps stay within with 90 % probability")
    axes[1].set_ylabel("share of grid points and APs")
    axes[1].grid(alpha=0.3)
    axes[1].set_title("RSS90 CDF")
    save_png(fig, job["out"])
    return {}


def floor_positioning(job):
    loc = read_parquet(job["tables"]["points"])
    fig, ax = plt.subplots(figsize=(8, 5.5))
    ref = job["reference"]
    names = {"pfs": "PFSurvey map", "ref": f"reference map (from {ref})"}
    colors = {"pfs": "#d62728", "ref": "#000000"}
    title = "One-shot WiFi positioning on each map"
    if loc is not None and len(loc):
        kind = np.where(
            loc["test"].to_numpy() == "manual",
            "manual survey points",
            "the walks' own scans at their true positions",
        )
        kinds = sorted(set(kind))
        for (m, k), g in loc.groupby([loc["map"], kind]):
            v = np.sort(g["error_m"].to_numpy())
            ax.plot(
                v,
                np.arange(1, v.size + 1) / v.size,
                color=colors.get(m),
                ls="-" if k.startswith("the") else "--",
                label=f"{names.get(m, m)}"
                + (f"; test: {k}" if len(kinds) > 1 else "")
                + f" (n = {v.size}, median {np.median(v):.1f} m)",
            )
        if len(kinds) == 1:
            title += f"\ntest scans: {kinds[0]}"
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0, -0.12), ncol=1)
    ax.set_xlabel("positioning error (m)")
    ax.set_ylabel("CDF")
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    save_png(fig, job["out"])
    return {}


def error_cdf(job):
    fig, ax = plt.subplots(figsize=(8, 5.5))
    colors = job["colors"]
    for meth, v in job["errors"].items():
        v = np.sort(np.asarray(v, float))
        if v.size:
            ax.plot(
                v,
                np.arange(1, v.size + 1) / v.size,
                color=method_color(colors, meth),
                lw=2.0 if meth in core_colors() else 1.2,
                label=f"{method_labels().get(meth, meth)} (median {np.median(v):.1f} m, n = {v.size})",
            )
    ax.set_xlabel("position error against truth (m)")
    ax.set_ylabel("CDF")
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(job["title"])
    save_png(fig, job["out"])
    return {}
