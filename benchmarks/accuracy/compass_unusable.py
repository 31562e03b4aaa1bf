"""A steel building: does a compass that is badly wrong mislead the filters? (issue 12 target)

    python -W ignore benchmarks/accuracy/compass_unusable.py [--seeds 21 22 23] [--duration 300]
        [--anomaly-sd 25] [--dipole-area 6]

Simulates one office walk per seed with much stronger magnetic anomalies than the default
simulator (smooth anomaly sd ``--anomaly-sd`` uT per component and a dipole per
``--dipole-area`` m², so the field strength swings like the steel-and-concrete office of the
issue), start heading withheld, and runs it through PF2 twice: with the default
``steps.heading_source = "auto"`` and with ``"none"`` (a uniform start heading, the paper).
Prints the compass's own error, the heading source the estimate chose, and PF2's p50/p90
error against the truth for both. Target: the compass run no worse than the uniform one.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common.artefacts import final_method, final_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="*", default=[21, 22, 23])
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--anomaly-sd", type=float, default=25.0)
    ap.add_argument("--dipole-area", type=float, default=6.0)
    args = ap.parse_args()

    from dataclasses import replace

    from pfsurvey.config import load_config
    from pfsurvey.io.building import read_sensor, read_table
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.sim.build import simulate_building
    from pfsurvey.steps import compass as C
    from pfsurvey.trajectory_accuracy import evaluate

    sim = replace(
        load_config().sim, mag_anomaly_sd_ut=args.anomaly_sd, mag_dipole_area_m2=args.dipole_area
    )
    print(
        f"# Unusable compass ({time.strftime('%Y-%m-%d')}; anomaly sd {args.anomaly_sd:g} uT, "
        f"a dipole per {args.dipole_area:g} m², {args.duration:g} s walks)\n"
    )
    print(
        "| seed | field uT p5-p95 | compass abs error p50 / p90 deg | source (auto) | "
        "PF2 auto p50 / p90 m | PF2 uniform p50 / p90 m |\n|---|---|---|---|---|---|"
    )
    tot = {"auto": [], "none": []}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            bdir = Path(tmp) / f"b{seed}"
            meta = simulate_building(
                bdir, seed, floors=1, walks_per_floor=1, duration_s=args.duration, cfg=sim
            )
            w, f = meta.walks[0]
            wd = bdir / "walks" / w
            acc, mag = (
                read_sensor(wd / "accel.parquet", "accel"),
                read_sensor(wd / "mag.parquet", "mag"),
            )
            tr = read_table(wd / "truth.parquet")
            tm = mag["t_ms"].to_numpy()
            az, strength, _ = C.mag_azimuth(
                tm,
                mag[["x", "y", "z"]].to_numpy(),
                acc["t_ms"].to_numpy(),
                acc[["x", "y", "z"]].to_numpy(),
            )
            vx = np.gradient(np.interp(tm, tr["t_ms"], tr["x_m"]))
            vy = np.gradient(np.interp(tm, tr["t_ms"], tr["y_m"]))
            mv = np.hypot(vx, vy) > 0.005
            err = np.degrees(
                np.abs(C.wrap(C.floor_heading(az, meta.north_of(f)) - np.arctan2(vy, vx)))
            )[mv]
            row, src = {}, None
            for mode in ("auto", "none"):
                art = Path(tmp) / f"a{seed}-{mode}"
                res = run_pipeline(
                    [bdir],
                    art,
                    config=load_config(sets=[f'steps.heading_source="{mode}"']),
                    scheduler="sync",
                    stages=[final_stage()],
                )
                assert res.ok, res.failed
                ev = {e["method"]: e for e in evaluate(art, keep_errors=True)["walks"]}
                row[mode] = ev[final_method()]
                tot[mode].append(row[mode]["errors"])
                if mode == "auto":
                    src = row[mode]["heading_source"]
            print(
                f"| {seed} | {np.percentile(strength, 5):.0f}-{np.percentile(strength, 95):.0f} | "
                f"{np.percentile(err, 50):.0f} / {np.percentile(err, 90):.0f} | {src} | "
                f"{row['auto']['error_p50_m']:.2f} / {row['auto']['error_p90_m']:.2f} | "
                f"{row['none']['error_p50_m']:.2f} / {row['none']['error_p90_m']:.2f} |"
            )
    a, n = np.concatenate(tot["auto"]), np.concatenate(tot["none"])
    print(
        f"| all | | | | {np.percentile(a, 50):.2f} / {np.percentile(a, 90):.2f} | "
        f"{np.percentile(n, 50):.2f} / {np.percentile(n, 90):.2f} |"
    )


if __name__ == "__main__":
    main()
