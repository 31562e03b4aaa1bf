"""Time `pfsurvey.io.ilc.import_ilc` of a whole ILC20 floor into a temporary directory.

    python benchmarks/speed/bench_import.py [FLOOR_DIR ...] [--workers 1,2] [--repeat 3] [--keep BDIR]
    python benchmarks/speed/bench_import.py --gsd LOG [LOG ...] [--repeat 3]

With ``--gsd`` it times import-gsd instead (`pfsurvey.io.gsd_import.import_gsd`): each
GetSensorData log alone into a fresh directory (``--no-floorplan``, in-process), printing
the log's duration and size, the parse-only time (`read_gsd`) and the whole import's, best
and median of ``repeat``; the target is at most 2 s for a 230 s log.

FLOOR_DIR defaults to $PFSURVEY_ILC20/site1/F1 (the ILC20 data directory's site1/F1). For each
floor and worker count, prints walks imported/failed, bad lines, input MB, and the best
and median wall-clock time of ``repeat`` imports (each into a fresh temp directory) as
total s, walks/s and MB/s; then the parse-only time (one process, `parse_trace` of every
file) and the share of waypoints inside the walkable area (a check of the floor frame).
With ``--keep BDIR`` the floors are finally imported once more into BDIR and left there
(e.g. to time the ingest stage on them).
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import shapely

from benchmarks.common.data import default_floor
from pfsurvey.io.ilc import import_ilc, list_traces, parse_trace
from pfsurvey.io.ilc_floor import read_ilc_floor

REPO = Path(__file__).resolve().parents[2]
DEFAULT = default_floor()


def bench_floor(floor: Path, workers: list[int], repeat: int) -> None:
    traces = list_traces(floor)
    mb = sum(p.stat().st_size for p in traces) / 1e6
    print(f"\n### {floor.parent.name}/{floor.name}: {len(traces)} trace files, {mb:.1f} MB\n")
    print("| workers | imported | failed | bad lines | best s | median s | walks/s | MB/s |")
    print("|---|---|---|---|---|---|---|---|")
    for w in workers:
        times = []
        for _ in range(repeat):
            tmp = Path(tempfile.mkdtemp(prefix="pfs-bench-import-"))
            try:
                t0 = time.perf_counter()
                rep = import_ilc(floor, tmp / "b", workers=w)
                times.append(time.perf_counter() - t0)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
        best, med = min(times), statistics.median(times)
        print(
            f"| {w} | {len(rep.imported)} | {len(rep.failed)} | {rep.n_bad_lines} | {best:.2f} "
            f"| {med:.2f} | {len(traces) / best:.1f} | {mb / best:.1f} |"
        )
        for walk, err in rep.failed:
            print(f"  FAILED {walk}: {err}")
    t0 = time.perf_counter()
    parsed = [parse_trace(p) for p in traces]
    t_parse = time.perf_counter() - t0
    n_lines = sum(t.n_lines for t in parsed)
    n_bad = sum(t.n_bad for t in parsed)
    n_dup = sum(sum(t.n_duplicates.values()) for t in parsed)
    print(
        f"\nparse only (1 process): {t_parse:.2f} s, {mb / t_parse:.1f} MB/s, "
        f"{n_lines} lines, {n_bad} malformed, {n_dup} duplicate timestamps dropped"
    )
    geom, info = read_ilc_floor(floor)
    xy = np.concatenate([t.waypoints[["x_m", "y_m"]].to_numpy() for t in parsed])
    d = shapely.distance(geom.walkable, shapely.points(xy))
    print(
        f"floor {info['width_m']:.4f} x {info['height_m']:.4f} m (floor_info "
        f"{info.get('floor_info_width_m', float('nan')):.4f} x "
        f"{info.get('floor_info_height_m', float('nan')):.4f}); {len(xy)} waypoints, "
        f"{np.mean(d == 0):.1%} inside the walkable area, {np.mean(d <= 1):.1%} within 1 m"
    )


def bench_gsd(logs: list[Path], repeat: int) -> None:
    from pfsurvey.io.gsd import read_gsd
    from pfsurvey.io.gsd_import import GsdOptions, import_gsd, parse_floor_map

    print("\n| log | s of data | MB | parse best / median s | import best / median s |")
    print("|---|---|---|---|---|")
    for log in logs:
        lg = read_gsd(log)
        dur = (lg.accel[0][-1] - lg.accel[0][0]) / 1000
        values = sorted(set(lg.taps["floor"]))
        opts = GsdOptions(
            floor_map=parse_floor_map(",".join(f"{v}=F{i}" for i, v in enumerate(values))),
            no_floorplan=True,
            posi_building=str(lg.taps["building"].iloc[0]) if len(lg.taps) else None,
        )
        t_parse, t_imp = [], []
        for _ in range(repeat):
            t0 = time.perf_counter()
            read_gsd(log)
            t_parse.append(time.perf_counter() - t0)
            tmp = Path(tempfile.mkdtemp(prefix="pfs-bench-gsd-"))
            try:
                t0 = time.perf_counter()
                rep = import_gsd([log], tmp / "b", opts, scheduler="sync")
                t_imp.append(time.perf_counter() - t0)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            if rep.failed:
                raise SystemExit(f"{log}: {rep.failed[0][1]}")
        print(
            f"| {log.name} | {dur:.0f} | {log.stat().st_size / 1e6:.1f} | "
            f"{min(t_parse):.2f} / {statistics.median(t_parse):.2f} | "
            f"{min(t_imp):.2f} / {statistics.median(t_imp):.2f} |"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("floors", nargs="*", type=Path, default=[DEFAULT] if DEFAULT else [])
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", type=Path, default=None, help="also import into this directory")
    ap.add_argument("--gsd", nargs="+", type=Path, default=None, help="GetSensorData logs")
    args = ap.parse_args()
    print(
        f"# import benchmark\n\n{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}; load average at the start "
        + ", ".join(f"{x:.1f}" for x in os.getloadavg())
    )
    if args.gsd:
        bench_gsd(args.gsd, args.repeat)
        args.floors = [f for f in args.floors if f != DEFAULT]
    elif not args.floors:
        ap.error(
            "give FLOOR_DIR (an ILC20 floor directory) or set PFSURVEY_ILC20 (the ILC20 data directory)"
        )
    for floor in args.floors:
        if not floor.is_dir():
            raise SystemExit(f"{floor}: not a directory (pass an ILC20 floor directory)")
        bench_floor(floor, [int(w) for w in args.workers.split(",")], args.repeat)
    if args.keep is not None:
        for floor in args.floors:
            t0 = time.perf_counter()
            rep = import_ilc(floor, args.keep)
            print(
                f"\nkept: {floor} -> {args.keep}: {len(rep.imported)} walks in "
                f"{time.perf_counter() - t0:.2f} s"
            )
    print(
        "\nload average (1, 5, 15 min) at the end: "
        + ", ".join(f"{x:.1f}" for x in os.getloadavg())
    )


if __name__ == "__main__":
    main()
