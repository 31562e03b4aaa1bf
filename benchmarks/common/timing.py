"""Shared helpers of the benchmark scripts (``python -m benchmarks.<sub>.<script>``): timing,
the Markdown header naming the machine, and simulating a building in a child process."""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path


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


def header(title: str) -> None:
    """Print a Markdown title with the date, machine, cores, Python and load average."""
    print(
        f"# {title}\n\n{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.node()}, "
        f"{os.cpu_count()} cores, python {platform.python_version()}, "
        f"load average {os.getloadavg()[0]:.1f}\n",
        flush=True,
    )


def simulate_office(
    bdir: Path, seed: int, floors: int, walks_per_floor: int, duration_s: float
) -> None:
    """Simulate an office building into ``bdir`` unless one is there already.

    In a child process (`pfsurvey simulate`), as a nightly run finds its buildings on disk:
    simulating inside the driver process leaves it in a state that slows a LocalCluster's
    start by ~1 s (measured: 1.7-1.9 s against 0.6 s).
    """
    if (Path(bdir) / "building.toml").exists():
        return
    cmd = [sys.executable, "-m", "pfsurvey", "simulate", str(bdir), "--seed", str(seed)]
    cmd += ["--floors", str(floors), "--walks-per-floor", str(walks_per_floor)]
    cmd += ["--duration-s", str(duration_s), "--layout", "office"]
    subprocess.run(cmd, check=True, capture_output=True)
