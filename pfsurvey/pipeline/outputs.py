"""Declared outputs: the roles, tables and figures a stage declares.

Declared outputs: what a stage's tables are for (`Role`), the tables themselves
(`Table`: name, role, columns and units) and the report figures drawn from them (`Figure`).

A stage lists them in its `pfsurvey.pipeline.registry.stage` decorator; code outside the
stage's module asks the registry for a role (`registry.table_for`), never a name.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

__all__ = ["Role", "Table", "Figure"]


class Role(StrEnum):
    """What a table is for, as code outside its stage module asks for it.

    Walk scope: ``WALK_META`` (walk.toml as read), ``TRUTH``, ``WIFI``, ``CHECKINS`` (the
    walk's inputs as ingested), ``DEAD_RECKONING`` (the PDR track), ``START_HEADING`` (the start heading
    estimate, one row), ``STRAIGHT`` (steps on
    straight runs), ``TRAJECTORY`` (a filter's trajectory; several stages provide one, the
    last in pipeline order is the final one), ``CLOUD`` (a filter's particle snapshots),
    ``VARIANTS`` (baselines and ablations, a ``method`` column), ``CLOSURES`` (validated
    loop closures), ``CLOSURES_BEFORE`` (every step pair with its validity),
    ``CLOSURE_CANDIDATES`` (candidate segment pairs), ``MATCHING_SEGMENTS`` (the matching
    segment pairs the candidates come from), ``VERDICT`` (the walk's quality verdict and its
    signals, one row), ``SURVEY_POINTS`` (labelled WiFi readings). Floor scope: ``MAP``
    (the survey's signal map), ``REFERENCE_MAP``.
    """

    WALK_META = "walk_meta"
    TRUTH = "truth"
    WIFI = "wifi"
    CHECKINS = "checkins"
    DEAD_RECKONING = "dead_reckoning"
    START_HEADING = "start_heading"
    STRAIGHT = "straight"
    TRAJECTORY = "trajectory"
    CLOUD = "cloud"
    VARIANTS = "variants"
    CLOSURES = "closures"
    CLOSURES_BEFORE = "closures_before"
    CLOSURE_CANDIDATES = "closure_candidates"
    MATCHING_SEGMENTS = "matching_segments"
    VERDICT = "verdict"
    SURVEY_POINTS = "survey_points"
    MAP = "map"
    REFERENCE_MAP = "reference_map"


@dataclass(frozen=True)
class Table:
    """One table a stage writes.

    Attributes
    ----------
    name : str
        The table's name in the artefact (``<name>.parquet``); the stage's own business.
    role : Role or str or None
        What it is for other code (`Role`); None: nobody outside the stage reads it.
    columns : tuple of str
        Its main columns, in order; their units follow from the name's suffix
        (``_m``: m, ``_ms``: ms, ``_rad``: rad, ``_dbm``: dBm; `pfsurvey.files.column_units`)
        unless ``units`` says otherwise.
    units : dict of str -> str
        Units of columns whose suffix does not say (``""``: an id, a label or a flag).
    doc : str
        One line on what a row is.
    """

    name: str
    role: Role | str | None = None
    columns: tuple[str, ...] = ()
    units: Mapping[str, str] = field(default_factory=dict)
    doc: str = ""

    def column_units(self) -> dict[str, str]:
        """Column -> unit for every declared column (``""`` where none is known)."""
        from pfsurvey.files import column_units

        got = column_units(self.columns, dict(self.units))
        return {c: got.get(c, "") for c in self.columns}


@dataclass(frozen=True)
class Figure:
    """A report figure drawn from one stage's tables (walk or floor scope).

    The report draws it on the page of each walk or floor whose artefact of the stage holds
    every table in ``tables``, in pipeline order after the report's own figures: a section
    of the floor page, or under the walk page's figures (``img/<name>/walk-<walk>.png``).

    Attributes
    ----------
    name : str
        File stem of the PNG (``<name>.png`` beside the page).
    draw : str
        ``"module:function"``; ``function(job) -> dict`` draws ``job["out"]``. The job holds
        ``tables`` (the figure's input names -> parquet paths), ``notes`` (the stage's
        manifest notes), ``params``, and the floor's ``floorplan``, ``image`` and
        ``image_extent``; a floor figure's also ``paths`` and ``points`` (published
        trajectories and survey points of walks not lost, as (walk, path) pairs) and
        ``reference`` (what the reference map was made from), a walk figure's ``truth`` (the
        walk's truth table, or None).
    title : str
        Section heading.
    caption : str
        Caption under the image.
    tables : dict of str -> str
        The figure's input names (its own terms) -> the stage's table names.
    anchor : str
        Section id and link in the page's section list (default: ``name``).
    nav : str
        The link's text (default: ``title``).
    params : dict
        Passed as ``job["params"]``.
    html : str or None
        ``"module:function"``; ``function(result, score, stages) -> (before, after)``: HTML
        around the image from the figure's result, the stage's floor score (`Score.name`)
        and the floor's stages.
    """

    name: str
    draw: str
    title: str
    caption: str
    tables: Mapping[str, str] = field(default_factory=dict)
    anchor: str = ""
    nav: str = ""
    params: Mapping[str, Any] = field(default_factory=dict)
    html: str | None = None
