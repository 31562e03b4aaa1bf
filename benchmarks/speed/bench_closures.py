"""Benchmark: closures stage on a simulated 10-minute walk; numba OBE-DTW vs dtw-python.

Run: ``python benchmarks/speed/bench_closures.py`` (prints figures; record them in
benchmarks/results/closures.md).

The walk comes from `pfsurvey.sim.simulate_building` (1 floor, 1 walk, 600 s). Steps are
detected by `pfsurvey.steps` from the simulated IMU; the "PF1" trajectory is the ground
truth at the step times, scaled by 1.02, rotated by 2 deg and jittered (sigma 0.3 m),
which isolates the closures stage from the particle filter's run time and errors.
A closure counts as true when the true positions of its two steps are within 1.5 m
(also shown: 2.5 m);
"before validation" is the stage's ``closures_all`` table (every candidate mapped to steps).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.common.artefacts import Role, stage_for, table_name
from pfsurvey.pipeline.registry import table_for, tables_for

ROOT = Path(__file__).resolve().parents[2]

from pfsurvey.closures.dtw import obe_dtw  # noqa: E402
from pfsurvey.closures.truth import count_true_false  # noqa: E402
from pfsurvey.config import ClosuresConfig, StepsConfig  # noqa: E402
from pfsurvey.io.building import read_sensor, read_truth, walk_dir  # noqa: E402
from pfsurvey.tasks.closures import closures as closures_stage  # noqa: E402
from pfsurvey.tasks.steps import steps_from_tables  # noqa: E402


class _Ctx:
    def __init__(self, tables, wdir):
        self.tables, self.notes, self.walk_dir = tables, {}, wdir

    def read(self, stage, table=None):
        return self.tables[(stage, table or stage)]

    def note(self, k, v):
        self.notes[k] = v

    def warn(self, msg):
        print("warning:", msg)


def _truth_at(truth: pd.DataFrame, t_ms: np.ndarray) -> np.ndarray:
    tt = truth["t_ms"].to_numpy(float)
    return np.column_stack([np.interp(t_ms, tt, truth["x_m"]), np.interp(t_ms, tt, truth["y_m"])])


def bench_stage(seed: int = 0) -> None:
    from pfsurvey.sim import simulate_building

    with tempfile.TemporaryDirectory() as tmp:
        bdir = Path(tmp) / "b"
        t0 = time.perf_counter()
        meta = simulate_building(bdir, seed, floors=1, walks_per_floor=1, duration_s=600)
        print(f"simulate: {time.perf_counter() - t0:.1f} s")
        walk = meta.walks[0] if hasattr(meta, "walks") else None
        wid = walk if isinstance(walk, str) else getattr(walk, "id", None)
        if wid is None:
            wid = sorted(p.name for p in (bdir / "walks").iterdir())[0]
        wd = walk_dir(bdir, wid)
        acc = read_sensor(wd / "accel.parquet", "accel")
        gyr = read_sensor(wd / "gyro.parquet", "gyro")
        mag = read_sensor(wd / "mag.parquet", "mag")
        truth = read_truth(wd / "truth.parquet")
        steps = steps_from_tables(acc, gyr, StepsConfig())
        st = steps["t_ms"].to_numpy(np.int64)
        txy = _truth_at(truth, st)
        rng = np.random.default_rng(seed)
        a = np.deg2rad(2.0)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        c = txy.mean(axis=0)
        pxy = c + 1.02 * (txy - c) @ rot.T + rng.normal(0, 0.3, txy.shape)
        pf1 = pd.DataFrame(
            {
                "step": steps["step"],
                "t_ms": st,
                "x_m": pxy[:, 0],
                "y_m": pxy[:, 1],
                "heading_rad": steps["heading_rad"],
            }
        )
        ingest = stage_for(Role.WALK_META)
        tables = {  # what the closures stage reads: the first filter's trajectory, ...
            tables_for(Role.TRAJECTORY)[0]: pf1,
            table_for(Role.DEAD_RECKONING): steps,
            (ingest, "mag"): mag,
            (ingest, "accel"): acc,
        }
        dur = (mag["t_ms"].iloc[-1] - mag["t_ms"].iloc[0]) / 1000
        print(f"walk {wid}: {dur:.0f} s, {len(st) - 1} steps, {len(mag)} magnetometer samples")
        paper = {"gravity_tau_s": 1.0, "max_cost_ratio": 0.0}  # the paper's four rules only
        variants = [
            ("magnitude", paper),
            ("components", paper),
            ("magnitude", {"max_mean_dist_m": 1.5, **paper}),
            ("components", {"max_mean_dist_m": 1.5, **paper}),
            ("components", {}),
        ]  # the defaults: + cost rule (ours)
        for feats, extra in variants:
            cfg = ClosuresConfig(mag_features=feats, **extra)
            label = feats + "".join(f", {k}={v}" for k, v in extra.items())
            closures_stage(_Ctx(tables, wd), cfg)  # warm-up (numba cache)
            times = []
            for _ in range(3):
                ctx = _Ctx(tables, wd)
                t0 = time.perf_counter()
                out = closures_stage(ctx, cfg)
                times.append(time.perf_counter() - t0)
            cl, cand = out[table_name(Role.CLOSURES)], out[table_name(Role.CLOSURE_CANDIDATES)]
            before = out[table_name(Role.CLOSURES_BEFORE)].drop_duplicates(["step", "partner_step"])
            print(
                f"[{label}] stage time: best {min(times):.3f} s, median {np.median(times):.3f} s;"
                f" MSPs {ctx.notes['msps']}, candidates {len(cand)} (valid {int(cand['valid'].sum())});"
                f" rejected by {ctx.notes['rejected_by']}"
            )
            for tol in (1.5, 2.5):
                tb, fb = count_true_false(before, truth, tol)
                ta, fa = count_true_false(cl, truth, tol)
                print(
                    f"[{label}] true = within {tol} m: before validation true {tb}, false {fb}"
                    f" (ratio {tb / max(tb + fb, 1):.2f}); after: true {ta}, false {fa}"
                    f" (ratio {ta / max(ta + fa, 1):.2f})"
                )


def _best_of(fn, k: int = 7) -> float:
    best = float("inf")
    for _ in range(k):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_dtw() -> None:
    """Best-of-7 wall time of one alignment (random-walk sequences, 1 feature)."""
    import dtw as dtw_python

    rng = np.random.default_rng(0)
    for n, m in [(100, 300), (300, 900), (600, 1500)]:
        q = rng.normal(size=n).cumsum()
        r = rng.normal(size=m).cumsum()
        a = obe_dtw(q, r)  # compiled (or loaded from the numba cache) here

        def oracle():
            return dtw_python.dtw(
                q, r, step_pattern=dtw_python.asymmetric, open_begin=True, open_end=True
            )

        b = oracle()
        tn = _best_of(lambda: obe_dtw(q, r))
        tp = _best_of(oracle)
        same = a.distance == b.distance and np.array_equal(a.index2, b.index2)
        print(
            f"DTW {n}x{m}: numba {tn * 1e3:.2f} ms, dtw-python {tp * 1e3:.2f} ms,"
            f" speed-up {tp / tn:.1f}x, identical={same}"
        )


if __name__ == "__main__":
    bench_dtw()
    bench_stage()
