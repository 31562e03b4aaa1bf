"""Particle filter core shared by PF1 and PF2: KLD-sampling, the step model, the ancestor
tree and the smoothers.

- `pfsurvey.filters.kld`: ``kld_n_req``, ``kld_n_min`` (named n_min rules), the sequential
  KLD stopping rule;
- `pfsurvey.filters.pf`: ``run_filter`` (wall-constrained, optional per-step ``StepHook``
  for PF2's straight-line and loop-closure weights), ``ParticleHistory``;
- `pfsurvey.filters.smoothers`: ``smooth(name, ...)`` with none, pruning, fl, ffbsi, ffbsm.
"""

from pfsurvey.filters.kld import kld_n_min, kld_n_req
from pfsurvey.filters.pf import (AncestorPositions, InitSpec, KLDParams, ParticleHistory,
                                 RecoverySpec, StepHook, StepModel, run_filter)
from pfsurvey.filters.smoothers import SMOOTHERS, SmoothedTrack, SmootherParams, smooth

__all__ = ["kld_n_req", "kld_n_min", "AncestorPositions", "InitSpec", "KLDParams", "ParticleHistory", "RecoverySpec",
           "StepHook", "StepModel", "run_filter", "SMOOTHERS", "SmoothedTrack", "SmootherParams",
           "smooth"]
