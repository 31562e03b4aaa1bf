"""PF2 with check-ins on simulated office walks: a tap every S seconds with a tap error.

    python -W ignore benchmarks/accuracy/checkin_sim.py --work DIR [--seeds 1 2 3 4 5] [--every 60]
        [--duration 600] [--tap-sigma 1.0] [--tap-dt 1.0] [--workers 1] [--set key=value ...]

One 600 s office walk per seed (`pfsurvey.sim.build.simulate_building`, as
``accuracy_pf2.py``). Check-ins are made the way a person taps: at t0 + k S (k >= 1), the
true position at a time off by N(0, tap_dt^2) s, plus N(0, tap_sigma^2) m on each axis,
written with sigma_m = tap_sigma (``numpy.random.default_rng(1000 + seed)``, so every run
taps the same). Both the walks without and with check-ins run through the pipeline to pf2
with the default config; PF2 is scored against the dense truth at every step, pooled, p50 /
p90 m.

Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd

from pfsurvey.io.building import read_truth
from pfsurvey.io.checkins import CHECKINS_FILE, write_checkins
from pfsurvey.trajectory_accuracy import trajectory_errors


def sim_taps(
    truth: pd.DataFrame, every_s: float, sigma_m: float, dt_s: float, rng: np.random.Generator
) -> pd.DataFrame:
    """Check-ins every ``every_s`` s after the walk's start, from the dense ``truth`` (t_ms,
    x_m, y_m): position at the tap time + N(0, dt_s^2) s, plus N(0, sigma_m^2) m per axis."""
    t = truth["t_ms"].to_numpy(np.float64)
    tk = np.arange(t[0] + every_s * 1000.0, t[-1] - 1000.0, every_s * 1000.0)
    te = np.clip(tk + dt_s * 1000.0 * rng.standard_normal(tk.size), t[0], t[-1])
    x = np.interp(te, t, truth["x_m"].to_numpy()) + sigma_m * rng.standard_normal(tk.size)
    y = np.interp(te, t, truth["y_m"].to_numpy()) + sigma_m * rng.standard_normal(tk.size)
    return pd.DataFrame(
        {"t_ms": tk.astype(np.int64), "x_m": x, "y_m": y, "sigma_m": sigma_m, "source": "tap"}
    )


def _score(art: Path, records: list[dict], bdirs: dict[str, Path]) -> np.ndarray:
    from benchmarks.common.artefacts import Role, read_role, role_records

    errs = []
    for r in role_records(records, Role.TRAJECTORY):
        if r.get("status") == "failed":
            continue
        est = read_role(art, r, Role.TRAJECTORY)
        tr = read_truth(bdirs[r["building"]] / "walks" / r["walk"] / "truth.parquet")
        errs.append(trajectory_errors(est, tr, "dense"))
    return np.concatenate(errs)


def main() -> None:
    from benchmarks.common.artefacts import final_stage
    from pfsurvey.config import load_config
    from pfsurvey.io.building import read_building
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.sim.build import simulate_building

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--seeds", type=int, nargs="*", default=[1, 2, 3, 4, 5])
    ap.add_argument("--every", type=float, default=60.0, help="s between check-ins")
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--tap-sigma", type=float, default=1.0, help="tap position error sd, m")
    ap.add_argument("--tap-dt", type=float, default=1.0, help="tap time error sd, s")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    plain, tapped = {}, {}
    for s in a.seeds:
        b = a.work / f"sim{s}-{a.duration:g}"
        if not (b / "building.toml").exists():
            simulate_building(
                b, s, floors=1, walks_per_floor=1, duration_s=a.duration, layout="office"
            )
        c = a.work / f"sim{s}-{a.duration:g}-ck{a.every:g}-{a.tap_sigma:g}-{a.tap_dt:g}"
        if c.exists():
            shutil.rmtree(c)
        shutil.copytree(b, c, copy_function=os.link)
        rng = np.random.default_rng(1000 + s)
        for wd in sorted((c / "walks").iterdir()):
            taps = sim_taps(read_truth(wd / "truth.parquet"), a.every, a.tap_sigma, a.tap_dt, rng)
            write_checkins(wd / CHECKINS_FILE, taps)
        plain[read_building(b).id] = b
        tapped[read_building(c).id] = c
    cfg = load_config(sets=a.sets)
    sched = "processes" if a.workers > 1 else "sync"
    print(
        f"# PF2 with simulated check-ins ({platform.node()}, {time.strftime('%Y-%m-%d')};"
        f" seeds {a.seeds}, {a.duration:g} s office walks, a tap every {a.every:g} s, tap error"
        f" {a.tap_sigma:g} m / {a.tap_dt:g} s; sets: {a.sets or 'defaults'})\n\n"
        "| check-ins | PF2 p50 / p90 m (dense truth, all steps) | wall s |\n|---|---|---|"
    )
    for name, bd in (("none", plain), (f"every {a.every:g} s", tapped)):
        t0 = time.perf_counter()
        art = a.work / ("A-" + "-".join(p.name for p in bd.values()))
        res = run_pipeline(
            list(bd.values()),
            art,
            config=cfg,
            scheduler=sched,
            workers=a.workers,
            stages=[final_stage()],
        )
        e = _score(art, res.records, bd)
        p50, p90 = np.percentile(e, [50, 90])
        print(f"| {name} | {p50:.2f} / {p90:.2f} | {time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main()
