"""KLD-sampling: n_req formula, n_min rules, the sequential stopping rule."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm

from pfsurvey.filters.kld import bin_keys, kld_n_min, kld_n_req, kld_truncate, n_req_table

EPS, DELTA = 0.0109238, 0.01


def _formula(k, eps=EPS, delta=DELTA):
    z = norm.ppf(1 - delta)
    a = 2.0 / (9.0 * (k - 1))
    return (k - 1) / (2 * eps) * (1 - a + math.sqrt(a) * z) ** 3


@pytest.mark.parametrize("k", [2, 3, 5, 12, 50, 360, 5000])
def test_n_req_matches_formula(k):
    assert kld_n_req(k, EPS, DELTA) == pytest.approx(_formula(k), rel=1e-12)
    assert kld_n_req(k, 0.05, 0.05) == pytest.approx(_formula(k, 0.05, 0.05), rel=1e-12)


def test_n_req_vectorised_and_k1():
    ks = np.array([1, 2, 12, 360])
    got = kld_n_req(ks, EPS, DELTA)
    assert got[0] == 0.0
    assert np.allclose(got[1:], [_formula(k) for k in ks[1:]])
    # the paper chose eps so that n_req(k=2) is about 300
    assert 295 < kld_n_req(2, EPS, DELTA) < 305


def test_n_min_rules():
    assert kld_n_min("paper", 30.0, EPS, DELTA) == 504
    assert kld_n_min("paper", 1.0, EPS, DELTA) == 16433
    assert kld_n_min("wilson-hilferty", 30.0, EPS, DELTA) == 1134
    assert kld_n_min("wilson-hilferty", 1.0, EPS, DELTA) == 19420
    assert kld_n_min("fixed", 30.0, EPS, DELTA, n_min=77) == 77
    with pytest.raises(ValueError):
        kld_n_min("nope", 30.0)


def test_bin_keys_distinguish_bins():
    x = np.array([0.1, 1.9, 2.1, 0.1, 0.1, -0.1])
    y = np.array([0.1, 0.1, 0.1, 2.5, 0.1, 0.1])
    th = np.array([0.1, 0.1, 0.1, 0.1, math.radians(31), 0.1 + 2 * math.pi])
    k = bin_keys(x, y, th, 2.0, math.radians(30))
    assert k[0] == k[1]  # same bin
    assert len({k[0], k[2], k[3], k[4], k[5]}) == 5
    assert bin_keys([0.1], [0.1], [0.1 + 2 * math.pi], 2.0, math.radians(30))[0] == k[0]


def _sequential(keys, alive, n_min, n_max, table):
    seen, n = set(), 0
    for i, (key, a) in enumerate(zip(keys, alive)):
        if not a:
            continue
        seen.add(int(key))
        n += 1
        if n >= max(n_min, table[min(len(seen), len(table) - 1)]) or n >= n_max:
            return i + 1, n, len(seen), True
    return len(keys), n, len(seen), False


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_truncate_equals_one_at_a_time(seed):
    rng = np.random.default_rng(seed)
    table = n_req_table(5000, EPS, DELTA)
    m = 6000
    keys = rng.integers(0, 4 + 10 * seed, m) * 7919 + (rng.integers(0, 3, m) << 30)
    alive = rng.random(m) > 0.3
    for n_min, n_max in [(50, 100000), (504, 100000), (504, 400)]:
        assert kld_truncate(keys, alive, n_min, n_max, table) == _sequential(
            keys, alive, n_min, n_max, table
        )
