"""Where PF1's and PF2's per-step time goes inside `run_filter` (issue 16).

    python benchmarks/speed/profile_filter.py [--work DIR] [--repeat 3] [--n-max 32866 16433]

Simulates one office walk like `bench_pf2.py` (seed 1, 630 s at 100 Hz, start heading given;
kept under ``--work``), runs the pipeline up to ``closures`` (sync), then runs PF1 (default
config) and PF2 (each ``--n-max``) on one core, after a warm-up, with every piece of the
filter step wrapped by a timer: the alias table, `propagate` (ancestor draw, move, KLD bin
key), the wall-crossing test, the PF2 hook (its straight-line part: room lookup and
`parallel_angle`; its closure part: the ancestor trace and the closure weights), the KLD
stopping rule (`kld_truncate`), `compact`, the depletion recovery and the rest (Python per
batch and per step). The wrappers cost a few microseconds a call; the total is also
printed unwrapped. Times are the best of ``--repeat`` runs per piece (seconds per walk).
"""

from __future__ import annotations

import argparse
import os
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402


class Timers:
    """Named accumulating timers; ``wrap(name, fn)`` times every call of ``fn``."""

    def __init__(self):
        self.t: dict[str, float] = defaultdict(float)
        self.n: dict[str, int] = defaultdict(int)

    def wrap(self, name, fn):
        def f(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.t[name] += time.perf_counter() - t0
                self.n[name] += 1

        return f


def _setup(work: Path):
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.sim import simulate_building

    bdir, art = work / "b", work / "art"
    if not (bdir / "building.toml").exists():
        simulate_building(
            bdir,
            seed=1,
            floors=1,
            walks_per_floor=1,
            duration_s=630.0,
            rate_hz=100,
            layout="office",
            start_heading="given",
        )
    from benchmarks.speed.bench_pf2 import PF2_INPUTS, _load

    res = run_pipeline([bdir], art, scheduler="sync", stages=PF2_INPUTS)
    assert res.ok, res.failed

    return _load(bdir, art)


def _instrumented(fn, timers: Timers, split: bool = False):
    """Run ``fn()`` with the filter's pieces wrapped by ``timers``; restore them after.
    ``split``: no fused step (`run.select_args` says None), so that propagate, the wall test
    and the KLD rule are timed apart on every step."""
    import pfsurvey.filters.keeping as keeping
    import pfsurvey.filters.pf2_hooks as ph
    import pfsurvey.filters.recovery as rc
    import pfsurvey.filters.run as run
    import pfsurvey.filters.sampling as sa
    from pfsurvey.floorplan.model import Floorplan

    saved = []

    def patch(obj, name, label):
        orig = getattr(obj, name)
        saved.append((obj, name, orig))
        setattr(obj, name, timers.wrap(label, orig))

    orig_cf = run.crossing_fn
    saved.append((run, "crossing_fn", orig_cf))
    run.crossing_fn = lambda fp: timers.wrap("crossing test", orig_cf(fp))
    patch(run, "alias_table", "alias table")
    patch(run, "propagate", "propagate (draw, move, bin key)")
    patch(keeping, "compact", "compact")
    patch(run, "recover", "recovery")
    patch(sa, "kld_truncate", "KLD rule (kld_truncate)")
    patch(ph.PF2Hook, "weight", "hook weight (all)")
    patch(Floorplan, "room_index", "  hook: room_index")
    patch(ph, "_angle_logw", "  hook: angle log-weight")
    patch(Floorplan, "parallel_angle", "  hook: parallel_angle (incl. room_index)")
    patch(ph.PF2Hook, "_ancestors", "  hook: closure ancestor trace")
    patch(ph, "_closure_logw", "  hook: closure log-weight")
    patch(ph, "_exp_floor", "  hook: exp")
    patch(ph.PF2Hook, "accept", "hook accept")
    patch(run, "draw_until", "draw_until (all batches)")
    patch(run, "propagate_select", "fused step (draw, move, wall test, KLD rule)")
    patch(run, "draw_until_select", "draw_until_select (all batches)")
    if split:
        saved.append((run, "select_args", run.select_args))
        run.select_args = lambda fp: None
    del rc
    try:
        t0 = time.perf_counter()
        fn()
        timers.t["TOTAL run_filter"] += time.perf_counter() - t0
    finally:
        for obj, name, orig in reversed(saved):
            setattr(obj, name, orig)


def _filters(steps, straight, clos, meta, fp, n_max_list):
    """name -> () -> run_filter call (history discarded)."""
    from pfsurvey.config import PF1Config, PF2Config
    from pfsurvey.filters.pf2_hooks import PF2Hook, closure_partners
    from pfsurvey.filters.specs import filter_specs

    dth = steps["dtheta_rad"].to_numpy(np.float64)
    T = len(steps)
    rows = {int(s): i for i, s in enumerate(steps["step"].to_numpy(np.int64))}
    st = np.array([rows.get(int(s), -1) for s in clos["step"]], np.int64)
    ps = np.array([rows.get(int(s), -1) for s in clos["partner_step"]], np.int64)
    partners = closure_partners(st, ps, T)
    out = {}

    def mk(cfg, hooked):

        from pfsurvey.filters import run as run_mod

        specs = filter_specs(cfg, 0.75, meta.start_x_m, meta.start_y_m, meta.start_heading_rad)

        def go():
            hook = None
            if hooked:
                hook = PF2Hook.from_config(cfg, fp, straight["straight"].to_numpy(bool), partners)
            return run_mod.run_filter(
                dth,
                fp,
                np.random.default_rng(1),
                **specs.kwargs(),
                hook=hook,
                store_dtype=np.float32 if getattr(cfg, "store_float32", False) else np.float64,
            )

        return go

    out["PF1"] = mk(PF1Config(), False)
    for n in n_max_list:
        out[f"PF2 n_max={n}"] = mk(replace(PF2Config(), n_max=n), True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", type=Path, default=Path("/tmp/pfs-profile-filter"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n-max", type=int, nargs="*", default=[32866, 16433])
    ap.add_argument("--split", action="store_true", help="time the pieces of the fused step apart")
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass
    steps, straight, clos, meta, fp = _setup(args.work)
    runs = _filters(steps, straight, clos, meta, fp, args.n_max)
    for go in runs.values():
        go()  # warm-up (JIT caches)
    print(
        f"# run_filter time split ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"one core, load {os.getloadavg()[0]:.1f}; {len(steps) - 1} steps, "
        f"{int(straight['straight'].sum())} straight, {clos['step'].nunique()} closure steps)\n"
    )
    for name, go in runs.items():
        plain = []
        best: dict[str, float] = {}
        calls: dict[str, int] = {}
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            h = go()
            plain.append(time.perf_counter() - t0)
            tm = Timers()
            _instrumented(go, tm, args.split)
            for k, v in tm.t.items():
                best[k] = min(best.get(k, np.inf), v)
                calls[k] = tm.n[k]
        mean_n = float(h.counts().mean())
        print(f"## {name}: {min(plain):.3f} s best unwrapped, mean particles {mean_n:.0f}\n")
        print("| piece | s (best) | calls | share of run_filter |\n|---|---|---|---|")
        tot = best["TOTAL run_filter"]
        inner = ("crossing test", "propagate (draw, move, bin key)", "hook weight (all)")
        inner += ("KLD rule (kld_truncate)", "fused step (draw, move, wall test, KLD rule)")
        loop = best.get("draw_until (all batches)", 0.0)
        loop += best.get("draw_until_select (all batches)", 0.0)
        for k in sorted(best, key=lambda k: (k.startswith("  "), -best[k])):
            if k == "TOTAL run_filter":
                continue
            print(f"| {k} | {best[k]:.3f} | {calls[k]} | {best[k] / tot:.0%} |")
        py = loop - sum(best.get(k, 0.0) for k in inner)
        print(f"| Python in draw_until(_select) batches (rest) | {py:.3f} | | {py / tot:.0%} |")
        out = (
            tot
            - loop
            - sum(best.get(k, 0.0) for k in ("alias table", "compact", "recovery", "hook accept"))
        )
        print(f"| Python per step outside draw_until | {out:.3f} | | {out / tot:.0%} |")
        print(f"| TOTAL (wrapped) | {tot:.3f} | | 100% |\n")


if __name__ == "__main__":
    main()
