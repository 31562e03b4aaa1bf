"""The filter stepped as an iterator (`pfsurvey.filters.run.SMC`) is the filter run whole."""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference_runs import rooms_floorplan

from pfsurvey.filters.pf import InitSpec, KLDParams, run_filter
from pfsurvey.filters.run import SMC

# corridor -> door -> north into the left room -> east
WALK = np.r_[0.0, [0.0] * 4, math.pi / 2, [0.0] * 6, -math.pi / 2, [0.0] * 5]
INIT = InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(5))


@pytest.mark.parametrize("resampling", ["paper", "lineage"])
def test_for_state_in_filt_shows_every_generation_of_the_run(resampling):
    kld = KLDParams(resampling=resampling)
    filt = SMC(WALK, rooms_floorplan(), np.random.default_rng(4), init=INIT, kld=kld)
    seen = []
    for state in filt:
        assert state.n == state.x.size == state.w.size == state.parent.size
        assert np.isclose(state.w.sum(), 1.0)
        seen.append((state.t, state.x.copy(), state.y.copy(), state.w.copy()))
    hist = filt.result()
    want = run_filter(WALK, rooms_floorplan(), np.random.default_rng(4), init=INIT, kld=kld)
    assert [t for t, *_ in seen] == list(range(WALK.size))
    for t, x, y, w in seen:
        g = want.generation(t)
        assert np.array_equal(x, want.x[g]) and np.array_equal(y, want.y[g])
        assert np.array_equal(w, want.w[g])
    for k in ("x", "y", "theta", "w", "parent", "offsets", "recovered", "n_drawn"):
        assert np.array_equal(getattr(hist, k), getattr(want, k)), k


def test_result_after_a_few_steps_runs_the_rest():
    filt = SMC(WALK, rooms_floorplan(), np.random.default_rng(2), init=INIT)
    first = [next(filt).t for _ in range(3)]
    hist = filt.result()
    want = run_filter(WALK, rooms_floorplan(), np.random.default_rng(2), init=INIT)
    assert first == [0, 1, 2] and hist.n_steps == WALK.size
    assert np.array_equal(hist.x, want.x) and np.array_equal(hist.parent, want.parent)
    with pytest.raises(StopIteration):
        next(filt)


def test_a_hook_that_is_not_a_weight_term_is_refused():
    class Loose:
        def weight(self, t, parent, x0, y0, x, y, theta):
            return np.ones(np.asarray(x).size)

    with pytest.raises(TypeError, match="WeightTerm"):
        SMC(WALK, rooms_floorplan(), np.random.default_rng(0), init=INIT, hook=Loose())


def test_run_pf1_and_run_pf2_keep_paths_by_default_as_the_stages_do():
    from reference_runs import PF2_SMALL, room_walk

    from pfsurvey.config import PF1Config, PF2Config
    from pfsurvey.tasks.pf1 import run_pf1
    from pfsurvey.tasks.pf2 import run_pf2

    steps, fp = room_walk(), rooms_floorplan()
    for run, cfg in ((run_pf1, PF1Config()), (run_pf2, PF2Config(**PF2_SMALL))):
        kw = dict(x0=1.5, y0=1.5, heading0=0.0)
        got = run(steps, fp, cfg, np.random.default_rng(5), **kw)
        full = run(steps, fp, cfg, np.random.default_rng(5), history="full", **kw)
        assert cfg.smoother == "pruning" and not got.history.complete and full.history.complete
        assert got.table.equals(full.table)
