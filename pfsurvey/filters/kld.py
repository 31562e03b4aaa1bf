"""KLD-sampling (Fox 2001): how many particles a cloud occupying k bins needs.

``n_req(k) = (k-1)/(2 eps) * (1 - 2/(9(k-1)) + sqrt(2/(9(k-1))) z_{1-delta})^3``
(the Wilson-Hilferty approximation the paper prints), 0 for k <= 1.

The minimum particle count ``n_min`` (docs/decisions.md) is selected by a named rule,
evaluated at ``k = 2 pi / bin_theta`` (the cloud has converged to one x-y bin but fills
every heading bin):

* ``"paper"``: ``ceil((k-1) / (2 eps))``, which reproduces the paper's stated values
  (504 for PF1's 30 deg bins, 16433 for PF2's 1 deg bins, eps = 0.0109238);
* ``"wilson-hilferty"``: ``ceil(n_req(k))`` with the printed formula (1134 and 19420);
* ``"fixed"``: the configured ``n_min`` as given.

`kld_truncate` applies the sequential KLD stopping rule to a batch of candidate
particles drawn i.i.d. in order, which is exactly equivalent to drawing them one at a
time and stopping as soon as ``n >= max(n_min, n_req(k))``.
"""

from __future__ import annotations

import math
from statistics import NormalDist  # exact normal quantile (AS241) without importing scipy

import numba
import numpy as np

__all__ = [
    "kld_n_req",
    "kld_n_min",
    "n_req_table",
    "bin_keys",
    "bin_key",
    "kld_truncate",
    "kld_need",
    "N_MIN_RULES",
]

N_MIN_RULES = ("paper", "wilson-hilferty", "fixed")


def kld_n_req(k, epsilon: float = 0.0109238, delta: float = 0.01):
    """Particles required by KLD-sampling for ``k`` occupied bins.

    Parameters
    ----------
    k : int or array_like of int
        Number of occupied bins.
    epsilon : float
        Bound on the KL divergence between the sample and the true posterior.
    delta : float
        The bound holds with probability ``1 - delta``.

    Returns
    -------
    float or ndarray of float
        ``n_req`` (not rounded); 0 where ``k <= 1``.

    Examples
    --------
    >>> round(float(kld_n_req(2)), 1)   # the paper picks eps so that this is about 300
    301.4
    """
    k = np.asarray(k, dtype=np.float64)
    z = NormalDist().inv_cdf(1.0 - delta)
    km1 = np.maximum(k - 1.0, 1.0)
    a = 2.0 / (9.0 * km1)
    n = km1 / (2.0 * epsilon) * (1.0 - a + np.sqrt(a) * z) ** 3
    n = np.where(k > 1, n, 0.0)
    return float(n) if n.ndim == 0 else n


def kld_n_min(
    rule: str,
    bin_theta_deg: float,
    epsilon: float = 0.0109238,
    delta: float = 0.01,
    n_min: int | None = None,
) -> int:
    """The minimum particle count under a named rule (see the module docstring).

    Parameters
    ----------
    rule : {"paper", "wilson-hilferty", "fixed"}
    bin_theta_deg : float, deg
        Heading bin size; ``k = round(360 / bin_theta_deg)``.
    epsilon, delta : float
    n_min : int, optional
        The configured value, used by ``"fixed"``.

    Examples
    --------
    >>> kld_n_min("paper", 30.0), kld_n_min("paper", 1.0)
    (504, 16433)
    >>> kld_n_min("wilson-hilferty", 30.0), kld_n_min("wilson-hilferty", 1.0)
    (1134, 19420)
    """
    k = int(round(360.0 / bin_theta_deg))
    if rule == "paper":
        return int(math.ceil((k - 1) / (2.0 * epsilon)))
    if rule == "wilson-hilferty":
        return int(math.ceil(kld_n_req(k, epsilon, delta)))
    if rule == "fixed":
        if n_min is None:
            raise ValueError("n_min rule 'fixed' needs n_min")
        return int(n_min)
    raise ValueError(f"unknown n_min rule {rule!r} (known: {', '.join(N_MIN_RULES)})")


def n_req_table(k_max: int, epsilon: float, delta: float) -> np.ndarray:
    """``ceil(n_req(k))`` for k = 0..k_max as an int64 array (index = k)."""
    return np.ceil(kld_n_req(np.arange(k_max + 1), epsilon, delta)).astype(np.int64)


@numba.njit(cache=True, nogil=True)
def kld_need(k, table, n_min, n_max):  # pragma: no cover - compiled
    """The KLD rule's particle count for ``k`` occupied bins, the one place it is computed:
    ``min(max(ceil(n_req(k)), n_min), n_max)``, ``ceil(n_req(k))`` read from ``table``
    ((K,) int64, `n_req_table`; k beyond it uses the last entry). Callable from Python and
    from numba kernels.

    >>> int(kld_need(2, n_req_table(4, 0.0109238, 0.01), 5, 10**6))
    302
    """
    last = table.size - 1
    need = table[k if k < last else last]
    if need < n_min:
        need = n_min
    if need > n_max:
        need = n_max
    return need


_OFF = 1 << 20


def bin_keys(
    x: np.ndarray, y: np.ndarray, theta: np.ndarray, bin_xy_m: float, bin_theta_rad: float
) -> np.ndarray:
    """One int64 key per particle naming its (x, y, theta) bin.

    Parameters
    ----------
    x, y : (n,) float, m (within +-1e6 bins of the origin)
    theta : (n,) float, rad (any range; wrapped to [0, 2 pi))
    bin_xy_m : float, m
    bin_theta_rad : float, rad

    Returns
    -------
    (n,) int64
    """
    f = lambda a: np.ascontiguousarray(a, dtype=np.float64).ravel()  # noqa: E731
    return _keys(f(x), f(y), f(theta), float(bin_xy_m), float(bin_theta_rad))


@numba.njit(cache=True, nogil=True)
def _truncate(keys, alive, n_min, n_max, table):  # pragma: no cover - compiled
    m = keys.size
    size = 1
    while size < 2 * m + 2:
        size *= 2
    mask = size - 1
    slots = np.full(size, -1, np.int64)
    k = 0
    n = 0
    for i in range(m):
        if not alive[i]:
            continue
        key = keys[i]
        # mix all bits (the low bits alone would only see the theta bin)
        h = key ^ (key >> 31)
        h = h * np.int64(-7046029254386353131)
        h = (h ^ (h >> 29)) & mask
        while True:
            s = slots[h]
            if s == -1:
                slots[h] = key
                k += 1
                break
            if s == key:
                break
            h = (h + 1) & mask
        n += 1
        if n >= kld_need(k, table, n_min, n_max):
            return i + 1, n, k, True
    return m, n, k, False


@numba.njit(cache=True, nogil=True, inline="always")
def bin_key(x, y, theta_wrapped, bin_xy_m, bin_theta_rad):  # pragma: no cover - compiled
    """Bin key of one particle (as `bin_keys`, inside a numba loop); ``theta_wrapped`` in
    [0, 2 pi)."""
    bx = np.int64(math.floor(x / bin_xy_m)) + _OFF
    by = np.int64(math.floor(y / bin_xy_m)) + _OFF
    bt = np.int64(math.floor(theta_wrapped / bin_theta_rad))
    return (bx << 42) | (by << 21) | bt


@numba.njit(cache=True, nogil=True)
def _keys(x, y, theta, bin_xy_m, bin_theta_rad):  # pragma: no cover - compiled
    n = x.size
    out = np.empty(n, np.int64)
    two_pi = 2.0 * np.pi
    for i in range(n):
        out[i] = bin_key(x[i], y[i], theta[i] % two_pi, bin_xy_m, bin_theta_rad)
    return out


def kld_truncate(
    keys: np.ndarray, alive: np.ndarray, n_min: int, n_max: int, table: np.ndarray
) -> tuple[int, int, int, bool]:
    """Apply the sequential KLD stopping rule to candidates drawn in order.

    Parameters
    ----------
    keys : (m,) int64
        Bin key of each candidate (`bin_keys`).
    alive : (m,) bool
        Candidates that count (non-zero weight); the others are drawn but discarded.
    n_min, n_max : int
        Lower bound and hard cap on the number of alive particles.
    table : (K,) int64
        ``ceil(n_req(k))`` by k (`n_req_table`); k beyond it uses the last entry.

    Returns
    -------
    used : int
        Number of candidates consumed (prefix length).
    n : int
        Alive particles in that prefix.
    k : int
        Occupied bins among them.
    done : bool
        The rule was met (or ``n_max`` reached). When False the batch ran out first
        (``used == m``); the caller draws more and calls again on the whole sequence.
    """
    return _truncate(
        np.ascontiguousarray(keys, dtype=np.int64),
        np.ascontiguousarray(alive, dtype=np.bool_),
        int(n_min),
        int(n_max),
        np.ascontiguousarray(table, dtype=np.int64),
    )


@numba.njit(cache=True, nogil=True, inline="always")
def _slot(key, mask):  # pragma: no cover - compiled
    # the same mixing as `_truncate`
    h = key ^ (key >> 31)
    h = h * np.int64(-7046029254386353131)
    return (h ^ (h >> 29)) & mask


@numba.njit(cache=True, nogil=True)
def kld_add(keys, alive, lo, hi, slots, sstamp, sid, kn, n_min, n_max, table):  # pragma: no cover
    """Continue the sequential KLD rule of `kld_truncate` over candidates ``lo .. hi - 1``.

    The state of the candidates before ``lo`` is in ``kn`` ((2,) int64: occupied bins k,
    alive particles n) and in the hash table ``slots`` / ``sstamp`` (power-of-two size, at
    least ``2 * (k + hi - lo) + 2``; a slot holds a key of this run iff its ``sstamp`` entry is
    ``sid``, so that the table is reused across runs without clearing). Returns ``i + 1`` for
    the candidate ``i`` at which the rule is met (``kn`` then holds that prefix's k and n), 0
    when it is not met by ``hi - 1``. Calling it batch after batch gives the same ``used, n,
    k, done`` as `kld_truncate` on the whole sequence.
    """
    mask = slots.size - 1
    k = kn[0]
    n = kn[1]
    for i in range(lo, hi):
        if not alive[i]:
            continue
        key = keys[i]
        h = _slot(key, mask)
        while True:
            if sstamp[h] != sid:
                sstamp[h] = sid
                slots[h] = key
                k += 1
                break
            if slots[h] == key:
                break
            h = (h + 1) & mask
        n += 1
        if n >= kld_need(k, table, n_min, n_max):
            kn[0] = k
            kn[1] = n
            return i + 1
    kn[0] = k
    kn[1] = n
    return 0


@numba.njit(cache=True, nogil=True)
def kld_rehash(slots, sstamp, sid, size):  # pragma: no cover - compiled
    """The table of `kld_add` moved into ``size`` (a power of two) slots: (slots, sstamp)."""
    ns = np.empty(size, np.int64)
    nt = np.full(size, -1, np.int64)
    mask = size - 1
    for j in range(slots.size):
        if sstamp[j] != sid:
            continue
        key = slots[j]
        h = _slot(key, mask)
        while nt[h] == sid:
            h = (h + 1) & mask
        nt[h] = sid
        ns[h] = key
    return ns, nt
