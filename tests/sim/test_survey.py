"""Issue 3 surveyor checks: guideline coverage, speeds, pauses, rooms in the truth."""

from __future__ import annotations

import numpy as np

from pfsurvey.floorplan.geojson import read_floorplan
from pfsurvey.io.building import floor_dir, read_table, read_truth, read_walk_toml, walk_dir


def test_walks_of_a_floor_enter_every_room(office):
    bdir, meta = office
    for fid in meta.floors:
        fp = read_floorplan(floor_dir(bdir, fid) / "floorplan.geojson")
        rooms = {n for n, _ in fp.rooms}
        seen = set()
        for wid in meta.walks_on(fid):
            seen |= set(read_truth(walk_dir(bdir, wid) / "truth.parquet")["room"])
        assert seen == rooms, rooms - seen


def test_corridor_walked_both_ways_and_parts_repeated(office):
    bdir, meta = office
    wid = meta.walks[0][0]
    tr = read_truth(walk_dir(bdir, wid) / "truth.parquet")
    c = tr[tr["room"] == "corridor"]
    vx = np.diff(c["x_m"].to_numpy()) * 10  # 10 Hz truth
    assert (vx > 0.8).sum() > 100 and (vx < -0.8).sum() > 100
    # parts of the path are repeated: many points are revisited (within 0.5 m, > 30 s later)
    from scipy.spatial import cKDTree

    xy = tr[["x_m", "y_m"]].to_numpy()
    t = tr["t_ms"].to_numpy() / 1000.0
    pairs = cKDTree(xy).query_pairs(0.5, output_type="ndarray")
    far = pairs[np.abs(t[pairs[:, 0]] - t[pairs[:, 1]]) > 30.0]
    revisited = np.zeros(len(xy), bool)
    revisited[far.ravel()] = True
    assert revisited.mean() > 0.1, revisited.mean()


def test_walk_passes_near_everywhere(office):
    """Guideline: within 1-2 m of everywhere (all walks of a floor together)."""
    bdir, meta = office
    fid = meta.floors[0]
    ref = read_table(floor_dir(bdir, fid) / "reference.parquet")
    pts = ref.groupby("point")[["x_m", "y_m"]].first().to_numpy()
    xy = np.vstack(
        [
            read_truth(walk_dir(bdir, w) / "truth.parquet")[["x_m", "y_m"]].to_numpy()
            for w in meta.walks_on(fid)
        ]
    )
    from scipy.spatial import cKDTree

    d, _ = cKDTree(xy).query(pts)
    assert np.quantile(d, 0.95) < 2.0 and d.max() < 3.0


def test_speed_pauses_and_start(office):
    bdir, meta = office
    wid, fid = meta.walks[0]
    tr = read_truth(walk_dir(bdir, wid) / "truth.parquet")
    steps = read_table(walk_dir(bdir, wid) / "truth_steps.parquet")
    assert steps["length_m"].between(0.6, 0.85).all()
    assert steps["length_m"].std() > 0.01  # per-step variation
    xy = tr[["x_m", "y_m"]].to_numpy()
    v = np.hypot(*np.diff(xy, axis=0).T) * 10
    moving = v[v > 0.3]
    assert 0.9 < np.median(moving) < 1.5
    assert (v < 0.05).sum() > 100  # pauses: over 10 s standing in total
    m = read_walk_toml(walk_dir(bdir, wid) / "walk.toml")
    assert (m.start_x_m, m.start_y_m) == (round(xy[0, 0], 6), round(xy[0, 1], 6))
    assert m.truth_kind == "dense" and m.source == "sim" and m.start_room == tr["room"].iloc[0]
    # start heading = direction of the first move
    k = np.flatnonzero(v > 0.3)[0]
    d = xy[k + 3] - xy[k]
    assert m.start_heading_rad is None  # withheld by default, as a real surveyor's
    h0 = m.extra["true_start_heading_rad"]
    assert abs(np.angle(np.exp(1j * (np.arctan2(d[1], d[0]) - h0)))) < 0.35
