"""Step detection and PDR speed on a 10-minute log (100 Hz and 50 Hz), and step-count error.

    python benchmarks/speed/bench_steps.py [--seed 1] [--duration 600] [--repeat 7]

Target (issue 4): step detection <= 0.1 s for a 10-minute log.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

from benchmarks.common.timing import best_and_median
from pfsurvey.config import StepsConfig
from pfsurvey.steps.detection import detect_steps
from pfsurvey.tasks.steps import steps_from_tables


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass
    from benchmarks.accuracy.accuracy_pf1 import load_sim_walk, sim_walks, simulate

    print(
        f"# Step detection speed ({platform.node()}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, one core)\n"
    )
    print(
        "| rate | samples | steps (true) | detect best s | detect median s | "
        "steps+PDR best s |\n|---|---|---|---|---|---|"
    )
    cfg = StepsConfig()
    for rate in (100, 50):
        with tempfile.TemporaryDirectory() as tmp:
            bdir = Path(tmp) / "b"
            simulate(bdir, args.seed, 1, args.duration, rate)
            wd, _ = next(sim_walks(bdir))
            acc, gyr, meta, _ = load_sim_walk(wd)
        t = acc["t_ms"].to_numpy()
        a = acc[["x", "y", "z"]].to_numpy(float)
        n = detect_steps(t, a).size
        b, m = best_and_median(lambda: detect_steps(t, a), args.repeat)
        b2, _ = best_and_median(lambda: steps_from_tables(acc, gyr, cfg), args.repeat)
        print(
            f"| {rate} Hz | {t.size} | {n} ({meta.extra.get('true_steps')}) | {b:.4f} | "
            f"{m:.4f} | {b2:.4f} |"
        )


if __name__ == "__main__":
    main()
