"""The filter's weight terms: one base class, `WeightTerm`, for every extra per-step weight.

A term is the ``G_t`` of a Feynman-Kac model (particles' ``FeynmanKac.logG``) as a
multiplicative factor: the filter multiplies it into the weights of generation ``t``'s
candidates after the wall test (`pfsurvey.filters.run.run_filter`). PF2's straight lines and
closures (`pfsurvey.filters.pf2_hooks.PF2Hook`), check-ins
(`pfsurvey.filters.checkin_hook.CheckinHook`), the compass
(`pfsurvey.filters.compass_hook.CompassHook`) and several of them at once
(`pfsurvey.filters.compass_hook.HookChain`) are terms. Only `WeightTerm.weight` must be
written; the optional abilities are methods with a neutral default, so the filter calls them
on every term instead of asking whether they exist.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["WeightTerm", "as_weight_term"]


class WeightTerm(ABC):
    """An extra per-step weight of the filter (a ``StepHook``).

    ``weight`` is called on the candidates of generation ``t`` and returns non-negative
    multipliers (0 kills a candidate); ``parent`` indexes the previous generation, ``x0,
    y0`` are the parents' positions. The arrays a method is given are only valid during the
    call (the filter reuses its buffers): keep copies.
    """

    @abstractmethod
    def weight(
        self,
        t: int,
        parent: np.ndarray,
        x0: np.ndarray,
        y0: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        theta: np.ndarray,
    ) -> np.ndarray:
        """(m,) float64 multipliers for the m candidates of step ``t`` (m, m, rad inputs,
        each (m,)); called only on the steps where `active` is True."""

    def accept(
        self, t: int, parent: np.ndarray, x: np.ndarray, y: np.ndarray, theta: np.ndarray
    ) -> None:
        """See the kept generation ``t`` ((n,) arrays: parents, m, m, rad), once per step,
        to carry state to the next one. Default: nothing."""
        return None

    def active(self, t: int) -> bool:
        """Does step ``t`` carry this weight? The filter weighs 1 where not (and may then
        take its fused move-test-count kernel). Default: every step."""
        return True

    def bind_history(self, hist) -> None:
        """Called before generation 0 with the history under construction
        (``hist.parents_and_offsets()``: global parents and offsets of the kept generations;
        with path storage also ``hist.node_positions()``). Default: nothing."""
        return None

    def reseed(self, t: int) -> tuple[float, float, float] | None:
        """``(x, y, radius_m)`` (m) to re-seed generation ``t`` around instead of drawing it
        (asked on the steps the term is active), or None. Default: never."""
        return None


def as_weight_term(hook) -> WeightTerm | None:
    """``hook`` itself when it is a `WeightTerm` (or None); a TypeError otherwise."""
    if hook is None or isinstance(hook, WeightTerm):
        return hook
    raise TypeError(
        f"a filter hook must subclass pfsurvey.filters.model.WeightTerm, not {type(hook).__name__}"
    )
