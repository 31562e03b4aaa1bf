"""``pfsurvey status``: what is cached, skipped, failed or missing, for every building.

Each building of the index (`pfsurvey.pipeline.view.RunView`) is re-planned with the
building directory, config and stage/walk selection of its latest run, so that a raw input
or config changed since shows as ``missing``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pfsurvey.pipeline.plan import make_plan
from pfsurvey.pipeline.registry import walk_summary_notes
from pfsurvey.pipeline.view import RunView

__all__ = ["artefact_status"]


def artefact_status(art: str | Path, view: RunView | None = None) -> list[dict[str, Any]]:
    """Re-plan every building's latest run and classify each task.

    Returns one record per task with ``state``: ``cached`` (complete artefact present),
    ``skipped`` (recorded as not applicable), ``failed`` (its latest run failed it and no
    artefact exists) or ``missing`` (never run, or its inputs or config changed since);
    with the manifest notes the stages report per walk (``summary_notes``: heading
    source, quality verdict).
    """
    from pfsurvey.config import config_from_dict

    art = Path(art)
    view = view or RunView(art)
    shown = walk_summary_notes()
    out: list[dict[str, Any]] = []
    for b in view.buildings:
        e = view.entry(b)
        bdir = view.bdir(b)
        cfg = config_from_dict(e.get("config") or {}, str(art / "index" / f"{b}.json"))
        plan = make_plan(
            [bdir] if bdir else [],
            art,
            cfg,
            stages=e.get("stages"),
            walks=e.get("walks"),
            store=view.store,
        )
        last = {t.get("id"): t for t in e["tasks"]}
        out += [dict(f, state="failed") for f in plan.failures]
        for spec in plan.tasks:
            m = view.store.lookup(spec.stage, spec.key)
            prev = last.get(spec.id)
            if m is not None:
                state = "skipped" if m.status == "skipped" else "cached"
            elif prev is not None and prev["status"] == "failed" and prev.get("key") == spec.key:
                state = "failed"
            else:
                state = "missing"
            rec = {
                "stage": spec.stage,
                "building": spec.building,
                "floor": spec.floor,
                "walk": spec.walk,
                "state": state,
                "error": prev.get("error") if state == "failed" and prev else None,
                "upstream_failed": bool(prev and prev.get("upstream_failed")),
            }
            if m is not None:
                rec.update({k: m.notes[k] for k in shown.get(spec.stage, ()) if k in m.notes})
            out.append(rec)
    return out
