"""Does a walk know where it is? Signals from the filters, and the verdict ok / ambiguous / lost.

The signals are the pipeline's own, no truth involved (`quality_signals`):

* ``spread_end_m`` and ``spread_max_m``: the weighted spatial standard deviation of PF2's
  particle cloud at the walk's end and the largest over its cloud snapshots (the
  ``pf2_cloud`` table): how sure the filter is of the position;
* ``second_mode``: the weight of the heaviest cluster of the final cloud more than
  ``mode_sep_m`` from the heaviest one, relative to it (two places the walk may have ended);
* ``pf1_pf2_m``: the median distance between the PF1 and PF2 trajectories (the closures and
  straight lines moved the walk far from where the walls alone put it);
* ``heading_dev_deg``: the median angle between PF2's moves and the step's compass heading,
  over steps with a field-checked compass reading (the trajectory turned away from a compass
  the heading estimate trusted);
* ``recoveries``: depletion recoveries of PF1 and PF2 (every particle hit a wall).

`verdict` turns them into "lost" (a hard sign), "ambiguous" (a soft one) or "ok", with the
reasons. A walk of no steps is "lost", never "ok" (the ``steps`` stage already fails it).
Thresholds are `QualityConfig`'s.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pfsurvey.steps.compass import wrap

__all__ = ["QUALITIES", "quality_signals", "verdict", "cloud_spread", "second_mode"]

#: verdicts, best first
QUALITIES = ("ok", "ambiguous", "lost")


def cloud_spread(x: np.ndarray, y: np.ndarray, w: np.ndarray) -> float:
    """Weighted standard deviation of particle positions, m: sqrt(var x + var y)."""
    w = np.asarray(w, np.float64)
    s = w.sum()
    if not s > 0:
        return float("nan")
    w = w / s
    mx, my = (w * x).sum(), (w * y).sum()
    return float(math.sqrt(max((w * ((x - mx) ** 2 + (y - my) ** 2)).sum(), 0.0)))


def second_mode(
    x: np.ndarray,
    y: np.ndarray,
    w: np.ndarray,
    cell_m: float = 1.0,
    radius_m: float = 2.0,
    sep_m: float = 6.0,
) -> float:
    """Weight near the heaviest place more than ``sep_m`` from the heaviest, relative to it.

    The cloud is binned in ``cell_m`` cells; a place's weight is the sum over the cells
    within ``radius_m`` of it. Returns a ratio in [0, 1] (0: one mode).
    """
    w = np.asarray(w, np.float64)
    if w.size == 0 or not w.sum() > 0:
        return 0.0
    ix = np.floor((x - x.min()) / cell_m).astype(np.int64)
    iy = np.floor((y - y.min()) / cell_m).astype(np.int64)
    h = np.zeros((ix.max() + 1, iy.max() + 1))
    np.add.at(h, (ix, iy), w)
    r = int(math.ceil(radius_m / cell_m))
    from scipy.ndimage import uniform_filter

    near = uniform_filter(h, size=2 * r + 1, mode="constant") * (2 * r + 1) ** 2
    i, j = np.unravel_index(int(np.argmax(near)), near.shape)
    gi, gj = np.meshgrid(np.arange(h.shape[0]), np.arange(h.shape[1]), indexing="ij")
    far = np.hypot(gi - i, gj - j) * cell_m > sep_m
    top = near[i, j]
    return float(near[far].max() / top) if far.any() and top > 0 else 0.0


def _heading_dev(track: pd.DataFrame, compass: np.ndarray | None, min_move_m: float = 0.3) -> float:
    if compass is None:
        return float("nan")
    x, y = track["x_m"].to_numpy(np.float64), track["y_m"].to_numpy(np.float64)
    dx, dy = np.diff(x), np.diff(y)
    c = np.asarray(compass, np.float64)[1:]
    ok = np.isfinite(c) & (np.hypot(dx, dy) > min_move_m)
    if ok.sum() < 5:
        return float("nan")
    e = wrap(np.arctan2(dy[ok], dx[ok]) - c[ok])
    return float(np.degrees(np.median(np.abs(e))))


def quality_signals(
    pf1: pd.DataFrame,
    pf2: pd.DataFrame,
    cloud: pd.DataFrame,
    compass: np.ndarray | None = None,
    mode_sep_m: float = 6.0,
) -> dict[str, float]:
    """The walk's quality signals (see the module docstring).

    Parameters
    ----------
    pf1, pf2 : DataFrame
        The ``pf1`` and ``pf2`` tables (x_m, y_m, recovered; one row per step row).
    cloud : DataFrame
        The ``pf2_cloud`` table (step, x_m, y_m, weight).
    compass : (T,) float, rad, optional
        The steps table's ``compass_rad`` when the walk's heading came from the compass.
    mode_sep_m : float, m

    Returns
    -------
    dict of str -> float
        steps, spread_end_m, spread_max_m, second_mode, pf1_pf2_m, heading_dev_deg,
        recoveries_pf1, recoveries_pf2.
    """
    spreads, last = [], None
    for _, g in cloud.groupby("step", sort=True):
        xs, ys, ws = (g[c].to_numpy(np.float64) for c in ("x_m", "y_m", "weight"))
        spreads.append(cloud_spread(xs, ys, ws))
        last = (xs, ys, ws)
    d12 = np.hypot(
        pf1["x_m"].to_numpy() - pf2["x_m"].to_numpy(), pf1["y_m"].to_numpy() - pf2["y_m"].to_numpy()
    )
    return {
        "steps": int(len(pf2) - 1),
        "spread_end_m": spreads[-1] if spreads else float("nan"),
        "spread_max_m": float(np.nanmax(spreads)) if spreads else float("nan"),
        "second_mode": second_mode(*last, sep_m=mode_sep_m) if last is not None else 0.0,
        "pf1_pf2_m": float(np.median(d12)) if d12.size else float("nan"),
        "heading_dev_deg": _heading_dev(pf2, compass),
        "recoveries_pf1": int(np.asarray(pf1["recovered"], bool).sum()),
        "recoveries_pf2": int(np.asarray(pf2["recovered"], bool).sum()),
    }


def verdict(signals: dict[str, float], cfg) -> tuple[str, list[str]]:
    """("ok" | "ambiguous" | "lost", reasons) from `quality_signals` and a `QualityConfig`."""
    lost, amb = [], []
    s = signals

    def num(k):
        v = s.get(k)
        return float(v) if v is not None and np.isfinite(v) else float("nan")

    if not num("steps") >= 1:  # NaN too: a walk of no steps went nowhere we can vouch for
        lost.append("no steps detected")
    if s.get("recoveries_pf2", 0) > 0:
        lost.append(f"PF2 lost all its particles {s['recoveries_pf2']} time(s)")
    if s.get("recoveries_pf1", 0) > 0:
        amb.append(f"PF1 lost all its particles {s['recoveries_pf1']} time(s)")
    if num("heading_dev_deg") > cfg.heading_lost_deg:
        lost.append(f"the trajectory runs {num('heading_dev_deg'):.0f} deg off the compass")
    elif num("heading_dev_deg") > cfg.heading_ambiguous_deg:
        amb.append(f"the trajectory runs {num('heading_dev_deg'):.0f} deg off the compass")
    sp = max(num("spread_end_m"), num("spread_max_m") * cfg.spread_max_factor)
    if sp > cfg.spread_lost_m:
        lost.append(f"the particle cloud spreads {sp:.1f} m")
    elif sp > cfg.spread_ambiguous_m:
        amb.append(f"the particle cloud spreads {sp:.1f} m")
    if num("second_mode") > cfg.second_mode_ambiguous:
        amb.append(f"a second place holds {num('second_mode'):.0%} of the final weight")
    if num("pf1_pf2_m") > cfg.pf1_pf2_ambiguous_m:
        amb.append(f"PF1 and PF2 disagree by {num('pf1_pf2_m'):.1f} m")
    if lost:
        return "lost", lost + amb
    return ("ambiguous", amb) if amb else ("ok", [])
