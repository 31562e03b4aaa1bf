"""Observations for the GP maps: every AP of a floor on one shared support.

Unheard policy (what an AP "not heard" means), chosen so that every AP of a floor is
observed at the same support points and the fit is one Cholesky with many right-hand sides:

1. Every scan says something about every AP of the floor: a heard AP gives its RSS at the
   position of its own reading time; an absent AP gives ``unheard_dbm`` (the sensor floor,
   -100 dBm) at the scan's position. These are the AP's *deposits*.
2. The support points are all deposit positions (of every AP), aggregated into lattice
   cells of ``support_m``. At a deposit position of another AP, AP ``a`` takes the value of
   its deposits linearly interpolated in time between the two nearest on the same walk (at
   the ends of a walk, the nearest): the walk is a 1-D transect along which the AP was
   sampled once per scan. Positions of one walk less than 250 ms apart are merged first
   (speed). The interpolated values are copies of nearby readings, not new readings:
   cells of about one scan interval (``support_m`` 2 m) and a floor on the fitted noise
   (``min_noise_std_db``) keep the fit from taking them as independent evidence.
3. A cell's value is the mean of its positions' values; its noise variance is
   ``sigma_n^2 / n_scans`` with ``n_scans`` the number of distinct scans in the cell (the
   same for every AP, so the kernel matrix is shared).

`pfsurvey.maps.locate` treats an AP absent from a scan the same way: as a reading of
``unheard_dbm`` (with extra spread ``locate.unheard_std_db`` because "not heard" only
bounds the RSS).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

__all__ = ["Observations", "build_observations", "band_of"]

_WALK_STRIDE = 10**14  # separates walks on one int64 time axis (ms spans are far shorter)
_EVENT_MS = 250  # support positions of one walk closer in time than this are merged


@dataclass(frozen=True)
class Observations:
    """Per-AP RSS at shared support points (see the module's unheard policy).

    Attributes
    ----------
    xy : (n, 2) float, m
        Support points (mean position of each occupied lattice cell).
    y : (n, A) float, dBm
    n_scans : (n,) int
        Distinct scans contributing to each point (noise variance ``sigma_n^2 / n_scans``).
    bssids : tuple of str, length A
    n_heard : (A,) int
        Heard readings of each AP.
    freq_mhz : (A,) float
        Median frequency of each AP's readings (NaN when unknown).
    """

    xy: np.ndarray
    y: np.ndarray
    n_scans: np.ndarray
    bssids: tuple[str, ...]
    n_heard: np.ndarray
    freq_mhz: np.ndarray

    def subset(self, cols: np.ndarray) -> Observations:
        cols = np.asarray(cols, dtype=int)
        return Observations(
            self.xy,
            self.y[:, cols],
            self.n_scans,
            tuple(self.bssids[i] for i in cols),
            self.n_heard[cols],
            self.freq_mhz[cols],
        )


def build_observations(
    readings: pd.DataFrame, unheard_dbm: float, support_m: float, min_points: int
) -> Observations:
    """Turn labelled readings (one or many walks) into shared-support observations.

    Parameters
    ----------
    readings : DataFrame
        Labelled readings (`pfsurvey.maps.survey.label_readings`): ``t_ms``, ``scan_t_ms``,
        ``bssid``, ``rssi_dbm``, ``x_m``, ``y_m``, ``scan_x_m``, ``scan_y_m`` and optional
        ``walk`` (source id; scans are identified by walk and ``scan_t_ms``) and ``freq_mhz``.
    unheard_dbm : float
        Value of an AP absent from a scan, dBm.
    support_m : float
        Lattice cell for aggregating support positions, m.
    min_points : int
        An AP needs this many heard readings to be mapped.

    Returns
    -------
    Observations
        With A = 0 columns when no AP qualifies.
    """
    r = readings
    walk = r["walk"].astype(str).to_numpy() if "walk" in r else np.full(len(r), "")
    walk_ids, walk_idx = np.unique(walk, return_inverse=True)
    t0 = int(min(r["t_ms"].min(), r["scan_t_ms"].min())) if len(r) else 0
    stride = np.int64(_WALK_STRIDE)
    key_read = walk_idx.astype(np.int64) * stride + (r["t_ms"].to_numpy(np.int64) - t0)
    key_scan_row = walk_idx.astype(np.int64) * stride + (r["scan_t_ms"].to_numpy(np.int64) - t0)
    bss = r["bssid"].astype(str).to_numpy()
    codes, uniq_b = pd.factorize(bss, sort=True)
    counts = np.bincount(codes, minlength=len(uniq_b))
    keep_ap = counts >= int(min_points)
    aps = np.asarray(uniq_b, dtype=object)[keep_ap]
    empty = Observations(
        np.empty((0, 2)), np.empty((0, 0)), np.empty(0, int), (), np.empty(0, int), np.empty(0)
    )
    if len(aps) == 0:
        return empty
    remap = np.full(len(uniq_b), -1)
    remap[keep_ap] = np.arange(len(aps))
    a_of_row = remap[codes]
    sel = a_of_row >= 0

    # scans: one row per (walk, scan time)
    scan_keys, first = np.unique(key_scan_row, return_index=True)
    scan_xy = np.c_[r["scan_x_m"].to_numpy(float)[first], r["scan_y_m"].to_numpy(float)[first]]
    scan_of_row = np.searchsorted(scan_keys, key_scan_row)

    # events = heard-reading positions of mapped APs + scan positions, merged per walk and
    # _EVENT_MS slot (positions that close in time are the same place)
    rx, ry = r["x_m"].to_numpy(float), r["y_m"].to_numpy(float)
    ev_key = np.r_[key_read[sel], scan_keys]
    ev_xy = np.r_[np.c_[rx[sel], ry[sel]], scan_xy]
    ev_scan = np.r_[scan_of_row[sel], np.arange(len(scan_keys))]
    _, uniq = np.unique(ev_key // _EVENT_MS, return_index=True)
    ev_key, ev_xy, ev_scan = ev_key[uniq], ev_xy[uniq], ev_scan[uniq]

    # lattice cells
    cij = np.floor(ev_xy / support_m).astype(np.int64)
    cij -= cij.min(axis=0)
    ckey = cij[:, 0] * (int(cij[:, 1].max()) + 1) + cij[:, 1]
    _, cell, cnt = np.unique(ckey, return_inverse=True, return_counts=True)
    cell = cell.ravel()
    n_cells = cnt.size
    cell_xy = np.c_[
        np.bincount(cell, ev_xy[:, 0], n_cells), np.bincount(cell, ev_xy[:, 1], n_cells)
    ]
    cell_xy /= cnt[:, None]
    n_scans = np.bincount(
        np.unique(cell * np.int64(len(scan_keys) + 1) + ev_scan) // np.int64(len(scan_keys) + 1),
        minlength=n_cells,
    )

    # per AP deposits and nearest-in-time fill
    rssi = r["rssi_dbm"].to_numpy(float)
    sel_rows = np.flatnonzero(sel)
    order = sel_rows[np.argsort(a_of_row[sel_rows], kind="stable")]
    bounds = np.searchsorted(a_of_row[order], np.arange(len(aps) + 1))
    y = np.empty((n_cells, len(aps)))
    n_heard = np.diff(bounds).astype(int)
    for a in range(len(aps)):
        rows = order[bounds[a] : bounds[a + 1]]
        heard_scans = np.zeros(len(scan_keys), bool)
        heard_scans[scan_of_row[rows]] = True
        dk = np.r_[key_read[rows], scan_keys[~heard_scans]]
        dv = np.r_[rssi[rows], np.full(int((~heard_scans).sum()), float(unheard_dbm))]
        o = np.argsort(dk, kind="stable")
        dk, dv = dk[o], dv[o]
        y[:, a] = np.bincount(cell, _interp_in_walk(ev_key, dk, dv), n_cells) / cnt
    if "freq_mhz" in r:
        fr = r["freq_mhz"].to_numpy(float)[order]
        freq = np.array([np.median(fr[bounds[a] : bounds[a + 1]]) for a in range(len(aps))])
    else:
        freq = np.full(len(aps), np.nan)
    return Observations(cell_xy, y, n_scans.astype(int), tuple(aps.tolist()), n_heard, freq)


def _interp_in_walk(key: np.ndarray, dk: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Linear interpolation in time of deposits ``(dk, dv)`` (sorted) at ``key``, never
    across walks: outside its walk's deposits a key takes the walk's nearest deposit."""
    j = np.searchsorted(dk, key)
    lo = np.clip(j - 1, 0, dk.size - 1)
    hi = np.clip(j, 0, dk.size - 1)
    walk = key // _WALK_STRIDE
    lo_ok = (dk[lo] // _WALK_STRIDE == walk) & (dk[lo] <= key)
    hi_ok = (dk[hi] // _WALK_STRIDE == walk) & (dk[hi] >= key)
    span = (dk[hi] - dk[lo]).astype(float)
    w = np.where(span > 0, (key - dk[lo]) / np.where(span > 0, span, 1.0), 0.0)
    both = dv[lo] + w * (dv[hi] - dv[lo])
    return np.where(lo_ok & hi_ok, both, np.where(lo_ok, dv[lo], dv[hi]))


def band_of(freq_mhz: np.ndarray) -> np.ndarray:
    """Frequency band label per AP: ``"2.4GHz"``, ``"5GHz"`` or ``"any"`` (unknown)."""
    f = np.asarray(freq_mhz, float)
    return np.where(np.isnan(f), "any", np.where(f < 4000.0, "2.4GHz", "5GHz"))
