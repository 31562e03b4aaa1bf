"""Time import + the ingest stage of a whole ILC20 floor, then no-op reruns.

    python benchmarks/speed/bench_ingest.py [FLOOR_DIR] [--scheduler processes] [--workers 2]
                                      [--all-stages]

Imports FLOOR_DIR (default $PFSURVEY_ILC20/site1/F1) into a temp building, runs the
``ingest`` stage (or, with ``--all-stages``, the whole pipeline) cold into a fresh artefact
root, then twice again with nothing changed (every task must come back cached). The
no-op figure includes planning (hashing raw inputs through the stat cache), cache lookups
and publishing checks, but not the Python start-up of the CLI; ``pfsurvey run`` wall
time is printed separately by timing the real command.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common.artefacts import Role, stage_for
from benchmarks.common.data import default_floor, floor_dir
from pfsurvey.io.ilc import import_ilc
from pfsurvey.pipeline.graph import run_pipeline

REPO = Path(__file__).resolve().parents[2]
DEFAULT = default_floor()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("floor", nargs="?", type=Path, default=DEFAULT)
    ap.add_argument("--scheduler", default="processes")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--all-stages", action="store_true")
    args = ap.parse_args()
    args.floor = floor_dir(args.floor)
    ingest = stage_for(Role.WALK_META)
    stages = None if args.all_stages else [ingest]
    print(
        f"# import + ingest benchmark\n\n{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{platform.node()}, {os.cpu_count()} cores, python {platform.python_version()}\n"
    )
    tmp = Path(tempfile.mkdtemp(prefix="pfs-bench-ingest-"))
    try:
        t0 = time.perf_counter()
        rep = import_ilc(args.floor, tmp / "B", workers=args.workers)
        t_imp = time.perf_counter() - t0
        print(
            f"import-ilc {args.floor.parent.name}/{args.floor.name}: {len(rep.imported)} walks, "
            f"{len(rep.failed)} failed, {t_imp:.2f} s"
        )
        t0 = time.perf_counter()
        res = run_pipeline(
            [tmp / "B"], tmp / "A", scheduler=args.scheduler, workers=args.workers, stages=stages
        )
        t_cold = time.perf_counter() - t0
        what = "all stages" if args.all_stages else ingest
        print(
            f"{what} cold ({args.scheduler}, {args.workers} workers): {len(res.records)} tasks, "
            f"{res.counts}, {t_cold:.2f} s"
        )
        for i in range(2):
            t0 = time.perf_counter()
            res = run_pipeline(
                [tmp / "B"],
                tmp / "A",
                scheduler=args.scheduler,
                workers=args.workers,
                stages=stages,
            )
            dt = time.perf_counter() - t0
            assert set(res.counts) == {"cached"}, res.counts
            print(
                f"no-op rerun {i + 1} (library call): {len(res.records)} tasks cached, {dt:.2f} s"
            )
        cmd = [
            sys.executable,
            "-m",
            "pfsurvey",
            "run" if args.all_stages else ingest,
            str(tmp / "B"),
            "--out",
            str(tmp / "A"),
            "-q",
        ]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        print(
            f"no-op rerun as a command (`pfsurvey {cmd[3]} B --out A`, incl. start-up): "
            f"{time.perf_counter() - t0:.2f} s"
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
