"""Simulator speed: seconds per 10-minute walk at 100 Hz (issue 3 target: < 5 s).

Usage: python benchmarks/speed/bench_sim.py [--repeat 3] [--layout office] [--rate 100]

Prints, per layout, the time to simulate one 10-minute walk in memory (route, kinematics,
IMU, magnetometer, WiFi, truth), the time for the floor set-up (layout, navigation
graph, fields), the true step count, and the wall time of a full
``simulate_building(floors=2, walks_per_floor=2, duration_s=600)`` including all writes.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from pfsurvey.config.sim import SimConfig
from pfsurvey.sim import simulate_building
from pfsurvey.sim.build import make_floors, simulate_walk, stream
from pfsurvey.sim.wifi import place_aps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--layout", action="append", default=None)
    ap.add_argument("--rate", type=int, default=100)
    args = ap.parse_args()
    cfg = SimConfig()
    for layout in args.layout or ["office", "loop", "small"]:
        t0 = time.perf_counter()
        floors = make_floors(11, 1, layout, cfg)
        aps = place_aps([f.layout for f in floors], stream(11, "aps"), cfg)
        t_setup = time.perf_counter() - t0
        times, steps = [], []
        for k in range(args.repeat):
            t0 = time.perf_counter()
            w = simulate_walk(floors[0], aps, 11, k, args.repeat, 600.0, args.rate, 0, cfg)
            times.append(time.perf_counter() - t0)
            steps.append(w["extra"]["true_steps"])
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            simulate_building(
                Path(tmp) / "B",
                seed=11,
                floors=2,
                walks_per_floor=2,
                duration_s=600.0,
                rate_hz=args.rate,
                layout=layout,
                cfg=cfg,
            )
            t_build = time.perf_counter() - t0
        print(
            f"{layout:7s} rate {args.rate} Hz: 10-min walk {min(times):.2f} s (best of {args.repeat}, "
            f"median {sorted(times)[len(times) // 2]:.2f} s), steps {steps}; floor set-up {t_setup:.2f} s; "
            f"2 floors x 2 walks written {t_build:.2f} s"
        )


if __name__ == "__main__":
    main()
