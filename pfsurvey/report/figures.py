"""The report's PNG figures, one job each, rendered by worker processes.

A job is a plain dict (paths and small arrays, no DataFrames) naming its ``kind``; `render`
draws it to ``job["out"]`` and returns a small dict of figures the pages print (e.g. the
floor's coverage share). The drawing helpers live in `pfsurvey.report.plotting`, the walk
figure in `pfsurvey.report.figures_walk`, the floor figures in `pfsurvey.report.figures_floor`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pfsurvey.report.figures_floor import (
    error_cdf,
    floor_aps,
    floor_confidence,
    floor_coverage,
    floor_density,
    floor_plan,
    floor_positioning,
    floor_rss90,
    floor_walks,
)
from pfsurvey.report.figures_walk import walk_figure
from pfsurvey.report.plotting import CORE_COLORS, DPI, method_colors, plt  # plt: Agg set there

__all__ = ["render", "method_colors", "CORE_COLORS", "DPI"]

_KINDS = {
    "walk": walk_figure,
    "floor_plan": floor_plan,
    "floor_walks": floor_walks,
    "floor_coverage": floor_coverage,
    "floor_density": floor_density,
    "floor_confidence": floor_confidence,
    "floor_aps": floor_aps,
    "floor_rss90": floor_rss90,
    "floor_positioning": floor_positioning,
    "error_cdf": error_cdf,
}


def render(job: dict[str, Any]) -> dict[str, Any]:
    """Draw one job; returns ``{"out", "ok", "error", **figures}``."""
    import time

    t0 = time.perf_counter()
    try:
        res = _KINDS[job["kind"]](job) or {}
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
