"""Stage ``pf2``: the final particle filter with straight-line and loop-closure weights.

Paper "PF2": PF1's filter with KLD bins ``bin_xy_m`` x ``bin_xy_m`` x ``bin_theta_deg``
(0.5 m x 0.5 m x 1 deg, n_min = 16433) and, per step, weight 0 for a wall crossing, the
straight-line weight (half-normal, ``sigma_alpha_deg``, of the acute angle between the move
and the room/area wall closest to parallel) and the loop-closure weight (half-normal,
``sigma_d_m``, of the distance between the particle and its own ancestor at the closure's
earlier step); see `pfsurvey.filters.pf2_hooks`. The trajectory is the pruning smoother's
(``smoother``); it is the published trajectory.

A walk without a magnetometer has no ``closures`` artefact (the stage is skipped): PF2 then
runs without closures and warns.

Output tables:

``pf2``
    As ``pf1``: step, t_ms, x_m, y_m, heading_rad, recovered, n_particles.
``pf2_cloud``
    As ``pf1_cloud``: the particles of ``cloud_snapshots`` evenly spaced steps.
``ablations``
    method, step, t_ms, x_m, y_m, heading_rad: one trajectory per name in ``ablations``
    (``pf2-noclosures``, ``pf2-nostraight``), each a full extra PF2 run with that constraint
    off (same seed). Empty by default: each costs as much as PF2 itself and the pipeline
    runs nightly over many walks; the benchmarks turn them on
    (``--set pf2.ablations="noclosures,nostraight"``).

Step length (ours, ``step_length``): ``"pf1"`` moves the particles by the walk's own stride,
the mean step of PF1's trajectory (`walk_step_length`; walks of at least
``step_length_min_steps`` steps; shorter ones take Weinberg's stride from the steps stage's
``stride`` table when ``steps.weinberg_k > 0``, else the fixed length), instead of the fixed
``steps.step_length_m`` (``"fixed"``, the paper); the noise stays ``sigma_l_frac`` times it.

Check-ins (ours, issue 22): when ingest has a ``checkins`` table (the walk's
checkins.parquet) and ``use_checkins``, each check-in weighs the particles at the step nearest
its time (`pfsurvey.filters.checkin_hook`); a tap far from every particle re-seeds the cloud
around it, with a warning. On a floor without walls (`pfsurvey.floorplan.model.wall_free`,
import-gsd ``--no-floorplan``) the taps are the only position information, and the particles
move by a model the taps can calibrate (``checkin_wallfree_*``: own strides, less length
noise, more heading noise; `pfsurvey.filters.specs.checkin_specs`). Without check-ins PF2
runs exactly as before.

Manifest notes: recoveries, closures (closure rows used), closure_steps and straight_steps
(steps weighted), particles_mean, step_length_m; with check-ins also checkins, checkin_steps,
checkin_stride_sd_frac and checkins_far (the taps that re-seeded the cloud: index, t_ms,
distance_m).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from pfsurvey.config import CHOICES, PF2Config
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import TRAJECTORIES, Role, Score, Table, stage

if TYPE_CHECKING:
    from pfsurvey.filters.checkin_hook import CheckinHook
    from pfsurvey.filters.history import ParticleHistory
    from pfsurvey.filters.pf2_hooks import PF2Hook
    from pfsurvey.filters.smoothers import SmoothedTrack

__all__ = [
    "pf2",
    "run_pf2",
    "PF2Result",
    "parse_ablations",
    "walk_step_length",
    "wallfree_model",
    "ABLATIONS",
    "STEP_LENGTHS",
    "STAGE_VERSION",
]

STAGE_VERSION = 8  # 6: check-ins weighed (walks without them: unchanged); 7: "lineage", 16433;
# 8: check-ins on a wall-free floor: the checkin_wallfree_* motion model

#: pf2.step_length choices (checked by `pfsurvey.config.load_config`)
STEP_LENGTHS = CHOICES[("pf2", "step_length")]

#: ablation name -> the config switches it turns off
ABLATIONS: dict[str, dict[str, Any]] = {
    "noclosures": {"use_closures": False},
    "nostraight": {"use_straight": False},
}


@dataclass
class PF2Result:
    """What `run_pf2` returns."""

    history: ParticleHistory | None  # None once the stage has freed it
    track: SmoothedTrack
    table: pd.DataFrame
    hook: PF2Hook
    checkins: CheckinHook | None = None


def _checkin_notes(ctx: StageContext, hook, checkins, steps, cfg: PF2Config) -> None:
    """The manifest notes of a walk's check-ins: how many were weighed, and a warning for
    each that lay too far from every particle and re-seeded the cloud around it."""
    ctx.note("checkins", int(len(checkins)))
    ctx.note("checkin_steps", int(hook.n_weighted))
    ctx.note("checkin_stride_sd_frac", float(cfg.checkin_stride_sd_frac))
    far = [
        {"checkin": k, "t_ms": int(checkins["t_ms"].iloc[k]), "distance_m": round(d, 2)}
        for k, d in hook.far
    ]
    ctx.note("checkins_far", far)
    for f in far:
        ctx.warn(
            f"check-in {f['checkin']} (t_ms {f['t_ms']}) lay {f['distance_m']} m from every"
            f" particle (over {cfg.checkin_outlier_sigmas:g} sigma): PF2 re-seeded its cloud"
            " around the tap; check the tap and the floorplan"
        )


def parse_ablations(text: str) -> list[str]:
    """``"noclosures, nostraight"`` -> list of names; unknown names raise ValueError."""
    names = [n.strip() for n in str(text).split(",") if n.strip()]
    bad = [n for n in names if n not in ABLATIONS]
    if bad:
        raise ValueError(
            f"pf2.ablations: unknown ablation(s) {bad} (known: {', '.join(ABLATIONS)})"
        )
    return names


def walk_step_length(track: pd.DataFrame, fixed_m: float, min_steps: int = 200) -> float:
    """The walk's stride (m) as PF1 recovered it: the mean distance between consecutive rows
    of its trajectory, clipped to ``[0.5, 1.5] * fixed_m``; ``fixed_m`` for a trajectory of
    fewer than ``min_steps`` rows or with non-finite positions.

    Parameters
    ----------
    track : DataFrame with x_m, y_m (one row per step, in order), e.g. the ``pf1`` table
    fixed_m : float, m
        The configured step length (``steps.step_length_m``).
    min_steps : int

    Examples
    --------
    >>> walk_step_length(pd.DataFrame({"x_m": np.arange(300) * 0.65, "y_m": 0.0}), 0.75)
    0.65
    """
    x = track["x_m"].to_numpy(np.float64)
    y = track["y_m"].to_numpy(np.float64)
    if x.size < max(int(min_steps), 2) or not (np.isfinite(x).all() and np.isfinite(y).all()):
        return float(fixed_m)
    mean = float(np.hypot(np.diff(x), np.diff(y)).mean())
    return round(float(np.clip(mean, 0.5 * fixed_m, 1.5 * fixed_m)), 6)


def run_pf2(
    steps: pd.DataFrame,
    floorplan,
    cfg: PF2Config,
    rng: np.random.Generator,
    *,
    straight: np.ndarray | None = None,
    closures: pd.DataFrame | None = None,
    step_length_m: float = 0.75,
    x0: float,
    y0: float,
    heading0: float | None = None,
    heading_sigma: float | None = None,
    compass: np.ndarray | None = None,
    history: str | None = None,
    checkins: pd.DataFrame | None = None,
) -> PF2Result:
    """PF2 on a step table, without the pipeline.

    Parameters
    ----------
    steps : DataFrame with step, t_ms, dtheta_rad (row 0 = the start)
    floorplan : Floorplan (``crosses``, ``contains``, ``parallel_angle``)
    cfg : PF2Config
        ``use_straight`` / ``use_closures`` switch the constraints off.
    rng : numpy.random.Generator
    straight : (T,) bool, optional
        Straight-line steps in step-table row order (the ``straight`` table's column).
    closures : DataFrame with step, partner_step, optional
        The ``closures`` table (step = the later step, weighed; partner_step the earlier).
    step_length_m : float, m
    x0, y0 : float, m
    heading0 : float or None, rad
    heading_sigma : float or None, rad
        The start heading's sd when it comes from the compass
        (`pfsurvey.filters.specs.filter_specs`).
    compass : (T,) float, rad, optional
        Per-row compass headings for the per-step compass factor
        (`pfsurvey.filters.compass_hook.compass_hook_from_config`).
    history : {"full", "paths"}, optional
        What the filter keeps (`pfsurvey.filters.run.run_filter`): ``"paths"`` (path
        storage, memory about ``T + C N log N``) is enough for the pruning smoother, the
        closure term and the ``cloud_snapshots`` generations; the other smoothers need
        ``"full"`` (every generation, ``T N``). None (default): as the stage,
        `pfsurvey.filters.paths.history_mode` of ``cfg.smoother``.
    checkins : DataFrame with t_ms, x_m, y_m, sigma_m, optional
        Surveyor check-ins (`pfsurvey.io.checkins`), weighed when ``cfg.use_checkins``
        (`checkin_hook`); the particles then carry their own stride
        (``checkin_stride_sd_frac``). None or empty: PF2 exactly as without.

    The smoother (``cfg.smoother``) runs with the default
    `pfsurvey.filters.specs.SmootherParams` on ``rng``, after the filter.
    """
    from pfsurvey.filters.compass_hook import HookChain, compass_hook_from_config
    from pfsurvey.filters.paths import history_mode
    from pfsurvey.filters.pf2_hooks import PF2Hook, closure_partners
    from pfsurvey.filters.run import run_filter
    from pfsurvey.filters.smoothers import smooth
    from pfsurvey.filters.specs import SmootherParams, checkin_specs, filter_specs
    from pfsurvey.filters.tables import snapshot_steps, track_table

    specs = filter_specs(cfg, step_length_m, x0, y0, heading0, heading_sigma)
    if history is None:
        history = history_mode([cfg.smoother])
    T = len(steps)
    rows = {int(s): i for i, s in enumerate(steps["step"].to_numpy(np.int64))}
    partners = None
    if cfg.use_closures and closures is not None and len(closures):
        # closure steps are step ids; the filter counts table rows
        st = np.array([rows.get(int(s), -1) for s in closures["step"]], np.int64)
        ps = np.array([rows.get(int(s), -1) for s in closures["partner_step"]], np.int64)
        ok = (st >= 0) & (ps >= 0)
        partners = closure_partners(st[ok], ps[ok], T)
    s_mask = None
    if cfg.use_straight and straight is not None:
        s_mask = np.asarray(straight, bool)
        if s_mask.size != T:
            raise ValueError(f"straight mask has {s_mask.size} rows, the step table {T}")
    hook = PF2Hook.from_config(cfg, floorplan, s_mask, partners)
    ch = compass_hook_from_config(cfg, compass)
    ck = checkin_hook(cfg, steps, checkins, step_length_m)
    if ck is not None:
        specs = checkin_specs(cfg, specs, wallfree_model(cfg, floorplan, steps, checkins))
    extra = [h for h in (ch, ck) if h is not None]
    hist = run_filter(
        steps["dtheta_rad"].to_numpy(np.float64),
        floorplan,
        rng,
        **specs.kwargs(),
        hook=HookChain(hook, *extra) if extra else hook,
        store_dtype=np.float32 if cfg.store_float32 else np.float64,
        history=history,
        snapshots=snapshot_steps(T, cfg.cloud_snapshots),
    )
    track = smooth(cfg.smoother, hist, SmootherParams(), floorplan, rng)
    return PF2Result(hist, track, track_table(steps, hist, track), hook, ck)


def wallfree_model(cfg: PF2Config, floorplan, steps: pd.DataFrame, checkins) -> bool:
    """Does a walk with check-ins move by the ``checkin_wallfree_*`` model? On a wall-free
    floor (`pfsurvey.floorplan.model.wall_free`) whose taps come on average at most
    ``checkin_wallfree_max_interval_s`` apart (the start included,
    `pfsurvey.filters.checkin_hook.mean_tap_interval_s`): the own strides and the wider
    heading noise need taps often enough to keep them calibrated (IPIN 2023: every second
    or fourth tap, 18 / 40 s apart, gained; an end tap alone, ~100 s, lost)."""
    from pfsurvey.filters.checkin_hook import mean_tap_interval_s
    from pfsurvey.floorplan.model import wall_free

    if checkins is None or not len(checkins) or not len(steps):
        return False
    gap = mean_tap_interval_s(float(steps["t_ms"].iloc[0]), checkins["t_ms"].to_numpy(np.float64))
    return gap <= cfg.checkin_wallfree_max_interval_s and wall_free(floorplan)


def checkin_hook(
    cfg: PF2Config, steps: pd.DataFrame, checkins: pd.DataFrame | None, step_length_m: float
) -> CheckinHook | None:
    """The `pfsurvey.filters.checkin_hook.CheckinHook` of a walk's check-ins (None without
    any, with ``use_checkins`` off, or on a step table of under 3 rows).

    Parameters
    ----------
    cfg : PF2Config
        ``use_checkins``, ``checkin_sigma_m`` (> 0 overrides the file's sigma_m),
        ``checkin_time_sigma_s`` (the tap time's sd: the sigma grows by the walking speed,
        the step length over the median step period, times it, in quadrature),
        ``checkin_outlier_sigmas``, ``recovery_radius_m`` (the re-seeding disc),
        ``sigma_l_frac``.
    steps : DataFrame with t_ms (row 0 = the start)
    checkins : DataFrame with t_ms, x_m, y_m, sigma_m, or None
    step_length_m : float, m
    """
    from pfsurvey.filters.checkin_hook import CheckinHook, checkin_rows, checkin_rows_lead

    if not cfg.use_checkins or checkins is None or not len(checkins) or len(steps) < 3:
        return None
    st, ct = steps["t_ms"].to_numpy(np.float64), checkins["t_ms"].to_numpy(np.float64)
    if cfg.checkin_interpolate:
        rows, lead = checkin_rows_lead(st, ct)
    else:
        rows, lead = checkin_rows(st, ct), None
    sigma = checkins["sigma_m"].to_numpy(np.float64)
    if cfg.checkin_sigma_m > 0:
        sigma = np.full(sigma.size, float(cfg.checkin_sigma_m))
    if cfg.checkin_time_sigma_s > 0:  # a tap a second off is a walking second off
        dt = np.diff(steps["t_ms"].to_numpy(np.float64)[1:]) / 1000.0
        period = float(np.median(dt)) if dt.size and np.median(dt) > 0 else 0.5
        speed = step_length_m / max(period, 0.2)
        sigma = np.hypot(sigma, speed * cfg.checkin_time_sigma_s)
    # the farthest one step moves a particle: the longest own stride plus 4 sd of noise
    reach = 1.5 * step_length_m + 4.0 * cfg.sigma_l_frac * step_length_m
    return CheckinHook(
        rows,
        checkins["x_m"].to_numpy(np.float64),
        checkins["y_m"].to_numpy(np.float64),
        sigma,
        reach_m=reach,
        outlier_sigmas=cfg.checkin_outlier_sigmas,
        reseed_radius_m=cfg.recovery_radius_m,
        lead=lead,
    )


@stage(
    "pf2",
    version=STAGE_VERSION,
    scope="walk",
    inputs=("ingest", "steps", "pf1", "straight", "?closures"),
    config="pf2",
    publish=TRAJECTORIES,
    scores=(
        Score("pf2", closures=True, label="PF2", color="#d62728"),
        Score("ablations", method=None, methods_from="ablations"),
    ),
    outputs=(
        Table(
            "pf2",
            Role.TRAJECTORY,
            ("step", "t_ms", "x_m", "y_m", "heading_rad"),
            units={"step": ""},
            doc="PF2's pose after a step",
        ),
        Table(
            "pf2_cloud",
            Role.CLOUD,
            ("step", "t_ms", "x_m", "y_m", "survives"),
            units={"step": "", "survives": ""},
            doc="a particle at a snapshot step",
        ),
        Table(
            "ablations",
            Role.VARIANTS,
            ("method", "step", "t_ms", "x_m", "y_m"),
            units={"method": "", "step": ""},
            doc="an ablation's pose after a step",
        ),
    ),
)
def pf2(ctx: StageContext, cfg: PF2Config) -> dict[str, pd.DataFrame]:
    """Run PF2 (and the configured ablations) on the walk's steps."""
    from pfsurvey.filters.paths import history_mode
    from pfsurvey.filters.recovery import depletion_warning
    from pfsurvey.filters.tables import cloud_table, empty_method_table, method_table
    from pfsurvey.steps.heading import start_heading, step_compass

    names = parse_ablations(cfg.ablations)
    if cfg.step_length not in STEP_LENGTHS:
        raise ValueError(
            f"pf2.step_length: {cfg.step_length!r} is not one of {', '.join(STEP_LENGTHS)}"
        )
    steps = ctx.read("steps")
    st = ctx.read("straight")
    straight = (
        steps[["step"]]
        .merge(st[["step", "straight"]], on="step", how="left")["straight"]
        .fillna(False)
        .to_numpy(bool)
    )
    closures = None
    if ctx.has("closures"):
        closures = ctx.read("closures")
    elif cfg.use_closures:
        ctx.warn("no closures artefact (no magnetometer?): PF2 runs without loop closures")
    meta = ctx.walk_meta()
    fp = ctx.floorplan()
    checkins = None
    if cfg.use_checkins and ctx.path("ingest", "checkins").exists():
        checkins = ctx.read("ingest", "checkins")
    length = ctx.config.steps.step_length_m
    if cfg.step_length == "pf1":
        fixed = length
        length = walk_step_length(ctx.read("pf1"), length, cfg.step_length_min_steps)
        if len(steps) < max(cfg.step_length_min_steps, 2) and ctx.path("steps", "stride").exists():
            w = float(ctx.read("steps", "stride")["weinberg_m"].iloc[0])
            if np.isfinite(w):  # a short walk: Weinberg's stride (steps.weinberg_k)
                length = round(float(np.clip(w, 0.5 * fixed, 1.5 * fixed)), 6)
                ctx.note("step_length_source", "weinberg")
    ctx.note("step_length_m", length)
    h0, h_sd, h_src = start_heading(ctx.read("steps", "heading"))
    ctx.note("heading_source", h_src)
    kw = dict(
        straight=straight,
        closures=closures,
        step_length_m=length,
        x0=meta.start_x_m,
        y0=meta.start_y_m,
        heading0=h0,
        heading_sigma=h_sd,
        compass=step_compass(steps, h_src),
        history=history_mode([cfg.smoother]),
        checkins=checkins,
    )
    res = run_pf2(steps, fp, cfg, ctx.rng(cfg.seed), **kw)
    if res.history is None:
        raise RuntimeError("run_pf2 returned no particle history")
    ctx.note("recoveries", int(res.history.recovered.sum()))
    ctx.note("closures", 0 if closures is None else int(len(closures)))
    ctx.note("closure_steps", int(res.hook.n_closure_steps))
    ctx.note("straight_steps", int(res.hook.n_straight_steps))
    ctx.note("particles_mean", float(res.history.counts().mean()))
    if res.checkins is not None:
        _checkin_notes(ctx, res.checkins, checkins, steps, cfg)
    warning = depletion_warning(
        res.history.recovered, "the floorplan, the start position and the loop closures"
    )
    if warning:
        ctx.warn(warning)
    cloud = cloud_table(res.history, cfg.cloud_snapshots, steps["t_ms"].to_numpy())
    res.history = None  # PF2's history is large: free it before any ablation runs
    parts = []
    for name in names:
        # same seed as the main run: the ablation differs by its switch only
        ab = run_pf2(steps, fp, replace(cfg, **ABLATIONS[name]), ctx.rng(cfg.seed), **kw)
        parts.append(method_table(steps, ab.track, f"pf2-{name}"))
        del ab
    ablations = pd.concat(parts, ignore_index=True) if parts else empty_method_table()
    return {"pf2": res.table, "pf2_cloud": cloud, "ablations": ablations}
