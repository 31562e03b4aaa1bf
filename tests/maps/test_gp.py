"""GP maps: the unheard policy, the marginal likelihood, and the posterior vs a dense oracle."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import approx_fprime
from shapely.geometry import box

from pfsurvey.config import GPMapConfig
from pfsurvey.maps.build import make_map
from pfsurvey.maps.gp import (
    GPHyper,
    Observations,
    build_observations,
    fit_gp,
    fit_hyperparameters,
    fit_mean,
    log_marginal_likelihood,
    predict,
    se_kernel,
)
from pfsurvey.maps.grid import map_grid
from pfsurvey.maps.survey import label_readings
from pfsurvey.maps.synthetic import serpentine_path, synthetic_aps, synthetic_walk


def _readings(rows):
    df = pd.DataFrame(
        rows,
        columns=["t_ms", "scan_t_ms", "bssid", "rssi_dbm", "x_m", "y_m", "scan_x_m", "scan_y_m"],
    )
    return df.assign(walk="w")


def test_unheard_policy_deposits_and_interpolation_in_time():
    # scan 1 (t=2000, x=2) hears a at t=1000 (x=1) and b at 2000; scan 2 (t=4000, x=4) only b
    r = _readings(
        [
            (1000, 2000, "a", -50.0, 1.0, 0.0, 2.0, 0.0),
            (2000, 2000, "b", -60.0, 2.0, 0.0, 2.0, 0.0),
            (4000, 4000, "b", -65.0, 4.0, 0.0, 4.0, 0.0),
        ]
    )
    obs = build_observations(r, unheard_dbm=-100.0, support_m=1.0, min_points=1)
    assert obs.bssids == ("a", "b")
    assert np.allclose(obs.xy[:, 0], [1.0, 2.0, 4.0])
    # a's deposits: its reading (t=1000, -50) and scan 2's absence (t=4000, -100); at t=2000
    # (b's reading) a is interpolated in time between them
    assert np.allclose(obs.y[:, 0], [-50.0, -50.0 - 50.0 / 3.0, -100.0])
    # b at t=1000 lies before b's first deposit on the walk: the nearest one
    assert obs.y[:, 1].tolist() == [-60.0, -60.0, -65.0]
    assert obs.n_scans.tolist() == [1, 1, 1]
    assert obs.n_heard.tolist() == [1, 2]


def test_walks_do_not_fill_each_other_and_cells_pool_scans():
    r = pd.concat(
        [
            _readings([(1000, 1000, "a", -40.0, 0.2, 0.2, 0.2, 0.2)]).assign(walk="w1"),
            _readings([(1000, 1000, "b", -70.0, 0.6, 0.4, 0.6, 0.4)]).assign(walk="w2"),
        ]
    )
    obs = build_observations(r, -100.0, 1.0, 1)
    assert obs.xy.shape == (1, 2) and obs.n_scans.tolist() == [2]
    assert obs.y[0].tolist() == [(-40.0 - 100.0) / 2, (-100.0 - 70.0) / 2]


def _gp_obs(rng, n=40, m=3):
    xy = rng.uniform(0, 12, (n, 2))
    y = -70.0 + 8.0 * np.sin(xy[:, :1] / 3.0 + np.arange(m)) + rng.normal(0, 1.0, (n, m))
    return Observations(
        xy,
        y,
        rng.integers(1, 4, n),
        tuple(f"ap{i}" for i in range(m)),
        np.full(m, n),
        np.full(m, np.nan),
    )


def test_posterior_matches_dense_computation():
    rng = np.random.default_rng(1)
    obs = _gp_obs(rng)
    h = GPHyper(3.0, 7.0, 1.5)
    mean = fit_mean(obs, "constant", -100.0)
    gp = fit_gp(obs, h, mean)
    grid = rng.uniform(0, 12, (25, 2))
    mu, var = predict(gp, grid, include_noise=True, var_neighbours=64)
    a = se_kernel(obs.xy, obs.xy, 3.0, 7.0) + np.diag(1.5**2 / obs.n_scans)
    ks = se_kernel(grid, obs.xy, 3.0, 7.0)
    ainv = np.linalg.inv(a)
    mu_ref = mean.c + ks @ ainv @ (obs.y - mean.c)
    var_ref = 49.0 - np.einsum("ij,jk,ik->i", ks, ainv, ks) + 1.5**2
    assert np.allclose(mu, mu_ref, atol=1e-8)
    assert np.allclose(var, var_ref, atol=1e-8)
    # the local variance conditions on fewer points: never below the exact one, and close
    _, var_loc = predict(gp, grid, include_noise=True, var_neighbours=30)
    assert np.all(var_loc >= var_ref - 1e-9)
    assert np.max((var_loc - var_ref) / var_ref) < 0.05


def test_log_marginal_likelihood_matches_sklearn_and_its_gradient():
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    rng = np.random.default_rng(2)
    obs = _gp_obs(rng, n=30, m=2)
    resid = obs.y - obs.y.mean(axis=0)
    theta = np.log([2.5, 6.0, 1.2])
    ones = np.ones(30)
    lml, g = log_marginal_likelihood(theta, obs.xy, resid, ones)
    k = ConstantKernel(36.0) * RBF(2.5) + WhiteKernel(1.44)
    gpr = GaussianProcessRegressor(k, optimizer=None, normalize_y=False).fit(obs.xy, resid)
    assert lml == pytest.approx(gpr.log_marginal_likelihood_value_, rel=1e-9)
    ns = obs.n_scans.astype(float)
    _, g = log_marginal_likelihood(theta, obs.xy, resid, ns)
    num = approx_fprime(
        theta, lambda t: log_marginal_likelihood(t, obs.xy, resid, ns, grad=False), 1e-6
    )
    assert np.allclose(g, num, rtol=1e-4, atol=1e-4)


def test_hyperparameters_are_recovered_from_gp_samples():
    rng = np.random.default_rng(3)
    n, m = 300, 20
    xy = rng.uniform(0, 40, (n, 2))
    k = se_kernel(xy, xy, 4.0, 6.0) + 1e-8 * np.eye(n)
    f = np.linalg.cholesky(k) @ rng.normal(size=(n, m))
    y = -70.0 + f + rng.normal(0, 1.0, (n, m))
    obs = Observations(
        xy, y, np.ones(n, int), tuple(map(str, range(m))), np.full(m, n), np.full(m, np.nan)
    )
    mean = fit_mean(obs, "constant", -100.0)
    h, info = fit_hyperparameters(
        obs, mean, GPHyper(10.0, 2.0, 4.0), rng, max_points=300, max_aps=20
    )
    assert info["success"]
    assert h.length_scale_m == pytest.approx(4.0, rel=0.15)
    assert h.signal_std_db == pytest.approx(6.0, rel=0.2)
    assert h.noise_std_db == pytest.approx(1.0, rel=0.15)


@pytest.mark.parametrize("mean_kind", ["constant", "logdistance"])
def test_map_from_a_synthetic_walk_is_close_to_the_true_field(mean_kind):
    rng = np.random.default_rng(4)
    bounds = (0.0, 0.0, 40.0, 24.0)
    aps = synthetic_aps(rng, 30, bounds, shadow_sd_db=2.0)
    traj, wifi = synthetic_walk(rng, aps, serpentine_path(bounds, 4.0), noise_db=1.5)
    lab = label_readings(wifi, traj, 5000)
    grid = map_grid(box(*bounds), [traj[["x_m", "y_m"]].to_numpy()], 1.0, 2.0)
    cfg = GPMapConfig(mean=mean_kind)
    m, params, info = make_map(lab, grid, cfg, np.random.default_rng(0))
    assert set(m.columns) == {"x_m", "y_m", "bssid", "mean_dbm", "var_db2"}
    assert len(m) == len(grid) * len(params)
    piv = m.pivot_table(index=["x_m", "y_m"], columns="bssid", values="mean_dbm")
    pts = np.array(piv.index.tolist())
    truth = aps.mean_rss(pts)[:, [list(aps.bssid).index(b) for b in piv.columns]]
    strong = truth > -80.0
    err = piv.to_numpy() - truth
    assert np.sqrt(np.mean(err[strong] ** 2)) < 3.0
    assert (m["var_db2"] > 0).all()
    assert params["length_scale_m"].nunique() == 1  # shared across the floor


def test_band_groups_get_their_own_hyperparameters():
    rng = np.random.default_rng(5)
    bounds = (0.0, 0.0, 30.0, 16.0)
    aps = synthetic_aps(rng, 16, bounds)
    traj, wifi = synthetic_walk(rng, aps, serpentine_path(bounds, 4.0))
    lab = label_readings(wifi, traj, 5000)
    grid = map_grid(None, [traj[["x_m", "y_m"]].to_numpy()], 2.0, 1.0)
    _, params, _ = make_map(lab, grid, GPMapConfig(hyper_groups="band"), np.random.default_rng(0))
    assert set(params["group"]) == {"2.4GHz", "5GHz"}
    assert params.groupby("group")["length_scale_m"].nunique().eq(1).all()
