"""Random Fourier fields: the requested sd and squared-exponential correlation length."""

from __future__ import annotations

import numpy as np
import pytest

from pfsurvey.sim.fields import random_field


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_field_sd_and_correlation_length(seed):
    f = random_field(np.random.default_rng(seed), 8.0, 2.0, n_out=3, n_features=96)
    rng = np.random.default_rng(100)
    p = rng.uniform(0, 200, size=(20000, 2))
    a = rng.uniform(0, 2 * np.pi, size=20000)
    v0 = f(p)
    assert 6.5 < v0.std(axis=0).mean() < 9.5
    for d, lo, hi in [(1.0, 0.8, 0.95), (2.0, 0.5, 0.75), (8.0, -0.15, 0.15)]:
        v1 = f(p + d * np.column_stack([np.cos(a), np.sin(a)]))
        r = np.mean([np.corrcoef(v0[:, c], v1[:, c])[0, 1] for c in range(3)])
        assert lo < r < hi, (d, r)  # exp(-d^2 / 2 l^2): 0.88, 0.61, 0.00


def test_field_is_a_fixed_function_of_position():
    f = random_field(np.random.default_rng(4), 4.0, 4.0, n_features=48)
    p = np.random.default_rng(5).uniform(0, 50, size=(100, 2))
    assert np.array_equal(f(p), f(p.copy()))
    # chunked evaluation agrees with one pass
    assert np.allclose(f(p, chunk=7), f(p))
