"""Path storage: only the genealogy of the living particles, for long walks in bounded memory.

After Jacob, Murray & Rubenthaler, "Path storage in the particle filter" (Statistics and
Computing 25, 2015). The full history (`pfsurvey.filters.history.HistoryStore`) keeps every
generation, steps x particles (a 120-minute PF2 walk: about 280 million particles, 7.5 GB).
Most of them have no descendant a few steps later. `PathStore` keeps the same flattened
layout (generation after generation, parents as global indices) but, whenever the stored
nodes exceed ``2 S + gap * N`` (``S`` the nodes kept by the last compaction, ``N`` the live
generation's size), it marks the ancestors of the live generation and drops every other
node (`compact_tree`: stable, so every generation keeps its particles' order; parents
remapped); it also compacts when the next generation does not fit in the buffer, which
grows only when the tree leaves less than ``gap`` generations of room (`PathStore.reserve`).
What is left is the ancestral tree of the living particles, whose expected size
is ``T + C N log N`` (a single line of one node a step back to the most recent common
ancestor, a bush of ``C N log N`` above it); compaction costs O(stored nodes) each time, a
constant per stored node amortised.

What path storage keeps, and so what can be computed from a `PathHistory`:

- the pruning smoother (`pfsurvey.filters.smoothers.smooth_pruning`): bit-identical, since it
  reads exactly the ancestors of the final generation, in the same order, with the same
  values (x, y, theta, w are stored in the history dtype at `PathStore.finish`);
- the generation snapshots asked for up front (the ``*_cloud`` tables): copied out when the
  generation is made, their ``survives`` column found at the end through the tree;
- the per-generation data: particle counts, ``recovered``, ``n_drawn``;
- PF2's closure term: each node's float64 position (`PathStore.node_positions`), so the
  ancestor of a live particle at an earlier step is a walk down the compacted tree
  (`pfsurvey.filters.pf2_hooks`).

Not kept: the filtered means and the particles that died out, so the baselines ``none``,
``fl``, ``ffbsi``, ``ffbsm`` need the full history (`history_mode` picks it).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numba
import numpy as np

from pfsurvey.filters.buffers import HistoryArrays
from pfsurvey.filters.history import ParticleHistory
from pfsurvey.filters.specs import StepModel

__all__ = [
    "PathStore",
    "PathHistory",
    "Snapshot",
    "compact_tree",
    "history_mode",
    "PATH_SMOOTHERS",
    "HISTORY_MODES",
]

#: smoothers that need only the ancestors of the final generation
PATH_SMOOTHERS = frozenset({"pruning"})
#: `pfsurvey.filters.run.run_filter`'s ``history`` argument
HISTORY_MODES = ("full", "paths")


def history_mode(smoothers: Iterable[str]) -> str:
    """``"paths"`` when every smoother named is one of `PATH_SMOOTHERS`, else ``"full"``.

    Examples
    --------
    >>> history_mode(["pruning"]), history_mode(["pruning", "fl"])
    ('paths', 'full')
    """
    return "paths" if set(smoothers) <= PATH_SMOOTHERS else "full"


@dataclass
class Snapshot:
    """One generation copied out of a path-storage run (for the ``*_cloud`` tables).

    Attributes
    ----------
    x, y, theta, w : (n,) history dtype, m, m, rad, -
    node : (n,) int64
        Each particle's index in the stored tree, -1 once its lineage died out.
    """

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    w: np.ndarray
    node: np.ndarray


@dataclass
class PathHistory(ParticleHistory):
    """A `ParticleHistory` holding only the ancestral tree of the final generation.

    ``x, y, theta, w, parent`` are the stored nodes (generation t is
    ``offsets[t]:offsets[t + 1]``, in the order the filter made them; a generation whose
    lineages all died out is empty), so `prune_mask` and the pruning smoother read it as
    they read a full history. ``counts()`` gives the filter's particle counts.

    Attributes
    ----------
    n_particles : (T,) int64
        Particles per generation in the filter run.
    snapshots : dict of int -> Snapshot
        The generations copied out during the run.
    extra : dict
        ``peak_nodes`` (most nodes stored at once), ``tree_nodes_max`` (largest tree left by
        a compaction), ``compactions``.
    """

    n_particles: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    snapshots: dict[int, Snapshot] = field(default_factory=dict)

    complete = False

    def counts(self) -> np.ndarray:
        """(T,) int64 particles per generation (of the filter run, not of the tree)."""
        return self.n_particles

    def filtered_mean(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise ValueError("path storage keeps no filtered means: run the filter with history='full'")

    def cloud(
        self, t: int, mark: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        snap = self.snapshots.get(int(t))
        if snap is None:
            raise ValueError(
                f"generation {t} was not kept: run_filter(..., history='paths') keeps only the"
                f" snapshots it was asked for ({sorted(self.snapshots)})"
            )
        alive = snap.node >= 0
        survives = np.zeros(snap.node.size, bool)
        survives[alive] = mark[snap.node[alive]]
        return snap.x, snap.y, snap.theta, snap.w, survives


class PathStore:
    """Path storage under construction, with the interface of `HistoryStore` that
    `pfsurvey.filters.run.run_filter` writes through (``buf``, ``offsets``, ``reserve``,
    ``commit``, ``parents_and_offsets``, ``finish``).

    Parameters
    ----------
    dtype : numpy dtype
        History dtype of the result (float32 stores int32 parents). The nodes' x, y stay
        float64 during the run (`node_positions`), theta and w are stored in ``dtype``.
    snapshots : iterable of int
        Generations to copy out whole (`PathHistory.snapshots`).
    gap : int
        Compaction slack: compact when the stored nodes exceed ``2 S + gap * N``, or when
        a generation does not fit and the tree leaves room for ``gap`` more.
    cap : int
        Initial node capacity.
    """

    def __init__(self, dtype, snapshots: Iterable[int] = (), gap: int = 16, cap: int = 1 << 16):
        self.dtype = np.dtype(dtype)
        self.pdt = np.int32 if self.dtype == np.float32 else np.int64
        self.buf = HistoryArrays(self.dtype, self.pdt, cap, xy_dtype=np.float64)
        self.offsets = [0]  # node offsets of the generations kept so far
        self._off = np.zeros(1024, np.int64)  # the same as an array (parents_and_offsets)
        self.recovered: list[bool] = []
        self.drawn: list[int] = []
        self.counts: list[int] = []
        self.want = {int(s) for s in snapshots}
        self.snapshots: dict[int, Snapshot] = {}
        self.gap = int(gap)
        self.kept = 0  # nodes left by the last compaction
        self.n_compactions = 0
        self.peak_nodes = 0  # most nodes ever stored
        self.kept_max = 0  # most nodes left by a compaction (the tree's size)

    def reserve(self, n: int) -> int:
        """Make room for a generation of ``n``; returns its start index.

        A generation that does not fit compacts the tree first, and the buffer grows only
        when the tree then leaves less than ``gap`` such generations of room (so that a
        compaction still comes at most every ``gap`` generations): growing copies every
        stored node into a buffer 1.5x the size while the old one is alive, and the buffer
        never shrinks (issue 25: the 60-minute walk's PF2 peak). Compacting earlier than
        `commit` would changes no output: the dropped nodes have no descendant in the live
        generation.
        """
        end = self.offsets[-1]
        if end + n > self.buf.cap:
            if end > self.kept:
                self.compact()
                end = self.offsets[-1]
            room = (1 + self.gap) * n
            if end + room > self.buf.cap:
                self.buf.ensure(end + room, keep=end)
        return end

    def commit(self, n: int, recovered: bool, drawn: int) -> None:
        """Close the generation of ``n`` particles just written after `reserve`; copy it out
        if it is a snapshot; compact the tree when it has grown past its bound."""
        lo = self.offsets[-1]
        self.offsets.append(lo + n)
        G = len(self.offsets)
        if G > self._off.size:
            self._off = np.concatenate([self._off, np.empty(self._off.size, np.int64)])
        self._off[G - 1] = lo + n
        self.recovered.append(recovered)
        self.drawn.append(drawn)
        self.counts.append(n)
        t = len(self.counts) - 1
        b = self.buf
        if t in self.want:
            sl = slice(lo, lo + n)
            self.snapshots[t] = Snapshot(
                b.x[sl].astype(self.dtype),
                b.y[sl].astype(self.dtype),
                b.th[sl].copy(),
                b.w[sl].copy(),
                np.arange(lo, lo + n, dtype=np.int64),
            )
        stored = lo + n
        self.peak_nodes = max(self.peak_nodes, stored)
        if stored > 2 * self.kept + self.gap * n:
            self.compact()

    def compact(self) -> None:
        """Drop every stored node without a descendant in the live generation."""
        b = self.buf
        off = self._off[: len(self.offsets)]
        kept, newidx = compact_tree(b.x, b.y, b.th, b.w, b.parent, off)
        self.offsets = off.tolist()
        for snap in self.snapshots.values():
            ok = snap.node >= 0
            snap.node[ok] = newidx[snap.node[ok]]
        self.kept = int(kept)
        self.kept_max = max(self.kept_max, self.kept)
        self.n_compactions += 1

    @property
    def n_nodes(self) -> int:
        """Nodes stored now."""
        return int(self.offsets[-1])

    def parents_and_offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """(global parent indices of the stored nodes, (G + 1,) int64 node offsets)."""
        return self.buf.parent, self._off[: len(self.offsets)]

    def node_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) float64 of the stored nodes, m: the filter's working values, exactly."""
        return self.buf.x, self.buf.y

    def finish(self, dtheta: np.ndarray, model: StepModel) -> PathHistory:
        """The tree of the final generation's ancestors as a `PathHistory`."""
        self.compact()
        P = self.offsets[-1]
        b = self.buf
        return PathHistory(
            x=b.x[:P].astype(self.dtype),
            y=b.y[:P].astype(self.dtype),
            theta=b.th[:P].copy(),
            w=b.w[:P].copy(),
            parent=b.parent[:P].copy(),
            offsets=np.array(self.offsets, np.int64),
            recovered=np.array(self.recovered, dtype=bool),
            n_drawn=np.array(self.drawn, dtype=np.int64),
            dtheta=dtheta.copy(),
            model=model,
            n_particles=np.array(self.counts, np.int64),
            snapshots=self.snapshots,
            extra={
                "peak_nodes": self.peak_nodes,
                "tree_nodes_max": self.kept_max,
                "compactions": self.n_compactions,
            },
        )


@numba.njit(cache=True, nogil=True)
def compact_tree(x, y, th, w, parent, off):  # pragma: no cover - compiled
    """Keep only the ancestors of the last generation, in place and in order.

    Parameters
    ----------
    x, y, th, w : (>= P,) arrays
        Node values (any dtypes), moved left over the dropped nodes.
    parent : (>= P,) int
        Global parent index of each node (-1: none); parents precede their children.
        Remapped to the new indices.
    off : (G + 1,) int64
        Node offsets of the generations (``P = off[G]``), rewritten in place.

    Returns
    -------
    kept : int
        Nodes left.
    newidx : (P,) parent's dtype
        New index of each old node, -1 if dropped (int32 with float32 storage: it lives
        beside the stored nodes while the tree is at its largest, 4 bytes a node less).
    """
    # both loops are branch-free in the mark (about half the nodes are kept, in no
    # predictable pattern): 3.2 -> 0.8 ns a node for the marking, 7.7 -> ~4 in all
    G = off.size - 1
    P = off[G]
    mark = np.zeros(P, np.bool_)
    for i in range(off[G - 1], P):
        mark[i] = True
    for i in range(P - 1, -1, -1):
        p = parent[i]
        if p >= 0:
            mark[p] |= mark[i]
    newidx = np.empty(P, parent.dtype)
    j = 0
    for g in range(G):
        lo = off[g]
        hi = off[g + 1]
        off[g] = j
        for i in range(lo, hi):
            # a dropped node is copied too, into the slot the next kept one overwrites
            # (j <= i: nothing unread is overwritten; its parent, earlier, has its newidx)
            keep = mark[i]
            p = parent[i]
            newidx[i] = j if keep else -1
            x[j] = x[i]
            y[j] = y[i]
            th[j] = th[i]
            w[j] = w[i]
            parent[j] = newidx[p] if p >= 0 else -1
            j += keep
    off[G] = j
    return j, newidx
