"""Step detection and PDR: synthetic walks at 50/100 Hz, a tilted phone, a real ILC20 walk."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from steps_synth import synth_walk

from pfsurvey.steps.detection import detect_steps, uniform_grid
from pfsurvey.steps.pdr import STEP_COLUMNS, pdr_table, pdr_track, position_times, yaw_rate

DATA = Path(__file__).parent / "data"
LEGS = [(40, 90), (30, 90), (40, -90), (20, 0)]


@pytest.mark.parametrize("rate_hz", [50, 100])
@pytest.mark.parametrize("seed", [0, 1])
def test_step_count_within_3_percent(rate_hz, seed):
    w = synth_walk(LEGS, rate_hz=rate_hz, seed=seed, cadence_hz=1.6 + 0.3 * seed)
    st = detect_steps(w["t_ms"], w["acc"])
    n_true = w["step_t_ms"].size
    assert abs(st.size - n_true) <= 0.03 * n_true
    # each detected step lies near a true one
    d = np.abs(st[:, None] - w["step_t_ms"][None, :]).min(axis=1)
    assert np.median(d) < 60


def test_no_steps_while_standing():
    rng = np.random.default_rng(3)
    t = np.arange(0, 20_000, 20, dtype=np.int64)
    acc = np.c_[
        rng.normal(0, 0.05, t.size), rng.normal(0, 0.05, t.size), 9.81 + rng.normal(0, 0.1, t.size)
    ]
    assert detect_steps(t, acc).size == 0


def test_jittery_timestamps_resampled():
    t = np.cumsum(np.random.default_rng(0).integers(15, 26, 500)).astype(np.int64)
    tg, vg, fs = uniform_grid(t, t.astype(float))
    assert np.allclose(np.diff(tg), np.diff(tg)[0]) and 40 < fs < 67
    assert np.allclose(vg, tg)


@pytest.mark.parametrize("tilt", [(0.0, 0.0), (15.0, 10.0)])
def test_heading_about_gravity_handles_tilt(tilt):
    w = synth_walk(LEGS, rate_hz=50, seed=2, tilt_deg=tilt)
    tab = pdr_table(w["t_ms"], w["acc"], w["t_ms"], w["gyr"])
    assert list(tab.columns) == STEP_COLUMNS
    assert abs(tab["dtheta_rad"].sum() - w["turn_total_rad"]) < math.radians(2.0)
    # the naive gyro-z integral is off by the tilt's cosine; ours is not
    if tilt != (0.0, 0.0):
        naive = np.trapezoid(w["gyr"][:, 2], w["t_ms"] / 1000.0)
        assert abs(naive - w["turn_total_rad"]) > math.radians(3.0)


def test_yaw_rate_sign_counter_clockwise():
    t = np.arange(0, 5000, 20, dtype=np.int64)
    acc = np.tile([0.0, 0.0, 9.81], (t.size, 1))
    gyr = np.tile([0.0, 0.0, 0.5], (t.size, 1))
    assert np.allclose(yaw_rate(t, acc, t, gyr), 0.5)
    gyr_upside = -gyr  # phone upside down: z points down, same world turn reads -z
    assert np.allclose(yaw_rate(t, -acc, t, gyr_upside), 0.5)


def test_pdr_table_layout_and_track():
    w = synth_walk(LEGS, rate_hz=100, seed=4)
    tab = pdr_table(
        w["t_ms"], w["acc"], w["t_ms"], w["gyr"], x0=5.0, y0=7.0, heading0=0.0, step_length_m=0.7
    )
    assert tab["step"].tolist() == list(range(len(tab)))
    assert tab["t_ms"].iloc[0] == w["t_ms"][0] and tab["dtheta_rad"].iloc[0] == 0.0
    assert (tab["x_m"].iloc[0], tab["y_m"].iloc[0]) == (5.0, 7.0)
    assert np.all(np.diff(tab["t_ms"]) > 0)
    d = np.hypot(np.diff(tab["x_m"]), np.diff(tab["y_m"]))
    assert np.allclose(d, 0.7)
    x, y, h = pdr_track(np.array([0.0, 0.0, math.pi / 2]), 1.0)
    assert np.allclose([x[-1], y[-1]], [1.0, 1.0]) and math.isclose(h[-1], math.pi / 2)


def test_real_ilc20_walk_within_5_percent_of_waypoint_distance():
    from pfsurvey.io.ilc import parse_trace

    tr = parse_trace(DATA / "ilc20_site1_F1_5dd9e7b7c5b77e0006b1732f.txt")
    (ta, a), (tg, g) = tr.accel, tr.gyro
    tab = pdr_table(ta, a, tg, g)
    wp = tr.waypoints
    inside = (tab["t_ms"] >= wp["t_ms"].iloc[0]) & (tab["t_ms"] <= wp["t_ms"].iloc[-1])
    n_steps = int(inside[1:].sum())
    implied = np.hypot(np.diff(wp["x_m"]), np.diff(wp["y_m"])).sum() / 0.75
    assert abs(n_steps - implied) <= 0.05 * implied


def test_gyro_bias_measured_at_rest():
    from pfsurvey.steps.pdr import rest_bias, rest_mask

    bias = np.radians(0.4)  # deg/s -> rad/s
    w = synth_walk(LEGS, rate_hz=50, seed=5, gyro_bias=bias, stand_s=4.0)
    rest = rest_mask(w["t_ms"], w["acc"], w["t_ms"])
    t = (w["t_ms"] - w["t_ms"][0]) / 1000.0
    assert rest[t < 3.0].mean() > 0.8 and not rest[(t > 6) & (t < t[-1] - 6)].any()
    rate = yaw_rate(w["t_ms"], w["acc"], w["t_ms"], w["gyr"])
    assert rest_bias(rate, rest) == pytest.approx(bias, abs=np.radians(0.05))
    on = pdr_table(w["t_ms"], w["acc"], w["t_ms"], w["gyr"], gyro_bias_at_rest=True)
    off = pdr_table(w["t_ms"], w["acc"], w["t_ms"], w["gyr"], gyro_bias_at_rest=False)
    assert abs(on["dtheta_rad"].sum() - w["turn_total_rad"]) < math.radians(1.5)
    assert abs(off["dtheta_rad"].sum() - w["turn_total_rad"]) > math.radians(10)


def test_position_times_lag_the_detections_by_a_share_of_the_step_interval():
    t = np.array([0, 1000, 1500, 2000, 2500, 9000, 9500], dtype=np.int64)  # a pause at 2.5 s
    assert np.array_equal(position_times(t, 0.0), t)
    p = position_times(t, 0.5)
    assert p[0] == 0  # the start row keeps its time
    assert p[1:5].tolist() == [1250, 1750, 2250, 2750]
    # before the pause and at the end: half the median interval (500 ms), not half the pause
    assert p[5] == 9250 and p[6] == 9750
    assert np.all(np.diff(p) > 0) and np.all(p[1:] >= t[1:])
    with pytest.raises(ValueError, match="position_lag_steps"):
        position_times(t, 1.0)


def test_pdr_table_keeps_detection_times_and_lags_positions():
    w = synth_walk(LEGS, rate_hz=100, seed=2)
    a = pdr_table(w["t_ms"], w["acc"], w["t_ms"], w["gyr"], heading0=0.0)
    b = pdr_table(w["t_ms"], w["acc"], w["t_ms"], w["gyr"], heading0=0.0, position_lag_steps=0.5)
    assert np.array_equal(a["t_ms"], a["t_event_ms"])
    assert np.array_equal(a["t_event_ms"], b["t_event_ms"])
    lag = (b["t_ms"] - b["t_event_ms"]).to_numpy()[1:-1]
    period = np.median(np.diff(b["t_event_ms"].to_numpy()[1:]))
    assert np.all(lag > 0) and np.median(lag) == pytest.approx(0.5 * period, abs=10)
    # headings and positions are those of the detections: only the times move
    assert np.allclose(a[["dtheta_rad", "x_m", "y_m"]], b[["dtheta_rad", "x_m", "y_m"]])
