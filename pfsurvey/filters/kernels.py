"""Numba kernels of the filter's step: propagate candidates, keep the chosen ones.

`propagate` draws ancestors from the alias table of the previous generation and moves
them one step (the step model of `pfsurvey.filters.pf`); `compact` writes the kept
candidates into the next working generation and the stored history. The ``"lineage"``
scheme's unweighted step has its own pair: `lineage_move` (every particle moves once, in
place, and is wall-tested) and `keep_refilled` (the systematic refill picked and kept in
one pass); `sin_cos` is their inlined trigonometry.

The kernels take small structs instead of long argument lists: tuples laid out as the
named tuples `Cloud` (a generation's particles), `Ancestors` (how parents are drawn),
`MoveParams` (the step model for one step), `Candidates` (the batch the move writes) and
`Stored` (the history's arrays). Callers pass plain tuples in those layouts (the buffers'
view methods, `plain`): numba types a named tuple in Python, 1-2 us slower than a plain
tuple or the arguments one by one, and a step makes about seven such calls. The draws go
through `kernel_rng`, the caller's Generator on the same bit generator, typed once for
numba (dispatching a plain Generator costs 8-14 us a call). Both measured in
benchmarks/speed/bench_dispatch.py.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from pfsurvey.filters.kld import bin_key, kld_add
from pfsurvey.filters.resampling import alias_pick
from pfsurvey.floorplan.kernels import crosses_chunk

__all__ = [
    "wrap_from",
    "propagate",
    "compact",
    "propagate_select",
    "skip_draws",
    "Cloud",
    "Ancestors",
    "MoveParams",
    "Candidates",
    "Stored",
    "move_params",
    "kernel_rng",
    "plain",
    "with_dtheta",
    "SELECT_CHUNK",
    "move_own",
    "sin_cos",
    "lineage_move",
    "keep_refilled",
]

#: candidates drawn, moved, wall-tested and counted at a time by `propagate_select`
SELECT_CHUNK = 1024

#: a generation's particles, float64 (n,) each but ``parent`` (int32, local) and ``w``
#: (float64, normalised or not); ``ln`` the own step lengths (m; untouched without them)
Cloud = namedtuple("Cloud", "x y th w parent ln")
#: how `propagate` draws parents: the alias table ``prob`` (float64), ``alias`` (int64) of
#: the last generation's weights, or ``given`` (int64, non-empty: these parents)
Ancestors = namedtuple("Ancestors", "prob alias given")
#: the step model of one step: heading change ``dtheta`` (rad), ``own`` lengths, the paper's
#: length ``l0`` (m), the noise ``sl`` (m), ``sdrift`` (m), ``sth`` (rad), the KLD bins
#: ``bxy`` (m) and ``bth`` (rad); built by `move_params` (always the same numba types)
MoveParams = namedtuple("MoveParams", "dtheta own l0 sl sdrift sth bxy bth")
#: the candidate batch `propagate` writes (`pfsurvey.filters.buffers.CandidateBatch`): start
#: and end points (m), heading (rad), own length (m), local parent (int32), KLD key (int64),
#: alive (bool), weight (float64)
Candidates = namedtuple("Candidates", "x0 y0 x y th ln parent keys alive w")
#: the stored history's arrays `compact` writes (`pfsurvey.filters.buffers.HistoryArrays`)
Stored = namedtuple("Stored", "x y th w parent")


def plain(*structs) -> tuple:
    """Each struct as a plain tuple, as the kernels take them (see the module docstring)."""
    return tuple(map(tuple, structs))


def with_dtheta(mp: tuple, dtheta: float) -> tuple:
    """A plain `MoveParams` tuple ``mp`` with its heading change set to ``dtheta`` (rad):
    the step loop builds the rest once per run."""
    return (float(dtheta),) + mp[1:]


def move_params(model, kld, dtheta: float) -> MoveParams:
    """`MoveParams` of one step from a `pfsurvey.filters.specs.StepModel` and `KLDParams`."""
    return MoveParams(
        float(dtheta),
        bool(model.own_lengths),
        float(model.step_length_m),
        float(model.sigma_l_m),
        float(model.length_drift_m),
        float(model.sigma_dtheta_rad),
        float(kld.bin_xy_m),
        float(kld.bin_theta_rad),
    )


class _KernelGenerator(np.random.Generator):
    """A numpy Generator that numba types from the class, not from each call's object."""

    _numba_type_ = numba.typeof(np.random.default_rng(0))


def kernel_rng(rng: np.random.Generator) -> np.random.Generator:
    """``rng``'s bit generator behind a Generator that numba dispatches ~3.5 us faster: the
    draws of both advance one stream, so mixing them gives what ``rng`` alone gives."""
    return _KernelGenerator(rng.bit_generator)


@numba.njit(cache=True, nogil=True, inline="always")
def wrap_from(a, lo):  # pragma: no cover - compiled
    """``a`` wrapped to [lo, lo + 2 pi): a few subtractions for headings a few turns away
    (fmod costs ~10 ns a particle), fmod beyond."""
    two_pi = 2.0 * math.pi
    if abs(a) > 100.0:
        return (a - lo) % two_pi + lo
    while a >= lo + two_pi:
        a -= two_pi
    while a < lo:
        a += two_pi
    return a


# fdlibm's minimax polynomials of sin and cos on [-pi/4, pi/4] (k_sin.c, k_cos.c) and the
# two-part pi/2 of its argument reduction (e_rem_pio2.c: the first part has 33 bits, so
# ``k * _PIO2_1`` is exact for |k| < 2^20)
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_PIO2_1, _PIO2_1T = 1.57079632673412561417e00, 6.07710050650619224932e-11
_INV_PIO2 = 6.36619772367581382433e-01


@numba.njit(cache=True, nogil=True, inline="always")
def sin_cos(a):  # pragma: no cover - compiled
    """``(sin a, cos a)`` of an angle ``a`` (rad) within +-1e5 rad, inlined polynomials in
    about two thirds of the time of ``math.sin`` and ``math.cos`` (6.4 against 9.5 ns a pair;
    the move's trigonometry was a fifth of a "lineage" step). Within 1.2e-16 of them in
    absolute terms (tests: 1 ulp of 1); other arguments (large, non-finite) go to
    ``math.sin`` / ``math.cos``."""
    if not abs(a) < 1e5:
        return math.sin(a), math.cos(a)
    k = math.floor(a * _INV_PIO2 + 0.5)
    r = (a - k * _PIO2_1) - k * _PIO2_1T
    z = r * r
    s = r + z * r * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    q = z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + q)
    quadrant = int(k) & 3
    if quadrant == 0:
        return s, c
    if quadrant == 1:
        return c, -s
    if quadrant == 2:
        return -s, -c
    return -c, s


@numba.njit(cache=True, nogil=True)
def propagate(rng, m, off, prev, anc, mp, out):  # pragma: no cover - compiled
    """Draw ``m`` ancestors from the alias table ``anc.prob, anc.alias`` of the previous
    generation ``prev`` (a `Cloud`; `pfsurvey.filters.resampling.alias_table`, one uniform
    each) and move them one step by ``mp`` (`MoveParams`); writes candidates ``off .. off +
    m - 1`` of ``out`` (`Candidates`: start and end points, heading, parent, KLD bin key and,
    with ``mp.own``, the own length).

    ``mp.own``: ``prev.ln`` are the particles' own step lengths (random walk ``mp.sdrift``);
    otherwise every particle steps ``mp.l0`` + noise (the paper's model; ``prev.ln`` and
    ``out.ln`` are not touched). Random numbers come from ``rng`` (a numpy Generator; numba
    draws the same streams). A non-empty ``anc.given`` (m,) int64 gives the ancestors
    instead (the stratified draw, `pfsurvey.filters.resampling.stratified_shuffled`); the
    alias table is then not used."""
    prob, table, given_parent = anc
    px, py, pth, _, _, pl = prev
    dtheta, own, l0, sl, sdrift, sth, bxy, bth = mp
    out_x0, out_y0, out_x, out_y, out_th, out_l, out_par, out_keys, _, _ = out
    given = given_parent.size > 0
    for i in range(m):
        a = given_parent[i] if given else alias_pick(prob, table, rng.random())
        th = pth[a] + dtheta + sth * rng.standard_normal()
        la = l0
        if own:
            la = pl[a]
            if sdrift > 0.0:
                la = la + sdrift * rng.standard_normal()
            out_l[off + i] = la
        ln = la + sl * rng.standard_normal()
        xx = px[a] + ln * math.cos(th)
        yy = py[a] + ln * math.sin(th)
        q = off + i
        out_par[q] = a
        out_x0[q] = px[a]
        out_y0[q] = py[a]
        out_x[q] = xx
        out_y[q] = yy
        out_th[q] = th
        out_keys[q] = bin_key(xx, yy, wrap_from(th, 0.0), bxy, bth)


@numba.njit(cache=True, nogil=True)
def compact(src, chosen, uniform, own, dst, hist, hbase, pbase):  # pragma: no cover - compiled
    """Keep candidates ``chosen`` of ``src`` (`Cloud`-shaped: the batch's x, y, th, w,
    parent, ln): the next working generation ``dst`` (a `Cloud`, float64, weights
    normalised, local parents) and its stored copy at ``hist[hbase:]`` (`Stored`, history
    dtype, parents made global by adding ``pbase``; -1 stays -1). ``uniform``: every
    candidate weighs 1 (``src.w`` is not read); ``own``: copy the own lengths."""
    x, y, th, w, parent, ln = src
    ox, oy, oth, ow, op, ol = dst
    hx, hy, hth, hw, hpar = hist
    n = chosen.size
    tot = 0.0
    if not uniform:
        for q in range(n):
            tot += w[chosen[q]]
    for q in range(n):
        i = chosen[q]
        t = wrap_from(th[i], -math.pi)
        wq = w[i] / tot if tot > 0 else 1.0 / n
        p = parent[i]
        ox[q] = x[i]
        oy[q] = y[i]
        oth[q] = t
        ow[q] = wq
        op[q] = p
        if own:
            ol[q] = ln[i]
        r = hbase + q
        hx[r] = x[i]
        hy[r] = y[i]
        hth[r] = t
        hw[r] = wq
        hpar[r] = p + pbase if p >= 0 else -1


@numba.njit(cache=True, nogil=True)
def skip_draws(rng, m, own, sdrift, given):  # pragma: no cover - compiled
    """Take from ``rng`` exactly the random numbers `propagate` would for ``m`` candidates
    (the ancestor's uniform unless the ancestors are ``given``, heading noise, own-length
    drift, length noise), computing nothing: the candidates after the KLD rule is met."""
    for _ in range(m):
        if not given:
            rng.random()
        rng.standard_normal()
        if own and sdrift > 0.0:
            rng.standard_normal()
        rng.standard_normal()


@numba.njit(cache=True, nogil=True)
def propagate_select(
    rng, m, off, prev, anc, mp, out, cross, stamp, sbase, kld_state, chunk
):  # pragma: no cover - compiled
    """`propagate`, the wall test and the KLD rule in one pass, chunk by chunk: for a step
    without hook weights (every candidate weighs 1 unless it crosses a wall).

    The first 7 arguments are `propagate`'s. ``out.alive`` gets "does not cross a wall";
    ``cross`` is ``Floorplan.kernel_args() + Floorplan.clearance_args()``; ``stamp``
    (one int64 per wall, initially -1) and ``sbase`` ((1,) int64, the next move id) are the
    wall test's scratch (`pfsurvey.floorplan.kernels.crosses_batch`); ``kld_state`` is
    ``(slots, sstamp, sid, kn, n_min, n_max, n_req_table)`` of
    `pfsurvey.filters.kld.kld_add`. Candidates are drawn, moved, tested and counted
    ``chunk`` at a time while the cache still holds them; once the rule is met the rest of
    the batch only takes its random numbers (`skip_draws`), so ``rng`` ends where
    `propagate` over the whole batch leaves it and the kept candidates are the same.

    Returns
    -------
    int
        ``used`` (candidates ``off .. used - 1`` of the batch were consumed: the rule was met
        at candidate ``used - 1``), or 0 when it was not met in this batch.
    """
    prob, table, given_parent = anc
    own, sdrift = mp[1], mp[4]
    out_x0, out_y0, out_x, out_y, _, _, _, out_keys, out_alive, _ = out
    slots, sstamp, sid, kn, n_min, n_max, req = kld_state
    given = given_parent.size > 0
    hit = np.empty(chunk, np.bool_)
    used = 0
    i = 0
    while i < m:
        c = min(chunk, m - i)
        q = off + i
        su = given_parent[i : i + c] if given else given_parent[0:0]
        propagate(rng, c, q, prev, (prob, table, su), mp, out)
        h = hit[:c]
        crosses_chunk(
            out_x0[q : q + c],
            out_y0[q : q + c],
            out_x[q : q + c],
            out_y[q : q + c],
            cross,
            stamp,
            sbase[0],
            h,
        )
        sbase[0] += c
        for j in range(c):
            out_alive[q + j] = not h[j]
        used = kld_add(out_keys, out_alive, q, q + c, slots, sstamp, sid, kn, n_min, n_max, req)
        i += c
        if used:
            skip_draws(rng, m - i, own, sdrift, given)
            break
    return used


@numba.njit(cache=True, nogil=True)
def move_own(rng, lo, hi, prev, mp, out, keys):  # pragma: no cover - compiled
    """Move particles ``lo .. hi - 1`` of ``prev`` (a `Cloud`) once each, as their own
    child: candidate ``i`` of ``out`` (`Candidates`: x, y, th, with ``mp.own`` ln, and with
    ``keys`` the KLD bin key) is particle ``i`` moved by ``mp`` (`MoveParams`).

    The draws are `propagate`'s with the given parents ``lo .. hi - 1``, in the same order,
    and so is the arithmetic but for the trigonometry (`sin_cos`, within 1.2e-16 of
    `propagate`'s ``math.sin`` / ``math.cos``). ``out``'s start points and parents are not
    written (the start point of candidate ``i`` is ``prev.x[i], prev.y[i]``)."""
    px, py, pth, _, _, pl = prev
    dtheta, own, l0, sl, sdrift, sth, bxy, bth = mp
    _, _, out_x, out_y, out_th, out_l, _, out_keys, _, _ = out
    for a in range(lo, hi):
        th = pth[a] + dtheta + sth * rng.standard_normal()
        la = l0
        if own:
            la = pl[a]
            if sdrift > 0.0:
                la = la + sdrift * rng.standard_normal()
            out_l[a] = la
        ln = la + sl * rng.standard_normal()
        sn, cs = sin_cos(th)
        xx = px[a] + ln * cs
        yy = py[a] + ln * sn
        out_x[a] = xx
        out_y[a] = yy
        out_th[a] = th
        if keys:
            out_keys[a] = bin_key(xx, yy, wrap_from(th, 0.0), bxy, bth)


@numba.njit(cache=True, nogil=True)
def lineage_move(
    rng, prev, mp, out, cross, stamp, sbase, kld_state, count, chunk
):  # pragma: no cover
    """Every particle of ``prev`` (a `Cloud` of m) moves once and is wall-tested, chunk by
    chunk (`move_own`, `pfsurvey.floorplan.kernels.crosses_batch`): the unweighted step of
    the ``"lineage"`` scheme (`pfsurvey.filters.lineage`).

    ``out.alive[i]``: candidate ``i`` crosses no wall. ``cross``, ``stamp``, ``sbase`` are
    `propagate_select`'s. ``count``: also count the survivors' KLD bins into ``kld_state``
    (`propagate_select`'s layout; its n_min / n_max should never stop the count); without it
    (a fixed particle count: the bins cannot change N) no bin key is computed and
    ``kld_state`` is not touched.

    Returns
    -------
    int
        The survivors.
    """
    m = prev[0].size
    out_x, out_y, out_alive, out_keys = out[2], out[3], out[8], out[7]
    px, py = prev[0], prev[1]
    slots, sstamp, sid, kn, n_min, n_max, req = kld_state
    hit = np.empty(chunk, np.bool_)
    survivors = 0
    i = 0
    while i < m:
        c = min(chunk, m - i)
        move_own(rng, i, i + c, prev, mp, out, count)
        h = hit[:c]
        crosses_chunk(
            px[i : i + c],
            py[i : i + c],
            out_x[i : i + c],
            out_y[i : i + c],
            cross,
            stamp,
            sbase[0],
            h,
        )
        sbase[0] += c
        for j in range(c):
            ok = not h[j]
            out_alive[i + j] = ok
            survivors += ok
        if count:
            kld_add(out_keys, out_alive, i, i + c, slots, sstamp, sid, kn, n_min, n_max, req)
        i += c
    return survivors


@numba.njit(cache=True, nogil=True)
def keep_refilled(alive, survivors, n, u, src, own, dst, hist, hbase, pbase):  # pragma: no cover
    """The equal-weight generation of the ``"lineage"`` scheme, picked and kept in one pass:
    systematic resampling of ``n`` from the ``alive`` candidates ((m,) bool; ``survivors``
    of them, at least one; unit weights, uniform ``u`` in [0, 1)), each pick written as `compact` writes it (``src``
    the batch as a `Cloud`; candidate ``i``'s parent is ``i``; weights ``1 / n``).

    The same picks, in the same order, with the same arithmetic as
    `pfsurvey.filters.lineage.systematic_counts` on ``alive`` as 0 / 1 weights followed by
    `compact` of the expanded indices: the same generation, bit for bit."""
    x, y, th, _, _, ln = src
    ox, oy, oth, ow, op, ol = dst
    hx, hy, hth, hw, hpar = hist
    m = alive.size
    total = float(survivors)  # the sum of the 0 / 1 weights, exactly
    wq = 1.0 / n
    j = 0
    c = 1.0 if alive[0] else 0.0
    for q in range(n):
        target = (q + u) * total / n
        while j < m - 1 and c <= target:
            j += 1
            c += 1.0 if alive[j] else 0.0
        k = j
        while not alive[k] and k > 0:  # rounding past the last survivor
            k -= 1
        t = wrap_from(th[k], -math.pi)
        ox[q] = x[k]
        oy[q] = y[k]
        oth[q] = t
        ow[q] = wq
        op[q] = k
        if own:
            ol[q] = ln[k]
        r = hbase + q
        hx[r] = x[k]
        hy[r] = y[k]
        hth[r] = t
        hw[r] = wq
        hpar[r] = k + pbase
