"""The shared accelerometer grid and the column arithmetic give the numbers of the plain
numpy forms they replace, bit for bit (issue 25: the steps stage's outputs must not move)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from steps_synth import synth_walk

from pfsurvey.errors import InputError
from pfsurvey.files import read_table, write_table
from pfsurvey.steps.accel_grid import AccelGrid, accel_grid
from pfsurvey.steps.compass import mag_azimuth
from pfsurvey.steps.detection import lowpass, step_signal, uniform_grid
from pfsurvey.steps.pdr import pdr_table, rest_mask, up_vector, yaw_rate
from pfsurvey.steps.stride import step_amplitudes
from pfsurvey.steps.vec3 import columns, cross3, dot3, norm3
from pfsurvey.tasks.steps import read_sensor

LEGS = [(30, 90), (25, -135), (20, 0)]


def bits_equal(a, b) -> bool:
    """Equal values, NaN where NaN, and the same sign of every zero."""
    a, b = np.asarray(a), np.asarray(b)
    return (
        a.shape == b.shape
        and np.array_equal(a, b, equal_nan=True)
        and np.array_equal(np.signbit(a), np.signbit(b))
    )


# ---- the forms used before the grid (the reference)
def ref_up(t_acc, acc, t_out, tau):
    tg, ag, fs = uniform_grid(t_acc, np.asarray(acc, dtype=np.float64).reshape(-1, 3))
    g = lowpass(ag, fs, 1.0 / (2.0 * np.pi * tau))
    t_out = np.asarray(t_out, dtype=np.float64)
    up = np.column_stack([np.interp(t_out, tg, g[:, j]) for j in range(3)])
    norm = np.linalg.norm(up, axis=1, keepdims=True)
    norm[norm == 0] = 1.0
    return up / norm


def ref_mag_azimuth(t_mag, mag, t_acc, acc, tau):
    b = np.asarray(mag, dtype=np.float64).reshape(-1, 3)
    up = ref_up(t_acc, acc, t_mag, tau)
    vert = (b * up).sum(axis=1)
    north = b - vert[:, None] * up
    east = np.cross(north, up)
    fwd = np.array([0.0, 1.0, 0.0]) - up[:, 1:2] * up
    az = np.arctan2((fwd * east).sum(axis=1), (fwd * north).sum(axis=1))
    return az, np.linalg.norm(b, axis=1), np.arctan2(-vert, np.linalg.norm(north, axis=1))


def ref_step_signal(t, acc, lowpass_hz, tau):
    tg, ag, fs = uniform_grid(t, np.asarray(acc, dtype=np.float64).reshape(-1, 3))
    mag = np.sqrt((ag * ag).sum(axis=1))
    return tg, lowpass(mag, fs, lowpass_hz) - lowpass(mag, fs, 1.0 / (2.0 * np.pi * tau)), fs


def ref_amplitudes(t_acc, acc, t_steps, lowpass_hz):
    tg, ag, fs = uniform_grid(t_acc, np.asarray(acc, np.float64).reshape(-1, 3))
    mag = lowpass(np.sqrt((ag * ag).sum(axis=1)), fs, lowpass_hz)
    idx = np.searchsorted(tg, np.asarray(t_steps, np.float64))
    out = np.full(max(idx.size - 1, 0), np.nan)
    for i, (a, b) in enumerate(zip(idx[:-1], idx[1:])):
        if b - a >= 4:
            seg = mag[a:b]
            out[i] = seg.max() - seg.min()
    return out


@pytest.fixture(scope="module")
def walk():
    w = synth_walk(LEGS, rate_hz=100, seed=4, tilt_deg=(12.0, -7.0), gyro_bias=0.01)
    rng = np.random.default_rng(5)
    # a magnetometer at its own clock: the Earth's field turned with the phone, plus noise
    t_mag = w["t_ms"][::2] + 3
    yaw = np.cumsum(w["gyr"][:, 2]) * 0.01  # the walk's heading, roughly (100 Hz)
    h = np.interp(t_mag, w["t_ms"], yaw)
    mag = np.column_stack([20 * np.sin(h), 20 * np.cos(h), -40 + 0 * h])
    mag += rng.normal(0, 2.0, mag.shape)
    mag[::97] = 0.0  # exact zeros (and the signs of zero products) are kept too
    return dict(w, t_mag=t_mag, mag=mag)


def test_shared_grid_gives_the_old_numbers(walk):
    t, acc = walk["t_ms"], walk["acc"]
    grid = AccelGrid(t, acc)
    grid.magnitude_lowpass(1.0)  # another cut-off first: the cache keys on it
    grid.gravity(0.5)
    for tau in (1.0, 0.5):
        assert bits_equal(
            up_vector(t, acc, walk["t_mag"], tau, grid), ref_up(t, acc, walk["t_mag"], tau)
        )
        got = mag_azimuth(walk["t_mag"], walk["mag"], t, acc, tau, grid)
        want = ref_mag_azimuth(walk["t_mag"], walk["mag"], t, acc, tau)
        assert all(bits_equal(g, w) for g, w in zip(got, want))
        ref_rate = (np.asarray(walk["gyr"], float) * ref_up(t, acc, t, tau)).sum(axis=1)
        assert bits_equal(yaw_rate(t, acc, t, walk["gyr"], tau, grid), ref_rate)
    for hz in (3.0, 2.0):
        got_sig = step_signal(t, acc, lowpass_hz=hz, gravity_tau_s=1.0, grid=grid)
        want_sig = ref_step_signal(t, acc, hz, 1.0)
        assert all(bits_equal(g, w) for g, w in zip(got_sig[:2], want_sig[:2]))
        steps = pdr_table(t, acc, t, walk["gyr"], grid=grid)["t_event_ms"].to_numpy()
        assert bits_equal(
            step_amplitudes(t, acc, steps, hz, grid), ref_amplitudes(t, acc, steps, hz)
        )


def test_amplitudes_by_reduceat_match_the_loop():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.integers(8, 13, 3000)).astype(np.int64)
    acc = rng.normal(0, 1, (t.size, 3)) + [0, 0, 9.8]
    acc[1000:1010] = np.nan  # NaN segments stay NaN
    for steps in (
        np.sort(rng.choice(t, 200, replace=False)),
        np.array([t[0], t[2], t[3], t[-1]]),  # short intervals (< 4 samples) and the end
        np.array([t[-1] + 50, t[-1] + 90]),  # after the log: empty intervals
        np.array([t[5]]),
    ):
        assert bits_equal(step_amplitudes(t, acc, steps), ref_amplitudes(t, acc, steps, 3.0))


def test_a_grid_of_other_times_is_not_used(walk):
    t, acc = walk["t_ms"], walk["acc"]
    other = AccelGrid(t[: t.size // 2], acc[: t.size // 2])
    assert accel_grid(t, acc, other) is not other
    assert bits_equal(up_vector(t, acc, t, 1.0, other), ref_up(t, acc, t, 1.0))
    assert bits_equal(
        rest_mask(t, acc, t, grid=other), rest_mask(t, acc, t, grid=AccelGrid(t, acc))
    )


def test_column_arithmetic_equals_numpy_signed_zeros_included():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(5000, 3)) * rng.choice([1e-300, 1.0, 1e300], size=(5000, 1))
    b = rng.normal(size=(5000, 3))
    for x in (a, b):
        x[rng.random(x.shape) < 0.3] = -0.0
        x[rng.random(x.shape) < 0.1] = 0.0
    a[::50] = np.nan
    b[::70] = np.inf
    a[7], b[7] = -0.0, 0.0  # products of -0: numpy's sum gives +0, a plain a0 b0 + ... -0
    A, B = columns(a), columns(b)
    with np.errstate(all="ignore"):
        assert bits_equal(dot3(A, B), (a * b).sum(axis=1))
        assert bits_equal(norm3(A), np.linalg.norm(a, axis=1))
        assert all(bits_equal(c, r) for c, r in zip(cross3(A, B), np.cross(a, b).T))
        assert math.copysign(1.0, dot3(A, B)[7]) > 0
        naive = A[0] * B[0] + A[1] * B[1] + A[2] * B[2]
    assert math.copysign(1.0, naive[7]) < 0  # what the leading 0.0 + is for


def test_read_sensor_equals_the_table(tmp_path, walk):
    df = pd.DataFrame(
        {
            "t_ms": walk["t_ms"],
            "x": walk["acc"][:, 0],
            "y": walk["acc"][:, 1],
            "z": walk["acc"][:, 2],
        }
    )
    write_table(tmp_path / "accel.parquet", df)
    t, xyz = read_sensor(tmp_path / "accel.parquet")
    back = read_table(tmp_path / "accel.parquet")
    assert t.dtype == np.int64 and t.flags.writeable and xyz.flags.writeable
    assert np.array_equal(t, back["t_ms"].to_numpy()) and bits_equal(
        xyz, back[["x", "y", "z"]].to_numpy()
    )
    with pytest.raises(InputError, match="file not found"):
        read_sensor(tmp_path / "gyro.parquet")
    (tmp_path / "bad.parquet").write_bytes(b"not parquet")
    with pytest.raises(InputError, match="not a readable Parquet"):
        read_sensor(tmp_path / "bad.parquet")
