"""Stage registry: each stage is a pure function (input artefacts + frozen config -> tables).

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
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field
from typing import Any, Callable

__all__ = ["Stage", "stage", "STAGES", "get_stage", "load_all_stages", "topo_order", "STAGE_MODULES"]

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
    publish : callable or None
        ``publish(ctx, tables, art_root)`` writes the published copy (DESIGN.md section 3).
    """

    name: str
    version: int
    scope: str
    inputs: tuple[str, ...]
    config: str | None
    requires: tuple[str, ...]
    fn: Callable[..., dict[str, Any]]
    publish: Callable[..., None] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def upstream(self) -> tuple[str, ...]:
        return tuple(i.lstrip("?") for i in self.inputs)

    def optional(self, name: str) -> bool:
        return f"?{name}" in self.inputs


STAGES: dict[str, Stage] = {}


def stage(name: str, *, version: int, scope: str = "walk", inputs: tuple[str, ...] = (),
          config: str | None = None, requires: tuple[str, ...] = (),
          publish: Callable[..., None] | None = None):
    """Decorator registering a stage function under ``name``."""
    if scope not in SCOPES:
        raise ValueError(f"stage {name}: unknown scope {scope!r}")

    def deco(fn):
        STAGES[name] = Stage(name=name, version=version, scope=scope, inputs=tuple(inputs),
                             config=config, requires=tuple(requires), fn=fn, publish=publish)
        return fn

    return deco


def load_all_stages() -> dict[str, Stage]:
    """Import every stage module that exists and return the registry.

    Extra stage modules (plugins) can be named, comma-separated, in the environment
    variable ``PFSURVEY_STAGE_MODULES``; they are imported after the built-in ones.
    """
    extra = tuple(m.strip() for m in os.environ.get("PFSURVEY_STAGE_MODULES", "").split(",")
                  if m.strip())
    for mod in STAGE_MODULES + extra:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise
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
