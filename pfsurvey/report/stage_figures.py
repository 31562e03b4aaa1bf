"""The report's side of the figures that stages declare.

The report's side of the figures stages declare (`pfsurvey.pipeline.registry.Figure`):
their drawing jobs, their page sections, and the HTML around the built-in ones; and the
tables of the walk figure, asked by role.

A floor figure is a section of the floor page, a walk figure sits under the walk page's
figures; both are drawn by the ``draw`` function the figure names, in a worker process
(`pfsurvey.report.figures.render`).
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from pfsurvey.pipeline.registry import (
    Role,
    declared_figures,
    get_stage,
    table_for,
    tables_for,
    topo_order,
)
from pfsurvey.report.collect import FloorInfo, WalkInfo
from pfsurvey.report.pages import esc, figure, fmt

__all__ = [
    "walk_tables",
    "table_paths",
    "declared_jobs",
    "declared_walk_jobs",
    "declared_walk_figure",
    "declared_html",
    "declared_walk_html",
    "confidence_html",
    "positioning_html",
    "walks_in_map",
    "no_map_reasons",
    "no_map_html",
]


def _call(spec: str):
    """The function a ``"module:function"`` spec names."""
    mod, _, name = spec.partition(":")
    return getattr(importlib.import_module(mod), name)


#: the single tables a walk figure draws, by role (`pfsurvey.report.figures_walk`)
_WALK_ROLES = (
    Role.TRUTH,
    Role.DEAD_RECKONING,
    Role.STRAIGHT,
    Role.CLOSURES_BEFORE,
    Role.CLOSURE_CANDIDATES,
)


def walk_tables(w: WalkInfo) -> dict[str, Any]:
    """The tables of the walk figure by role: one path (or None) each of `_WALK_ROLES`;
    ``trajectories``: (method, label, path) of every filter's trajectory, the final one
    last; ``clouds`` and ``variants``: the paths of every table of those roles."""
    out: dict[str, Any] = {}
    for role in _WALK_ROLES:
        p = w.role_table(role)
        out[role] = str(p) if p else None
    dr = table_for(Role.DEAD_RECKONING)
    out["dead_reckoning_method"] = _method_of(*dr)[:2] if dr else None
    trajs = []
    for s, t in tables_for(Role.TRAJECTORY, w.stages):
        if (p := w.table(s, t)) is not None:
            trajs.append((*_method_of(s, t), str(p)))
    out["trajectories"] = trajs
    out["clouds"] = [
        (_method_of(s, tr)[1] if (tr := get_stage(s).provides.get(Role.TRAJECTORY)) else s, str(p))
        for s, p in w.role_tables(Role.CLOUD)
    ]
    out["variants"] = [str(p) for _, p in w.role_tables(Role.VARIANTS)]
    return out


def _method_of(stage: str, table: str) -> tuple[str, str]:
    """(method, label) of a stage's scored trajectory table (`Score`)."""
    sc = next((sc for sc in get_stage(stage).scores if sc.table == table), None)
    method = str(sc.method_name()) if sc is not None else table
    return method, (sc.label if sc is not None and sc.label else method)


def table_paths(tables: dict[str, Any]) -> list[str]:
    """Every path in a `walk_tables` result."""
    out = []
    for v in tables.values():
        if isinstance(v, str):
            out.append(v)
        elif isinstance(v, list):
            out += [x[-1] if isinstance(x, tuple) else x for x in v]
    return out


def declared_walk_figure(fd: Path, walk: str, name: str) -> Path:
    """Where a walk figure a stage declares is drawn: ``img/<figure>/walk-<walk>.png`` (a
    folder per figure, so no walk id, which may hold ``-`` and ``.``, meets another's)."""
    return fd / "img" / name / f"walk-{walk}.png"


def declared_walk_jobs(
    w: WalkInfo, base: dict[str, Any], fd: Path, lab: str
) -> list[tuple[str, dict[str, Any]]]:
    """The jobs of the walk figures the walk stages declare (`Figure`), pipeline order: one
    per figure whose stage finished with every table it draws."""
    jobs = []
    for st, fg in declared_figures("walk"):
        tables = {k: w.table(st.name, t) for k, t in fg.tables.items()}
        if any(p is None for p in tables.values()):
            continue
        man = w.manifest(st.name)
        truth = w.role_table(Role.TRUTH)
        jobs.append(
            (
                f"{lab} walk {w.walk} {fg.nav or fg.title}",
                dict(
                    base,
                    kind="declared",
                    draw=fg.draw,
                    out=str(declared_walk_figure(fd, w.walk, fg.name)),
                    tables={k: str(p) for k, p in tables.items()},
                    notes=dict(man.notes) if man is not None else {},
                    params=dict(fg.params),
                    truth=str(truth) if truth else None,
                ),
            )
        )
    return jobs


def declared_jobs(
    f: FloorInfo,
    base: dict[str, Any],
    fd: Path,
    lab: str,
    paths: list,
    points: list,
    reference: str,
) -> list[tuple[str, dict[str, Any]]]:
    """The jobs of the figures the floor stages declare (`Figure`), pipeline order: one
    per figure whose stage finished with every table the figure draws."""
    jobs = []
    for st, fg in declared_figures("floor"):
        tables = {k: f.table(st.name, t) for k, t in fg.tables.items()}
        if any(p is None for p in tables.values()):
            continue
        man = f.stages.get(st.name, {}).get("manifest")
        jobs.append(
            (
                f"{lab} {fg.nav or fg.title}",
                dict(
                    base,
                    kind="declared",
                    draw=fg.draw,
                    out=str(fd / f"{fg.name}.png"),
                    tables={k: str(p) for k, p in tables.items()},
                    notes=dict(man.notes) if man is not None else {},
                    params=dict(fg.params),
                    points=points,
                    paths=paths,
                    reference=reference,
                ),
            )
        )
    return jobs


def declared_html(
    fd: Path, results: dict, fe: dict[str, Any], stages: dict[str, dict[str, Any]], fig
) -> list[str]:
    """The floor page's sections of the figures its stages declare (`Figure`), pipeline
    order: heading, the figure's ``html`` before, the image, its ``html`` after."""
    out = []
    for st, fg in declared_figures("floor"):
        before = after = ""
        if fg.html:
            fn = _call(fg.html)
            score = next(
                (sc.name or st.name for sc in st.scores if sc.kind != "trajectory"), st.name
            )
            res = results.get(str(fd / f"{fg.name}.png"), {})
            before, after = fn(res, fe.get(score), stages)
        out += [
            f'<h2 id="{esc(fg.anchor or fg.name)}">{esc(fg.title)}</h2>',
            before,
            fig(f"{fg.name}.png", fg.caption),
            after,
        ]
    return out


def confidence_html(result: dict[str, Any], score: Any, stages: dict) -> tuple[str, str]:
    """Around the map-confidence figure: why a map is empty (before), the least certain
    spots the figure found (after)."""
    spots = result.get("spots") or []
    spots_html = (
        (
            "<table><thead><tr><th>#</th><th>x (m)</th><th>y (m)</th><th>map sd (dB)</th>"
            "<th>nearest survey point (m)</th></tr></thead><tbody>"
            + "".join(
                f"<tr><td>{i}</td><td class=num>{x:.1f}</td><td class=num>{y:.1f}</td>"
                f"<td class=num>{s:.1f}</td><td class=num>{d:.1f}</td></tr>"
                for i, (x, y, s, d) in enumerate(spots, 1)
            )
            + "</tbody></table>"
        )
        if spots
        else ""
    )

    return no_map_html(stages), spots_html


def walks_in_map(fe: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Map (``pfs``, ``ref``) -> the ``walks_in_map`` positioning row of the floor's score
    entry, from every stage scoring floor rows (`Score`, ``kind="floor_rows"``)."""
    out = {}
    for st in topo_order():
        for sc in st.scores:
            if sc.kind == "floor_rows":
                for p in fe.get(sc.name or st.name) or []:
                    if isinstance(p, dict) and p.get("test") == "walks_in_map":
                        out[p["map"]] = p
    return out


def positioning_html(result: dict[str, Any], score: Any, stages: dict) -> tuple[str, str]:
    """Before the positioning figure: the median errors with the mapped walks' test scans
    on both maps (``score``: the stage's floor rows)."""
    pos = {p["map"]: p for p in score or [] if p.get("test") == "walks_in_map"}
    if not {"pfs", "ref"} <= set(pos):
        return "", ""
    return (
        f"<p>Median error with test scans of the mapped walks: PFSurvey map "
        f"{fmt(pos['pfs']['error_p50_m'], 2)} m, reference map "
        f"{fmt(pos['ref']['error_p50_m'], 2)} m.</p>",
        "",
    )


def no_map_reasons(stages: dict[str, dict[str, Any]]) -> list[str]:
    """Why the floor's maps are empty: the ``empty_reason`` notes of its map stages."""
    out = []
    for name in (st.name for st in topo_order() if st.name in stages):
        m = stages.get(name, {}).get("manifest")
        why = m.notes.get("empty_reason") if m is not None else None
        if why:
            out.append(str(why))
    return out


def no_map_html(stages: dict[str, dict[str, Any]]) -> str:
    """A warning paragraph per empty map of the floor, saying why (empty when both exist)."""
    return "".join(
        f'<p class="nomap" style="background:#fff1dc;padding:.4em .8em"><b>{esc(why)}</b></p>'
        for why in no_map_reasons(stages)
    )


def declared_walk_html(fd: Path, walk: str, results: dict) -> str:
    """The walk page's sections of the figures walk stages declare (drawn ones only)."""
    out = ""
    for _, fg in declared_figures("walk"):
        p = declared_walk_figure(fd, walk, fg.name)
        r = results.get(str(p))
        if r:
            rel = p.relative_to(fd).as_posix()
            out += f"<h3>{esc(fg.title)}</h3>" + figure(rel, fg.caption, ok=bool(r["ok"]))
    return out
