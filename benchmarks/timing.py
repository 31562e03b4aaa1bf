"""Shared timing helper of the benchmark scripts (run as ``python benchmarks/<script>.py``)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def best_and_median(
    fn: Callable[[], object], repeat: int, warm: bool = True
) -> tuple[float, float]:
    """(best, median) wall seconds of ``repeat`` calls of ``fn``; one untimed call first
    when ``warm`` (JIT compilation, lazy rasters)."""
    if warm:
        fn()
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return min(out), statistics.median(out)
