"""Accuracy of step detection, PDR and PF1 with each smoother (the paper's Figure 5 baselines).

    python benchmarks/accuracy/accuracy_pf1.py [--sim-seeds 1 2 3] [--walks 2] [--duration 600]
                                      [--ilc FLOOR_DIR] [--max-ilc 0]

Simulated walks (`pfsurvey.sim.simulate_building`, office layout, 100 Hz; one extra
building at 50 Hz): step-count error against the simulator's true steps, position error
against the dense truth at every step time (p50/p90 pooled over all steps of all walks),
and room accuracy (share of steps whose estimate lies in the true room). FFBSm runs with
its generations thinned to 300 particles here (500 on ILC20) to keep it affordable.

ILC20 site1/F1 (real walks): step count against waypoint path length / 0.75 m, position
error at the waypoints (interpolated at waypoint times). Only the first waypoint feeds
the filter (docs/contract.md), so PF1 starts with a uniform heading; PDR has no
heading at all then, and is reported with an oracle start heading (first to second
waypoint), as is a PF1 run given that heading.

Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from pfsurvey.config import PF1Config, StepsConfig
from pfsurvey.filters.pf import run_filter
from pfsurvey.filters.smoothers import SMOOTHERS, smooth
from pfsurvey.filters.specs import filter_specs, smoother_params
from pfsurvey.floorplan.model import Floorplan
from pfsurvey.io.building import read_sensor, read_truth, read_walk_toml
from pfsurvey.tasks.steps import steps_from_tables

METHODS = ["pdr"] + [f"pf1-{s}" for s in ("pruning", "none", "fl", "ffbsi", "ffbsm")]


#: the ILC20 floor when --ilc is not given: $PFSURVEY_ILC20/site1/F1
DEFAULT = (
    Path(os.environ["PFSURVEY_ILC20"]) / "site1" / "F1"
    if os.environ.get("PFSURVEY_ILC20")
    else None
)


def simulate(
    bdir: Path,
    seed: int,
    walks: int,
    duration: float,
    rate_hz: int = 100,
    start_heading: str = "withheld",
):
    from pfsurvey.sim import simulate_building

    return simulate_building(
        bdir,
        seed=seed,
        floors=1,
        walks_per_floor=walks,
        duration_s=duration,
        rate_hz=rate_hz,
        layout="office",
        start_heading=start_heading,
    )


def sim_walks(bdir: Path):
    """(walk dir, floorplan path) of every walk of a simulated building."""
    for wd in sorted((bdir / "walks").iterdir()):
        meta = read_walk_toml(wd / "walk.toml")
        yield wd, bdir / "floors" / meta.floor / "floorplan.geojson"


def load_sim_walk(wd: Path):
    acc = read_sensor(wd / "accel.parquet", "accel")
    gyr = read_sensor(wd / "gyro.parquet", "gyro")
    return acc, gyr, read_walk_toml(wd / "walk.toml"), read_truth(wd / "truth.parquet")


def run_methods(
    steps: pd.DataFrame,
    fp,
    cfg: PF1Config,
    seed: int,
    x0,
    y0,
    h0,
    smoothers=("pruning", "none", "fl", "ffbsi", "ffbsm"),
    ffbsm_cap: int = 2000,
):
    """{method: (x, y)} and timings for PF1 (one filter run) with each smoother."""
    specs = filter_specs(cfg, StepsConfig().step_length_m, x0, y0, h0)
    sp = replace(smoother_params(cfg), ffbsm_max_particles=ffbsm_cap)
    t = time.perf_counter()
    hist = run_filter(
        steps["dtheta_rad"].to_numpy(), fp, np.random.default_rng(seed), **specs.kwargs()
    )
    times = {"filter": time.perf_counter() - t}
    out = {}
    for name in smoothers:
        t = time.perf_counter()
        tr = smooth(name, hist, sp, fp, np.random.default_rng(seed + 1))
        times[name] = time.perf_counter() - t
        out[f"pf1-{name}"] = (tr.x, tr.y)
    return out, times, hist


def pct(e: list[np.ndarray]) -> tuple[float, float]:
    a = np.concatenate(e) if e else np.zeros(0)
    return (float(np.percentile(a, 50)), float(np.percentile(a, 90))) if a.size else (math.nan,) * 2


def bench_sim(seeds, walks, duration, rates=(100,)):
    errs = {m: [] for m in METHODS}
    rooms = {m: [] for m in METHODS}
    counts, times, recs = [], [], 0
    cfg = PF1Config()
    with tempfile.TemporaryDirectory() as tmp:
        jobs = [(s, r) for s in seeds for r in rates[:1]] + [(seeds[0] + 100, r) for r in rates[1:]]
        for seed, rate in jobs:
            bdir = Path(tmp) / f"b{seed}_{rate}"
            simulate(bdir, seed, walks, duration, rate)
            for wd, fpp in sim_walks(bdir):
                fp = Floorplan.from_geojson(fpp)
                acc, gyr, meta, truth = load_sim_walk(wd)
                st = steps_from_tables(
                    acc, gyr, StepsConfig(), meta.start_x_m, meta.start_y_m, meta.start_heading_rad
                )
                true_n = int(meta.extra.get("true_steps", 0))
                counts.append((f"{seed}/{wd.name}@{rate}Hz", len(st) - 1, true_n))
                tt = st["t_ms"].to_numpy()
                tx = np.interp(tt, truth["t_ms"], truth["x_m"])
                ty = np.interp(tt, truth["t_ms"], truth["y_m"])
                troom = truth["room"].to_numpy()[
                    np.clip(np.searchsorted(truth["t_ms"], tt), 0, len(truth) - 1)
                ]
                est = {"pdr": (st["x_m"].to_numpy(), st["y_m"].to_numpy())}
                res, tm, hist = run_methods(
                    st,
                    fp,
                    cfg,
                    seed,
                    meta.start_x_m,
                    meta.start_y_m,
                    meta.start_heading_rad,
                    ffbsm_cap=300,
                )
                recs += int(hist.recovered.sum())
                est.update(res)
                times.append((len(st), float(hist.counts().mean()), tm))
                for m, (x, y) in est.items():
                    errs[m].append(np.hypot(x - tx, y - ty))
                    rooms[m].append(fp.room_of(x, y) == troom)
    return errs, rooms, counts, times, recs


def bench_ilc(floor_dir: Path, max_walks: int = 0):
    from pfsurvey.io.ilc import list_traces, parse_trace
    from pfsurvey.io.ilc_floor import read_ilc_floor

    geom, _ = read_ilc_floor(floor_dir)
    fp = Floorplan.from_geometry(geom)
    methods = ["pdr(oracle heading)", "pf1-pruning(oracle heading)"] + METHODS[1:]
    errs = {m: [] for m in methods}
    ratios, recs, n_walks, n_used = [], 0, 0, 0
    cfg = PF1Config()
    traces = list_traces(floor_dir)
    if max_walks:
        traces = traces[:max_walks]
    for path in traces:
        tr = parse_trace(path)
        wp = tr.waypoints
        if len(wp) < 2:
            continue
        n_walks += 1
        (ta, a), (tg, g) = tr.accel, tr.gyro
        x0, y0 = float(wp["x_m"].iloc[0]), float(wp["y_m"].iloc[0])
        h_or = math.atan2(wp["y_m"].iloc[1] - y0, wp["x_m"].iloc[1] - x0)
        acc = pd.DataFrame({"t_ms": ta, "x": a[:, 0], "y": a[:, 1], "z": a[:, 2]})
        gyr = pd.DataFrame({"t_ms": tg, "x": g[:, 0], "y": g[:, 1], "z": g[:, 2]})
        st = steps_from_tables(acc, gyr, StepsConfig(), x0, y0, None)
        st_or = steps_from_tables(acc, gyr, StepsConfig(), x0, y0, h_or)
        tt = st["t_ms"].to_numpy()
        inside = (tt[1:] >= wp["t_ms"].iloc[0]) & (tt[1:] <= wp["t_ms"].iloc[-1])
        implied = np.hypot(np.diff(wp["x_m"]), np.diff(wp["y_m"])).sum() / 0.75
        if implied >= 10:
            ratios.append(inside.sum() / implied)
        if len(st) < 3:
            continue
        n_used += 1
        wt = wp["t_ms"].to_numpy()
        keep = (wt >= tt[0]) & (wt <= tt[-1])
        wx, wy, wt = wp["x_m"].to_numpy()[keep], wp["y_m"].to_numpy()[keep], wt[keep]

        def err(x, y):
            return np.hypot(np.interp(wt, tt, x) - wx, np.interp(wt, tt, y) - wy)

        errs["pdr(oracle heading)"].append(err(st_or["x_m"].to_numpy(), st_or["y_m"].to_numpy()))
        res, _, hist = run_methods(st, fp, cfg, 0, x0, y0, None, ffbsm_cap=500)
        recs += int(hist.recovered.sum())
        for m, (x, y) in res.items():
            errs[m].append(err(x, y))
        res_or, _, _ = run_methods(st_or, fp, cfg, 0, x0, y0, h_or, smoothers=("pruning",))
        errs["pf1-pruning(oracle heading)"].append(err(*res_or["pf1-pruning"]))
    return errs, np.array(ratios), recs, n_walks, n_used


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sim-seeds", type=int, nargs="*", default=[1, 2, 3])
    ap.add_argument("--walks", type=int, default=2)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument(
        "--ilc",
        type=Path,
        default=DEFAULT,
        help="an ILC20 floor directory; default $PFSURVEY_ILC20/site1/F1 (none: no ILC20 part)",
    )
    ap.add_argument("--max-ilc", type=int, default=0, help="0 = all walks")
    args = ap.parse_args()
    print(
        f"# PF1 accuracy ({platform.node()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})\n"
    )
    if args.sim_seeds:
        t0 = time.perf_counter()
        errs, rooms, counts, times, recs = bench_sim(
            args.sim_seeds, args.walks, args.duration, rates=(100, 50)
        )
        print(
            f"## Simulated walks ({len(counts)} walks of {args.duration:.0f} s, office layout; "
            f"{time.perf_counter() - t0:.0f} s)\n"
        )
        print("| walk | detected steps | true steps | error |\n|---|---|---|---|")
        for name, n, true_n in counts:
            print(f"| {name} | {n} | {true_n} | {100 * (n - true_n) / true_n:+.1f}% |")
        print(f"\nDepletion recoveries: {recs}\n")
        print("| method | p50 (m) | p90 (m) | room accuracy |\n|---|---|---|---|")
        for m in METHODS:
            p50, p90 = pct(errs[m])
            ra = float(np.concatenate(rooms[m]).mean())
            print(f"| {m} | {p50:.2f} | {p90:.2f} | {100 * ra:.1f}% |")
        print("\n| steps | mean particles | filter s | " + " | ".join(SMOOTHERS) + " |")
        print("|---" * (3 + len(SMOOTHERS)) + "|")
        for n, npart, tm in times:
            print(
                f"| {n} | {npart:.0f} | {tm['filter']:.2f} | "
                + " | ".join(f"{tm[s]:.2f}" for s in SMOOTHERS)
                + " |"
            )
    if args.ilc and args.ilc.exists():
        t0 = time.perf_counter()
        errs, ratios, recs, n_walks, n_used = bench_ilc(args.ilc, args.max_ilc)
        print(
            f"\n## ILC20 {args.ilc.parent.name}/{args.ilc.name} ({n_walks} walks with >= 2 "
            f"waypoints, {n_used} with >= 2 steps; {time.perf_counter() - t0:.0f} s)\n"
        )
        q = np.percentile(ratios, [10, 50, 90])
        print(
            f"Steps / (waypoint path length / 0.75 m), walks with >= 10 implied steps "
            f"(n = {ratios.size}): p10 {q[0]:.2f}, median {q[1]:.2f}, p90 {q[2]:.2f}; "
            f"within 5%: {100 * np.mean(np.abs(ratios - 1) <= 0.05):.0f}%, within 10%: "
            f"{100 * np.mean(np.abs(ratios - 1) <= 0.10):.0f}%.\n"
        )
        print(f"Depletion recoveries: {recs}\n")
        print("| method | p50 (m) | p90 (m) |\n|---|---|---|")
        for m, e in errs.items():
            p50, p90 = pct(e)
            print(f"| {m} | {p50:.2f} | {p90:.2f} |")


if __name__ == "__main__":
    main()
