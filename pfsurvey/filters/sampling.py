"""KLD-sampling of one generation: draw candidate batches until the stopping rule holds;
the start disc's sampler.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pfsurvey.filters.buffers import CandidateBatch
from pfsurvey.filters.kld import kld_truncate
from pfsurvey.filters.specs import InitSpec, KLDParams, StepModel

__all__ = ["draw_until", "sample_start"]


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
        need = min(max(int(table[min(k, table.size - 1)]), kld.n_min), kld.n_max) - n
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
