"""The output tables of the filter stages (``pf1``, ``pf2``), built from a filter run.

``track_table`` is the ``pf1`` / ``pf2`` table, ``cloud_table`` the ``*_cloud`` one, and
``method_table`` a row set of the ``baselines`` / ``ablations`` tables (one trajectory per
method), with `baselines_table` running the smoothers for it.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pandas as pd

from pfsurvey.filters.history import ParticleHistory
from pfsurvey.filters.smoothers import SmoothedTrack, SmootherParams, prune_mask, smooth

__all__ = [
    "track_table",
    "cloud_table",
    "snapshot_steps",
    "method_table",
    "empty_method_table",
    "baselines_table",
]


def track_table(steps: pd.DataFrame, hist: ParticleHistory, track: SmoothedTrack) -> pd.DataFrame:
    """One row per row of the step table: step, t_ms, x_m, y_m, heading_rad, recovered (the
    step was re-seeded by depletion recovery), n_particles (the ``pf1`` / ``pf2`` table).

    Parameters
    ----------
    steps : DataFrame with step, t_ms (T rows)
    hist : ParticleHistory of T generations
    track : SmoothedTrack, (T,) arrays
    """
    return pd.DataFrame(
        {
            "step": steps["step"].to_numpy(np.int64),
            "t_ms": steps["t_ms"].to_numpy(np.int64),
            "x_m": track.x.astype(np.float64),
            "y_m": track.y.astype(np.float64),
            "heading_rad": track.heading.astype(np.float64),
            "recovered": hist.recovered.astype(bool),
            "n_particles": hist.counts().astype(np.int64),
        }
    )


def snapshot_steps(n_steps: int, n_snapshots: int) -> list[int]:
    """The generations `cloud_table` shows: ``n_snapshots`` (at most ``n_steps``) evenly
    spaced ones, the last included, in order (what ``history="paths"`` must keep).

    Examples
    --------
    >>> snapshot_steps(10, 4)
    [2, 4, 6, 9]
    """
    n = max(0, min(int(n_snapshots), int(n_steps)))
    if n == 0:
        return []
    return sorted({max(int(round(v)), 0) for v in np.linspace(n_steps / n, n_steps, n) - 1})


def cloud_table(
    hist: ParticleHistory, n_snapshots: int, t_ms: np.ndarray | None = None
) -> pd.DataFrame:
    """Particles of ``n_snapshots`` evenly spaced generations (the last included): step,
    t_ms, x_m, y_m, heading_rad, weight, survives (has a descendant in the final generation).

    Parameters
    ----------
    hist : ParticleHistory of T generations
    n_snapshots : int
    t_ms : (T,) int64, optional
        Time of each generation (0 without).
    """
    T = hist.n_steps
    n = max(0, min(int(n_snapshots), T))
    t_ms = np.zeros(T, np.int64) if t_ms is None else np.asarray(t_ms, np.int64)
    cols: dict[str, list[np.ndarray]] = {
        "step": [],
        "t_ms": [],
        "x_m": [],
        "y_m": [],
        "heading_rad": [],
        "weight": [],
        "survives": [],
    }
    if n:
        mark = prune_mask(hist)
        for t in snapshot_steps(T, n):
            x, y, th, w, survives = hist.cloud(t, mark)
            cols["step"].append(np.full(x.size, t, np.int64))
            cols["t_ms"].append(np.full(x.size, t_ms[t], np.int64))
            cols["x_m"].append(x.astype(np.float64))
            cols["y_m"].append(y.astype(np.float64))
            cols["heading_rad"].append(th.astype(np.float64))
            cols["weight"].append(w.astype(np.float64))
            cols["survives"].append(survives)
    dtypes = {"step": np.int64, "t_ms": np.int64, "survives": bool}
    return pd.DataFrame(
        {
            k: (np.concatenate(v) if v else np.zeros(0, dtypes.get(k, np.float64)))
            for k, v in cols.items()
        }
    )


def method_table(steps: pd.DataFrame, track: SmoothedTrack, method: str) -> pd.DataFrame:
    """One method's trajectory: method, step, t_ms, x_m, y_m, heading_rad (a row per step)."""
    return pd.DataFrame(
        {
            "method": method,
            "step": steps["step"].to_numpy(np.int64),
            "t_ms": steps["t_ms"].to_numpy(np.int64),
            "x_m": track.x.astype(np.float64),
            "y_m": track.y.astype(np.float64),
            "heading_rad": track.heading.astype(np.float64),
        }
    )


def empty_method_table() -> pd.DataFrame:
    """The columns and dtypes of `method_table`, no rows."""
    return pd.DataFrame(
        {
            "method": pd.Series([], dtype=str),
            **{c: pd.Series([], dtype=np.int64) for c in ("step", "t_ms")},
            **{c: pd.Series([], dtype=np.float64) for c in ("x_m", "y_m", "heading_rad")},
        }
    )


def baselines_table(
    steps: pd.DataFrame,
    hist: ParticleHistory,
    names: Iterable[str],
    floorplan,
    params: SmootherParams,
    rng: np.random.Generator,
    prefix: str,
) -> pd.DataFrame:
    """One trajectory per smoother in ``names`` on the same history, as methods
    ``<prefix>-<name>`` (the ``baselines`` table).

    Parameters
    ----------
    steps : DataFrame with step, t_ms
    hist : ParticleHistory
    names : iterable of str
        Smoother names (`pfsurvey.filters.smoothers.SMOOTHERS`), run in order on ``rng``.
    floorplan
        For FFBSi's wall test.
    params : SmootherParams
    rng : numpy.random.Generator
    prefix : str
    """
    parts = [
        method_table(steps, smooth(name, hist, params, floorplan, rng), f"{prefix}-{name}")
        for name in names
    ]
    return pd.concat(parts, ignore_index=True) if parts else empty_method_table()
