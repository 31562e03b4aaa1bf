"""Synthetic WiFi data for tests and benchmarks: log-distance path-loss fields, walks, surveys.

RSS of AP ``a`` at ``p`` on floor ``f``::

    P0_a - 10 n_a log10(max(|p - p_a|, 1 m)) - floor_loss_db * |f - f_a| + shadow_a(p) + noise

with a smooth shadowing field per AP (random Fourier features, squared-exponential
covariance: the simulator's `pfsurvey.sim.fields.RandomField`). A reading below
``cutoff_dbm`` is not heard (absent from its scan).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pfsurvey.sim.fields import RandomField

__all__ = ["SyntheticAPs", "synthetic_aps", "serpentine_path", "synthetic_walk", "grid_survey"]


@dataclass(frozen=True)
class SyntheticAPs:
    """AP set: positions (m), floors, P0 (dBm at 1 m), path-loss exponents, shadowing fields.

    Attributes
    ----------
    bssid : (A,) str
    xy : (A, 2) float, m
    floor : (A,) int
    p0 : (A,) float, dBm at 1 m
    n : (A,) float, path-loss exponent
    freq_mhz : (A,) float, MHz
    shadow : tuple of A `pfsurvey.sim.fields.RandomField`
        Each AP's shadowing field, dB (all share their frequencies ``w``); empty fields
        (no features) when shadowing is off.
    floor_loss_db : float
        Loss per floor between reader and AP, dB.
    """

    bssid: np.ndarray
    xy: np.ndarray
    floor: np.ndarray
    p0: np.ndarray
    n: np.ndarray
    freq_mhz: np.ndarray
    shadow: tuple[RandomField, ...]
    floor_loss_db: float

    def _path_loss(self, d: np.ndarray, floor_gap: np.ndarray) -> np.ndarray:
        return (
            self.p0 - 10.0 * self.n * np.log10(np.maximum(d, 1.0)) - self.floor_loss_db * floor_gap
        )

    def mean_rss(self, xy: np.ndarray, floor: int = 0) -> np.ndarray:
        """Noise-free RSS at (n, 2) points of ``floor`` -> (n, A) dBm."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        d = np.hypot(xy[:, None, 0] - self.xy[None, :, 0], xy[:, None, 1] - self.xy[None, :, 1])
        v = self._path_loss(d, np.abs(floor - self.floor)[None, :])
        for a, field in enumerate(self.shadow):
            v[:, a] += field(xy)[:, 0]
        return v

    def rss_each(self, xy: np.ndarray, floor: int = 0) -> np.ndarray:
        """Noise-free RSS of AP ``i`` at point ``xy[i]``: (A, 2) -> (A,) dBm."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        v = self._path_loss(np.hypot(*(xy - self.xy).T), np.abs(floor - self.floor))
        for a, field in enumerate(self.shadow):
            v[a] += field(xy[a])[0, 0]
        return v


def synthetic_aps(
    rng: np.random.Generator,
    n_aps: int,
    bounds: tuple[float, float, float, float],
    n_floors: int = 1,
    shadow_sd_db: float = 3.0,
    shadow_len_m: float = 4.0,
    n_features: int = 24,
    floor_loss_db: float = 20.0,
    prefix: str = "ap",
) -> SyntheticAPs:
    """Draw APs uniformly over ``bounds`` (minx, miny, maxx, maxy) on ``n_floors`` floors."""
    x0, y0, x1, y1 = bounds
    xy = np.c_[rng.uniform(x0, x1, n_aps), rng.uniform(y0, y1, n_aps)]
    five = rng.random(n_aps) < 0.5
    k = n_features if shadow_sd_db > 0 else 0
    w = rng.normal(0.0, 1.0 / shadow_len_m, (2, k))
    bssid = np.array([f"{prefix}{i:04d}" for i in range(n_aps)], dtype=object)
    floor = rng.integers(0, n_floors, n_aps)
    p0 = np.where(five, -45.0, -38.0) + rng.normal(0, 2.0, n_aps)
    n = rng.normal(2.2, 0.15, n_aps)
    b = rng.uniform(0, 2 * np.pi, (n_aps, k))
    amp = rng.normal(0.0, shadow_sd_db * np.sqrt(2.0 / max(k, 1)), (n_aps, k))
    # one field per AP over the shared frequencies (drawn in this order: seeds keep their data)
    shadow = tuple(RandomField(w=w, b=b[a], a=amp[a][:, None]) for a in range(n_aps)) if k else ()
    return SyntheticAPs(
        bssid=bssid,
        xy=xy,
        floor=floor,
        p0=p0,
        n=n,
        freq_mhz=np.where(five, 5180.0, 2437.0),
        shadow=shadow,
        floor_loss_db=float(floor_loss_db),
    )


def serpentine_path(bounds: tuple[float, float, float, float], spacing_m: float) -> np.ndarray:
    """Waypoints of a back-and-forth path covering ``bounds`` with rows ``spacing_m`` apart."""
    x0, y0, x1, y1 = bounds
    pts = []
    for i, y in enumerate(np.arange(y0, y1 + 1e-9, spacing_m)):
        pts += [(x0, y), (x1, y)] if i % 2 == 0 else [(x1, y), (x0, y)]
    return np.array(pts)


def synthetic_walk(
    rng: np.random.Generator,
    aps: SyntheticAPs,
    waypoints: np.ndarray,
    floor: int = 0,
    speed_mps: float = 1.0,
    scan_s: float = 2.0,
    lag_max_s: float = 3.0,
    noise_db: float = 2.0,
    cutoff_dbm: float = -90.0,
    t0_ms: int = 1_000_000,
    rate_hz: float = 10.0,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Walk the waypoints at constant speed, scanning every ``scan_s``.

    Each heard AP's reading carries its own time: ``U(0, lag_max_s)`` before the scan
    completes (ILC20-like last-seen times), its RSS taken at the position of that time.

    Returns
    -------
    traj : DataFrame t_ms, x_m, y_m (at ``rate_hz``)
    wifi : DataFrame t_ms, scan_t_ms, bssid, ssid, rssi_dbm, freq_mhz
    """
    seg = np.hypot(*np.diff(waypoints, axis=0).T)
    cum = np.r_[0.0, np.cumsum(seg)]
    dur_s = cum[-1] / speed_mps
    tt = np.arange(0.0, dur_s, 1.0 / rate_hz)

    def pos(s):
        return np.c_[
            np.interp(s * speed_mps, cum, waypoints[:, 0]),
            np.interp(s * speed_mps, cum, waypoints[:, 1]),
        ]

    traj = pd.DataFrame(
        {
            "t_ms": t0_ms + np.round(tt * 1000).astype(np.int64),
            "x_m": pos(tt)[:, 0],
            "y_m": pos(tt)[:, 1],
        }
    )
    scans = np.arange(lag_max_s + 0.5, dur_s, scan_s)
    rows = []
    for st in scans:
        lag = rng.uniform(0.0, lag_max_s, len(aps.bssid))
        own = st - lag
        p = pos(own)
        v = aps.rss_each(p, floor) + rng.normal(0.0, noise_db, len(aps.bssid))
        heard = v > cutoff_dbm
        rows.append(
            pd.DataFrame(
                {
                    "t_ms": t0_ms + np.round(own[heard] * 1000).astype(np.int64),
                    "scan_t_ms": np.int64(t0_ms + round(st * 1000)),
                    "bssid": aps.bssid[heard],
                    "ssid": "synth",
                    "rssi_dbm": np.round(v[heard]),
                    "freq_mhz": aps.freq_mhz[heard],
                }
            )
        )
    wifi = (
        pd.concat(rows, ignore_index=True)
        if rows
        else pd.DataFrame(columns=["t_ms", "scan_t_ms", "bssid", "ssid", "rssi_dbm", "freq_mhz"])
    )
    return traj, wifi


def grid_survey(
    rng: np.random.Generator,
    aps: SyntheticAPs,
    points: np.ndarray,
    floor: int = 0,
    scans: int = 3,
    noise_db: float = 2.0,
    cutoff_dbm: float = -90.0,
) -> pd.DataFrame:
    """A manual survey: ``scans`` scans at each point -> point, x_m, y_m, bssid, rssi_dbm, scan, t_ms."""
    mu = aps.mean_rss(points, floor)
    rows = []
    for s in range(scans):
        v = mu + rng.normal(0.0, noise_db, mu.shape)
        i, a = np.nonzero(v > cutoff_dbm)
        rows.append(
            pd.DataFrame(
                {
                    "point": i,
                    "x_m": points[i, 0],
                    "y_m": points[i, 1],
                    "bssid": aps.bssid[a],
                    "rssi_dbm": np.round(v[i, a]),
                    "scan": s,
                    "t_ms": (i * scans + s).astype(np.int64) * 5000,
                }
            )
        )
    return pd.concat(rows, ignore_index=True)
