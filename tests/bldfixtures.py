"""A tiny hand-made building for pipeline tests (no simulator needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from shapely.geometry import LineString, box

from pfsurvey.floorplan.geojson import write_floorplan
from pfsurvey.io.building import (
    BuildingMeta,
    WalkMeta,
    floor_dir,
    walk_dir,
    write_building_toml,
    write_sensor,
    write_truth,
    write_walk_toml,
    write_wifi,
)

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"


def make_walk(
    bdir: Path,
    walk: str,
    floor: str,
    seed: int,
    n_s: float = 20.0,
    mag: bool = True,
    wifi: bool = True,
) -> None:
    """A straight 20 s walk along y = 2.5 inside a 20 m x 5 m box, 50 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, int(n_s * 1000), 20, dtype=np.int64) + 1_000_000
    n = t.size
    phase = 2 * np.pi * 1.8 * (t - t[0]) / 1000.0
    acc = np.c_[rng.normal(0, 0.2, n), rng.normal(0, 0.2, n), 9.81 + 1.5 * np.sin(phase)]
    gyr = np.c_[rng.normal(0, 0.01, n), rng.normal(0, 0.01, n), rng.normal(0, 0.01, n)]
    d = walk_dir(bdir, walk)
    write_sensor(d / "accel.parquet", "accel", t, acc)
    write_sensor(d / "gyro.parquet", "gyro", t, gyr)
    if mag:
        write_sensor(
            d / "mag.parquet", "mag", t, np.c_[np.full(n, 20.0), np.zeros(n), np.full(n, -40.0)]
        )
    if wifi:
        ts = t[::100]
        write_wifi(
            d / "wifi.parquet",
            pd.DataFrame(
                {
                    "t_ms": np.repeat(ts, 2),
                    "scan_t_ms": np.repeat(ts, 2),
                    "bssid": ["aa:00", "bb:00"] * ts.size,
                    "ssid": ["x", "y"] * ts.size,
                    "rssi_dbm": rng.normal(-60, 3, 2 * ts.size),
                    "freq_mhz": [2412.0, 5180.0] * ts.size,
                }
            ),
        )
    x = 1.0 + 0.9 * (t - t[0]) / 1000.0 * 0.5
    write_truth(d / "truth.parquet", pd.DataFrame({"t_ms": t, "x_m": x, "y_m": np.full(n, 2.5)}))
    write_walk_toml(
        d / "walk.toml",
        WalkMeta(
            id=walk,
            floor=floor,
            start_x_m=1.0,
            start_y_m=2.5,
            start_heading_rad=0.0,
            truth_kind="dense",
            source="test",
        ),
    )


def make_building(bdir: Path, walks=("w1", "w2"), bid: str = "tiny", **kw) -> BuildingMeta:
    walkable = box(0, 0, 20, 5)
    walls = [LineString(walkable.exterior.coords)]
    write_floorplan(
        floor_dir(bdir, "F1") / "floorplan.geojson",
        walkable,
        walls,
        rooms=[("corridor", walkable)],
        properties={"floor": "F1"},
    )
    for i, w in enumerate(walks):
        make_walk(bdir, w, "F1", seed=i, **kw)
    meta = BuildingMeta(id=bid, floors=("F1",), walks=tuple((w, "F1") for w in walks))
    write_building_toml(bdir, meta)
    return meta
