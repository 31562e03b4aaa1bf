"""``pfsurvey show``: the artefacts of a root, found through its index, with their paths."""

from __future__ import annotations

from typing import Any

import pandas as pd

from pfsurvey.pipeline.view import DONE, RunView

__all__ = ["artefact_rows", "product_rows", "table_head"]


def artefact_rows(
    view: RunView,
    building: str | None = None,
    floor: str | None = None,
    walk: str | None = None,
    stage: str | None = None,
) -> list[dict[str, Any]]:
    """One row per current task: building, floor, walk, stage, status, key, its tables
    and the artefact directory (None when the cache no longer holds it)."""
    if building is not None:
        view.entry(building)  # an unknown building is an error naming the known ones
    rows = []
    for r in view.records(building, floor=floor, walk=walk, stage=stage):
        m = view.manifest(r) if r["status"] in DONE or r["status"] == "skipped" else None
        rows.append(
            {
                "building": r["building"],
                "floor": r.get("floor"),
                "walk": r.get("walk"),
                "stage": r["stage"],
                "status": r["status"] if m is not None or r["status"] not in DONE else "missing",
                "key": r.get("key"),
                "tables": list(m.tables) if m is not None else [],
                "path": str(view.dir(r)) if m is not None else None,
            }
        )
    return rows


def product_rows(
    view: RunView, building: str | None = None, floor: str | None = None, walk: str | None = None
) -> list[dict[str, Any]]:
    """The published outputs the current records claim: product, building, floor, walk, path."""
    rows = []
    for b in [building] if building else view.buildings:
        for product, f, w, path in view.products(b):
            if (floor is None or f == floor) and (walk is None or w == walk):
                rows.append(
                    {
                        "product": product,
                        "building": b,
                        "floor": f,
                        "walk": w,
                        "path": str(path),
                        "exists": path.exists(),
                    }
                )
    return rows


def table_head(
    view: RunView,
    stage: str,
    table: str | None,
    building: str | None,
    floor: str | None,
    walk: str | None,
    rows: int = 10,
) -> pd.DataFrame:
    """The first ``rows`` rows of one table of one current artefact.

    Raises
    ------
    KeyError
        The selection does not name exactly one artefact, or it has no such table.
    """
    hits = [
        r
        for r in view.records(building, floor=floor, walk=walk, stage=stage)
        if r["status"] in DONE
    ]
    if len(hits) != 1:
        where = "/".join(x for x in (building, floor, walk) if x) or "the root"
        raise KeyError(
            f"--table needs one {stage} artefact, {where} has {len(hits)}: "
            "narrow it with --building, --floor, --walk"
        )
    r = hits[0]
    return view.read(stage, r["building"], r.get("floor"), r.get("walk"), table).head(rows)
