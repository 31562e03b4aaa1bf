"""Resampling schemes: ancestor indices drawn from particle weights.

Every scheme has one signature, ``fn(weights, n, rng) -> (n,) int64`` indices into
``weights``, and is picked by name with `resample` (names in `RESAMPLERS`), as in the
``particles`` library. Weights need not be normalised; they must be non-negative with a
positive sum (with a zero sum every index is the last one).

``multinomial``
    ``n`` i.i.d. draws by inverting the cumulative weights at ``n`` uniforms
    (``rng.random(n)``). Depletion recovery and FFBSi's final generation use it.
``alias``
    ``n`` i.i.d. draws with the same distribution in O(1) each from a Walker/Vose alias
    table (``rng.random(n)``, one uniform a draw, but not the same indices as
    ``multinomial`` for the same uniforms). The filter's step kernel
    (`pfsurvey.filters.kernels.propagate`) builds the table once per step with
    `alias_table` and draws with `alias_pick` inside its loop, interleaved with the move's
    noise.
``systematic``
    One uniform ``u`` (``rng.random()``) and the points ``(u + i) / n``, i = 0 .. n - 1:
    low variance, not i.i.d. FFBSm thins large generations with it.

The stream each scheme takes from ``rng`` is part of the contract: the filters' outputs
for a seed depend on it (``tests/filters/test_same_outputs.py``).
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np

__all__ = [
    "RESAMPLERS",
    "resample",
    "multinomial",
    "alias",
    "systematic",
    "alias_table",
    "alias_pick",
    "UniformAlias",
    "search_cdf",
    "stratified_shuffled",
]


def _cumulative(weights) -> np.ndarray:
    w = np.asarray(weights, np.float64)
    if w.ndim != 1 or w.size == 0:
        raise ValueError(f"resampling needs a non-empty (n,) weight array, got shape {w.shape}")
    return np.cumsum(w)


def _inverse_cdf(cw: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Index of the first cumulative weight above each ``u * total`` (u in [0, 1))."""
    return np.minimum(np.searchsorted(cw, u * cw[-1], side="right"), cw.size - 1)


def multinomial(weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` i.i.d. ancestors by inverse CDF.

    Parameters
    ----------
    weights : (N,) float
        Non-negative particle weights (any positive sum).
    n : int
        Number of draws.
    rng : numpy.random.Generator
        Takes ``rng.random(n)``.

    Returns
    -------
    (n,) int64
        Indices into ``weights``.

    Examples
    --------
    >>> multinomial(np.array([0.0, 1.0, 0.0]), 3, np.random.default_rng(0)).tolist()
    [1, 1, 1]
    """
    cw = _cumulative(weights)
    return _inverse_cdf(cw, rng.random(int(n)))


def systematic(weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` ancestors by systematic resampling (see the module docstring).

    Parameters
    ----------
    weights : (N,) float
    n : int
    rng : numpy.random.Generator
        Takes one ``rng.random()``.

    Returns
    -------
    (n,) int64, sorted

    Examples
    --------
    >>> systematic(np.array([1.0, 1.0, 2.0]), 4, np.random.default_rng(0)).tolist()
    [0, 1, 2, 2]
    """
    cw = _cumulative(weights)
    n = int(n)
    pos = (rng.random() + np.arange(n)) / n * cw[-1]
    return np.minimum(np.searchsorted(cw, pos, side="right"), cw.size - 1)


def alias(weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` i.i.d. ancestors from an alias table (`alias_table`, `alias_pick`).

    Parameters
    ----------
    weights : (N,) float
    n : int
    rng : numpy.random.Generator
        Takes ``rng.random(n)``.

    Returns
    -------
    (n,) int64

    Examples
    --------
    >>> alias(np.array([0.0, 3.0, 0.0]), 3, np.random.default_rng(0)).tolist()
    [1, 1, 1]
    """
    _cumulative(weights)  # the same checks as the other schemes
    prob, table = alias_table(np.ascontiguousarray(weights, np.float64))
    return _alias_picks(prob, table, rng.random(int(n)))


RESAMPLERS: dict[str, Callable[[np.ndarray, int, np.random.Generator], np.ndarray]] = {
    "multinomial": multinomial,
    "alias": alias,
    "systematic": systematic,
}


def resample(
    weights: np.ndarray, n: int, rng: np.random.Generator, scheme: str = "multinomial"
) -> np.ndarray:
    """``n`` ancestor indices drawn from ``weights`` by the scheme called ``scheme``.

    Raises
    ------
    ValueError
        For an unknown scheme or an empty or multi-dimensional weight array.
    """
    try:
        fn = RESAMPLERS[scheme]
    except KeyError:
        raise ValueError(
            f"unknown resampling scheme {scheme!r} (known: {', '.join(RESAMPLERS)})"
        ) from None
    return fn(weights, n, rng)


# --------------------------------------------------------------------------- numba kernels


@numba.njit(cache=True, nogil=True)
def alias_table(w):  # pragma: no cover - compiled
    """Walker/Vose alias table of the weights ``w`` (n,) float64: (prob (n,) float64,
    alias (n,) int64) for `alias_pick`."""
    n = w.size
    total = 0.0
    for i in range(n):
        total += w[i]
    prob = np.empty(n)
    table = np.arange(n)
    small = np.empty(n + 1, np.int64)
    large = np.empty(n + 1, np.int64)
    ns = 0
    nl = 0
    for i in range(n):
        p = w[i] * n / total
        prob[i] = p
        # branch-free partition (the weights' order is random): write both, count one
        s = p < 1.0
        small[ns] = i
        large[nl] = i
        ns += s
        nl += 1 - s
    while ns > 0 and nl > 0:
        ns -= 1
        s = small[ns]
        g = large[nl - 1]
        table[s] = g
        pg = (prob[g] + prob[s]) - 1.0
        prob[g] = pg
        if pg < 1.0:
            nl -= 1
            small[ns] = g
            ns += 1
    for i in range(nl):
        prob[large[i]] = 1.0
    for i in range(ns):
        prob[small[i]] = 1.0
    return prob, table


class UniformAlias:
    """The alias table `alias_table` builds for ``n`` equal weights, without building it.

    Equal weights give every ``prob`` the same value, so every index is "small" or every
    index is "large": no pairing happens, ``prob`` ends all 1.0 and ``alias`` is
    ``arange(n)``, whatever the common value. ``UniformAlias()(n)`` returns views of
    ``(ones(n), arange(n))`` from buffers grown as needed (read-only; valid until a call
    with a larger ``n``).
    """

    def __init__(self):
        self._prob = np.ones(0)
        self._alias = np.arange(0)

    def __call__(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        if self._prob.size < n:
            cap = max(int(n), int(1.5 * self._prob.size))
            self._prob = np.ones(cap)
            self._alias = np.arange(cap, dtype=np.int64)
            self._prob.flags.writeable = self._alias.flags.writeable = False
        return self._prob[:n], self._alias[:n]


@numba.njit(cache=True, nogil=True)
def alias_pick(prob, table, u):  # pragma: no cover - compiled
    """The index an alias table (`alias_table`) gives for one uniform ``u`` in [0, 1)."""
    n = prob.size
    v = u * n
    j = int(v)
    if j >= n:
        j = n - 1
    return j if v - j < prob[j] else table[j]


@numba.njit(cache=True, nogil=True)
def _alias_picks(prob, table, u):  # pragma: no cover - compiled
    out = np.empty(u.size, np.int64)
    for i in range(u.size):
        out[i] = alias_pick(prob, table, u[i])
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def search_cdf(cum, target):  # pragma: no cover - compiled
    """First index ``i`` with ``cum[i] > target`` (``cum`` non-decreasing, (n,) float64),
    ``n - 1`` when there is none: ``searchsorted(cum, target, "right")`` clipped, the
    inverse-CDF step of a draw inside a numba loop."""
    lo = 0
    hi = cum.size - 1
    while lo < hi:
        mid = (lo + hi) >> 1
        if cum[mid] > target:
            hi = mid
        else:
            lo = mid + 1
    return lo


@numba.njit(cache=True, nogil=True)
def stratified_shuffled(cum, n, rng):  # pragma: no cover - compiled
    """``n`` ancestors by stratified resampling, in random order.

    One uniform in each stratum ``[i / n, (i + 1) / n)`` is inverted through the cumulative
    weights (a merge, O(n + N)); the result is then shuffled (Fisher-Yates), so that any
    prefix of it is a uniformly random subset of the strata: the KLD loop keeps only a prefix
    of each batch. Each draw is marginally the weights' distribution; the offspring count of
    a particle differs from ``n w`` by less than 2.

    Parameters
    ----------
    cum : (N,) float64
        Cumulative weights (non-decreasing, positive total).
    n : int
    rng : numpy.random.Generator
        Takes ``n`` uniforms for the strata, then ``n - 1`` more for the shuffle.

    Returns
    -------
    (n,) int64
        Indices into the weights.
    """
    out = np.empty(n, np.int64)
    total = cum[cum.size - 1]
    j = 0
    last = cum.size - 1
    for i in range(n):
        target = (i + rng.random()) / n * total
        while j < last and cum[j] <= target:
            j += 1
        out[i] = j
    for i in range(n - 1, 0, -1):
        k = int(rng.random() * (i + 1))  # a uniform integer 0 .. i (rng.integers is 10x slower)
        tmp = out[i]
        out[i] = out[k]
        out[k] = tmp
    return out
