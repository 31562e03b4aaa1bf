"""What a filter run is given: its parameters, as plain frozen dataclasses.

The step model, KLD, start, recovery and smoother parameters, the hook type
(`pfsurvey.filters.model.WeightTerm`), and the builders from a ``[pf1]`` / ``[pf2]`` config
section (`pfsurvey.config.FilterConfig`): the one place where a section's keys become a
run's parameters, in the units the kernels take (`pfsurvey.config.units.in_si`). The kernels
are elsewhere.

The dataclasses' defaults, for callers that build a spec directly (tests, benchmarks), are
not numbers of their own: they are what the builders give for the declared ``[pf1]`` and
``[steps]`` defaults (tests/test_config_declared.py checks that they stay so).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from pfsurvey.config.filter_sections import PF1Config
from pfsurvey.config.sections import StepsConfig
from pfsurvey.config.units import in_si
from pfsurvey.filters.kld import kld_n_min
from pfsurvey.filters.model import WeightTerm

if TYPE_CHECKING:
    from pfsurvey.config import FilterConfig, PF2Config


def resolved_n_min(cfg: FilterConfig) -> int:
    """A section's n_min as its ``n_min_rule`` resolves it (`kld_n_min`)."""
    return kld_n_min(cfg.n_min_rule, cfg.bin_theta_deg, cfg.kld_epsilon, cfg.kld_delta, cfg.n_min)


#: the declared ``[pf1]`` defaults, in the kernels' units: the dataclasses' defaults
_PF1: dict[str, Any] = {**in_si(PF1Config()), "n_min": resolved_n_min(PF1Config())}
#: the declared ``[steps]`` step length, m
_STEP_M = StepsConfig().step_length_m

#: `KLDParams.parent_draw` values (the config's rule lists the same names)
PARENT_DRAWS = ("multinomial", "stratified")
#: `KLDParams.resampling` values (`pfsurvey.filters.lineage`)
RESAMPLINGS = ("paper", "lineage")

__all__ = [
    "StepModel",
    "KLDParams",
    "InitSpec",
    "RecoverySpec",
    "SmootherParams",
    "StepHook",
    "FilterSpecs",
    "filter_specs",
    "checkin_specs",
    "smoother_params",
    "resolved_n_min",
]


@dataclass(frozen=True)
class StepModel:
    """Step-event noise model.

    Attributes
    ----------
    step_length_m : float, m
        The fixed step length l.
    sigma_l_m : float, m
        Std of the step length error.
    sigma_dtheta_rad : float, rad
        Std of the per-step heading change error.
    length_sd_m : float, m
        Ours. > 0: every particle carries its own step length, drawn at the start from
        N(step_length_m, length_sd_m^2) (clipped to [0.5, 1.5] x step_length_m) and
        inherited by its descendants; a move is then that length + N(0, sigma_l_m^2).
        0: the paper's model, every move is step_length_m + N(0, sigma_l_m^2).
    length_drift_m : float, m
        Ours. Per-step random-walk std of a particle's own step length (length_sd_m > 0).
    """

    step_length_m: float = _STEP_M
    sigma_l_m: float = _PF1["sigma_l_frac"] * _STEP_M
    sigma_dtheta_rad: float = _PF1["sigma_dtheta_rad"]
    length_sd_m: float = 0.0
    length_drift_m: float = 0.0

    @property
    def own_lengths(self) -> bool:
        """Does every particle carry its own step length?"""
        return self.length_sd_m > 0

    def draw_lengths(self, rng: np.random.Generator, m: int) -> np.ndarray:
        """(m,) fresh per-particle step lengths, m (constant, and no draw, in the paper's
        model)."""
        l0 = self.step_length_m
        if not self.own_lengths:
            return np.full(m, l0)
        return np.clip(l0 + self.length_sd_m * rng.standard_normal(m), 0.5 * l0, 1.5 * l0)


@dataclass(frozen=True)
class KLDParams:
    """KLD-sampling parameters.

    Attributes
    ----------
    bin_xy_m : float, m
    bin_theta_rad : float, rad
    epsilon, delta : float
    n_min : int
        Already resolved (see `kld_n_min` and `from_config`).
    n_max : int
        Hard cap on alive particles per generation.
    parent_draw : {"multinomial", "stratified"}
        How a candidate's parent is drawn from the last generation's weights: independent
        alias draws, or stratified resampling of each batch, shuffled
        (`pfsurvey.filters.resampling.stratified_shuffled`; each draw is still marginally
        the weights' distribution). Read by ``resampling="paper"`` only.
    resampling : {"paper", "lineage"}
        How a generation is formed: ``"paper"``, the paper's KLD loop (every candidate's
        parent drawn from the last generation's weights); ``"lineage"``, every particle
        moves once, survivors keep their child, the dead and the KLD growth are filled by
        systematic resampling, and weights are carried until the effective sample size
        falls below ``ess_threshold`` (`pfsurvey.filters.lineage`).
    ess_threshold : float in [0, 1]
        ``"lineage"``: resample a weighted generation when its ESS is below this share of
        its particle count.
    """

    bin_xy_m: float = _PF1["bin_xy_m"]
    bin_theta_rad: float = _PF1["bin_theta_rad"]
    epsilon: float = _PF1["kld_epsilon"]
    delta: float = _PF1["kld_delta"]
    n_min: int = _PF1["n_min"]
    n_max: int = _PF1["n_max"]
    parent_draw: str = _PF1["parent_draw"]
    resampling: str = _PF1["resampling"]
    ess_threshold: float = _PF1["ess_threshold"]

    def __post_init__(self) -> None:
        if self.parent_draw not in PARENT_DRAWS:
            raise ValueError(
                f"unknown parent_draw {self.parent_draw!r} ({' | '.join(PARENT_DRAWS)})"
            )
        if self.resampling not in RESAMPLINGS:
            raise ValueError(f"unknown resampling {self.resampling!r} ({' | '.join(RESAMPLINGS)})")
        if not 0.0 <= self.ess_threshold <= 1.0:
            raise ValueError(f"ess_threshold {self.ess_threshold} is not in [0, 1]")

    @classmethod
    def from_config(cls, cfg: FilterConfig) -> KLDParams:
        """From a config section's bin_xy_m, bin_theta_deg, kld_epsilon, kld_delta, n_min,
        n_min_rule, n_max, parent_draw, resampling and ess_threshold."""
        si = in_si(cfg)
        return cls(
            si["bin_xy_m"],
            si["bin_theta_rad"],
            si["kld_epsilon"],
            si["kld_delta"],
            resolved_n_min(cfg),
            si["n_max"],
            si["parent_draw"],
            si["resampling"],
            si["ess_threshold"],
        )


@dataclass(frozen=True)
class InitSpec:
    """Initial cloud: a uniform disc around the surveyor's start.

    Attributes
    ----------
    x_m, y_m : float, m
    radius_m : float, m
    heading_rad : float or None
        Start heading; None draws headings uniformly.
    heading_sigma_rad : float, rad
        Gaussian heading spread when the heading is given.
    uniform_share : float in [0, 1)
        With a heading, this share of the samples draws a uniform heading instead (a
        defensive mixture for a heading that may be wrong, as a compass's; 0 = none, and
        then the random stream is that of a plain Gaussian start).

    Samples outside the walkable area, or separated from the start by a wall, are dead.
    """

    x_m: float
    y_m: float
    radius_m: float = _PF1["init_radius_m"]
    heading_rad: float | None = None
    heading_sigma_rad: float = _PF1["init_heading_sigma_rad"]
    uniform_share: float = 0.0


@dataclass(frozen=True)
class RecoverySpec:
    """Depletion recovery (see `pfsurvey.filters.recovery`) and the draw budget.

    Attributes
    ----------
    radius_m : float, m
    noise_factor : float
        Inflation of the step-length noise during re-seeding.
    heading_sigma_rad : float, rad
        Heading noise of the re-seeding step.
    draw_factor : int
        A generation may draw up to ``draw_factor * max(n_min, previous N)`` samples.
    """

    radius_m: float = _PF1["recovery_radius_m"]
    noise_factor: float = _PF1["recovery_noise_factor"]
    heading_sigma_rad: float = _PF1["recovery_noise_factor"] * _PF1["init_heading_sigma_rad"]
    draw_factor: int = 50  # no key: the kernels' draw budget


@dataclass(frozen=True)
class SmootherParams:
    """Parameters of the smoothers (`pfsurvey.filters.smoothers`; only the chosen one's are
    used).

    Attributes
    ----------
    fl_lag_steps : int
    ffbsi_trajectories : int
    ffbsm_max_particles : int
    ffbs_sigma_reg_rad : float, rad
        Direction tolerance of the regularised transition kernel.
    max_redraws : int
        FFBSi rejection rounds for wall-crossing draws.
    """

    fl_lag_steps: int = _PF1["fl_lag_steps"]
    ffbsi_trajectories: int = _PF1["ffbsi_trajectories"]
    ffbsm_max_particles: int = _PF1["ffbsm_max_particles"]
    ffbs_sigma_reg_rad: float = _PF1["ffbs_sigma_reg_rad"]
    max_redraws: int = 20  # no key


#: the hook type `pfsurvey.filters.run.run_filter` takes (the old protocol's name)
StepHook = WeightTerm


@dataclass(frozen=True)
class FilterSpecs:
    """The specs of one filter run, as `filter_specs` builds them from a config section."""

    model: StepModel
    kld: KLDParams
    init: InitSpec
    recovery: RecoverySpec

    def kwargs(self) -> dict[str, Any]:
        """``model``, ``kld``, ``init``, ``recovery`` as keywords of `run_filter`."""
        return {"model": self.model, "kld": self.kld, "init": self.init, "recovery": self.recovery}


def filter_specs(
    cfg: FilterConfig,
    step_length_m: float,
    x0: float,
    y0: float,
    heading0: float | None,
    heading_sigma: float | None = None,
) -> FilterSpecs:
    """The filter's specs from a `pfsurvey.config.FilterConfig` section (PF1Config,
    PF2Config).

    Parameters
    ----------
    cfg : FilterConfig
    step_length_m : float, m
    x0, y0 : float, m
        The surveyor's start.
    heading0 : float or None, rad
        The start heading; None: uniform.
    heading_sigma : float or None, rad
        Marks a start heading from the compass: the start cloud then spreads by it, with
        ``init_uniform_share`` of uniform headings; None (a given heading) uses
        ``init_heading_sigma_deg`` alone.
    """
    si = in_si(cfg)  # the section with its degrees in radians
    # the paper's i.i.d. length noise (StepModel's own-length variant has no config keys)
    model = StepModel(step_length_m, cfg.sigma_l_frac * step_length_m, si["sigma_dtheta_rad"])
    if heading_sigma is None:
        init = InitSpec(x0, y0, cfg.init_radius_m, heading0, si["init_heading_sigma_rad"])
    else:
        init = InitSpec(x0, y0, cfg.init_radius_m, heading0, heading_sigma, cfg.init_uniform_share)
    rec = RecoverySpec(
        cfg.recovery_radius_m,
        cfg.recovery_noise_factor,
        cfg.recovery_noise_factor * si["init_heading_sigma_rad"],
    )
    return FilterSpecs(model, KLDParams.from_config(cfg), init, rec)


def checkin_specs(cfg: PF2Config, specs: FilterSpecs, wall_free: bool = False) -> FilterSpecs:
    """``specs`` for a walk with check-ins (``[pf2]``'s check-in keys): every particle with
    its own stride, ``checkin_stride_sd_frac`` (start spread) and ``checkin_stride_drift_frac``
    (per-step random walk) of the step length; and the start cloud's heading spread widened
    by ``checkin_heading_sigma_factor`` (a tap can only choose a heading the cloud holds).

    ``wall_free`` (a floor without interior walls, `pfsurvey.floorplan.model.wall_free`):
    the taps are the walk's only position information, and the model is one they can
    calibrate: the ``checkin_wallfree_*`` keys (each 0 = as with walls) give the own
    stride's sd and drift, the i.i.d. step length noise (a fraction of l) and the per-step
    heading noise (deg)."""
    lm = specs.model.step_length_m
    sd, drift = cfg.checkin_stride_sd_frac, cfg.checkin_stride_drift_frac
    sigma_l, sigma_dth = specs.model.sigma_l_m, specs.model.sigma_dtheta_rad
    if wall_free:
        if cfg.checkin_wallfree_stride_sd_frac > 0:
            sd, drift = cfg.checkin_wallfree_stride_sd_frac, cfg.checkin_wallfree_stride_drift_frac
        if cfg.checkin_wallfree_sigma_l_frac > 0:
            sigma_l = cfg.checkin_wallfree_sigma_l_frac * lm
        if cfg.checkin_wallfree_sigma_dtheta_deg > 0:
            sigma_dth = in_si(cfg)["checkin_wallfree_sigma_dtheta_rad"]
    model = replace(
        specs.model,
        sigma_l_m=sigma_l,
        sigma_dtheta_rad=sigma_dth,
        length_sd_m=sd * lm,
        length_drift_m=drift * lm,
    )
    init = replace(
        specs.init,
        heading_sigma_rad=specs.init.heading_sigma_rad * cfg.checkin_heading_sigma_factor,
    )
    return replace(specs, model=model, init=init)


def smoother_params(cfg: PF1Config) -> SmootherParams:
    """`SmootherParams` from the ``[pf1]`` section's smoother keys (``[pf2]`` has none: its
    smoother runs with ``SmootherParams()``)."""
    return SmootherParams(
        cfg.fl_lag_steps,
        cfg.ffbsi_trajectories,
        cfg.ffbsm_max_particles,
        in_si(cfg)["ffbs_sigma_reg_rad"],
    )
