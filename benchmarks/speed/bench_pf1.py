"""PF1 speed on a ~950-step walk, after JIT warm-up, one core.

    python benchmarks/speed/bench_pf1.py [--seed 1] [--duration 630] [--repeat 5]

Simulates one office walk (`pfsurvey.sim`, 100 Hz), detects its steps, then times the
filter (KLD sampling, wall crossing, ancestor tree) and each smoother separately, best and
median of ``--repeat`` runs (the machine is shared, so the best is the fairest figure).
Target (issue 4): filter + pruning <= 0.3 s; the paper quotes 3-5 s.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from benchmarks.common.timing import best_and_median
from pfsurvey.config import PF1Config, StepsConfig  # noqa: E402
from pfsurvey.filters.pf import run_filter  # noqa: E402
from pfsurvey.filters.smoothers import SMOOTHERS, smooth  # noqa: E402
from pfsurvey.filters.specs import filter_specs, smoother_params  # noqa: E402
from pfsurvey.floorplan.model import Floorplan  # noqa: E402
from pfsurvey.tasks.steps import steps_from_tables  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=630.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--ffbsm-cap",
        type=int,
        default=500,
        help="FFBSm particle cap for this benchmark (O(N^2) per step)",
    )
    ap.add_argument(
        "--parent-draw",
        choices=("multinomial", "stratified"),
        help="pf1.parent_draw for this run (default: the config's)",
    )
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass
    from benchmarks.accuracy.accuracy_pf1 import load_sim_walk, sim_walks, simulate

    with tempfile.TemporaryDirectory() as tmp:
        bdir = Path(tmp) / "b"
        simulate(bdir, args.seed, 1, args.duration, 100, start_heading="given")  # as from a compass
        wd, fpp = next(sim_walks(bdir))
        acc, gyr, meta, _ = load_sim_walk(wd)
        fp = Floorplan.from_geojson(fpp)
    st = steps_from_tables(
        acc, gyr, StepsConfig(), meta.start_x_m, meta.start_y_m, meta.start_heading_rad
    )
    cfg = PF1Config()
    if args.parent_draw:
        cfg = replace(cfg, parent_draw=args.parent_draw)
    specs = filter_specs(cfg, 0.75, meta.start_x_m, meta.start_y_m, meta.start_heading_rad)
    dth = st["dtheta_rad"].to_numpy()
    sp = replace(smoother_params(cfg), ffbsm_max_particles=args.ffbsm_cap)

    def filt():
        return run_filter(dth, fp, np.random.default_rng(0), **specs.kwargs())

    hist = filt()  # JIT warm-up
    print(
        f"# PF1 speed ({platform.node()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())},"
        f" one core, parent draw {cfg.parent_draw})\n"
    )
    print(
        f"walk: {len(st) - 1} steps, {len(fp.walls)} walls; mean particles "
        f"{hist.counts().mean():.0f} (min {hist.counts().min()}, max {hist.counts().max()}), "
        f"samples drawn {hist.n_drawn.sum()}\n"
    )
    print("| part | best s | median s |\n|---|---|---|")
    best, med = best_and_median(filt, args.repeat, warm=False)
    print(f"| filter (KLD, walls, ancestor tree) | {best:.3f} | {med:.3f} |")
    for name in SMOOTHERS:
        rep = args.repeat if name not in ("ffbsi", "ffbsm") else 1
        smooth(name, hist, sp, fp, np.random.default_rng(0))  # warm
        b, m = best_and_median(
            lambda: smooth(name, hist, sp, fp, np.random.default_rng(0)), rep, warm=False
        )
        note = f" (cap {args.ffbsm_cap})" if name == "ffbsm" else ""
        print(f"| smoother {name}{note} | {b:.3f} | {m:.3f} |")
    b, m = best_and_median(lambda: smooth("pruning", filt(), sp, fp), args.repeat)
    print(f"| **filter + pruning (PF1 as the pipeline runs it)** | **{b:.3f}** | {m:.3f} |")


if __name__ == "__main__":
    main()
