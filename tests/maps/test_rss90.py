"""RSS90: folded-normal quantile against scipy and a Monte Carlo estimate; map joins."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import foldnorm, halfnorm

from pfsurvey.maps.rss90 import compare_maps, folded_normal_quantile, rss90, summarise


def test_quantile_matches_scipy_and_half_normal():
    delta = np.array([0.0, 0.5, 2.0, -3.0, 10.0])
    sigma = np.array([1.0, 2.0, 1.5, 0.7, 3.0])
    r = folded_normal_quantile(delta, sigma, 0.9)
    ref = [foldnorm.ppf(0.9, abs(d) / s, scale=s) for d, s in zip(delta, sigma)]
    assert np.allclose(r, ref, rtol=1e-8)
    assert r[0] == pytest.approx(halfnorm.ppf(0.9, scale=1.0), rel=1e-10)
    assert folded_normal_quantile(np.array([2.5]), np.array([0.0]))[0] == 2.5


def test_rss90_matches_monte_carlo():
    rng = np.random.default_rng(0)
    mu1, v1, mu2, v2 = -60.0, 9.0, -64.0, 16.0
    x1 = rng.normal(mu1, np.sqrt(v1), 400_000)
    x2 = rng.normal(mu2, np.sqrt(v2), 400_000)
    mc = np.quantile(np.abs(x1 - x2), 0.9)
    r = rss90(np.array([mu1]), np.array([v1]), np.array([mu2]), np.array([v2]))[0]
    assert r == pytest.approx(mc, rel=0.01)


def test_compare_maps_joins_common_points_and_aps():
    m1 = pd.DataFrame(
        {
            "x_m": [0.0, 1.0, 2.0, 0.0],
            "y_m": [0.0, 0.0, 0.0, 0.0],
            "bssid": ["a", "a", "a", "b"],
            "mean_dbm": [-50.0, -55, -60, -70],
            "var_db2": [4.0, 4, 4, 4],
        }
    )
    m2 = pd.DataFrame(
        {
            "x_m": [1.0000001, 2.0, 3.0],
            "y_m": [0.0, 0.0, 0.0],
            "bssid": ["a", "a", "a"],
            "mean_dbm": [-55.0, -62, -60],
            "var_db2": [4.0, 4, 4],
        }
    )
    per = compare_maps(m1, m2, grid_m=1.0)
    assert per[["x_m", "bssid"]].values.tolist() == [[1.0, "a"], [2.0, "a"]]
    assert per["rss90_db"].iloc[0] == pytest.approx(halfnorm.ppf(0.9, scale=np.sqrt(8.0)))
    summary, heat, cdf = summarise(per, 11)
    assert summary["n"].iloc[0] == 2 and summary["n_aps"].iloc[0] == 1
    assert summary["median_db"].iloc[0] == pytest.approx(per["rss90_db"].median())
    assert len(heat) == 2 and len(cdf) == 11 and cdf["rss90_db"].is_monotonic_increasing
