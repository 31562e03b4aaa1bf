"""The ``"lineage"`` generation scheme: every particle counts.

The paper's KLD loop (`pfsurvey.filters.sampling.draw_until`) redraws every candidate's
parent from the last generation's weights, even on the steps where all survivors weigh the
same: each such redraw loses lineages for nothing (benchmarks/results/peer.md). Here a
generation is formed in three moves:

1. every particle of generation ``t - 1`` moves once (its own child); the wall test kills
   some, the hook (PF2's straight lines and closures, check-ins, compass) weighs the rest:
   ``w_i = w_{t-1,i} * g_t(x_i)`` (0 for a dead child);
2. the KLD rule sets N from the bins the survivors occupy:
   ``N = min(max(n_req(k), n_min), n_max)`` (at a fixed N, ``n_min >= n_max``, no bin is
   counted: `counts_bins`);
3. ``plan_generation``: when all survivors weigh the same, systematic resampling of N from
   them; as ``N >= survivors`` gives every survivor ``floor(N / S)`` or ``ceil(N / S)``
   children, each survivor keeps its child and only the dead and the growth are drawn.
   When they differ, resample (systematic) only if the effective sample size
   ``(sum w)^2 / sum w^2`` is below ``ess_threshold * N``; otherwise every survivor is kept
   with its weight, the missing ``N - S`` are drawn systematically by weight, and each
   particle drawn ``c`` times is split into ``c`` copies of weight ``w / c`` (the weighted
   cloud is unchanged).

The copies of a particle are identical at step t and part at the next move. Generations then
carry weights, so the smoothers must weigh every generation (`carried_weights` in the
history's ``extra``; `pfsurvey.filters.smoothers.smooth_pruning`).
"""

from __future__ import annotations

import numba
import numpy as np

from pfsurvey.filters.kernels import SELECT_CHUNK, compact, lineage_move, propagate
from pfsurvey.filters.kld import kld_add, kld_need
from pfsurvey.filters.recovery import recover

__all__ = [
    "systematic_counts",
    "plan_generation",
    "keep_carried",
    "counts_bins",
    "kld_target",
    "lineage_step",
    "NEVER",
]

#: an n_min / n_max for `pfsurvey.filters.kld.kld_add` that never stops it (counts all bins)
NEVER = np.int64(1) << np.int64(62)


@numba.njit(cache=True, nogil=True)
def systematic_counts(w, n, u):  # pragma: no cover - compiled
    """Offspring counts of systematic resampling: ``n`` picks at ``(j + u) / n`` of the
    cumulative weights ``w`` ((m,) float64, non-negative, positive total), ``u`` in [0, 1).
    Each count is ``floor(n w_i / sum w)`` or one more; a zero weight gets none.

    Returns
    -------
    (m,) int64
    """
    m = w.size
    counts = np.zeros(m, np.int64)
    total = 0.0
    for i in range(m):
        total += w[i]
    j = 0
    c = w[0]
    for i in range(n):
        target = (i + u) * total / n
        while j < m - 1 and c <= target:
            j += 1
            c += w[j]
        k = j
        while w[k] <= 0.0 and k > 0:  # rounding past the last positive weight
            k -= 1
        counts[k] += 1
    return counts


@numba.njit(cache=True, nogil=True)
def _expand(counts, w, split):  # pragma: no cover - compiled
    """Index ``i`` repeated ``counts[i]`` times (ascending), and with ``split`` each copy's
    weight ``w[i] / counts[i]`` written back into ``w``."""
    n = 0
    for i in range(counts.size):
        n += counts[i]
    out = np.empty(n, np.int64)
    q = 0
    for i in range(counts.size):
        c = counts[i]
        if split and c > 1:
            w[i] = w[i] / c
        for _ in range(c):
            out[q] = i
            q += 1
    return out


@numba.njit(cache=True, nogil=True)
def _ess(w):  # pragma: no cover - compiled
    s = 0.0
    s2 = 0.0
    for i in range(w.size):
        s += w[i]
        s2 += w[i] * w[i]
    return s * s / s2 if s2 > 0 else 0.0


def counts_bins(kld) -> bool:
    """Whether a step must count the survivors' KLD bins: not at a fixed particle count
    (``n_min >= n_max``), where they cannot change N (bench_peer's runs, PF2's default)."""
    return bool(kld.n_min < kld.n_max)


def kld_target(k: int, table: np.ndarray, n_min: int, n_max: int) -> int:
    """The KLD rule's particle count for ``k`` occupied bins: ``ceil(n_req(k))`` from
    ``table`` ((K,) int64, `pfsurvey.filters.kld.n_req_table`), within ``[n_min, n_max]``."""
    return int(kld_need(int(k), table, int(n_min), int(n_max)))


def plan_generation(
    w: np.ndarray, n_target: int, equal: bool, ess_threshold: float, u: float
) -> tuple[np.ndarray, bool]:
    """Which children form the generation, and how many times each (see the module
    docstring, move 3).

    Parameters
    ----------
    w : (m,) float64
        The children's weights (0: dead), at least one positive. With a weighted result the
        chosen children's entries are overwritten by their copies' weights.
    n_target : int
        N from the KLD rule.
    equal : bool
        All positive weights are equal (no hook weight, an unweighted last generation).
    ess_threshold : float
        Resample a weighted cloud when its ESS is below this share of ``n_target``.
    u : float in [0, 1)
        The systematic draw's uniform.

    Returns
    -------
    chosen : (n,) int64
        Indices into ``w``, ascending (a particle's copies side by side).
    uniform : bool
        True: the generation weighs the same everywhere (it was resampled); False: the
        chosen children carry ``w[chosen]`` (to be normalised).
    """
    w = np.ascontiguousarray(w, np.float64)
    if equal:  # unit weights: the cumulative sums are exact, so N = S keeps every child once
        return _expand(
            systematic_counts((w > 0).astype(np.float64), int(n_target), u), w, False
        ), True
    if _ess(w) < ess_threshold * n_target:
        return _expand(systematic_counts(w, int(n_target), float(u)), w, False), True
    counts = (w > 0).astype(np.int64)
    extra = int(n_target) - int(counts.sum())
    if extra > 0:
        counts += systematic_counts(w, extra, float(u))
    return _expand(counts, w, True), False


@numba.njit(cache=True, nogil=True)
def keep_carried(
    alive, prev_w, n, ess_threshold, u, src, own, dst, hist, hbase, pbase
):  # pragma: no cover
    """`plan_generation` (weights differ) and `pfsurvey.filters.kernels.compact` in one call,
    for an unweighted step after a weighted one: the children's weights are ``prev_w``
    ((m,) float64) where ``alive`` ((m,) bool), 0 elsewhere, written into ``src``'s w
    (the batch's, (>= m,) float64); candidate ``i``'s parent is ``src``'s parent entry
    ``i`` (pass an arange). The same generation as `plan_generation` followed by
    ``compact``, bit for bit.

    Returns
    -------
    n : int
        The generation's size.
    uniform : bool
        It was resampled (every weight ``1 / n``).
    """
    w = src[3]
    m = alive.size
    for i in range(m):
        w[i] = prev_w[i] * (1.0 if alive[i] else 0.0)
    wm = w[:m]
    if _ess(wm) < ess_threshold * n:
        chosen = _expand(systematic_counts(wm, n, u), wm, False)
        uniform = True
    else:
        counts = np.zeros(m, np.int64)
        kept = 0
        for i in range(m):
            if wm[i] > 0.0:
                counts[i] = 1
                kept += 1
        extra = n - kept
        if extra > 0:
            counts += systematic_counts(wm, extra, u)
        chosen = _expand(counts, wm, True)
        uniform = False
    compact(src, chosen, uniform, own, dst, hist, hbase, pbase)
    return chosen.size, uniform


def lineage_step(
    t,
    prev,
    prev_equal,
    dth,
    mp,
    hook,
    model,
    kld,
    recovery,
    floorplan,
    table,
    batch,
    rng,
    krng,
    sel,
    crosses,
    kst,
    own_parents,
    keep,
    keep_refill,
    keep_carry,
):
    """Generation ``t`` by the ``"lineage"`` scheme (`pfsurvey.filters.lineage`): every
    particle of ``prev`` moves once, the KLD rule sets N from the survivors' bins,
    `plan_generation` picks the children; ``mp`` is the step's `MoveParams` as a plain tuple
    (heading change ``dth``, rad). ``keep(chosen, recovered, drawn, uniform)`` keeps chosen
    candidates of the batch; ``keep_refill(alive, survivors, n, u, drawn)`` keeps the
    systematic refill of ``n`` from the ``alive`` ones with equal weights
    (`pfsurvey.filters.kernels.keep_refilled`, what `plan_generation` and ``keep`` give for
    equal weights, in one pass);
    ``keep_carry(alive, prev_w, n, u, parents, drawn)`` the same for carried weights
    (`keep_carried`; returns the generation and whether its weights are all equal).
    Returns (generation, equal weights?, the reused own-parent buffer)."""
    weigh = hook is not None and hook.active(t)
    centre = hook.reseed(t) if hook is not None and weigh else None
    m = int(prev.x.size)
    n_target = max(kld.n_min, m)
    count = counts_bins(kld)
    gen = None
    chosen = np.empty(0, np.int64)
    uniform = False
    if centre is None:
        batch.ensure(m)
        b = batch
        kst.start()
        if sel is not None and not weigh:  # move, wall test (and bin count) in one pass
            grown = kst.args(m) if count else (kst.slots, kst.sstamp, kst.sid, kst.kn)
            state = (*grown[:4], NEVER, NEVER, kst.table)
            survivors = lineage_move(
                krng, prev.cloud(), mp, b.candidates(), *sel, state, count, SELECT_CHUNK
            )
            k = int(kst.kn[0])
            if survivors > 0:
                n_target = kld_target(k, table, kld.n_min, kld.n_max)
                if prev_equal:
                    gen = keep_refill(b.alive[:m], survivors, n_target, rng.random(), m)
                    equal_now = True
                else:
                    if own_parents.size < m:
                        own_parents = np.arange(max(m, int(1.5 * own_parents.size)), dtype=np.int64)
                    gen, equal_now = keep_carry(
                        b.alive[:m], prev.w, n_target, rng.random(), own_parents, m
                    )
        else:
            if own_parents.size < m:
                own_parents = np.arange(max(m, int(1.5 * own_parents.size)), dtype=np.int64)
            no_alias = (np.empty(0), np.empty(0, np.int64), own_parents[:m])  # `Ancestors`
            propagate(krng, m, 0, prev.cloud(), no_alias, mp, b.candidates())
            alive = b.alive[:m]
            np.logical_not(crosses(b.x0[:m], b.y0[:m], b.x[:m], b.y[:m]), out=alive)
            w = b.w[:m]
            w[:] = prev.w
            if weigh and hook is not None:
                hw = hook.weight(t, b.parent[:m], b.x0[:m], b.y0[:m], b.x[:m], b.y[:m], b.th[:m])
                w *= np.asarray(hw, dtype=np.float64)
            w *= alive
            alive &= w > 0
            if count:
                slots, sstamp, sid, kn = kst.args(m)[:4]
                kld_add(b.keys, alive, 0, m, slots, sstamp, sid, kn, NEVER, NEVER, kst.table)
                k, survivors = int(kn[0]), int(kn[1])
            else:
                k, survivors = 0, int(np.count_nonzero(alive))
            if survivors > 0:
                n_target = kld_target(k, table, kld.n_min, kld.n_max)
                equal = prev_equal and not weigh
                chosen, uniform = plan_generation(
                    w, n_target, equal, kld.ess_threshold, rng.random()
                )
    if gen is None:
        recovered = chosen.size == 0
        drawn = m
        if recovered:  # no survivor, or a check-in far from every particle: re-seed
            chosen, drawn2 = recover(
                prev,
                dth,
                model,
                recovery,
                floorplan,
                kld,
                table,
                n_target,
                recovery.draw_factor * n_target,
                rng,
                hook,
                t,
                batch,
                centre,
            )
            drawn = drawn2 + (m if centre is None else 0)
        gen = keep(chosen, recovered, drawn, uniform=uniform)
        equal_now = uniform or bool(gen.w.size and gen.w.min() == gen.w.max())
    if hook is not None:
        hook.accept(t, gen.parent, gen.x, gen.y, gen.th)
    return gen, equal_now, own_parents
