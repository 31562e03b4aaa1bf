"""`pfsurvey.filters.kernels.sin_cos`, the lineage move's inlined trigonometry, against libm."""

from __future__ import annotations

import math

import numba
import numpy as np

from pfsurvey.filters.kernels import sin_cos


@numba.njit(cache=True)
def _both(a, s, c):  # pragma: no cover - compiled
    for i in range(a.size):
        s[i], c[i] = sin_cos(a[i])


def _eval(a):
    s, c = np.empty_like(a), np.empty_like(a)
    _both(a, s, c)
    return s, c


def test_sin_cos_is_within_one_ulp_of_one_of_libm():
    rng = np.random.default_rng(0)
    quarter = np.arange(-400, 401) * (math.pi / 4)
    a = np.concatenate(
        [
            rng.uniform(-4 * math.pi, 4 * math.pi, 200_000),
            rng.uniform(-1e-9, 1e-9, 10_000),
            quarter,
            np.nextafter(quarter, np.inf),
            np.nextafter(quarter, -np.inf),
            rng.uniform(-9e4, 9e4, 20_000),
            [0.0, -0.0, 5e-324],
        ]
    )
    s, c = _eval(a)
    assert np.abs(s - np.sin(a)).max() <= 2.0**-52
    assert np.abs(c - np.cos(a)).max() <= 2.0**-52
    assert np.abs(s * s + c * c - 1.0).max() <= 4 * 2.0**-52
    tiny = np.abs(a) < 1e-9  # small arguments keep their relative accuracy
    assert np.array_equal(s[tiny], np.sin(a[tiny])) and np.all(c[tiny] == 1.0)


def test_sin_cos_hands_large_and_non_finite_arguments_to_libm():
    a = np.array([1e5, -3.5e7, 1e300, math.inf, -math.inf, math.nan])
    s, c = _eval(a)
    want_s = np.array([math.sin(x) if math.isfinite(x) else math.nan for x in a])
    want_c = np.array([math.cos(x) if math.isfinite(x) else math.nan for x in a])
    np.testing.assert_array_equal(s, want_s)
    np.testing.assert_array_equal(c, want_c)
