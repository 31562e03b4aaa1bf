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
    heading_rad. `pfsurvey.evaluate` scores each method.

Depletion recoveries are counted in the manifest note ``recoveries`` and warned about.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from pfsurvey.config import PF1Config
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import TRAJECTORIES, Score, stage

__all__ = ["pf1", "run_pf1", "PF1Result", "pf1_table", "cloud_table", "baselines_table",
           "specs_from_config", "parse_smoother_list", "STAGE_VERSION"]

STAGE_VERSION = 3

# The filter modules (numba) are imported inside the functions below, so that importing
# this stage to plan a run, or to build the CLI, stays fast.


@dataclass
class PF1Result:
    """What `run_pf1` returns: the history, the chosen smoother's track and the table."""

    history: ParticleHistory
    track: SmoothedTrack
    table: pd.DataFrame


def specs_from_config(cfg, step_length_m: float, x0: float, y0: float,
                      heading0: float | None, heading_sigma: float | None = None):
    """(StepModel, KLDParams, InitSpec, RecoverySpec, SmootherParams) from a PF1Config-like
    section (PF2Config has the same filter keys).

    ``heading_sigma`` (rad) marks a start heading from the compass: the start cloud then
    spreads by it, with ``init_uniform_share`` of uniform headings; None (a given heading)
    uses ``init_heading_sigma_deg`` alone."""
    from pfsurvey.filters.pf import InitSpec, KLDParams, RecoverySpec, StepModel
    from pfsurvey.filters.smoothers import SmootherParams

    model = StepModel(step_length_m, cfg.sigma_l_frac * step_length_m,
                      math.radians(cfg.sigma_dtheta_deg))
    kld = KLDParams.from_config(cfg)
    if heading_sigma is None:
        init = InitSpec(x0, y0, cfg.init_radius_m, heading0,
                        math.radians(cfg.init_heading_sigma_deg))
    else:
        init = InitSpec(x0, y0, cfg.init_radius_m, heading0, heading_sigma,
                        cfg.init_uniform_share)
    rec = RecoverySpec(cfg.recovery_radius_m, cfg.recovery_noise_factor,
                       cfg.recovery_noise_factor * math.radians(cfg.init_heading_sigma_deg))
    sp = SmootherParams(getattr(cfg, "fl_lag_steps", 20), getattr(cfg, "ffbsi_trajectories", 100),
                        getattr(cfg, "ffbsm_max_particles", 2000),
                        math.radians(getattr(cfg, "ffbs_sigma_reg_deg", 5.0)))
    return model, kld, init, rec, sp


def step_compass(steps: pd.DataFrame, source: str) -> np.ndarray | None:
    """The steps table's per-row compass headings when the walk's heading came from the
    compass (source rotvec/compass), else None."""
    if source not in ("rotvec", "compass") or "compass_rad" not in steps:
        return None
    return steps["compass_rad"].to_numpy(np.float64)


def pf1_table(steps: pd.DataFrame, hist: ParticleHistory, track: SmoothedTrack) -> pd.DataFrame:
    """The ``pf1`` output table (see the module docstring)."""
    return pd.DataFrame({
        "step": steps["step"].to_numpy(np.int64),
        "t_ms": steps["t_ms"].to_numpy(np.int64),
        "x_m": track.x.astype(np.float64), "y_m": track.y.astype(np.float64),
        "heading_rad": track.heading.astype(np.float64),
        "recovered": hist.recovered.astype(bool),
        "n_particles": hist.counts().astype(np.int64),
    })


def cloud_table(hist: ParticleHistory, n_snapshots: int, t_ms: np.ndarray | None = None
                ) -> pd.DataFrame:
    """Particles of ``n_snapshots`` evenly spaced generations (the last included)."""
    from pfsurvey.filters.smoothers import prune_mask

    T = hist.n_steps
    n = max(0, min(int(n_snapshots), T))
    t_ms = np.zeros(T, np.int64) if t_ms is None else np.asarray(t_ms, np.int64)
    cols = {"step": [], "t_ms": [], "x_m": [], "y_m": [], "heading_rad": [], "weight": [],
            "survives": []}
    if n:
        mark = prune_mask(hist)
        for t in sorted({int(round(v)) for v in np.linspace(T / n, T, n) - 1}):
            g = hist.generation(max(t, 0))
            cols["step"].append(np.full(g.stop - g.start, max(t, 0), np.int64))
            cols["t_ms"].append(np.full(g.stop - g.start, t_ms[max(t, 0)], np.int64))
            cols["x_m"].append(hist.x[g].astype(np.float64))
            cols["y_m"].append(hist.y[g].astype(np.float64))
            cols["heading_rad"].append(hist.theta[g].astype(np.float64))
            cols["weight"].append(hist.w[g].astype(np.float64))
            cols["survives"].append(mark[g])
    dtypes = {"step": np.int64, "t_ms": np.int64, "survives": bool}
    return pd.DataFrame({k: (np.concatenate(v) if v else np.zeros(0, dtypes.get(k, np.float64)))
                         for k, v in cols.items()})


def parse_smoother_list(text: str) -> list[str]:
    """``"none, fl"`` -> ``["none", "fl"]``; unknown names raise ValueError."""
    from pfsurvey.filters.smoothers import SMOOTHERS

    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in SMOOTHERS]
    if bad:
        raise ValueError(f"pf1.baselines: unknown smoother(s) {bad} (known: {', '.join(SMOOTHERS)})")
    return names


def baselines_table(steps: pd.DataFrame, hist: ParticleHistory, names, floorplan, cfg,
                    rng: np.random.Generator, prefix: str = "pf1") -> pd.DataFrame:
    """One trajectory per smoother in ``names`` on the same history (the ``baselines`` table)."""
    from pfsurvey.filters.smoothers import smooth

    sp = specs_from_config(cfg, 0.75, 0.0, 0.0, None)[4]
    parts = []
    for name in names:
        tr = smooth(name, hist, sp, floorplan, rng)
        parts.append(pd.DataFrame({
            "method": f"{prefix}-{name}", "step": steps["step"].to_numpy(np.int64),
            "t_ms": steps["t_ms"].to_numpy(np.int64), "x_m": tr.x.astype(np.float64),
            "y_m": tr.y.astype(np.float64), "heading_rad": tr.heading.astype(np.float64)}))
    if not parts:
        return pd.DataFrame({"method": pd.Series([], dtype=str),
                             **{c: pd.Series([], dtype=np.int64) for c in ("step", "t_ms")},
                             **{c: pd.Series([], dtype=np.float64)
                                for c in ("x_m", "y_m", "heading_rad")}})
    return pd.concat(parts, ignore_index=True)


def compass_hook(cfg, compass: np.ndarray | None):
    """The per-step `pfsurvey.filters.compass_hook.CompassHook` a PF1/PF2 config asks for
    (``compass_sigma_deg > 0`` and compass headings given), else None."""
    if compass is None or cfg.compass_sigma_deg <= 0 or not np.isfinite(compass).any():
        return None
    from pfsurvey.filters.compass_hook import CompassHook

    return CompassHook(compass, math.radians(cfg.compass_sigma_deg), cfg.compass_outlier_weight)


def run_pf1(steps: pd.DataFrame, floorplan, cfg: PF1Config, rng: np.random.Generator, *,
            step_length_m: float = 0.75, x0: float, y0: float, heading0: float | None = None,
            heading_sigma: float | None = None, compass: np.ndarray | None = None,
            smoother: str | None = None,
            smoother_rng: np.random.Generator | None = None) -> PF1Result:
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
        The start heading's sd when it comes from the compass (see `specs_from_config`).
    compass : (T,) float, rad, optional
        Per-row compass headings (steps table ``compass_rad``) for the per-step compass
        factor (`compass_hook`); used only when ``cfg.compass_sigma_deg > 0``.
    smoother : str, optional
        Overrides ``cfg.smoother``.
    smoother_rng : numpy.random.Generator, optional
        For FFBSi/FFBSm (default: derived from ``rng``).
    """
    from pfsurvey.filters.pf import run_filter
    from pfsurvey.filters.smoothers import smooth

    model, kld, init, rec, sp = specs_from_config(cfg, step_length_m, x0, y0, heading0,
                                                  heading_sigma)
    hist = run_filter(steps["dtheta_rad"].to_numpy(np.float64), floorplan, rng, model=model,
                      kld=kld, init=init, recovery=rec, hook=compass_hook(cfg, compass))
    srng = smoother_rng if smoother_rng is not None else np.random.default_rng(rng.integers(2**63))
    track = smooth(smoother or cfg.smoother, hist, sp, floorplan, srng)
    return PF1Result(hist, track, pf1_table(steps, hist, track))


@stage("pf1", version=STAGE_VERSION, scope="walk", inputs=("ingest", "steps"), config="pf1",
       extra={"check_start": "init_radius_m"},  # a start off the floor fails the walk
       publish=TRAJECTORIES, scores=(Score("pf1", closures=True), Score("baselines", method=None)),
       outputs=("pf1", "pf1_cloud", "baselines"))
def pf1(ctx: StageContext, cfg: PF1Config) -> dict[str, pd.DataFrame]:
    """Run PF1 and the configured smoother on the walk's steps."""
    from pfsurvey.tasks.steps import start_heading

    steps = ctx.read("steps")
    meta = ctx.walk_meta()
    fp = ctx.floorplan()
    h0, h_sd, h_src = start_heading(ctx.read("steps", "heading"))
    res = run_pf1(steps, fp, cfg, ctx.rng(cfg.seed), step_length_m=ctx.config.steps.step_length_m,
                  x0=meta.start_x_m, y0=meta.start_y_m, heading0=h0, heading_sigma=h_sd,
                  compass=step_compass(steps, h_src),
                  smoother_rng=ctx.rng(cfg.seed, salt="smoother"))
    ctx.note("heading_source", h_src)
    n_rec = int(res.history.recovered.sum())
    ctx.note("recoveries", n_rec)
    ctx.note("smoother", cfg.smoother)
    ctx.note("particles_mean", float(res.history.counts().mean()))
    if n_rec:
        steps_rec = np.flatnonzero(res.history.recovered)[:5].tolist()
        ctx.warn(f"particle depletion: re-seeded {n_rec} time(s) (steps {steps_rec}"
                 f"{'...' if n_rec > 5 else ''}); check the floorplan and the start position")
    names = parse_smoother_list(cfg.baselines)
    base = baselines_table(steps, res.history, names, fp, cfg,
                           ctx.rng(cfg.seed, salt="baselines"))
    return {"pf1": res.table,
            "pf1_cloud": cloud_table(res.history, cfg.cloud_snapshots, steps["t_ms"].to_numpy()),
            "baselines": base}
