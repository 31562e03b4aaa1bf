"""PF2 weighting hook: ancestor tracing, straight-line and closure weights, loop closures help."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from shapely.geometry import LineString, box

from pfsurvey.config import PF2Config
from pfsurvey.filters.pf import InitSpec, KLDParams, run_filter
from pfsurvey.filters.pf2_hooks import LOG_FLOOR, PF2Hook, closure_partners, trace_ancestors
from pfsurvey.floorplan.geojson import FloorGeometry
from pfsurvey.floorplan.model import Floorplan
from pfsurvey.tasks.pf2 import parse_ablations, run_pf2

SMALL = KLDParams(bin_xy_m=1.0, bin_theta_rad=math.radians(10), n_min=300, n_max=600)


def _hall(w=30.0, h=30.0) -> Floorplan:
    outline = box(0, 0, w, h)
    return Floorplan.from_geometry(
        FloorGeometry(
            outline, (LineString(outline.exterior.coords),), (("hall", outline),), (), (), {}
        )
    )


def test_trace_ancestors_matches_brute_force():
    rng = np.random.default_rng(0)
    sizes = [5, 7, 6, 9, 4, 8, 11]
    off = np.r_[0, np.cumsum(sizes)].astype(np.int64)
    par = np.concatenate(
        [np.zeros(sizes[0])]
        + [rng.integers(0, sizes[k - 1], sizes[k]) for k in range(1, len(sizes))]
    ).astype(np.int32)
    scratch = np.full(16, -1, np.int64)
    for g in range(len(sizes)):
        for s in range(g + 1):
            want = []
            for j in range(sizes[g]):
                i = j
                for k in range(g, s, -1):
                    i = par[off[k] + i]
                want.append(i)
            assert trace_ancestors(par, off, g, s, scratch).tolist() == want
            assert (scratch == -1).all()


def test_closure_partners():
    got = closure_partners(np.array([5, 5, 3, 2, 9, 5]), np.array([1, 0, 1, 4, 2, 1]), 9)
    assert sorted(got) == [3, 5] and got[5].tolist() == [0, 1] and got[3].tolist() == [1]


class _Spy(PF2Hook):
    """Records the closure weights the hook gave the kept candidates of one step."""

    def __init__(self, *a, watch, **k):
        super().__init__(*a, **k)
        self.watch = watch
        self.logged = []

    def weight(self, t, parent, x0, y0, x, y, theta):
        w = super().weight(t, parent, x0, y0, x, y, theta)
        if t == self.watch:
            self.logged.append((parent.copy(), x.copy(), y.copy(), w.copy()))
        return w


def test_closure_weight_is_halfnormal_of_own_ancestor_distance():
    fp = _hall()
    dth = np.r_[0.0, [0.0] * 5, math.pi / 2, [0.0] * 5]
    t, s = 11, 3
    hook = _Spy(fp, None, {t: np.array([s])}, sigma_d_m=1.0, watch=t)
    h = run_filter(
        dth,
        fp,
        np.random.default_rng(1),
        kld=SMALL,
        hook=hook,
        init=InitSpec(5.0, 5.0, 1.0, 0.0, math.radians(5)),
    )
    g = h.generation(t)
    anc = h.ancestors(np.arange(g.start, g.stop), t - s)
    d2 = (h.x[g] - h.x[anc]) ** 2 + (h.y[g] - h.y[anc]) ** 2
    w_expect = np.exp(-0.5 * d2)
    # the kept generation's normalised weights are the closure weights, normalised
    assert np.allclose(h.w[g], w_expect / w_expect.sum(), rtol=1e-4, atol=1e-9)
    assert hook.n_closure_steps == 1
    assert hook._pos == {}  # partner positions dropped after their last use


def test_straight_weight_and_floor():
    fp = _hall()
    hook = PF2Hook(fp, np.array([False, True]), None, sigma_alpha_rad=math.radians(2.5))
    x0 = np.full(4, 10.0)
    y0 = np.full(4, 10.0)
    ang = np.radians([0.0, 2.5, 10.0, 45.0])
    w = hook.weight(
        1, np.zeros(4, np.int64), x0, y0, x0 + 0.75 * np.cos(ang), y0 + 0.75 * np.sin(ang), ang
    )
    assert np.allclose(w, np.exp(-0.5 * (ang / math.radians(2.5)) ** 2), rtol=1e-6)
    # a step that is not straight, and no closure: no weight
    assert (
        PF2Hook(fp, np.array([False, False]), None).weight(
            1, np.zeros(4, np.int64), x0, y0, x0 + 1, y0, ang
        )
        == 1.0
    ).all()
    # a closure far from every particle floors the weights instead of killing them
    hk = PF2Hook(fp, None, {1: np.array([0])})
    hk.accept(0, np.full(2, -1), np.array([100.0, 100.0]), np.array([0.0, 0.0]), None)
    w = hk.weight(1, np.array([0, 1]), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), None)
    assert (w > 0).all() and np.allclose(w, math.exp(LOG_FLOOR))


def _loop_walk(laps=3, side=12, bias_deg=0.35, seed=0):
    """A square loop walked ``laps`` times in an open hall; PDR heading drifts by bias_deg a
    step. Returns the step table, the true positions (T, 2) and the true closures."""
    rng = np.random.default_rng(seed)
    true_dth = [0.0]
    for _ in range(laps):
        for _ in range(4):
            true_dth += [0.0] * (side - 1) + [math.pi / 2]
    true_dth = np.array(true_dth)
    th = np.cumsum(true_dth)
    pos = np.zeros((th.size, 2))
    pos[0] = (8.0, 8.0)
    for i in range(1, th.size):
        pos[i] = pos[i - 1] + 0.75 * np.array([math.cos(th[i]), math.sin(th[i])])
    meas = true_dth + math.radians(bias_deg) + rng.normal(0, math.radians(0.2), th.size)
    meas[0] = 0.0
    steps = pd.DataFrame(
        {"step": np.arange(th.size), "t_ms": np.arange(th.size) * 500, "dtheta_rad": meas}
    )
    per_lap = 4 * side
    later = np.arange(per_lap, th.size)
    closures = pd.DataFrame({"step": later, "partner_step": later - per_lap})
    return steps, pos, closures


def test_closures_on_a_loop_beat_no_closures():
    fp = _hall()
    steps, pos, clos = _loop_walk()
    cfg = PF2Config(n_min=1500, n_max=3000, bin_xy_m=0.5, bin_theta_deg=2.0, use_straight=False)
    errs, means = {}, {}
    for use in (True, False):
        e = []
        for seed in (0, 1, 2):
            r = run_pf2(
                steps,
                fp,
                PF2Config(**{**cfg.__dict__, "use_closures": use}),
                np.random.default_rng(seed),
                closures=clos,
                x0=8.0,
                y0=8.0,
                heading0=0.0,
            )
            assert not r.history.recovered.any()
            e.append(np.hypot(r.track.x - pos[:, 0], r.track.y - pos[:, 1]))
        errs[use] = np.concatenate(e)
        means[use] = [float(v.mean()) for v in e]
    # drift ~0.35 deg/step over 144 steps: without closures the loop opens by metres
    assert np.percentile(errs[False], 90) > 3.0
    # closures pull each lap onto the earlier ones
    assert np.mean(means[True]) < 0.8 * np.mean(means[False])
    assert np.percentile(errs[True], 90) < 0.85 * np.percentile(errs[False], 90)


def test_parse_ablations():
    assert parse_ablations(" noclosures, nostraight ") == ["noclosures", "nostraight"]
    assert parse_ablations("") == []
    with pytest.raises(ValueError, match="unknown ablation"):
        parse_ablations("nowalls")
