"""Issue 3 sensor checks: steps detectable, gyro drifts, magnetic field stable yet varying."""

from __future__ import annotations

import numpy as np

from pfsurvey.io.building import read_building, read_sensor, read_truth, read_walk_toml, walk_dir
from pfsurvey.sim import simulate_building


def count_steps(t_s: np.ndarray, acc: np.ndarray) -> int:
    """Independent, deliberately simple step counter: threshold crossings with hysteresis.

    The accelerometer magnitude is smoothed with a 0.2 s moving average; a step is an
    upward crossing of gravity + 0.8 m/s^2 after the signal has fallen below gravity,
    at least 0.3 s after the previous step.
    """
    mag = np.linalg.norm(acc, axis=1)
    rate = 1.0 / np.median(np.diff(t_s))
    k = max(1, int(round(0.2 * rate)))
    sm = np.convolve(mag, np.ones(k) / k, mode="same")
    g = np.median(mag)
    steps, armed, last = 0, True, -1.0
    for ti, v in zip(t_s, sm):
        if armed and v > g + 0.8 and ti - last >= 0.3:
            steps += 1
            armed = False
            last = ti
        elif not armed and v < g:
            armed = True
    return steps


def test_step_counter_finds_true_steps_within_3_percent(office):
    bdir, meta = office
    for wid, _ in meta.walks:
        wd = walk_dir(bdir, wid)
        a = read_sensor(wd / "accel.parquet", "accel")
        true = read_walk_toml(wd / "walk.toml").extra["true_steps"]
        found = count_steps(a["t_ms"].to_numpy() / 1000.0, a[["x", "y", "z"]].to_numpy())
        assert abs(found - true) <= 0.03 * true, (wid, found, true)


def test_step_count_and_gait_ranges(office):
    bdir, meta = office
    for wid, _ in meta.walks:
        extra = read_walk_toml(walk_dir(bdir, wid) / "walk.toml").extra
        assert 780 <= extra["true_steps"] <= 1000, extra
        assert 0.6 <= extra["step_length_m"] <= 0.85
        assert 1.0 - 1e-3 <= extra["speed_ms"] <= 1.5 + 1e-3  # the walker's pace on straights


def test_step_counter_at_50_hz(tmp_path):
    simulate_building(
        tmp_path / "b",
        seed=2,
        floors=1,
        walks_per_floor=1,
        duration_s=120.0,
        rate_hz=50,
        layout="small",
    )
    wd = walk_dir(tmp_path / "b", "F1_w01")
    a = read_sensor(wd / "accel.parquet", "accel")
    assert np.all(np.diff(a["t_ms"].to_numpy()) == 20)
    true = read_walk_toml(wd / "walk.toml").extra["true_steps"]
    found = count_steps(a["t_ms"].to_numpy() / 1000.0, a[["x", "y", "z"]].to_numpy())
    assert abs(found - true) <= 0.03 * true


def test_gravity_on_z_with_small_tilt(office):
    bdir, meta = office
    a = read_sensor(walk_dir(bdir, meta.walks[0][0]) / "accel.parquet", "accel")
    still = a.iloc[:300][["x", "y", "z"]].to_numpy()  # the walk starts standing still
    m = still.mean(axis=0)
    assert abs(np.linalg.norm(m) - 9.81) < 0.2
    tilt = np.degrees(np.arccos(m[2] / np.linalg.norm(m)))
    assert 0.5 < tilt < 10.0


def test_plain_gyro_integration_drifts_more_than_10_degrees(walk10):
    _, w = walk10
    traj = w["traj"]
    t = traj.t_s
    assert t[-1] >= 599.0
    integrated = np.cumsum(w["gyro"][:, 2]) * np.diff(t, prepend=t[0] - (t[1] - t[0]))
    true = traj.heading - traj.heading[0]
    drift = np.degrees(np.abs(integrated[-1] - true[-1]))
    assert drift > 10.0, drift
    # and the gyro does carry the turns: over the first 10 s of turning it tracks truth closely
    err_early = np.degrees(np.abs(integrated - true))[t < 30].max()
    assert err_early < 20.0


def test_gyro_bias_in_range(office):
    bdir, meta = office
    for wid, _ in meta.walks:
        b = abs(read_walk_toml(walk_dir(bdir, wid) / "walk.toml").extra["gyro_bias_start_degs"])
        assert 0.04 <= b <= 0.6


def test_magnetic_revisits_agree_and_corridor_varies(walk10):
    floor, w = walk10
    xy = w["traj"].xy
    t = w["traj"].t_s
    mag = np.linalg.norm(w["mag"], axis=1)
    from scipy.spatial import cKDTree

    tree = cKDTree(xy[::5])
    pairs = np.array(sorted(tree.query_pairs(0.05)))
    i, j = pairs[:, 0] * 5, pairs[:, 1] * 5
    revisit = np.abs(t[i] - t[j]) > 20.0
    assert revisit.sum() > 50
    diff = mag[i[revisit]] - mag[j[revisit]]
    noise = 0.4  # SimConfig.mag_noise_ut: |B| noise sd ~ 0.4, difference sd ~ 0.57
    assert np.median(np.abs(diff)) < 2.5 * noise * np.sqrt(2), np.median(np.abs(diff))
    # along the corridor the magnitude varies by more than 5 uT
    rooms = floor.layout.room_of(xy[:, 0], xy[:, 1])
    corr = rooms == "corridor"
    sm = np.convolve(mag, np.ones(25) / 25, mode="same")
    assert np.ptp(sm[corr]) > 5.0
    # and a single straight corridor pass already varies by > 5 uT
    yc = floor.layout.room("corridor").polygon.centroid.y
    run = corr & (np.abs(xy[:, 1] - yc) < 0.5)
    assert np.ptp(sm[run]) > 5.0


def test_truth_on_sensor_clock(office):
    bdir, meta = office
    wd = walk_dir(bdir, meta.walks[0][0])
    a = read_sensor(wd / "accel.parquet", "accel")
    tr = read_truth(wd / "truth.parquet")
    ta = a["t_ms"].to_numpy()
    assert ta.dtype == np.int64 and np.all(np.diff(ta) == 10) and np.all(ta % 10 == 0)
    assert tr["t_ms"].iloc[0] == ta[0] and tr["t_ms"].iloc[-1] <= ta[-1]
    assert ta[-1] - ta[0] == 600_000 - 10
    assert len(read_building(bdir).walks) == 4


def naive_pdr(t_s, acc, gyro_z, x0, y0, h0, step_m=0.75):
    """Dead reckoning: threshold steps of fixed length along the integrated gyro heading."""
    mag = np.linalg.norm(acc, axis=1)
    rate = 1.0 / np.median(np.diff(t_s))
    k = max(1, int(round(0.2 * rate)))
    sm = np.convolve(mag, np.ones(k) / k, mode="same")
    g = np.median(mag)
    heading = h0 + np.cumsum(gyro_z) / rate
    times, armed, last = [], True, -1.0
    for i, (ti, v) in enumerate(zip(t_s, sm)):
        if armed and v > g + 0.8 and ti - last >= 0.3:
            times.append(i)
            armed, last = False, ti
        elif not armed and v < g:
            armed = True
    h = heading[times]
    xy = np.array([x0, y0]) + np.cumsum(step_m * np.column_stack([np.cos(h), np.sin(h)]), axis=0)
    return t_s[times], xy


def test_dead_reckoning_alone_is_far_off(office):
    """Issue 3: if plain PDR got ~1 m, the simulator would be too easy."""
    bdir, meta = office
    for wid, _ in meta.walks:
        wd = walk_dir(bdir, wid)
        a = read_sensor(wd / "accel.parquet", "accel")
        g = read_sensor(wd / "gyro.parquet", "gyro")
        m = read_walk_toml(wd / "walk.toml")
        tr = read_truth(wd / "truth.parquet")
        t = a["t_ms"].to_numpy() / 1000.0
        tt = tr["t_ms"].to_numpy() / 1000.0

        def error(step_m):
            ts, xy = naive_pdr(
                t,
                a[["x", "y", "z"]].to_numpy(),
                g["z"].to_numpy(),
                m.start_x_m,
                m.start_y_m,
                m.extra["true_start_heading_rad"],
                step_m,
            )
            return np.hypot(
                xy[:, 0] - np.interp(ts, tt, tr["x_m"]), xy[:, 1] - np.interp(ts, tt, tr["y_m"])
            )

        # with the walker's true mean step length, the first 20 steps are close: the data agree ...
        early = error(m.extra["step_length_m"])[:20]
        assert np.median(early) < 1.5, (wid, early)
        # ... but the paper's fixed 0.75 m and the raw gyro drift far away over the walk
        assert np.median(error(0.75)) > 3.0, wid
