"""Wall-constrained particle filter over step events, with KLD resampling and an ancestor tree.

State of a particle: ``(x, y, theta)`` (m, m, rad). A step event ``m_t = (l, dtheta_t)``
moves every particle by (paper "PF1")::

    theta' = theta + dtheta_t + e_theta,   e_theta ~ N(0, sigma_dtheta^2)
    l'     = l + e_l,                      e_l     ~ N(0, sigma_l^2)
    (x', y') = (x, y) + l' (cos theta', sin theta')

A move that crosses a wall gets weight 0; an optional `StepHook` multiplies further
weights in (PF2: straight-line angle, loop-closure distance). Each generation is drawn
by KLD-sampling (`pfsurvey.filters.kld`): ancestors are drawn i.i.d. from the previous
generation's weights, propagated and weighted, and drawing stops as soon as the alive
(non-zero weight) samples number at least ``max(n_min, n_req(k))`` for the ``k`` bins
they occupy. Dead samples are discarded; they count towards the draw budget only.

Row ``t`` of the input (see `pfsurvey.steps.pdr`) is generation ``t``: generation 0 is
the initial cloud at the start, generation ``t >= 1`` the cloud after step ``t``. The
whole history is kept (`ParticleHistory`) with each particle's parent in the previous
generation, so smoothers (`pfsurvey.filters.smoothers`) can walk the ancestor tree; or, with
``history="paths"``, only the ancestral tree of the living particles (path storage,
`pfsurvey.filters.paths`), which is all the pruning smoother needs.

Depletion recovery. When no sample survives within the draw budget
(``draw_factor * max(n_min, previous N)`` draws; a floorplan error or a bad PDR step),
the filter does not fail: it re-seeds generation ``t`` around the last estimate
(`pfsurvey.filters.recovery`), and ``recovered[t]`` is True; the stage reports the count
and flags the rows.

Floorplan protocol: any object with vectorised ``crosses(x0, y0, x1, y1) -> bool`` and
``contains(x, y) -> bool`` (`pfsurvey.floorplan.model.Floorplan`).

This module is the filter's public face; the parts live beside it:

- `pfsurvey.filters.specs`: the specs (`StepModel`, `KLDParams`, `InitSpec`, `RecoverySpec`,
  `SmootherParams`), the `StepHook` protocol, and the builders from a config section;
- `pfsurvey.filters.run`: `run_filter`, the loop over the steps;
- `pfsurvey.filters.sampling`: KLD-sampling of a generation (``resampling="paper"``), the
  start disc;
- `pfsurvey.filters.lineage`: the ``resampling="lineage"`` generation (every particle moves
  once, systematic refills, weights carried until the ESS drops);
- `pfsurvey.filters.kernels`: the numba step (propagate, compact);
- `pfsurvey.filters.resampling`: the resampling schemes, one signature for all;
- `pfsurvey.filters.recovery`: depletion recovery;
- `pfsurvey.filters.buffers`, `pfsurvey.filters.history`: reused buffers, the history;
- `pfsurvey.filters.paths`: path storage (the living particles' genealogy only).
"""

from __future__ import annotations

from pfsurvey.filters.history import ParticleHistory
from pfsurvey.filters.run import run_filter
from pfsurvey.filters.specs import InitSpec, KLDParams, RecoverySpec, StepHook, StepModel

__all__ = [
    "StepModel",
    "KLDParams",
    "InitSpec",
    "RecoverySpec",
    "StepHook",
    "ParticleHistory",
    "run_filter",
]
