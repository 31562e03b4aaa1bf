"""A stage's CPU time with and without dask's MALLOC_TRIM_THRESHOLD_ (issue 25, item 4).

    python benchmarks/speed/bench_malloc_env.py [--work DIR] [--stages S ...]
        [--reps 5] [--rounds 2] [--duration-s 600]

Dask's nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``
(``distributed.nanny.pre-spawn-environ``). Setting it turns off glibc's dynamic mmap
threshold, which then stays at 128 KiB, so every array above that is a fresh ``mmap`` that
is page-faulted in and unmapped again. Until issue 25 ``run``'s own cluster put it into its
forkserver's environment, so every worker ran that way
(`pfsurvey.compute.forkserver.worker_pre_spawn_environ`).

Simulates one 10-minute office walk (``--duration-s``; kept under ``--work``), runs the
pipeline up to ``--stages`` once (default: dead reckoning and the filters, the steps
stage, PF1 and PF2 as the registry names them), then, per round, one child process per variant (glibc's
defaults; ``MALLOC_TRIM_THRESHOLD_=65536``), the variants alternating, each rerunning every
stage ``--reps`` times (``force``, ``sync``, in one warm process). Prints per stage and
variant the median and best of the tasks' ``cpu_s`` (run.json) over all rounds, and the
ratio of the medians.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

#: variant name -> the child's extra environment (None: the variable removed)
VARIANTS: dict[str, dict[str, str | None]] = {
    "glibc defaults": {"MALLOC_TRIM_THRESHOLD_": None},
    "MALLOC_TRIM_THRESHOLD_=65536": {"MALLOC_TRIM_THRESHOLD_": "65536"},
}


def _child(bdir: Path, art: Path, stages: list[str], reps: int) -> None:
    """Rerun each stage ``reps`` times; prints {stage: [cpu_s, ...]} as JSON."""
    from pfsurvey.pipeline.graph import run_pipeline

    out: dict[str, list[float]] = {}
    for st in stages:
        for _ in range(reps + 1):  # the first run loads what the stage needs: untimed
            res = run_pipeline([bdir], art, scheduler="sync", stages=[st], force=[st])
            recs = [r for r in res.records if r["stage"] == st and r["status"] == "ok"]
            out.setdefault(st, []).append(float(recs[0]["cpu_s"]))
        out[st] = out[st][1:]
    print(json.dumps(out))


def _run(env_extra: dict[str, str | None], bdir: Path, art: Path, stages, reps) -> dict:
    env = dict(os.environ)
    for k, v in env_extra.items():
        if v is None:
            env.pop(k, None)
        else:
            env[k] = v
    cmd = [sys.executable, __file__, "--child", str(bdir), str(art), str(reps), *stages]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        bdir, art, reps, *stages = sys.argv[2:]
        _child(Path(bdir), Path(art), stages, int(reps))
        return
    from benchmarks.common.artefacts import Role, filter_stages, stage_for
    from benchmarks.common.timing import header, simulate_office

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument(
        "--stages", nargs="+", default=[stage_for(Role.DEAD_RECKONING), *filter_stages()]
    )
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--duration-s", type=float, default=600.0)
    args = ap.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="pfs-malloc-env-"))
    bdir, art = work / "B", work / "A"
    simulate_office(bdir, 1, 1, 1, args.duration_s)
    from pfsurvey.pipeline.graph import run_pipeline

    run_pipeline([bdir], art, scheduler="sync", stages=list(args.stages))
    header(
        f"CPU seconds per task with and without MALLOC_TRIM_THRESHOLD_: one simulated walk "
        f"of {args.duration_s:.0f} s, {args.reps} reruns a process, {args.rounds} rounds"
    )
    cpu: dict[str, dict[str, list[float]]] = {v: {} for v in VARIANTS}
    loads = []
    for _ in range(args.rounds):
        for name, env in VARIANTS.items():
            loads.append(os.getloadavg()[0])
            for st, v in _run(env, bdir, art, args.stages, args.reps).items():
                cpu[name].setdefault(st, []).extend(v)
    print(f"load average before each child: {', '.join(f'{x:.1f}' for x in loads)}\n")
    names = list(VARIANTS)
    print("| stage | " + " | ".join(f"{n}: median / best cpu s" for n in names) + " | ratio |")
    print("|---|" + "---|" * (len(names) + 1))
    for st in args.stages:
        med = [statistics.median(cpu[n][st]) for n in names]
        cells = [f"{m:.4f} / {min(cpu[n][st]):.4f}" for m, n in zip(med, names, strict=True)]
        print(f"| {st} | " + " | ".join(cells) + f" | {med[1] / med[0]:.2f}x |")


if __name__ == "__main__":
    main()
