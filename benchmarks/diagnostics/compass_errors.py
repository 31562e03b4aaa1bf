"""How wrong is the compass? Simulated walks beside the real ILC20 ones, and the heading estimate.

    python -W ignore benchmarks/diagnostics/compass_errors.py [--sim-seeds 1 2 3] [--duration 300]
        [--floors site1/F1 site2/F8] [--data DIR | $PFSURVEY_ILC20]

Per-sample compass error = the compass heading of the phone's +y axis in the floor frame
(`pfsurvey.steps.compass`) minus the walking direction:

* simulated walks (`pfsurvey.sim.build.simulate_building`, office layout, default sim
  config): the magnetometer's tilt-compensated heading against the true walking direction
  of the dense truth (moving samples only);
* ILC20: the rotation vector's and the magnetometer's headings against the direction of the
  waypoint segments of 3 m or more (the middle 60 % of each segment's time), which also
  counts the surveyor's own wandering between two clicks, so it overstates the compass error.

It also scores the walk-level estimate (`walk_heading`): the start-heading error against the
truth (simulated walks; ILC20: the median, over the walk, of the estimated heading process
against the waypoint segments), how often it gives "none", and its sd. Prints Markdown.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common.data import ILC20, add_data_argument, data_dir


def _pct(a, qs=(50, 90, 99)) -> str:
    a = np.degrees(np.abs(np.asarray(a)))
    return " / ".join(f"{np.percentile(a, q):.1f}" for q in qs) + f" | {np.mean(a > 60):.1%}"


def sim_errors(seeds, duration):
    from pfsurvey.io.building import read_sensor, read_table
    from pfsurvey.sim.build import simulate_building
    from pfsurvey.steps import compass as C
    from pfsurvey.steps.pdr import pdr_table

    errs, starts, nones, sigmas = [], [], 0, []
    for sd in seeds:
        with tempfile.TemporaryDirectory() as tmp:
            meta = simulate_building(tmp, sd, floors=1, walks_per_floor=1, duration_s=duration)
            w, f = meta.walks[0]
            wd = Path(tmp) / "walks" / w
            acc = read_sensor(wd / "accel.parquet", "accel")
            gyr = read_sensor(wd / "gyro.parquet", "gyro")
            mag = read_sensor(wd / "mag.parquet", "mag")
            tr = read_table(wd / "truth.parquet")
            ta, xa = acc["t_ms"].to_numpy(), acc[["x", "y", "z"]].to_numpy()
            tm, xm = mag["t_ms"].to_numpy(), mag[["x", "y", "z"]].to_numpy()
            az, _, _ = C.mag_azimuth(tm, xm, ta, xa)
            h = C.floor_heading(az, meta.north_of(f))
            tx = np.interp(tm, tr["t_ms"], tr["x_m"])
            ty = np.interp(tm, tr["t_ms"], tr["y_m"])
            vx, vy = np.gradient(tx), np.gradient(ty)
            moving = np.hypot(vx, vy) > 0.5 * np.median(np.hypot(vx, vy)[np.hypot(vx, vy) > 0])
            errs.append(C.wrap(h - np.arctan2(vy, vx))[moving])
            st = pdr_table(
                ta,
                xa,
                gyr["t_ms"].to_numpy(),
                gyr[["x", "y", "z"]].to_numpy(),
                gyro_bias_at_rest=True,
                position_lag_steps=0.5,
            )
            est, _ = C.walk_heading(
                st["t_event_ms"].to_numpy(),
                st["dtheta_rad"].to_numpy(),
                meta.north_of(f),
                accel=(ta, xa),
                mag=(tm, xm),
                sigma_floor_deg=10.0,
            )
            import tomllib

            true0 = tomllib.loads((wd / "walk.toml").read_text())["extra"]["true_start_heading_rad"]
            if est.usable:
                starts.append(C.wrap(est.start_rad - true0))
                sigmas.append(est.sigma_rad)
            else:
                nones += 1
    return np.concatenate(errs), np.array(starts), nones, np.array(sigmas)


def ilc_errors(floor_dir: Path):
    from pfsurvey.io.ilc import ILC_NORTH_DEG, list_traces, parse_trace
    from pfsurvey.steps import compass as C
    from pfsurvey.steps.pdr import pdr_table

    out = {"rotvec": [], "compass": []}
    walk_err = {"rotvec": [], "compass": []}
    nones = {"rotvec": 0, "compass": 0}
    sig = {"rotvec": [], "compass": []}
    for path in list_traces(floor_dir):
        tr = parse_trace(path)
        ta, xa = tr.accel
        st = pdr_table(ta, xa, *tr.gyro, gyro_bias_at_rest=True, position_lag_steps=0.5)
        rows, yaw = st["t_event_ms"].to_numpy(), np.cumsum(st["dtheta_rad"].to_numpy())
        wp = tr.waypoints

        def truth_at(t):
            res = np.full(t.size, np.nan)
            for i in range(len(wp) - 1):
                dx = wp.x_m.iloc[i + 1] - wp.x_m.iloc[i]
                dy = wp.y_m.iloc[i + 1] - wp.y_m.iloc[i]
                if math.hypot(dx, dy) < 3:
                    continue
                t0, t1 = wp.t_ms.iloc[i], wp.t_ms.iloc[i + 1]
                sel = (t > t0 + 0.2 * (t1 - t0)) & (t < t1 - 0.2 * (t1 - t0))
                res[sel] = math.atan2(dy, dx)
            return res

        for src in ("rotvec", "compass"):
            if src == "rotvec":
                if tr.rotvec is None:
                    continue
                t, q = tr.rotvec
                h = C.floor_heading(C.rotvec_azimuth(q), ILC_NORTH_DEG)
                est, _ = C.walk_heading(
                    rows,
                    st["dtheta_rad"].to_numpy(),
                    ILC_NORTH_DEG,
                    accel=(ta, xa),
                    rotvec=tr.rotvec,
                    prefer="rotvec",
                    sigma_floor_deg=10.0,
                )
            else:
                if tr.mag is None:
                    continue
                t, m = tr.mag
                h = C.floor_heading(C.mag_azimuth(t, m, ta, xa)[0], ILC_NORTH_DEG)
                est, _ = C.walk_heading(
                    rows,
                    st["dtheta_rad"].to_numpy(),
                    ILC_NORTH_DEG,
                    accel=(ta, xa),
                    mag=tr.mag,
                    prefer="compass",
                    sigma_floor_deg=10.0,
                )
            tru = truth_at(t)
            e = C.wrap(h - tru)
            out[src].append(e[np.isfinite(e)])
            if not est.usable:
                nones[src] += 1
                continue
            sig[src].append(est.sigma_rad)
            proc = C.wrap(est.start_rad + np.interp(t, rows, yaw) - tru)
            proc = proc[np.isfinite(proc)]
            if proc.size:
                walk_err[src].append(float(np.median(proc)))
    return out, walk_err, nones, sig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sim-seeds", type=int, nargs="*", default=[1, 2, 3])
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--floors", nargs="*", default=["site1/F1", "site2/F8"])
    add_data_argument(ap, ILC20)
    args = ap.parse_args()
    args.data = data_dir(args.data, ILC20)
    print(f"# Compass errors ({time.strftime('%Y-%m-%d')})\n")
    print("| data | source | per-sample abs error p50 / p90 / p99 deg | share > 60 deg |")
    print("|---|---|---|---|")
    e, starts, nones, sig = sim_errors(args.sim_seeds, args.duration)
    print(
        f"| simulated office, seeds {args.sim_seeds}, {args.duration:g} s | magnetometer | "
        f"{_pct(e)} |"
    )
    walk_rows = [
        f"| simulated ({len(args.sim_seeds)} walks) | magnetometer | "
        f"{_pct(starts, (50, 90, 100)).split(' |')[0] if starts.size else '-'} | "
        f"{nones} | {np.degrees(np.median(sig)) if sig.size else float('nan'):.1f} |"
    ]
    for fl in args.floors:
        out, walk_err, nn, sg = ilc_errors(args.data / fl)
        for src in ("rotvec", "compass"):
            if out[src]:
                name = "rotation vector" if src == "rotvec" else "magnetometer"
                print(f"| ILC20 {fl} | {name} | {_pct(np.concatenate(out[src]))} |")
                we = np.radians(np.array(walk_err[src]))
                walk_rows.append(
                    f"| ILC20 {fl} ({len(walk_err[src]) + nn[src]} walks) | {name} | "
                    f"{_pct(we, (50, 90, 100)).split(' |')[0]} | {nn[src]} | "
                    f"{np.degrees(np.median(sg[src])):.1f} |"
                )
    print(
        "\nWalk-level estimate (`walk_heading`): heading error p50 / p90 / max deg (simulated: "
        "start heading against the truth; ILC20: median of the estimated heading against the "
        "waypoint segments), walks with source none, median sd deg\n"
    )
    print("| data | source | error p50 / p90 / max deg | none | sd deg |\n|---|---|---|---|---|")
    print("\n".join(walk_rows))


if __name__ == "__main__":
    main()
