"""KLD-sampling of one generation, and the start disc's sampler.

Candidate batches are drawn until the stopping rule holds.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pfsurvey.filters.buffers import CandidateBatch
from pfsurvey.filters.kld import kld_need, kld_rehash, kld_truncate
from pfsurvey.filters.specs import InitSpec, KLDParams, StepModel

__all__ = ["draw_until", "draw_until_select", "KLDState", "sample_start"]


def draw_until(
    sample: Callable[[int, int], None],
    batch: CandidateBatch,
    kld: KLDParams,
    table: np.ndarray,
    max_draws: int,
    first_batch: float,
) -> tuple[np.ndarray, int]:
    """Draw batches with ``sample(m, off)`` (writes candidates ``off .. off + m - 1`` of
    ``batch``: the `pfsurvey.filters.buffers.BATCH_KEYS`) until the KLD rule holds or
    ``max_draws`` samples were drawn.

    Parameters
    ----------
    sample : callable
    batch : CandidateBatch
    kld : KLDParams
    table : (K,) int64
        ``ceil(n_req(k))`` by k (`pfsurvey.filters.kld.n_req_table`).
    max_draws : int
    first_batch : float
        Size of the first batch (at least 16).

    Returns
    -------
    chosen : (n,) int64
        Indices of the kept (alive) candidates in ``batch``.
    used : int
        Samples consumed.
    """
    drawn = 0
    m = max(16, int(first_batch))
    while True:
        batch.ensure(drawn + m, keep=drawn)
        sample(m, drawn)
        drawn += m
        used, n, k, done = kld_truncate(
            batch.keys[:drawn], batch.alive[:drawn], kld.n_min, kld.n_max, table
        )
        if done or drawn >= max_draws:
            return np.flatnonzero(batch.alive[:used]), used
        # expected remaining need at the observed acceptance rate
        rate = max(n / drawn, 1.0 / max_draws)
        need = int(kld_need(k, table, kld.n_min, kld.n_max)) - n
        m = int(min(max_draws - drawn, max(64, 1.1 * need / rate)))


class KLDState:
    """The incremental KLD rule's state (`pfsurvey.filters.kld.kld_add`), reused across steps:
    a hash table of occupied bins that is never cleared (each draw gets a new id) and grows
    by rehashing, and ``kn`` = (k, n) so far.

    Parameters
    ----------
    kld : KLDParams
    table : (K,) int64
        ``ceil(n_req(k))`` by k.
    """

    def __init__(self, kld: KLDParams, table: np.ndarray):
        self.slots = np.empty(1024, np.int64)
        self.sstamp = np.full(1024, -1, np.int64)
        self.sid = 0
        self.kn = np.zeros(2, np.int64)
        self.n_min, self.n_max = int(kld.n_min), int(kld.n_max)
        self.table = np.ascontiguousarray(table, np.int64)

    def start(self) -> None:
        """A new generation: no bins, no particles."""
        self.sid += 1
        self.kn[:] = 0

    def args(self, m: int) -> tuple:
        """``kld_state`` for `pfsurvey.filters.kernels.propagate_select`, the table grown for
        ``m`` more candidates."""
        need = 2 * (int(self.kn[0]) + m) + 2
        if self.slots.size < need:
            size = self.slots.size
            while size < need:
                size *= 2
            self.slots, self.sstamp = kld_rehash(self.slots, self.sstamp, self.sid, size)
        return (self.slots, self.sstamp, self.sid, self.kn, self.n_min, self.n_max, self.table)


def draw_until_select(
    sample: Callable[[int, int, tuple], int],
    batch: CandidateBatch,
    kld: KLDParams,
    state: KLDState,
    max_draws: int,
    first_batch: float,
) -> tuple[np.ndarray, int]:
    """`draw_until` for a sampler that applies the KLD rule itself
    (`pfsurvey.filters.kernels.propagate_select`): the same batches, the same result.

    Parameters
    ----------
    sample : callable
        ``sample(m, off, kld_state) -> used`` (0 while the rule is not met); writes the
        candidates ``off .. off + m - 1`` of ``batch`` and their ``alive``.
    batch : CandidateBatch
    kld : KLDParams
    state : KLDState
    max_draws : int
    first_batch : float

    Returns
    -------
    chosen : (n,) int64
    used : int
    """
    state.start()
    table = state.table
    drawn = 0
    m = max(16, int(first_batch))
    while True:
        batch.ensure(drawn + m, keep=drawn)
        used = sample(m, drawn, state.args(m))
        drawn += m
        if used or drawn >= max_draws:
            used = used or drawn
            return np.flatnonzero(batch.alive[:used]), used
        k, n = int(state.kn[0]), int(state.kn[1])
        rate = max(n / drawn, 1.0 / max_draws)
        need = int(kld_need(k, table, kld.n_min, kld.n_max)) - n
        m = int(min(max_draws - drawn, max(64, 1.1 * need / rate)))


def sample_start(
    init: InitSpec,
    model: StepModel,
    floorplan,
    rng: np.random.Generator,
    m: int,
    constrained: bool = True,
) -> dict[str, np.ndarray]:
    """``m`` candidates of generation 0: a uniform disc around the start (`InitSpec`).

    Parameters
    ----------
    init : InitSpec
    model : StepModel
        Draws the own step lengths (`StepModel.draw_lengths`).
    floorplan
        ``contains`` and ``crosses`` (see `pfsurvey.filters.pf`).
    rng : numpy.random.Generator
    m : int
    constrained : bool
        False: every candidate is alive (a start off the floor).

    Returns
    -------
    dict of (m,) arrays
        x, y, th, alive, parent (-1), w (1), ln, as `pfsurvey.filters.buffers.put_candidates`
        takes them.
    """
    sx, sy = float(init.x_m), float(init.y_m)
    r = init.radius_m * np.sqrt(rng.random(m))
    phi = rng.random(m) * 2.0 * np.pi
    x = sx + r * np.cos(phi)
    y = sy + r * np.sin(phi)
    if init.heading_rad is None:
        th = rng.random(m) * 2.0 * np.pi - np.pi
    else:
        th = init.heading_rad + init.heading_sigma_rad * rng.standard_normal(m)
        if init.uniform_share > 0:
            wild = rng.random(m) < init.uniform_share
            th[wild] = rng.random(int(wild.sum())) * 2.0 * np.pi - np.pi
    if constrained:
        alive = floorplan.contains(x, y) & ~floorplan.crosses(np.full(m, sx), np.full(m, sy), x, y)
    else:
        alive = np.ones(m, np.bool_)
    return {
        "x": x,
        "y": y,
        "th": th,
        "alive": alive,
        "parent": np.full(m, -1, np.int64),
        "w": np.ones(m),
        "ln": model.draw_lengths(rng, m),
    }
