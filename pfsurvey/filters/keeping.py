"""Keeping a generation: the chosen candidates written into the working buffer and the history.

`Keeper` owns the two working generations (the previous and the new) and the stored history
(`pfsurvey.filters.history.HistoryStore` or path storage, `pfsurvey.filters.paths.PathStore`,
made with the first generation). Each way of forming a generation has its kernel: `keep`
(chosen candidates, `pfsurvey.filters.kernels.compact`), `refill` (the ``"lineage"``
scheme's equal-weight refill, `pfsurvey.filters.kernels.keep_refilled`) and `carry` (its
carried weights, `pfsurvey.filters.lineage.keep_carried`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from pfsurvey.filters.buffers import CandidateBatch, Generation, WorkArrays
from pfsurvey.filters.history import HistoryStore
from pfsurvey.filters.kernels import compact, keep_refilled
from pfsurvey.filters.lineage import keep_carried
from pfsurvey.filters.model import WeightTerm
from pfsurvey.filters.paths import PathStore
from pfsurvey.filters.specs import KLDParams, StepModel

__all__ = ["Keeper"]


class Keeper:
    """Writes each new generation of a filter run into its working buffer and its history.

    Parameters
    ----------
    batch : CandidateBatch
        The candidates the generations are kept from.
    model : StepModel
    kld : KLDParams
    steps : int
        Generations of the run (T), to size a full history.
    history : {"full", "paths"}
    store_dtype : numpy dtype
    snapshots : sequence of int
        Generations path storage keeps whole.
    hook : WeightTerm or None
        Bound to the history when it is made (``bind_history``).
    """

    def __init__(
        self,
        batch: CandidateBatch,
        model: StepModel,
        kld: KLDParams,
        steps: int,
        history: str,
        store_dtype,
        snapshots: Sequence[int],
        hook: WeightTerm | None,
    ):
        self.batch, self.model, self.kld, self.steps = batch, model, kld, int(steps)
        self.history, self.store_dtype, self.snapshots, self.hook = (
            history,
            store_dtype,
            snapshots,
            hook,
        )
        self.work = [WorkArrays(), WorkArrays()]  # the previous and the new
        self.store: HistoryStore | PathStore | None = None

    def keep(
        self, chosen: np.ndarray, recovered: bool, drawn: int, uniform: bool = False
    ) -> Generation:
        """Keep candidates ``chosen`` ((n,) int) of the batch as the next generation;
        ``uniform``: every one weighs ``1 / n`` (the batch's weights are not read)."""
        own = self.model.own_lengths
        chosen = np.asarray(chosen, np.int64)

        def write(src, dst, kept, hbase, pbase):
            compact(src, chosen, uniform, own, dst, kept, hbase, pbase)

        return self._write(chosen.size, recovered, drawn, write)

    def refill(self, alive: np.ndarray, survivors: int, n: int, u: float, drawn: int) -> Generation:
        """Keep the systematic refill of ``n`` from the ``alive`` candidates ((m,) bool,
        ``survivors`` of them) of the batch, with equal weights: the ``"lineage"`` scheme's
        unweighted step (`pfsurvey.filters.kernels.keep_refilled`, uniform ``u``)."""
        own = self.model.own_lengths

        def write(src, dst, kept, hbase, pbase):
            keep_refilled(alive, survivors, n, u, src, own, dst, kept, hbase, pbase)

        return self._write(n, False, drawn, write)

    def carry(
        self, alive: np.ndarray, prev_w: np.ndarray, n: int, u: float, parents, drawn: int
    ) -> tuple[Generation, bool]:
        """Keep the ``"lineage"`` generation of an unweighted step after a weighted one
        (`pfsurvey.filters.lineage.keep_carried`: ``prev_w`` (m,) the previous weights,
        ``parents`` an int64 arange of at least m); also whether its weights are all equal."""
        own, thr, b = self.model.own_lengths, float(self.kld.ess_threshold), self.batch
        m = alive.size
        flag = [False]

        def write(src, dst, kept, hbase, pbase):
            src = (b.x, b.y, b.th, b.w, parents, b.ln)  # candidate i's parent is i
            size, flag[0] = keep_carried(
                alive, prev_w, n, thr, u, src, own, dst, kept, hbase, pbase
            )
            return size

        gen = self._write(max(n, m), False, drawn, write)
        equal = flag[0] or bool(gen.w.size and gen.w.min() == gen.w.max())
        return gen, equal

    def _write(
        self, n: int, recovered: bool, drawn: int, write: Callable[..., int | None]
    ) -> Generation:
        """A generation written by ``write(batch, work, stored, hbase, pbase)`` (the kernels'
        plain tuples; ``hbase`` its first stored index, ``pbase`` the previous generation's):
        ``n`` particles, or at most ``n`` when ``write`` returns how many it wrote."""
        kld = self.kld
        if self.store is None:  # sized for T generations like the first one
            T = self.steps
            if self.history == "paths":
                # untouched capacity costs no memory; the "lineage" tree peaks at ~130 N nodes
                # (2 x its ~55 N plus the compaction slack), and each growth copies it all
                cap = 160 * max(n, kld.n_min)
                self.store = PathStore(self.store_dtype, self.snapshots, cap=cap)
            else:
                self.store = HistoryStore(self.store_dtype, T * max(n, kld.n_min if T > 1 else n))
            if self.hook is not None:
                self.hook.bind_history(self.store)
        store = self.store
        hbase = store.reserve(n)
        pbase = store.offsets[-2] if len(store.offsets) > 1 else 0
        wb = self.work[len(store.offsets) % 2]
        wb.ensure(n)
        size = write(self.batch.source(), wb.cloud(), store.buf.stored(), hbase, pbase)
        n = n if size is None else int(size)
        store.commit(n, recovered, drawn)
        return Generation(wb, n)
