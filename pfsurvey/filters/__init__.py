"""Particle filter core shared by PF1 and PF2.

KLD-sampling, the step model, resampling, the ancestor tree and the smoothers.

- `pfsurvey.filters.specs`: the run's specs and `filter_specs` from a ``[pf1]``/``[pf2]``
  section (`pfsurvey.config.FilterConfig`);
- `pfsurvey.filters.pf` (`pfsurvey.filters.run`): ``run_filter`` (wall-constrained, optional
  per-step ``StepHook`` for PF2's straight-line and loop-closure weights),
  ``ParticleHistory``; ``SMC``, the same loop as an iterator (``for state in SMC(...)``);
- `pfsurvey.filters.model`: ``WeightTerm``, the base class of every extra weight;
- `pfsurvey.filters.resampling`: ``resample(weights, n, rng, scheme)`` with multinomial,
  alias, systematic;
- `pfsurvey.filters.kld`: ``kld_n_req``, ``kld_n_min`` (named n_min rules), the sequential
  KLD stopping rule;
- `pfsurvey.filters.smoothers`: ``smooth(name, ...)`` with none, pruning, fl, ffbsi, ffbsm;
- `pfsurvey.filters.tables`: the stages' output tables.
"""

from pfsurvey.filters.kld import kld_n_min, kld_n_req
from pfsurvey.filters.model import WeightTerm
from pfsurvey.filters.pf import (
    InitSpec,
    KLDParams,
    ParticleHistory,
    RecoverySpec,
    StepHook,
    StepModel,
    run_filter,
)
from pfsurvey.filters.resampling import RESAMPLERS, resample
from pfsurvey.filters.run import SMC, FilterState
from pfsurvey.filters.smoothers import SMOOTHERS, SmoothedTrack, SmootherParams, smooth
from pfsurvey.filters.specs import FilterSpecs, filter_specs, smoother_params

__all__ = [
    "kld_n_req",
    "kld_n_min",
    "InitSpec",
    "KLDParams",
    "ParticleHistory",
    "RecoverySpec",
    "StepHook",
    "StepModel",
    "run_filter",
    "SMC",
    "FilterState",
    "WeightTerm",
    "RESAMPLERS",
    "resample",
    "SMOOTHERS",
    "SmoothedTrack",
    "SmootherParams",
    "smooth",
    "FilterSpecs",
    "filter_specs",
    "smoother_params",
]
