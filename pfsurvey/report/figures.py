"""The report's PNG figures, one job each, rendered by worker processes.

A job is a plain dict (paths and small arrays, no DataFrames) naming its ``kind`` (or, for
a figure a stage declares, `pfsurvey.pipeline.registry.Figure`, its ``draw`` function as
``"module:function"``); `render` draws it to ``job["out"]`` and returns a small dict of
figures the pages print (e.g. the floor's coverage share). The drawing helpers live in
`pfsurvey.report.plotting`, the walk figure in `pfsurvey.report.figures_walk`, the floor
figures in `pfsurvey.report.figures_floor`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pfsurvey.report.figures_floor import (
    error_cdf,
    floor_coverage,
    floor_density,
    floor_plan,
    floor_walks,
)
from pfsurvey.report.figures_walk import walk_figure
from pfsurvey.report.plotting import DPI, core_colors, method_colors, plt  # plt: Agg set there

__all__ = ["render", "method_colors", "core_colors", "DPI"]

_KINDS = {
    "walk": walk_figure,
    "floor_plan": floor_plan,
    "floor_walks": floor_walks,
    "floor_coverage": floor_coverage,
    "floor_density": floor_density,
    "error_cdf": error_cdf,
}


def _draw(job: dict[str, Any]):
    """The job's drawing function: its declared ``draw`` (``"module:function"``) or its kind's."""
    if job.get("draw"):
        import importlib

        mod, _, name = str(job["draw"]).partition(":")
        return getattr(importlib.import_module(mod), name)
    return _KINDS[job["kind"]]


def render(job: dict[str, Any]) -> dict[str, Any]:
    """Draw one job; returns ``{"out", "ok", "error", **figures}``."""
    import time

    t0 = time.perf_counter()
    try:
        res = _draw(job)(job) or {}
        return {
            "out": job["out"],
            "ok": Path(job["out"]).exists(),
            "error": None,
            "seconds": time.perf_counter() - t0,
            **res,
        }
    except Exception as exc:  # noqa: BLE001 - one broken figure must not stop the report
        import traceback

        plt.close("all")
        return {
            "out": job["out"],
            "ok": False,
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
        }
