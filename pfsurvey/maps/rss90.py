"""RSS90: agreement of two Gaussian signal maps at each grid point and AP.

Our reading of the paper's metric (docs/decisions.md): at a grid point the two maps give
``X1 ~ N(mu1, s1^2)`` and ``X2 ~ N(mu2, s2^2)`` (independent); ``D = X1 - X2 ~
N(mu1 - mu2, s1^2 + s2^2)`` and RSS90 is the ``r`` with ``P(|D| <= r) = 0.9``: the 0.9
quantile of a folded normal, in dB. With ``mu1 == mu2`` it is the half-normal quantile
``sigma * Phi^-1(0.95)``.

Examples
--------
>>> import numpy as np
>>> round(float(rss90(np.array([0.0]), np.array([1.0]), np.array([0.0]), np.array([0.0]))[0]), 4)
1.6449
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.special import ndtr, ndtri

from pfsurvey.maps.grid import lattice_index

__all__ = ["folded_normal_quantile", "rss90", "compare_maps", "summarise"]


def folded_normal_quantile(
    delta: np.ndarray, sigma: np.ndarray, q: float = 0.9, tol: float = 1e-10, max_iter: int = 60
) -> np.ndarray:
    """The ``r >= 0`` with ``P(|D| <= r) = q`` for ``D ~ N(delta, sigma^2)``, vectorised.

    Safeguarded Newton iteration inside the bracket
    ``[max(0, |delta| + sigma Phi^-1(q)), |delta| + sigma Phi^-1((1 + q) / 2)]``.
    ``sigma == 0`` gives ``|delta|``.
    """
    if not 0.0 < q < 1.0:
        raise ValueError(f"quantile must be in (0, 1), got {q}")
    d = np.abs(np.asarray(delta, dtype=float))
    s = np.asarray(sigma, dtype=float)
    d, s = np.broadcast_arrays(d, s)
    d, s = d.astype(float).copy(), s.astype(float).copy()
    zero = s <= 0
    s_safe = np.where(zero, 1.0, s)
    lo = np.maximum(0.0, d + s_safe * ndtri(q))
    hi = d + s_safe * ndtri(0.5 * (1.0 + q))
    r = hi.copy()
    for _ in range(max_iter):
        f = ndtr((r - d) / s_safe) - ndtr((-r - d) / s_safe) - q
        lo = np.where(f < 0, r, lo)
        hi = np.where(f >= 0, r, hi)
        dens = (np.exp(-0.5 * ((r - d) / s_safe) ** 2) + np.exp(-0.5 * ((r + d) / s_safe) ** 2)) / (
            s_safe * np.sqrt(2 * np.pi)
        )
        step = np.where(dens > 0, f / np.where(dens > 0, dens, 1.0), 0.0)
        nxt = r - step
        bad = (nxt <= lo) | (nxt >= hi) | ~np.isfinite(nxt)
        nxt = np.where(bad, 0.5 * (lo + hi), nxt)
        done = np.abs(nxt - r) <= tol * np.maximum(1.0, r)
        r = nxt
        if done.all():
            break
    return np.where(zero, d, r)


def rss90(
    mu1: np.ndarray, var1: np.ndarray, mu2: np.ndarray, var2: np.ndarray, q: float = 0.9
) -> np.ndarray:
    """RSS90 (dB) per element from two maps' means (dBm) and variances (dB^2)."""
    return folded_normal_quantile(
        np.asarray(mu1) - np.asarray(mu2), np.sqrt(np.asarray(var1) + np.asarray(var2)), q
    )


def compare_maps(
    map1: pd.DataFrame, map2: pd.DataFrame, grid_m: float, q: float = 0.9
) -> pd.DataFrame:
    """RSS90 at every grid point and AP present in both maps.

    Parameters
    ----------
    map1, map2 : DataFrame
        ``x_m, y_m, bssid, mean_dbm, var_db2`` on lattices of spacing ``grid_m`` (points
        are matched by lattice index, the area covered by both surveys).

    Returns
    -------
    DataFrame ``x_m, y_m, bssid, mean1_dbm, var1_db2, mean2_dbm, var2_db2, rss90_db``.
    """

    def keyed(m):
        ij = lattice_index(m["x_m"].to_numpy(), m["y_m"].to_numpy(), grid_m)
        return m.assign(_i=ij[:, 0], _j=ij[:, 1])

    a = keyed(map1)[["_i", "_j", "x_m", "y_m", "bssid", "mean_dbm", "var_db2"]]
    b = keyed(map2)[["_i", "_j", "bssid", "mean_dbm", "var_db2"]]
    j = a.merge(b, on=["_i", "_j", "bssid"], suffixes=("1", "2"))
    out = pd.DataFrame(
        {
            "x_m": j["x_m"].to_numpy(float),
            "y_m": j["y_m"].to_numpy(float),
            "bssid": j["bssid"].to_numpy(),
            "mean1_dbm": j["mean_dbm1"].to_numpy(float),
            "var1_db2": j["var_db21"].to_numpy(float),
            "mean2_dbm": j["mean_dbm2"].to_numpy(float),
            "var2_db2": j["var_db22"].to_numpy(float),
        }
    )
    out["rss90_db"] = rss90(
        out["mean1_dbm"].to_numpy(),
        out["var1_db2"].to_numpy(),
        out["mean2_dbm"].to_numpy(),
        out["var2_db2"].to_numpy(),
        q,
    )
    return out


def summarise(
    per_point: pd.DataFrame, cdf_points: int = 101
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Per-floor figures from `compare_maps` output.

    Returns
    -------
    summary : one row: ``n`` (point-AP pairs), ``n_points``, ``n_aps``, ``median_db``,
        ``p90_db``, ``mean_db``
    heat : per grid point ``x_m, y_m, rss90_median_db, rss90_mean_db, n_aps`` (heat map)
    cdf : ``quantile, rss90_db`` at ``cdf_points`` evenly spaced quantiles (the CDF)
    """
    v = per_point["rss90_db"].to_numpy(float)
    n = v.size
    summary = pd.DataFrame(
        [
            {
                "n": int(n),
                "n_points": int(per_point[["x_m", "y_m"]].drop_duplicates().shape[0]) if n else 0,
                "n_aps": int(per_point["bssid"].nunique()) if n else 0,
                "median_db": float(np.median(v)) if n else float("nan"),
                "p90_db": float(np.quantile(v, 0.9)) if n else float("nan"),
                "mean_db": float(v.mean()) if n else float("nan"),
            }
        ]
    )
    heat = (
        per_point.groupby(["x_m", "y_m"], sort=True)["rss90_db"]
        .agg(rss90_median_db="median", rss90_mean_db="mean", n_aps="size")
        .reset_index()
    )
    qs = np.linspace(0.0, 1.0, int(cdf_points))
    cdf = pd.DataFrame(
        {"quantile": qs, "rss90_db": np.quantile(v, qs) if n else np.full(qs.size, np.nan)}
    )
    return summary, heat, cdf
