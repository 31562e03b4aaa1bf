"""The walk's heading as the steps stage records it and the filters read it.

The steps stage writes a one-row ``heading`` table (`heading_table`) from the walk's given
start heading or the compass estimate (`pfsurvey.steps.compass.HeadingEstimate`); PF1, PF2
and the quality stage read their start heading from it (`start_heading`) and, when the
heading came from the compass, the per-step compass headings of the steps table
(`step_compass`). Headings in the floor frame: 0 = +x, counter-clockwise, rad.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

__all__ = ["heading_table", "start_heading", "step_compass", "COMPASS_SOURCES"]

#: heading sources whose per-step compass headings the filters may use
COMPASS_SOURCES = ("rotvec", "compass")


def heading_table(est, given: float | None = None) -> pd.DataFrame:
    """The one-row ``heading`` table: source, start_heading_rad, sigma_rad, drift_rads,
    usable_share, spread_rad, reason.

    Parameters
    ----------
    est : pfsurvey.steps.compass.HeadingEstimate or None
        The compass estimate (None: none was made).
    given : float or None, rad
        The start heading given in walk.toml; it wins over the estimate (whose verdict then
        goes into ``reason``, for comparison).
    """
    if given is not None:
        row = {
            "source": "given",
            "start_heading_rad": float(given),
            "sigma_rad": float("nan"),
            "drift_rads": 0.0,
            "usable_share": float("nan"),
            "spread_rad": float("nan"),
            "reason": "",
        }
        if est is not None:  # what the compass said, for comparison
            row["reason"] = (
                f"compass ({est.source}) said {math.degrees(est.start_rad):.1f} deg"
                if est.usable
                else f"compass: {est.reason}"
            )
    else:
        row = {
            "source": est.source,
            "start_heading_rad": est.start_rad,
            "sigma_rad": est.sigma_rad,
            "drift_rads": est.drift_rads,
            "usable_share": est.usable_share,
            "spread_rad": est.spread_rad,
            "reason": est.reason,
        }
    return pd.DataFrame([row])


def start_heading(heading: pd.DataFrame) -> tuple[float | None, float | None, str]:
    """(heading0 rad or None, sigma rad or None, source) from a ``heading`` table.

    ``sigma`` is None for a given heading (the filter's own ``init_heading_sigma_deg``
    applies) and the estimate's sd for a compass one.
    """
    r = heading.iloc[0]
    src = str(r["source"])
    if src == "none":
        return None, None, src
    if src == "given":
        return float(r["start_heading_rad"]), None, src
    return float(r["start_heading_rad"]), float(r["sigma_rad"]), src


def step_compass(steps: pd.DataFrame, source: str) -> np.ndarray | None:
    """The steps table's per-row compass headings (``compass_rad``, (T,) float64, rad) when
    the walk's heading came from the compass (``source`` in `COMPASS_SOURCES`), else None."""
    if source not in COMPASS_SOURCES or "compass_rad" not in steps:
        return None
    return steps["compass_rad"].to_numpy(np.float64)
