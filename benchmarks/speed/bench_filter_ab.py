"""PF1 and PF2 filter seconds of two source trees, alternating, on one core (issue 16).

    python benchmarks/speed/bench_filter_ab.py TREE_A TREE_B [--rounds 3] [--repeat 2] [--core 1]

Each round runs, for each tree in turn, a fresh process with ``PYTHONPATH=TREE`` pinned to
``--core``: it loads the simulated walk of `profile_filter.py` (``--work``, built on first
use), warms the JIT caches, then times ``--repeat`` calls of `run_filter` for PF1 (default
config) and PF2 (default config, ``--n-max`` particles) and prints the best. The table
gives each tree's best and median over rounds, and the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def child(work: Path, repeat: int, n_max: int) -> None:
    from benchmarks.speed.profile_filter import _filters, _setup

    steps, straight, clos, meta, fp = _setup(work)
    runs = _filters(steps, straight, clos, meta, fp, [n_max])
    out = {}
    for name, go in runs.items():
        go()
        ts, cs = [], []
        for _ in range(repeat):
            t, c = time.perf_counter(), time.process_time()
            go()
            ts.append(time.perf_counter() - t)
            cs.append(time.process_time() - c)
        out[name.split()[0]] = min(ts)
        out[name.split()[0] + "_cpu"] = min(cs)
    print(json.dumps(out))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("trees", nargs="*", type=Path)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--core", type=int, default=1)
    ap.add_argument("--n-max", type=int, default=32866)
    ap.add_argument("--work", type=Path, default=Path("/tmp/pfs-profile-filter"))
    ap.add_argument("--child", action="store_true")
    args = ap.parse_args()
    if args.child:
        child(args.work, args.repeat, args.n_max)
        return
    res: dict[str, list[dict]] = {str(t): [] for t in args.trees}
    loads = []
    for _ in range(args.rounds):
        for tree in args.trees:
            # the tree's pfsurvey first, then this checkout's benchmarks package
            env = dict(os.environ, PYTHONPATH=f"{tree}{os.pathsep}{REPO}", NUMBA_NUM_THREADS="1")
            cmd = ["taskset", "-c", str(args.core), sys.executable, __file__, "--child"]
            cmd += ["--repeat", str(args.repeat), "--n-max", str(args.n_max)]
            cmd += ["--work", str(args.work)]
            p = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            res[str(tree)].append(json.loads(p.stdout.strip().splitlines()[-1]))
            loads.append(os.getloadavg()[0])
    print(
        f"# filter seconds, best of {args.repeat} per process, {args.rounds} alternating rounds, "
        f"core {args.core}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load "
        f"{min(loads):.1f}-{max(loads):.1f}\n"
    )
    print(
        "| tree | pf1 best s | pf1 median s | pf1 CPU best s | pf2 best s | pf2 median s "
        "| pf2 CPU best s |\n|---|---|---|---|---|---|---|"
    )
    for tree, rows in res.items():
        cells = []
        for f in ("PF1", "PF2"):  # the filters as `profile_filter._filters` names them
            v = [r[f] for r in rows]
            cpu = min(r[f + "_cpu"] for r in rows)
            cells.append(f"{min(v):.3f} | {statistics.median(v):.3f} | {cpu:.3f}")
        print(f"| {tree} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
