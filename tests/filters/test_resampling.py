"""Resampling schemes: one signature, the right distribution, the documented random stream."""

from __future__ import annotations

import numpy as np
import pytest

from pfsurvey.filters.resampling import (
    RESAMPLERS,
    alias,
    alias_pick,
    alias_table,
    multinomial,
    resample,
    search_cdf,
    stratified_shuffled,
    systematic,
)

W = np.array([0.1, 0.0, 0.4, 0.2, 0.3, 0.0, 1.0])


@pytest.mark.parametrize("scheme", sorted(RESAMPLERS))
def test_one_signature_indices_in_range_zero_weights_never_drawn(scheme):
    idx = resample(W, 5000, np.random.default_rng(0), scheme)
    assert idx.shape == (5000,) and idx.dtype == np.int64
    assert ((idx >= 0) & (idx < W.size)).all()
    assert not np.isin(idx, np.flatnonzero(W == 0)).any()
    # unnormalised weights: the same draws as normalised ones
    assert np.array_equal(idx, RESAMPLERS[scheme](W / W.sum(), 5000, np.random.default_rng(0)))


@pytest.mark.parametrize("scheme", ["multinomial", "alias"])
def test_iid_schemes_follow_the_weights(scheme):
    n = 200_000
    freq = np.bincount(resample(W, n, np.random.default_rng(1), scheme), minlength=W.size) / n
    p = W / W.sum()
    assert np.abs(freq - p).max() < 4 * np.sqrt(p.max() * (1 - p.max()) / n)


def test_systematic_counts_are_within_one_of_the_expected():
    for seed in range(20):
        counts = np.bincount(systematic(W, 1000, np.random.default_rng(seed)), minlength=W.size)
        assert (np.abs(counts - 1000 * W / W.sum()) < 1 + 1e-9).all()


def test_stratified_shuffled_counts_within_two_and_any_prefix_is_unbiased():
    cum = np.cumsum(W)
    p = W / W.sum()
    head = np.zeros(W.size)
    for seed in range(200):
        idx = stratified_shuffled(cum, 1000, np.random.default_rng(seed))
        assert idx.dtype == np.int64 and not np.isin(idx, np.flatnonzero(W == 0)).any()
        assert (np.abs(np.bincount(idx, minlength=W.size) - 1000 * p) < 2).all()
        head += np.bincount(idx[:50], minlength=W.size)
    # the first 50 of each draw (what a KLD loop that stops early keeps) follow the weights:
    # the strata were shuffled, not left in index order
    freq = head / head.sum()
    assert np.abs(freq - p).max() < 4 * np.sqrt(p.max() * (1 - p.max()) / head.sum())
    # and the order differs between seeds
    a, b = (stratified_shuffled(cum, 1000, np.random.default_rng(s)) for s in (0, 1))
    assert not np.array_equal(a, b)


def test_alias_table_carries_each_weight_exactly():
    w = np.array([3.0, 1.0, 0.5, 0.0, 2.5, 1.0])
    prob, table = alias_table(w)
    # index i is drawn for u in [j/n, (j + prob[j])/n) of its own column j = i, and for the
    # rest of every column j whose alias is i
    mass = prob.copy()
    for j in range(w.size):
        mass[table[j]] += 1.0 - prob[j]
    assert np.allclose(mass / w.size, w / w.sum(), atol=1e-12)


def test_random_streams_are_the_documented_ones():
    # multinomial and alias: one uniform a draw, as rng.random(n); systematic: one uniform
    r1, r2 = np.random.default_rng(5), np.random.default_rng(5)
    u = r2.random(50)
    cw = np.cumsum(W)
    assert np.array_equal(
        multinomial(W, 50, r1),
        np.minimum(np.searchsorted(cw, u * cw[-1], side="right"), W.size - 1),
    )
    assert r1.random() == r2.random()
    r1, r2 = np.random.default_rng(6), np.random.default_rng(6)
    prob, table = alias_table(W)
    assert alias(W, 50, r1).tolist() == [alias_pick(prob, table, v) for v in r2.random(50)]
    r1, r2 = np.random.default_rng(7), np.random.default_rng(7)
    systematic(W, 50, r1)
    r2.random()
    assert r1.random() == r2.random()


def test_search_cdf_is_searchsorted_right_clipped():
    cum = np.cumsum(np.array([0.0, 1.0, 0.0, 2.0, 0.5]))
    for target in (-1.0, 0.0, 0.5, 1.0, 2.9, 3.0, 3.4, 3.5, 9.0):
        want = min(int(np.searchsorted(cum, target, side="right")), cum.size - 1)
        assert search_cdf(cum, target) == want


def test_errors_name_the_problem():
    with pytest.raises(ValueError, match="unknown resampling scheme 'stratified'"):
        resample(W, 3, np.random.default_rng(0), "stratified")
    with pytest.raises(ValueError, match="non-empty"):
        multinomial(np.zeros(0), 3, np.random.default_rng(0))
    with pytest.raises(ValueError, match="shape"):
        alias(np.ones((2, 2)), 3, np.random.default_rng(0))
