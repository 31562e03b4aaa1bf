"""Particle filter core: walls, ancestor tree, pruning, depletion recovery, seeds, hooks."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from pf_standin import corridor_plan, rooms_plan

from pfsurvey.filters.model import WeightTerm
from pfsurvey.filters.pf import InitSpec, KLDParams, RecoverySpec, StepModel, run_filter
from pfsurvey.filters.smoothers import prune_mask, smooth_pruning

# corridor -> door at x in [4, 5] -> north into the left room -> east, staying left of x = 10
ROOM_WALK = np.r_[0.0, [0.0] * 4, math.pi / 2, [0.0] * 6, -math.pi / 2, [0.0] * 5]
SMALL = KLDParams(bin_xy_m=2.0, bin_theta_rad=math.radians(30), n_min=40, n_max=120)


def _room_hist(seed=0, kld=None):
    kld = KLDParams() if kld is None else kld
    return run_filter(
        ROOM_WALK,
        rooms_plan(),
        np.random.default_rng(seed),
        init=InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(5)),
        kld=kld,
    )


def _wall_lines(fp):
    return shapely.linestrings(fp.walls.reshape(-1, 2, 2))


def test_history_layout_and_kld_counts():
    h = _room_hist()
    assert h.n_steps == ROOM_WALK.size
    assert h.offsets[0] == 0 and h.offsets[-1] == h.x.size
    assert (h.counts() >= 504).all()
    assert (h.parent[h.generation(0)] == -1).all()
    for t in range(1, h.n_steps):
        p = h.parent[h.generation(t)]
        g = h.generation(t - 1)
        assert ((p >= g.start) & (p < g.stop)).all()
        assert np.isclose(h.w[h.generation(t)].sum(), 1.0)
    assert not h.recovered.any()


@pytest.mark.parametrize("draw", ["multinomial", "stratified"])
def test_kept_moves_never_cross_walls_and_pruned_paths_reach_the_room(draw):
    fp = rooms_plan()
    h = _room_hist(seed=3, kld=KLDParams(parent_draw=draw))
    assert (h.counts() >= 504).all() and not h.recovered.any()
    walls = shapely.union_all(_wall_lines(fp))
    kid = np.arange(h.offsets[1], h.x.size)
    par = h.parent[kid]
    segs = shapely.linestrings(np.stack([np.c_[h.x[par], h.y[par]], np.c_[h.x[kid], h.y[kid]]], 1))
    assert not shapely.intersects(segs, walls).any()
    mark = prune_mask(h)
    # every surviving lineage goes through the door into the left room
    last = h.generation(h.n_steps - 1)
    assert ((h.x[last] < 10) & (h.y[last] > 3)).all()
    for t in range(1, h.n_steps):
        g = h.generation(t)
        assert mark[g].any()
        assert mark[h.parent[g][mark[g]]].all()
    tr = smooth_pruning(h)
    assert tr.y[-1] > 3.0 and tr.x[-1] < 10.0


def test_pruning_equals_brute_force_lineage_tracing():
    h = run_filter(
        ROOM_WALK[:10],
        rooms_plan(),
        np.random.default_rng(5),
        init=InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(5)),
        kld=SMALL,
    )
    T = h.n_steps
    survivors = [set() for _ in range(T)]
    last = h.generation(T - 1)
    for i in range(last.start, last.stop):
        a, t = i, T - 1
        while a >= 0:
            survivors[t].add(a)
            a, t = h.parent[a], t - 1
    tr = smooth_pruning(h)
    for t in range(T):
        idx = np.array(sorted(survivors[t]))
        w = h.w[idx] if t == T - 1 else np.ones(idx.size)
        assert tr.x[t] == pytest.approx(np.average(h.x[idx], weights=w), abs=1e-9)
        assert tr.y[t] == pytest.approx(np.average(h.y[idx], weights=w), abs=1e-9)
        hh = math.atan2(
            np.average(np.sin(h.theta[idx]), weights=w), np.average(np.cos(h.theta[idx]), weights=w)
        )
        assert tr.heading[t] == pytest.approx(hh, abs=1e-9)
        assert tr.support[t] == idx.size
    assert set(np.flatnonzero(prune_mask(h))) == set().union(*survivors)


def test_same_seed_same_result_other_seed_differs():
    a, b, c = _room_hist(7), _room_hist(7), _room_hist(8)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.parent, b.parent)
    assert a.x.size != c.x.size or not np.array_equal(a.x, c.x)


def test_uniform_heading_when_start_heading_unknown():
    h = run_filter(
        np.zeros(1),
        corridor_plan(60, 20),
        np.random.default_rng(0),
        init=InitSpec(30.0, 10.0, 1.0, None),
    )
    th = h.theta[h.generation(0)]
    hist, _ = np.histogram(th, bins=12, range=(-math.pi, math.pi))
    assert hist.min() > 0.5 * hist.mean()
    assert (np.hypot(h.x - 30, h.y - 10) <= 1.0 + 1e-9).all()


def test_depletion_recovery_triggers_and_is_flagged():
    # walking 30 steps east in a 10 m corridor with a tight step length: the cloud dies at
    # the end wall (with the paper's sigma_l = l / 2 short steps keep a few alive)
    fp = corridor_plan(10.0, 3.0)
    h = run_filter(
        np.zeros(31),
        fp,
        np.random.default_rng(1),
        init=InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(2)),
        model=StepModel(0.75, 0.02, math.radians(0.5)),
        recovery=RecoverySpec(radius_m=3.0, noise_factor=3.0),
    )
    assert h.recovered.any()
    assert not h.recovered[:8].any()
    assert np.isfinite(h.x).all() and (h.counts() > 0).all()
    # re-seeded particles are inside the floor and keep a parent
    for t in np.flatnonzero(h.recovered):
        g = h.generation(t)
        assert fp.contains(h.x[g], h.y[g]).all()
        assert (h.parent[g] >= h.offsets[t - 1]).all()
    tr = smooth_pruning(h)
    assert np.isfinite(tr.x).all() and (tr.x <= 10).all()


def test_start_outside_floor_does_not_crash():
    h = run_filter(
        np.zeros(5),
        corridor_plan(10.0, 3.0),
        np.random.default_rng(2),
        init=InitSpec(-20.0, -20.0, 1.0, 0.0),
    )
    assert h.recovered[0] and np.isfinite(h.x).all()


class KillUpperHalf(WeightTerm):
    """A PF2-style hook: weight 0 above y = 1.5, 1 below; records accepted parents."""

    def __init__(self):
        self.accepted = []

    def weight(self, t, parent, x0, y0, x, y, theta):
        return np.where(y <= 1.5, 1.0, 0.0)

    def accept(self, t, parent, x, y, theta):
        self.accepted.append((t, parent.copy()))


def test_weight_hook_applies_and_sees_the_kept_generation():
    hook = KillUpperHalf()
    h = run_filter(
        np.zeros(8),
        corridor_plan(60, 3),
        np.random.default_rng(4),
        init=InitSpec(2.0, 1.0, 0.4, 0.0),
        hook=hook,
    )
    assert (h.y[h.offsets[1] :] <= 1.5).all()
    assert [t for t, _ in hook.accepted] == list(range(8))
    for t, p in hook.accepted[1:]:
        assert np.array_equal(p + h.offsets[t - 1], h.parent[h.generation(t)])


def test_step_model_noise_scale():
    h = run_filter(
        np.zeros(2),
        corridor_plan(200, 200),
        np.random.default_rng(0),
        init=InitSpec(100.0, 100.0, 0.0, 0.0, 0.0),
        model=StepModel(0.75, 0.375, math.radians(0.5)),
    )
    g = h.generation(1)
    d = np.hypot(h.x[g] - 100, h.y[g] - 100) * np.sign(h.x[g] - 100)
    assert d.mean() == pytest.approx(0.75, abs=0.05)
    assert d.std() == pytest.approx(0.375, rel=0.15)
    assert np.degrees(h.theta[g]).std() == pytest.approx(0.5, rel=0.15)


def test_real_floorplan_kernel_path_equals_shapely_standin():
    from pfsurvey.floorplan.model import Floorplan

    sp = rooms_plan()
    fp = Floorplan(sp.walkable, sp.walls)
    kw = dict(init=InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(5)))
    a = run_filter(ROOM_WALK, fp, np.random.default_rng(9), **kw)
    b = run_filter(ROOM_WALK, sp, np.random.default_rng(9), **kw)
    assert np.array_equal(a.offsets, b.offsets) and np.array_equal(a.x, b.x)
    assert np.array_equal(a.parent, b.parent)


def test_float32_storage_same_tree():
    from pfsurvey.filters.smoothers import smooth

    kw = dict(init=InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(5)))
    a = run_filter(ROOM_WALK, rooms_plan(), np.random.default_rng(3), **kw)
    b = run_filter(ROOM_WALK, rooms_plan(), np.random.default_rng(3), store_dtype=np.float32, **kw)
    assert b.x.dtype == np.float32 and b.parent.dtype == np.int32
    assert np.array_equal(a.parent, b.parent) and np.allclose(a.x, b.x, atol=1e-5)
    for name in ("pruning", "fl", "none"):
        assert np.allclose(smooth(name, a).x, smooth(name, b).x, atol=1e-4)


@pytest.mark.parametrize("own", [False, True])
def test_own_step_length_is_persistent_paper_noise_is_not(own):
    """40 straight steps in an open hall: the paper's i.i.d. length noise spreads the walked
    distance by sqrt(40) sigma_l; a per-particle step length spreads it by 40 length_sd."""
    n = 40
    model = (
        StepModel(0.75, 0.01, math.radians(0.1), length_sd_m=0.05)
        if own
        else StepModel(0.75, 0.05, math.radians(0.1))
    )
    h = run_filter(
        np.zeros(n + 1),
        corridor_plan(200, 200),
        np.random.default_rng(1),
        init=InitSpec(20.0, 100.0, 0.0, 0.0, 0.0),
        model=model,
        kld=KLDParams(bin_xy_m=0.5, bin_theta_rad=math.radians(5), n_min=2000, n_max=2000),
    )
    g = np.arange(h.offsets[n], h.offsets[n + 1])
    walked = h.x[g] - h.x[h.ancestors(g, n)]
    # (resampling without weights lets the population's mean length drift a little)
    assert walked.mean() == pytest.approx(n * 0.75, abs=1.0)
    expect = n * 0.05 if own else math.sqrt(n) * 0.05
    assert walked.std() == pytest.approx(expect, rel=0.2)
    # each particle's own moves are equal up to the small per-step noise
    if own:
        g1 = np.arange(h.offsets[n - 1], h.offsets[n])
        par = h.parent[g] - h.offsets[n - 1]
        last = h.x[g] - h.x[g1][par]
        prev = h.x[g1][par] - h.x[h.parent[g1[par]]]
        assert np.std(last - prev) < 0.03
