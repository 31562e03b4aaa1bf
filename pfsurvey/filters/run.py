"""The filter's run loop: generation 0 from the start disc, then one generation per step.

Each generation is KLD-sampled; the model is described in `pfsurvey.filters.pf`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pfsurvey.filters.buffers import CandidateBatch, Generation, WorkArrays, put_candidates
from pfsurvey.filters.history import HistoryStore, ParticleHistory
from pfsurvey.filters.kernels import (
    Ancestors,
    Candidates,
    Cloud,
    Stored,
    compact,
    kernel_rng,
    move_params,
    propagate,
    propagate_select,
)
from pfsurvey.filters.kld import kld_add, n_req_table
from pfsurvey.filters.lineage import NEVER, kld_target, plan_generation
from pfsurvey.filters.model import WeightTerm, as_weight_term
from pfsurvey.filters.paths import HISTORY_MODES, PathStore
from pfsurvey.filters.recovery import recover
from pfsurvey.filters.resampling import UniformAlias, alias_table, stratified_shuffled
from pfsurvey.filters.sampling import KLDState, draw_until, draw_until_select, sample_start
from pfsurvey.filters.specs import InitSpec, KLDParams, RecoverySpec, StepModel

__all__ = ["run_filter", "crossing_fn", "select_args"]

#: candidates drawn, moved, wall-tested and counted at a time by `propagate_select`
SELECT_CHUNK = 1024


def crossing_fn(floorplan):
    """``f(x0, y0, x1, y1) -> (m,) bool`` for contiguous float64 (m,) arrays.

    A `pfsurvey.floorplan.model.Floorplan` is called through its njit kernel directly
    (``crosses_clear_kernel(x0, y0, x1, y1, *fp.kernel_args(), *fp.clearance_args(), out)``,
    exact, with the clearance early-out), skipping the broadcasting wrapper, into a reused
    buffer (valid until the next call); any other object through its ``crosses`` method."""
    kargs = getattr(floorplan, "kernel_args", None)
    cargs = getattr(floorplan, "clearance_args", None)
    if kargs is None or cargs is None:
        return floorplan.crosses
    from pfsurvey.floorplan.kernels import crosses_clear_kernel

    args = tuple(kargs()) + tuple(cargs())
    buf = [np.empty(0, np.bool_)]

    def f(x0, y0, x1, y1):
        n = x0.shape[0]
        if buf[0].size < n:
            buf[0] = np.empty(max(n, int(1.5 * buf[0].size)), np.bool_)
        out = buf[0][:n]
        crosses_clear_kernel(x0, y0, x1, y1, *args, out)
        return out

    return f


def select_args(floorplan):
    """``(cross, stamp, sbase)`` for `pfsurvey.filters.kernels.propagate_select` (the wall
    grid and clearance raster, the wall test's scratch), or None for a floorplan without the
    njit kernels (its steps then take `propagate`, ``crosses`` and `draw_until`)."""
    kargs = getattr(floorplan, "kernel_args", None)
    cargs = getattr(floorplan, "clearance_args", None)
    if kargs is None or cargs is None:
        return None
    cross = tuple(kargs()) + tuple(cargs())
    return cross, np.full(cross[0].shape[0], -1, np.int64), np.zeros(1, np.int64)


def run_filter(
    dtheta: np.ndarray,
    floorplan,
    rng: np.random.Generator,
    *,
    model: StepModel = StepModel(),
    kld: KLDParams = KLDParams(),
    init: InitSpec,
    recovery: RecoverySpec = RecoverySpec(),
    hook: WeightTerm | None = None,
    store_dtype=np.float64,
    history: str = "full",
    snapshots: Sequence[int] = (),
) -> ParticleHistory:
    """Run the particle filter over a walk's steps.

    Parameters
    ----------
    dtheta : (T,) float, rad
        Heading change per row of the step table (row 0, the start, is ignored).
    floorplan
        Object with ``crosses`` and ``contains`` (see `pfsurvey.filters.pf`).
    rng : numpy.random.Generator
        All randomness comes from here: same seed, same result.
    model : StepModel
    kld : KLDParams
        Also picks how a generation is formed: ``kld.resampling`` "paper" (the KLD loop of
        `pfsurvey.filters.sampling`) or "lineage" (`pfsurvey.filters.lineage`; the history
        then carries weights, ``extra["carried_weights"]``).
    init : InitSpec
    recovery : RecoverySpec
    hook : WeightTerm, optional
        Extra weighting (PF2, check-ins, compass; `pfsurvey.filters.model.WeightTerm`).
        ``weight`` is only called on the steps where ``active(t)`` is True (the others
        weigh 1); ``bind_history(h)`` is called before generation 0 with the history under
        construction (``h.parents_and_offsets()``: global parents and offsets of the kept
        generations; with ``history="paths"`` also ``h.node_positions()``, the stored
        nodes' float64 x, y). A ``reseed(t)`` tuple ``(x, y, radius_m)`` (asked on the
        steps it weighs) re-seeds generation ``t`` around that point
        (`pfsurvey.filters.recovery.recover`; a check-in far from every particle) instead
        of drawing it. The arrays it is given are only valid during the call (the filter
        reuses its buffers): keep copies.
    store_dtype : numpy dtype
        Dtype of the stored history. float32 (with int32 parents) more than halves PF2's
        memory; the working generation stays float64.
    history : {"full", "paths"}
        ``"full"`` keeps every generation (`HistoryStore`); ``"paths"`` only the ancestral
        tree of the living particles (`pfsurvey.filters.paths.PathStore`, memory about
        ``T + C N log N`` instead of ``T N``), enough for the pruning smoother, the
        generations named in ``snapshots`` and the per-generation counts; pick it with
        `pfsurvey.filters.paths.history_mode`.
    snapshots : sequence of int
        With ``history="paths"``: generations to keep whole (the ``*_cloud`` tables,
        `pfsurvey.filters.tables.snapshot_steps`).

    Returns
    -------
    ParticleHistory
        T generations (a `pfsurvey.filters.paths.PathHistory` with ``history="paths"``);
        ``recovered`` flags depletion recoveries.
    """
    hook = as_weight_term(hook)
    dtheta = np.asarray(dtheta, dtype=np.float64)
    T = int(dtheta.size)
    if T == 0:
        raise ValueError("run_filter needs at least the start row")
    if history not in HISTORY_MODES:
        raise ValueError(f"unknown history {history!r} ({' | '.join(HISTORY_MODES)})")
    table = n_req_table(max(kld.n_max, 2), kld.epsilon, kld.delta)
    batch = CandidateBatch()
    work = [WorkArrays(), WorkArrays()]  # the previous and the new
    store: HistoryStore | PathStore | None = None
    own = model.own_lengths

    def keep(chosen: np.ndarray, recovered: bool, drawn: int, uniform: bool = False) -> Generation:
        nonlocal store
        n = chosen.size
        if store is None:  # sized for T generations like the first one
            if history == "paths":
                store = PathStore(store_dtype, snapshots, cap=64 * max(n, kld.n_min))
            else:
                store = HistoryStore(store_dtype, T * max(n, kld.n_min if T > 1 else n))
            if hook is not None:
                hook.bind_history(store)
        hbase = store.reserve(n)
        pbase = store.offsets[-2] if len(store.offsets) > 1 else 0
        wb = work[len(store.offsets) % 2]
        wb.ensure(n)
        hb = store.buf
        compact(
            _batch_cloud(batch),
            np.asarray(chosen, np.int64),
            uniform,
            own,
            Cloud(wb.x, wb.y, wb.th, wb.w, wb.parent, wb.ln),
            Stored(hb.x, hb.y, hb.th, hb.w, hb.parent),
            hbase,
            pbase,
        )
        store.commit(n, recovered, drawn)
        return Generation(wb, n)

    # ---- generation 0: the start disc
    def start_batch(constrained: bool):
        return lambda m, o: put_candidates(
            batch, o, sample_start(init, model, floorplan, rng, m, constrained), kld
        )

    max_draws = recovery.draw_factor * kld.n_min
    chosen, drawn = draw_until(start_batch(True), batch, kld, table, max_draws, 2 * kld.n_min)
    rec0 = False
    if chosen.size == 0:
        chosen, drawn = draw_until(start_batch(False), batch, kld, table, max_draws, 2 * kld.n_min)
        rec0 = True
    prev = keep(chosen, rec0, drawn)
    if hook is not None:
        hook.accept(0, prev.parent, prev.x, prev.y, prev.th)
    accept_rate = max(chosen.size / max(drawn, 1), 0.05)

    krng = kernel_rng(rng)  # the same stream as rng
    crosses = crossing_fn(floorplan)
    stratified = kld.parent_draw == "stratified"  # checked by KLDParams
    no_parents = np.empty(0, np.int64)
    no_prob = np.empty(0, np.float64)
    sel = select_args(floorplan)
    kst = KLDState(kld, table)
    uniform_alias = UniformAlias()
    prev_uniform = False
    lineage = kld.resampling == "lineage"
    prev_equal = True  # generation 0 weighs the same everywhere
    own_parents = np.empty(0, np.int64)
    for t in range(1, T):
        if lineage:
            prev, prev_equal, own_parents = _lineage_step(
                t,
                prev,
                prev_equal,
                float(dtheta[t]),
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
            )
            continue
        if stratified:
            cum = np.cumsum(prev.w, dtype=np.float64)
            prob, alias = no_prob, no_parents
        else:  # an all-equal weight vector's alias table is trivial (`UniformAlias`)
            prob, alias = uniform_alias(prev.w.size) if prev_uniform else alias_table(prev.w)
        dth = float(dtheta[t])
        weigh = hook is not None and hook.active(t)

        mp = move_params(model, kld, dth)
        cloud = _cloud(prev)

        def step_args(m: int, off: int) -> tuple:
            given = stratified_shuffled(cum, m, rng) if stratified else no_parents
            return (krng, m, off, cloud, Ancestors(prob, alias, given), mp, _candidates(batch))

        def sample_select(m: int, off: int, kld_state: tuple) -> int:
            assert sel is not None
            return propagate_select(*step_args(m, off), *sel, kld_state, SELECT_CHUNK)

        def sample_step(m: int, off: int) -> None:
            b = batch
            propagate(*step_args(m, off))
            sl_ = slice(off, off + m)
            x0, y0, x1, y1 = b.x0[sl_], b.y0[sl_], b.x[sl_], b.y[sl_]
            alive = b.alive[sl_]
            np.logical_not(crosses(x0, y0, x1, y1), out=alive)
            if weigh and hook is not None:  # weigh implies a hook
                w = np.asarray(
                    hook.weight(t, b.parent[sl_], x0, y0, x1, y1, b.th[sl_]), dtype=np.float64
                )
                b.w[sl_] = w
                alive &= w > 0

        n_target = max(kld.n_min, prev.x.size)
        max_draws = recovery.draw_factor * n_target
        first = 1.03 * n_target / accept_rate + 64
        centre = hook.reseed(t) if hook is not None and weigh else None
        if centre is not None:  # a check-in far from every particle: re-seed around it
            chosen, drawn = np.empty(0, np.int64), 0
        elif sel is not None and not weigh:  # one fused pass (same draws, same result)
            chosen, drawn = draw_until_select(sample_select, batch, kld, kst, max_draws, first)
        else:
            chosen, drawn = draw_until(sample_step, batch, kld, table, max_draws, first)
        recovered = False
        if chosen.size == 0:
            chosen, drawn2 = recover(
                prev,
                dth,
                model,
                recovery,
                floorplan,
                kld,
                table,
                n_target,
                max_draws,
                rng,
                hook,
                t,
                batch,
                centre,
            )
            drawn += drawn2
            recovered = True
            accept_rate = 0.5
        else:
            accept_rate = min(1.0, max(chosen.size / max(drawn, 1), 0.02))
        prev_uniform = not (weigh or recovered)
        prev = keep(chosen, recovered, drawn, uniform=prev_uniform)
        if hook is not None:
            hook.accept(t, prev.parent, prev.x, prev.y, prev.th)
    if store is None:  # keep() ran for generation 0
        raise RuntimeError("run_filter kept no generation")
    hist = store.finish(dtheta, model)
    if lineage:
        hist.extra["carried_weights"] = True
    return hist


def _cloud(g: Generation) -> Cloud:
    """The kernels' view of a working generation."""
    return Cloud(g.x, g.y, g.th, g.w, g.parent, g.ln)


def _batch_cloud(b: CandidateBatch) -> Cloud:
    """The candidate batch as the source `compact` keeps from."""
    return Cloud(b.x, b.y, b.th, b.w, b.parent, b.ln)


def _candidates(b: CandidateBatch) -> Candidates:
    """The kernels' view of the candidate batch (rebuild it after ``b.ensure``)."""
    return Candidates(b.x0, b.y0, b.x, b.y, b.th, b.ln, b.parent, b.keys, b.alive, b.w)


def _lineage_step(
    t,
    prev,
    prev_equal,
    dth,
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
):
    """Generation ``t`` by the ``"lineage"`` scheme (`pfsurvey.filters.lineage`): every
    particle of ``prev`` moves once, the KLD rule sets N from the survivors' bins,
    `plan_generation` picks the children. Returns (generation, equal weights?, the reused
    own-parent buffer)."""
    weigh = hook is not None and hook.active(t)
    centre = hook.reseed(t) if hook is not None and weigh else None
    m = int(prev.x.size)
    if own_parents.size < m:
        own_parents = np.arange(max(m, int(1.5 * own_parents.size)), dtype=np.int64)
    parents = own_parents[:m]
    n_target = max(kld.n_min, m)
    chosen = np.empty(0, np.int64)
    uniform = False
    if centre is None:
        batch.ensure(m)
        b = batch
        no_alias = Ancestors(np.empty(0), np.empty(0, np.int64), parents)
        args = (krng, m, 0, _cloud(prev), no_alias, move_params(model, kld, dth), _candidates(b))
        kst.start()
        slots, sstamp, sid, kn = kst.args(m)[:4]
        if sel is not None and not weigh:  # move, wall test and bin count in one pass
            state = (slots, sstamp, sid, kn, NEVER, NEVER, kst.table)
            propagate_select(*args, *sel, state, SELECT_CHUNK)
            w = b.w[:m]
            np.multiply(prev.w, b.alive[:m], out=w)
        else:
            propagate(*args)
            alive = b.alive[:m]
            np.logical_not(crosses(b.x0[:m], b.y0[:m], b.x[:m], b.y[:m]), out=alive)
            w = b.w[:m]
            w[:] = prev.w
            if weigh and hook is not None:
                hw = hook.weight(t, b.parent[:m], b.x0[:m], b.y0[:m], b.x[:m], b.y[:m], b.th[:m])
                w *= np.asarray(hw, dtype=np.float64)
            w *= alive
            alive &= w > 0
            kld_add(b.keys, alive, 0, m, slots, sstamp, sid, kn, NEVER, NEVER, kst.table)
        k, survivors = int(kn[0]), int(kn[1])
        if survivors > 0:
            n_target = kld_target(k, table, kld.n_min, kld.n_max)
            equal = prev_equal and not weigh
            chosen, uniform = plan_generation(w, n_target, equal, kld.ess_threshold, rng.random())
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
    if hook is not None:
        hook.accept(t, gen.parent, gen.x, gen.y, gen.th)
    equal_now = uniform or bool(gen.w.size and gen.w.min() == gen.w.max())
    return gen, equal_now, own_parents
