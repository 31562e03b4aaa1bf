"""``pfsurvey report``: an HTML page per building with PNG figures, under ``<art>/report/``.

Per walk: the trajectories on the floorplan (PDR, PF1, PF2 and truth when known) with the
straight-line steps, the loop closures before and after validation, and the particle cloud
at a chosen step. Per floor: GP heat maps (mean and variance) for one access point, the
RSS90 heat map and CDF, and positioning error CDFs. A summary table lists every walk with
its quality figures and a warning where a walk looks unreliable (depletion recoveries, few
closures, low coverage, failed stages).
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from pfsurvey.evaluate import evaluate  # noqa: E402
from pfsurvey.pipeline.store import ArtefactStore  # noqa: E402

__all__ = ["write_report", "walk_warnings"]

COLORS = {"truth": "k", "pdr": "tab:gray", "pf1": "tab:blue", "pf2": "tab:red"}


def _draw_floor(ax, fp) -> None:
    for x0, y0, x1, y1 in fp.walls:
        ax.plot([x0, x1], [y0, y1], color="0.35", lw=0.8, zorder=1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _table(store: ArtefactStore, rec: dict | None, table: str) -> pd.DataFrame | None:
    if rec is None:
        return None
    p = store.dir_for(rec["stage"], rec["key"]) / f"{table}.parquet"
    return pd.read_parquet(p) if p.exists() else None


def walk_warnings(stages: dict[str, dict], store: ArtefactStore, eval_rows: list[dict]) -> list[str]:
    """Reasons a walk looks unreliable (empty list when it looks fine)."""
    out = []
    for s, r in stages.items():
        if r["status"] == "failed":
            out.append(f"{s} failed: {r.get('error')}")
        for w in r.get("warnings") or []:
            out.append(f"{s}: {w}")
    for s in ("pf1", "pf2"):
        rec = stages.get(s)
        if rec and rec["status"] in ("ok", "cached"):
            m = store.lookup(s, rec["key"])
            n = (m.notes.get("recoveries") if m else 0) or 0
            if n:
                out.append(f"{s}: {n} depletion recoveries (particles all died)")
    cl = stages.get("closures")
    if cl and cl["status"] in ("ok", "cached"):
        c = _table(store, cl, "closures")
        if c is not None and len(c) < 5:
            out.append(f"few loop closures ({len(c)})")
    elif cl and cl["status"] == "skipped":
        out.append(f"no loop closures: {cl.get('reason')}")
    for e in eval_rows:
        if e["method"] in ("pf2", "pf1") and e.get("room_accuracy") is not None \
                and e["room_accuracy"] < 0.95:
            out.append(f"{e['method']} room accuracy {e['room_accuracy']:.2f}")
    return out


def _walk_figures(outdir: Path, name: str, stages: dict[str, dict], store: ArtefactStore,
                  fp, truth: pd.DataFrame | None) -> list[tuple[str, str]]:
    figs = []
    fig, ax = plt.subplots(figsize=(10, 6))
    _draw_floor(ax, fp)
    if truth is not None:
        ax.plot(truth["x_m"], truth["y_m"], "-" if len(truth) > 50 else "o-", color="k",
                lw=1.2, ms=3, label="truth", zorder=2)
    steps = _table(store, stages.get("steps"), "steps")
    if steps is not None:
        ax.plot(steps["x_m"], steps["y_m"], color=COLORS["pdr"], lw=0.8, label="PDR", zorder=2)
    for s in ("pf1", "pf2"):
        t = _table(store, stages.get(s), s)
        if t is not None:
            ax.plot(t["x_m"], t["y_m"], color=COLORS[s], lw=1.0, label=s.upper(), zorder=3)
    st = _table(store, stages.get("straight"), "straight")
    main = _table(store, stages.get("pf2"), "pf2")
    main = main if main is not None else _table(store, stages.get("pf1"), "pf1")
    if st is not None and main is not None and "straight" in st:
        sel = main.merge(st[st["straight"]][["step"]], on="step")
        ax.scatter(sel["x_m"], sel["y_m"], s=4, color="tab:green", label="straight-line steps",
                   zorder=4)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{name}: trajectories")
    fn = f"{name}_traj.png"
    fig.savefig(outdir / fn, dpi=110, bbox_inches="tight")
    plt.close(fig)
    figs.append((fn, "Trajectories on the floorplan"))

    cl_rec = stages.get("closures")
    pf1 = _table(store, stages.get("pf1"), "pf1")
    if cl_rec is not None and pf1 is not None and cl_rec["status"] in ("ok", "cached"):
        pairs = _table(store, cl_rec, "closures_all")
        cands = _table(store, cl_rec, "closure_candidates")
        closures = _table(store, cl_rec, "closures")
        fig, axes = plt.subplots(1, 2, figsize=(14, 5))
        t, x, y = pf1["t_ms"].to_numpy(float), pf1["x_m"].to_numpy(), pf1["y_m"].to_numpy()
        for ax, title, valid in ((axes[0], "closures before validation", None),
                                 (axes[1], "after validation (PDR loop closures)", True)):
            _draw_floor(ax, fp)
            ax.plot(x, y, color="tab:blue", lw=0.6, zorder=2)
            if valid is None and pairs is not None and len(pairs):
                sub = pairs.iloc[:: max(1, len(pairs) // 400)]
                for a, b in zip(sub["t_ms"], sub["partner_t_ms"]):
                    ax.plot([np.interp(a, t, x), np.interp(b, t, x)],
                            [np.interp(a, t, y), np.interp(b, t, y)], color="tab:orange", lw=0.4)
            if valid and closures is not None and len(closures):
                for a, b in zip(closures["t_ms"], closures["partner_t_ms"]):
                    ax.plot([np.interp(a, t, x), np.interp(b, t, x)],
                            [np.interp(a, t, y), np.interp(b, t, y)], color="tab:red", lw=0.5)
            n = len(cands) if cands is not None else 0
            nv = int(cands["valid"].sum()) if cands is not None and "valid" in cands else 0
            ax.set_title(f"{title} ({nv}/{n} candidates valid)" if valid else f"{title} ({n} candidates)")
        fn = f"{name}_closures.png"
        fig.savefig(outdir / fn, dpi=100, bbox_inches="tight")
        plt.close(fig)
        figs.append((fn, "Loop closures before and after validation"))

    for s in ("pf2", "pf1"):
        cloud = _table(store, stages.get(s), f"{s}_cloud")
        if cloud is not None and len(cloud):
            step = sorted(cloud["step"].unique())[len(cloud["step"].unique()) // 2]
            c = cloud[cloud["step"] == step]
            fig, ax = plt.subplots(figsize=(10, 6))
            _draw_floor(ax, fp)
            ax.scatter(c["x_m"], c["y_m"], s=2, alpha=0.4, color=COLORS[s], zorder=3)
            if truth is not None and "t_ms" in c:
                tm = float(c["t_ms"].iloc[0])
                ax.plot(np.interp(tm, truth["t_ms"], truth["x_m"]),
                        np.interp(tm, truth["t_ms"], truth["y_m"]), "k*", ms=12, zorder=4)
            ax.set_title(f"{name}: {s.upper()} particle cloud at step {step} ({len(c)} particles)")
            fn = f"{name}_{s}_cloud.png"
            fig.savefig(outdir / fn, dpi=100, bbox_inches="tight")
            plt.close(fig)
            figs.append((fn, f"{s.upper()} particle cloud"))
            break
    return figs


def _floor_figures(outdir: Path, name: str, stages: dict[str, dict], store: ArtefactStore,
                   fp) -> list[tuple[str, str]]:
    figs = []
    gp = _table(store, stages.get("gpmap"), "gpmap")
    if gp is not None and len(gp):
        ap = gp.groupby("bssid")["mean_dbm"].max().idxmax()
        g = gp[gp["bssid"] == ap]
        fig, axes = plt.subplots(1, 2, figsize=(14, 5))
        for ax, col, label in ((axes[0], "mean_dbm", "mean (dBm)"), (axes[1], "var_db2", "variance (dB²)")):
            _draw_floor(ax, fp)
            sc = ax.scatter(g["x_m"], g["y_m"], c=g[col], s=6, marker="s", cmap="viridis", zorder=2)
            fig.colorbar(sc, ax=ax, label=label)
            ax.set_title(f"GP map of AP {ap}: {label}")
        fn = f"{name}_gpmap.png"
        fig.savefig(outdir / fn, dpi=100, bbox_inches="tight")
        plt.close(fig)
        figs.append((fn, "GP heat maps (mean and variance) for one access point"))
    r90 = _table(store, stages.get("rss90"), "rss90")
    if r90 is not None and len(r90):
        col = "rss90_db"
        per_pt = r90.groupby(["x_m", "y_m"])[col].median().reset_index()
        fig, axes = plt.subplots(1, 2, figsize=(14, 5))
        _draw_floor(axes[0], fp)
        sc = axes[0].scatter(per_pt["x_m"], per_pt["y_m"], c=per_pt[col], s=6, marker="s",
                             cmap="magma", zorder=2)
        fig.colorbar(sc, ax=axes[0], label="median RSS90 over APs (dB)")
        v = np.sort(r90[col].to_numpy())
        axes[1].plot(v, np.arange(1, v.size + 1) / v.size)
        axes[1].set_xlabel("RSS90 (dB)")
        axes[1].set_ylabel("CDF")
        axes[1].grid(alpha=0.3)
        fn = f"{name}_rss90.png"
        fig.savefig(outdir / fn, dpi=100, bbox_inches="tight")
        plt.close(fig)
        figs.append((fn, "RSS90 heat map and CDF"))
    loc = _table(store, stages.get("positioning"), "positioning_points")
    if loc is not None and len(loc) and "error_m" in loc:
        fig, ax = plt.subplots(figsize=(7, 5))
        names = {"pfs": "PFSurvey map", "ref": "reference (manual survey) map"}
        for (m, test), g in loc.groupby(["map", loc["test"].where(loc["test"] == "manual", "walks")]):
            m = f"{names.get(m, m)}, test: {test}"
            v = np.sort(g["error_m"].to_numpy())
            ax.plot(v, np.arange(1, v.size + 1) / v.size, label=str(m))
        ax.set_xlabel("positioning error (m)")
        ax.set_ylabel("CDF")
        ax.legend()
        ax.grid(alpha=0.3)
        fn = f"{name}_positioning_cdf.png"
        fig.savefig(outdir / fn, dpi=100, bbox_inches="tight")
        plt.close(fig)
        figs.append((fn, "Positioning error CDFs"))
    return figs


def _error_cdf(outdir: Path, name: str, rows: list[dict]) -> str | None:
    """CDF of per-point errors per method, pooled over the evaluated walks in ``rows``
    (`pfsurvey.evaluate.evaluate` entries with ``errors``)."""
    errs: dict[str, list[np.ndarray]] = {}
    for e in rows:
        errs.setdefault(e["method"], []).append(e["errors"])
    if not errs:
        return None
    fig, ax = plt.subplots(figsize=(7, 5))
    for meth, parts in errs.items():
        v = np.sort(np.concatenate(parts))
        if v.size:
            ax.plot(v, np.arange(1, v.size + 1) / v.size, label=meth, color=COLORS.get(meth))
    ax.set_xlabel("position error (m)")
    ax.set_ylabel("CDF")
    ax.set_xlim(left=0)
    ax.legend()
    ax.grid(alpha=0.3)
    fn = f"{name}_error_cdf.png"
    fig.savefig(outdir / fn, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return fn


def write_report(art: str | Path) -> list[Path]:
    """Write ``<art>/report/<building>.html`` (+ PNGs) for every building of the last run.

    Returns
    -------
    list of Path
        The HTML pages written.
    """
    from pfsurvey.pipeline.context import load_floorplan_cached

    art = Path(art)
    run = json.loads((art / "run.json").read_text())
    store = ArtefactStore(art)
    outdir = art / "report"
    outdir.mkdir(parents=True, exist_ok=True)
    ev = evaluate(art, keep_errors=True)
    by_b: dict[str, dict] = {}
    for r in run["tasks"]:
        if r["stage"] == "plan":
            continue
        b = by_b.setdefault(r["building"], {"walks": {}, "floors": {}, "bdir": None})
        if r["status"] in ("ok", "cached", "skipped"):
            m = store.lookup(r["stage"], r["key"])
            if m is not None:
                b["bdir"] = b["bdir"] or m.identity.get("bdir")
        if r.get("walk"):
            b["walks"].setdefault((r["building"], r["floor"], r["walk"]), {})[r["stage"]] = r
        elif r.get("floor"):
            b["floors"].setdefault(r["floor"], {})[r["stage"]] = r
    pages = []
    for bid, b in by_b.items():
        if b["bdir"] is None:
            continue
        sections: list[str] = []
        rows_html = []
        for (bb, f, w), stages in sorted(b["walks"].items()):
            fp = load_floorplan_cached(str(Path(b["bdir"]) / "floors" / f / "floorplan.geojson"))
            erows = [e for e in ev["walks"] if (e["building"], e["floor"], e["walk"]) == (bb, f, w)]
            warns = walk_warnings(stages, store, erows)
            truth = _table(store, stages.get("ingest"), "truth")
            name = f"{bid}_{f}_{w}"
            figs = _walk_figures(outdir, name, stages, store, fp, truth)
            figure_html = "".join(f'<figure><img src="{fn}" alt="{html.escape(cap)}">'
                                  f"<figcaption>{html.escape(cap)}</figcaption></figure>"
                                  for fn, cap in figs)
            sections.append(f'<h3 id="{html.escape(name)}">{html.escape(f)} / {html.escape(w)}</h3>'
                            + figure_html)
            errs = ", ".join(f"{e['method']} p50 {e['error_p50_m']:.2f} m / p90 {e['error_p90_m']:.2f} m"
                             for e in erows if e["error_p50_m"] is not None)
            rooms = ", ".join(
                f"{e['method']} {e['room_accuracy']:.3f}"
                + (f" (±1.5 s {e['room_accuracy_door_tol']:.3f})"
                   if e.get("room_accuracy_door_tol") is not None else "")
                for e in erows if e.get("room_accuracy") is not None)
            status = " ".join(f"{s}:{r['status']}" for s, r in stages.items())
            warn_html = "<br>".join(html.escape(x) for x in warns) or "ok"
            cls = "warn" if warns else "good"
            rows_html.append(f'<tr class="{cls}"><td><a href="#{html.escape(name)}">{html.escape(w)}</a>'
                             f"</td><td>{html.escape(f)}</td><td>{html.escape(errs)}</td>"
                             f"<td>{html.escape(rooms)}</td><td>{html.escape(status)}</td>"
                             f"<td>{warn_html}</td></tr>")
        floor_html = []
        for f, stages in sorted(b["floors"].items()):
            fp = load_floorplan_cached(str(Path(b["bdir"]) / "floors" / f / "floorplan.geojson"))
            figs = _floor_figures(outdir, f"{bid}_{f}", stages, store, fp)
            floor_html.append(f"<h3>Floor {html.escape(f)}</h3>" + "".join(
                f'<figure><img src="{fn}" alt="{html.escape(cap)}"><figcaption>{html.escape(cap)}'
                f"</figcaption></figure>" for fn, cap in figs))
        cdf = _error_cdf(outdir, bid, [e for e in ev["walks"] if e["building"] == bid])
        cdf_html = (f'<figure><img src="{cdf}" alt="error CDF"><figcaption>Position error CDF per '
                    f"method over all walks with truth</figcaption></figure>") if cdf else ""
        page = f"""<!doctype html><html><head><meta charset="utf-8">
<title>PFSurvey report: {html.escape(bid)}</title>
<style>body{{font-family:sans-serif;margin:2em}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:4px 8px;font-size:13px;vertical-align:top}}
tr.warn td{{background:#fff3e0}} tr.good td{{background:#eef8ee}}
figure{{display:inline-block;margin:8px}} img{{max-width:100%}}</style></head><body>
<h1>PFSurvey report: building {html.escape(bid)}</h1>
<p>Run finished {html.escape(str(run.get('finished')))} in {run.get('elapsed_s')} s
({html.escape(str(run.get('scheduler')))}); tasks: {html.escape(json.dumps(run.get('counts')))}.</p>
<h2>Walks</h2>
<table><tr><th>walk</th><th>floor</th><th>error vs truth</th><th>room accuracy</th>
<th>stages</th><th>warnings</th></tr>{''.join(rows_html)}</table>
{cdf_html}
<h2>Floors</h2>{''.join(floor_html)}
<h2>Walk details</h2>{''.join(sections)}
</body></html>"""
        path = outdir / f"{bid}.html"
        path.write_text(page, encoding="utf-8")
        pages.append(path)
    return pages
