"""Smoothers: fixed-lag, FFBSi and FFBSm against direct computations; walls; names."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from pf_standin import rooms_plan

from pfsurvey.filters.pf import InitSpec, KLDParams, run_filter
from pfsurvey.filters.smoothers import SMOOTHERS, SmootherParams, smooth

WALK = np.r_[0.0, [0.0] * 4, math.pi / 2, [0.0] * 6, -math.pi / 2, [0.0] * 5]
SMALL = KLDParams(n_min=60, n_max=150)


@pytest.fixture(scope="module")
def small():
    fp = rooms_plan()
    h = run_filter(
        WALK,
        fp,
        np.random.default_rng(11),
        init=InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(5)),
        kld=SMALL,
    )
    return fp, h


def test_fixed_lag_zero_is_the_filter_and_long_lag_traces_final_ancestors(small):
    fp, h = small
    a = smooth("fl", h, SmootherParams(fl_lag_steps=0))
    b = smooth("none", h)
    assert np.allclose(a.x, b.x) and np.allclose(a.y, b.y)
    T = h.n_steps
    lag = 4
    c = smooth("fl", h, SmootherParams(fl_lag_steps=lag))
    for t in (0, 3, T - 3):
        s = min(t + lag, T - 1)
        g = h.generation(s)
        idx = h.ancestors(np.arange(g.start, g.stop), s - t)
        assert c.x[t] == pytest.approx(np.average(h.x[idx], weights=h.w[g]))
        assert c.y[t] == pytest.approx(np.average(h.y[idx], weights=h.w[g]))


def _logf_ref(x0, y0, th0, x1, y1, th1, dth, m, sreg):
    wrap = lambda a: (a + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    eth = wrap(th1 - th0 - dth) / m.sigma_dtheta_rad
    dx, dy = x1 - x0, y1 - y0
    rho = np.hypot(dx, dy)
    r = (rho - m.step_length_m) / m.sigma_l_m
    ephi = wrap(np.arctan2(dy, dx) - th1) / sreg
    out = -0.5 * (eth**2 + r**2 + ephi**2) - np.log(np.maximum(rho, 0.05))
    return np.where((np.abs(eth) > 10) | (np.abs(r) > 10), -np.inf, out)


def test_ffbsm_equals_direct_formula(small):
    fp, h = small
    sp = SmootherParams(ffbsm_max_particles=10_000)
    got = smooth("ffbsm", h, sp)
    T = h.n_steps
    ws = h.w[h.generation(T - 1)].astype(float)
    xs = [None] * T
    xs[T - 1] = np.dot(ws, h.x[h.generation(T - 1)])
    for t in range(T - 2, -1, -1):
        g, n = h.generation(t), h.generation(t + 1)
        F = np.exp(
            _logf_ref(
                h.x[g][None],
                h.y[g][None],
                h.theta[g][None],
                h.x[n][:, None],
                h.y[n][:, None],
                h.theta[n][:, None],
                h.dtheta[t + 1],
                h.model,
                sp.ffbs_sigma_reg_rad,
            )
        )  # (next, cur)
        den = F @ h.w[g]
        coef = np.where(den > 0, ws / np.where(den > 0, den, 1), 0)
        ws = h.w[g] * (coef @ F)
        ws /= ws.sum()
        xs[t] = np.dot(ws, h.x[g])
    assert np.allclose(got.x, xs, atol=1e-8)


def test_ffbsi_paths_are_wall_free_particle_paths(small):
    fp, h = small
    tr = smooth("ffbsi", h, SmootherParams(ffbsi_trajectories=40), fp, np.random.default_rng(0))
    P = tr.paths
    assert P.shape == (h.n_steps, 40)
    walls = shapely.union_all(shapely.linestrings(fp.walls.reshape(-1, 2, 2)))
    for t in range(h.n_steps):
        g = h.generation(t)
        assert ((P[t] >= g.start) & (P[t] < g.stop)).all()
        if t:
            seg = shapely.linestrings(
                np.stack([np.c_[h.x[P[t - 1]], h.y[P[t - 1]]], np.c_[h.x[P[t]], h.y[P[t]]]], 1)
            )
            assert not shapely.intersects(seg, walls).any()
    assert np.allclose(tr.x, h.x[P].mean(axis=1))


@pytest.mark.parametrize("name", sorted(SMOOTHERS))
def test_every_smoother_ends_in_the_right_room(small, name):
    fp, h = small
    tr = smooth(name, h, SmootherParams(ffbsi_trajectories=30), fp, np.random.default_rng(1))
    assert tr.x.shape == (h.n_steps,) and np.isfinite(tr.x).all()
    assert tr.y[-1] > 3.0 and tr.x[-1] < 10.0
    assert abs(tr.x[0] - 1.5) < 0.5 and abs(tr.y[0] - 1.5) < 0.5


def test_unknown_smoother():
    with pytest.raises(ValueError, match="unknown smoother"):
        smooth("kalman", None)
