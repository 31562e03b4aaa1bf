"""Floorplan hot-loop queries on a real ILC20 floor: ns per move / point.

    python benchmarks/speed/bench_floorplan.py [--floor tests/data/ilc20/site1/F1] [--n 16384]

Prints a Markdown table: the numba wall-crossing query against shapely (STRtree of wall
LineStrings, with and without building the move LineStrings), for 16k particles moving
~0.75 m, both spread over the walkable area and as a PF-like cloud (1 m around a point,
heading spread 10 deg); room_index, contains and parallel_angle throughput; build times.
"""

from __future__ import annotations

import argparse
import platform
import time
import warnings
from pathlib import Path

import numpy as np
import shapely

from benchmarks.common.timing import best_and_median
from pfsurvey.floorplan import Floorplan
from pfsurvey.io.ilc_floor import read_ilc_floor


def _best(fn, repeat: int) -> float:
    return best_and_median(fn, repeat)[0]


REPO = Path(__file__).resolve().parents[2]


def _walkable_points(fp: Floorplan, n: int, rng) -> np.ndarray:
    minx, miny, maxx, maxy = fp.bounds
    pts = []
    while sum(len(p) for p in pts) < n:
        x = rng.uniform(minx, maxx, n)
        y = rng.uniform(miny, maxy, n)
        ok = fp.contains(x, y)
        pts.append(np.c_[x[ok], y[ok]])
    return np.vstack(pts)[:n]


def _moves(start: np.ndarray, heading: np.ndarray, rng, step_m=0.75) -> tuple:
    ln = step_m * (1 + 0.5 * rng.standard_normal(len(start))).clip(0.2, 1.5)
    x0, y0 = start[:, 0].copy(), start[:, 1].copy()
    return x0, y0, x0 + ln * np.cos(heading), y0 + ln * np.sin(heading)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--floor", default=str(REPO / "tests/data/ilc20/site1/F1"))
    ap.add_argument("--n", type=int, default=16384)
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--cell-m", type=float, default=None)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", DeprecationWarning)
    rng = np.random.default_rng(0)
    n = args.n

    g, _ = read_ilc_floor(args.floor)
    t = time.perf_counter()
    fp = Floorplan.from_geometry(g, cell_m=args.cell_m)
    t_build = time.perf_counter() - t
    t = time.perf_counter()
    fp.room_index(np.zeros(1), np.zeros(1))
    fp.contains(np.zeros(1), np.zeros(1))
    t_raster = time.perf_counter() - t

    spread = _moves(_walkable_points(fp, n, rng), rng.uniform(0, 2 * np.pi, n), rng)
    # PF-like cloud: around a walkable point next to a wall, common heading
    centre = _walkable_points(fp, 1, rng)[0]
    d = fp.walls
    mid = (d[:, :2] + d[:, 2:]) / 2
    centre = mid[np.argmin(np.hypot(*(mid - centre).T))] + 0.5
    r = np.sqrt(rng.random(n))
    a = rng.uniform(0, 2 * np.pi, n)
    cloud_start = centre + np.c_[r * np.cos(a), r * np.sin(a)]
    cloud = _moves(
        cloud_start, rng.uniform(0, 2 * np.pi) + np.radians(10) * rng.standard_normal(n), rng
    )

    rows = []

    def ns(sec):
        return sec / n * 1e9

    for name, mv in (("spread over walkable", spread), ("PF-like cloud", cloud)):
        x0, y0, x1, y1 = mv
        fast = fp.crosses(*mv)
        assert np.array_equal(fast, fp.crosses_shapely(*mv))
        t_numba = _best(lambda: fp.crosses(*mv), args.repeat)
        lines = shapely.linestrings(np.stack([np.c_[x0, y0], np.c_[x1, y1]], axis=1))
        tree = shapely.STRtree(fp.wall_lines)
        t_query = _best(lambda: tree.query(lines, predicate="intersects"), max(3, args.repeat // 5))
        t_lines = _best(
            lambda: shapely.linestrings(np.stack([np.c_[x0, y0], np.c_[x1, y1]], axis=1)),
            max(3, args.repeat // 5),
        )
        rows.append((f"crosses, numba ({name}; {fast.mean():.1%} cross)", ns(t_numba)))
        rows.append((f"crosses, shapely STRtree query ({name})", ns(t_query)))
        rows.append((f"crosses, shapely building move LineStrings ({name})", ns(t_lines)))

    x1, y1 = spread[2], spread[3]
    rows.append(("room_index (spread)", ns(_best(lambda: fp.room_index(x1, y1), args.repeat))))
    rows.append(
        ("room_index (cloud)", ns(_best(lambda: fp.room_index(cloud[2], cloud[3]), args.repeat)))
    )
    rows.append(("contains (spread)", ns(_best(lambda: fp.contains(x1, y1), args.repeat))))
    rooms = [p for _, p in fp.rooms]
    rows.append(
        (
            "room_index oracle: shapely intersects_xy over rooms (spread)",
            ns(_best(lambda: [shapely.intersects_xy(p, x1, y1) for p in rooms], 3)),
        )
    )
    rid = fp.room_index(x1, y1)
    for rr in (np.inf, 10.0):
        rows.append(
            (
                f"parallel_angle, room_radius_m={rr} (spread, rooms given)",
                ns(
                    _best(
                        lambda: fp.parallel_angle(*spread, room=rid, room_radius_m=rr),
                        max(3, args.repeat // 3),
                    )
                ),
            )
        )
    rows.append(
        (
            "parallel_angle, room_radius_m=10 (cloud, incl. room_index)",
            ns(
                _best(
                    lambda: fp.parallel_angle(*cloud, room_radius_m=10.0), max(3, args.repeat // 3)
                )
            ),
        )
    )

    sweep = []
    for cell in (1.0, 1.5, 2.0, 3.0, 4.0):
        fpc = Floorplan.from_geometry(g, cell_m=cell)
        sweep.append(
            (
                cell,
                ns(_best(lambda: fpc.crosses(*spread), args.repeat)),
                ns(_best(lambda: fpc.crosses(*cloud), args.repeat)),
            )
        )

    print(f"# Floorplan queries: {Path(args.floor).name}, {fp}")
    print(
        f"\n{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
        f"python {platform.python_version()}, n = {n} moves per batch, "
        f"wall grid cell {fp.cell_m} m ({fp.grid_shape[0]} x {fp.grid_shape[1]}), "
        f"best of {args.repeat}\n"
    )
    print(
        f"Build: Floorplan.from_geometry {t_build * 1e3:.0f} ms (incl. any JIT load), "
        f"room + walkable rasters {t_raster * 1e3:.0f} ms\n"
    )
    print("| query | ns per move / point |")
    print("|---|---|")
    for name, v in rows:
        print(f"| {name} | {v:.1f} |")
    print("\nWall-grid cell size vs numba crossing time (ns per move):\n")
    print("| cell_m | spread over walkable | PF-like cloud |")
    print("|---|---|---|")
    for cell, a, b in sweep:
        print(f"| {cell} | {a:.1f} | {b:.1f} |")


if __name__ == "__main__":
    main()
