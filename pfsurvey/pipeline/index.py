"""The cumulative index of an artefact root and the history of its runs.

Written at the end of every `pfsurvey run` (`update_index`), beside ``run.json`` (the log of
that invocation alone)::

    <art>/index/<building>.json   the building's current artefacts: the task records of its
                                  latest run (stage, floor, walk, status, key, ...; the tasks
                                  a run with --walk or a stage subset did not touch keep their
                                  earlier record), each with ``published``, the products that
                                  task's artefact is the current copy of; plus bdir, config,
                                  finished, and the stage/walk selection ("stages"/"walks":
                                  null once a full run was merged in)
    <art>/runs.jsonl              one summary line per run, the last `HISTORY` runs

Each index file is replaced atomically, so a reader (`pfsurvey.pipeline.view.RunView`)
sees a building's old or new record, never a mix.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pfsurvey.config.jsonform import config_json
from pfsurvey.errors import PFSurveyError
from pfsurvey.files import atomic_write_bytes, json_text

__all__ = [
    "BadIndexError",
    "update_index",
    "append_history",
    "read_index",
    "index_dir",
    "HISTORY",
    "INDEX_VERSION",
]

log = logging.getLogger("pfsurvey")

HISTORY = 20
INDEX_VERSION = 1
#: record keys not worth keeping in the index (the traceback stays in run.json)
_DROP = ("traceback",)


def index_dir(art: str | Path) -> Path:
    return Path(art) / "index"


class BadIndexError(PFSurveyError):
    """An index file that cannot be read or is not an index entry (names the file)."""


def _entry_problem(doc: Any) -> str | None:
    """What makes ``doc`` not an index entry, None when it is one."""
    if (
        not isinstance(doc, dict)
        or not doc.get("building")
        or not isinstance(doc.get("tasks"), list)
    ):
        return "not an index entry (no building and tasks)"
    for r in doc["tasks"]:
        if not isinstance(r, dict) or not isinstance(r.get("stage"), str):
            return "a task record without a stage"
        for k in ("key", "planned_key"):
            if r.get(k) is not None and not isinstance(r[k], str):
                return f"a task record whose {k} is not a string"
    return None


def read_index(
    art: str | Path, strict: bool = False, buildings: Iterable[str] | None = None
) -> dict[str, dict[str, Any]]:
    """Building id -> its index entry.

    An unreadable entry is skipped with a warning naming it (an error would hide every
    other building), and the next run of that building rewrites it; with ``strict`` (gc,
    which must not take a building it cannot read for one without artefacts) it raises.

    Parameters
    ----------
    art : artefact root
    strict : raise on an unreadable entry instead of skipping it
    buildings : read only these buildings' index files (default: every one)

    Raises
    ------
    BadIndexError
        ``strict`` only: the first index file that is unreadable or not an index entry.
    """
    out: dict[str, dict[str, Any]] = {}
    d = index_dir(art)
    if not d.is_dir():
        return out
    paths = sorted(d.glob("*.json")) if buildings is None else [d / f"{b}.json" for b in buildings]
    for p in paths:
        if buildings is not None and not p.exists():
            continue
        try:
            doc = json.loads(p.read_text())
        except (OSError, ValueError) as exc:
            if strict:
                raise BadIndexError(f"{p}: unreadable index entry ({exc})") from None
            log.warning("%s: unreadable index entry, skipped (%s)", p, exc)
            continue
        problem = _entry_problem(doc)
        if problem is None and strict and str(doc["building"]) != p.stem:
            # two files claiming one building would hide one file's references
            problem = f"holds building {doc['building']!r}, not {p.stem!r}"
        if problem is None:
            out[str(doc["building"])] = doc
        elif strict:
            raise BadIndexError(f"{p}: {problem}")
        else:
            log.warning("%s: %s, skipped", p, problem)
    return out


def _union(old: list | None, new: list | None, had_old: bool) -> list | None:
    if new is None or (had_old and old is None):
        return None
    return sorted(set(old or []) | set(new))


def _merge(old: dict[str, Any] | None, entry: dict[str, Any]) -> dict[str, Any]:
    """A filtered run's entry merged into the building's earlier one: its records replace
    those of the same task; a product it publishes is no longer claimed by an earlier
    record of the same place."""
    if old is None:
        return entry
    mine = {r["id"]: r for r in entry["tasks"]}
    claimed = {
        (p, r.get("floor"), r.get("walk")) for r in entry["tasks"] for p in r.get("published", ())
    }
    kept = []
    for r in old["tasks"]:
        if r.get("id") in mine:
            continue
        pub = [
            p for p in r.get("published", ()) if (p, r.get("floor"), r.get("walk")) not in claimed
        ]
        kept.append(dict(r, published=pub))
    return dict(
        entry,
        tasks=kept + entry["tasks"],
        stages=_union(old.get("stages"), entry["stages"], True),
        walks=_union(old.get("walks"), entry["walks"], True),
    )


def update_index(
    art: str | Path, plan, records: list[dict[str, Any]], doc: dict[str, Any]
) -> list[Path]:
    """Record each planned building's tasks as its current artefacts.

    Parameters
    ----------
    art : artefact root
    plan : `pfsurvey.pipeline.plan.Plan` of the run
    records : the run's task records (as in run.json)
    doc : the run.json document (finished, config, stages, walks, version)

    Returns
    -------
    list of Path
        The index files written.
    """
    publishes = {t.id: t.publish for t in plan.tasks}
    per: dict[str, list[dict[str, Any]]] = {b: [] for b in plan.buildings}
    for r in records:
        if r.get("building") not in per or r.get("id") not in publishes:
            continue  # planning failures belong to no building's artefacts
        rec = {k: v for k, v in r.items() if k not in _DROP}
        # a partial task (an upstream failed) publishes what it made too
        rec["published"] = list(publishes[r["id"]]) if r["status"] in ("ok", "cached") else []
        per[r["building"]].append(rec)
    existing = read_index(art) if (doc.get("stages") or doc.get("walks")) else {}
    written = []
    d = index_dir(art)
    d.mkdir(parents=True, exist_ok=True)
    for b, meta in plan.buildings.items():
        bdir = next(
            (t.bdir for t in plan.tasks if t.building == b),
            str(Path(meta.root).resolve()) if meta.root is not None else None,
        )
        entry = {
            "index_version": INDEX_VERSION,
            "building": b,
            "bdir": bdir,
            "finished": doc.get("finished"),
            "package": doc.get("version"),
            "config": doc.get("config"),
            "stages": doc.get("stages"),
            "walks": doc.get("walks"),
            "tasks": per[b],
        }
        entry = _merge(existing.get(b), entry)
        if isinstance(entry.get("config"), dict):  # an old doc's inf too: strict JSON
            entry["config"] = config_json(entry["config"])
        path = d / f"{b}.json"
        atomic_write_bytes(path, json_text(entry, indent=1, default=str).encode())
        written.append(path)
    return written


def append_history(art: str | Path, doc: dict[str, Any]) -> Path:
    """Append the run's summary to ``<art>/runs.jsonl``, keeping the last `HISTORY`."""
    path = Path(art) / "runs.jsonl"
    try:
        lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    except (OSError, UnicodeDecodeError):
        lines = []
    buildings = sorted(
        {
            t["building"]
            for t in doc.get("tasks", ())
            if t.get("building") and t.get("stage") != "plan"
        }
    )
    summary = {
        k: doc.get(k)
        for k in (
            "finished",
            "elapsed_s",
            "version",
            "scheduler",
            "workers",
            "counts",
            "bdirs",
            "stages",
            "walks",
        )
    }
    summary["buildings"] = buildings
    lines = (lines + [json_text(summary, default=str)])[-HISTORY:]
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
    return path
