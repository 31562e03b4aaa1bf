"""Scaling benchmarks of the batch pipeline (issue 7 targets).

    python benchmarks/speed/bench_scale.py speedup  [--walks 16] [--duration-s 600] [--repeat 2]
    python benchmarks/speed/bench_scale.py noop     [--walks 100] [--duration-s 120]
    python benchmarks/speed/bench_scale.py overhead [--walks 100] [--duration-s 120]

``speedup``: simulates a building with ``--walks`` walks (2 floors) and runs the whole
pipeline cold with a LocalCluster of 1 worker and of 2 workers (fresh artefact roots),
alternately for ``--repeat`` rounds (best walls compared),
printing wall times, the speed-up, and the scheduler overhead: wall time minus the sum of
the tasks' own elapsed times divided by the workers, as a share of that work.

``overhead``: one cold run of a ``--walks`` (default 100) walk building on a 2-worker
LocalCluster: wall time against the sum of the tasks' own elapsed times.

``noop``: simulates a building of ``--walks`` walks (4 floors), runs it once, then times
a rerun with nothing changed, both as a library call and as the ``pfsurvey run`` command
(Python start-up included).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common.timing import header, simulate_office
from pfsurvey.pipeline.graph import run_pipeline


def _work_and_overhead(wall: float, res, workers: int) -> tuple[float, float]:
    """Sum of the tasks' own elapsed times (s), and the scheduler overhead
    (wall - work / workers) / (work / workers)."""
    work = sum(r["elapsed_s"] for r in res.records)
    return work, (wall - work / workers) / (work / workers)


def speedup(walks: int, duration_s: float, seed: int, repeat: int = 2) -> None:
    header(
        f"speed-up: {walks} simulated walks of {duration_s:.0f} s, all stages, "
        f"1 and 2 workers alternately, {repeat} rounds"
    )
    tmp = Path(tempfile.mkdtemp(prefix="pfs-bench-scale-"))
    try:
        simulate_office(tmp / "B", seed, 2, walks // 2, duration_s)
        # warm numba's on-disk cache so neither run pays JIT compilation
        run_pipeline([tmp / "B"], tmp / "warm", scheduler="processes", workers=2)
        walls: dict[int, list[float]] = {1: [], 2: []}
        # alternate 1 and 2 workers, so that the shared box's load drifts hit both alike
        for i in range(repeat):
            for w in (1, 2):
                art = tmp / f"A{w}-{i}"
                t0 = time.perf_counter()
                res = run_pipeline([tmp / "B"], art, scheduler="distributed", workers=w)
                walls[w].append(time.perf_counter() - t0)
                work, over = _work_and_overhead(walls[w][-1], res, w)
                print(
                    f"- round {i + 1}, {w} worker(s): wall {walls[w][-1]:.1f} s, task work "
                    f"{work:.1f} s, {res.counts}, scheduler overhead {over:.1%} of the work "
                    f"per worker"
                )
                shutil.rmtree(art, ignore_errors=True)
        per_round = [a / b for a, b in zip(walls[1], walls[2])]
        print(
            f"- speed-up 2 vs 1 workers: best {min(walls[1]) / min(walls[2]):.2f}x "
            f"(best walls {min(walls[1]):.1f} / {min(walls[2]):.1f} s); per round "
            + ", ".join(f"{r:.2f}x" for r in per_round)
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def overhead(walks: int, duration_s: float, seed: int, workers: int = 2) -> None:
    header(f"scheduler overhead: {walks} simulated walks of {duration_s:.0f} s, {workers} workers")
    tmp = Path(tempfile.mkdtemp(prefix="pfs-bench-over-"))
    try:
        simulate_office(tmp / "B", seed, 4, walks // 4, duration_s)
        t0 = time.perf_counter()
        res = run_pipeline([tmp / "B"], tmp / "A", scheduler="distributed", workers=workers)
        wall = time.perf_counter() - t0
        work, over = _work_and_overhead(wall, res, workers)
        print(
            f"- wall {wall:.1f} s, task work {work:.1f} s over {len(res.records)} tasks "
            f"{res.counts}; overhead (wall - work/{workers}) / (work/{workers}) = {over:.1%}"
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def noop(walks: int, duration_s: float, seed: int) -> None:
    header(f"no-op rerun: {walks} simulated walks of {duration_s:.0f} s")
    tmp = Path(tempfile.mkdtemp(prefix="pfs-bench-noop-"))
    try:
        simulate_office(tmp / "B", seed, 4, walks // 4, duration_s)
        t0 = time.perf_counter()
        res = run_pipeline([tmp / "B"], tmp / "A", scheduler="processes", workers=2)
        print(
            f"- cold run: {len(res.records)} tasks {res.counts} in {time.perf_counter() - t0:.1f} s"
        )
        for i in range(2):
            t0 = time.perf_counter()
            res = run_pipeline([tmp / "B"], tmp / "A", scheduler="processes", workers=2)
            assert set(res.counts) == {"cached"}, res.counts
            print(
                f"- no-op rerun {i + 1}, library call: {len(res.records)} tasks cached in "
                f"{time.perf_counter() - t0:.2f} s"
            )
        for i in range(2):
            t0 = time.perf_counter()
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "pfsurvey",
                    "run",
                    str(tmp / "B"),
                    "--out",
                    str(tmp / "A"),
                    "-q",
                ],
                check=True,
                capture_output=True,
            )
            doc = json.loads((tmp / "A" / "run.json").read_text())
            print(
                f"- no-op rerun {i + 1}, `pfsurvey run B --out A`: {doc['counts']} in "
                f"{time.perf_counter() - t0:.2f} s wall (start-up included)"
            )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["speedup", "noop", "overhead"])
    ap.add_argument("--walks", type=int, default=None)
    ap.add_argument("--duration-s", type=float, default=None)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=2, help="speedup: rounds of 1 + 2 workers")
    a = ap.parse_args()
    if a.what == "speedup":
        speedup(a.walks or 16, a.duration_s or 600.0, a.seed, a.repeat)
    elif a.what == "overhead":
        overhead(a.walks or 100, a.duration_s or 120.0, a.seed)
    else:
        noop(a.walks or 100, a.duration_s or 120.0, a.seed)


if __name__ == "__main__":
    main()
