"""The simulated surveyor's taps: check-ins as a person makes them (issue 22).

A surveyor taps the map every ``every_s`` seconds. The tap is neither where nor when they
were: the tapped point is off the true position by a Gaussian of ``sigma_m`` per axis, and
the time stamp is off the moment they were there by a Gaussian of ``dt_sd_s`` (they tap a
landmark a little before or after passing it). Now and then a tap is a mistake, off by
``blunder_m`` more. The defaults (``sim.tap_sigma_m``, ``sim.tap_dt_sd_s``,
``sim.tap_blunder_share``, ``sim.tap_blunder_m``) are measured on ILC20's waypoints against PF2's trajectories
(benchmarks/diagnostics/tap_error.py), so that the simulator is no kinder than real data.

`simulate_taps` is the one tap model: ``simulate --checkins-every`` writes its rows to
``checkins.parquet``; a GetSensorData writer can print the same rows as POSI lines.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["simulate_taps"]


def simulate_taps(
    truth: pd.DataFrame,
    every_s: float,
    sigma_m: float,
    dt_sd_s: float,
    rng: np.random.Generator,
    declared_sigma_m: float | None = None,
    blunder_share: float = 0.0,
    blunder_m: float = 0.0,
    inside=None,
) -> pd.DataFrame:
    """Taps every ``every_s`` seconds along a dense true trajectory.

    Tap k (k = 1, 2, ...) is made at ``t_start + k * every_s`` while that is before the
    walk's last truth sample; the walk's start (k = 0) is walk.toml's and not repeated.

    Parameters
    ----------
    truth : DataFrame
        Dense truth: t_ms (int64, increasing, ms), x_m, y_m (m); shape (n, >= 3).
    every_s : float
        Seconds between taps (> 0).
    sigma_m : float
        True position error of a tap, one standard deviation per axis, m (>= 0).
    dt_sd_s : float
        True time error of a tap, one standard deviation, s (>= 0): the tap is stamped at
        ``t`` but its point is where the surveyor was at ``t - dt``.
    rng : numpy.random.Generator
        Source of the errors (two normal draws per tap: time, then x and y).
    declared_sigma_m : float, optional
        The ``sigma_m`` written into the table (what an importer would declare, e.g.
        ``checkins.sigma_m``); default ``sigma_m``. Must be > 0.
    blunder_share : float
        Share of mistaken taps, in [0, 1]: each tap independently, with this chance, is
        also off by ``blunder_m`` in a uniformly random direction.
    blunder_m : float
        Size of a mistaken tap's extra offset, m (>= 0).
    inside : shapely geometry, optional
        The floor's area (e.g. its walkable polygon): a tap drawn outside it is moved to
        its nearest point, as a surveyor tapping a map taps on the building, not beside it.

    Returns
    -------
    DataFrame, shape (k, 9)
        The check-in columns t_ms (int64, ms, the stamp), x_m, y_m (the tapped point, m),
        sigma_m (declared, m), source (``"tap"``), and the truth behind each tap:
        true_t_ms (the moment whose position was tapped, ms), true_x_m, true_y_m (m), and
        blunder (bool: a mistaken tap).
        Sorted by t_ms.

    Raises
    ------
    ValueError
        For every_s <= 0, a negative sigma, a non-positive declared sigma or a truth
        table of fewer than 2 rows.
    """
    if not every_s > 0:
        raise ValueError(f"every_s must be > 0 s, got {every_s}")
    if not 0.0 <= blunder_share <= 1.0 or blunder_m < 0:
        raise ValueError(
            f"need 0 <= blunder_share <= 1 and blunder_m >= 0, got {blunder_share}, {blunder_m}"
        )
    if sigma_m < 0 or dt_sd_s < 0:
        raise ValueError(f"tap errors must be >= 0, got sigma {sigma_m} m, dt {dt_sd_s} s")
    decl = float(sigma_m if declared_sigma_m is None else declared_sigma_m)
    if not decl > 0:
        raise ValueError(f"declared sigma_m must be > 0 m, got {decl}")
    t = truth["t_ms"].to_numpy(dtype=np.float64)
    if t.size < 2:
        raise ValueError("truth needs at least 2 rows to tap along")
    x = truth["x_m"].to_numpy(dtype=np.float64)
    y = truth["y_m"].to_numpy(dtype=np.float64)
    step_ms = float(every_s) * 1000.0
    n = int(np.floor((t[-1] - t[0]) / step_ms))
    stamp = t[0] + step_ms * np.arange(1, n + 1)
    stamp = stamp[stamp < t[-1]]
    k = stamp.size
    dt_ms = rng.normal(0.0, dt_sd_s * 1000.0, k)
    noise = rng.normal(0.0, sigma_m, (k, 2))
    true_t = np.round(np.clip(stamp - dt_ms, t[0], t[-1]))
    # drawn after the others, so that a zero share leaves the ordinary errors as they were
    blunder = rng.random(k) < blunder_share
    ang = rng.uniform(0.0, 2.0 * np.pi, k)
    noise[blunder] += blunder_m * np.column_stack([np.cos(ang), np.sin(ang)])[blunder]
    tx = np.interp(true_t, t, x) + noise[:, 0]
    ty = np.interp(true_t, t, y) + noise[:, 1]
    if inside is not None and k:
        tx, ty = _onto(inside, tx, ty)
    out = pd.DataFrame(
        {
            "t_ms": np.round(stamp).astype(np.int64),
            "x_m": tx,
            "y_m": ty,
            "sigma_m": np.full(k, decl),
            "source": np.full(k, "tap", dtype=object),
            "true_t_ms": np.round(true_t).astype(np.int64),
            "true_x_m": np.interp(true_t, t, x),
            "true_y_m": np.interp(true_t, t, y),
            "blunder": blunder,
        }
    )
    return out


def _onto(area, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points outside ``area`` moved to its nearest boundary point; the others kept."""
    import shapely
    from shapely.ops import nearest_points

    pts = shapely.points(x, y)
    out = ~shapely.covers(area, pts)
    x, y = x.copy(), y.copy()
    for i in np.flatnonzero(out):
        q = nearest_points(area, pts[i])[0]
        x[i], y[i] = q.x, q.y
    return x, y
