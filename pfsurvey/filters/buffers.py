"""Reused buffers of a filter run: the candidate batch and the working generations.

A 16k-particle step would otherwise fault in fresh pages for every temporary; these
buffers grow (keeping their contents) and are reused across steps.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import DTypeLike

from pfsurvey.filters.kld import bin_keys
from pfsurvey.filters.specs import KLDParams

__all__ = [
    "GrowingArrays",
    "CandidateBatch",
    "WorkArrays",
    "HistoryArrays",
    "Generation",
    "BATCH_KEYS",
    "WORK_KEYS",
    "put_candidates",
]

#: the candidate batch: end point, heading, own length, local parent, KLD bin key, alive,
#: hook weight, start point
BATCH_KEYS = (
    ("x", np.float64),
    ("y", np.float64),
    ("th", np.float64),
    ("ln", np.float64),
    ("parent", np.int32),
    ("keys", np.int64),
    ("alive", np.bool_),
    ("w", np.float64),
    ("x0", np.float64),
    ("y0", np.float64),
)
#: a working generation (float64, local parents)
WORK_KEYS = (
    ("x", np.float64),
    ("y", np.float64),
    ("th", np.float64),
    ("w", np.float64),
    ("parent", np.int32),
    ("ln", np.float64),
)


class GrowingArrays:
    """Named 1-d buffers that grow (keeping their contents) and are reused.

    Parameters
    ----------
    spec : sequence of (name, dtype)
        One attribute per name, a (cap,) array of that dtype.
    cap : int
        Initial capacity.
    """

    def __init__(self, spec: Sequence[tuple[str, DTypeLike]], cap: int = 0):
        self._spec = spec
        self.cap = 0
        for k, dt in spec:
            setattr(self, k, np.empty(0, dt))
        self.ensure(cap)

    def ensure(self, n: int, keep: int = 0) -> None:
        """Room for ``n`` entries; the first ``keep`` survive a reallocation."""
        if n <= self.cap:
            return
        cap = max(int(n), int(1.5 * self.cap), 64)
        for k, dt in self._spec:
            new = np.empty(cap, dt)
            if keep:
                new[:keep] = getattr(self, k)[:keep]
            setattr(self, k, new)
        self.cap = cap


class CandidateBatch(GrowingArrays):
    """The candidate batch: `GrowingArrays` with the `BATCH_KEYS`.

    Parameters
    ----------
    cap : int
        Initial capacity.
    """

    x: np.ndarray
    y: np.ndarray
    th: np.ndarray
    ln: np.ndarray
    parent: np.ndarray
    keys: np.ndarray
    alive: np.ndarray
    w: np.ndarray
    x0: np.ndarray
    y0: np.ndarray

    def __init__(self, cap: int = 0):
        super().__init__(BATCH_KEYS, cap)

    def candidates(self) -> tuple:
        """The kernels' view of the batch: a plain tuple laid out as
        `pfsurvey.filters.kernels.Candidates` (take it again after `ensure`)."""
        return (
            self.x0,
            self.y0,
            self.x,
            self.y,
            self.th,
            self.ln,
            self.parent,
            self.keys,
            self.alive,
            self.w,
        )

    def source(self) -> tuple:
        """The batch as the plain `pfsurvey.filters.kernels.Cloud` tuple ``compact`` keeps from."""
        return (self.x, self.y, self.th, self.w, self.parent, self.ln)


class WorkArrays(GrowingArrays):
    """A working generation's buffer: `GrowingArrays` with the `WORK_KEYS`.

    Parameters
    ----------
    cap : int
        Initial capacity.
    """

    x: np.ndarray
    y: np.ndarray
    th: np.ndarray
    w: np.ndarray
    parent: np.ndarray
    ln: np.ndarray

    def __init__(self, cap: int = 0):
        super().__init__(WORK_KEYS, cap)

    def cloud(self) -> tuple:
        """The whole buffer as a plain `pfsurvey.filters.kernels.Cloud` tuple (``compact``'s
        target)."""
        return (self.x, self.y, self.th, self.w, self.parent, self.ln)


class HistoryArrays(GrowingArrays):
    """The stored history's buffer: `GrowingArrays` with x, y, th, w (storage dtype) and
    parent (its index dtype), as laid out by `pfsurvey.filters.history.HistoryStore` (and,
    with float64 x, y, by `pfsurvey.filters.paths.PathStore`'s nodes); the filter's
    ``compact`` kernel writes into it.

    Parameters
    ----------
    dtype : numpy dtype
        Dtype of th, w (and of x, y unless ``xy_dtype`` is given).
    pdt : numpy dtype
        Dtype of parent.
    cap : int
        Initial capacity.
    xy_dtype : numpy dtype, optional
        Dtype of x, y; None: ``dtype``.
    """

    x: np.ndarray
    y: np.ndarray
    th: np.ndarray
    w: np.ndarray
    parent: np.ndarray

    def __init__(
        self, dtype: DTypeLike, pdt: DTypeLike, cap: int = 0, xy_dtype: DTypeLike | None = None
    ):
        xy = dtype if xy_dtype is None else xy_dtype
        super().__init__([("x", xy), ("y", xy), ("th", dtype), ("w", dtype), ("parent", pdt)], cap)

    def stored(self) -> tuple:
        """The buffer as the plain `pfsurvey.filters.kernels.Stored` tuple ``compact``
        writes."""
        return (self.x, self.y, self.th, self.w, self.parent)


class Generation:
    """The current generation, float64 (local parents): views of the first ``n`` entries of
    a `GrowingArrays` with the `WORK_KEYS` (valid until that buffer is reused)."""

    __slots__ = ("x", "y", "th", "w", "parent", "ln")
    x: np.ndarray
    y: np.ndarray
    th: np.ndarray
    w: np.ndarray
    parent: np.ndarray
    ln: np.ndarray

    def __init__(self, buf: WorkArrays, n: int):
        for k in self.__slots__:
            setattr(self, k, getattr(buf, k)[:n])

    def cloud(self) -> tuple:
        """The kernels' view: a plain tuple laid out as `pfsurvey.filters.kernels.Cloud`."""
        return (self.x, self.y, self.th, self.w, self.parent, self.ln)


def put_candidates(
    batch: CandidateBatch, off: int, d: dict[str, np.ndarray], kld: KLDParams
) -> None:
    """Write a sampler's dict of (m,) arrays (x, y, th, ln, parent, alive, w) into ``batch``
    at ``off``, with their KLD bin keys."""
    m = d["x"].size
    for k in ("x", "y", "th", "ln", "parent", "alive", "w"):
        getattr(batch, k)[off : off + m] = d[k]
    batch.keys[off : off + m] = bin_keys(d["x"], d["y"], d["th"], kld.bin_xy_m, kld.bin_theta_rad)
