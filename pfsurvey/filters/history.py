"""The particle history of a filter run: every generation, flattened, with the ancestor tree.

`ParticleHistory` is what `pfsurvey.filters.run.run_filter` returns and what the smoothers
(`pfsurvey.filters.smoothers`) read; `HistoryStore` builds it in place during the run. The
numba kernels `mean_range` and `generation_means` give per-generation means.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numba
import numpy as np

from pfsurvey.filters.buffers import HistoryArrays
from pfsurvey.filters.specs import StepModel

__all__ = ["ParticleHistory", "HistoryStore", "mean_range", "generation_means"]


@dataclass
class ParticleHistory:
    """Every generation of a filter run, flattened.

    Attributes
    ----------
    x, y, theta : (P,) float64 (or float32, see `run_filter`), m, m, rad
        Particles of all generations; generation t is ``offsets[t]:offsets[t + 1]``;
        theta wrapped to [-pi, pi).
    w : (P,) float
        Normalised weights within each generation.
    parent : (P,) int64 (int32 with float32 storage)
        Global index of the parent in generation t - 1; -1 for generation 0.
    offsets : (T + 1,) int64
    recovered : (T,) bool
        Generation re-seeded by depletion recovery.
    n_drawn : (T,) int64
        Samples drawn (alive and dead) for each generation.
    dtheta : (T,) float64, rad
        The step inputs (element 0 unused).
    model : StepModel
    complete : bool (class attribute)
        True: every generation is kept (a `pfsurvey.filters.paths.PathHistory` keeps only
        the ancestors of the final one).
    """

    complete: ClassVar[bool] = True

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    w: np.ndarray
    parent: np.ndarray
    offsets: np.ndarray
    recovered: np.ndarray
    n_drawn: np.ndarray
    dtheta: np.ndarray
    model: StepModel
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        """Number of generations T."""
        return int(self.offsets.size - 1)

    def counts(self) -> np.ndarray:
        """(T,) int64 particles per generation."""
        return np.diff(self.offsets)

    def generation(self, t: int) -> slice:
        return slice(int(self.offsets[t]), int(self.offsets[t + 1]))

    def cloud(
        self, t: int, mark: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Generation ``t``'s particles: x, y (m), theta (rad), w (history dtype, (n,) each)
        and ``mark`` restricted to them ((n,) bool; ``mark`` is (P,) over the stored
        particles, e.g. `pfsurvey.filters.smoothers.prune_mask`)."""
        g = self.generation(t)
        return self.x[g], self.y[g], self.theta[g], self.w[g], mark[g]

    def ancestors(self, idx: np.ndarray, steps_back: int) -> np.ndarray:
        """Global indices of the ancestors ``steps_back`` generations before ``idx``."""
        return _trace(self.parent, np.asarray(idx, dtype=np.int64), int(steps_back))

    def filtered_mean(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Weighted mean of each generation: x, y (m) and circular-mean heading (rad), (T,)."""
        return generation_means(self.x, self.y, self.theta, self.w.astype(np.float64), self.offsets)


class HistoryStore:
    """The flattened history under construction (see `ParticleHistory`): generations are
    written in place into buffers sized for the whole walk, grown 1.5x when a generation
    does not fit (a copy, rare).

    Parameters
    ----------
    dtype : numpy dtype
        Storage dtype of x, y, theta, w; float32 stores int32 parents.
    est : int
        Expected number of particles over the whole run.
    """

    def __init__(self, dtype, est: int):
        self.dtype = np.dtype(dtype)
        self.pdt = np.int32 if self.dtype == np.float32 else np.int64
        self.buf = HistoryArrays(self.dtype, self.pdt, est)
        self.offsets = [0]
        self.recovered: list[bool] = []
        self.drawn: list[int] = []

    def reserve(self, n: int) -> int:
        """Make room for a generation of ``n``; returns its start index."""
        end = self.offsets[-1]
        if self.pdt == np.int32 and end + n >= 2**31:
            raise OverflowError(
                "particle history exceeds 2^31 particles with float32 storage; use float64 storage"
            )
        self.buf.ensure(end + n, keep=end)
        return end

    def commit(self, n: int, recovered: bool, drawn: int) -> None:
        """Close the generation of ``n`` particles just written after `reserve`."""
        self.offsets.append(self.offsets[-1] + n)
        self.recovered.append(recovered)
        self.drawn.append(drawn)

    def parents_and_offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """(global parent indices so far, (G + 1,) int64 offsets of the G kept generations)."""
        return self.buf.parent, np.array(self.offsets, np.int64)

    def finish(self, dtheta: np.ndarray, model: StepModel) -> ParticleHistory:
        P = self.offsets[-1]
        b = self.buf
        return ParticleHistory(
            x=b.x[:P],
            y=b.y[:P],
            theta=b.th[:P],
            w=b.w[:P],
            parent=b.parent[:P],
            offsets=np.array(self.offsets, np.int64),
            recovered=np.array(self.recovered, dtype=bool),
            n_drawn=np.array(self.drawn, dtype=np.int64),
            dtheta=dtheta.copy(),
            model=model,
        )


@numba.njit(cache=True, nogil=True)
def _trace(parent, idx, steps_back):  # pragma: no cover - compiled
    out = idx.copy()
    for _ in range(steps_back):
        for i in range(out.size):
            if out[i] >= 0:
                out[i] = parent[out[i]]
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def mean_range(x, y, th, w, lo, hi, mark, use_mark, use_w):  # pragma: no cover - compiled
    """Mean x, y (m) and circular-mean heading (rad) of particles ``lo .. hi - 1``: weighted by
    ``w`` (``use_w``) or not, only the ``mark``ed ones (``use_mark``); NaNs when no weight.
    Also the count of particles taken (marked ones, zero weights included)."""
    n = 0
    sw = 0.0
    sx = 0.0
    sy = 0.0
    sc = 0.0
    ss = 0.0
    for i in range(lo, hi):
        if use_mark and not mark[i]:
            continue
        n += 1
        wi = np.float64(w[i]) if use_w else 1.0
        if wi == 0.0:
            continue
        sw += wi
        sx += wi * x[i]
        sy += wi * y[i]
        sc += wi * math.cos(th[i])
        ss += wi * math.sin(th[i])
    if sw > 0:
        return sx / sw, sy / sw, math.atan2(ss, sc), n
    return np.nan, np.nan, np.nan, n


@numba.njit(cache=True, nogil=True)
def generation_means(x, y, th, w, offsets):  # pragma: no cover - compiled
    """Weighted mean x, y (m) and circular-mean heading (rad) of each generation, (T,) each."""
    T = offsets.size - 1
    mx = np.empty(T)
    my = np.empty(T)
    mh = np.empty(T)
    none = np.zeros(0, np.bool_)
    for t in range(T):
        mx[t], my[t], mh[t], _ = mean_range(
            x, y, th, w, offsets[t], offsets[t + 1], none, False, True
        )
    return mx, my, mh
