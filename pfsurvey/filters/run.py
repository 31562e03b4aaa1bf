"""The filter's run loop: generation 0 from the start disc, then one generation per step.

Each generation is KLD-sampled; the model is described in `pfsurvey.filters.pf`. The loop
is `SMC`, an iterator over the generations (``for state in SMC(...)``, then ``.result()``);
`run_filter` runs it to the end."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pfsurvey.filters.buffers import CandidateBatch, Generation, put_candidates
from pfsurvey.filters.history import HistoryStore, ParticleHistory
from pfsurvey.filters.keeping import Keeper
from pfsurvey.filters.kernels import (
    SELECT_CHUNK,
    kernel_rng,
    move_params,
    plain,
    propagate,
    propagate_select,
    with_dtheta,
)
from pfsurvey.filters.kld import n_req_table
from pfsurvey.filters.lineage import lineage_step
from pfsurvey.filters.model import WeightTerm, as_weight_term
from pfsurvey.filters.paths import HISTORY_MODES, PathStore
from pfsurvey.filters.recovery import recover
from pfsurvey.filters.resampling import UniformAlias, alias_table, stratified_shuffled
from pfsurvey.filters.sampling import KLDState, draw_until, draw_until_select, sample_start
from pfsurvey.filters.specs import InitSpec, KLDParams, RecoverySpec, StepModel

__all__ = [
    "run_filter",
    "SMC",
    "FilterState",
    "MotionModel",
    "WallTest",
    "crossing_fn",
    "select_args",
]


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


class WallTest:
    """A floorplan's wall test, one interface for both of the filter's paths.

    Attributes
    ----------
    crosses : callable
        ``crosses(x0, y0, x1, y1) -> (m,) bool`` (`crossing_fn`), for the steps a weight
        term weighs.
    fused : tuple or None
        ``(cross, stamp, sbase)`` for the fused move-test-count kernel
        (`pfsurvey.filters.kernels.propagate_select`, `select_args`); None for a floorplan
        without the njit kernels.
    """

    def __init__(self, floorplan):
        self.crosses = crossing_fn(floorplan)
        self.fused = select_args(floorplan)


class MotionModel:
    """The step model as the kernels take it: `params` gives one step's plain
    `pfsurvey.filters.kernels.MoveParams` tuple.

    Parameters
    ----------
    model : StepModel
    kld : KLDParams
        Its bins (the move writes each candidate's KLD bin key).
    """

    def __init__(self, model: StepModel, kld: KLDParams):
        self.model = model
        self._mp = plain(move_params(model, kld, 0.0))[0]  # dtheta set each step

    def params(self, dtheta: float) -> tuple:
        """The plain `MoveParams` of a step turning by ``dtheta`` (rad)."""
        return with_dtheta(self._mp, dtheta)


@dataclass(frozen=True)
class FilterState:
    """The cloud after generation ``t`` of an `SMC` run (views of the filter's buffers,
    valid until the next step: copy what you keep).

    Attributes
    ----------
    t : int
        The generation (step-table row; 0 is the start disc).
    x, y : (n,) float64, m
    theta : (n,) float64, rad, in [-pi, pi)
    w : (n,) float64
        Normalised weights.
    parent : (n,) int32
        Index of each particle's parent in generation ``t - 1`` (-1 at ``t = 0``).
    recovered : bool
        The generation was re-seeded (depletion recovery or a far check-in).
    """

    t: int
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    w: np.ndarray
    parent: np.ndarray
    recovered: bool

    @property
    def n(self) -> int:
        """Number of particles."""
        return int(self.x.size)


class SMC:
    """The filter as an iterator, one generation a step (the shape of particles' ``SMC``):
    ``for state in SMC(...)`` yields a `FilterState` after generation 0 (the start disc) and
    after each step; `result` runs what is left and returns the history. `run_filter` is
    ``SMC(...).result()``; the arguments are `run_filter`'s.

    Examples
    --------
    >>> import math, shapely
    >>> from pfsurvey.floorplan.model import Floorplan
    >>> walls = np.array([[0, 0, 30, 0], [30, 0, 30, 4], [30, 4, 0, 4], [0, 4, 0, 0.0]])
    >>> fp = Floorplan(shapely.box(0, 0, 30, 4), walls)
    >>> filt = SMC(np.zeros(6), fp, np.random.default_rng(1),
    ...            init=InitSpec(2.0, 2.0, 0.5, 0.0, math.radians(5)))
    >>> for state in filt:
    ...     print(state.t, state.n >= 504, round(float(np.average(state.x, weights=state.w))))
    0 True 2
    1 True 3
    2 True 3
    3 True 4
    4 True 5
    5 True 6
    >>> filt.result().n_steps
    6
    """

    def __init__(
        self,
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
    ):
        self.hook = as_weight_term(hook)
        self.dtheta = np.asarray(dtheta, dtype=np.float64)
        if self.dtheta.size == 0:
            raise ValueError("run_filter needs at least the start row")
        if history not in HISTORY_MODES:
            raise ValueError(f"unknown history {history!r} ({' | '.join(HISTORY_MODES)})")
        self.floorplan, self.rng = floorplan, rng
        self.model, self.kld, self.init, self.recovery = model, kld, init, recovery
        self.store_dtype, self.history, self.snapshots = store_dtype, history, snapshots
        self.t = -1  # the last generation formed
        self.table = n_req_table(max(kld.n_max, 2), kld.epsilon, kld.delta)
        self.batch = CandidateBatch()
        self.keeper = Keeper(
            self.batch,
            model,
            kld,
            int(self.dtheta.size),
            history,
            store_dtype,
            snapshots,
            self.hook,
        )
        self.krng = kernel_rng(rng)  # the same stream as rng
        self.motion = MotionModel(model, kld)
        self.walls = WallTest(floorplan)
        self.kst = KLDState(kld, self.table)
        self.uniform_alias = UniformAlias()
        self.lineage = kld.resampling == "lineage"
        self.prev: Generation | None = None
        self.prev_uniform = False
        self.prev_equal = True  # generation 0 weighs the same everywhere
        self.own_parents = np.empty(0, np.int64)
        self.accept_rate = 1.0

    @property
    def store(self) -> HistoryStore | PathStore | None:
        """The history under construction (None before generation 0)."""
        return self.keeper.store

    def __iter__(self) -> SMC:
        return self

    def __next__(self) -> FilterState:
        if not self._advance():
            raise StopIteration
        g = self.prev
        assert g is not None and self.store is not None
        return FilterState(self.t, g.x, g.y, g.th, g.w, g.parent, bool(self.store.recovered[-1]))

    def _advance(self) -> bool:
        """Form the next generation; False when every step is taken."""
        t = self.t + 1
        if t >= self.dtheta.size:
            return False
        if t == 0:
            self._start()
        elif self.lineage:
            self.prev, self.prev_equal, self.own_parents = lineage_step(
                t,
                self.prev,
                self.prev_equal,
                float(self.dtheta[t]),
                self.motion.params(self.dtheta[t]),
                self.hook,
                self.model,
                self.kld,
                self.recovery,
                self.floorplan,
                self.table,
                self.batch,
                self.rng,
                self.krng,
                self.walls.fused,
                self.walls.crosses,
                self.kst,
                self.own_parents,
                self.keeper.keep,
                self.keeper.refill,
                self.keeper.carry,
            )
        else:
            self._paper_step(t)
        self.t = t
        return True

    def result(self) -> ParticleHistory:
        """Run the steps not yet taken; the history of every generation (`run_filter`)."""
        while self._advance():
            pass
        if self.store is None:  # keep() ran for generation 0
            raise RuntimeError("run_filter kept no generation")
        hist = self.store.finish(self.dtheta, self.model)
        if self.lineage:
            hist.extra["carried_weights"] = True
        return hist

    def _start(self) -> None:
        """Generation 0: the start disc (anywhere in it when no candidate is walkable)."""
        kld, batch, table = self.kld, self.batch, self.table

        def start_batch(constrained: bool):
            return lambda m, o: put_candidates(
                batch,
                o,
                sample_start(self.init, self.model, self.floorplan, self.rng, m, constrained),
                kld,
            )

        max_draws = self.recovery.draw_factor * kld.n_min
        chosen, drawn = draw_until(start_batch(True), batch, kld, table, max_draws, 2 * kld.n_min)
        rec0 = False
        if chosen.size == 0:
            chosen, drawn = draw_until(
                start_batch(False), batch, kld, table, max_draws, 2 * kld.n_min
            )
            rec0 = True
        prev = self.prev = self.keeper.keep(chosen, rec0, drawn)
        if self.hook is not None:
            self.hook.accept(0, prev.parent, prev.x, prev.y, prev.th)
        self.accept_rate = max(chosen.size / max(drawn, 1), 0.05)

    def _paper_step(self, t: int) -> None:
        """Generation ``t`` by the paper's KLD loop (`pfsurvey.filters.sampling`)."""
        prev, kld, hook, batch, rng = self.prev, self.kld, self.hook, self.batch, self.rng
        assert prev is not None
        sel, crosses = self.walls.fused, self.walls.crosses
        stratified = kld.parent_draw == "stratified"  # checked by KLDParams
        no_parents = np.empty(0, np.int64)
        if stratified:
            cum = np.cumsum(prev.w, dtype=np.float64)
            prob, alias = np.empty(0, np.float64), no_parents
        elif self.prev_uniform:  # an all-equal weight vector's alias table is trivial
            prob, alias = self.uniform_alias(prev.w.size)
        else:
            prob, alias = alias_table(prev.w)
        dth = float(self.dtheta[t])
        weigh = hook is not None and hook.active(t)
        cloud, mp = prev.cloud(), self.motion.params(dth)
        krng = self.krng

        def step_args(m: int, off: int) -> tuple:
            given = stratified_shuffled(cum, m, rng) if stratified else no_parents
            anc = (prob, alias, given)  # laid out as `Ancestors`
            return (krng, m, off, cloud, anc, mp, batch.candidates())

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
        max_draws = self.recovery.draw_factor * n_target
        first = 1.03 * n_target / self.accept_rate + 64
        centre = hook.reseed(t) if hook is not None and weigh else None
        if centre is not None:  # a check-in far from every particle: re-seed around it
            chosen, drawn = np.empty(0, np.int64), 0
        elif sel is not None and not weigh:  # one fused pass (same draws, same result)
            chosen, drawn = draw_until_select(sample_select, batch, kld, self.kst, max_draws, first)
        else:
            chosen, drawn = draw_until(sample_step, batch, kld, self.table, max_draws, first)
        recovered = False
        if chosen.size == 0:
            chosen, drawn2 = recover(
                prev,
                dth,
                self.model,
                self.recovery,
                self.floorplan,
                kld,
                self.table,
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
            self.accept_rate = 0.5
        else:
            self.accept_rate = min(1.0, max(chosen.size / max(drawn, 1), 0.02))
        self.prev_uniform = not (weigh or recovered)
        prev = self.prev = self.keeper.keep(chosen, recovered, drawn, uniform=self.prev_uniform)
        if hook is not None:
            hook.accept(t, prev.parent, prev.x, prev.y, prev.th)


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
    return SMC(
        dtheta,
        floorplan,
        rng,
        model=model,
        kld=kld,
        init=init,
        recovery=recovery,
        hook=hook,
        store_dtype=store_dtype,
        history=history,
        snapshots=snapshots,
    ).result()
