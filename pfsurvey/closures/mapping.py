"""Closure step mapping: dense magnetic closures -> PDR loop closures between steps.

Paper "Loop Closure Detection and Validation", step 5. A validated candidate matches
magnetic samples of a later part of the walk (N) to samples of an earlier part (M).
Only step end points are needed: for each step whose end time falls within N's time
span, the matched time on M is found by interpolating the warping path (time on N ->
time on M, linear between matched pairs; pairs sharing one N time are averaged), and
the partner is the step whose end time is nearest to that matched time (ours: an
integer step rather than a fractional one, so PF2 can look up the partner's estimated
position directly). Closures between steps fewer than ``min_sep_steps`` apart are
dropped (ours: trivially close, as in the MSP search).
"""

from __future__ import annotations

import numpy as np

__all__ = ["map_closures"]


def map_closures(
    step_t_ms: np.ndarray, later_t_ms: np.ndarray, earlier_t_ms: np.ndarray, min_sep_steps: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thin one candidate's dense closures to closures between step end points.

    Parameters
    ----------
    step_t_ms : (s,) ms, increasing
        Step end times; position k is step index k.
    later_t_ms, earlier_t_ms : (k,) ms
        The matched pairs of the candidate (warping path), as times on the later part
        (N) and on the earlier part (M).
    min_sep_steps : int
        Smallest accepted ``step - partner_step``.

    Returns
    -------
    step : (c,) int64
        Index of the later step (the one PF2 weighs).
    partner : (c,) int64
        Index of the earlier, matched step.
    matched_t_ms : (c,) float64
        The interpolated time on M matched to each step's end time.

    Examples
    --------
    >>> steps = np.arange(0, 20000, 500.0)             # one step every 0.5 s
    >>> later = np.array([15000., 16000.]); earlier = np.array([2000., 3000.])
    >>> s, p, _ = map_closures(steps, later, earlier)
    >>> s.tolist(), p.tolist()
    ([30, 31, 32], [4, 5, 6])
    """
    st = np.asarray(step_t_ms, dtype=np.float64)
    lt = np.asarray(later_t_ms, dtype=np.float64)
    et = np.asarray(earlier_t_ms, dtype=np.float64)
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    if len(lt) == 0 or len(st) == 0:
        return empty
    xs, inv = np.unique(lt, return_inverse=True)
    ys = np.bincount(inv, weights=et) / np.bincount(inv)
    # the steps ending within the matched times; st increases, so two binary searches
    # find them without scanning the whole walk (the cost stays with the candidate)
    sel = np.arange(
        np.searchsorted(st, xs[0], side="left"), np.searchsorted(st, xs[-1], side="right")
    )
    if len(sel) == 0:
        return empty
    matched = np.interp(st[sel], xs, ys)
    k = np.clip(np.searchsorted(st, matched), 1, len(st) - 1)
    partner = np.where(np.abs(st[k - 1] - matched) <= np.abs(st[k] - matched), k - 1, k)
    if len(st) == 1:
        partner = np.zeros_like(sel)
    keep = sel - partner >= max(int(min_sep_steps), 1)
    return sel[keep].astype(np.int64), partner[keep].astype(np.int64), matched[keep]
