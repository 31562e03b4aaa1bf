"""The walk page's figure: trajectories, particle clouds, closures and errors over time.

Drawn on the floorplan."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from pfsurvey.pipeline.registry import Role  # noqa: E402
from pfsurvey.report.plotting import (  # noqa: E402
    bbox_of,
    draw_plan,
    legend_corner,
    method_color,
    method_labels,
    read_parquet,
    save_png,
    xy_of,
)


def closure_step_pairs(pairs: Any) -> Any:
    """The distinct step closures of the ``closures_all`` table, each with ``valid``.

    A step pair that several candidate segment pairs map to is one closure: the validated
    ones are then exactly the ``closures`` table PF2 weighs and the true/false counts score
    (`pfsurvey.closures.detect.detect_closures`). A pair both validated and rejected (by
    different candidates) counts as validated.

    Parameters
    ----------
    pairs : DataFrame
        ``step``, ``partner_step``, ``t_ms``, ``partner_t_ms`` and (optional) ``valid``.

    Returns
    -------
    DataFrame
        One row per ``(step, partner_step)``, ``valid`` bool; validated rows first.
    """
    out = pairs.copy()
    out["valid"] = out["valid"].astype(bool) if "valid" in out else True
    out = out.sort_values("valid", ascending=False, kind="stable")
    return out.drop_duplicates(["step", "partner_step"]).reset_index(drop=True)


def draw_checkins(ax, path: str | None, traj) -> Any:
    """The walk's check-ins on ``ax``: taps (diamonds) and chain ends (squares), each joined
    to the trajectory at its time; those over `FLAG_SIGMAS` sigma off ringed in red.
    Returns their x, y (for the legend's corner), or None when there are none."""
    from pfsurvey.report.checkins import FLAG_SIGMAS, read_residuals

    if not path:
        return None
    r = read_residuals(path, traj)
    if r is None or not len(r):
        return None
    ok = np.isfinite(r["residual_m"].to_numpy(float))
    if ok.any():
        seg = np.stack(
            [
                r.loc[ok, ["x_m", "y_m"]].to_numpy(float),
                r.loc[ok, ["est_x_m", "est_y_m"]].to_numpy(float),
            ],
            axis=1,
        )
        ax.add_collection(LineCollection(list(seg), colors="#7b3294", linewidths=1.0, zorder=7))
    for src, marker, face, label in (
        ("tap", "D", "#c2a5cf", "check-in (tap)"),
        ("chain", "s", "#fdb863", "check-in (next walk's start)"),
    ):
        g = r[r["source"] == src]
        if len(g):
            ax.plot(
                g["x_m"],
                g["y_m"],
                marker,
                color=face,
                mec="#40004b",
                ms=7,
                ls="none",
                zorder=8,
                label=f"{label} ({len(g)})",
            )
    bad = r[r["flagged"]]
    if len(bad):
        ax.plot(
            bad["x_m"],
            bad["y_m"],
            "o",
            mfc="none",
            mec="#e41a1c",
            mew=2.0,
            ms=15,
            ls="none",
            zorder=9,
            label=f"check-in > {FLAG_SIGMAS:g} sigma off ({len(bad)})",
        )
    for i, row in enumerate(r.itertuples(), 1):
        ax.annotate(
            str(i),
            (row.x_m, row.y_m),
            xytext=(5, 5),
            textcoords="offset points",
            fontsize=7,
            color="#40004b",
            zorder=9,
        )
    return r[["x_m", "y_m"]].to_numpy()


def walk_figure(job: dict[str, Any]) -> dict[str, Any]:
    """The walk figure; ``job["tables"]`` as `pfsurvey.report.build._walk_tables` gives it:
    a path per role, the filters' trajectories as (method, label, path), the final one
    last, the clouds as (label, path) and the variants' paths."""
    t = job["tables"]
    colors = job["colors"]
    labels = method_labels()
    truth = read_parquet(t.get(Role.TRUTH))
    steps = read_parquet(t.get(Role.DEAD_RECKONING), ["t_ms", "x_m", "y_m"])
    pdr_method, pdr_label = t.get("dead_reckoning_method") or ("", "PDR")
    trajs = [
        (m, lab, df)
        for m, lab, p in t.get("trajectories") or ()
        if (df := read_parquet(p, ["step", "t_ms", "x_m", "y_m"])) is not None
    ]
    # closures are found on the first filter's trajectory; the last one is the final one
    first = trajs[0] if trajs else None
    first_df = first[2] if first else None
    main_m, main_lab, main = trajs[-1] if trajs else (None, None, None)
    ci = read_parquet(job.get("checkins"), ["x_m", "y_m"])
    bbox = bbox_of(
        (
            [xy_of(truth)] + [xy_of(d) for *_, d in trajs]
            if truth is not None or trajs
            else [xy_of(steps)]
        )
        + [xy_of(ci)]
    )
    waypoints = job.get("truth_kind") == "waypoints"
    ratio = (bbox[3] - bbox[1]) / max(bbox[2] - bbox[0], 1e-9)
    ph = float(np.clip(6.2 * ratio, 3.0, 5.8))
    fig, axes = plt.subplots(2, 2, figsize=(13, 2 * ph + 1.6))
    a_traj, a_base, a_clo, a_cloud = axes.ravel()

    def draw_truth(ax, lw=1.6):
        if truth is not None and len(truth):
            ax.plot(
                truth["x_m"],
                truth["y_m"],
                "-o" if waypoints else "-",
                color=colors[Role.TRUTH],
                lw=lw,
                ms=3.5,
                label="truth" + (" (surveyor waypoints)" if waypoints else ""),
                zorder=5,
            )

    # (a) the trajectories
    draw_plan(a_traj, job, bbox)
    draw_truth(a_traj)
    if steps is not None:
        a_traj.plot(
            steps["x_m"],
            steps["y_m"],
            "--",
            color=method_color(colors, pdr_method),
            lw=1.1,
            label=pdr_label,
            zorder=3,
        )
    for k, (m, _, df) in enumerate(trajs):
        lw = 1.8 if k == len(trajs) - 1 else 1.2
        a_traj.plot(
            df["x_m"],
            df["y_m"],
            color=method_color(colors, m),
            lw=lw,
            label=labels.get(m, m),
            zorder=4,
        )
    st = read_parquet(t.get(Role.STRAIGHT))
    if st is not None and main is not None and "straight" in st and st["straight"].any():
        sel = main.merge(st.loc[st["straight"], ["step"]], on="step")
        a_traj.scatter(
            sel["x_m"],
            sel["y_m"],
            s=7,
            color="#2ca02c",
            zorder=6,
            label=f"straight-line steps ({len(sel)})",
        )
    start = job.get("start")
    if start:
        a_traj.plot(
            *start,
            marker="^",
            color="#ffbf00",
            mec="k",
            ms=10,
            ls="none",
            zorder=7,
            label="given start",
        )
    ci_xy = draw_checkins(a_traj, job.get("checkins"), main if main is not None else steps)
    pts_a = [xy_of(truth), xy_of(steps)] + [xy_of(d) for *_, d in trajs] + [ci_xy]
    a_traj.legend(loc=legend_corner(bbox, pts_a), fontsize=8, framealpha=0.85)
    a_traj.set_title("Trajectories (PDR drawn as is; it may leave the view)")

    # (b) baselines and ablations
    draw_plan(a_base, job, bbox, image=False)
    draw_truth(a_base, lw=1.2)
    n_base = 0
    base_xy = []
    for path in t.get("variants") or ():
        df = read_parquet(path)
        if df is None or not len(df):
            continue
        for meth, g in df.groupby("method", sort=True):
            a_base.plot(
                g["x_m"],
                g["y_m"],
                color=method_color(colors, str(meth)),
                lw=1.1,
                label=str(meth),
                zorder=3,
            )
            base_xy.append(xy_of(g))
            n_base += 1
    if main is not None and len(trajs) > 1:
        a_base.plot(
            main["x_m"],
            main["y_m"],
            color=method_color(colors, str(main_m)),
            lw=1.0,
            alpha=0.7,
            label=labels.get(str(main_m), str(main_m)),
            zorder=4,
        )
    if n_base == 0:
        a_base.text(
            0.5,
            0.5,
            "no baselines or ablations were run\n(pf1.baselines, pf2.ablations)",
            transform=a_base.transAxes,
            ha="center",
            va="center",
            fontsize=10,
            bbox=dict(fc="white", ec="0.6"),
        )
    a_base.legend(loc=legend_corner(bbox, pts_a + base_xy), fontsize=8, framealpha=0.85)
    a_base.set_title(f"Baselines and ablations ({n_base})")

    # (c) loop closures on PF1
    draw_plan(a_clo, job, bbox, image=False)
    pairs = read_parquet(t.get(Role.CLOSURES_BEFORE))
    cands = read_parquet(t.get(Role.CLOSURE_CANDIDATES))
    n_ok = n_bad = 0
    first_m, first_lab = (first[0], first[1]) if first else ("", "")
    if first_df is not None:
        a_clo.plot(
            first_df["x_m"],
            first_df["y_m"],
            color=method_color(colors, first_m),
            lw=0.9,
            alpha=0.6,
            zorder=2,
        )
        tt = first_df["t_ms"].to_numpy(float)
        xx, yy = first_df["x_m"].to_numpy(), first_df["y_m"].to_numpy()
        if pairs is not None and len(pairs):
            pairs = closure_step_pairs(pairs)
            valid = pairs["valid"].to_numpy(bool)
            a = pairs["t_ms"].to_numpy(float)
            b = pairs["partner_t_ms"].to_numpy(float)
            seg = np.stack(
                [
                    np.c_[np.interp(a, tt, xx), np.interp(a, tt, yy)],
                    np.c_[np.interp(b, tt, xx), np.interp(b, tt, yy)],
                ],
                axis=1,
            )
            n_ok, n_bad = int(valid.sum()), int((~valid).sum())
            if n_bad:
                a_clo.add_collection(
                    LineCollection(
                        seg[~valid], colors="#ff7f0e", linewidths=0.8, alpha=0.8, zorder=3
                    )
                )
            if n_ok:
                a_clo.add_collection(
                    LineCollection(seg[valid], colors="#d62728", linewidths=1.2, zorder=4)
                )
    nc = len(cands) if cands is not None else 0
    nv = int(cands["valid"].sum()) if cands is not None and "valid" in cands else 0
    handles = [
        Line2D(
            [],
            [],
            color=method_color(colors, first_m),
            alpha=0.6,
            label=f"{first_lab} trajectory",
        ),
        Line2D([], [], color="#ff7f0e", label=f"step closures rejected by validation ({n_bad})"),
        Line2D([], [], color="#d62728", lw=1.5, label=f"validated step closures ({n_ok})"),
    ]
    a_clo.legend(
        handles=handles, loc=legend_corner(bbox, [xy_of(first_df)]), fontsize=8, framealpha=0.85
    )
    if nc == 0:
        a_clo.text(
            0.5,
            0.06,
            "no closure candidates on this walk",
            transform=a_clo.transAxes,
            ha="center",
            fontsize=9,
            bbox=dict(fc="white", ec="0.6"),
        )
    a_clo.set_title(
        f"Loop closures: {nv} of {nc} candidate segment pairs valid, {n_ok} step closures"
    )

    # (d) the particle cloud
    clouds = t.get("clouds") or ()
    cloud_src, cloud_path = clouds[-1] if clouds else ("", None)
    cloud = read_parquet(cloud_path, ["step", "t_ms", "x_m", "y_m", "survives"])
    cbox = bbox
    if cloud is not None and len(cloud):
        q = cloud[["x_m", "y_m"]].quantile([0.01, 0.99]).to_numpy()
        cbox = (
            min(bbox[0], q[0, 0]),
            min(bbox[1], q[0, 1]),
            max(bbox[2], q[1, 0]),
            max(bbox[3], q[1, 1]),
        )
    draw_plan(a_cloud, job, cbox, image=False)
    main_label = f"{main_lab} trajectory"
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
            a_cloud.scatter(
                c["x_m"], c["y_m"], s=3, color=col, alpha=0.5, lw=0, zorder=3, rasterized=True
            )
            legend_steps.append(
                (
                    col,
                    f"step {s} (t = {(tm - t0) / 1000:.0f} s, "
                    f"{int((cloud['step'] == s).sum())} particles)",
                )
            )
            if truth is not None and len(truth) > 1:
                a_cloud.plot(
                    np.interp(tm, truth["t_ms"], truth["x_m"]),
                    np.interp(tm, truth["t_ms"], truth["y_m"]),
                    "*",
                    color=col,
                    mec="k",
                    ms=13,
                    zorder=6,
                )
        handles, _ = a_cloud.get_legend_handles_labels()
        handles = (
            [Line2D([], [], color="0.4", lw=0.8, label=main_label)] if main is not None else []
        )
        handles += [
            Line2D([], [], marker="o", ls="none", color=c, ms=6, label=lab)
            for c, lab in legend_steps
        ]
        if truth is not None and len(truth) > 1:
            handles.append(
                Line2D(
                    [],
                    [],
                    marker="*",
                    ls="none",
                    color="w",
                    mec="k",
                    ms=11,
                    label="truth at that step",
                )
            )
        a_cloud.legend(
            handles=handles,
            loc=legend_corner(cbox, [xy_of(main), xy_of(cloud)]),
            fontsize=8,
            framealpha=0.85,
        )
        a_cloud.set_title(
            f"{cloud_src.upper()} particle cloud at {len(steps_c)} steps "
            f"(up to 1000 particles shown per step)"
        )
    else:
        a_cloud.text(
            0.5,
            0.5,
            "no particle cloud stored",
            transform=a_cloud.transAxes,
            ha="center",
            va="center",
        )
        a_cloud.set_title("Particle cloud")
    fig.suptitle(job["title"], fontsize=12)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.05, top=0.92, wspace=0.16, hspace=0.2)
    save_png(fig, job["out"], tight=False)
    return {}


# ----------------------------------------------------------------------------- floor
