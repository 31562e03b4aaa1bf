"""Where the pf1 and pf2 stages spend their time beyond the filter (issue 16).

    python benchmarks/speed/profile_stage_split.py [--duration-s 600] [--work DIR] [--stages pf1 pf2]

Simulates one office floor with one walk of ``--duration-s`` (kept under ``--work``), runs
the whole pipeline once with ``--scheduler sync`` in this process (so that the imports and
numba kernels are warm and the upstream artefacts cached), then reruns each stage alone
(``force``) under cProfile and splits the task's time (run_task, as run.json's elapsed_s)
into: the particle filter (`run_filter`), the chosen smoother, the baselines (pf1) or the
ablations (pf2), building the output tables, reading the inputs (``ctx.read``, the walk's
metadata and floorplan), writing the outputs (the store's ``put``) and the rest. Defaults
unchanged: pf1's default baselines and pf2's default (empty) ablations.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common.artefacts import filter_stages

#: part -> (function patterns, caller file or None): a part counts only the calls made
#: from that file (the stage's own module), so that the smoother and the tables that the
#: baselines run inside are counted with the baselines
PARTS = {
    "filter (run_filter)": ([r"filters/run.py:\d+\(run_filter\)"], None),
    "smoother": ([r"filters/smoothers.py:\d+\(smooth\)"], "tasks/"),
    "baselines / ablations": ([r"filters/tables.py:\d+\(baselines_table\)"], None),
    "tables": (
        [r"filters/tables.py:\d+\((track_table|cloud_table|method_table|empty_method_table)\)"],
        "tasks/",
    ),
    "read inputs": ([r"pipeline/context.py:\d+\((read|walk_meta|has)\)"], None),
    "floorplan": ([r"pipeline/context.py:\d+\(floorplan\)"], None),
    "write outputs": ([r"pipeline/store.py:\d+\(put\)"], None),
}


def _cum(stats: pstats.Stats, patterns: list[str], caller: str | None = None) -> float:
    """Cumulative seconds of the functions matching ``patterns``; with ``caller``
    (``"file"`` or ``"file:function"``), only of their calls from there."""
    import re

    tot = 0.0
    for (fn, line, name), (_cc, _nc, _tt, ct, callers) in stats.stats.items():  # type: ignore[attr-defined]
        if not any(re.search(p, f"{fn}:{line}({name})") for p in patterns):
            continue
        if caller is None:
            tot += ct
            continue
        cfile, _, cfunc = caller.partition(":")
        for (c_fn, _cl, c_name), v in callers.items():
            if cfile in c_fn and (not cfunc or c_name == cfunc):
                tot += v[3]
    return tot


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration-s", type=float, default=600)
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--stages", nargs="+", default=filter_stages())
    args = ap.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="pfs-split-"))
    bdir, art = work / "B", work / "A"
    if not (bdir / "building.toml").exists():
        cmd = [sys.executable, "-m", "pfsurvey", "simulate", str(bdir), "--seed", "1"]
        cmd += ["--floors", "1", "--walks-per-floor", "1", "--duration-s", str(args.duration_s)]
        subprocess.run(cmd + ["--layout", "office"], check=True, capture_output=True)
    from pfsurvey.pipeline.graph import run_pipeline

    run_pipeline([bdir], art, scheduler="sync")  # warm: imports, kernels, upstream cached
    print(f"# pf1 / pf2 time split, one {args.duration_s / 60:g}-minute walk, sync, warm")
    print(f"\n{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load {os.getloadavg()}\n")
    print("| stage | task s | " + " | ".join(PARTS) + " | rest |")
    print("|---|---|" + "---|" * (len(PARTS) + 1))
    for stage in args.stages:
        run_pipeline([bdir], art, scheduler="sync", stages=[stage], force=[stage])  # warm
        prof = cProfile.Profile()
        prof.enable()
        run_pipeline([bdir], art, scheduler="sync", stages=[stage], force=[stage])
        prof.disable()
        st = pstats.Stats(prof)
        task = _cum(st, [r"pipeline/runner.py:\d+\(run_task\)"])
        parts = {k: _cum(st, pats, caller) for k, (pats, caller) in PARTS.items()}
        rest = task - sum(parts.values())
        cells = " | ".join(f"{v:.2f} ({100 * v / task:.0f}%)" for v in parts.values())
        print(f"| {stage} | {task:.2f} | {cells} | {rest:.2f} ({100 * rest / task:.0f}%) |")


if __name__ == "__main__":
    main()
