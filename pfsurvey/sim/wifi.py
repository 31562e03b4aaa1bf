"""WiFi access points and RSS scans.

Model, per BSSID ``b`` (an AP radio: 2.4 or 5 GHz, one per SSID) heard at receiver ``r``::

    rss = tx_b - 10 n_b log10(max(d, 1 m)) - wall_db(band) * walls(ap, r)
          - floor_db(band) * |floor(ap) - floor(r)| + shadow_ap,band(r) - body + noise

``d`` is the 3-D distance (floors ``floor_height_m`` apart, APs ``ap_height_m`` above the
phone), ``walls`` the number of wall
segments the straight line AP -> receiver crosses on the receiver's floor plan (for an AP
on another floor the receiver's plan stands in for the path), ``shadow`` a per-AP,
per-band smooth random field (``shadow_sd_db``, ``shadow_corr_m``) fixed in time, ``body``
the surveyor's body loss ``body_loss_db * (1 - cos(angle between the phone heading and
the AP direction)) / 2`` and ``noise`` white (``rss_noise_db``). Values are clipped at the
``rss_floor_dbm`` sensor floor, rounded to integer dBm (phones report integers); readings
below ``hearing_cutoff_dbm`` and a random ``miss_prob`` share are not reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pfsurvey.config.sim import SimConfig
from pfsurvey.sim.fields import RandomField, random_field
from pfsurvey.sim.geometry import count_crossings
from pfsurvey.sim.layout import FloorLayout

__all__ = ["AccessPoints", "place_aps", "rss", "scan_table", "scan_times"]

CH24 = (2412.0, 2437.0, 2462.0)
CH5 = (5180.0, 5200.0, 5220.0, 5240.0, 5260.0, 5280.0, 5300.0, 5320.0, 5500.0, 5540.0, 5580.0)
SSIDS = ("PFS-Staff", "PFS-Guest")


@dataclass(frozen=True)
class AccessPoints:
    """All BSSIDs of a building (one row per radio/SSID).

    Attributes
    ----------
    bssid, ssid : (m,) str
    freq_mhz, x_m, y_m, tx_dbm, path_loss_exp, wall_db, floor_db : (m,) float
    ap, floor_index, field : (m,) int
        AP number, floor of the AP (0-based), index into ``fields``.
    fields : tuple of RandomField
        Shadowing, one per (AP, band).
    """

    bssid: np.ndarray
    ssid: np.ndarray
    freq_mhz: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    tx_dbm: np.ndarray
    path_loss_exp: np.ndarray
    wall_db: np.ndarray
    floor_db: np.ndarray
    ap: np.ndarray
    floor_index: np.ndarray
    field: np.ndarray
    fields: tuple[RandomField, ...]

    def __len__(self) -> int:
        return len(self.bssid)

    def table(self, floors: list[str]) -> pd.DataFrame:
        return pd.DataFrame(
            {
                "bssid": self.bssid,
                "ssid": self.ssid,
                "freq_mhz": self.freq_mhz,
                "ap": self.ap,
                "floor": [floors[i] for i in self.floor_index],
                "x_m": self.x_m,
                "y_m": self.y_m,
                "tx_dbm": self.tx_dbm,
                "path_loss_exp": self.path_loss_exp,
                "wall_db": self.wall_db,
                "floor_db": self.floor_db,
            }
        )


def _spread_points(layout: FloorLayout, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` well-spread points inside the floor, at least 0.5 m from walls (farthest-point)."""
    import shapely

    minx, miny, maxx, maxy = layout.walkable.bounds
    cand = np.column_stack([rng.uniform(minx, maxx, 1500), rng.uniform(miny, maxy, 1500)])
    inside = shapely.contains_xy(layout.walkable, cand[:, 0], cand[:, 1])
    walls = shapely.MultiLineString(layout.walls.reshape(-1, 2, 2).tolist())
    far = shapely.distance(shapely.points(cand), walls) > 0.5
    cand = cand[inside & far]
    pick = [int(rng.integers(len(cand)))]
    d = np.hypot(*(cand - cand[pick[0]]).T)
    for _ in range(n - 1):
        j = int(np.argmax(d))
        pick.append(j)
        d = np.minimum(d, np.hypot(*(cand - cand[j]).T))
    return cand[pick]


def place_aps(
    layouts: list[FloorLayout], rng: np.random.Generator, cfg: SimConfig | None = None
) -> AccessPoints:
    """Place APs on every floor (one per ``ap_area_m2``), each with 2.4 and 5 GHz radios
    broadcasting each SSID in `SSIDS`."""
    cfg = cfg or SimConfig()
    rows: dict[str, list] = {
        k: []
        for k in (
            "bssid",
            "ssid",
            "freq_mhz",
            "x_m",
            "y_m",
            "tx_dbm",
            "path_loss_exp",
            "wall_db",
            "floor_db",
            "ap",
            "floor_index",
            "field",
        )
    }
    fields = []
    ap = 0
    used = set()
    for fi, lay in enumerate(layouts):
        n = max(4, int(round(lay.walkable.area / cfg.ap_area_m2)))
        for x, y in _spread_points(lay, n, rng):
            n_exp = cfg.path_loss_exp + rng.normal(0.0, cfg.path_loss_exp_sd)
            for tx, wall, flo, chans in (
                (cfg.tx_24_dbm, cfg.wall_24_db, cfg.floor_24_db, CH24),
                (cfg.tx_5_dbm, cfg.wall_5_db, cfg.floor_5_db, CH5),
            ):
                fields.append(random_field(rng, cfg.shadow_sd_db, cfg.shadow_corr_m, 1, 48))
                freq = float(rng.choice(chans))
                txb = tx + rng.normal(0.0, cfg.tx_sd_db)
                for ssid in SSIDS:
                    while True:
                        mac = rng.integers(0, 256, size=6)
                        mac[0] = (mac[0] & 0xFC) | 0x02  # locally administered, unicast
                        s = ":".join(f"{int(v):02x}" for v in mac)
                        if s not in used:
                            used.add(s)
                            break
                    for k, v in (
                        ("bssid", s),
                        ("ssid", ssid),
                        ("freq_mhz", freq),
                        ("x_m", x),
                        ("y_m", y),
                        ("tx_dbm", txb),
                        ("path_loss_exp", n_exp),
                        ("wall_db", wall),
                        ("floor_db", flo),
                        ("ap", ap),
                        ("floor_index", fi),
                        ("field", len(fields) - 1),
                    ):
                        rows[k].append(v)
            ap += 1
    arr = {k: np.asarray(v) for k, v in rows.items()}
    return AccessPoints(fields=tuple(fields), **arr)


def rss(
    aps: AccessPoints,
    xy: np.ndarray,
    floor_index: int,
    heading: np.ndarray,
    walls: np.ndarray,
    rng: np.random.Generator,
    cfg: SimConfig | None = None,
) -> np.ndarray:
    """Reported RSS (m, n_bssid) dBm at receiver positions ``xy`` (m, 2); NaN = not reported.

    Parameters
    ----------
    heading : (m,) float, rad
        Phone heading at each scan (body loss).
    walls : (w, 4) float
        The receiver floor's wall segments.
    """
    cfg = cfg or SimConfig()
    xy = np.asarray(xy, float).reshape(-1, 2)
    m, nb = len(xy), len(aps)
    # geometry per physical AP, then broadcast to its BSSIDs
    ap_ids, first = np.unique(aps.ap, return_index=True)
    apx, apy, apf = aps.x_m[first], aps.y_m[first], aps.floor_index[first]
    P = np.repeat(xy, len(ap_ids), axis=0)
    Q = np.tile(np.column_stack([apx, apy]), (m, 1))
    walls_n = count_crossings(P, Q, walls).reshape(m, len(ap_ids))
    col = np.searchsorted(ap_ids, aps.ap)
    dx = apx[None, :] - xy[:, 0:1]
    dy = apy[None, :] - xy[:, 1:2]
    dz = (apf - floor_index)[None, :] * cfg.floor_height_m + cfg.ap_height_m
    d = np.sqrt(dx**2 + dy**2 + dz**2)[:, col]
    nfl = np.abs(apf - floor_index)[None, :][:, col]
    ang = np.arctan2(dy, dx)[:, col] - np.asarray(heading, float).reshape(-1, 1)
    body = cfg.body_loss_db * (1 - np.cos(ang)) / 2
    shadow = np.column_stack([f(xy)[:, 0] for f in aps.fields])[:, aps.field]
    r = (
        aps.tx_dbm[None, :]
        - 10 * aps.path_loss_exp[None, :] * np.log10(np.maximum(d, 1.0))
        - aps.wall_db[None, :] * walls_n[:, col]
        - aps.floor_db[None, :] * nfl
        + shadow
        - body
        + rng.normal(0.0, cfg.rss_noise_db, size=(m, nb))
    )
    r = np.round(np.maximum(r, cfg.rss_floor_dbm))
    heard = (r >= cfg.hearing_cutoff_dbm) & (rng.random((m, nb)) >= cfg.miss_prob)
    return np.where(heard, r, np.nan)


def scan_times(
    duration_s: float, rng: np.random.Generator, cfg: SimConfig | None = None
) -> np.ndarray:
    """Scan completion times, s: first after 0.5-2 s, then every U(scan_min_s, scan_max_s)."""
    cfg = cfg or SimConfig()
    n = int(duration_s / cfg.scan_min_s) + 2
    t = (
        rng.uniform(0.5, 2.0)
        + np.r_[0.0, np.cumsum(rng.uniform(cfg.scan_min_s, cfg.scan_max_s, n))]
    )
    return t[t < duration_s]


def scan_table(aps: AccessPoints, values: np.ndarray, t_ms: np.ndarray) -> pd.DataFrame:
    """Long WiFi table (t_ms, scan_t_ms, bssid, ssid, rssi_dbm, freq_mhz) from ``values`` (m, n_bssid)."""
    i, j = np.nonzero(~np.isnan(values))
    t = np.asarray(t_ms, np.int64)[i]
    return pd.DataFrame(
        {
            "t_ms": t,
            "scan_t_ms": t,
            "bssid": aps.bssid[j],
            "ssid": aps.ssid[j],
            "rssi_dbm": values[i, j].astype(float),
            "freq_mhz": aps.freq_mhz[j],
        }
    )
