"""Which floor of a building a WiFi scan was taken on, from the floors' signal maps.

Every floor is scored by the scan's marginal likelihood under that floor's map, with a
uniform prior over its grid (``logsumexp_g ll_g - log G``), over one common set of APs:
the union of the APs of all floors' maps. An AP that floor ``f``'s map does not hold is
taken, on ``f``, as unheard everywhere: ``N(unheard_dbm, unheard_std_db^2)``, so hearing
it (strongly) counts against ``f``. The scan is assigned the floor with the highest score.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.special import logsumexp

from pfsurvey.maps.locate import MapArrays, map_arrays, scan_loglik, scan_matrix

__all__ = ["floor_scores", "classify_floors", "maps_from_database"]


def floor_scores(
    maps: dict[str, pd.DataFrame | MapArrays],
    wifi: pd.DataFrame,
    unheard_dbm: float,
    unheard_std_db: float = 6.0,
    max_age_ms: int | None = None,
) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Per-scan log score of each floor.

    Parameters
    ----------
    maps : dict floor id -> map table or MapArrays
    wifi : DataFrame (``t_ms``, ``bssid``, ``rssi_dbm``, optional ``scan_t_ms``)

    Returns
    -------
    times : (S,) scan times, ms
    floors : list of floor ids (column order)
    scores : (S, F) log marginal likelihoods
    """
    arrays = {f: (m if isinstance(m, MapArrays) else map_arrays(m)) for f, m in maps.items()}
    floors = sorted(arrays)
    union = sorted(set().union(*[set(a.bssids) for a in arrays.values()])) if arrays else []
    times, y = scan_matrix(wifi, union, max_age_ms)
    col = {b: i for i, b in enumerate(union)}
    su2 = unheard_std_db**2
    scores = np.empty((times.size, len(floors)))
    for j, f in enumerate(floors):
        a = arrays[f]
        idx = np.array([col[b] for b in a.bssids], dtype=int)
        ll = scan_loglik(a, y[:, idx], unheard_dbm, unheard_std_db)
        score = logsumexp(ll, axis=1) - np.log(a.grid.shape[0])
        rest = np.setdiff1d(np.arange(len(union)), idx)
        yr = y[:, rest]
        heard = ~np.isnan(yr)
        # APs missing from this floor's map: N(unheard_dbm, su^2) everywhere on it, with
        # its normalisation, so floors with different AP sets are scored on the same APs
        const = -0.5 * (
            np.where(heard, (yr - unheard_dbm) ** 2 / su2, 0.0).sum(axis=1)
            + rest.size * np.log(su2)
        )
        scores[:, j] = score + const
    return times, floors, scores


def classify_floors(
    maps: dict[str, pd.DataFrame | MapArrays],
    wifi: pd.DataFrame,
    unheard_dbm: float,
    unheard_std_db: float = 6.0,
    max_age_ms: int | None = None,
) -> pd.DataFrame:
    """Most likely floor of every scan -> DataFrame ``t_ms, floor, margin`` (log-score gap)."""
    times, floors, scores = floor_scores(maps, wifi, unheard_dbm, unheard_std_db, max_age_ms)
    if scores.shape[1] == 0:
        return pd.DataFrame({"t_ms": times, "floor": None, "margin": np.nan})
    best = np.argmax(scores, axis=1)
    srt = np.sort(scores, axis=1)
    margin = srt[:, -1] - srt[:, -2] if scores.shape[1] > 1 else np.full(times.size, np.inf)
    return pd.DataFrame(
        {"t_ms": times, "floor": np.array(floors, dtype=object)[best], "margin": margin}
    )


def maps_from_database(db_maps: pd.DataFrame, building: str) -> dict[str, pd.DataFrame]:
    """Per-floor map tables of one building from the fingerprint database's ``maps`` table."""
    b = db_maps[db_maps["building"].astype(str) == str(building)]
    return {
        str(f): g.drop(columns=["building", "floor"]) for f, g in b.groupby("floor", observed=True)
    }
