"""First-task cost of a worker in a real 2-worker run (issue 16: import overhead).

    python benchmarks/speed/bench_first_task.py [--walks 4] [--duration-s 120] [--repeat 3]
                                          [--work DIR] [--modes cold,warm]

Simulates one office floor with ``--walks`` short walks once (kept under ``--work``), then
runs ``pfsurvey run B --out A --scheduler distributed --workers 2`` ``--repeat`` times per
mode, each into a fresh artefact root, the modes alternating (cold, warm, cold, warm, ...)
so that the shared box's load hits both alike:

- ``warm``: as shipped; the forkserver imports the stage modules and loads the cached numba
  kernels before it forks the workers (`pfsurvey.pipeline.warm`);
- ``cold``: ``PFSURVEY_NO_WARM=1``, the forkserver imports only what it did before, so each
  worker pays the stages' imports and kernel loads in its tasks (the old behaviour).

Per run it prints, from run.json (tasks carry their worker's pid): each worker's first task
against the median of that stage's later tasks, the excess of every stage's first task in a
worker over that stage's median elsewhere, summed per worker (the import overhead the
worker paid), the cluster start (which now holds the forkserver's warm-up) and the wall.
Finally the cost of `warm` itself in a fresh process (imports and kernel loads, seconds).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common.timing import simulate_office


def _run(bdir: Path, art: Path, mode: str) -> tuple[float, dict]:
    env = dict(os.environ)
    env.pop("PFSURVEY_NO_WARM", None)
    if mode == "cold":
        env["PFSURVEY_NO_WARM"] = "1"
    cmd = [sys.executable, "-m", "pfsurvey", "run", str(bdir), "--out", str(art)]
    cmd += ["--scheduler", "distributed", "--workers", "2"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    wall = time.perf_counter() - t0
    return wall, json.loads((art / "run.json").read_text())


def first_task_stats(run: dict) -> dict:
    """Per worker pid: its first task (stage, elapsed, that stage's median over the other
    tasks) and the summed excess of its first task of each stage over that stage's median
    over the other workers' tasks (or its own later ones)."""
    tasks = sorted((t for t in run["tasks"] if t.get("pid")), key=lambda t: t["started"])
    by_stage: dict[str, list[dict]] = {}
    for t in tasks:
        by_stage.setdefault(t["stage"], []).append(t)
    out: dict = {}
    for pid in sorted({t["pid"] for t in tasks}):
        mine = [t for t in tasks if t["pid"] == pid]
        seen: set[str] = set()
        excess = 0.0
        for t in mine:
            if t["stage"] in seen:
                continue
            seen.add(t["stage"])
            others = [o["elapsed_s"] for o in by_stage[t["stage"]] if o is not t]
            if others:
                excess += max(0.0, t["elapsed_s"] - statistics.median(others))
        first = mine[0]
        later = [o["elapsed_s"] for o in by_stage[first["stage"]] if o is not first]
        out[pid] = {
            "first_stage": first["stage"],
            "first_s": first["elapsed_s"],
            "later_median_s": statistics.median(later) if later else float("nan"),
            "excess_s": excess,
        }
    return out


def _warm_cost() -> dict:
    code = (
        "import time, json; t = time.perf_counter(); import distributed, numpy, pandas, "
        "pyarrow, pfsurvey.pipeline.graph; base = time.perf_counter() - t; "
        "from pfsurvey.pipeline.warm import warm; w = warm(); w['preload_before_s'] = base; "
        "print(json.dumps(w))"
    )
    p = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--walks", type=int, default=4)
    ap.add_argument("--duration-s", type=float, default=120)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--modes", default="cold,warm")
    args = ap.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="pfs-bench-first-"))
    bdir = work / "B"
    simulate_office(bdir, 1, 1, args.walks, args.duration_s)
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    print(f"# First task per worker ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})\n")
    print(f"{args.walks} walks x {args.duration_s:g} s, 1 floor, 2 workers; load {os.getloadavg()}")
    print(
        "\n| run | mode | worker | first task | first s | later median s | first-of-stage "
        "excess s | cluster start s | wall s |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    summary: dict[str, dict[str, list[float]]] = {m: {"excess": [], "wall": []} for m in modes}
    for i in range(args.repeat):
        for mode in modes:
            art = work / f"A_{mode}_{i}_{os.getpid()}"
            wall, run = _run(bdir, art, mode)
            cs = run.get("phases_s", {}).get("cluster_start_s", float("nan"))
            for pid, st in first_task_stats(run).items():
                print(
                    f"| {i + 1} | {mode} | {pid} | {st['first_stage']} | {st['first_s']:.2f} "
                    f"| {st['later_median_s']:.2f} | {st['excess_s']:.2f} | {cs:.2f} "
                    f"| {wall:.1f} |"
                )
                summary[mode]["excess"].append(st["excess_s"])
            summary[mode]["wall"].append(wall)
    print("\n| mode | first-of-stage excess per worker, median s | wall median s |")
    print("|---|---|---|")
    for mode in modes:
        ex, wl = summary[mode]["excess"], summary[mode]["wall"]
        print(f"| {mode} | {statistics.median(ex):.2f} | {statistics.median(wl):.1f} |")
    print(f"\nwarm() in a fresh process: {_warm_cost()}; load {os.getloadavg()}")


if __name__ == "__main__":
    main()
