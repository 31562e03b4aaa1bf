"""What PF2's error floor on simulated office walks is made of, with and without taps (issue 22).

    python -W ignore benchmarks/diagnostics/checkin_floor.py --work DIR [--seeds 1 2 3 4 5]
        [--filter-seeds 1 2 3 4] [--workers 1] [--taps 60:1:1 60:0.3:0.3 10:0.3:0.3 10:0.05:0]

The walks of ``accuracy/checkin_sim.py`` (one 600 s office walk per seed, in the same
``--work`` layout, so its cache is shared). The final trajectory (default config) is
scored against the dense truth at every step, and its error split:

* along / cross track (the truth's direction of travel at the step, from 0.2 s either side);
* against the truth shifted by dt (-1 .. 1 s): a step-time lag would show as a best dt != 0;
* at turns (the truth's heading changes by over 30 deg within 1 s either side) and elsewhere;
* by the kind of room the truth is in (corridor, open plan, office rooms);
* per walk;
* the mean of the trajectories of several filter seeds (``pf2.seed``): the Monte Carlo part
  of the error, which averaging independent runs takes out and the model's does not;
* taps ``EVERY:SIGMA:DT`` (s between taps, position sd m, time sd s; declared sigma_m =
  max(SIGMA, 0.1) m), made by ``checkin_sim.sim_taps``; the pipeline's check-in weight.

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

from benchmarks.accuracy.checkin_sim import sim_taps
from benchmarks.common.artefacts import Role, final_stage, read_role, role_records
from pfsurvey.io.building import read_building, read_truth
from pfsurvey.io.checkins import CHECKINS_FILE, write_checkins

#: dt grid of the lag search, ms
LAGS_MS = np.arange(-1000, 1001, 100)


def truth_at(truth: pd.DataFrame, t_ms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The dense truth (t_ms, x_m, y_m) interpolated at ``t_ms`` (ms), m."""
    tt = truth["t_ms"].to_numpy(np.float64)
    return np.interp(t_ms, tt, truth["x_m"].to_numpy()), np.interp(
        t_ms, tt, truth["y_m"].to_numpy()
    )


def decompose(est: pd.DataFrame, truth: pd.DataFrame) -> dict[str, np.ndarray]:
    """Per-step error parts of one trajectory against its dense truth.

    Returns
    -------
    dict of (T,) arrays: err (m), along and cross (signed, m; NaN while standing), turn
    (bool), room (str); and ``lag`` (len(LAGS_MS), T): the error against the truth at t + dt.
    """
    t = est["t_ms"].to_numpy(np.float64)
    ex, ey = est["x_m"].to_numpy(), est["y_m"].to_numpy()
    x, y = truth_at(truth, t)
    xa, ya = truth_at(truth, t - 200)
    xb, yb = truth_at(truth, t + 200)
    vx, vy = xb - xa, yb - ya
    speed = np.hypot(vx, vy)
    moving = speed > 0.05
    ux, uy = vx / np.maximum(speed, 1e-9), vy / np.maximum(speed, 1e-9)
    rx, ry = ex - x, ey - y
    along = np.where(moving, rx * ux + ry * uy, np.nan)
    cross = np.where(moving, -rx * uy + ry * ux, np.nan)
    x1, y1 = truth_at(truth, t - 1000)
    x2, y2 = truth_at(truth, t + 1000)
    dh = np.angle(np.exp(1j * (np.arctan2(y2 - y, x2 - x) - np.arctan2(y - y1, x - x1))))
    tt = truth["t_ms"].to_numpy(np.float64)
    room = truth["room"].to_numpy(object)[np.clip(np.searchsorted(tt, t), 0, tt.size - 1)]
    lag = np.array([np.hypot(ex - a, ey - b) for a, b in (truth_at(truth, t + d) for d in LAGS_MS)])
    return {
        "err": np.hypot(rx, ry),
        "along": along,
        "cross": cross,
        "turn": np.abs(dh) > np.radians(30),
        "room": np.array([_room_kind(str(r)) for r in room]),
        "lag": lag,
    }


def _room_kind(name: str) -> str:
    return name if name in ("corridor", "open_plan") else "rooms"


def _p(a: np.ndarray) -> str:
    a = a[np.isfinite(a)]
    return " / ".join(f"{v:.2f}" for v in np.percentile(a, [50, 90])) if a.size else "-"


def _run(
    bdirs: list[Path], art: Path, sets: list[str], workers: int
) -> dict[tuple[str, str], pd.DataFrame]:
    """(building, walk) -> final trajectory, the pipeline run to the final stage."""
    from pfsurvey.config import load_config
    from pfsurvey.pipeline.graph import run_pipeline

    res = run_pipeline(
        bdirs,
        art,
        config=load_config(sets=sets),
        scheduler="processes" if workers > 1 else "sync",
        workers=workers,
        stages=[final_stage()],
    )
    return {
        (r["building"], r["walk"]): read_role(art, r, Role.TRAJECTORY)
        for r in role_records(res.records, Role.TRAJECTORY)
        if r.get("status") != "failed"
    }


def main() -> None:
    from pfsurvey.sim.build import simulate_building

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--seeds", type=int, nargs="*", default=[1, 2, 3, 4, 5])
    ap.add_argument("--filter-seeds", type=int, nargs="*", default=[1, 2, 3, 4])
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument(
        "--taps", nargs="*", default=["60:1:1", "60:0.3:0.3", "10:0.3:0.3", "10:0.05:0"]
    )
    ap.add_argument("--workers", type=int, default=1)
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    plain: list[Path] = []
    for s in a.seeds:
        b = a.work / f"sim{s}-{a.duration:g}"
        if not (b / "building.toml").exists():
            simulate_building(
                b, s, floors=1, walks_per_floor=1, duration_s=a.duration, layout="office"
            )
        plain.append(b)
    truths = {
        (read_building(b).id, wd.name): read_truth(wd / "truth.parquet")
        for b in plain
        for wd in sorted((b / "walks").iterdir())
    }
    print(
        f"# PF2's error floor on simulated office walks ({platform.node()}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load "
        + ", ".join(f"{x:.1f}" for x in os.getloadavg())
        + f"; seeds {a.seeds}, {a.duration:g} s walks, default config)\n"
    )
    art = a.work / ("A-" + "-".join(p.name for p in plain))
    t0 = time.perf_counter()
    runs = {
        k: _run(plain, art, [f"pf2.seed={k}"] if k != 1 else [], a.workers) for k in a.filter_seeds
    }
    base = runs[a.filter_seeds[0]]
    parts = {w: decompose(base[w], truths[w]) for w in base}
    cat = {
        k: np.concatenate([p[k] for p in parts.values()])
        for k in ("err", "along", "cross", "turn", "room")
    }
    lag = np.concatenate([p["lag"] for p in parts.values()], axis=1)
    e = cat["err"]
    print(
        f"Pipeline runs: {time.perf_counter() - t0:.0f} s. Error p50 / p90, m, pooled over the walks' steps:\n"
    )
    print("| part | steps | p50 / p90 m |\n|---|---|---|")
    print(f"| all (filter seed {a.filter_seeds[0]}) | {e.size} | {_p(e)} |")
    print(
        f"| along track, abs | | {_p(np.abs(cat['along']))} (mean {np.nanmean(cat['along']):+.3f}) |"
    )
    print(
        f"| cross track, abs | | {_p(np.abs(cat['cross']))} (mean {np.nanmean(cat['cross']):+.3f}) |"
    )
    p90s = np.percentile(lag, 90, axis=1)
    best = int(np.argmin(p90s))
    print(f"| truth shifted by the best dt ({LAGS_MS[best]:+d} ms) | | {_p(lag[best])} |")
    for name, sel in (("at turns", cat["turn"]), ("elsewhere", ~cat["turn"])):
        print(f"| {name} ({sel.mean():.0%} of steps) | {sel.sum()} | {_p(e[sel])} |")
    for kind in ("corridor", "open_plan", "rooms"):
        sel = cat["room"] == kind
        print(f"| in {kind} ({sel.mean():.0%}) | {sel.sum()} | {_p(e[sel])} |")
    for w, p in parts.items():
        print(f"| walk {w[1]} of {w[0]} | {p['err'].size} | {_p(p['err'])} |")
    for k in a.filter_seeds[1:]:
        ek = np.concatenate([decompose(runs[k][w], truths[w])["err"] for w in base])
        print(f"| filter seed {k} | | {_p(ek)} |")
    for m in range(2, len(a.filter_seeds) + 1):
        em = []
        for w in base:
            mx = np.mean([runs[k][w]["x_m"].to_numpy() for k in a.filter_seeds[:m]], axis=0)
            my = np.mean([runs[k][w]["y_m"].to_numpy() for k in a.filter_seeds[:m]], axis=0)
            x, y = truth_at(truths[w], base[w]["t_ms"].to_numpy(np.float64))
            em.append(np.hypot(mx - x, my - y))
        print(f"| mean of filter seeds {a.filter_seeds[:m]} | | {_p(np.concatenate(em))} |")
    print("\n| lag dt ms | " + " | ".join(f"{d:+d}" for d in LAGS_MS[::2]) + " |")
    print("|---|" + "---|" * len(LAGS_MS[::2]))
    print("| p90 m | " + " | ".join(f"{v:.2f}" for v in p90s[::2]) + " |")
    print("\nTaps (`EVERY:SIGMA:DT`), the pipeline's check-in weight, default config:\n")
    print("| taps | PF2 p50 / p90 m | at the taps p50 / p90 m |\n|---|---|---|")
    for spec in a.taps:
        every, sigma, dt = (float(v) for v in spec.split(":"))
        tapped, taps = [], {}
        for i, b in enumerate(plain):
            c = a.work / f"{b.name}-floor{every:g}-{sigma:g}-{dt:g}"
            if c.exists():
                shutil.rmtree(c)
            shutil.copytree(b, c, copy_function=os.link)
            rng = np.random.default_rng(1000 + a.seeds[i])
            for wd in sorted((c / "walks").iterdir()):
                key = (read_building(c).id, wd.name)
                ck = sim_taps(truths[key], every, sigma, dt, rng)
                ck["sigma_m"] = max(sigma, 0.1)
                write_checkins(wd / CHECKINS_FILE, ck)
                taps[key] = ck
            tapped.append(c)
        got = _run(tapped, a.work / ("A-" + "-".join(p.name for p in tapped)), [], a.workers)
        et = np.concatenate([decompose(got[w], truths[w])["err"] for w in got])
        at = []
        for w, ck in taps.items():
            t = got[w]["t_ms"].to_numpy(np.float64)
            tx, ty = truth_at(truths[w], ck["t_ms"].to_numpy(np.float64))
            at.append(
                np.hypot(
                    np.interp(ck["t_ms"], t, got[w]["x_m"]) - tx,
                    np.interp(ck["t_ms"], t, got[w]["y_m"]) - ty,
                )
            )
        print(f"| {spec} | {_p(et)} | {_p(np.concatenate(at))} |", flush=True)


if __name__ == "__main__":
    main()
