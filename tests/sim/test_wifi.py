"""Issue 3 WiFi checks: RSS falls with distance and walls; scans, floors, cut-off."""

from __future__ import annotations

import numpy as np
import pandas as pd
import shapely

from pfsurvey.config.sim import SimConfig
from pfsurvey.floorplan.geojson import read_floorplan
from pfsurvey.io.building import floor_dir, read_table, read_wifi, walk_dir


def _reference_with_aps(bdir, fid):
    ref = read_table(floor_dir(bdir, fid) / "reference.parquet")
    aps = pd.concat([pd.read_parquet(p) for p in sorted((bdir / "floors").glob("*/aps.parquet"))])
    return ref.merge(aps, on="bssid"), aps


def test_rss_falls_with_distance_and_walls(office):
    bdir, _ = office
    df, _ = _reference_with_aps(bdir, "F1")
    same = df[df["floor"] == "F1"].copy()
    fp = read_floorplan(floor_dir(bdir, "F1") / "floorplan.geojson")
    # count walls crossed independently of the simulator, with shapely
    pairs = same[["x_m_x", "y_m_x", "x_m_y", "y_m_y"]].drop_duplicates()
    lines = shapely.linestrings(pairs.to_numpy().reshape(-1, 2, 2))
    tree = shapely.STRtree(list(fp.walls))
    hits = tree.query(lines, predicate="crosses")
    pairs["walls"] = np.bincount(hits[0], minlength=len(pairs))
    same = same.merge(pairs, on=["x_m_x", "y_m_x", "x_m_y", "y_m_y"])
    d = np.hypot(same["x_m_x"] - same["x_m_y"], same["y_m_x"] - same["y_m_y"])
    X = np.column_stack(
        [
            np.ones(len(same)),
            10 * np.log10(np.maximum(d, 1.0)),
            same["walls"],
            same["freq_mhz"] > 3000,
        ]
    )
    coef, *_ = np.linalg.lstsq(X, same["rssi_dbm"].to_numpy(), rcond=None)
    assert coef[1] < -1.0, coef  # dB per decade/10: falls with distance
    assert coef[2] < -1.0, coef  # falls with every wall crossed
    # same distance band, more walls -> weaker on average
    band = (d > 8) & (d < 12)
    m0 = same.loc[band & (same["walls"] == 0), "rssi_dbm"].mean()
    m2 = same.loc[band & (same["walls"] >= 2), "rssi_dbm"].mean()
    assert m2 < m0 - 3.0


def test_other_floor_aps_are_attenuated(office):
    bdir, _ = office
    df, _ = _reference_with_aps(bdir, "F1")
    d = np.hypot(df["x_m_x"] - df["x_m_y"], df["y_m_x"] - df["y_m_y"])
    near = d < 10
    own = df.loc[near & (df["floor"] == "F1"), "rssi_dbm"].mean()
    other = df.loc[near & (df["floor"] == "F2"), "rssi_dbm"].mean()
    assert other < own - 8.0
    assert (df["floor"] == "F2").any()  # but some are still heard (floor classification needs it)


def test_scans_and_cutoff(office):
    bdir, meta = office
    cfg = SimConfig()
    for wid, _ in meta.walks:
        w = read_wifi(walk_dir(bdir, wid) / "wifi.parquet")
        assert (w["t_ms"] == w["scan_t_ms"]).all()
        assert w["t_ms"].dtype == np.int64
        st = np.unique(w["scan_t_ms"].to_numpy())
        gaps = np.diff(st) / 1000.0
        assert gaps.min() >= cfg.scan_min_s - 0.011 and gaps.max() <= cfg.scan_max_s + 0.011
        assert 140 <= len(st) <= 300
        assert w["rssi_dbm"].between(cfg.hearing_cutoff_dbm, -20).all()
        assert np.all(w["rssi_dbm"] == np.round(w["rssi_dbm"]))
        assert not w.duplicated(["scan_t_ms", "bssid"]).any()
        assert set(w["freq_mhz"]) & {2412.0, 2437.0, 2462.0} and (w["freq_mhz"] > 5000).any()


def test_reference_survey_grid(office):
    bdir, _ = office
    cfg = SimConfig()
    ref = read_table(floor_dir(bdir, "F1") / "reference.parquet")
    assert list(ref.columns) == ["point", "x_m", "y_m", "bssid", "rssi_dbm", "scan", "t_ms"]
    pts = ref.groupby("point")[["x_m", "y_m"]].first().to_numpy()
    assert len(pts) > 150
    from scipy.spatial import cKDTree

    nn, _ = cKDTree(pts).query(pts, k=2)
    assert np.median(nn[:, 1]) == cfg.manual_grid_m
    assert ref.groupby("point")["scan"].nunique().median() == cfg.manual_scans
    # repeated scans at one point agree to within the temporal noise
    sd = ref.groupby(["point", "bssid"])["rssi_dbm"].std().dropna()
    assert 1.5 < sd.median() < 4.0


def test_shadowing_is_spatially_correlated(office):
    """Residuals of a distance/wall fit agree at neighbouring grid points (2 m), not far apart."""
    bdir, _ = office
    df, _ = _reference_with_aps(bdir, "F1")
    same = df[(df["floor"] == "F1") & (df["freq_mhz"] < 3000)]
    m = (
        same.groupby(["point", "bssid"])
        .agg(
            rss=("rssi_dbm", "mean"),
            x=("x_m_x", "first"),
            y=("y_m_x", "first"),
            ax=("x_m_y", "first"),
            ay=("y_m_y", "first"),
        )
        .reset_index()
    )
    fp = read_floorplan(floor_dir(bdir, "F1") / "floorplan.geojson")
    lines = shapely.linestrings(m[["x", "y", "ax", "ay"]].to_numpy().reshape(-1, 2, 2))
    hits = shapely.STRtree(list(fp.walls)).query(lines, predicate="crosses")
    walls = np.bincount(hits[0], minlength=len(m))
    d = np.hypot(m["x"] - m["ax"], m["y"] - m["ay"])
    m["logd"] = np.log10(np.maximum(d, 1.0))
    m["walls"] = walls
    from scipy.spatial import cKDTree

    near_r, far_r = [], []
    for _, g in m.groupby("bssid"):
        if len(g) < 20:
            continue
        xy = g[["x", "y"]].to_numpy()
        X = np.column_stack([np.ones(len(g)), g["logd"], g["walls"]])
        coef, *_ = np.linalg.lstsq(X, g["rss"].to_numpy(), rcond=None)
        res = g["rss"].to_numpy() - X @ coef  # per-AP fit: what is left is shadowing + noise
        pairs = cKDTree(xy).query_pairs(2.01, output_type="ndarray")
        if len(pairs) > 10:
            near_r.append(np.corrcoef(res[pairs[:, 0]], res[pairs[:, 1]])[0, 1])
        rng = np.random.default_rng(0)
        i, j = rng.integers(len(g), size=(2, 400))
        far = np.hypot(*(xy[i] - xy[j]).T) > 15
        if far.sum() > 30:
            far_r.append(np.corrcoef(res[i[far]], res[j[far]])[0, 1])
    assert np.median(near_r) > 0.3, np.median(near_r)
    assert np.median(near_r) > np.median(far_r) + 0.2
