"""The scalable closure search finds the same closures as the all-pairs one (issue 16).

Three pieces of the closure stage were quadratic in the walk and were replaced:

* the MSP maximality filter compared every found pair with every other
  (`pfsurvey.closures.msp._dominated` now compares only pairs whose A spans can nest);
* `map_closures` scanned all step end times for each candidate (now two binary searches);
* the step-closure rows were built one dict at a time (now from arrays,
  `pfsurvey.closures.detect._step_closures`);
* `split_warping_path` walked the path point by point in Python (now vectorised).

The all-pairs versions are kept here as references, and every table of
`detect_closures` must be identical with them and without them, on a simulated
10-minute office walk (the ``bench_length`` walk: seed 1, one floor, one walk) and on
the synthetic rectangle walks.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import pfsurvey.closures.detect as detect_mod
import pfsurvey.closures.msp as msp_mod
from pfsurvey.closures.detect import CLOSURE_COLUMNS, detect_closures
from pfsurvey.closures.magnetic import mag_features, resample_bins
from pfsurvey.closures.mapping import map_closures
from pfsurvey.closures.msp import MSP
from pfsurvey.closures.validate import split_warping_path
from pfsurvey.config import ClosuresConfig

from .synth import rectangle_walk


def _dominated_all_pairs(msps: list[MSP], chunk: int = 0) -> np.ndarray:
    """The filter as it was: every pair against every other (quadratic)."""
    return np.array(
        [
            any(
                o != m
                and o.parallel == m.parallel
                and o.a_start <= m.a_start
                and m.a_end <= o.a_end
                and o.b_lo <= m.b_lo
                and m.b_hi <= o.b_hi
                for o in msps
            )
            for m in msps
        ],
        dtype=bool,
    )


def _map_closures_scan(step_t_ms, later_t_ms, earlier_t_ms, min_sep_steps=1):
    """`map_closures` as it was: a mask over all step end times."""
    st = np.asarray(step_t_ms, dtype=np.float64)
    lt = np.asarray(later_t_ms, dtype=np.float64)
    et = np.asarray(earlier_t_ms, dtype=np.float64)
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    if len(lt) == 0 or len(st) == 0:
        return empty
    xs, inv = np.unique(lt, return_inverse=True)
    ys = np.bincount(inv, weights=et) / np.bincount(inv)
    sel = np.flatnonzero((st >= xs[0]) & (st <= xs[-1]))
    if len(sel) == 0:
        return empty
    matched = np.interp(st[sel], xs, ys)
    k = np.clip(np.searchsorted(st, matched), 1, len(st) - 1)
    partner = np.where(np.abs(st[k - 1] - matched) <= np.abs(st[k] - matched), k - 1, k)
    if len(st) == 1:
        partner = np.zeros_like(sel)
    keep = sel - partner >= max(int(min_sep_steps), 1)
    return sel[keep].astype(np.int64), partner[keep].astype(np.int64), matched[keep]


def _split_warping_path_loop(index1, index2, max_run):
    """`split_warping_path` as it was: a Python loop over the path points."""
    i1 = np.asarray(index1, dtype=np.int64)
    i2 = np.asarray(index2, dtype=np.int64)
    p = len(i1)
    runs = []
    for idx in (i1, i2):
        first = 0
        for k in range(1, p + 1):
            if k == p or idx[k] != idx[first]:
                if k - 1 - first > max_run:
                    runs.append((first, k - 1))
                first = k
    pieces = []
    cur = 0
    for first, last in sorted(runs):
        if first - cur >= 1:
            pieces.append((i1[cur : first + 1], i2[cur : first + 1]))
        cur = max(cur, last)
    if p - cur >= 2:
        pieces.append((i1[cur:], i2[cur:]))
    return pieces


def _step_closures_rows(found, step_ids, st):
    """The step-closure table as it was: one dict per row."""
    rows = [
        {
            "step": step_ids[k],
            "partner_step": step_ids[p],
            "t_ms": round(st[k]),
            "partner_t_ms": round(st[p]),
            "candidate": cid,
            "valid": valid,
        }
        for later, partner, cid, valid in found
        for k, p in zip(later, partner)
    ]
    dtypes = {c: "int64" for c in CLOSURE_COLUMNS} | {"valid": "bool"}
    return pd.DataFrame(rows, columns=CLOSURE_COLUMNS + ["valid"]).astype(dtypes)


def _old_and_new(monkeypatch, *args) -> tuple:
    new = detect_closures(*args)
    with monkeypatch.context() as mp:
        mp.setattr(msp_mod, "_dominated", _dominated_all_pairs)
        mp.setattr(detect_mod, "map_closures", _map_closures_scan)
        mp.setattr(detect_mod, "_step_closures", _step_closures_rows)
        mp.setattr(detect_mod, "split_warping_path", _split_warping_path_loop)
        old = detect_closures(*args)
    return old, new


def _assert_same(old, new) -> None:
    for name in ("valid", "pairs", "candidates", "msps"):
        pd.testing.assert_frame_equal(
            getattr(new, name), getattr(old, name), check_exact=True, obj=name
        )


@pytest.fixture(scope="module")
def office10():
    """The 10-minute office walk of ``bench_length`` (seed 1), with a PF1-like path.

    The "PF1" positions are the true step end points scaled by 1.03, turned by 2 deg
    and shifted by a slow drift (up to ~1 m), so the search sees revisits that do not
    line up exactly.
    """
    from pfsurvey.config.sim import SimConfig
    from pfsurvey.sim.build import make_floors, simulate_walk, stream
    from pfsurvey.sim.wifi import place_aps

    cfg = SimConfig()
    floors = make_floors(1, 1, "office", cfg)
    aps = place_aps([f.layout for f in floors], stream(1, "aps"), cfg)
    w = simulate_walk(floors[0], aps, 1, 0, 1, 600.0, 100, 0, cfg)
    step_t = w["truth_steps"]["t_ms"].to_numpy(np.int64)
    tt = w["traj"].t_s * 1000.0
    xy = np.column_stack([np.interp(step_t, tt, w["traj"].xy[:, c]) for c in range(2)])
    a = np.deg2rad(2.0)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    s = np.linspace(0.0, 1.0, len(xy))
    pf1 = 1.03 * xy @ rot.T + np.column_stack([np.sin(3 * s), np.cos(2 * s) - 1])
    ccfg = ClosuresConfig()
    ts, mag = resample_bins(w["t_ms"], w["mag"], ccfg.mag_rate_hz)
    feats = mag_features(ts, mag, "components", t_acc_ms=w["t_ms"], acc=w["accel"])
    return np.arange(len(step_t)), step_t, pf1, ts, feats


def test_same_closures_on_a_simulated_10_minute_walk(monkeypatch, office10):
    old, new = _old_and_new(monkeypatch, *office10, ClosuresConfig())
    _assert_same(old, new)
    # the walk exercises what changed: many pairs, some inside others, valid closures
    msps = msp_mod.find_msps(office10[2], 3.0, 10, ClosuresConfig().min_segment_steps)
    assert len(new.msps) == len(msps) >= 30
    assert len(new.valid) > 0 and len(new.pairs) > 100


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("features", ["magnitude", "components"])
def test_same_closures_on_the_rectangle_walks(monkeypatch, seed, features):
    w = rectangle_walk(seed)
    cfg = ClosuresConfig()
    ts, xs = resample_bins(w.mag_t_ms, w.mag_xyz, cfg.mag_rate_hz)
    f = mag_features(ts, xs) if features == "magnitude" else xs[:, [0, 2]]
    args = (np.arange(len(w.step_t_ms)), w.step_t_ms, w.pf1_xy, ts, f, cfg)
    _assert_same(*_old_and_new(monkeypatch, *args))


def _random_msps(rng: np.random.Generator, n: int) -> list[MSP]:
    out = set()
    while len(out) < n:
        a0 = int(rng.integers(0, 400))
        a1 = a0 + int(rng.integers(0, 40))
        b0 = a1 + 1 + int(rng.integers(0, 300))
        b1 = b0 + int(rng.integers(0, 40))
        out.add(MSP(a0, a1, b0, b1) if rng.random() < 0.5 else MSP(a0, a1, b1, b0))
    return list(out)


@pytest.mark.parametrize("chunk", [1, 7, 1 << 20])
def test_dominated_matches_all_pairs(chunk):
    rng = np.random.default_rng(4)
    msps = _random_msps(rng, 600)
    # nested copies, so that many pairs are dominated, some on the A bound exactly
    msps += list({MSP(m.a_start + 1, m.a_end, m.b_start, m.b_end) for m in msps[:200]} - set(msps))
    got = msp_mod._dominated(msps, chunk=chunk)
    want = _dominated_all_pairs(msps)
    assert want.sum() > 100
    np.testing.assert_array_equal(got, want)
    assert msp_mod._dominated([]).shape == (0,)


def test_map_closures_matches_the_scan():
    rng = np.random.default_rng(5)
    st = np.cumsum(rng.uniform(400, 700, 500))
    for _ in range(200):
        lo = rng.uniform(-2000, st[-1])
        later = np.sort(lo + rng.uniform(0, 8000, int(rng.integers(1, 60))))
        earlier = np.sort(rng.uniform(0, st[-1], len(later)))
        for got, want in zip(
            map_closures(st, later, earlier, 3), _map_closures_scan(st, later, earlier, 3)
        ):
            np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("max_run", [-1, 0, 2, 5])
def test_split_warping_path_matches_the_loop(max_run):
    rng = np.random.default_rng(6)
    for p in [0, 1, 2, 3, *rng.integers(4, 300, 60)]:
        i1 = np.cumsum(rng.integers(0, 2, p) * (rng.random(p) < 0.9))
        i2 = np.cumsum(rng.choice([0, 0, 1, 2], p))
        got = split_warping_path(i1, i2, max_run)
        want = _split_warping_path_loop(i1, i2, max_run)
        assert len(got) == len(want)
        for (a, b), (c, d) in zip(got, want):
            np.testing.assert_array_equal(a, c)
            np.testing.assert_array_equal(b, d)
