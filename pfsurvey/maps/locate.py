"""One-shot WiFi positioning of scans against a floor's signal map.

Each map grid point ``g`` and AP ``a`` has a Gaussian ``N(mu_ga, v_ga)`` for a reading.
For a scan, an AP of the map that the scan heard contributes ``log N(y_a; mu_ga, v_ga)``;
an AP of the map that the scan did *not* hear contributes ``log N(u; mu_ga, v_ga +
su^2)`` with ``u`` the map's unheard value (``gpmap.unheard_dbm``) and ``su`` the spread of
"not heard" (``locate.unheard_std_db``): the same reading of absence the map was built with
(`pfsurvey.maps.gp`). APs the map does not hold are ignored. The position is the posterior
mean over the grid (uniform prior) or the grid point of highest likelihood.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.special import logsumexp

__all__ = [
    "MapArrays",
    "map_arrays",
    "scan_matrix",
    "scan_loglik",
    "locate_scans",
    "positioning_errors",
]


@dataclass(frozen=True)
class MapArrays:
    """A map as dense arrays: grid (G, 2) m, bssids (A,), mean (G, A) dBm, var (G, A) dB^2."""

    grid: np.ndarray
    bssids: tuple[str, ...]
    mean: np.ndarray
    var: np.ndarray


def map_arrays(map_df: pd.DataFrame) -> MapArrays:
    """Pivot a map table (``x_m, y_m, bssid, mean_dbm, var_db2``) into `MapArrays`.

    Grid points an AP lacks get the AP's lowest mean and largest variance (maps written by
    `pfsurvey.maps.build.make_map` hold every AP at every point).
    """
    x, y = map_df["x_m"].to_numpy(float), map_df["y_m"].to_numpy(float)
    gi, key = pd.factorize(x + 1j * y, sort=True)  # hash-based: fast for millions of rows
    pts = np.c_[key.real, key.imag]
    b = pd.Series(map_df["bssid"])
    if isinstance(b.dtype, pd.CategoricalDtype):
        b = b.cat.remove_unused_categories()
        b = b.cat.rename_categories([str(c) for c in b.cat.categories])
    else:
        b = b.astype(str)
    ai, bss = pd.factorize(b, sort=True)
    bss = np.asarray(bss, dtype=object)
    mean = np.full((pts.shape[0], bss.size), np.nan)
    var = np.full_like(mean, np.nan)
    mean[gi, ai] = map_df["mean_dbm"].to_numpy(float)
    var[gi, ai] = map_df["var_db2"].to_numpy(float)
    if np.isnan(mean).any():
        mean = np.where(np.isnan(mean), np.nanmin(mean, axis=0, keepdims=True), mean)
        var = np.where(np.isnan(var), np.nanmax(var, axis=0, keepdims=True), var)
    return MapArrays(pts, tuple(bss.tolist()), mean, var)


def scan_matrix(
    wifi: pd.DataFrame,
    bssids: tuple[str, ...] | list[str],
    max_age_ms: int | None = None,
    return_own: bool = False,
):
    """Scans as rows: ``scan_t_ms`` (S,) and RSS (S, A) in ``bssids`` order, NaN = not heard.

    Readings older than ``max_age_ms`` before their scan are dropped (as for survey points);
    a BSSID heard twice in a scan keeps its strongest reading. With ``return_own`` also
    the median own time of each scan's readings (S,) int64 ms.
    """
    w = wifi
    scan_t = (w["scan_t_ms"] if "scan_t_ms" in w else w["t_ms"]).to_numpy(np.int64)
    if max_age_ms is not None:
        keep = (scan_t - w["t_ms"].to_numpy(np.int64)) <= int(max_age_ms)
        w, scan_t = w[keep], scan_t[keep]
    times = np.unique(scan_t)
    own = pd.Series(w["t_ms"].to_numpy(np.int64)).groupby(scan_t).median()
    own_t = np.rint(own.reindex(times).to_numpy(float)).astype(np.int64)
    col = pd.Series(np.arange(len(bssids)), index=list(bssids))
    b = w["bssid"].astype(str)
    inmap = b.isin(col.index).to_numpy()
    y = np.full((times.size, len(bssids)), np.nan)
    si = np.searchsorted(times, scan_t[inmap])
    ai = col[b[inmap]].to_numpy()
    v = w["rssi_dbm"].to_numpy(float)[inmap]
    o = np.argsort(v, kind="stable")  # strongest written last wins
    y[si[o], ai[o]] = v[o]
    if return_own:
        return times, y, own_t
    return times, y


def scan_loglik(
    m: MapArrays, y: np.ndarray, unheard_dbm: float, unheard_std_db: float
) -> np.ndarray:
    """Log likelihood (up to a constant per scan) of each scan at each grid point.

    Parameters
    ----------
    m : MapArrays
    y : (S, A) RSS in ``m.bssids`` order, NaN = not heard
    unheard_dbm, unheard_std_db : float

    Returns
    -------
    (S, G) float
    """
    heard = ~np.isnan(y)
    yh = np.where(heard, y, 0.0)
    hf = heard.astype(float)
    uf = 1.0 - hf
    ph = 1.0 / m.var  # (G, A)
    vu = m.var + unheard_std_db**2
    quad = (
        (yh * yh) @ ph.T
        - 2.0 * yh @ (m.mean * ph).T
        + hf @ (m.mean**2 * ph).T
        + uf @ ((unheard_dbm - m.mean) ** 2 / vu).T
    )
    logdet = hf @ np.log(m.var).T + uf @ np.log(vu).T
    return -0.5 * (quad + logdet)


def locate_scans(
    map_df: pd.DataFrame | MapArrays,
    wifi: pd.DataFrame,
    unheard_dbm: float,
    unheard_std_db: float = 6.0,
    estimator: str = "mean",
    max_age_ms: int | None = None,
    chunk: int = 256,
) -> pd.DataFrame:
    """Position every scan of a WiFi table on a floor's map.

    Parameters
    ----------
    map_df : DataFrame or MapArrays
        The floor's map (``x_m, y_m, bssid, mean_dbm, var_db2``).
    wifi : DataFrame
        ``t_ms``, ``bssid``, ``rssi_dbm`` and optionally ``scan_t_ms``.
    unheard_dbm : float
        The map's unheard value (``gpmap.unheard_dbm``).
    unheard_std_db : float
        ``locate.unheard_std_db``.
    estimator : {"mean", "map"}
        Posterior mean over the grid or its most likely point.
    max_age_ms : int, optional
        Drop stale readings (``survey_points.max_age_ms``).

    Returns
    -------
    DataFrame ``t_ms``, ``scan_t_ms``, ``x_m``, ``y_m``, ``n_heard`` (APs of the map it
    heard). ``t_ms`` is the median own time of the scan's readings: the moment the
    fingerprint describes (ILC20 readings trail their scan by seconds); ``scan_t_ms`` the
    scan's completion. Scans that heard none of the map's APs get NaN positions.
    """
    if estimator not in ("mean", "map"):
        raise ValueError(f"locate.estimator must be 'mean' or 'map', got {estimator!r}")
    m = map_df if isinstance(map_df, MapArrays) else map_arrays(map_df)
    times, y, own_t = scan_matrix(wifi, m.bssids, max_age_ms, return_own=True)
    n_heard = (~np.isnan(y)).sum(axis=1)
    xy = np.full((times.size, 2), np.nan)
    for i in range(0, times.size, chunk):
        ll = scan_loglik(m, y[i : i + chunk], unheard_dbm, unheard_std_db)
        if estimator == "map":
            xy[i : i + chunk] = m.grid[np.argmax(ll, axis=1)]
        else:
            w = np.exp(ll - logsumexp(ll, axis=1, keepdims=True))
            xy[i : i + chunk] = w @ m.grid
    xy[n_heard == 0] = np.nan
    return pd.DataFrame(
        {"t_ms": own_t, "scan_t_ms": times, "x_m": xy[:, 0], "y_m": xy[:, 1], "n_heard": n_heard}
    )


def positioning_errors(est: pd.DataFrame, truth: pd.DataFrame) -> np.ndarray:
    """Euclidean errors (m) of located scans against a truth trajectory interpolated in time."""
    from pfsurvey.maps.survey import interpolate_xy

    tr = truth.sort_values("t_ms")
    x, y, ok = interpolate_xy(
        est["t_ms"].to_numpy(),
        tr["t_ms"].to_numpy(),
        tr["x_m"].to_numpy(float),
        tr["y_m"].to_numpy(float),
    )
    e = np.hypot(est["x_m"].to_numpy(float) - x, est["y_m"].to_numpy(float) - y)
    return e[ok & np.isfinite(e)]
