"""PF2 speed and peak memory on a ~950-step walk (one core), and the whole chain steps -> pf2.

    python benchmarks/speed/bench_pf2.py [--seed 1] [--duration 630] [--repeat 3] [--n-max 32866 16433]
        [--history full paths]

Simulates one office walk (`pfsurvey.sim`, 100 Hz) and runs the pipeline up to ``closures``
(sync scheduler, one core) to get its steps, straight-line steps and loop closures. Then:

* PF2 (`pfsurvey.tasks.pf2.run_pf2`: filter with the hook + pruning smoother), after JIT
  warm-up, best and median of ``--repeat`` runs, for each ``--n-max`` and each
  ``--history`` (``full``: every generation kept; ``paths``: the library and stage default, the
  living particles' genealogy only, as the pf2 stage runs it), with the process's CPU
  time in the kernel (page faults of the history's arrays);
* peak memory of one PF2 run in a fresh process (VmHWM of /proc/self/status; the same
  process's peak after imports, floorplan and tables is printed as the baseline);
* the chain steps -> pf1 -> straight -> closures -> pf2 as the pipeline runs it (sync
  scheduler, fresh artefact root, JIT caches warm): the stages' own elapsed_s from run.json,
  and the wall time of the whole run.

Targets (issue 5): PF2 <= 5 s on one core, peak <= 1.5 GB; chain <= 10 s. Paper: ~150 s.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from benchmarks.common.artefacts import (  # noqa: E402
    Role,
    chain_to,
    final_stage,
    read_role,
    role_records,
    stage_for,
)

CHAIN = chain_to(final_stage())  # steps, pf1, straight, closures, pf2
#: what PF2 reads beyond the steps: the straight runs and the loop closures
PF2_INPUTS = [stage_for(Role.CLOSURES), stage_for(Role.STRAIGHT)]


def _one_core():
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass


def _tables(art: Path, run: dict):
    def tab(role):
        return read_role(art, role_records(run["tasks"], role)[0], role)

    return tab(Role.DEAD_RECKONING), tab(Role.STRAIGHT), tab(Role.CLOSURES)


def _load(bdir: Path, art: Path):
    from pfsurvey.floorplan.model import Floorplan
    from pfsurvey.io.building import read_walk_toml

    run = json.loads((art / "run.json").read_text())
    steps, straight, clos = _tables(art, run)
    wd = next((bdir / "walks").iterdir())
    meta = read_walk_toml(wd / "walk.toml")
    fp = Floorplan.from_geojson(bdir / "floors" / meta.floor / "floorplan.geojson")
    return steps, straight, clos, meta, fp


def _pf2(steps, straight, clos, meta, fp, cfg, seed=1, history="full"):
    from pfsurvey.tasks.pf2 import run_pf2

    return run_pf2(
        steps,
        fp,
        cfg,
        np.random.default_rng(seed),
        straight=straight["straight"].to_numpy(),
        closures=clos,
        x0=meta.start_x_m,
        y0=meta.start_y_m,
        heading0=meta.start_heading_rad,
        history=history,
    )


def _vm_hwm_mb() -> float:
    """Peak RSS of this process image (VmHWM; unlike ru_maxrss, not inherited across exec)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def child(bdir: Path, art: Path, n_max: int, float32: bool) -> None:
    """One PF2 run; prints JSON with baseline and peak RSS (MB) and seconds."""
    from pfsurvey.config import PF2Config

    _one_core()
    steps, straight, clos, meta, fp = _load(bdir, art)
    cfg = replace(PF2Config(), n_max=n_max, store_float32=float32)
    fp.room_index(np.array([0.0]), np.array([0.0]))  # build the lazy rasters
    base = _vm_hwm_mb()
    t = time.perf_counter()
    r = _pf2(steps, straight, clos, meta, fp, cfg)
    dt = time.perf_counter() - t
    peak = _vm_hwm_mb()
    h = r.history
    print(
        json.dumps(
            {
                "base_mb": base,
                "peak_mb": peak,
                "s": dt,
                "particles": int(h.x.size),
                "mean_n": float(h.counts().mean()),
                "history_mb": sum(a.nbytes for a in (h.x, h.y, h.theta, h.w, h.parent)) / 2**20,
            }
        )
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=630.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n-max", type=int, nargs="*", default=[32866, 16433])
    ap.add_argument("--history", nargs="*", default=["full", "paths"], choices=["full", "paths"])
    ap.add_argument(
        "--resampling",
        nargs="*",
        default=["paper"],
        choices=["paper", "lineage"],
        help="pf2.resampling schemes of the speed table (side by side, same process)",
    )
    ap.add_argument(
        "--speed-only", action="store_true", help="only the speed table (no memory, no chain)"
    )
    ap.add_argument("--child", nargs=4, metavar=("BDIR", "ART", "NMAX", "F32"))
    args = ap.parse_args()
    if args.child:
        child(Path(args.child[0]), Path(args.child[1]), int(args.child[2]), args.child[3] == "1")
        return
    _one_core()
    from pfsurvey.config import PF2Config, load_config
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.sim import simulate_building

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bdir = tmp / "b"
        # the start heading given: a speed benchmark, the filter starts as from the compass
        # (a Gaussian of about 10 deg), not from a uniform heading
        simulate_building(
            bdir,
            seed=args.seed,
            floors=1,
            walks_per_floor=1,
            duration_s=args.duration,
            rate_hz=100,
            layout="office",
            start_heading="given",
        )
        art = tmp / "art"
        res = run_pipeline([bdir], art, scheduler="sync", stages=PF2_INPUTS)
        assert res.ok, res.failed
        steps, straight, clos, meta, fp = _load(bdir, art)
        print(
            f"# PF2 speed ({platform.node()}, "
            f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, one core, "
            f"load average {os.getloadavg()[0]:.1f})\n"
        )
        print(
            f"walk: {len(steps) - 1} steps, {int(straight['straight'].sum())} straight, "
            f"{len(clos)} closure rows on {clos['step'].nunique()} steps, "
            f"{len(fp.walls)} walls\n"
        )
        small = replace(PF2Config(), n_min=500, n_max=1000)
        _pf2(steps.iloc[:60], straight.iloc[:60], clos[clos["step"] < 60], meta, fp, small)
        print(
            "| n_max | resampling | history | mean particles | best s | median s | "
            "CPU s (median) | kernel CPU s (median) |\n|---|---|---|---|---|---|---|---|"
        )
        for res in args.resampling:  # warm the scheme's kernels
            _pf2(
                steps.iloc[:60],
                straight.iloc[:60],
                clos[clos["step"] < 60],
                meta,
                fp,
                replace(small, resampling=res),
            )
        for n_max in args.n_max:
            for hist in args.history:
                for res in args.resampling:
                    cfg = replace(PF2Config(), n_max=n_max, n_min=min(n_max, 16433), resampling=res)
                    times, cpu, sys_s, n = [], [], [], 0.0
                    for _ in range(args.repeat):
                        t, c, s0 = time.perf_counter(), time.process_time(), os.times().system
                        r = _pf2(steps, straight, clos, meta, fp, cfg, history=hist)
                        times.append(time.perf_counter() - t)
                        cpu.append(time.process_time() - c)
                        sys_s.append(os.times().system - s0)
                        n = float(r.history.counts().mean())
                        del r
                    print(
                        f"| {n_max} | {res} | {hist} | {n:.0f} | {min(times):.2f} | "
                        f"{np.median(times):.2f} | {np.median(cpu):.2f} | {np.median(sys_s):.2f} |",
                        flush=True,
                    )
        if args.speed_only:
            return
        print("\nPeak memory, one PF2 run in a fresh process:\n")
        print(
            "| n_max | history | peak after setup MB | peak MB | history MB | s |\n"
            "|---|---|---|---|---|---|"
        )
        for n_max in args.n_max:
            for f32 in (True, False):
                out = subprocess.run(
                    [
                        sys.executable,
                        __file__,
                        "--child",
                        str(bdir),
                        str(art),
                        str(n_max),
                        "1" if f32 else "0",
                    ],
                    capture_output=True,
                    text=True,
                    check=True,
                )
                d = json.loads(out.stdout.strip().splitlines()[-1])
                print(
                    f"| {n_max} | {'float32' if f32 else 'float64'} | {d['base_mb']:.0f} | "
                    f"{d['peak_mb']:.0f} | {d['history_mb']:.0f} | {d['s']:.2f} |"
                )
        print("\nChain steps -> pf2 through the pipeline (sync, fresh artefact root):\n")
        print(
            "| run | "
            + " | ".join(CHAIN)
            + " | sum s | run wall s |\n|---" * 1
            + "|---" * (len(CHAIN) + 2)
            + "|"
        )
        for i in range(args.repeat):
            art2 = tmp / f"chain{i}"
            t = time.perf_counter()
            res = run_pipeline(
                [bdir], art2, config=load_config(), scheduler="sync", stages=[final_stage()]
            )
            wall = time.perf_counter() - t
            assert res.ok, res.failed
            el = {r["stage"]: r["elapsed_s"] for r in res.records}
            print(
                f"| {i} | "
                + " | ".join(f"{el[s]:.2f}" for s in CHAIN)
                + f" | {sum(el[s] for s in CHAIN):.2f} | {wall:.2f} |"
            )


if __name__ == "__main__":
    main()
