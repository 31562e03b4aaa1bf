"""PF2's accuracy against its cost by particle cap, filter seed and generation scheme
(issue 25, item 2).

    python -W ignore benchmarks/accuracy/n_curve.py --work DIR [--sets site1 site2 sim1-5 sim6-10]
        [--n-max 8216 16433 32866] [--seeds 1 2 3] [--schemes paper lineage]
        [--ess 0.25 0.5 0.75 1.0] [--data DIR | $PFSURVEY_ILC20] [--workers 2]
        [--duration 600] [--set key=value ...]

Each data set is imported (ILC20 ``site1/F1``, ``site2/F8``) or simulated (office walks, one
per seed: ``sim1-5`` is seeds 1-5, ``sim6-10`` seeds 6-10) into ``--work`` once, and run up
to ``pf2`` by `pfsurvey.pipeline.graph.run_pipeline` for every (scheme, n_max, seed) with
``pf2.resampling``, ``pf2.n_max``, ``pf2.n_min = min(16433, n_max)`` and ``pf2.seed`` set
(and, with ``--ess``, each ``pf2.ess_threshold`` in turn: a row's scheme then reads
``lineage, ess 0.5``; "paper" ignores the key, so give ``--ess`` with ``--schemes lineage``);
the stages before PF2 are cached in ``--work`` and computed once. Scores: PF2's errors
pooled over the walks (ILC20: at the waypoints, `pfsurvey.evaluate.evaluate`; simulated:
at every step against the dense truth, with the room accuracy within ±500 ms as
``accuracy_pf2.py``), and the cost: the pf2 tasks' mean seconds per walk (wall time in the
worker, so compare rows of one run only). Prints one Markdown table per data set, then the
median and spread (max - min) over the seeds per (scheme, n_max).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common.artefacts import final_method, final_stage

SIM_SETS = {"sim1-5": (1, 2, 3, 4, 5), "sim6-10": (6, 7, 8, 9, 10)}
ILC_SETS = {"site1": "site1/F1", "site2": "site2/F8"}
N_MIN = 16433


def prepare(name: str, work: Path, data: Path | None, duration: float) -> list[Path]:
    """The building directories of data set ``name`` under ``work`` (made once)."""
    if name in ILC_SETS:
        from pfsurvey.io.ilc import import_ilc

        if data is None:
            raise SystemExit("give --data DIR (the ILC20 data directory) or set PFSURVEY_ILC20")
        b = work / f"B-{ILC_SETS[name].replace('/', '-')}"  # as accuracy_real.py names it
        if not (b / "building.toml").exists():
            import_ilc(data / ILC_SETS[name], b)
        return [b]
    from pfsurvey.sim.build import simulate_building

    out = []
    for s in SIM_SETS[name]:
        b = work / f"B-sim{s}-{duration:.0f}"
        if not (b / "building.toml").exists():
            simulate_building(
                b, s, floors=1, walks_per_floor=1, duration_s=duration, layout="office"
            )
        out.append(b)
    return out


def score(name: str, art: Path) -> tuple[float, float, float | None]:
    """PF2's pooled p50, p90 (m) and, for simulated walks, the room accuracy within ±500 ms."""
    if name in ILC_SETS:
        from pfsurvey.trajectory_accuracy import evaluate

        ev = evaluate(art, keep_errors=True)
        errs = [
            e["errors"]
            for e in ev["walks"]
            if e["method"] == final_method() and e.get("errors") is not None
        ]
        a = np.concatenate(errs)
        return float(np.percentile(a, 50)), float(np.percentile(a, 90)), None
    from benchmarks.accuracy.accuracy_pf2 import NEAR_MS, _method_tables
    from pfsurvey.floorplan.model import Floorplan
    from pfsurvey.trajectory_accuracy import room_hits, trajectory_errors

    errs, hits = [], []
    for (_b, f, _w), e in sorted(_method_tables(art).items()):
        est, truth = e[final_method()], e["truth"]
        errs.append(trajectory_errors(est, truth, "dense"))
        fp = Floorplan.from_geojson(Path(e["bdir"]) / "floors" / f / "floorplan.geojson")
        te = est["t_ms"].to_numpy()
        eroom = fp.room_of(est["x_m"].to_numpy(), est["y_m"].to_numpy())
        hits.append(room_hits(te, eroom, truth, NEAR_MS, fp))
    a = np.concatenate(errs)
    return (
        float(np.percentile(a, 50)),
        float(np.percentile(a, 90)),
        float(np.concatenate(hits).mean()),
    )


def run_one(bdirs, art, sets, workers) -> tuple[float, int]:
    """Run up to PF2; (mean PF2 seconds per walk, walks)."""
    from pfsurvey.config import load_config
    from pfsurvey.pipeline.graph import run_pipeline

    res = run_pipeline(
        bdirs,
        art,
        config=load_config(sets=sets),
        scheduler="processes",
        workers=workers,
        stages=[final_stage()],
    )
    if res.failed:
        raise RuntimeError(f"{len(res.failed)} failed tasks: {res.failed[:2]}")
    t = [r["elapsed_s"] for r in res.records if r["stage"] == final_stage() and r["status"] == "ok"]
    return (statistics.mean(t) if t else float("nan")), len(t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sets", nargs="*", default=["site1", "sim1-5", "site2", "sim6-10"])
    ap.add_argument("--n-max", type=int, nargs="*", default=[8216, 16433, 32866])
    ap.add_argument("--seeds", type=int, nargs="*", default=[1, 2, 3])
    ap.add_argument("--schemes", nargs="*", default=["paper", "lineage"])
    ap.add_argument(
        "--ess",
        type=float,
        nargs="*",
        default=None,
        help="pf2.ess_threshold values to sweep (default: the config's)",
    )
    ap.add_argument("--data", type=Path, default=os.environ.get("PFSURVEY_ILC20"))
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--set", dest="sets_", action="append", default=[])
    args = ap.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    print(
        f"# PF2 accuracy against cost ({platform.node()}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {args.workers} workers, "
        f"load average {os.getloadavg()[0]:.2f} at the start; extra sets: {args.sets_ or 'none'})\n"
    )
    for name in args.sets:
        bdirs = prepare(name, args.work, args.data, args.duration)
        art = args.work / (
            f"A-{ILC_SETS[name].replace('/', '-')}" if name in ILC_SETS else f"A-{name}"
        )
        rows = []
        labels = []
        for scheme, ess in [(s, e) for s in args.schemes for e in (args.ess or [None])]:
            label = scheme if ess is None else f"{scheme}, ess {ess:g}"
            labels.append(label)
            for n in args.n_max:
                for seed in args.seeds:
                    sets = [
                        *args.sets_,
                        f'pf2.resampling="{scheme}"',
                        f"pf2.n_max={n}",
                        f"pf2.n_min={min(N_MIN, n)}",
                        f"pf2.seed={seed}",
                        *([] if ess is None else [f"pf2.ess_threshold={ess}"]),
                    ]
                    sec, walks = run_one(bdirs, art, sets, args.workers)
                    p50, p90, room = score(name, art)
                    rows.append((label, n, seed, p50, p90, room, sec, walks))
                    print(
                        f"{name} {label} {n} seed {seed}: {p50:.2f} / {p90:.2f} m, "
                        f"{sec:.2f} s/walk ({walks} walks), load {os.getloadavg()[0]:.2f}",
                        file=sys.stderr,
                        flush=True,
                    )
        print(f"## {name}\n")
        print("| scheme | n_max | seed | PF2 p50 m | p90 m | rooms ±500 ms | pf2 s / walk |")
        print("|---|---|---|---|---|---|---|")
        for scheme, n, seed, p50, p90, room, sec, _ in rows:
            r = "-" if room is None else f"{100 * room:.2f}%"
            print(f"| {scheme} | {n:,} | {seed} | {p50:.2f} | {p90:.2f} | {r} | {sec:.2f} |")
        print("\nOver the seeds: median (max - min)\n")
        print(
            "| scheme | n_max | p50 m | p90 m | rooms ±500 ms | pf2 s / walk |\n|---|---|---|---|---|---|"
        )
        for scheme in labels:
            for n in args.n_max:
                g = [r for r in rows if r[0] == scheme and r[1] == n]

                def ms(i, g=g):
                    v = [r[i] for r in g]
                    return statistics.median(v), max(v) - min(v)

                (a, da), (b, db), (s, _) = ms(3), ms(4), ms(6)
                rm = (
                    "-" if g[0][5] is None else "{:.2f}% ({:.2f})".format(*(100 * x for x in ms(5)))
                )
                print(
                    f"| {scheme} | {n:,} | {a:.2f} ({da:.2f}) | {b:.2f} ({db:.2f}) | {rm} | {s:.2f} |"
                )
        print(flush=True)


if __name__ == "__main__":
    main()
