"""Surveyor check-ins as PF2 weights (ours, issue 22; not in the paper).

A check-in is a tapped position ``(x_k, y_k)`` with its uncertainty ``sigma_k`` at time
``t_k`` (`pfsurvey.io.checkins`). `checkin_rows` puts it on the step-table row nearest in
time, at most the second-to-last: the weight must reach a resampling, since the pruning
smoother follows the lineages the resampling keeps (a weight on the last generation only
moves that generation's mean). At that row candidate ``i`` at ``(x_i, y_i)`` gets::

    exp(-d_i^2 / 2 sigma_k^2),   d_i = |(x_i, y_i) - (x_k, y_k)|

The weight selects the lineages whose whole state agrees with the tap: their heading (a
particle's theta carries the walk's heading offset) and, with per-particle step lengths
(`pfsurvey.filters.specs.StepModel.own_lengths`, which the pf2 stage turns on for a walk
with check-ins when ``pf2.checkin_stride_sd_frac > 0``), their stride; both persist after
the tap, so a tap corrects the walk until the next one, and a single end tap the whole walk
back to the start (the smoother's path is the surviving lineages').

Numbers. The log weight is shifted by ``ref^2 / 2 sigma^2``, ``ref`` the least distance the
candidates can have (the previous generation's nearest particle, less one step's reach),
so the factors of every batch of a step share one scale and a tap a few sigma from the
cloud does not underflow; it is floored at `pfsurvey.filters.pf2_hooks.LOG_FLOOR`.

A tap far from every particle. When ``ref > outlier_sigmas * sigma_k`` no particle can be
near the tap; weighing would leave a handful of tail particles (or none). `reseed` then
tells `pfsurvey.filters.run.run_filter` to re-seed the generation around the tap
(`pfsurvey.filters.recovery.recover` with the tap as the centre; the tap's weight still
applies), and the step counts as a recovery; `far` lists those check-ins for the stage's
notes. A tapped position is an observation of the walker; a cloud that far from it has
lost the walk (or the tap is wrong, which the report's residuals show).
"""

from __future__ import annotations

import numpy as np

from pfsurvey.filters.model import WeightTerm
from pfsurvey.filters.pf2_hooks import LOG_FLOOR

__all__ = ["CheckinHook", "checkin_rows", "checkin_rows_lead", "mean_tap_interval_s"]


def checkin_rows(step_t_ms: np.ndarray, checkin_t_ms: np.ndarray) -> np.ndarray:
    """The step-table row each check-in is weighed at: the nearest in time, clipped to
    ``1 .. T - 2``; -1 for all when the table has fewer than 3 rows.

    Parameters
    ----------
    step_t_ms : (T,) int or float, ms, non-decreasing
        The step table's times (row 0 = the start).
    checkin_t_ms : (K,) int or float, ms

    Returns
    -------
    (K,) int64

    Examples
    --------
    >>> checkin_rows(np.array([0, 500, 1000, 1500, 2000]), np.array([480, 1900, 9999]))
    array([1, 3, 3])
    """
    t = np.asarray(step_t_ms, np.float64)
    c = np.asarray(checkin_t_ms, np.float64)
    if t.size < 3:
        return np.full(c.size, -1, np.int64)
    j = np.clip(np.searchsorted(t, c), 1, t.size - 1)
    nearer_left = np.abs(c - t[j - 1]) <= np.abs(t[j] - c)
    row = np.where(nearer_left, j - 1, j)
    return np.clip(row, 1, t.size - 2).astype(np.int64)


def checkin_rows_lead(
    step_t_ms: np.ndarray, checkin_t_ms: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The row each check-in is weighed at and where in that row's move the tap falls.

    The row is the first at or after the tap's time, clipped to ``1 .. T - 2``; ``lead`` is
    the tap's time from that row's, in units of the row's step interval, clipped to
    ``[-1, 2]``: in ``(-1, 0]`` the tap lies between the previous row's position and this
    row's (the candidate's position is interpolated along its move), above 0 only for a tap
    after row ``T - 2`` (extrapolated along the move).

    Returns
    -------
    rows : (K,) int64, -1 for all when the table has fewer than 3 rows
    lead : (K,) float64

    Examples
    --------
    >>> r, f = checkin_rows_lead(np.array([0, 500, 1000, 1500, 2000]), np.array([750, 1900]))
    >>> r.tolist(), f.tolist()
    ([2, 3], [-0.5, 0.8])
    """
    t = np.asarray(step_t_ms, np.float64)
    c = np.asarray(checkin_t_ms, np.float64)
    if t.size < 3:
        return np.full(c.size, -1, np.int64), np.zeros(c.size)
    row = np.clip(np.searchsorted(t, c, side="left"), 1, t.size - 2).astype(np.int64)
    dt = np.maximum(t[row] - t[row - 1], 1.0)
    return row, np.clip((c - t[row]) / dt, -1.0, 2.0)


def mean_tap_interval_s(start_t_ms: float, checkin_t_ms: np.ndarray) -> float:
    """The mean time between a walk's taps, the start included, s: the last check-in's time
    from the start over the number of check-ins (inf without any).

    Examples
    --------
    >>> mean_tap_interval_s(0, np.array([20_000, 40_000, 60_000]))
    20.0
    """
    c = np.asarray(checkin_t_ms, np.float64)
    if c.size == 0:
        return float("inf")
    return float((c.max() - float(start_t_ms)) / 1000.0 / c.size)


class CheckinHook(WeightTerm):
    """Check-in weights for `pfsurvey.filters.run.run_filter` (a ``StepHook``).

    Parameters
    ----------
    rows : (K,) int
        Step-table row of each check-in (`checkin_rows`; rows < 1 are dropped). Check-ins on
        the same row multiply.
    x, y : (K,) float, m
        The tapped positions.
    sigma : (K,) float, m
        Their standard deviations (> 0).
    reach_m : float, m
        How far one step can move a particle (bounds ``ref``, see the module docstring).
    outlier_sigmas : float
        A tap more than this many sigma beyond every particle's reach re-seeds the cloud
        around it (`reseed`); inf: never.
    reseed_radius_m : float, m
        Radius of the re-seeding disc around such a tap.
    lead : (K,) float, optional
        Where in the row's move each tap falls (`checkin_rows_lead`): the candidate's
        position compared with the tap is ``(x, y) + lead (x - x0, y - y0)``; None: 0.

    Attributes
    ----------
    n_weighted : int
        Check-in rows that were weighed.
    far : list of (int, float)
        (check-in index, least distance in m) of the taps that re-seeded the cloud.
    """

    def __init__(
        self,
        rows,
        x,
        y,
        sigma,
        *,
        reach_m: float = 2.0,
        outlier_sigmas: float = 5.0,
        reseed_radius_m: float = 3.0,
        lead=None,
    ):
        rows = np.asarray(rows, np.int64)
        ok = rows >= 1
        self.index = np.flatnonzero(ok)
        self.rows = rows[ok]
        self.x = np.asarray(x, np.float64)[ok]
        self.y = np.asarray(y, np.float64)[ok]
        self.sigma = np.asarray(sigma, np.float64)[ok]
        self.lead = np.zeros(ok.size)[ok] if lead is None else np.asarray(lead, np.float64)[ok]
        if (self.sigma <= 0).any() or not np.isfinite(self.sigma).all():
            raise ValueError("CheckinHook: every sigma must be finite and > 0")
        self.by_row: dict[int, np.ndarray] = {}
        for r in np.unique(self.rows):
            self.by_row[int(r)] = np.flatnonzero(self.rows == r)
        self.reach = float(reach_m)
        self.outlier = float(outlier_sigmas)
        self.reseed_radius = float(reseed_radius_m)
        self._ref: dict[int, float] = {}  # check-in (local) -> ref, m, for the coming row
        self._reseed: tuple[float, float, float] | None = None
        self._counted: set[int] = set()
        self.n_weighted = 0
        self.far: list[tuple[int, float]] = []

    # -------------------------------------------------------------- WeightTerm
    def active(self, t: int) -> bool:
        return t in self.by_row

    def accept(self, t: int, parent, x, y, theta) -> None:
        """Prepare row ``t + 1``: each of its check-ins' ``ref`` from this generation, and
        whether the cloud must be re-seeded around one of them."""
        self._ref = {}
        self._reseed = None
        ks = self.by_row.get(t + 1)
        if ks is None:
            return
        px = np.asarray(x, np.float64)
        py = np.asarray(y, np.float64)
        worst = 0.0
        far_k = (0, 0.0)
        for k in ks:
            dmin = float(np.sqrt(np.min((px - self.x[k]) ** 2 + (py - self.y[k]) ** 2)))
            ref = max(0.0, dmin - (1.0 + abs(self.lead[k])) * self.reach)
            self._ref[int(k)] = ref
            excess = ref / self.sigma[k]
            if excess > self.outlier and excess > worst:
                worst = excess
                self._reseed = (float(self.x[k]), float(self.y[k]), self.reseed_radius)
                far_k = (int(self.index[k]), dmin)
        if self._reseed is not None:
            self.far.append(far_k)
            for k in ks:  # the re-seeded cloud lies around the tap: no shift needed there
                self._ref[int(k)] = 0.0

    def reseed(self, t: int) -> tuple[float, float, float] | None:
        """``(x, y, radius_m)`` to re-seed generation ``t`` around, or None (see the module
        docstring)."""
        return self._reseed if t in self.by_row else None

    def weight(self, t: int, parent, x0, y0, x, y, theta) -> np.ndarray:
        xx = np.asarray(x, np.float64)
        ks = self.by_row.get(t)
        if ks is None:
            return np.ones(xx.size)
        yy = np.asarray(y, np.float64)
        logw = np.zeros(xx.size)
        for k in ks:
            ref = self._ref.get(int(k), 0.0)
            f = self.lead[k]
            px, py = xx, yy
            if f != 0.0 and self._reseed is None:  # the position at the tap time, on its move
                px = xx + f * (xx - np.asarray(x0, np.float64))
                py = yy + f * (yy - np.asarray(y0, np.float64))
            d2 = (px - self.x[k]) ** 2 + (py - self.y[k]) ** 2
            logw -= (d2 - ref * ref) * (0.5 / self.sigma[k] ** 2)
        if t not in self._counted:
            self._counted.add(t)
            self.n_weighted += 1
        return np.exp(np.maximum(logw, LOG_FLOOR))
