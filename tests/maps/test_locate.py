"""One-shot positioning and floor classification on synthetic maps."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pfsurvey.maps.floorclass import classify_floors
from pfsurvey.maps.locate import locate_scans, positioning_errors
from pfsurvey.maps.synthetic import synthetic_aps


def _map(aps, grid, floor=0, var=4.0, floor_dbm=-100.0):
    mu = np.maximum(aps.mean_rss(grid, floor), floor_dbm)
    g, a = np.meshgrid(np.arange(len(grid)), np.arange(len(aps.bssid)), indexing="ij")
    return pd.DataFrame(
        {
            "x_m": grid[g.ravel(), 0],
            "y_m": grid[g.ravel(), 1],
            "bssid": aps.bssid[a.ravel()],
            "mean_dbm": mu.ravel(),
            "var_db2": var,
        }
    )


def _scans(aps, pts, floor=0, rng=None, noise=0.0, cutoff=-90.0, t0=0):
    rows = []
    for i, p in enumerate(pts):
        v = aps.mean_rss(p[None, :], floor)[0]
        if rng is not None:
            v = v + rng.normal(0, noise, v.size)
        h = v > cutoff
        rows.append(
            pd.DataFrame(
                {
                    "t_ms": t0 + i * 1000,
                    "scan_t_ms": t0 + i * 1000,
                    "bssid": aps.bssid[h],
                    "rssi_dbm": v[h],
                }
            )
        )
    return pd.concat(rows, ignore_index=True)


def _grid(step=1.0, w=30.0, h=20.0):
    gx, gy = np.meshgrid(np.arange(0, w + 1e-9, step), np.arange(0, h + 1e-9, step))
    return np.c_[gx.ravel(), gy.ravel()]


def test_locate_recovers_known_positions_on_a_noise_free_map():
    rng = np.random.default_rng(0)
    aps = synthetic_aps(rng, 25, (0, 0, 30, 20), shadow_sd_db=0.0)
    grid = _grid()
    m = _map(aps, grid)
    pts = grid[rng.choice(len(grid), 30, replace=False)]
    wifi = _scans(aps, pts)
    for est in ("map", "mean"):
        out = locate_scans(m, wifi, unheard_dbm=-100.0, unheard_std_db=6.0, estimator=est)
        err = np.hypot(out["x_m"] - pts[:, 0], out["y_m"] - pts[:, 1])
        assert err.max() < (1e-9 if est == "map" else 0.5), est  # mean: within half a cell
    truth = pd.DataFrame({"t_ms": np.arange(30) * 1000, "x_m": pts[:, 0], "y_m": pts[:, 1]})
    assert positioning_errors(out, truth).max() < 0.5


def test_locate_with_noise_is_metre_level_and_skips_empty_scans():
    rng = np.random.default_rng(1)
    aps = synthetic_aps(rng, 30, (0, 0, 30, 20), shadow_sd_db=0.0)
    grid = _grid()
    m = _map(aps, grid, var=9.0)
    pts = rng.uniform([0, 0], [30, 20], (60, 2))
    wifi = _scans(aps, pts, rng=rng, noise=3.0)
    wifi = pd.concat(
        [
            wifi,
            pd.DataFrame(
                {"t_ms": [99_000], "scan_t_ms": [99_000], "bssid": ["unknown"], "rssi_dbm": [-40.0]}
            ),
        ]
    )
    out = locate_scans(m, wifi, -100.0, 6.0)
    assert len(out) == 61 and np.isnan(out["x_m"].iloc[-1]) and out["n_heard"].iloc[-1] == 0
    err = np.hypot(out["x_m"][:60] - pts[:, 0], out["y_m"][:60] - pts[:, 1])
    assert np.median(err) < 2.0


def test_floor_classifier_on_a_three_floor_building():
    rng = np.random.default_rng(2)
    aps = synthetic_aps(rng, 90, (0, 0, 30, 20), n_floors=3, floor_loss_db=20.0)
    grid = _grid(2.0)
    maps = {}
    for f in range(3):
        m = _map(aps, grid, floor=f, var=9.0)
        strong = m.groupby("bssid")["mean_dbm"].max() > -85.0  # APs heard on that floor
        maps[f"F{f}"] = m[m["bssid"].isin(strong[strong].index)]
    right = total = 0
    for f in range(3):
        pts = rng.uniform([0, 0], [30, 20], (40, 2))
        wifi = _scans(aps, pts, floor=f, rng=rng, noise=3.0, t0=f * 10**6)
        out = classify_floors(maps, wifi, -100.0, 6.0)
        right += int((out["floor"] == f"F{f}").sum())
        total += len(out)
    assert right / total >= 0.98
