"""The report's HTML pages: the index, a page per floor and per walk (`write_pages`).

Also the small path and ordering helpers the figures share with them."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

from pfsurvey.files import json_text
from pfsurvey.pipeline.registry import (
    Role,
    declared_figures,
    trajectory_methods,
)
from pfsurvey.report.checkins import floor_checkins, floor_summary_html, walk_checkins_html
from pfsurvey.report.checks import walk_warnings, worst_tier
from pfsurvey.report.collect import (
    DASH,
    BuildingInfo,
    FloorInfo,
    WalkInfo,
    config_changes,
    final_method,
    provenance,
    walk_notes,
)
from pfsurvey.report.coverage import COVER_RADIUS_M
from pfsurvey.report.pages import (
    cell,
    esc,
    figure,
    fmt,
    page,
    provenance_html,
    sortable_table,
    warnings_html,
)
from pfsurvey.report.stage_figures import (
    declared_html,
    declared_walk_html,
    no_map_html,
    walks_in_map,
)

__all__ = [
    "write_pages",
    "order_methods",
    "rel_link",
    "floor_dir",
    "published_file",
    "core_methods",
    "final_method",
]


def core_methods() -> tuple[str, ...]:
    """The methods the stages label (`Score.label`: PDR, the filters), pipeline order."""
    return tuple(str(sc.method_name()) for sc in trajectory_methods())


def order_methods(methods) -> list[str]:
    ms = set(methods)
    core = core_methods()
    return [m for m in core if m in ms] + sorted(ms - set(core))


def rel_link(path: Path, start: Path) -> str:
    return os.path.relpath(path, start).replace(os.sep, "/")


#: the folder of the building pages: ids never meet the report's own file names
BUILDINGS = "buildings"


def floor_dir(out: Path, f: FloorInfo) -> Path:
    return out / BUILDINGS / f.building / f.floor


def published_file(art: Path, product: str, w: WalkInfo) -> Path | None:
    p = w.published.get(product)  # what the artefact index says is current
    return p if p is not None and p.exists() else None


def breadcrumbs(depth: int, *links: tuple[str, str]) -> str:
    up = "../" * depth
    return f'<a href="{up}index.html">report index</a>' + "".join(
        f' &rsaquo; <a href="{esc(h)}">{esc(t)}</a>' for h, t in links
    )


def walk_rows(f: FloorInfo, ev_walks: list[dict], methods: list[str], link_prefix: str):
    # the verdict and its reasons come first: the columns a surveyor reads before the rest
    headers = [
        ("#", "walk number, as on the floor overview"),
        ("walk", "walk id"),
        ("verdict", "worst warning tier"),
        ("warnings", "tiered: error, warning, note"),
        ("quality", "the walk's quality verdict (quality stage); reasons on hover"),
        ("heading", "heading source (steps manifest)"),
        ("steps", "detected steps"),
    ]
    for m in methods:
        headers += [
            (f"{m} p50 (m)", f"{m}: median position error against truth"),
            (f"{m} p90 (m)", f"{m}: 90th percentile position error against truth"),
        ]
    headers += [
        (
            "room acc. PF2",
            "share of PF2 points in the true room (±1.5 s at doors); — where truth has no rooms",
        ),
        ("closures", "validated step closures PF2 weighs (closures true + false)"),
        ("closures true", "of those, the step pairs within 1.5 m in truth (dense truth only)"),
        ("closures false", "of those, the step pairs farther than 1.5 m apart in truth"),
        ("stage time (s)", "sum of the walk's stage times when they were built"),
    ]
    rows, info = [], {}
    by: dict[str, dict[str, dict[str, Any]]] = {}  # walk -> method -> evaluation
    for e in ev_walks:
        if e["floor"] == f.floor and e["building"] == f.building:
            by.setdefault(e["walk"], {})[e["method"]] = e
    for i, w in enumerate(f.walks, 1):
        em = by.get(w.walk, {})
        sm = w.role_manifest(Role.DEAD_RECKONING)
        n_steps = sm.notes.get("steps") if sm else None
        warns = walk_warnings(w, list(em.values()), n_steps)
        tier = worst_tier(warns)
        v = walk_notes(w)
        times = {
            s: float(r["manifest"].elapsed_s)
            for s, r in w.stages.items()
            if r.get("manifest") is not None
        }
        cm = w.role_manifest(Role.CLOSURES)
        ncl = cm.notes.get("closures") if cm else None  # step pairs: true + false
        final = em.get(final_method() or "", {})
        ra = final.get("room_accuracy_door_tol")
        cells = [
            cell(i, 0),
            cell(
                w.walk,
                cls="wid",
                raw_html=f'<a href="{esc(link_prefix)}walk-{esc(w.walk)}.html">{esc(w.walk)}</a>',
            ),
            cell(
                {"error": 0, "warning": 1, "note": 2, "ok": 3}[tier],
                raw_html=f'<span class="tier {tier}">{tier}</span>',
            ),
            f'<td class="warns">{warnings_html(warns)}</td>',
            cell(v["quality"], title="; ".join(v["quality_reasons"]) or None),
            cell(v["heading_source"]),
            cell(n_steps, 0),
        ]
        for m in methods:
            e = em.get(m, {})
            cells += [cell(e.get("error_p50_m")), cell(e.get("error_p90_m"))]
        cells += [
            cell(ra, 3, title="truth has no rooms" if ra is None else None),
            cell(ncl, 0),
            cell(final.get("closures_true"), 0),
            cell(final.get("closures_false"), 0),
            cell(
                round(sum(times.values()), 2) if times else None,
                1,
                title=", ".join(f"{s} {t:.2f} s" for s, t in times.items()),
            ),
        ]
        rows.append((tier, "".join(cells)))
        info[w.walk] = {
            "number": i,
            "tier": tier,
            "warnings": warns,
            "verdict": v,
            "n_steps": n_steps,
            "times": times,
            "eval": em,
        }
    return headers, rows, info


def write_pages(
    art: Path, out: Path, run: dict, buildings: list[BuildingInfo], ev: dict, results: dict, colors
) -> list[Path]:
    pages: list[Path] = []
    floors_ev = {(e["building"], e["floor"]): e for e in ev["floors"]}
    summary: dict[str, Any] = {
        "generated": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "buildings": [],
    }
    index_parts = []
    for b in buildings:
        cfg = config_changes({"config": b.config} if b.config is not None else run)
        prov = provenance(b.records())
        bsum: dict[str, Any] = {
            "id": b.id,
            "source": b.source,
            "bdir": b.bdir,
            "provenance": prov,
            "floors": [],
        }
        floor_rows = []
        for f in b.floors.values():
            fd = floor_dir(out, f)
            fd.mkdir(parents=True, exist_ok=True)
            methods = order_methods(
                e["method"] for e in ev["walks"] if (e["building"], e["floor"]) == (b.id, f.floor)
            )
            headers, rows, info = walk_rows(f, ev["walks"], methods, "")
            cov = results.get(str(fd / "coverage.png"), {})
            conf = results.get(str(fd / "confidence.png"), {})
            fe = floors_ev.get((b.id, f.floor), {})
            tiers = {
                t: sum(1 for x in info.values() if x["tier"] == t)
                for t in ("error", "warning", "note", "ok")
            }
            quality: dict[str, int] = {}
            for x in info.values():
                q = x["verdict"]["quality"] or "not recorded"
                quality[q] = quality.get(q, 0) + 1
            n_pub = sum(1 for w in f.walks if published_file(art, "trajectories", w) is not None)
            # ---- walk pages
            checkins = floor_checkins(b, f)
            for w in f.walks:
                pages.append(
                    walk_page(
                        art,
                        out,
                        b,
                        f,
                        w,
                        info[w.walk],
                        results,
                        methods,
                        run,
                        cfg,
                        checkins.get(w.walk),
                    )
                )
            # ---- floor page
            fprov = provenance([r for r in b.records() if r.get("floor") == f.floor])

            def fig(name, caption):
                p = fd / name
                r = results.get(str(p))
                return figure(name, caption, ok=bool(r and r["ok"])) if r else ""

            unv = cov.get("unvisited_rooms")
            unv_html = (
                (", ".join(esc(x) for x in unv) if unv else "none") if unv is not None else DASH
            )
            spots = conf.get("spots") or []
            pos = walks_in_map(fe)
            rss = fe.get("rss90_median_db")
            cov_pct = 100 * cov["coverage_share"] if "coverage_share" in cov else None
            body = [
                provenance_html(fprov, cfg, b.source, run),
                f'<p><span class="box">{len(f.walks)} walks, {n_pub} published</span>'
                f'<span class="box">coverage {fmt(cov_pct, 1)} %'
                f" (within {COVER_RADIUS_M:g} m of a published path"
                + lost_note(cov.get("lost_walks"))
                + ")</span>"
                '<span class="box">verdicts: '
                + ", ".join(f"{v} {k}" for k, v in tiers.items() if v)
                + "</span>"
                + (
                    f'<span class="box">RSS90 median {fmt(rss, 1)} dB</span>'
                    if rss is not None
                    else ""
                )
                + floor_summary_html(checkins)
                + "</p>",
                no_map_html(f.stages),
                '<nav>Sections: <a href="#walks">walk table</a> <a href="#overview">overview</a> '
                '<a href="#plan">floorplan</a> '
                '<a href="#coverage">coverage</a> <a href="#density">density</a> '
                + "".join(
                    f'<a href="#{esc(fg.anchor or fg.name)}">{esc(fg.nav or fg.title)}</a> '
                    for _, fg in declared_figures("floor")
                )
                + '<a href="#errors">error CDF</a></nav>',
                '<h2 id="walks">Walks</h2>',
                sortable_table(
                    headers,
                    rows,
                    caption="Click a column header to sort. "
                    "Errors are against truth (— without truth); rows are "
                    "coloured by their worst warning tier.",
                ),
                '<h2 id="overview">All published walks</h2>',
                fig(
                    "walks.png",
                    "Every published walk (PF2 where it ran) on the floorplan"
                    + (" over the floor image" if f.image else "")
                    + "; the number at each start matches the walk table.",
                ),
                '<h2 id="plan">Floorplan</h2>',
                fig(
                    "plan.png",
                    "What pfsurvey uses of this floor (as pfsurvey floorplan draws it): walkable "
                    "area, walls, doors (green), rooms, obstacles (hatched), over the source image.",
                ),
                '<h2 id="coverage">Coverage</h2>',
                f"<p>Rooms no published path entered: {unv_html}.</p>",
                fig(
                    "coverage.png",
                    f"Walkable area within {COVER_RADIUS_M:g} m of a published "
                    "path (green) and not (pink); hatched: rooms no published path entered; "
                    "grey dashed: lost walks, not counted.",
                ),
                '<h2 id="density">Survey-point density</h2>',
                fig("density.png", "Labelled WiFi readings per cell (published survey points)."),
                *declared_html(fd, results, fe, f.stages, fig),
                '<h2 id="errors">Trajectory error</h2>',
                fig(
                    "error_cdf.png",
                    "Position error CDF per method, pooled over the floor's walks with truth.",
                ),
            ]
            html_path = fd / "index.html"
            html_path.write_text(
                page(f"{b.id} / floor {f.floor}", "".join(body), nav=breadcrumbs(3)),
                encoding="utf-8",
            )
            pages.append(html_path)
            floor_sum = {
                "floor": f.floor,
                "walks": len(f.walks),
                "published": n_pub,
                "coverage_share": cov.get("coverage_share"),
                "walkable_m2": cov.get("walkable_m2"),
                "covered_m2": cov.get("covered_m2"),
                "unvisited_rooms": cov.get("unvisited_rooms"),
                "unvisited_rooms_truth": cov.get("unvisited_rooms_truth"),
                "tiers": tiers,
                "quality": quality,
                "spots": spots,
                "walk_info": {
                    w: {
                        "tier": x["tier"],
                        "warnings": x["warnings"],
                        "quality": x["verdict"]["quality"],
                        "heading_source": x["verdict"]["heading_source"],
                    }
                    for w, x in info.items()
                },
            }
            bsum["floors"].append(floor_sum)
            rel = rel_link(html_path, out)
            thumb = (
                (
                    f'<a href="{esc(rel)}"><img src="{esc(rel_link(fd / "walks.png", out))}" '
                    f'alt="walks on {esc(f.floor)}"></a>'
                )
                if (fd / "walks.png").exists()
                else ""
            )
            floor_rows.append(
                "<tr>"
                + f'<td><a href="{esc(rel)}">{esc(f.floor)}</a></td>'
                + cell(len(f.walks), 0)
                + cell(n_pub, 0)
                + cell(100 * cov["coverage_share"] if "coverage_share" in cov else None, 1)
                + cell(
                    len(unv) if unv is not None else None, 0, title=", ".join(unv) if unv else None
                )
                + "<td>"
                + ", ".join(f'<span class="tier {t}">{v} {t}</span>' for t, v in tiers.items() if v)
                + "</td>"
                + f"<td>{esc(', '.join(f'{v} {k}' for k, v in quality.items()))}</td>"
                + cell(rss, 1)
                + cell(pos.get("pfs", {}).get("error_p50_m"))
                + cell(pos.get("ref", {}).get("error_p50_m"))
                + f'<td class="thumbs">{thumb}</td></tr>'
            )
        summary["buildings"].append(bsum)
        index_parts.append(
            f'<h2 id="{esc(b.id)}">Building {esc(b.id)}</h2>'
            + provenance_html(prov, cfg, b.source, run)
            + '<table class="sortable" id="floors-'
            + esc(b.id)
            + '"><thead><tr><th>floor</th><th>walks</th>'
            "<th>published</th><th>coverage (%)</th><th>rooms not entered</th><th>verdicts</th>"
            "<th>quality</th><th>RSS90 median (dB)</th><th>positioning p50, PFSurvey map (m)</th>"
            "<th>positioning p50, reference map (m)</th><th>walks</th></tr></thead><tbody>"
            + "".join(floor_rows)
            + "</tbody></table>"
        )
    intro = (
        f"<p>{len(buildings)} building{'s' if len(buildings) != 1 else ''} under "
        f"<code>{esc(art.name)}</code>. Coverage: the "
        f"share of the walkable area within {COVER_RADIUS_M:g} m of a published path. "
        "Verdicts: each walk's worst warning tier (error, warning, note, ok).</p>"
    )
    idx = out / "index.html"
    idx.write_text(page("PFSurvey report", intro + "".join(index_parts)), encoding="utf-8")
    (out / "summary.json").write_text(json_text(summary, indent=1, default=str))
    return [idx] + pages


def lost_note(lost: list[str] | None) -> str:
    """What the coverage box adds for the floor's lost walks (not counted as coverage)."""
    if not lost:
        return ""
    return f"; not counting {len(lost)} lost walk{'s' if len(lost) > 1 else ''}: " + esc(
        ", ".join(lost)
    )


def walk_page(art, out, b, f, w, info, results, methods, run, cfg, checkins=None) -> Path:
    fd = floor_dir(out, f)
    v = info["verdict"]
    heading = v["heading_source"] or DASH
    hdetail = ", ".join(
        x
        for x in (
            f"start {fmt(v['heading_start_deg'], 1)}°"
            if v["heading_start_deg"] is not None
            else "",
            f"σ {fmt(v['heading_sigma_deg'], 1)}°" if v["heading_sigma_deg"] is not None else "",
            f"usable share {fmt(v['heading_usable_share'], 2)}"
            if v["heading_usable_share"] is not None
            else "",
            str(v["heading_reason"]) if v.get("heading_reason") else "",
        )
        if x
    )
    q = v["quality"] or DASH
    qwhy = "; ".join(v["quality_reasons"])
    tier = info["tier"]
    verdict = (
        f'<p><span class="box">verdict <span class="tier {tier}">{tier}</span></span>'
        f'<span class="box" title="quality stage: quality, quality_reasons">quality: <b>{esc(q)}</b>'
        + (f" — {esc(qwhy)}" if qwhy else "")
        + "</span>"
        '<span class="box" title="steps manifest: heading_source, heading_start_deg, '
        'heading_sigma_deg, heading_usable_share">'
        f"heading source: <b>{esc(heading)}</b>"
        + (f" ({esc(hdetail)})" if hdetail else "")
        + "</span>"
        f'<span class="box">{fmt(info["n_steps"], 0)} steps</span></p>'
    )
    em = info["eval"]
    mrows = "".join(
        f"<tr><td>{esc(m)}</td><td class=num>{fmt(e.get('n'), 0)}</td>"
        f"<td class=num>{fmt(e.get('error_p50_m'))}</td><td class=num>{fmt(e.get('error_p90_m'))}</td>"
        f"<td class=num>{fmt(e.get('room_accuracy'), 3)}</td>"
        f"<td class=num>{fmt(e.get('room_accuracy_door_tol'), 3)}</td>"
        f"<td class=num>{fmt(e.get('closures_true'), 0)}</td>"
        f"<td class=num>{fmt(e.get('closures_false'), 0)}</td></tr>"
        for m in order_methods(em)
        for e in [em[m]]
    )
    metrics = (
        (
            "<table><thead><tr><th>method</th><th>points scored</th><th>p50 (m)</th>"
            "<th>p90 (m)</th><th>room acc.</th><th>room acc. ±1.5 s</th>"
            '<th title="validated step closures (the figure\'s) within 1.5 m in truth">'
            'closures true</th><th title="validated step closures farther than 1.5 m in '
            'truth">closures false</th></tr></thead><tbody>' + mrows + "</tbody></table>"
        )
        if mrows
        else '<p class="muted">No truth for this walk: no errors to show.</p>'
    )
    srows = []
    for s, r in w.stages.items():
        m = r.get("manifest")
        notes = {k: val for k, val in (m.notes.items() if m else []) if k != "walks"}
        txt = json.dumps(notes, default=str)
        srows.append(
            f"<tr><td>{esc(s)}</td><td>{esc(r['status'])}</td>"
            f"<td>{esc(time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime(m.created)) if m else DASH)}</td>"
            f"<td class=num>{fmt(m.elapsed_s if m else None, 2)}</td>"
            f"<td><code>{esc(txt[:400] + ('…' if len(txt) > 400 else ''))}</code></td></tr>"
        )
    stages = (
        "<table><thead><tr><th>stage</th><th>status (last invocation)</th><th>built (UTC)</th>"
        "<th>time when built (s)</th><th>manifest notes</th></tr></thead><tbody>"
        + "".join(srows)
        + "</tbody></table>"
    )
    img = fd / "img" / f"walk-{w.walk}.png"
    r = results.get(str(img))
    figs = (
        figure(
            f"img/walk-{w.walk}.png",
            "Zoomed to the walk. Top left: PDR (grey, dashed), PF1 (blue), PF2 (red, "
            "published) and truth (black) with the straight-line steps. Top right: the "
            "baselines and ablations, each in its own colour. Bottom left: loop closures on "
            "PF1: the candidate segment pairs OBE-DTW matched (the title: how many passed "
            "validation) and the step pairs they map to, validated (the closures PF2 weighs; "
            "the table's true + false) and rejected. Bottom right: the particle cloud at a "
            "few steps.",
            ok=bool(r and r["ok"]),
        )
        if r
        else '<p class="muted">No trajectory to draw.</p>'
    )
    figs += declared_walk_html(fd, w.walk, results)
    body = (
        verdict
        + "<h2>Warnings</h2>"
        + warnings_html(info["warnings"])
        + "<h2>Accuracy against truth</h2>"
        + metrics
        + walk_checkins_html(checkins)
        + "<h2>Figures</h2>"
        + figs
        + "<h2>Stages</h2>"
        + stages
    )
    p = fd / f"walk-{w.walk}.html"
    p.write_text(
        page(
            f"{b.id} / {f.floor} / walk #{info['number']} {w.walk}",
            body,
            nav=breadcrumbs(3, ("index.html", f"floor {f.floor}")),
        ),
        encoding="utf-8",
    )
    return p
