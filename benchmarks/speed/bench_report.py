"""Time `pfsurvey report` on an artefact root and measure what it writes.

    python benchmarks/speed/bench_report.py ART [--workers 2] [--repeat 1] [--reuse]

Runs the report command's library function (`pfsurvey.report.write_report`) ``repeat``
times in a fresh interpreter each (imports included, as `pfsurvey report ART` pays them),
each drawing every figure (``--redraw``; with ``--reuse`` unchanged figures are
linked from the previous report), and prints wall-clock seconds, CPU seconds of the process
and its workers, pages, PNGs and
the report's size in MB, with the machine's load average before each run.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("art", type=Path)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument(
        "--reuse",
        action="store_true",
        help="let the report reuse unchanged figures (default: --redraw, a cold render)",
    )
    a = ap.parse_args(argv)
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join(
            [str(REPO)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
        ),
    )
    print("| run | load avg (1 min) | wall s | CPU s (all processes) | pages | PNGs | MB |")
    print("|---|---|---|---|---|---|---|")
    for i in range(a.repeat):
        load = os.getloadavg()[0]
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        cmd = [
            sys.executable,
            "-m",
            "pfsurvey",
            "report",
            str(a.art),
            "--workers",
            str(a.workers),
            "--quiet",
        ] + ([] if a.reuse else ["--redraw"])
        subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        rep = a.art / "report"
        files = [p for p in rep.rglob("*") if p.is_file()]
        mb = sum(p.stat().st_size for p in files) / 1e6
        print(
            f"| {i + 1} | {load:.1f} | {wall:.1f} | {cpu:.1f} | "
            f"{sum(p.suffix == '.html' for p in files)} | {sum(p.suffix == '.png' for p in files)} "
            f"| {mb:.1f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
