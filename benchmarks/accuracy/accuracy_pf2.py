"""Accuracy of PF2, its ablations and the conventional baselines, through the pipeline.

    python benchmarks/accuracy/accuracy_pf2.py [--sim-seeds 1 2 3 4 5] [--duration 600] [--workers 2]
                                      [--ilc FLOOR_DIR] [--max-ilc 0]
                                      [--set pf2.key=value ...]

Simulated walks: one 600 s office walk per seed (`pfsurvey.sim.build.simulate_building`),
run by `pfsurvey.pipeline.graph.run_pipeline` (processes scheduler) with
``pf2.ablations="noclosures,nostraight"`` and ``pf1.baselines="none,fl"``, scored by
`pfsurvey.trajectory_accuracy.evaluate` (per walk) and pooled over all steps of all walks here:
p50/p90 error against the dense truth, room accuracy (share of steps in the true room),
closure precision after validation (true / all, a closure is true when its two true
positions are within 1.5 m), and the wrong-room episodes of PF2 beside the conventional
filter + FL smoother (pf1-fl).

ILC20 site1/F1: imported with `pfsurvey.io.ilc.import_ilc`, run with the default config
(until issue 12 with ``pf2.parallel_room_radius_m=10``, which no longer helps with the compass
start heading), p50/p90 of the errors at the waypoints pooled over all walks, for PDR, PF1 and
PF2 (`accuracy_real.py` does both ILC20 floors and the quality verdict).

Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.common.artefacts import Role, filter_methods, final_method, final_stage

#: the conventional filter's and the final filter's methods (the evaluation's names)
PF1, PF2 = filter_methods()[0], final_method()
#: PDR, PF1 and its baselines, PF2 and its ablations (the variants' method names)
SIM_METHODS = ["pdr", PF1, "pf1-none", "pf1-fl", PF2, "pf2-noclosures", "pf2-nostraight"]
#: the key of a walk's validated closures in `_method_tables`' entries
CLOSURES = "validated closures"
ABLATIONS = 'pf2.ablations="noclosures,nostraight"'
BASELINES = 'pf1.baselines="none,fl"'  # off by default since issue 16


#: the ILC20 floor when --ilc is not given: $PFSURVEY_ILC20/site1/F1
DEFAULT = (
    Path(os.environ["PFSURVEY_ILC20"]) / "site1" / "F1"
    if os.environ.get("PFSURVEY_ILC20")
    else None
)


def _method_tables(art: Path):
    """{(building, floor, walk): {"truth": df, "kind": str, "bdir": str, method: df}}."""
    from pfsurvey.pipeline.registry import provider
    from pfsurvey.pipeline.view import RunView
    from pfsurvey.trajectory_accuracy import method_scores

    view = RunView(art)
    truth_stage, truth_table = provider(Role.TRUTH)
    closures = provider(Role.CLOSURES)
    out: dict[tuple, dict] = {}
    for r in view.records(done=True):
        if not r.get("walk"):
            continue
        tables = view.tables(r)
        e = out.setdefault((r["building"], r["floor"], r["walk"]), {})
        if r["stage"] == truth_stage and truth_table in tables:
            e["truth"] = pd.read_parquet(view.table_path(r, truth_table))
            e["bdir"] = view.bdir(r["building"])
            e["kind"] = view.walk_meta(r["building"], r["walk"]).truth_kind or "dense"
        if closures and r["stage"] == closures[0] and closures[1] in tables:
            e[CLOSURES] = pd.read_parquet(view.table_path(r, closures[1]))
        for stage, sc in method_scores():
            if stage != r["stage"] or sc.table not in tables:
                continue
            df = pd.read_parquet(view.table_path(r, sc.table))
            if sc.method is not None:
                e[sc.method_name()] = df.sort_values("t_ms")
            else:
                for name, g in df.groupby("method"):
                    e[name] = g.sort_values("t_ms")
    return {k: v for k, v in out.items() if "truth" in v}


def _pool(errs):
    a = np.concatenate(errs) if errs else np.zeros(0)
    return (float(np.percentile(a, 50)), float(np.percentile(a, 90))) if a.size else (np.nan,) * 2


NEAR_MS = 500


def _episodes(est_room, true_room, steps):
    """Runs of consecutive rows in a wrong room: (first step, last step, true, estimated)."""
    wrong = np.array([str(a) != str(b) for a, b in zip(est_room, true_room)])
    out = []
    i = 0
    while i < wrong.size:
        if wrong[i]:
            j = i
            while j + 1 < wrong.size and wrong[j + 1]:
                j += 1
            out.append((int(steps[i]), int(steps[j]), str(true_room[i]), str(est_room[i])))
            i = j + 1
        else:
            i += 1
    return out


def bench_sim(seeds, duration, workers, sets):
    from pfsurvey.closures.truth import count_true_false
    from pfsurvey.config import load_config
    from pfsurvey.floorplan.model import Floorplan
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.sim.build import simulate_building
    from pfsurvey.trajectory_accuracy import (
        CLOSURE_TRUE_M,
        evaluate,
        room_hits,
        trajectory_errors,
        truth_rooms,
    )

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bdirs = []
        for s in seeds:
            b = tmp / f"b{s}"
            simulate_building(
                b, s, floors=1, walks_per_floor=1, duration_s=duration, layout="office"
            )
            bdirs.append(b)
        art = tmp / "art"
        t0 = time.perf_counter()
        res = run_pipeline(
            bdirs,
            art,
            config=load_config(sets=[ABLATIONS, BASELINES, *sets]),
            scheduler="processes",
            workers=workers,
            stages=[final_stage()],
        )
        wall = time.perf_counter() - t0
        assert res.ok, res.failed
        ev = evaluate(art)
        tabs = _method_tables(art)
        errs = {m: [] for m in SIM_METHODS}
        rooms = {m: [] for m in SIM_METHODS}
        near = {m: [] for m in SIM_METHODS}
        near2 = {m: [] for m in SIM_METHODS}
        per_walk, episodes, closures = [], {}, []
        for (b, f, w), e in sorted(tabs.items()):
            fp = Floorplan.from_geojson(Path(e["bdir"]) / "floors" / f / "floorplan.geojson")
            truth = e["truth"]
            row = {"walk": f"{b}/{w}"}
            for m in SIM_METHODS:
                if m not in e:
                    continue
                est = e[m]
                errs[m].append(trajectory_errors(est, truth, "dense"))
                te = est["t_ms"].to_numpy()
                troom = truth_rooms(te, truth, fp)
                eroom = fp.room_of(est["x_m"].to_numpy(), est["y_m"].to_numpy())
                ok = room_hits(te, eroom, truth, fp=fp)
                rooms[m].append(ok)
                row[m] = float(ok.mean())
                near[m].append(room_hits(te, eroom, truth, NEAR_MS, fp))
                near2[m].append(room_hits(te, eroom, truth, 3 * NEAR_MS, fp))
                if m in (PF2, "pf1-fl"):
                    episodes[(f"{b}/{w}", m)] = _episodes(eroom, troom, est["step"].to_numpy())
            tr, fa = (
                count_true_false(e.get(CLOSURES, pd.DataFrame()), truth, CLOSURE_TRUE_M)
                if len(e.get(CLOSURES, []))
                else (0, 0)
            )
            closures.append((f"{b}/{w}", tr, fa))
            per_walk.append(row)
    return dict(
        ev=ev,
        errs=errs,
        rooms=rooms,
        near=near,
        near2=near2,
        per_walk=per_walk,
        episodes=episodes,
        closure_counts=closures,
        wall=wall,
    )


def bench_ilc(floor_dir: Path, max_walks: int, workers: int, sets):
    from pfsurvey.config import load_config
    from pfsurvey.io.ilc import import_ilc, list_traces
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.trajectory_accuracy import trajectory_errors

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bdir = tmp / "ilc"
        walks = None
        if max_walks:
            walks = [p.stem for p in list_traces(floor_dir)[:max_walks]]
        import_ilc(floor_dir, bdir, walks=walks)
        art = tmp / "art"
        t0 = time.perf_counter()
        res = run_pipeline(
            [bdir],
            art,
            config=load_config(sets=list(sets)),
            scheduler="processes",
            workers=workers,
            stages=[final_stage()],
        )
        wall = time.perf_counter() - t0
        tabs = _method_tables(art)
        errs = {m: [] for m in ("pdr", PF1, PF2)}
        wins = {"pf2<pf1": 0, "pf2<pdr": 0, "n": 0}
        for _, e in sorted(tabs.items()):
            if not all(m in e for m in errs):
                continue
            walk_med = {}
            for m in errs:
                er = trajectory_errors(e[m], e["truth"], "waypoints")
                errs[m].append(er)
                walk_med[m] = float(np.median(er)) if er.size else np.nan
            if np.isfinite(walk_med[PF2]):
                wins["n"] += 1
                wins["pf2<pf1"] += walk_med[PF2] < walk_med[PF1]
                wins["pf2<pdr"] += walk_med[PF2] < walk_med["pdr"]
        n_failed = len(res.failed)
    return dict(errs=errs, wins=wins, wall=wall, failed=n_failed, walks=sum(1 for _ in tabs))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sim-seeds", type=int, nargs="*", default=[1, 2, 3, 4, 5])
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--ilc",
        type=Path,
        default=DEFAULT,
        help="an ILC20 floor directory; default $PFSURVEY_ILC20/site1/F1 (none: no ILC20 part)",
    )
    ap.add_argument("--max-ilc", type=int, default=0, help="0 = all walks; -1 = skip ILC20")
    ap.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        help="extra config override (section.key=value), repeatable",
    )
    args = ap.parse_args()
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    print(
        f"# PF2 accuracy ({platform.node()}, {stamp})"
        f"{' with ' + ' '.join(args.sets) if args.sets else ''}\n"
    )
    if args.sim_seeds:
        r = bench_sim(args.sim_seeds, args.duration, args.workers, args.sets)
        print(
            f"## Simulated office walks (seeds {args.sim_seeds}, {args.duration:.0f} s; "
            f"pipeline {r['wall']:.0f} s)\n"
        )
        print("Pooled over all steps of all walks:\n")
        print(
            f"Room accuracy: share of steps whose estimate lies in the true room at the step's "
            f"time; '±{NEAR_MS} ms': in the true room at some time within {NEAR_MS} ms (door "
            f"crossings a fraction of a second early or late do not count as wrong rooms).\n"
        )
        print(
            "| method | p50 (m) | p90 (m) | room accuracy | walks at 100% | "
            f"room accuracy ±{NEAR_MS} ms | walks at 100% | ±{3 * NEAR_MS} ms | walks at 100% |\n"
            "|---|---|---|---|---|---|---|---|---|"
        )
        for m in SIM_METHODS:
            if not r["errs"][m]:
                continue
            p50, p90 = _pool(r["errs"][m])
            ra = float(np.concatenate(r["rooms"][m]).mean())
            full = sum(1 for ok in r["rooms"][m] if ok.all())
            rn = float(np.concatenate(r["near"][m]).mean())
            full_n = sum(1 for ok in r["near"][m] if ok.all())
            rn2 = float(np.concatenate(r["near2"][m]).mean())
            full_n2 = sum(1 for ok in r["near2"][m] if ok.all())
            n_w = len(r["rooms"][m])
            print(
                f"| {m} | {p50:.2f} | {p90:.2f} | {100 * ra:.1f}% | {full}/{n_w} | "
                f"{100 * rn:.2f}% | {full_n}/{n_w} | {100 * rn2:.2f}% | {full_n2}/{n_w} |"
            )
        print("\nPer walk (evaluate): p90 error (m) / room accuracy:\n")
        print("| walk | " + " | ".join(SIM_METHODS) + " |\n|---" + "|---" * len(SIM_METHODS) + "|")
        ev = {(f"{e['building']}/{e['walk']}", e["method"]): e for e in r["ev"]["walks"]}
        for row in r["per_walk"]:
            cells = []
            for m in SIM_METHODS:
                e = ev.get((row["walk"], m))
                cells.append(
                    "-"
                    if e is None
                    else f"{e['error_p90_m']:.2f} / {100 * (e['room_accuracy'] or 0):.1f}%"
                )
            print(f"| {row['walk']} | " + " | ".join(cells) + " |")
        print("\nLoop closures after validation (true = both true positions within 1.5 m):\n")
        print("| walk | true | false | precision |\n|---|---|---|---|")
        T = F = 0
        for w, t, f in r["closure_counts"]:
            T, F = T + t, F + f
            print(f"| {w} | {t} | {f} | {t / max(t + f, 1):.2f} |")
        print(f"| all | {T} | {F} | {T / max(T + F, 1):.2f} |")
        print(
            "\nWrong-room episodes (runs of steps whose estimate is not in the true room; "
            "the runs of 2+ steps listed as first-last step, true room -> estimated room), "
            "PF2 beside the conventional filter + FL smoother (pf1-fl):\n"
        )
        print("| walk | pf2 | pf1-fl |\n|---|---|---|")
        for row in r["per_walk"]:
            cells = []
            for m in (PF2, "pf1-fl"):
                eps = r["episodes"].get((row["walk"], m), [])
                n = sum(b - a + 1 for a, b, _, _ in eps)
                long = [e for e in eps if e[1] > e[0]]
                txt = "; ".join(f"{a}-{b} {t}->{e}" for a, b, t, e in long[:5])
                cells.append(
                    f"{len(eps)} episodes, {n} steps; {len(long)} of 2+ steps"
                    + (f": {txt}" if long else "")
                    + (" ..." if len(long) > 5 else "")
                )
            print(f"| {row['walk']} | " + " | ".join(cells) + " |")
    if args.max_ilc >= 0 and args.ilc is not None and args.ilc.exists():
        r = bench_ilc(args.ilc, args.max_ilc, args.workers, args.sets)
        print(
            f"\n## ILC20 {args.ilc.parent.name}/{args.ilc.name} ({r['walks']} walks, "
            f"{r['failed']} failed tasks; pipeline {r['wall']:.0f} s)\n"
        )
        print("Waypoint errors pooled over all walks:\n")
        print("| method | waypoints | p50 (m) | p90 (m) |\n|---|---|---|---|")
        for m, e in r["errs"].items():
            p50, p90 = _pool(e)
            print(f"| {m} | {sum(len(v) for v in e)} | {p50:.2f} | {p90:.2f} |")
        w = r["wins"]
        print(
            f"\nPer-walk median: PF2 below PF1 on {w['pf2<pf1']}/{w['n']} walks, below PDR on "
            f"{w['pf2<pdr']}/{w['n']}."
        )


if __name__ == "__main__":
    main()
