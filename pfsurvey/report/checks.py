"""Tiered warnings for a walk: ``error``, ``warning`` and ``note``.

``error``: do not use it; ``warning``: look at it; ``note``: worth knowing, expected on some data.

Thresholds that depend on how much a walk could show scale with its length in steps: a
30-second walk is not expected to close a loop.
"""

from __future__ import annotations

from typing import Any

from pfsurvey.pipeline.registry import Role, table_for, tables_for
from pfsurvey.report.collect import DONE, WalkInfo, final_method, walk_notes

__all__ = ["walk_warnings", "TIERS", "worst_tier", "CLOSURE_NOTE_STEPS", "CLOSURE_WARN_STEPS"]

TIERS = ("error", "warning", "note")
#: Below this many steps no loop closure is expected (about 2.5 minutes of walking).
CLOSURE_NOTE_STEPS = 200
#: From this many steps (about 7 minutes) a walk without any valid closure is a warning.
CLOSURE_WARN_STEPS = 600
#: Depletion recoveries of the published filter per 100 steps that make a walk an error.
RECOVERIES_ERROR_PER_100 = 1.0
#: Share of WiFi readings outside the trajectory's time span that is a warning.
OUTSIDE_SPAN_WARN = 0.2


def _stage_of(role: Role) -> str | None:
    """The stage providing ``role``, None when none does."""
    got = table_for(role)
    return got[0] if got else None


def worst_tier(warns: list[tuple[str, str]]) -> str:
    """``error``, ``warning``, ``note`` or ``ok``."""
    tiers = {t for t, _ in warns}
    return next((t for t in TIERS if t in tiers), "ok")


def walk_warnings(
    walk: WalkInfo, eval_rows: list[dict[str, Any]], n_steps: int | None
) -> list[tuple[str, str]]:
    """(tier, message) pairs for one walk, worst first.

    Parameters
    ----------
    walk : WalkInfo
    eval_rows : `pfsurvey.trajectory_accuracy.evaluate` walk entries of this walk
    n_steps : number of steps of the walk (None when step detection did not run)
    """
    out: list[tuple[str, str]] = []
    st = walk.stages
    closures = _stage_of(Role.CLOSURES)
    points = _stage_of(Role.SURVEY_POINTS)
    for s, r in st.items():
        if r["status"] == "failed":
            out.append(("error", f"{s} failed: {r.get('error')}"))
        elif r["status"] == "missing":
            out.append(("error", f"{s}: the artefact the index names is not in the cache"))
        elif r["status"] == "skipped" and s != closures:
            out.append(("note", f"{s} skipped: {r.get('reason') or 'no reason recorded'}"))
        for w in r.get("warnings") or []:
            if s == points and "WiFi readings dropped" in str(w):
                continue  # judged from the counts below
            if s == "quality":
                continue  # the verdict below says it, in its tier
            out.append(("warning", f"{s}: {w}"))
    if "trajectories" not in walk.published:  # what the index says is current
        out.append(("error", "no published trajectory"))
    n = n_steps or 0
    # depletion recoveries: the published filter (PF2) matters, PF1 only informs
    filters = [s for s, _ in tables_for(Role.TRAJECTORY)]
    for s in reversed(filters):
        final = s == filters[-1]
        tier = "warning" if final else "note"
        m = walk.manifest(s)
        rec = int((m.notes.get("recoveries") if m else 0) or 0)
        if rec:
            per100 = 100.0 * rec / max(n, 1)
            t = "error" if final and per100 >= RECOVERIES_ERROR_PER_100 else tier
            out.append((t, f"{s}: {rec} depletion recoveries (all particles died) in {n} steps"))
    # loop closures, expected only on walks long enough to come back
    cl = st.get(closures) if closures else None
    if cl and cl["status"] == "skipped":
        if n >= CLOSURE_NOTE_STEPS:
            out.append(("note", f"no loop closures: {cl.get('reason')}"))
    elif cl and cl["status"] in DONE and cl.get("manifest") is not None:
        nv = cl["manifest"].notes.get("candidates_valid")
        if nv is None:
            nv = cl["manifest"].notes.get("closures", 0)
        if not nv and n >= CLOSURE_WARN_STEPS:
            out.append(
                (
                    "warning",
                    f"no valid loop closure in {n} steps "
                    f"(≥ {CLOSURE_WARN_STEPS}): PF2 had walls and straight lines only",
                )
            )
        elif not nv and n >= CLOSURE_NOTE_STEPS:
            out.append(("note", f"no valid loop closure in {n} steps"))
    # WiFi readings: stale cached scans are dropped by design; outside the span is not
    sp = walk.manifest(points) if points else None
    if sp is not None and sp.notes.get("readings_in"):
        rin = sp.notes["readings_in"]
        rout = sp.notes.get("readings_out", rin)
        stale = sp.notes.get("readings_stale", 0) or 0
        outside = max(0, rin - rout - stale)
        if outside / rin > OUTSIDE_SPAN_WARN:
            out.append(
                (
                    "warning",
                    f"{100 * outside / rin:.0f} % of WiFi readings lie outside "
                    "the trajectory's time span and are not labelled",
                )
            )
        if stale / rin > 0.5:
            out.append(
                (
                    "note",
                    f"{100 * stale / rin:.0f} % of WiFi readings are older than "
                    "their scan allows (cached scan results), dropped by design",
                )
            )
    # the quality verdict and heading source (manifest notes, when the pipeline writes them)
    v = walk_notes(walk)
    why = "; ".join(v["quality_reasons"])
    if v["quality"] == "lost":
        out.append(("error", "quality: lost" + (f" ({why})" if why else "")))
    elif v["quality"] == "ambiguous":
        out.append(("warning", "quality: ambiguous" + (f" ({why})" if why else "")))
    if v["heading_source"] == "none":
        out.append(
            (
                "note",
                "no absolute heading: the filters searched every start heading"
                + (f" ({v['heading_reason']})" if v.get("heading_reason") else ""),
            )
        )
    # accuracy against truth, where there is truth
    for e in eval_rows:
        if e["method"] != final_method():
            continue
        ra = e.get("room_accuracy_door_tol", e.get("room_accuracy"))
        if ra is not None and ra < 0.9:
            out.append(("warning", f"PF2 room accuracy {ra:.2f} (±1.5 s at doors)"))
        elif ra is not None and ra < 0.97:
            out.append(("note", f"PF2 room accuracy {ra:.2f} (±1.5 s at doors)"))
        p90 = e.get("error_p90_m")
        if p90 is not None and p90 > 10.0:
            out.append(("warning", f"PF2 p90 error {p90:.1f} m against truth"))
        if e.get("closures_false"):
            out.append(("note", f"{e['closures_false']} false loop closures (against truth)"))
    order = {t: i for i, t in enumerate(TIERS)}
    return sorted(out, key=lambda x: order[x[0]])
