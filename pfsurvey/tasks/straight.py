"""Stage ``straight``: the straight-line filter (paper "Straight Line Filter").

A step whose turn ``|dtheta|`` is below ``turn_threshold_deg`` is a candidate; runs of at
least ``min_run_steps`` consecutive candidates are straight-line steps, the rest are
discarded. Row 0 of the step table (the start, not a step) is never straight.

Output table ``straight``: step int64, straight bool, run_id int64 (0, 1, ... per run in
walk order; -1 for steps not in a run).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pfsurvey.config import StraightConfig
from pfsurvey.config.units import in_si
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import Role, Table, stage

__all__ = ["straight", "straight_runs", "STAGE_VERSION"]

STAGE_VERSION = 1


def straight_runs(
    dtheta: np.ndarray, turn_threshold_rad: float = math.radians(5.0), min_run_steps: int = 10
) -> tuple[np.ndarray, np.ndarray]:
    """Straight-line steps from per-row heading changes.

    Parameters
    ----------
    dtheta : (T,) float, rad; row 0 is the start (never straight)
    turn_threshold_rad : float, rad
    min_run_steps : int

    Returns
    -------
    straight : (T,) bool
    run_id : (T,) int64, -1 outside runs
    """
    dtheta = np.asarray(dtheta, dtype=np.float64)
    cand = np.abs(dtheta) < turn_threshold_rad
    if cand.size:
        cand[0] = False
    # run starts/ends of the candidate mask
    edges = np.diff(np.concatenate([[0], cand.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    straight = np.zeros(cand.size, dtype=bool)
    run_id = np.full(cand.size, -1, dtype=np.int64)
    r = 0
    for s, e in zip(starts, ends):
        if e - s >= min_run_steps:
            straight[s:e] = True
            run_id[s:e] = r
            r += 1
    return straight, run_id


@stage(
    "straight",
    version=STAGE_VERSION,
    scope="walk",
    inputs=("steps",),
    config="straight",
    outputs=(
        Table(
            "straight",
            Role.STRAIGHT,
            ("step", "straight", "run_id"),
            units={"step": "", "straight": "", "run_id": ""},
            doc="a step, whether it lies on a straight run, and the run",
        ),
    ),
)
def straight(ctx: StageContext, cfg: StraightConfig) -> dict[str, pd.DataFrame]:
    """Mark straight-line steps."""
    st = ctx.read("steps")
    s, r = straight_runs(
        st["dtheta_rad"].to_numpy(), in_si(cfg)["turn_threshold_rad"], cfg.min_run_steps
    )
    ctx.note("straight_runs", int(r.max() + 1) if r.size else 0)
    return {
        "straight": pd.DataFrame(
            {"step": st["step"].to_numpy(np.int64), "straight": s, "run_id": r}
        )
    }
