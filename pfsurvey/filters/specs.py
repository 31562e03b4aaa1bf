"""What a filter run is given: its parameters, as plain frozen dataclasses.

The step model, KLD, start, recovery and smoother parameters, the hook type
(`pfsurvey.filters.model.WeightTerm`), and the builders from a ``[pf1]`` / ``[pf2]`` config
section (`pfsurvey.config.FilterConfig`). The kernels are elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pfsurvey.config.units import in_si
from pfsurvey.filters.kld import kld_n_min
from pfsurvey.filters.model import WeightTerm

if TYPE_CHECKING:
    from pfsurvey.config import FilterConfig, PF1Config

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
    "smoother_params",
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

    step_length_m: float = 0.75
    sigma_l_m: float = 0.375
    sigma_dtheta_rad: float = math.radians(0.5)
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

    bin_xy_m: float = 2.0
    bin_theta_rad: float = math.radians(30.0)
    epsilon: float = 0.0109238
    delta: float = 0.01
    n_min: int = 504
    n_max: int = 100_000
    parent_draw: str = "multinomial"
    resampling: str = "paper"
    ess_threshold: float = 0.5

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
        n_min = kld_n_min(
            cfg.n_min_rule, cfg.bin_theta_deg, cfg.kld_epsilon, cfg.kld_delta, cfg.n_min
        )
        return cls(
            cfg.bin_xy_m,
            in_si(cfg)["bin_theta_rad"],
            cfg.kld_epsilon,
            cfg.kld_delta,
            n_min,
            cfg.n_max,
            cfg.parent_draw,
            cfg.resampling,
            cfg.ess_threshold,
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
    radius_m: float = 1.0
    heading_rad: float | None = None
    heading_sigma_rad: float = math.radians(10.0)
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

    radius_m: float = 3.0
    noise_factor: float = 3.0
    heading_sigma_rad: float = math.radians(30.0)
    draw_factor: int = 50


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

    fl_lag_steps: int = 20
    ffbsi_trajectories: int = 100
    ffbsm_max_particles: int = 2000
    ffbs_sigma_reg_rad: float = math.radians(5.0)
    max_redraws: int = 20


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


def smoother_params(cfg: PF1Config) -> SmootherParams:
    """`SmootherParams` from the ``[pf1]`` section's smoother keys (``[pf2]`` has none: its
    smoother runs with ``SmootherParams()``)."""
    return SmootherParams(
        cfg.fl_lag_steps,
        cfg.ffbsi_trajectories,
        cfg.ffbsm_max_particles,
        in_si(cfg)["ffbs_sigma_reg_rad"],
    )
