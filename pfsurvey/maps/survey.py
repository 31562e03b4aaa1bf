"""Label WiFi readings with positions by time interpolation on a trajectory.

A WiFi table (see `pfsurvey.io.building`) has one row per (scan, BSSID): ``t_ms`` is the
reading's own time (ILC20: the last-seen time of that BSSID, seconds before the scan
completes), ``scan_t_ms`` the scan's completion time. Each reading is placed where the
trajectory was at its own time; a reading much older than its scan (``scan_t_ms - t_ms >
max_age_ms``) is stale (a cached result of an earlier sweep) and is dropped. Readings
outside the trajectory's time span are dropped too (no extrapolation).

Examples
--------
>>> import pandas as pd
>>> traj = pd.DataFrame({"t_ms": [0, 1000, 2000], "x_m": [0.0, 1.0, 2.0], "y_m": [0.0, 0.0, 0.0]})
>>> wifi = pd.DataFrame({"t_ms": [500, 1500, -3000], "scan_t_ms": [1000, 2000, 2000],
...                      "bssid": ["a", "b", "c"], "rssi_dbm": [-50.0, -60.0, -70.0]})
>>> label_readings(wifi, traj, max_age_ms=2000)[["bssid", "x_m"]].to_dict("list")
{'bssid': ['a', 'b'], 'x_m': [0.5, 1.5]}
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pfsurvey.trajectory import (
    interpolate_xy,  # re-exported: maps.locate and maps.positioning_accuracy use it
)

__all__ = ["interpolate_xy", "label_readings", "scan_positions", "SURVEY_COLUMNS"]

#: columns of a labelled-readings table (the published survey points keep the first five)
SURVEY_COLUMNS = [
    "t_ms",
    "bssid",
    "rssi_dbm",
    "x_m",
    "y_m",
    "scan_t_ms",
    "scan_x_m",
    "scan_y_m",
    "freq_mhz",
]


def label_readings(wifi: pd.DataFrame, traj: pd.DataFrame, max_age_ms: int) -> pd.DataFrame:
    """Give every WiFi reading the trajectory position at its own time.

    Parameters
    ----------
    wifi : DataFrame
        Columns ``t_ms`` (the reading's own time), ``bssid``, ``rssi_dbm``; optional
        ``scan_t_ms`` (scan completion; default ``t_ms``) and ``freq_mhz``.
    traj : DataFrame
        Columns ``t_ms``, ``x_m``, ``y_m`` on the same clock (a PF trajectory or truth).
    max_age_ms : int
        A reading with ``scan_t_ms - t_ms > max_age_ms`` is dropped.

    Returns
    -------
    DataFrame
        `SURVEY_COLUMNS`: the reading's time, BSSID, RSS (dBm) and position (m), the scan's
        time and position (where the AP-absent "unheard" evidence of that scan is placed),
        and ``freq_mhz`` (NaN when unknown); sorted by scan time then BSSID. Readings or
        scans outside the trajectory's time span are dropped.
    """
    w = wifi
    t = w["t_ms"].to_numpy(np.int64)
    scan_t = w["scan_t_ms"].to_numpy(np.int64) if "scan_t_ms" in w else t.copy()
    tt = traj["t_ms"].to_numpy(np.float64)
    order = np.argsort(tt, kind="stable")
    tx, ty = traj["x_m"].to_numpy(float)[order], traj["y_m"].to_numpy(float)[order]
    x, y, ok = interpolate_xy(t, tt[order], tx, ty)
    sx, sy, sok = interpolate_xy(scan_t, tt[order], tx, ty)
    fresh = (scan_t - t) <= int(max_age_ms)
    keep = ok & sok & fresh
    freq = w["freq_mhz"].to_numpy(float) if "freq_mhz" in w else np.full(len(w), np.nan)
    out = pd.DataFrame(
        {
            "t_ms": t[keep],
            "bssid": w["bssid"].astype(str).to_numpy()[keep],
            "rssi_dbm": w["rssi_dbm"].to_numpy(float)[keep],
            "x_m": x[keep],
            "y_m": y[keep],
            "scan_t_ms": scan_t[keep],
            "scan_x_m": sx[keep],
            "scan_y_m": sy[keep],
            "freq_mhz": freq[keep],
        }
    )
    return out.sort_values(["scan_t_ms", "bssid"], kind="stable").reset_index(drop=True)


def scan_positions(readings: pd.DataFrame) -> pd.DataFrame:
    """One row per scan of a labelled-readings table: ``scan_t_ms``, ``scan_x_m``, ``scan_y_m``."""
    return readings.groupby("scan_t_ms", sort=True)[["scan_x_m", "scan_y_m"]].first().reset_index()
