"""Execute one task: cache lookup, stage function, atomic store, publish.

`run_task` never raises: the result dict carries status ``ok``, ``cached``, ``skipped`` or
``failed`` with the error and traceback, so one broken walk fails alone and the scheduler
keeps going.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pfsurvey.errors import PFSurveyError, StageSkipped
from pfsurvey.io.building import read_building
from pfsurvey.pipeline.context import InputRef, StageContext
from pfsurvey.pipeline.plan import TaskSpec
from pfsurvey.pipeline.registry import get_stage
from pfsurvey.pipeline.store import ArtefactStore, same_tables

__all__ = ["run_task", "result_record", "Done"]

log = logging.getLogger("pfsurvey")


def result_record(
    spec: TaskSpec, status: str, elapsed_s: float = 0.0, error: str | None = None, **extra: Any
) -> dict[str, Any]:
    rec = {
        "stage": spec.stage,
        "building": spec.building,
        "floor": spec.floor,
        "walk": spec.walk,
        "status": status,
        "elapsed_s": round(float(elapsed_s), 4),
        "error": error,
        "key": spec.key,
        "id": spec.id,
    }
    rec.update(extra)
    return rec


def _sensors(deps: list[dict], notes: dict | None = None) -> list[str] | None:
    """The walk's sensors: from ingest's notes, else inherited through the records."""
    if notes is not None and "sensors" in notes:
        return list(notes["sensors"])
    for d in deps:
        if d.get("sensors") is not None:
            return d["sensors"]
    return None


@dataclass(frozen=True)
class Done:
    """An already-settled dependency's record, opaque to the Dask graph parser."""

    record: dict[str, Any]


def run_task(spec: TaskSpec, *deps: dict[str, Any] | Done) -> dict[str, Any]:
    """Run one task given its dependencies' result records (in ``spec.deps`` order)."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    started = round(time.time(), 3)
    try:
        rec = _run(spec, [d.record if isinstance(d, Done) else d for d in deps], t0)
    except BaseException as exc:  # noqa: BLE001 - a task must report, never raise
        if isinstance(exc, KeyboardInterrupt):
            raise
        rec = result_record(
            spec,
            "failed",
            time.perf_counter() - t0,
            _message(exc),
            traceback=traceback.format_exc(),
        )
    # wall-clock start and process: a run's timeline (who ran what when) from run.json
    rec["started"] = started
    rec["pid"] = os.getpid()
    # the worker process's CPU seconds during the task: its own work where a process runs
    # one task at a time (sync, processes, distributed's one thread per worker), unlike
    # elapsed_s, which a loaded machine stretches
    rec["cpu_s"] = round(time.process_time() - c0, 4)
    return rec


def _message(exc: BaseException) -> str:
    if isinstance(exc, PFSurveyError):
        return str(exc)
    return f"{type(exc).__name__}: {exc}"


def partial_key(spec: TaskSpec, deps: list[dict[str, Any]]) -> str:
    """The key of a task that runs without some of its planned inputs.

    It records what the task actually used: its planned key (stage, version, config, the
    planned upstream keys, raw inputs), which upstream tasks failed, and the keys the
    others were really stored under (a partial upstream's key is itself partial).
    """
    used = sorted((d["id"], "failed" if d["status"] == "failed" else d["key"]) for d in deps)
    blob = json.dumps({"planned": spec.key, "used": used}).encode()
    return "p" + hashlib.sha256(blob).hexdigest()[:31]


def _run(spec: TaskSpec, deps: list[dict[str, Any]], t0: float) -> dict[str, Any]:
    st = get_stage(spec.stage)
    failed = [d for d in deps if d["status"] == "failed"]
    if st.scope == "walk" and failed:
        return result_record(
            spec, "failed", 0.0, f"upstream {failed[0]['stage']} failed", upstream_failed=True
        )
    live = [d for d in deps if d["status"] != "failed"]
    if deps and not live:
        return result_record(
            spec, "failed", 0.0, "every upstream task failed", upstream_failed=True
        )
    # Cache correctness: a task that runs while an upstream failed (or used an upstream
    # that was itself partial) is stored under a key recording what it used, never under
    # its planned key; once every upstream succeeds the planned key misses and it reruns.
    if failed or any(d.get("partial") for d in deps):
        planned = spec.key
        spec = dataclasses.replace(spec, key=partial_key(spec, deps))
        rec = _run_live(spec, st, deps, live, t0)
        rec.update(
            partial=True, planned_key=planned, missing_upstream=sorted(d["id"] for d in failed)
        )
        return rec
    return _run_live(spec, st, deps, live, t0)


def _run_live(
    spec: TaskSpec, st, deps: list[dict[str, Any]], live: list[dict[str, Any]], t0: float
) -> dict[str, Any]:
    store = ArtefactStore(spec.art)
    rec = _run_stage(spec, st, deps, live, t0, store)
    if store.damaged:  # damaged artefacts met and replaced: said in run.json too
        rec["warnings"] = list(dict.fromkeys(store.damaged)) + list(rec.get("warnings") or [])
    return rec


def _run_stage(
    spec: TaskSpec,
    st,
    deps: list[dict[str, Any]],
    live: list[dict[str, Any]],
    t0: float,
    store: ArtefactStore,
) -> dict[str, Any]:

    # a forced task recomputes; what was cached tells whether its output changed
    previous = store.lookup(st.name, spec.key) if spec.force else None
    cached = None if spec.force else store.lookup(st.name, spec.key)
    if cached is not None:
        _publish(spec, store)
        status = "skipped" if cached.status == "skipped" else "cached"
        return result_record(
            spec,
            status,
            time.perf_counter() - t0,
            warnings=cached.notes.get("warnings", []),
            reason=cached.notes.get("reason"),
            sensors=_sensors(deps, cached.notes),
        )

    def skip(reason: str) -> dict[str, Any]:
        m = store.put(
            st.name,
            spec.key,
            {},
            "skipped",
            0.0,
            {"reason": reason},
            _identity(spec),
            replace=spec.force,
        )
        return result_record(
            spec,
            "skipped",
            time.perf_counter() - t0,
            reason=reason,
            sensors=_sensors(live),
            **_forced(spec, previous, m),
        )

    # a walk stage whose required input was skipped is skipped too (e.g. no WiFi)
    if st.scope == "walk":
        for d in live:
            if d["status"] == "skipped" and not st.optional(d["stage"]):
                return skip(f"upstream {d['stage']} skipped: {d.get('reason')}")
    if st.requires and st.scope == "walk":
        present = _sensors(live)
        missing = [s for s in st.requires if present is not None and s not in present]
        if missing:
            return skip(f"walk has no {', '.join(missing)}")

    inputs: dict[str, list[InputRef]] = {}
    for d in live:
        inputs.setdefault(d["stage"], []).append(
            InputRef(
                stage=d["stage"],
                walk=d["walk"],
                floor=d["floor"],
                path=store.dir_for(d["stage"], d["key"]),
                skipped=d["status"] == "skipped",
            )
        )
    building = read_building(spec.bdir)
    ctx = StageContext(
        stage=st.name,
        bdir=Path(spec.bdir),
        building=building,
        floor=spec.floor,
        walk=spec.walk,
        inputs=inputs,
        config=spec.config,
    )
    cfg = spec.config.section(st.config) if st.config else None
    if st.extra.get("check_start") and spec.walk is not None:
        _check_start(ctx, getattr(cfg, st.extra["check_start"]))
    try:
        tables = st.fn(ctx, cfg)
    except StageSkipped as exc:
        return skip(str(exc))
    if st.outputs and (undeclared := sorted(set(tables) - set(st.outputs))):
        raise ValueError(
            f"stage {st.name} returned tables it does not declare: "
            f"{', '.join(undeclared)} (outputs: {', '.join(st.outputs)})"
        )
    elapsed = time.perf_counter() - t0
    units = ctx.notes.pop("_units", None)
    m = store.put(
        st.name,
        spec.key,
        tables,
        "ok",
        elapsed,
        ctx.notes,
        _identity(spec),
        units=units,
        replace=spec.force,
    )
    forced = _forced(spec, previous, m)
    _publish(spec, store, force=forced.get("forced") == "changed")
    warnings = list(ctx.notes.get("warnings", []))
    if forced.get("forced") == "changed":
        warnings.append(
            f"--force: {st.name}'s output changed under the same cache key "
            f"(code changed without a STAGE_VERSION bump?)"
        )
    return result_record(
        spec,
        "ok",
        time.perf_counter() - t0,
        warnings=warnings,
        sensors=_sensors(live, ctx.notes) if st.scope == "walk" else None,
        **forced,
    )


def _forced(spec: TaskSpec, previous, now) -> dict[str, str]:
    """``{"forced": new | identical | changed}`` for a forced task, else nothing."""
    if not spec.force:
        return {}
    if previous is None:
        return {"forced": "new"}
    return {"forced": "identical" if same_tables(previous, now) else "changed"}


def _check_start(ctx: StageContext, radius_m: float) -> None:
    """The walk fails, naming walk.toml, when its start is off the floor (issue 13)."""
    from pfsurvey.errors import InputError

    meta = ctx.walk_meta()
    problem = ctx.floorplan().start_problem(meta.start_x_m, meta.start_y_m, float(radius_m))
    if problem is not None:
        raise InputError(ctx.walk_dir / "walk.toml", f"{problem} of floor {ctx.floor}")


def _identity(spec: TaskSpec) -> dict[str, Any]:
    return {"building": spec.building, "floor": spec.floor, "walk": spec.walk, "bdir": spec.bdir}


def _publish(spec: TaskSpec, store: ArtefactStore, force: bool = False) -> None:
    if not spec.publish:
        return
    from pfsurvey.pipeline.publish import publish

    for product in spec.publish:
        publish(product, spec, store, force=force)
