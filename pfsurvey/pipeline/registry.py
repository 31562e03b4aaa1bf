"""Stage registry: each stage is a pure function (input artefacts + frozen config -> tables).

The built-in stages, where each lives and how they connect: docs/architecture.md.

A stage module registers itself with `stage`::

    @stage("pf1", version=1, scope="walk", inputs=("ingest", "steps"), config="pf1")
    def pf1(ctx: StageContext, cfg: PF1Config) -> dict[str, pd.DataFrame]:
        steps = ctx.read("steps")
        ...
        return {"pf1": trajectory, "diagnostics": diag}

The returned dict maps table names to DataFrames; the table named like the stage is the
main one. The graph builder (`pfsurvey.pipeline.graph`) discovers stages here, so adding a
stage never touches it. Scopes: ``walk`` (one task per walk), ``floor`` (one per floor, its
inputs are all walk artefacts of that floor), ``building`` (one per building).
An input written ``"?closures"`` is optional: the stage runs when that input was skipped.

The decorator is a stage's whole contract with the rest of the package, so that nothing
outside the pipeline and the stage's own module names a stage:

- ``outputs=(Table("pf1", Role.TRAJECTORY, {"x_m": "m", ...}), "pf1_cloud", ...)``: the
  tables it may write (the runner refuses any other; checked against what it publishes,
  scores and provides), each a `Table` (name, role, columns with units) or a bare name.
  Code outside the stage's module asks for a role (`table_for`, `tables_for`,
  `product_for`), never a name: renaming a table then touches its stage module only
  (tests/test_no_stage_names.py checks that);

- ``publish=Publish("trajectories", columns=...)``: what it copies out of the cache and
  where (`pfsurvey.pipeline.publish`); when several stages publish one product, the last
  in pipeline order wins (`last_publisher`: PF2 supersedes PF1);
- ``scores=(Score("pf1"), Score("baselines", method=None))``: how `pfsurvey.trajectory_accuracy`
  scores it (trajectories against the walk's truth, or a floor's summary rows);
- ``provides={"truth": "truth"}``: the roles its tables play for other code (the walk's
  truth, its metadata, its loop closures; `provider`); a `Table` in ``outputs`` with a
  ``role`` says the same;
- ``figures=(Figure("rss90", ...),)``: the report figures drawn from its tables
  (`pfsurvey.report` iterates them, so that a plugin stage gets figures too);
- ``summary_notes=("quality",)``: manifest notes shown with each walk in ``status`` and
  ``evaluate``.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from pfsurvey.pipeline.outputs import Figure, Role, Table

__all__ = [
    "Stage",
    "stage",
    "STAGES",
    "get_stage",
    "load_all_stages",
    "topo_order",
    "STAGE_MODULES",
    "Publish",
    "Score",
    "Role",
    "Table",
    "Figure",
    "table_for",
    "tables_for",
    "product_for",
    "trajectory_method",
    "trajectory_methods",
    "declared_figures",
    "TRAJECTORIES",
    "SURVEY_POINTS",
    "MAPS",
    "last_publisher",
    "provider",
    "walk_summary_notes",
]

SCOPES = ("walk", "floor", "building")

#: modules that register stages, imported by `load_all_stages` (in pipeline order).
STAGE_MODULES = (
    "pfsurvey.tasks.ingest",
    "pfsurvey.tasks.steps",
    "pfsurvey.tasks.pf1",
    "pfsurvey.tasks.straight",
    "pfsurvey.tasks.closures",
    "pfsurvey.tasks.pf2",
    "pfsurvey.tasks.quality",
    "pfsurvey.tasks.survey_points",
    "pfsurvey.tasks.gpmap",
    "pfsurvey.tasks.rss90",
    "pfsurvey.tasks.fingerprints",
)


@dataclass(frozen=True)
class Publish:
    """What a stage publishes (docs/contract.md) and where.

    Attributes
    ----------
    product : str
        Folder under the artefact root: walk scope ``<product>/<building>/<floor>/<walk>.parquet``,
        floor scope ``<product>/<building>/<floor>.parquet``.
    columns : tuple of str
        Columns of the main table to publish, in order.
    writer : callable, optional
        ``writer(art, building, tables, key, force) -> Path`` for a product with its own
        layout (the fingerprint database); ``tables`` maps table name -> DataFrame, read
        on first access; ``force``: write even when ``key`` is current (``run --force``
        changed the output under the same key).
    tables : tuple of str
        The artefact's tables a writer receives (default: every one it holds).
    role : Role or None
        The role of the published main table (a stage publishing it provides that role).
    """

    product: str
    columns: tuple[str, ...] = ()
    writer: Callable[..., Any] | None = None
    tables: tuple[str, ...] = ()
    role: Role | None = None


#: the published trajectory (docs/contract.md); every stage publishing it declares this
TRAJECTORIES = Publish("trajectories", ("t_ms", "x_m", "y_m", "heading_rad"), role=Role.TRAJECTORY)
#: the published survey points (docs/contract.md)
SURVEY_POINTS = Publish(
    "survey_points", ("t_ms", "bssid", "rssi_dbm", "x_m", "y_m"), role=Role.SURVEY_POINTS
)
#: the published floor maps (docs/contract.md)
MAPS = Publish("maps", ("x_m", "y_m", "bssid", "mean_dbm", "var_db2"), role=Role.MAP)
#: the contract's products, for `product_for` when no registered stage publishes one
CONTRACT_PRODUCTS = (TRAJECTORIES, SURVEY_POINTS, MAPS)


@dataclass(frozen=True)
class Score:
    """How `pfsurvey.trajectory_accuracy` scores one table of a stage.

    Attributes
    ----------
    table : str
        The stage's table.
    method : str or None
        ``kind="trajectory"``: the method name of its entries; None when the table's
        ``method`` column names several (baselines, ablations).
    kind : {"trajectory", "floor_row", "floor_rows"}
        ``trajectory``: a walk's ``t_ms, x_m, y_m`` scored against its truth;
        ``floor_row``: a one-row summary whose columns join the floor entry as
        ``<name>_<column>``; ``floor_rows``: rows kept as a list under ``name``.
    name : str or None
        Key of a floor score in the floor entry (default: the stage name).
    closures : bool
        Trajectory entries carry the walk's loop-closure counts (the filters, not the
        baselines).
    label : str
        How the report names the method (``kind="trajectory"``; empty: the method name).
    color : str
        The method's fixed colour in the report (empty: one from the palette).
    methods_from : str
        ``method=None``: the key of the stage's config section listing the methods it
        runs, named ``<section>-<name>`` (the report fixes their colours from it).
    """

    table: str
    method: str | None = ""
    kind: str = "trajectory"
    name: str | None = None
    closures: bool = False
    label: str = ""
    color: str = ""
    methods_from: str = ""

    def method_name(self) -> str | None:
        return self.table if self.method == "" else self.method


@dataclass(frozen=True)
class Stage:
    """A registered stage.

    Attributes
    ----------
    name : str
        Stage name as used in run.json and the cache.
    version : int
        Explicit STAGE_VERSION: bump it when the stage's output changes for the same input.
    scope : {"walk", "floor", "building"}
    inputs : tuple of str
        Upstream stage names; a leading ``?`` marks an optional one.
    config : str or None
        Config section the stage reads (part of its cache key).
    requires : tuple of str
        Walk sensors it needs ("mag", "wifi"); without them the stage is skipped.
    fn : callable
        ``fn(ctx, cfg) -> dict[str, DataFrame]``.
    publish : Publish or None
        What the stage publishes and where (docs/contract.md).
    extra : dict
        Options the runner or the CLI acts on (see `stage`).
    scores : tuple of Score
        How `pfsurvey.trajectory_accuracy` scores the stage's tables.
    provides : dict of str -> str
        Role -> table name (``truth``, ``walk_meta``, ``closures``, ...; see `provider`).
    summary_notes : tuple of str
        Manifest notes reported with each walk by ``status`` and ``evaluate``.
    outputs : tuple of str
        The tables the stage may write (empty: not declared, anything goes).
    tables : tuple of Table
        The declared tables (one per name in ``outputs``).
    figures : tuple of Figure
        Report figures drawn from its tables.
    """

    name: str
    version: int
    scope: str
    inputs: tuple[str, ...]
    config: str | None
    requires: tuple[str, ...]
    fn: Callable[..., dict[str, Any]]
    publish: Publish | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    scores: tuple[Score, ...] = ()
    provides: dict[str, str] = field(default_factory=dict)
    summary_notes: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    tables: tuple[Table, ...] = ()
    figures: tuple[Figure, ...] = ()

    def table(self, name: str) -> Table | None:
        return next((t for t in self.tables if t.name == name), None)

    @property
    def upstream(self) -> tuple[str, ...]:
        return tuple(i.lstrip("?") for i in self.inputs)

    def optional(self, name: str) -> bool:
        return f"?{name}" in self.inputs


STAGES: dict[str, Stage] = {}
#: (modules imported, registry) of the last `load_all_stages`
_LOADED: tuple | None = None


def stage(
    name: str,
    *,
    version: int,
    scope: str = "walk",
    inputs: tuple[str, ...] = (),
    config: str | None = None,
    requires: tuple[str, ...] = (),
    publish: Publish | None = None,
    extra: dict[str, Any] | None = None,
    scores: tuple[Score, ...] = (),
    provides: dict[str, str] | None = None,
    summary_notes: tuple[str, ...] = (),
    outputs: tuple[Table | str, ...] = (),
    figures: tuple[Figure, ...] = (),
):
    """Decorator registering a stage function under ``name`` (see `Stage` and the module
    docstring for the contract).

    ``extra`` holds options the runner and the CLI act on:

    - ``{"check_start": "init_radius_m"}``: before the stage runs, the walk's start must
      lie on its floor with walkable space within that config key's radius
      (`pfsurvey.floorplan.model.Floorplan.start_problem`), else the walk fails with an
      `InputError` naming walk.toml;
    - ``{"command": ("gpmap", "survey")}``: the CLI offers the stage as one ``--source``
      of a shared command instead of a command of its own.

    ``outputs`` entries are `Table` objects or bare names (``Table(name)``); a table's
    ``role`` joins ``provides`` (two tables of one stage may not share a role), a published
    product's `Publish.role` names the main table's. ``figures`` may draw only the stage's
    own ``outputs``.
    """
    if scope not in SCOPES:
        raise ValueError(f"stage {name}: unknown scope {scope!r}")
    if publish is not None and publish.writer is None and scope == "building":
        raise ValueError(f"stage {name}: a building-scope product needs a writer")
    for sc in scores:
        if sc.kind not in ("trajectory", "floor_row", "floor_rows"):
            raise ValueError(f"stage {name}: unknown score kind {sc.kind!r}")
    tables = tuple(t if isinstance(t, Table) else Table(t) for t in outputs)
    names = tuple(t.name for t in tables)
    roles = dict(provides or {})
    for t in tables:
        if t.role is not None:
            if roles.get(t.role, t.name) != t.name:
                raise ValueError(f"stage {name}: role {t.role} given to two tables")
            roles[str(t.role)] = t.name
    if publish is not None and publish.role is not None and publish.writer is None:
        roles.setdefault(str(publish.role), name)  # the published main table plays it
    provides = roles
    for fg in figures:
        if set(fg.tables.values()) - set(names):
            raise ValueError(f"stage {name}: figure {fg.name} draws tables not in its outputs")
    if names:
        named = (
            {sc.table for sc in scores}
            | set((provides or {}).values())
            | set(publish.tables if publish is not None else ())
            | ({name} if publish is not None and publish.writer is None else set())
        )
        if named - set(names):
            raise ValueError(
                f"stage {name}: tables {', '.join(sorted(named - set(names)))} "
                f"are not among its outputs ({', '.join(names)})"
            )

    def deco(fn):
        STAGES[name] = Stage(
            name=name,
            version=version,
            scope=scope,
            inputs=tuple(inputs),
            config=config,
            requires=tuple(requires),
            fn=fn,
            publish=publish,
            extra=dict(extra or {}),
            scores=tuple(scores),
            provides=dict(provides or {}),
            summary_notes=tuple(summary_notes),
            outputs=names,
            tables=tables,
            figures=tuple(figures),
        )
        return fn

    return deco


def load_all_stages() -> dict[str, Stage]:
    """Import every stage module that exists and return the registry.

    Extra stage modules (plugins) can be named, comma-separated, in the environment
    variable ``PFSURVEY_STAGE_MODULES``; they are imported after the built-in ones.
    """
    global _LOADED
    extra = tuple(
        m.strip() for m in os.environ.get("PFSURVEY_STAGE_MODULES", "").split(",") if m.strip()
    )
    mods = STAGE_MODULES + extra
    state = (mods, id(STAGES), tuple(sys.path))  # a module not found may be found later
    if _LOADED == state:
        return STAGES  # every task asks (`get_stage`): a no-op rerun asks a thousand times
    for mod in mods:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise
    _LOADED = state
    return STAGES


def get_stage(name: str) -> Stage:
    load_all_stages()
    if name not in STAGES:
        raise KeyError(f"unknown stage {name!r} (known: {', '.join(STAGES)})")
    return STAGES[name]


def topo_order(stages: dict[str, Stage] | None = None) -> list[Stage]:
    """Stages in dependency order; inputs that are not registered are an error."""
    stages = stages if stages is not None else load_all_stages()
    order: list[Stage] = []
    state: dict[str, int] = {}

    def visit(n: str) -> None:
        if state.get(n) == 2:
            return
        if state.get(n) == 1:
            raise ValueError(f"stage cycle through {n}")
        if n not in stages:
            raise ValueError(f"stage input {n!r} is not a registered stage")
        state[n] = 1
        for u in stages[n].upstream:
            if u not in stages and stages[n].optional(u):
                continue
            visit(u)
        state[n] = 2
        order.append(stages[n])

    for n in stages:
        visit(n)
    return order


def last_publisher(product: str, names) -> str | None:
    """The stage among ``names`` whose ``product`` wins: the last in pipeline order that
    publishes it (PF2 supersedes PF1). The one rule for the final trajectory, used by the
    plan (what is published) and by the stages that read it (survey points)."""
    names = set(names)
    out = None
    for st in topo_order():
        if st.name in names and st.publish is not None and st.publish.product == product:
            out = st.name
    return out


def provider(role: str, names=None) -> tuple[str, str] | None:
    """(stage, table) of the stage that provides ``role`` (among ``names`` when given)."""
    for st in load_all_stages().values():
        if role in st.provides and (names is None or st.name in names):
            return st.name, st.provides[role]
    return None


def walk_summary_notes() -> dict[str, tuple[str, ...]]:
    """Stage -> the manifest notes it reports with each walk, in pipeline order."""
    return {st.name: st.summary_notes for st in topo_order() if st.summary_notes}


def tables_for(role: Role | str, names: Iterable[str] | None = None) -> list[tuple[str, str]]:
    """(stage, table) of every stage providing ``role`` (among ``names`` when given), in
    pipeline order: for `Role.TRAJECTORY` the filters, the final one last."""
    names = set(names) if names is not None else None
    return [
        (st.name, st.provides[role])
        for st in topo_order()
        if role in st.provides and (names is None or st.name in names)
    ]


def table_for(role: Role | str, names: Iterable[str] | None = None) -> tuple[str, str] | None:
    """(stage, table) of the last stage in pipeline order providing ``role`` (among
    ``names`` when given): the final trajectory for `Role.TRAJECTORY`; None when none."""
    got = tables_for(role, names)
    return got[-1] if got else None


def product_for(role: Role | str) -> str | None:
    """The published product (docs/contract.md) of the stage providing ``role``'s main
    table, e.g. `Role.TRAJECTORY` -> ``trajectories``, `Role.MAP` -> ``maps`` (the contract's
    name when no registered stage publishes it); None for a role without a product."""
    for st in reversed(topo_order()):
        if st.publish is not None and st.publish.role == role and st.publish.writer is None:
            return st.publish.product
    return next((p.product for p in CONTRACT_PRODUCTS if p.role == role), None)


def trajectory_method(stage_name: str, table: str) -> str | None:
    """The evaluation's method name (`Score.method_name`) of ``table`` of ``stage_name`` where
    it is scored as a trajectory, else None."""
    for sc in get_stage(stage_name).scores:
        if sc.table == table and sc.kind == "trajectory":
            return str(sc.method_name())
    return None


def trajectory_methods() -> list[Score]:
    """The trajectory scores that carry a report label (PDR, the filters), pipeline order."""
    return [sc for st in topo_order() for sc in st.scores if sc.kind == "trajectory" and sc.label]


def declared_figures(scope: str) -> list[tuple[Stage, Figure]]:
    """(stage, figure) of every figure declared by a stage of ``scope``, pipeline order."""
    return [(st, fg) for st in topo_order() if st.scope == scope for fg in st.figures]
