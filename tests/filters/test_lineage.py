"""The "lineage" generation scheme (`pfsurvey.filters.lineage`): systematic counts, the plan
of a generation, and whole runs that keep every lineage the walls and weights allow."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from reference_runs import rooms_floorplan
from test_pf2 import _hall, _loop_walk

from pfsurvey.config import PF2Config
from pfsurvey.filters.lineage import plan_generation, systematic_counts
from pfsurvey.filters.model import WeightTerm
from pfsurvey.filters.pf import InitSpec, KLDParams, StepModel, run_filter
from pfsurvey.filters.smoothers import smooth_pruning
from pfsurvey.tasks.pf2 import run_pf2


def test_systematic_counts_are_floor_or_ceil_of_the_expected_count():
    rng = np.random.default_rng(3)
    w = rng.random(500) * (rng.random(500) > 0.2)  # a fifth weigh nothing
    for n in (1, 77, 500, 1234):
        c = systematic_counts(w, n, float(rng.random()))
        expect = n * w / w.sum()
        assert c.sum() == n
        assert (c[w == 0] == 0).all()
        assert (c >= np.floor(expect) - 1e-9).all() and (c <= np.ceil(expect) + 1e-9).all()


def test_equal_survivors_each_keep_their_child_and_the_dead_are_refilled():
    w = np.ones(1000)
    w[::10] = 0.0  # 100 dead
    chosen, uniform = plan_generation(w.copy(), 1000, True, 0.5, 0.3)
    counts = np.bincount(chosen, minlength=1000)
    assert uniform and chosen.size == 1000
    assert (counts[w > 0] >= 1).all() and (counts[w == 0] == 0).all()
    assert counts.max() == 2 and np.all(np.diff(chosen) >= 0)  # copies side by side
    # the KLD rule asks for fewer than the survivors: a systematic thinning
    chosen, _ = plan_generation(w.copy(), 450, True, 0.5, 0.3)
    assert chosen.size == 450 and np.bincount(chosen).max() == 1


def test_weighted_cloud_is_carried_with_split_copies_until_the_ess_drops():
    rng = np.random.default_rng(1)
    w = 0.5 + rng.random(800)
    w[:80] = 0.0
    ww = w.copy()
    chosen, uniform = plan_generation(ww, 900, False, 0.5, 0.7)
    assert not uniform and chosen.size == 900
    counts = np.bincount(chosen, minlength=800)
    assert (counts[w > 0] >= 1).all()
    # the copies share their particle's weight: the weighted cloud is unchanged
    per_particle = np.bincount(chosen, weights=ww[chosen], minlength=800)
    assert np.allclose(per_particle, w)
    # a collapsed cloud (ESS about 2 of 900) is resampled
    w2 = np.full(800, 1e-6)
    w2[:2] = 1.0
    chosen, uniform = plan_generation(w2, 900, False, 0.5, 0.7)
    assert uniform and chosen.size == 900 and set(np.unique(chosen)) <= set(range(800))
    assert np.bincount(chosen)[:2].min() >= 449


def _open_run(resampling: str, n: int = 400, steps: int = 16):
    """A walk in the middle of a 30 m hall: no move reaches a wall."""
    kld = KLDParams(
        bin_xy_m=1.0, bin_theta_rad=math.radians(10), n_min=n, n_max=n, resampling=resampling
    )
    h = run_filter(
        np.zeros(steps),
        _hall(),
        np.random.default_rng(0),
        kld=kld,
        init=InitSpec(5.0, 15.0, 0.5, 0.0, math.radians(2)),
    )
    return h


def test_lineage_without_deaths_or_weights_keeps_every_lineage():
    h = _open_run("lineage")
    for t in range(1, h.n_steps):
        g = h.generation(t)
        prev = h.generation(t - 1)
        assert (h.parent[g] - prev.start).tolist() == list(range(400))
    assert (smooth_pruning(h).support == 400).all()
    assert h.extra["carried_weights"]
    # the paper's i.i.d. redraws lose most lineages for nothing
    assert smooth_pruning(_open_run("paper")).support[0] < 100


def test_lineage_unknown_scheme_and_threshold_are_refused():
    with pytest.raises(ValueError, match="resampling"):
        KLDParams(resampling="iid")
    with pytest.raises(ValueError, match="ess_threshold"):
        KLDParams(resampling="lineage", ess_threshold=1.5)


def test_paper_scheme_closures_on_a_loop_beat_no_closures():
    """`test_pf2.test_closures_on_a_loop_beat_no_closures` (which runs PF2's default,
    "lineage": closure weights carried, resampled when the ESS drops) with the paper's scheme,
    kept as the baseline."""
    fp = _hall()
    steps, pos, clos = _loop_walk()
    cfg = PF2Config(
        n_min=1500,
        n_max=3000,
        bin_xy_m=0.5,
        bin_theta_deg=2.0,
        use_straight=False,
        resampling="paper",
    )
    means = {}
    for use in (True, False):
        e = []
        for seed in (0, 1, 2):
            r = run_pf2(
                steps,
                fp,
                replace(cfg, use_closures=use),
                np.random.default_rng(seed),
                closures=clos,
                x0=8.0,
                y0=8.0,
                heading0=0.0,
            )
            assert not r.history.recovered.any()
            e.append(float(np.hypot(r.track.x - pos[:, 0], r.track.y - pos[:, 1]).mean()))
        means[use] = np.mean(e)
    assert means[True] < 0.8 * means[False]


class _EveryThird(WeightTerm):
    """Weighs every third step by the distance to a line (the carried weights' path)."""

    def active(self, t: int) -> bool:
        return t % 3 == 0

    def weight(self, t, parent, x0, y0, x, y, theta):
        return np.exp(-0.5 * (y - 1.5) ** 2)


def _rooms_run(monkeypatch, fused: bool, hook, n_min: int, n_max: int, count=None):
    import pfsurvey.filters.lineage as lin
    import pfsurvey.filters.run as run_mod

    with monkeypatch.context() as m:
        if not fused:
            m.setattr(run_mod, "select_args", lambda fp: None)
        if count is not None:
            m.setattr(lin, "counts_bins", lambda kld: count)
        kld = KLDParams(
            bin_xy_m=1.0,
            bin_theta_rad=math.radians(15),
            n_min=n_min,
            n_max=n_max,
            resampling="lineage",
        )
        rng = np.random.default_rng(5)
        walk = np.r_[0.0, [0.0] * 4, math.pi / 2, [0.0] * 6, -math.pi / 2, [0.0] * 5]
        h = run_filter(
            walk,
            rooms_floorplan(),
            rng,
            model=StepModel(0.75, 0.3, math.radians(8)),
            init=InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(5)),
            kld=kld,
            hook=hook,
        )
    return h, rng.random()


@pytest.mark.parametrize("hook", [None, _EveryThird()], ids=["equal", "carried"])
@pytest.mark.parametrize("n_min, n_max", [(300, 300), (200, 900)], ids=["fixed", "kld"])
def test_fused_lineage_step_keeps_what_the_separate_passes_keep(monkeypatch, hook, n_min, n_max):
    # the fused step (lineage_move, keep_refilled, keep_carried) against propagate + the wall
    # test + plan_generation + compact: the same draws and picks; positions (and the hook's
    # weights of them) within the fused move's trigonometry (sin_cos, 1e-16 of libm)
    (h1, r1), (h2, r2) = (_rooms_run(monkeypatch, f, hook, n_min, n_max) for f in (True, False))
    for k in ("parent", "offsets", "recovered", "n_drawn"):
        assert np.array_equal(getattr(h1, k), getattr(h2, k)), k
    for k in ("x", "y", "theta", "w"):
        np.testing.assert_allclose(getattr(h1, k), getattr(h2, k), rtol=1e-12, atol=1e-12)
    assert r1 == r2  # the generator ends at the same place
    assert (h1.counts()[1:] >= n_min).all() and h1.counts().max() > n_min or n_min == n_max
    if hook is not None:
        assert not np.all(h1.w == h1.w[0])  # the carried weights' path ran


def test_a_fixed_particle_count_counts_no_bins_and_keeps_the_same_particles(monkeypatch):
    (h1, r1), (h2, r2) = (
        _rooms_run(monkeypatch, True, _EveryThird(), 300, 300, count=c) for c in (False, True)
    )
    for k in ("x", "y", "theta", "w", "parent", "offsets", "n_drawn"):
        assert np.array_equal(getattr(h1, k), getattr(h2, k)), k
    assert r1 == r2
