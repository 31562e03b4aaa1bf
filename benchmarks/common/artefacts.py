"""The artefact root as the benchmarks read it, asked by role
(`pfsurvey.pipeline.registry.Role`), never by stage or table name.

The layout (docs/contract.md): ``<art>/cache/<stage>/<key[:2]>/<key>/<table>.parquet`` for
every stage artefact, the task records of a run naming the keys (`run_pipeline(...).records`
or ``run.json``'s ``tasks``), and the published products beside the cache. The stage that
provides a role, and so the task records and the file to read, come from the registry.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pandas as pd

from pfsurvey.pipeline.registry import (
    CONTRACT_PRODUCTS,
    Role,
    load_all_stages,
    table_for,
    tables_for,
    topo_order,
    trajectory_method,
)
from pfsurvey.pipeline.store import ArtefactStore

__all__ = [
    "Role",
    "stage_for",
    "table_name",
    "final_stage",
    "chain_to",
    "final_method",
    "filter_methods",
    "filter_stages",
    "method_for",
    "role_records",
    "role_dir",
    "read_role",
    "role_path",
    "role_rows",
    "record_for",
    "walk_tables",
    "run_records",
    "published_products",
    "database",
]


def stage_for(role: Role) -> str:
    """The stage providing ``role`` (the last in pipeline order)."""
    got = table_for(role)
    if got is None:
        raise KeyError(f"no registered stage provides the role {role}")
    return got[0]


def table_name(role: Role) -> str:
    """The table that plays ``role`` in its stage's artefact."""
    got = table_for(role)
    if got is None:
        raise KeyError(f"no registered stage provides the role {role}")
    return got[1]


def final_stage() -> str:
    """The stage of the final (published) trajectory: run the pipeline up to it."""
    return stage_for(Role.TRAJECTORY)


def chain_to(stage: str) -> tuple[str, ...]:
    """``stage`` and every stage it depends on, pipeline order, without the stages that have
    no inputs (ingest): e.g. steps, pf1, straight, closures, pf2 for the final trajectory."""
    need = {stage}
    for st in reversed(topo_order()):
        if st.name in need:
            need |= set(st.upstream)
    return tuple(st.name for st in topo_order() if st.name in need and st.inputs)


def method_for(role: Role) -> str:
    """The evaluation's method name of the trajectory table playing ``role``
    (`pfsurvey.evaluate` rows' ``method``)."""
    stage, table = table_for(role) or (None, None)
    if stage is None or table is None:
        raise KeyError(f"no registered stage provides the role {role}")
    method = trajectory_method(stage, table)
    if method is None:
        raise KeyError(f"the {role} table is not scored as a trajectory")
    return method


def final_method() -> str:
    """The evaluation's method name of the final trajectory."""
    return method_for(Role.TRAJECTORY)


def filter_stages() -> list[str]:
    """The stages of every trajectory (the filters), pipeline order: the final one last."""
    return [stage for stage, _ in tables_for(Role.TRAJECTORY)]


def filter_methods() -> list[str]:
    """The evaluation's method names of every trajectory (the filters), pipeline order: the
    final one last."""
    methods = (trajectory_method(stage, table) for stage, table in tables_for(Role.TRAJECTORY))
    return [m for m in methods if m is not None]


def run_records(art: str | Path) -> list[dict[str, Any]]:
    """The task records of the last run into ``art`` (``run.json``'s ``tasks``)."""
    return list(json.loads((Path(art) / "run.json").read_text())["tasks"])


def role_records(records: Iterable[dict[str, Any]], role: Role) -> list[dict[str, Any]]:
    """The records of the stage providing ``role`` that name an artefact (a key)."""
    stage = stage_for(role)
    return [r for r in records if r.get("stage") == stage and r.get("key")]


def role_dir(art: str | Path, record: dict[str, Any]) -> Path:
    """The artefact directory a task record names."""
    return ArtefactStore(Path(art)).dir_for(record["stage"], record["key"])


def read_role(art: str | Path, record: dict[str, Any], role: Role, **kw: Any) -> pd.DataFrame:
    """The table playing ``role`` in the artefact of ``record`` (a record of the stage
    providing it, `role_records`); ``kw`` go to `pandas.read_parquet` (``columns``)."""
    return pd.read_parquet(role_path(art, record, role), **kw)


def role_path(art: str | Path, record: dict[str, Any], role: Role) -> Path:
    """The parquet file of the table playing ``role`` in the artefact of ``record``."""
    return role_dir(art, record) / f"{table_name(role)}.parquet"


def role_rows(art: str | Path, record: dict[str, Any], role: Role) -> int:
    """Rows of the table playing ``role`` in the artefact of ``record``, from the parquet
    footer (nothing read)."""
    import pyarrow.parquet as pq

    return int(pq.ParquetFile(role_path(art, record, role)).metadata.num_rows)


def record_for(
    records: Iterable[dict[str, Any]], role: Role, walk: str | None = None
) -> dict[str, Any] | None:
    """The first record of the stage providing ``role`` that names an artefact (of
    ``walk`` when given); None when there is none."""
    for r in role_records(records, role):
        if walk is None or r.get("walk") == walk:
            return r
    return None


def walk_tables(
    art: str | Path, records: Iterable[dict[str, Any]], roles: Iterable[Role]
) -> dict[str, dict[Role, pd.DataFrame]]:
    """Walk -> role -> table, for the walks that have every one of ``roles``."""
    records = list(records)
    roles = list(roles)
    out: dict[str, dict[Role, pd.DataFrame]] = {}
    for role in roles:
        for r in role_records(records, role):
            if r.get("walk"):
                out.setdefault(r["walk"], {})[role] = read_role(art, r, role)
    return {w: t for w, t in out.items() if len(t) == len(roles)}


def published_products() -> tuple[str, ...]:
    """The file products of the contract (trajectories, survey points, maps), as folders
    under the artefact root."""
    return tuple(p.product for p in CONTRACT_PRODUCTS)


def database() -> tuple[str, tuple[str, ...]]:
    """(product folder, tables) of the fingerprint database: the building-scope stage that
    publishes through a writer."""
    for st in load_all_stages().values():
        if st.publish is not None and st.publish.writer is not None:
            return st.publish.product, tuple(st.publish.tables)
    raise KeyError("no registered stage publishes a database")
