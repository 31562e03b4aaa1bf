"""Where the "lineage" filter's time goes, in CPU ns per particle-step, on bench_peer's walk.

    python -m benchmarks.speed.profile_lineage [--particles 32866] [--repeat 3] [--seed 0]

The walk and the filter are `bench_peer.py`'s "ours lineage" (simulated office walk seed 1,
630 s, PF1's step model, a fixed N: ``n_min = n_max = N``, path storage in float32, then
the pruning smoother), run on one core after a warm-up; times are CPU seconds
(``time.process_time``), best of ``--repeat``.

Two splits:

* the run, piece by piece: the filter's numba calls are wrapped by timers (the fused move +
  wall test + KLD count, `plan_generation`, `compact`, the path store's commit and its tree
  compaction, the smoother); what is left of a step is its Python;
* the fused kernel's work, apart: on clouds captured from the run (every 50th generation),
  numba micro-kernels time the random draws alone, the draws and the trigonometry, the whole
  move (`propagate`, the paper's, with the bin key and the stores; `move_own`, the lineage
  scheme's), the wall test (`crosses_batch`, and
  the share of moves the clearance raster decides) and the KLD bin count (`kld_add`).
"""

from __future__ import annotations

import os

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from dataclasses import replace  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.common.timing import header  # noqa: E402
from benchmarks.speed.bench_peer import load_walk, one_core  # noqa: E402


@numba.njit(cache=True)
def _draws(rng, m):  # pragma: no cover - compiled
    s = 0.0
    for _ in range(m):
        s += rng.standard_normal() + rng.standard_normal()
    return s


@numba.njit(cache=True)
def _draws_trig(rng, th, m):  # pragma: no cover - compiled
    s = 0.0
    for i in range(m):
        a = th[i] + 0.01 * rng.standard_normal()
        ln = 0.75 + 0.3 * rng.standard_normal()
        s += ln * math.cos(a) + ln * math.sin(a)
    return s


@numba.njit(cache=True)
def _decided(x0, y0, x1, y1, clear, cx0, cy0, cres, cnx, cny, near_h2):  # pragma: no cover
    # moves the clearance bound decides, and those the near lists take
    inv = 1.0 / cres
    a = 0
    b = 0
    for k in range(x0.size):
        fi = math.floor((0.5 * (x0[k] + x1[k]) - cx0) * inv)
        fj = math.floor((0.5 * (y0[k] + y1[k]) - cy0) * inv)
        if fi >= 0 and fi < cnx and fj >= 0 and fj < cny:
            lb = np.float64(clear[int(fj) * cnx + int(fi)])
            h2 = 0.25 * ((x1[k] - x0[k]) ** 2 + (y1[k] - y0[k]) ** 2)
            if h2 < lb * lb:
                a += 1
            elif h2 <= near_h2:
                b += 1
    return a, b


class Timers:
    """Named CPU-time accumulators; ``wrap(name, fn)`` times every call of ``fn``."""

    def __init__(self):
        self.t: dict[str, float] = defaultdict(float)

    def wrap(self, name, fn):
        def f(*a, **k):
            t0 = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                self.t[name] += time.process_time() - t0

        return f


def _patched(timers: Timers, go):
    """Run ``go()`` with the lineage step's calls wrapped by ``timers``."""
    import pfsurvey.filters.lineage as lin
    import pfsurvey.filters.paths as paths
    import pfsurvey.filters.run as run

    try:
        import pfsurvey.filters.keeping as keeping
    except ImportError:  # an older tree
        keeping = run
    saved = []

    def patch(obj, name, label):
        if not hasattr(obj, name):  # an older tree (``PYTHONPATH=OLD python -m ...``)
            return
        orig = getattr(obj, name)
        saved.append((obj, name, orig))
        setattr(obj, name, timers.wrap(label, orig))

    for name in ("propagate_select", "lineage_move"):
        patch(lin, name, "fused move + wall test (+ KLD count)")
    patch(lin, "plan_generation", "plan_generation (systematic counts)")
    for mod in (run,) if keeping is run else (run, keeping):  # keeping moved out of run
        patch(mod, "compact", "compact (work + stored copy)")
        patch(mod, "keep_refilled", "keep_refilled (systematic pick + copy)")
        patch(mod, "keep_carried", "keep_carried (carried weights: plan + copy)")
    patch(run, "lineage_step", "lineage_step (all)")
    patch(paths, "compact_tree", "path storage: compact_tree")
    patch(paths.PathStore, "commit", "path storage: commit (incl. compact_tree)")
    try:
        return go()
    finally:
        for obj, name, orig in reversed(saved):
            setattr(obj, name, orig)


def main() -> None:
    """Parse the arguments, run, print the two splits."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--particles", type=int, default=32866)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0, help="filter seed")
    args = ap.parse_args()
    one_core()
    from pfsurvey.config import PF1Config, StepsConfig
    from pfsurvey.filters import kernels
    from pfsurvey.filters.kernels import propagate
    from pfsurvey.filters.kld import kld_add
    from pfsurvey.filters.run import SMC
    from pfsurvey.filters.smoothers import smooth_pruning
    from pfsurvey.filters.specs import filter_specs
    from pfsurvey.floorplan.kernels import crosses_batch

    st, fp, meta, _ = load_walk(1, 630.0)
    dth = st["dtheta_rad"].to_numpy(np.float64)
    n = args.particles
    cfg = replace(PF1Config(), n_min=n, n_max=n, n_min_rule="fixed", resampling="lineage")
    sp = filter_specs(
        cfg, StepsConfig().step_length_m, meta.start_x_m, meta.start_y_m, meta.start_heading_rad
    )
    kw = sp.kwargs()

    def smc():
        return SMC(
            dth, fp, np.random.default_rng(args.seed), **kw, store_dtype=np.float32, history="paths"
        )

    timers_box: list[Timers] = []

    def go(timers: Timers | None = None):
        if timers is None:
            return smooth_pruning(smc().result())
        hist = _patched(timers, lambda: smc().result())
        return timers.wrap("smoother", smooth_pruning)(hist)

    go()  # warm-up
    header(f'"lineage" filter split, {n:,} particles, {len(dth) - 1} steps')
    plain = []
    best: dict[str, float] = {}
    for _ in range(args.repeat):
        t0 = time.process_time()
        go()
        plain.append(time.process_time() - t0)
        tm = Timers()
        t0 = time.process_time()
        go(tm)
        tm.t["TOTAL (wrapped)"] = time.process_time() - t0
        timers_box.append(tm)
        for k, v in tm.t.items():
            best[k] = min(best.get(k, math.inf), v)
    steps = len(dth) - 1
    ps = steps * n

    def ns(s: float) -> str:
        return f"{s / ps * 1e9:.1f}"

    print(f"filter + smoother, unwrapped: {min(plain):.3f} s CPU best of {args.repeat}\n")
    print("| piece | s (best) | ns / particle-step | share |\n|---|---|---|---|")
    tot = best["TOTAL (wrapped)"]
    inner = [k for k in best if k not in ("TOTAL (wrapped)", "lineage_step (all)", "smoother")]
    for k in sorted(best, key=lambda k: -best[k]):
        print(f"| {k} | {best[k]:.3f} | {ns(best[k])} | {best[k] / tot:.0%} |")
    step_inner = sum(
        best.get(k, 0.0)
        for k in inner
        if k not in ("path storage: compact_tree", "compact (work + stored copy)")
    )
    # compact runs inside the filter's _keep, called from lineage_step
    step_inner += best.get("compact (work + stored copy)", 0.0)
    rest = best.get("lineage_step (all)", 0.0) - step_inner
    print(f"| Python in lineage_step (rest) | {rest:.3f} | {ns(rest)} | {rest / tot:.0%} |")
    outside = tot - best.get("lineage_step (all)", 0.0) - best.get("smoother", 0.0)
    print(
        f"| outside lineage_step (start, loop, finish) | {outside:.3f} | {ns(outside)} | "
        f"{outside / tot:.0%} |"
    )
    print(f"\n({rest / steps * 1e6:.1f} us of Python per step)\n")

    # the fused kernel's work, apart, on clouds from the run
    clouds = []
    for state in smc():
        if state.t % 50 == 25:
            clouds.append((state.t, state.x.copy(), state.y.copy(), state.theta.copy()))
    from pfsurvey.filters.buffers import CandidateBatch
    from pfsurvey.filters.kernels import kernel_rng
    from pfsurvey.filters.run import MotionModel
    from pfsurvey.filters.sampling import KLDState

    rng = np.random.default_rng(5)
    krng = kernel_rng(rng)
    motion = MotionModel(sp.model, sp.kld)
    batch = CandidateBatch(n)
    cross = tuple(fp.kernel_args()) + tuple(fp.clearance_args())
    stamp = np.full(cross[0].shape[0], -1, np.int64)
    from pfsurvey.filters.kld import n_req_table

    table = n_req_table(n, sp.kld.epsilon, sp.kld.delta)
    kst = KLDState(sp.kld, table)
    never = np.int64(1) << np.int64(62)
    parts: dict[str, float] = defaultdict(float)
    decided = [0, 0, 0]
    reps = 5
    kid = 0
    _draws(krng, 10)  # compile before timing
    _draws_trig(krng, clouds[0][3], 10)
    for ci, (t, x, y, th) in enumerate(clouds):
        m = x.size
        prev = (x, y, th, np.full(m, 1.0 / m), np.zeros(m, np.int32), np.zeros(m))
        anc = (np.empty(0), np.empty(0, np.int64), np.arange(m, dtype=np.int64))
        mp = motion.params(float(dth[t + 1]))
        cand = batch.candidates()
        out = np.empty(m, np.bool_)
        if ci == 0:  # compile these signatures before timing
            propagate(krng, 10, 0, prev, anc, mp, cand)
            if hasattr(kernels, "move_own"):
                kernels.move_own(krng, 0, 10, prev, mp, cand, False)
        for _ in range(reps):
            t0 = time.process_time()
            _draws(krng, m)
            parts["draws (2 normals)"] += time.process_time() - t0
            t0 = time.process_time()
            _draws_trig(krng, th, m)
            parts["draws + cos, sin"] += time.process_time() - t0
            t0 = time.process_time()
            propagate(krng, m, 0, prev, anc, mp, cand)
            parts["propagate (the paper's move: libm trig, bin key, stores)"] += (
                time.process_time() - t0
            )
            if hasattr(kernels, "move_own"):
                t0 = time.process_time()
                kernels.move_own(krng, 0, m, prev, mp, cand, False)
                dt = time.process_time() - t0
                parts["move_own (the lineage move: sin_cos, no bin key)"] += dt
            t0 = time.process_time()
            crosses_batch(
                batch.x0[:m], batch.y0[:m], batch.x[:m], batch.y[:m], *cross, stamp, kid, out
            )
            parts["wall test (crosses_batch)"] += time.process_time() - t0
            kid += m  # fresh move ids for the wall stamps
            np.logical_not(out, out=batch.alive[:m])
            kst.start()
            slots, sstamp, sid, kn = kst.args(m)[:4]
            t0 = time.process_time()
            kld_add(batch.keys, batch.alive, 0, m, slots, sstamp, sid, kn, never, never, table)
            parts["KLD bin count (kld_add)"] += time.process_time() - t0
        a, b = _decided(
            batch.x0[:m], batch.y0[:m], batch.x[:m], batch.y[:m], *cross[9:15], cross[17]
        )
        decided[0] += a
        decided[1] += b
        decided[2] += m
    cnt = reps * sum(c[1].size for c in clouds)
    print(
        f"The fused kernel's work apart, on {len(clouds)} clouds of the run (generations "
        f"25, 75, ...), {reps} repeats, CPU ns per particle:\n"
    )
    print("| piece | ns / particle |\n|---|---|")
    for k, v in parts.items():
        print(f"| {k} | {v / cnt * 1e9:.1f} |")
    print(
        f"\nClearance raster ({cross[13]} x {cross[14]} cells of {cross[12]:.3f} m): decides "
        f"{decided[0] / decided[2]:.1%} of the moves, the near-wall lists take "
        f"{decided[1] / decided[2]:.1%}, the wall grid the rest; walls killed "
        f"{1 - batch.alive[:m].mean():.1%} of the last cloud's moves."
    )


if __name__ == "__main__":
    main()
