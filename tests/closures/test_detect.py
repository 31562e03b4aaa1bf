"""End to end on a synthetic walk with a known loop: closures join truly-close steps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pfsurvey.closures.detect import CANDIDATE_COLUMNS, CLOSURE_COLUMNS, detect_closures
from pfsurvey.closures.magnetic import mag_features, resample_bins
from pfsurvey.closures.truth import closure_truth_distance, count_true_false
from pfsurvey.config import ClosuresConfig

from .synth import SynthWalk, field_uT, rectangle_walk


def _run(w, features, cfg=ClosuresConfig()):
    ts, xs = resample_bins(w.mag_t_ms, w.mag_xyz, cfg.mag_rate_hz)
    if features == "magnitude":
        f = mag_features(ts, xs)
    else:  # the synthetic phone is exactly flat: up = +z
        f = np.column_stack([np.hypot(xs[:, 0], xs[:, 1]), xs[:, 2]])
    out = detect_closures(np.arange(len(w.step_t_ms)), w.step_t_ms, w.pf1_xy, ts, f, cfg)
    cl = out.valid
    d = np.hypot(*(w.true_xy[cl["step"]] - w.true_xy[cl["partner_step"]]).T)
    return out, d


PAPER_RULES = ClosuresConfig(max_cost_ratio=0.0)  # the paper's four rules only


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize(
    "cfg, min_closures", [(PAPER_RULES, 40), (ClosuresConfig(), 30)], ids=["paper-rules", "default"]
)
def test_components_closures_are_true(seed, cfg, min_closures):
    w = rectangle_walk(seed)
    out, d = _run(w, "components", cfg)
    cl, cand = out.valid, out.candidates
    n = len(w.step_t_ms)
    assert list(cl.columns) == CLOSURE_COLUMNS and list(cand.columns) == CANDIDATE_COLUMNS
    assert len(cl) >= min_closures  # most of the ~78 second-lap steps
    assert d.max() < 1.5  # every closure joins truly-close positions
    assert (cl["step"] > cl["partner_step"]).all()
    assert (cl["step"] >= n // 2 - 5).all() and (cl["partner_step"] < n // 2 + 5).all()
    assert (~cand["valid"]).any()  # validation rejected some pieces
    assert set(cand.loc[~cand["valid"], "rejected_by"]) <= {
        "length",
        "ratio",
        "mean_dist",
        "var_dist",
        "cost",
    }
    if cfg.max_cost_ratio == 0:
        assert "cost" not in set(cand["rejected_by"])
    assert (cand.loc[cand["valid"], "rejected_by"] == "").all()
    assert set(cl["candidate"]) <= set(cand.loc[cand["valid"], "candidate"])
    every = out.pairs
    assert len(every) > len(cl) and (~every["valid"]).any()
    valid_pairs = set(map(tuple, every.loc[every["valid"], ["step", "partner_step"]].to_numpy()))
    assert valid_pairs == set(map(tuple, cl[["step", "partner_step"]].to_numpy()))
    assert set(every.loc[every["valid"], "candidate"]) <= set(cand.loc[cand["valid"], "candidate"])
    # post-hoc truth, as the evaluation counts it
    truth = pd.DataFrame({"t_ms": w.step_t_ms, "x_m": w.true_xy[:, 0], "y_m": w.true_xy[:, 1]})
    np.testing.assert_allclose(closure_truth_distance(cl, truth), d)
    assert count_true_false(cl, truth) == (len(cl), 0)
    t_all, f_all = count_true_false(every, truth)
    assert t_all + f_all == len(every) and t_all >= len(cl)


def test_magnitude_closures_mostly_true():
    # magnitude alone is more ambiguous: a few closures near the MSP ends are offset
    # by ~2 m (the segments' R-wide halo, see the report); still bounded by R
    w = rectangle_walk(0)
    out, d = _run(w, "magnitude")
    assert len(d) >= 30
    assert (d < 1.5).mean() >= 0.9
    assert d.max() < ClosuresConfig().msp_radius_m


def test_no_loop_no_closures():
    # a straight 60 m walk never revisits a place
    rng = np.random.default_rng(0)
    st = 1_000_000 + np.arange(80, dtype=np.int64) * 500
    xy = np.column_stack([np.arange(80) * 0.75, np.zeros(80)])
    mt = np.arange(st[0], st[-1], 20, dtype=np.int64)
    mxy = np.column_stack([np.interp(mt, st, xy[:, 0]), np.zeros(len(mt))])
    w = SynthWalk(
        st,
        xy,
        xy + rng.normal(0, 0.2, xy.shape),
        mt,
        field_uT(mxy) + rng.normal(0, 0.3, (len(mt), 3)),
        mxy,
    )
    out, _ = _run(w, "magnitude")
    assert len(out.msps) == 0 and len(out.valid) == 0
    assert len(out.candidates) == 0


def test_wrong_field_is_rejected():
    # second lap's magnetic samples replaced by an unrelated field: DTW still aligns
    # something, validation must keep the matched points close on PF1 at least
    w = rectangle_walk(1)
    rng = np.random.default_rng(5)
    half = w.mag_t_ms >= w.step_t_ms[len(w.step_t_ms) // 2]
    xyz = w.mag_xyz.copy()
    xyz[half] = rng.normal([20, 5, -40], 6.0, (half.sum(), 3))
    w2 = type(w)(w.step_t_ms, w.true_xy, w.pf1_xy, w.mag_t_ms, xyz, w.mag_true_xy)
    out, d = _run(w2, "magnitude")
    good, _ = _run(w, "magnitude")
    assert len(out.valid) < 0.5 * len(good.valid)


class _Ctx:
    """The slice of StageContext the closures stage uses."""

    def __init__(self, tables):
        self.tables = tables
        self.notes = {}
        self.walk_dir = Path("walk")

    def read(self, stage, table=None):
        return self.tables[(stage, table or stage)]

    def note(self, k, v):
        self.notes[k] = v

    def warn(self, msg):
        self.notes.setdefault("warnings", []).append(msg)


def test_stage_on_synthetic_walk():
    from pfsurvey.tasks.closures import closures

    w = rectangle_walk(2)
    n = len(w.step_t_ms)
    pf1 = pd.DataFrame(
        {
            "step": np.arange(n),
            "t_ms": w.step_t_ms,
            "x_m": w.pf1_xy[:, 0],
            "y_m": w.pf1_xy[:, 1],
            "heading_rad": np.zeros(n),
        }
    )
    mag = pd.DataFrame(
        {"t_ms": w.mag_t_ms, "x": w.mag_xyz[:, 0], "y": w.mag_xyz[:, 1], "z": w.mag_xyz[:, 2]}
    )
    rng = np.random.default_rng(0)
    acc = pd.DataFrame(
        {
            "t_ms": w.mag_t_ms,
            "x": rng.normal(0, 0.3, len(mag)),
            "y": rng.normal(0, 0.3, len(mag)),
            "z": 9.81 + rng.normal(0, 0.5, len(mag)),
        }
    )
    steps = pf1[["step", "t_ms"]]
    ctx = _Ctx(
        {
            ("pf1", "pf1"): pf1,
            ("ingest", "mag"): mag,
            ("ingest", "accel"): acc,
            ("steps", "steps"): steps,
        }
    )
    out = closures(ctx, ClosuresConfig(mag_features="components"))
    assert set(out) == {"closures", "closures_all", "closure_candidates", "msps"}
    cl = out["closures"]
    d = np.hypot(*(w.true_xy[cl["step"]] - w.true_xy[cl["partner_step"]]).T)
    assert len(cl) >= 30 and d.max() < 1.5
    assert ctx.notes["closures"] == len(cl) and ctx.notes["msps"] == len(out["msps"])
    assert cl.dtypes["t_ms"] == np.int64
    assert (cl["t_ms"].to_numpy() == w.step_t_ms[cl["step"]]).all()
    with pytest.raises(ValueError, match="unknown magnetic features"):
        closures(ctx, ClosuresConfig(mag_features="bogus"))


def test_cost_rule_rejects_a_parallel_path_the_spatial_rules_accept():
    # second lap 2 m beside the first (PF1 puts it on the first lap): the paper's rules
    # accept it (mean distance < 3 m); the field there differs, so the cost rule rejects it
    w = rectangle_walk(0)
    half = len(w.step_t_ms) // 2
    shifted = w.mag_true_xy.copy()
    second = w.mag_t_ms > w.step_t_ms[half]
    shifted[second, 1] += 2.0
    rng = np.random.default_rng(3)
    mag = field_uT(shifted) + rng.normal(0, 0.3, (len(shifted), 3))
    truth_xy = w.true_xy.copy()
    truth_xy[half + 1 :, 1] += 2.0
    w2 = SynthWalk(w.step_t_ms, truth_xy, w.pf1_xy, w.mag_t_ms, mag, shifted)
    paper, d_paper = _run(w2, "components", PAPER_RULES)
    ours, d_ours = _run(w2, "components", ClosuresConfig())
    assert (d_paper > 1.5).sum() >= 4  # false closures pass
    assert (ours.candidates["rejected_by"] == "cost").any()
    assert (d_ours > 1.5).sum() < (d_paper > 1.5).sum()
