"""The "lineage" generation scheme (`pfsurvey.filters.lineage`): systematic counts, the plan
of a generation, and whole runs that keep every lineage the walls and weights allow."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from test_pf2 import _hall, _loop_walk

from pfsurvey.config import PF2Config
from pfsurvey.filters.lineage import plan_generation, systematic_counts
from pfsurvey.filters.pf import InitSpec, KLDParams, run_filter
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
