"""Write simulated walks as GetSensorData logs (``simulate --format gsd``).

The log is what `pfsurvey.io.gsd` reads: a ``%`` header with the phone model, then ACCE,
GYRO and MAGN rows at the simulator's rate, WIFI rows (one line a reading; the reading's
time as the sensor timestamp, the scan's as the app time) and POSI taps (`sim_taps`) in
lat/lon through the floor's georeference, interleaved in time order.

Clocks: the sensor clock is the simulator's ``t_ms`` (printed to the millisecond, so it
comes back exactly); the app clock starts at 0 with the walk's first sample (``app = t_ms -
t_first``), so the importer's fitted offset is exactly ``t_first``. Values are printed to
5 decimals (m/s^2, rad/s, uT: as the app does), RSS and frequency as integers (the
simulator's already are). No AHRS or PRES rows: the simulator has no rotation vector and no
barometer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pfsurvey.files import atomic_write_bytes
from pfsurvey.io.georef import Georef

__all__ = ["SIM_ORIGIN", "SIM_MODEL", "sim_georef", "sim_taps", "gsd_text", "write_gsd_log"]

#: WGS-84 origin of every simulated floor frame (a plausible indoor site), deg
SIM_ORIGIN = (49.4478, 11.0847)
#: the "phone model" a simulated log names in its header
SIM_MODEL = "pfsurvey-sim"
#: decimals of the sensor values printed
VALUE_DECIMALS = 5


def sim_georef(north_deg: float) -> Georef:
    """The georeference of a simulated floor whose magnetic north is ``north_deg``.

    The simulator's magnetic north is drawn at random in the floor frame; the frame is
    rotated so that true north coincides with it (``Georef.true_north_deg == north_deg``:
    no declination), about `SIM_ORIGIN`.
    """
    rot = (90.0 - float(north_deg) + 180.0) % 360.0 - 180.0
    return Georef(SIM_ORIGIN[0], SIM_ORIGIN[1], round(rot, 6))


def sim_taps(truth: pd.DataFrame, every_s: float = 10.0) -> pd.DataFrame:
    """The surveyor's taps along a simulated walk: truth samples every ``every_s`` seconds.

    Parameters
    ----------
    truth : DataFrame
        The walk's dense truth: t_ms (int64, increasing), x_m, y_m.
    every_s : float
        Seconds between taps; the first and last truth samples are always tapped.

    Returns
    -------
    DataFrame
        t_ms, x_m, y_m of the taps, in time order (exact positions, no tap error).
    """
    t = truth["t_ms"].to_numpy(np.int64)
    want = np.arange(t[0], t[-1], every_s * 1000.0)
    idx = np.unique(np.r_[np.searchsorted(t, want), len(t) - 1])
    return truth.iloc[idx][["t_ms", "x_m", "y_m"]].reset_index(drop=True)


def _secs(t_ms: np.ndarray) -> list[str]:
    """Non-negative int ms -> ``"s.mmm"`` strings (exact)."""
    q, r = np.divmod(np.asarray(t_ms, np.int64), 1000)
    return [f"{a}.{b:03d}" for a, b in zip(q.tolist(), r.tolist())]


def _sensor_lines(ty: str, t_ms: np.ndarray, t_first: int, xyz: np.ndarray) -> list[str]:
    v = np.round(np.asarray(xyz, np.float64), VALUE_DECIMALS) + 0.0  # no "-0.00000"
    f = f"{{:.{VALUE_DECIMALS}f}}"
    app, sen = _secs(t_ms - t_first), _secs(t_ms)
    return [
        f"{ty};{a};{s};{f.format(x)};{f.format(y)};{f.format(z)};3"
        for a, s, (x, y, z) in zip(app, sen, v.tolist())
    ]


def gsd_text(
    t_ms: np.ndarray,
    accel: np.ndarray,
    gyro: np.ndarray,
    mag: np.ndarray | None,
    wifi: pd.DataFrame,
    taps: pd.DataFrame,
    georef: Georef,
    floor_value: str,
    building: str,
) -> str:
    """The text of a GetSensorData log of one simulated walk.

    Parameters
    ----------
    t_ms : (n,) int64
        Sample times of accel, gyro and mag (the sensor clock), ms.
    accel, gyro, mag : (n, 3) float64
        m/s^2, rad/s, uT (phone frame); mag may be None.
    wifi : DataFrame
        The simulator's WiFi table (t_ms, scan_t_ms, bssid, ssid, rssi_dbm, freq_mhz).
    taps : DataFrame
        t_ms, x_m, y_m of the POSI taps (floor frame), e.g. `sim_taps`.
    georef : Georef
        The floor's georeference (floor metres -> lat/lon).
    floor_value, building : str
        The POSI floor and building fields.
    """
    t_ms = np.asarray(t_ms, np.int64)
    t_first = int(t_ms[0])
    blocks: list[tuple[np.ndarray, list[str]]] = [
        (t_ms, _sensor_lines("ACCE", t_ms, t_first, accel)),
        (t_ms, _sensor_lines("GYRO", t_ms, t_first, gyro)),
    ]
    if mag is not None:
        blocks.append((t_ms, _sensor_lines("MAGN", t_ms, t_first, mag)))
    if len(wifi):
        scan = wifi["scan_t_ms"].to_numpy(np.int64)
        app, sen = _secs(scan - t_first), _secs(wifi["t_ms"].to_numpy(np.int64))
        lines = [
            f"WIFI;{a};{s};{ssid};{bssid};{int(round(fq))};{int(round(r))}"
            for a, s, ssid, bssid, fq, r in zip(
                app,
                sen,
                wifi["ssid"].astype(str),
                wifi["bssid"].astype(str),
                wifi["freq_mhz"].to_numpy(float),
                wifi["rssi_dbm"].to_numpy(float),
            )
        ]
        blocks.append((scan, lines))
    if len(taps):
        tt = taps["t_ms"].to_numpy(np.int64)
        lat, lon = georef.to_wgs84(taps["x_m"].to_numpy(float), taps["y_m"].to_numpy(float))
        app = _secs(tt - t_first)
        lines = [
            f"POSI;{a};{k + 1};{la:.10f};{lo:.10f};{floor_value};{building}"
            for k, (a, la, lo) in enumerate(zip(app, np.atleast_1d(lat), np.atleast_1d(lon)))
        ]
        blocks.append((tt, lines))
    times = np.concatenate([b[0] for b in blocks])
    lines_all = [ln for b in blocks for ln in b[1]]
    order = np.argsort(times, kind="stable")
    header = [
        "% LogFile created by pfsurvey's simulator in the 'GetSensorData' App's format (v2.x).",
        "% Phone used for this logfile:",
        "% Manufacturer:            \tpfsurvey",
        f"% Model:                   \t{SIM_MODEL}",
        "% LogFile Data format: see pfsurvey/io/gsd.py",
        "% ",
    ]
    return "\n".join(header + [lines_all[i] for i in order.tolist()]) + "\n"


def write_gsd_log(path: str | Path, text: str) -> None:
    """Write a log's text atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))
