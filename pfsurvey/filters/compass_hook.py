"""A weak per-step compass weight on the particles' heading (ours, not in the paper).

For candidate particle ``i`` of step ``t`` with heading ``theta_i`` and the step's compass
heading ``c_t`` (`pfsurvey.steps.compass.step_headings`; NaN = no usable reading = factor 1)
the factor is heavy-tailed::

    (1 - eps) exp(-e^2 / 2 sigma^2) + eps,   e = wrap(theta_i - c_t)

so a local anomaly that turns the compass by 90 degrees costs a particle at most a factor
``eps``, while over many steps the compass keeps the cloud's heading from drifting where no
wall constrains it. `HookChain` combines it with `pfsurvey.filters.pf2_hooks.PF2Hook`.
"""

from __future__ import annotations

import math

import numpy as np

from pfsurvey.config.units import in_si
from pfsurvey.filters.model import WeightTerm, as_weight_term

__all__ = ["CompassHook", "HookChain", "compass_hook_from_config"]


class CompassHook(WeightTerm):
    """Per-step compass factor for `pfsurvey.filters.run.run_filter` (a ``StepHook``).

    Parameters
    ----------
    compass : (T,) float, rad
        Compass heading per step-table row in the floor frame; NaN where none.
    sigma_rad : float, rad
        Width of the Gaussian core.
    outlier_weight : float in (0, 1)
        ``eps``: the factor's floor.
    """

    def __init__(
        self,
        compass: np.ndarray,
        sigma_rad: float = math.radians(30.0),
        outlier_weight: float = 0.5,
    ):
        self.compass = np.asarray(compass, np.float64)
        self.inv2s2 = 0.5 / sigma_rad**2
        self.eps = float(outlier_weight)

    def active(self, t: int) -> bool:
        return 0 < t < self.compass.size and bool(np.isfinite(self.compass[t]))

    def weight(self, t: int, parent, x0, y0, x, y, theta) -> np.ndarray:
        th = np.asarray(theta, np.float64)
        if not self.active(t):
            return np.ones(th.size)
        e = (th - self.compass[t] + np.pi) % (2.0 * np.pi) - np.pi
        return (1.0 - self.eps) * np.exp(-e * e * self.inv2s2) + self.eps


def compass_hook_from_config(cfg, compass: np.ndarray | None) -> CompassHook | None:
    """The `CompassHook` a ``[pf1]`` / ``[pf2]`` section asks for (``compass_sigma_deg > 0``
    and compass headings given), else None.

    Parameters
    ----------
    cfg : pfsurvey.config.FilterConfig
        ``compass_sigma_deg``, ``compass_outlier_weight``.
    compass : (T,) float, rad, or None
        Per-row compass headings (`pfsurvey.steps.heading.step_compass`).
    """
    if compass is None or cfg.compass_sigma_deg <= 0 or not np.isfinite(compass).any():
        return None
    return CompassHook(compass, in_si(cfg)["compass_sigma_rad"], cfg.compass_outlier_weight)


class HookChain(WeightTerm):
    """Several step hooks as one: weights multiply, every hook sees every generation."""

    def __init__(self, *hooks):
        self.hooks: list[WeightTerm] = [h for h in map(as_weight_term, hooks) if h is not None]

    def bind_history(self, hist) -> None:
        for h in self.hooks:
            h.bind_history(hist)

    def accept(self, t, parent, x, y, theta) -> None:
        for h in self.hooks:
            h.accept(t, parent, x, y, theta)

    def active(self, t: int) -> bool:
        return any(h.active(t) for h in self.hooks)

    def reseed(self, t: int) -> tuple[float, float, float] | None:
        """The first of the hooks' ``reseed(t)`` that is not None (see
        `pfsurvey.filters.run.run_filter`)."""
        for h in self.hooks:
            c = h.reseed(t) if h.active(t) else None
            if c is not None:
                return c
        return None

    def weight(self, t, parent, x0, y0, x, y, theta) -> np.ndarray:
        w = None
        for h in self.hooks:
            if h.active(t):
                hw = np.asarray(h.weight(t, parent, x0, y0, x, y, theta), np.float64)
                w = hw if w is None else w * hw
        return np.ones(np.asarray(x).size) if w is None else w
