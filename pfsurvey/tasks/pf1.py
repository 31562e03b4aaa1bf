"""Stage ``pf1``: the wall-constraints-only particle filter over the PDR steps (paper "PF1").

Particles ``(x, y, theta)``; step model sigma_l = ``sigma_l_frac * l``, sigma_dtheta;
wall-crossing moves get weight 0; KLD resampling with bins ``bin_xy_m`` x ``bin_xy_m`` x
``bin_theta_deg`` and n_min by ``n_min_rule`` (`pfsurvey.filters.kld`); the initial cloud
is a disc of ``init_radius_m`` around the surveyor's start with the start heading when
given (uniform otherwise). The trajectory comes from the smoother named by ``smoother``
(``pruning``, the paper's choice; baselines ``none``, ``fl``, ``ffbsi``, ``ffbsm``, see
`pfsurvey.filters.smoothers`).

Output tables:

``pf1``
    One row per row of the step table (row 0 = the start): step, t_ms, x_m, y_m,
    heading_rad, recovered (bool: depletion recovery re-seeded this step), n_particles.
``pf1_cloud``
    The particles of ``cloud_snapshots`` evenly spaced steps (the last included): step,
    t_ms, x_m, y_m, heading_rad, weight, survives (has a descendant in the final generation).
``baselines``
    The conventional baselines (paper "Path Surveys", Figure 5) on the same filter run:
    method (``pf1-<smoother>`` for each name in ``baselines``), step, t_ms, x_m, y_m,
    heading_rad. `pfsurvey.trajectory_accuracy` scores each method.

Depletion recoveries are counted in the manifest note ``recoveries`` and warned about.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from pfsurvey.config import PF1Config
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import TRAJECTORIES, Role, Score, Table, stage

if TYPE_CHECKING:
    from pfsurvey.filters.history import ParticleHistory
    from pfsurvey.filters.smoothers import SmoothedTrack

__all__ = ["pf1", "run_pf1", "PF1Result", "STAGE_VERSION"]

STAGE_VERSION = 3

# The filter modules (numba) are imported inside the functions below, so that importing
# this stage to plan a run, or to build the CLI, stays fast.


@dataclass
class PF1Result:
    """What `run_pf1` returns: the history, the chosen smoother's track and the table."""

    history: ParticleHistory
    track: SmoothedTrack
    table: pd.DataFrame


def run_pf1(
    steps: pd.DataFrame,
    floorplan,
    cfg: PF1Config,
    rng: np.random.Generator,
    *,
    step_length_m: float = 0.75,
    x0: float,
    y0: float,
    heading0: float | None = None,
    heading_sigma: float | None = None,
    compass: np.ndarray | None = None,
    smoother: str | None = None,
    smoother_rng: np.random.Generator | None = None,
    history: str | None = None,
) -> PF1Result:
    """PF1 on a step table (`pfsurvey.steps.pdr.pdr_table`), without the pipeline.

    Parameters
    ----------
    steps : DataFrame with step, t_ms, dtheta_rad (row 0 = the start)
    floorplan : Floorplan (``crosses``, ``contains``)
    cfg : PF1Config
    rng : numpy.random.Generator
        Drives the filter.
    step_length_m : float, m
    x0, y0 : float, m, the surveyor's start
    heading0 : float or None, rad
    heading_sigma : float or None, rad
        The start heading's sd when it comes from the compass (see
        `pfsurvey.filters.specs.filter_specs`).
    compass : (T,) float, rad, optional
        Per-row compass headings (steps table ``compass_rad``) for the per-step compass
        factor (`pfsurvey.filters.compass_hook.compass_hook_from_config`); used only when
        ``cfg.compass_sigma_deg > 0``.
    smoother : str, optional
        Overrides ``cfg.smoother``.
    smoother_rng : numpy.random.Generator, optional
        For FFBSi/FFBSm (default: derived from ``rng``).
    history : {"full", "paths"}, optional
        What the filter keeps (`pfsurvey.filters.run.run_filter`): ``"paths"`` (path storage)
        is enough for the pruning smoother and the ``cloud_snapshots`` generations of
        `pfsurvey.filters.tables.cloud_table`; the other smoothers need ``"full"``. None
        (default): as the stage, `pfsurvey.filters.paths.history_mode` of the smoother
        (path storage for pruning; ask for ``"full"`` to keep every generation).
    """
    from pfsurvey.filters.compass_hook import compass_hook_from_config
    from pfsurvey.filters.paths import history_mode
    from pfsurvey.filters.run import run_filter
    from pfsurvey.filters.smoothers import smooth
    from pfsurvey.filters.specs import filter_specs, smoother_params
    from pfsurvey.filters.tables import snapshot_steps, track_table

    specs = filter_specs(cfg, step_length_m, x0, y0, heading0, heading_sigma)
    if history is None:
        history = history_mode([smoother or cfg.smoother])
    hist = run_filter(
        steps["dtheta_rad"].to_numpy(np.float64),
        floorplan,
        rng,
        **specs.kwargs(),
        hook=compass_hook_from_config(cfg, compass),
        history=history,
        snapshots=snapshot_steps(len(steps), cfg.cloud_snapshots),
    )
    srng = smoother_rng if smoother_rng is not None else np.random.default_rng(rng.integers(2**63))
    track = smooth(smoother or cfg.smoother, hist, smoother_params(cfg), floorplan, srng)
    return PF1Result(hist, track, track_table(steps, hist, track))


@stage(
    "pf1",
    version=STAGE_VERSION,
    scope="walk",
    inputs=("ingest", "steps"),
    config="pf1",
    extra={"check_start": "init_radius_m"},  # a start off the floor fails the walk
    publish=TRAJECTORIES,
    scores=(
        Score("pf1", closures=True, label="PF1", color="#1f77b4"),
        Score("baselines", method=None, methods_from="baselines"),
    ),
    outputs=(
        Table(
            "pf1",
            Role.TRAJECTORY,
            ("step", "t_ms", "x_m", "y_m", "heading_rad"),
            units={"step": ""},
            doc="PF1's pose after a step",
        ),
        Table(
            "pf1_cloud",
            Role.CLOUD,
            ("step", "t_ms", "x_m", "y_m", "survives"),
            units={"step": "", "survives": ""},
            doc="a particle at a snapshot step",
        ),
        Table(
            "baselines",
            Role.VARIANTS,
            ("method", "step", "t_ms", "x_m", "y_m"),
            units={"method": "", "step": ""},
            doc="a baseline smoother's pose after a step",
        ),
    ),
)
def pf1(ctx: StageContext, cfg: PF1Config) -> dict[str, pd.DataFrame]:
    """Run PF1 and the configured smoother on the walk's steps."""
    from pfsurvey.filters.paths import history_mode
    from pfsurvey.filters.recovery import depletion_warning
    from pfsurvey.filters.smoothers import parse_smoother_names
    from pfsurvey.filters.specs import smoother_params
    from pfsurvey.filters.tables import baselines_table, cloud_table
    from pfsurvey.steps.heading import start_heading, step_compass

    steps = ctx.read("steps")
    meta = ctx.walk_meta()
    fp = ctx.floorplan()
    h0, h_sd, h_src = start_heading(ctx.read("steps", "heading"))
    names = parse_smoother_names(cfg.baselines, "pf1.baselines")
    res = run_pf1(
        steps,
        fp,
        cfg,
        ctx.rng(cfg.seed),
        step_length_m=ctx.config.steps.step_length_m,
        x0=meta.start_x_m,
        y0=meta.start_y_m,
        heading0=h0,
        heading_sigma=h_sd,
        compass=step_compass(steps, h_src),
        smoother_rng=ctx.rng(cfg.seed, salt="smoother"),
        history=history_mode([cfg.smoother, *names]),
    )
    ctx.note("heading_source", h_src)
    ctx.note("recoveries", int(res.history.recovered.sum()))
    ctx.note("smoother", cfg.smoother)
    ctx.note("particles_mean", float(res.history.counts().mean()))
    warning = depletion_warning(res.history.recovered, "the floorplan and the start position")
    if warning:
        ctx.warn(warning)
    base = baselines_table(
        steps,
        res.history,
        names,
        fp,
        smoother_params(cfg),
        ctx.rng(cfg.seed, salt="baselines"),
        prefix="pf1",
    )
    return {
        "pf1": res.table,
        "pf1_cloud": cloud_table(res.history, cfg.cloud_snapshots, steps["t_ms"].to_numpy()),
        "baselines": base,
    }
