"""Ours against the conventional filter a competent user would write, one process, one core.

    python benchmarks/speed/bench_peer.py [--seed 1] [--duration 630] [--repeat 2]
                                    [--particles 504 16433 32866] [--filter-seed 0]
                                    [--variants peer "ours paths" "ours lineage" ...]
                                    [--gc both|on|off] [--clock wall|cpu]

Needs the ``bench`` extra (``pip install -e .[bench]``: the `particles` library; its 0.4
release declares numpy<2, so where numpy 2 is installed use ``pip install --no-deps
particles``: the one function used here runs on numpy 2).

The peer (`PeerFilter`, written here): the same walk and the same step model as ours
(`pfsurvey.filters.specs.StepModel` from `pfsurvey.config.PF1Config`'s defaults: every
move is ``l + N(0, sigma_l^2)`` along ``theta + dtheta_t + N(0, sigma_dtheta^2)``), the
same start disc and start-heading spread, a fixed particle count N, numpy-vectorised
propagation, a shapely 2 ``STRtree`` over the wall segments queried with
``query(moves, predicate="intersects")`` to kill the particles whose move crosses a wall,
weights uniform among the survivors, and systematic resampling of N from them with
``particles.resampling.systematic``. It keeps every generation's positions and resampling
indices and estimates the track with the pruning smoother (the mean of the particles
that have a descendant in the final generation), which is what ours runs (`pfsurvey.tasks.
pf1.run_pf1`'s default), so that the two tracks are the same kind of estimate.

Ours: `pfsurvey.filters.run.run_filter` at the same fixed N (``n_min = n_max = N``,
``n_min_rule = "fixed"``: every generation has exactly N living particles) + the pruning
smoother (`pfsurvey.filters.smoothers.smooth_pruning`), with the full history stored in
float64 and in float32 (PF2's ``store_float32``), and on path storage (float32,
``history="paths"``: only the living particles' genealogy, as the pf1 and pf2 stages run it;
the same track); "ours lineage" is path storage with ``resampling = "lineage"``
(`pfsurvey.filters.lineage`: every particle moves once, survivors keep their child, the
dead are refilled by systematic resampling: at a fixed N without weights, the peer's scheme).
``--clock cpu`` times with ``time.process_time`` (a shared box); the support column is the
pruning smoother's particles per step; the last lines give the fewest particles at which
each of ours is at least as accurate as the peer at the largest count, and the time ratio.

The process is pinned to one core (``os.sched_setaffinity``, ``NUMBA_NUM_THREADS=1``,
one BLAS thread); numba and the lazy floorplan rasters are warmed first. Each round runs
every variant once, in turn (peer, ours float64, ours float32, ours paths, then the four again with
Python's gc disabled around the call), for ``--repeat`` rounds; each side reports its best
and median seconds (filter + smoother; a ``gc.collect()`` before every run, untimed).
Ratios are peer / ours of the best times, gc on against gc on and gc off against gc off.

Accuracy: each track against the simulator's dense truth interpolated at the step times
(p50 and p90 of the position error over all steps). Round r runs both sides with filter
seed ``--filter-seed + r`` (the same seed for every variant of the round, so the gc-off and
float32 runs repeat the gc-on float64 track), so the rounds also sample the filter-seed
spread: the tables give each seed's p90 and the median over the seeds. The peer "matches"
ours when its median p90 is within 20 % of ours, or within 0.10 m of it.

Prints Markdown tables.
"""

from __future__ import annotations

import os

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import gc  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass, replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import shapely  # noqa: E402

from pfsurvey.config import PF1Config, StepsConfig  # noqa: E402
from pfsurvey.filters.specs import InitSpec, StepModel, filter_specs  # noqa: E402

PARTICLES = (504, 16433, 32866)
#: the variants timed: the peer, ours with the full history in float64 and float32, and ours
#: on path storage (float32), which is how the pf1 and pf2 stages run the filter
#: the variants: ours as (history dtype, history, resampling scheme)
VARIANTS: dict[str, tuple | None] = {
    "peer": None,
    "ours float64": (np.float64, "full", "paper"),
    "ours float32": (np.float32, "full", "paper"),
    "ours paths": (np.float32, "paths", "paper"),
    "ours lineage": (np.float32, "paths", "lineage"),
}
MATCH_REL, MATCH_ABS_M = 0.20, 0.10


@dataclass
class PeerTrack:
    """The peer's pruning-smoothed track and what its run saw.

    Attributes
    ----------
    x, y : (T,) float64, m
    support : (T,) int64
        Distinct particles of each generation with a descendant in the final one.
    depleted : int
        Steps on which every move crossed a wall (the cloud then stays where it was).
    """

    x: np.ndarray
    y: np.ndarray
    support: np.ndarray
    depleted: int


class PeerFilter:
    """The conventional bootstrap filter: numpy, a shapely STRtree, systematic resampling.

    Parameters
    ----------
    walls : (m, 4) float, m
        Wall segments ``x0, y0, x1, y1``.
    walkable : shapely Polygon or MultiPolygon
        Where a start sample may lie.
    model : StepModel
        The step model (its ``step_length_m``, ``sigma_l_m``, ``sigma_dtheta_rad``).
    init : InitSpec
        Start disc and heading (``heading_rad`` must be given).
    n : int
        Particles, fixed.
    """

    def __init__(self, walls, walkable, model: StepModel, init: InitSpec, n: int):
        walls = np.asarray(walls, dtype=np.float64).reshape(-1, 4)
        self.tree = shapely.STRtree(shapely.linestrings(walls.reshape(-1, 2, 2)))
        self.walkable = walkable
        shapely.prepare(self.walkable)
        self.model, self.init, self.n = model, init, int(n)
        if init.heading_rad is None:
            raise ValueError("the peer filter needs a start heading")

    def crosses(self, x0, y0, x1, y1) -> np.ndarray:
        """Does each move ``(x0, y0) -> (x1, y1)`` intersect a wall?

        Parameters
        ----------
        x0, y0, x1, y1 : (k,) float, m

        Returns
        -------
        (k,) bool
        """
        moves = shapely.linestrings(np.stack((x0, y0, x1, y1), axis=1).reshape(-1, 2, 2))
        hit = np.zeros(moves.shape[0], np.bool_)
        hit[self.tree.query(moves, predicate="intersects")[0]] = True
        return hit

    def start(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """N start samples: uniform in the disc, on the walkable area, no wall to the start.

        Parameters
        ----------
        rng : numpy.random.Generator

        Returns
        -------
        x, y, theta : (N,) float64
        """
        ini, n = self.init, self.n
        xs, ys = [], []
        got = 0
        for _ in range(100):
            r = ini.radius_m * np.sqrt(rng.random(2 * n))
            a = rng.uniform(-math.pi, math.pi, 2 * n)
            x, y = ini.x_m + r * np.cos(a), ini.y_m + r * np.sin(a)
            ok = shapely.contains_xy(self.walkable, x, y)
            ok &= ~self.crosses(np.full(x.size, ini.x_m), np.full(x.size, ini.y_m), x, y)
            xs.append(x[ok])
            ys.append(y[ok])
            got += int(ok.sum())
            if got >= n:
                break
        else:
            raise RuntimeError("no start sample on the floor")
        th = ini.heading_rad + ini.heading_sigma_rad * rng.standard_normal(n)
        return np.concatenate(xs)[:n], np.concatenate(ys)[:n], th

    def run(self, dtheta: np.ndarray, rng: np.random.Generator) -> PeerTrack:
        """Filter the walk's steps and smooth by pruning.

        Parameters
        ----------
        dtheta : (T,) float, rad
            Heading change per row of the step table (row 0, the start, is ignored).
        rng : numpy.random.Generator
            The motion noise (the resampling's uniform comes from numpy's global
            generator, as `particles` draws it; seed that too for a repeatable run).

        Returns
        -------
        PeerTrack
        """
        from particles.resampling import systematic

        m, n = self.model, self.n
        x, y, th = self.start(rng)
        xs, ys, parents = [x], [y], [None]
        depleted = 0
        for t in range(1, len(dtheta)):
            th = th + dtheta[t] + m.sigma_dtheta_rad * rng.standard_normal(n)
            ln = m.step_length_m + m.sigma_l_m * rng.standard_normal(n)
            x1, y1 = x + ln * np.cos(th), y + ln * np.sin(th)
            alive = ~self.crosses(x, y, x1, y1)
            k = int(alive.sum())
            if k == 0:  # every move crossed a wall: the cloud stands still this step
                depleted += 1
                x1, y1 = x, y
                alive[:] = True
                k = n
            idx = systematic(alive / k, n)
            x, y, th = x1[idx], y1[idx], th[idx]
            xs.append(x)
            ys.append(y)
            parents.append(idx)
        T = len(xs)
        ox, oy, sup = np.empty(T), np.empty(T), np.empty(T, np.int64)
        mark = np.ones(n, np.bool_)
        for t in range(T - 1, -1, -1):
            ox[t], oy[t], sup[t] = xs[t][mark].mean(), ys[t][mark].mean(), mark.sum()
            if t:
                prev = np.zeros(n, np.bool_)
                prev[parents[t][mark]] = True
                mark = prev
        return PeerTrack(ox, oy, sup, depleted)


def one_core() -> None:
    """Pin this process to its lowest-numbered allowed core (where the OS allows it)."""
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass


def errors_pct(x, y, tx, ty) -> tuple[float, float]:
    """p50 and p90 of the position error (m) of a track against the truth at the steps.

    Parameters
    ----------
    x, y, tx, ty : (T,) float, m

    Returns
    -------
    (float, float)
    """
    e = np.hypot(np.asarray(x) - tx, np.asarray(y) - ty)
    return float(np.percentile(e, 50)), float(np.percentile(e, 90))


def matches(p90_peer: float, p90_ours: float) -> bool:
    """The criterion: the peer's p90 within 20 % of ours or within 0.10 m of it."""
    return abs(p90_peer - p90_ours) <= max(MATCH_REL * p90_ours, MATCH_ABS_M)


def timed(
    fn: Callable[[], object], gc_off: bool, clock: Callable[[], float] = time.perf_counter
) -> tuple[float, object]:
    """Seconds of one call of ``fn`` (after an untimed ``gc.collect()``) and its result.

    Parameters
    ----------
    fn : callable
    gc_off : bool
        Disable Python's gc around the call (re-enabled after).
    clock : callable
        ``time.perf_counter`` (wall) or ``time.process_time`` (this process's CPU, for a
        shared box: the process is single-threaded and pinned to one core).
    """
    gc.collect()
    if gc_off:
        gc.disable()
    try:
        t = clock()
        out = fn()
        dt = clock() - t
    finally:
        gc.enable()
    return dt, out


def load_walk(seed: int, duration: float):
    """Simulate one office walk (100 Hz, start heading given) and detect its steps.

    Returns
    -------
    steps : DataFrame, fp : Floorplan, meta : WalkMeta, truth : DataFrame
    """
    from benchmarks.accuracy.accuracy_pf1 import load_sim_walk, sim_walks, simulate
    from pfsurvey.floorplan.model import Floorplan
    from pfsurvey.tasks.steps import steps_from_tables

    with tempfile.TemporaryDirectory() as tmp:
        bdir = Path(tmp) / "b"
        simulate(bdir, seed, 1, duration, 100, start_heading="given")
        wd, fpp = next(sim_walks(bdir))
        acc, gyr, meta, truth = load_sim_walk(wd)
        fp = Floorplan.from_geojson(fpp)
    st = steps_from_tables(
        acc, gyr, StepsConfig(), meta.start_x_m, meta.start_y_m, meta.start_heading_rad
    )
    return st, fp, meta, truth


def main() -> None:
    """Parse the arguments, run the rounds, print the tables."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1, help="simulated walk")
    ap.add_argument("--duration", type=float, default=630.0, help="walk duration, s")
    ap.add_argument("--repeat", type=int, default=2, help="rounds (every variant once each)")
    ap.add_argument("--particles", type=int, nargs="+", default=list(PARTICLES))
    ap.add_argument("--filter-seed", type=int, default=0)
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--gc", choices=("both", "on", "off"), default="both")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    args = ap.parse_args()
    one_core()
    from pfsurvey.filters.run import run_filter
    from pfsurvey.filters.smoothers import smooth_pruning

    st, fp, meta, truth = load_walk(args.seed, args.duration)
    dth = st["dtheta_rad"].to_numpy(np.float64)
    tt = st["t_ms"].to_numpy(np.float64)
    tx = np.interp(tt, truth["t_ms"], truth["x_m"])
    ty = np.interp(tt, truth["t_ms"], truth["y_m"])
    l0 = StepsConfig().step_length_m
    x0, y0, h0 = meta.start_x_m, meta.start_y_m, meta.start_heading_rad

    def specs(n: int, resampling: str = "paper"):
        cfg = replace(PF1Config(), n_min=n, n_max=n, n_min_rule="fixed", resampling=resampling)
        return filter_specs(cfg, l0, x0, y0, h0)

    def ours(n: int, dtype, history: str = "full", resampling: str = "paper"):
        kw = specs(n, resampling).kwargs()
        return lambda seed: smooth_pruning(
            run_filter(
                dth, fp, np.random.default_rng(seed), **kw, store_dtype=dtype, history=history
            )
        )

    def peer(n: int) -> Callable[[int], PeerTrack]:
        sp = specs(n)
        pf = PeerFilter(fp.walls, fp.walkable, sp.model, sp.init, n)

        def go(seed: int) -> PeerTrack:
            np.random.seed(seed)  # particles' systematic draws its uniform from here
            return pf.run(dth, np.random.default_rng(seed))

        return go

    def make(side: str, n: int):
        if side == "peer":
            return peer(n)
        dtype, history, resampling = VARIANTS[side]
        return ours(n, dtype, history, resampling)

    # warm-up: numba (ours in both history dtypes and schemes, particles' inverse_cdf)
    for side in VARIANTS:
        make(side, 504)(args.filter_seed)
    print(
        f"# Ours against the conventional peer ({platform.node()}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, one core, "
        f"load average {os.getloadavg()[0]:.2f} before, Python {platform.python_version()}, "
        f"numpy {np.__version__}, shapely {shapely.__version__})\n"
    )
    print(
        f"walk: seed {args.seed}, {len(st) - 1} steps, {len(fp.walls)} walls; "
        f"{args.repeat} rounds; filter seed {args.filter_seed}\n"
    )
    modes = {"both": (False, True), "on": (False,), "off": (True,)}[args.gc]
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    sides = [v for v in VARIANTS if v in args.variants]
    variants = [(side, gc_off) for gc_off in modes for side in sides]
    rows = []
    for n in args.particles:
        fns = {side: make(side, n) for side in sides}
        times: dict[tuple[str, bool], list[float]] = {v: [] for v in variants}
        acc: dict[str, list[tuple[float, float, int, np.ndarray]]] = {s: [] for s in sides}
        for r in range(args.repeat):
            seed = args.filter_seed + r
            for side, gc_off in variants:
                dt, tr = timed(lambda: fns[side](seed), gc_off, clock)
                times[(side, gc_off)].append(dt)
                if gc_off == modes[0]:
                    dep = tr.depleted if side == "peer" else 0
                    sup = np.percentile(tr.support, [10, 50, 90])
                    acc[side].append((*errors_pct(tr.x, tr.y, tx, ty), dep, sup))
                del tr
        rows.append((n, times, acc))
        print(f"done {n} particles, load average {os.getloadavg()[0]:.2f}", file=sys.stderr)

    gcs = {False: "gc on", True: "gc off"}
    print(f"Seconds ({args.clock}; filter + pruning smoother), best / median:\n")
    print(
        "| particles | variant | "
        + " | ".join(gcs[g] for g in modes)
        + " |\n|---|---|"
        + "---|" * len(modes)
    )
    for n, times, _ in rows:
        for side in sides:
            cells = [
                f"{min(times[(side, g)]):.3f} / {statistics.median(times[(side, g)]):.3f}"
                for g in modes
            ]
            print(f"| {n:,} | {side} | " + " | ".join(cells) + " |")
    others = [s for s in sides if s != "peer"]
    if "peer" in sides and others:
        print("\nRatios, peer / ours (best times, same gc setting):\n")
        heads = [f"{gcs[g]}, vs {o}" for g in modes for o in others]
        print("| particles | " + " | ".join(heads) + " |\n|---|" + "---|" * len(heads))
        for n, times, _ in rows:
            b = {v: min(t) for v, t in times.items()}
            r = [b[("peer", g)] / b[(o, g)] for g in modes for o in others]
            print(f"| {n:,} | " + " | ".join(f"{x:.2f}x" for x in r) + " |")
    print(
        f"\nAccuracy against the dense truth at the {len(st)} step rows (m): median over the "
        f"filter seeds {args.filter_seed}..{args.filter_seed + args.repeat - 1} (each seed's "
        f"p90 in brackets); pruning support (particles averaged per step) p10 / p50 / p90, "
        f"median over the seeds; ratio: our median p90 / the peer's; match: the peer's median "
        f"p90 within {MATCH_REL:.0%} or {MATCH_ABS_M:.2f} m of ours:\n"
    )
    print(
        "| particles | variant | p50 | p90 | support | depleted steps | p90 / peer's | match |"
        "\n|---|---|---|---|---|---|---|---|"
    )

    def med(a, i):
        return statistics.median(v[i] for v in a)

    def p90s(a):
        return "[" + ", ".join(f"{v[1]:.2f}" for v in a) + "]"

    for n, _, acc in rows:
        for side in sides:
            a = acc[side]
            sup = np.median(np.array([v[3] for v in a]), axis=0)
            ratio, ok = "-", "-"
            if "peer" in sides and side != "peer":
                ratio = f"{med(a, 1) / med(acc['peer'], 1):.2f}x"
                ok = "yes" if matches(med(acc["peer"], 1), med(a, 1)) else "NO"
            print(
                f"| {n:,} | {side} | {med(a, 0):.2f} | {med(a, 1):.2f} {p90s(a)} | "
                f"{sup[0]:.0f} / {sup[1]:.0f} / {sup[2]:.0f} | {sum(v[2] for v in a)} | "
                f"{ratio} | {ok} |"
            )
    if "peer" in sides and others:
        n_top, times_top, acc_top = rows[-1]
        target = med(acc_top["peer"], 1)
        t_peer = {g: min(times_top[("peer", g)]) for g in modes}
        print(
            f"\nEqual accuracy: the fewest particles at which our median p90 is at most the "
            f"peer's at {n_top:,} ({target:.2f} m), and the peer's best time there over ours:\n"
        )
        for side in others:
            hit = [(n, t) for n, t, a in rows if med(a[side], 1) <= target]
            if not hit:
                print(f"- {side}: none of {args.particles}")
                continue
            n, t = hit[0]
            r = ", ".join(
                f"{gcs[g]} {t_peer[g]:.2f} s / {min(t[(side, g)]):.2f} s = "
                f"{t_peer[g] / min(t[(side, g)]):.1f}x"
                for g in modes
            )
            print(f"- {side}: {n:,} particles; {r}")


if __name__ == "__main__":
    main()
