"""The compass heading (issue 12): tilt compensation, the rotation vector, the walk's offset."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfsurvey.sim.sensors import tilt_matrix, to_phone
from pfsurvey.steps.compass import (
    estimate_heading,
    floor_heading,
    mag_azimuth,
    rotvec_azimuth,
    sample_offsets,
    walk_heading,
    wrap,
)

EARTH = (19.0, -44.0)  # horizontal towards magnetic north, vertical (down), uT


def _phone_readings(yaw, pitch_deg, roll_deg, north_rad, n=200):
    """Gravity and field as a phone at floor heading ``yaw`` and a constant tilt reads them."""
    yaw = np.full(n, yaw)
    tilt = tilt_matrix(math.radians(pitch_deg), math.radians(roll_deg))
    h, v = EARTH
    mag = to_phone(
        np.full(n, h * math.cos(north_rad)),
        np.full(n, h * math.sin(north_rad)),
        np.full(n, v),
        yaw,
        tilt,
    )
    acc = to_phone(np.zeros(n), np.zeros(n), np.full(n, 9.81), yaw, tilt)
    t = np.arange(n, dtype=np.int64) * 20
    return t, acc, mag


@pytest.mark.parametrize("pitch,roll", [(0, 0), (5, -3), (25, 10), (-40, 30), (60, -50)])
@pytest.mark.parametrize("heading_deg", [0.0, 37.0, 90.0, -135.0, 179.0])
def test_tilt_compensated_compass_recovers_a_known_heading_at_any_tilt(pitch, roll, heading_deg):
    north = math.radians(112.0)  # magnetic north in the floor frame
    t, acc, mag = _phone_readings(math.radians(heading_deg), pitch, roll, north)
    az, magnitude, dip = mag_azimuth(t, mag, t, acc)
    got = floor_heading(az, math.degrees(north))
    assert np.abs(wrap(got - math.radians(heading_deg))).max() < math.radians(0.5)
    assert np.allclose(magnitude, math.hypot(*EARTH))
    assert np.allclose(dip, math.atan2(44.0, 19.0), atol=1e-6)


@pytest.mark.parametrize("heading_deg", [0.0, 30.0, -100.0, 170.0])
def test_rotation_vector_azimuth(heading_deg):
    # a phone lying flat, +y pointing at floor heading h, in an east-north-up frame (north = +y
    # = 90 deg): its rotation about "up" is yaw = h - 90 deg; q = (0, 0, sin(yaw/2), cos(yaw/2))
    # (yaw in [-pi, pi), so w = cos(yaw / 2) >= 0, as Android's three-value form implies)
    yaw = float(wrap(math.radians(heading_deg) - math.pi / 2))
    q = np.array([[0.0, 0.0, math.sin(yaw / 2)]])
    got = floor_heading(rotvec_azimuth(q), 90.0)
    assert abs(wrap(got[0] - math.radians(heading_deg))) < 1e-9
    q4 = np.array([[0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]])
    assert np.allclose(rotvec_azimuth(q4), rotvec_azimuth(q))


def _walk_offsets(rng, n_steps, offset_rad, outlier_share, noise_deg=8.0, drift_degs=0.0):
    rows = np.arange(n_steps + 1, dtype=np.int64) * 500
    t = np.arange(0, rows[-1], 20, dtype=np.int64)
    step = np.clip(np.searchsorted(rows, t), 0, n_steps)
    bad_steps = rng.random(n_steps + 1) < outlier_share
    off = (
        offset_rad
        + math.radians(drift_degs) * t / 1000.0
        + math.radians(noise_deg) * rng.standard_normal(t.size)
    )
    # an anomaly turns the compass of a whole step by 40-180 deg either way
    turn = rng.uniform(math.radians(40), math.pi, n_steps + 1) * rng.choice([-1, 1], n_steps + 1)
    off = off + np.where(bad_steps[step], turn[step], 0.0)
    return t, wrap(off), rows, bad_steps


@pytest.mark.parametrize("seed", range(5))
def test_offset_estimate_holds_with_30_percent_outlier_steps(seed):
    rng = np.random.default_rng(seed)
    true = rng.uniform(-math.pi, math.pi)
    t, off, rows, bad = _walk_offsets(rng, 300, true, 0.3)
    est = estimate_heading(t, off, rows, source="compass")
    assert est.source == "compass"
    assert abs(wrap(est.start_rad - true)) < math.radians(3.0)
    assert 0.55 < est.usable_share < 0.8  # the outlier steps are not counted as usable
    assert math.radians(5.0) <= est.sigma_rad < math.radians(12.0)


def test_offset_estimate_fits_a_drift_on_long_walks():
    rng = np.random.default_rng(11)
    t, off, rows, _ = _walk_offsets(rng, 1200, 1.0, 0.2, drift_degs=0.03)  # 600 s walk
    est = estimate_heading(
        t, off, rows, source="rotvec", max_drift_degs=0.05, start_tau_s=float("inf")
    )
    assert abs(wrap(est.start_rad - 1.0)) < math.radians(3.0)
    assert est.drift_rads == pytest.approx(math.radians(0.03), abs=math.radians(0.011))


def test_inconsistent_compass_yields_none():
    rng = np.random.default_rng(3)
    rows = np.arange(201, dtype=np.int64) * 500
    t = np.arange(0, rows[-1], 20, dtype=np.int64)
    # step by step the compass says one offset or another 150 deg away, as often
    step = np.clip(np.searchsorted(rows, t), 0, rows.size - 1)
    flip = rng.random(rows.size) < 0.5
    off = np.where(flip[step], 0.3, 0.3 + math.radians(150))
    off = wrap(off + math.radians(5) * rng.standard_normal(t.size))
    est = estimate_heading(t, off, rows, source="compass")
    assert est.source == "none" and not est.usable and math.isnan(est.start_rad)
    assert "two ways" in est.reason or "agree" in est.reason
    # pure noise: nothing agrees
    noise = rng.uniform(-math.pi, math.pi, t.size)
    est = estimate_heading(t, noise, rows, source="compass")
    assert est.source == "none"


def test_field_check_discards_anomalous_samples():
    rng = np.random.default_rng(5)
    t, off, rows, _ = _walk_offsets(rng, 200, -0.7, 0.0)
    magnitude = np.full(t.size, 48.0)
    dip = np.full(t.size, 1.16)
    bad = rng.random(t.size) < 0.45
    off = np.where(bad, wrap(off + 2.0), off)  # 45 % of the samples turned by 115 deg ...
    magnitude = np.where(bad, 75.0, magnitude)  # ... where the field is far too strong
    est = estimate_heading(t, off, rows, source="compass", magnitude=magnitude, dip=dip)
    assert abs(wrap(est.start_rad + 0.7)) < math.radians(2.0)
    est_blind = estimate_heading(t, off, rows, source="compass")
    assert abs(wrap(est_blind.start_rad + 0.7)) > abs(wrap(est.start_rad + 0.7))


def test_walk_heading_needs_north_and_prefers_the_rotation_vector():
    n = 1500
    t = np.arange(n, dtype=np.int64) * 20
    rows = t[::25]
    dtheta = np.zeros(rows.size)
    t_acc, acc, mag = _phone_readings(math.radians(40.0), 3, -2, math.radians(90.0), n)
    yaw = math.radians(40.0) - math.pi / 2
    rv = np.tile([0.0, 0.0, math.sin(yaw / 2)], (n, 1))
    est, per_row = walk_heading(
        rows, dtheta, None, accel=(t_acc, acc), mag=(t, mag), rotvec=(t, rv)
    )
    assert est.source == "none" and "north_deg" in est.reason and np.isnan(per_row).all()
    est, per_row = walk_heading(
        rows, dtheta, 90.0, accel=(t_acc, acc), mag=(t, mag), rotvec=(t, rv)
    )
    assert est.source == "rotvec" and abs(wrap(est.start_rad - math.radians(40.0))) < 1e-6
    assert np.allclose(per_row[1:], math.radians(40.0))
    est, _ = walk_heading(rows, dtheta, 90.0, accel=(t_acc, acc), mag=(t, mag), rotvec=None)
    assert est.source == "compass" and abs(wrap(est.start_rad - math.radians(40.0))) < 1e-3
    est, _ = walk_heading(
        rows, dtheta, 90.0, accel=(t_acc, acc), mag=(t, mag), rotvec=(t, rv), prefer="none"
    )
    assert est.source == "none"


def test_sample_offsets_follow_the_gyro():
    rows = np.array([0, 1000, 2000], np.int64)
    yaw = np.array([0.0, 0.5, 1.0])
    t = np.array([0, 500, 1500, 2000], np.int64)
    compass = np.array([0.2, 0.45, 0.95, 1.2])
    assert np.allclose(sample_offsets(t, compass, rows, yaw), 0.2)
