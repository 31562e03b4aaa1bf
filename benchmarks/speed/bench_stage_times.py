"""Per-stage times of a whole pipeline run, as `pfsurvey run` runs it (issue 25, item 4).

    python benchmarks/speed/bench_stage_times.py [--walks 6] [--duration-s 600] [--workers 2]
        [--rounds 2] [--work DIR] [--tree PATH ...] [--stages S ...] [--no-warm]

Simulates an office building of ``--walks`` walks of ``--duration-s`` (2 floors, seed 1;
kept under ``--work``), then runs the whole pipeline on it with the default scheduler
(a LocalCluster of ``--workers`` workers) into a fresh artefact root, ``--rounds`` times,
and prints, per stage, the median over the walks of the tasks' own ``elapsed_s`` (wall)
and ``cpu_s`` (the worker's CPU seconds during the task, run.json) over all rounds.

``--tree`` compares source trees side by side: each round runs every tree once, in turn
(interleaved, so that the shared box's load drifts hit them alike), each in a child
process with ``PYTHONPATH`` set to the tree; every tree first gets one untimed run (its
numba cache; ``--no-warm`` skips it where the caches are known to be warm). Without
``--tree`` the imported pfsurvey runs. ``--stages`` runs only those stages and their
upstream. A tree without ``cpu_s`` in its records shows "-" there.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _child(bdir: Path, art: Path, workers: int, stages: list[str] | None) -> None:
    """One pipeline run; prints its task records as JSON on the last line."""
    from pfsurvey.pipeline.graph import run_pipeline

    t0 = time.perf_counter()
    res = run_pipeline([bdir], art, scheduler="distributed", workers=workers, stages=stages)
    wall = time.perf_counter() - t0
    keep = ("stage", "walk", "status", "elapsed_s", "cpu_s")
    recs = [{k: r.get(k) for k in keep} for r in res.records]
    print(json.dumps({"wall_s": wall, "records": recs}))


def _run(tree: Path | None, bdir: Path, art: Path, workers: int, stages: list[str] | None) -> dict:
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)  # the child imports pfsurvey only: any tree, old or new
    cmd = [sys.executable, __file__, "--child", str(bdir), str(art), "--workers", str(workers)]
    cmd += ["--stages", *stages] if stages else []
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _medians(runs: list[dict]) -> dict[str, tuple[float, float | None, int]]:
    """stage -> (median elapsed_s, median cpu_s or None, tasks) over the ok tasks."""
    by: dict[str, list[dict]] = {}
    for run in runs:
        for r in run["records"]:
            if r["status"] == "ok":
                by.setdefault(r["stage"], []).append(r)
    out = {}
    for stage, rs in by.items():
        cpu = [r["cpu_s"] for r in rs if r.get("cpu_s") is not None]
        out[stage] = (
            statistics.median(r["elapsed_s"] for r in rs),
            statistics.median(cpu) if len(cpu) == len(rs) else None,
            len(rs),
        )
    return out


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        ap = argparse.ArgumentParser()
        ap.add_argument("--child", nargs=2, type=Path)
        ap.add_argument("--workers", type=int, default=2)
        ap.add_argument("--stages", nargs="+", default=None)
        a = ap.parse_args()
        _child(a.child[0], a.child[1], a.workers, a.stages)
        return
    from benchmarks.common.timing import header, simulate_office  # not in a child: old trees

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--walks", type=int, default=6)
    ap.add_argument("--duration-s", type=float, default=600.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--tree", type=Path, nargs="+", default=None)
    ap.add_argument("--stages", nargs="+", default=None)
    ap.add_argument("--no-warm", action="store_true")
    args = ap.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="pfs-stage-times-"))
    bdir = work / "B"
    simulate_office(bdir, 1, 2, max(1, args.walks // 2), args.duration_s)
    trees: list[Path | None] = list(args.tree) if args.tree else [None]
    names = [str(t) if t is not None else "imported pfsurvey" for t in trees]
    what = "stages " + " ".join(args.stages) if args.stages else "whole pipeline"
    header(
        f"stage times: {args.walks} simulated walks of {args.duration_s:.0f} s, {what}, "
        f"distributed, {args.workers} workers, {args.rounds} rounds"
    )
    for i, t in enumerate(trees if not args.no_warm else []):  # untimed: numba caches
        _run(t, bdir, work / f"warm{i}", args.workers, args.stages)
    runs: list[list[dict]] = [[] for _ in trees]
    loads = []
    for k in range(args.rounds):
        for i, t in enumerate(trees):
            loads.append(os.getloadavg()[0])
            art = work / f"A{i}-{k}"
            shutil.rmtree(art, ignore_errors=True)  # a fresh artefact root each run
            runs[i].append(_run(t, bdir, art, args.workers, args.stages))
    print(f"load average before each run: {', '.join(f'{x:.1f}' for x in loads)}\n")
    med = [_medians(r) for r in runs]
    stages = list(dict.fromkeys(s for m in med for s in m))
    print("| stage | " + " | ".join(f"{n}: elapsed / cpu s (tasks)" for n in names) + " |")
    print("|---|" + "---|" * len(trees))
    for s in stages:
        cells = []
        for m in med:
            if s not in m:
                cells.append("-")
                continue
            e, c, n = m[s]
            cells.append(f"{e:.3f} / {'-' if c is None else f'{c:.3f}'} ({n})")
        print(f"| {s} | " + " | ".join(cells) + " |")
    walls = [statistics.median(r["wall_s"] for r in rr) for rr in runs]
    print("| run wall (median) | " + " | ".join(f"{w:.1f}" for w in walls) + " |")


if __name__ == "__main__":
    main()
