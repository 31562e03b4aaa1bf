"""The walk page's closure numbers count one thing each, and agree with each other.

The figure's validated step closures are the ``closures`` table that the true/false counts
score; the title's segment pairs are the candidates (`pfsurvey.report.figures_walk`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pfsurvey.closures.detect import detect_closures
from pfsurvey.closures.magnetic import mag_features, resample_bins
from pfsurvey.config import ClosuresConfig
from pfsurvey.report.figures_walk import closure_step_pairs

from .synth import rectangle_walk


def test_validated_step_pairs_are_the_closures_pf2_weighs():
    cfg = ClosuresConfig()
    w = rectangle_walk(0)
    ts, xs = resample_bins(w.mag_t_ms, w.mag_xyz, cfg.mag_rate_hz)
    out = detect_closures(
        np.arange(len(w.step_t_ms)), w.step_t_ms, w.pf1_xy, ts, mag_features(ts, xs), cfg
    )
    every = out.pairs
    assert (~every["valid"]).any()  # some rejected, drawn but not counted as closures
    pairs = closure_step_pairs(every)
    ok = pairs[pairs["valid"]]
    assert len(ok) == len(out.valid) > 0
    key = ["step", "partner_step"]
    assert sorted(map(tuple, ok[key].to_numpy())) == sorted(map(tuple, out.valid[key].to_numpy()))


def test_a_pair_validated_by_one_candidate_and_rejected_by_another_counts_once_as_valid():
    every = pd.DataFrame(
        {
            "step": [5, 5, 9],
            "partner_step": [1, 1, 2],
            "t_ms": [500, 500, 900],
            "partner_t_ms": [100, 100, 200],
            "valid": [False, True, False],
        }
    )
    pairs = closure_step_pairs(every)
    assert len(pairs) == 2
    assert pairs.set_index("step")["valid"].to_dict() == {5: True, 9: False}
