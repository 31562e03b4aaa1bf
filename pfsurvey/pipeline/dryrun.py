"""``run --dry-run``: what a run would compute and what it would take from the cache.

Plans the run exactly as `pfsurvey.pipeline.graph.run_pipeline` does (same cache keys,
``--set``s, stage, walk and ``--force`` selection) and looks every task up in the cache,
through a read-only store: nothing under the artefact root is created or written (no
run.json, no cache entry, no hash memo), and the artefact root need not exist.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pfsurvey.config import Config
from pfsurvey.pipeline.plan import check_bdirs, check_walks, make_plan
from pfsurvey.pipeline.store import ArtefactStore

__all__ = ["dry_run", "stage_counts", "STATES"]

#: a task's state in a dry run: cached (complete artefact), skipped (recorded as not
#: applicable), run (missing, changed or forced), failed (its building cannot be planned)
STATES = ("cached", "skipped", "run", "failed")


def dry_run(
    bdirs: Iterable[str | Path],
    art: str | Path,
    config: Config | None = None,
    stages: Iterable[str] | None = None,
    walks: Iterable[str] | None = None,
    force: Iterable[str] | None = None,
) -> list[dict[str, Any]]:
    """One record per planned task: what `run_pipeline` would do with the same arguments.

    Parameters
    ----------
    bdirs, art, config, stages, walks, force
        As for `pfsurvey.pipeline.graph.run_pipeline`.

    Returns
    -------
    list of dict
        In plan order (upstream first), each with ``id``, ``stage``, ``building``,
        ``floor``, ``walk``, ``key``, ``state`` (one of `STATES`) and ``forced``; a
        building that cannot be planned gives one ``failed`` record with its ``error``.
        A task whose upstream fails during the real run is stored under another key, which
        a dry run cannot foresee: it counts here under its planned key.

    Raises
    ------
    InputError, ValueError, KeyError
        A missing building directory, a ``--walk`` or ``--force`` naming nothing planned,
        an unknown stage: the errors `run_pipeline` raises before any work.
    """
    bdirs_list = list(bdirs)
    check_bdirs(bdirs_list)
    store = ArtefactStore(art, readonly=True)
    plan = make_plan(
        bdirs_list, art, config or Config(), stages=stages, walks=walks, store=store, force=force
    )
    check_walks(plan, walks, bdirs_list)
    out = [
        dict(f, id=f"plan|{f['building']}", key=None, state="failed", forced=False)
        for f in plan.failures
    ]
    for spec in plan.tasks:
        m = None if spec.force else store.lookup(spec.stage, spec.key)
        state = "run" if m is None else "skipped" if m.status == "skipped" else "cached"
        out.append(
            {
                "id": spec.id,
                "stage": spec.stage,
                "building": spec.building,
                "floor": spec.floor,
                "walk": spec.walk,
                "key": spec.key,
                "state": state,
                "forced": spec.force,
            }
        )
    return out


def stage_counts(records: list[dict[str, Any]]) -> dict[str, dict[str, int]]:
    """Stage -> state -> task count, stages in plan order."""
    per: dict[str, dict[str, int]] = {}
    for r in records:
        c = per.setdefault(r["stage"], dict.fromkeys(STATES, 0))
        c[r["state"]] += 1
    return per
