"""The fused step (`propagate_select`) keeps exactly the particles the separate passes keep."""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference_runs import corridor_floorplan, rooms_floorplan

import pfsurvey.filters.run as run_mod
from pfsurvey.filters.pf import InitSpec, KLDParams, StepModel, run_filter
from pfsurvey.filters.resampling import UniformAlias, alias_table

WALK = np.r_[0.0, [0.0] * 4, math.pi / 2, [0.0] * 6, -math.pi / 2, [0.0] * 5]


def _run(plan, kld, seed, fused, monkeypatch, dtheta=WALK, model=None):
    calls = []
    with monkeypatch.context() as m:
        if fused:
            orig = run_mod.propagate_select
            m.setattr(run_mod, "propagate_select", lambda *a: calls.append(1) or orig(*a))
        else:
            m.setattr(run_mod, "select_args", lambda fp: None)
        rng = np.random.default_rng(seed)
        h = run_filter(
            dtheta,
            plan,
            rng,
            model=StepModel() if model is None else model,
            init=InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(5)),
            kld=kld,
        )
    assert (len(calls) >= dtheta.size - 1) == fused  # the fused step ran on every step
    return h, rng.random()


def _same(a, b):
    for k in ("x", "y", "theta", "w", "parent", "offsets", "recovered", "n_drawn"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k


@pytest.mark.parametrize("draw", ["multinomial", "stratified"])
@pytest.mark.parametrize("n_min", [40, 504])
def test_fused_step_is_bit_identical(monkeypatch, draw, n_min):
    kld = KLDParams(bin_xy_m=1.0, bin_theta_rad=math.radians(15), n_min=n_min, parent_draw=draw)
    (h1, r1), (h2, r2) = (_run(rooms_floorplan(), kld, 5, f, monkeypatch) for f in (True, False))
    _same(h1, h2)
    assert r1 == r2  # the generator ends at the same place


def test_fused_step_with_many_batches_and_a_cap(monkeypatch):
    # a narrow corridor walked at an angle kills most candidates: several batches a step
    kld = KLDParams(bin_xy_m=0.5, bin_theta_rad=math.radians(5), n_min=200, n_max=300)
    d = np.r_[0.0, [0.02] * 25]
    model = StepModel(0.75, 0.5, math.radians(20.0))
    (h1, r1), (h2, r2) = (
        _run(corridor_floorplan(), kld, 9, f, monkeypatch, dtheta=d, model=model)
        for f in (True, False)
    )
    _same(h1, h2)
    assert r1 == r2
    assert (h1.n_drawn[2:] > h1.counts()[2:]).all() and (h1.counts() == 300).all()


def test_uniform_alias_is_the_alias_table_of_equal_weights():
    ua = UniformAlias()
    for n in (1, 7, 504, 16433):
        for w in (np.full(n, 1.0 / n), np.ones(n), np.full(n, 3.3)):
            p, a = alias_table(w)
            q, b = ua(n)
            assert np.array_equal(p, q) and np.array_equal(a, b)
