"""Survey points: readings labelled by time interpolation at their own time."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pfsurvey.maps.survey import interpolate_xy, label_readings, scan_positions


def _traj():
    t = np.arange(0, 10_001, 500, dtype=np.int64)
    return pd.DataFrame({"t_ms": t, "x_m": t / 1000.0, "y_m": 2.0 * t / 1000.0})


def test_reading_gets_position_of_its_own_time_not_the_scans():
    wifi = pd.DataFrame(
        {
            "t_ms": [3000, 4250],
            "scan_t_ms": [5000, 5000],
            "bssid": ["a", "b"],
            "rssi_dbm": [-50.0, -70.0],
            "freq_mhz": [2412.0, 5180.0],
        }
    )
    out = label_readings(wifi, _traj(), max_age_ms=5000)
    assert out["x_m"].tolist() == [3.0, 4.25]
    assert np.allclose(out["y_m"], [6.0, 8.5])
    assert (out["scan_x_m"] == 5.0).all() and (out["scan_y_m"] == 10.0).all()
    assert scan_positions(out).shape == (1, 3)


def test_stale_and_out_of_span_readings_are_dropped():
    wifi = pd.DataFrame(
        {
            "t_ms": [1000, 2500, 9500, 12000],
            "scan_t_ms": [8000, 8000, 10000, 12000],
            "bssid": ["old", "ok", "ok2", "late"],
            "rssi_dbm": [-50.0] * 4,
        }
    )
    out = label_readings(wifi, _traj(), max_age_ms=5500)
    assert out["bssid"].tolist() == ["ok", "ok2"]  # age 7000 > 5500; 12000 outside span
    assert np.isnan(out["freq_mhz"]).all()


def test_interpolate_handles_repeated_times_and_reports_outside():
    x, y, ok = interpolate_xy(
        np.array([-1, 0, 5, 20]),
        np.array([0, 5, 5, 10]),
        np.array([0.0, 5.0, 5.0, 10.0]),
        np.zeros(4),
    )
    assert ok.tolist() == [False, True, True, False]
    assert x[1] == 0.0 and x[2] == 5.0 and np.isnan(x[0])


def test_one_interpolator_serves_evaluate_and_closures_as_before():
    """evaluate and closures used np.interp (clamped at the ends); on their increasing
    trajectory times the shared interpolator gives the very same numbers."""
    import doctest

    import pfsurvey.trajectory as trajectory
    from pfsurvey.closures.magnetic import positions_at
    from pfsurvey.trajectory_accuracy import _interp_xy

    rng = np.random.default_rng(3)
    tt = np.cumsum(rng.uniform(300.0, 900.0, 200))  # step times, ms
    x, y = rng.normal(size=200).cumsum(), rng.normal(size=200).cumsum()
    t = rng.uniform(tt[0] - 2000.0, tt[-1] + 2000.0, 500)  # some outside the span
    want_x, want_y = np.interp(t, tt, x), np.interp(t, tt, y)
    got_x, got_y = _interp_xy(tt, x, y, t)
    assert np.array_equal(got_x, want_x) and np.array_equal(got_y, want_y)
    assert np.array_equal(positions_at(t, tt, np.c_[x, y]), np.c_[want_x, want_y])
    nx, _, inside = interpolate_xy(t, tt, x, y)
    assert np.array_equal(nx[inside], want_x[inside]) and np.isnan(nx[~inside]).all()
    res = doctest.testmod(trajectory)
    assert res.attempted > 0 and res.failed == 0
