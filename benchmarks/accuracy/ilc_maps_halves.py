"""ILC20 maps from half the walks, positioning of the other half (issue 6 target).

    python benchmarks/accuracy/ilc_maps_halves.py [FLOOR_DIR] [--workers 2] [--set key=value ...]

Splits the floor's walks into two halves (alternating in sorted id order). Half A is
imported and run through the whole pipeline: its ``gpmap`` is built from the PFSurvey
(PF2) trajectories, its ``gpmap_ref`` from the same walks' waypoints interpolated in time
(the ILC20 floors have no manual survey). Every WiFi scan of half B is then positioned on
both maps (`pfsurvey.maps.locate.locate_scans`) and scored against half B's waypoints
interpolated at the scan's time (only scans within the waypoints' time span).
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common.artefacts import read_role, role_records
from benchmarks.common.data import default_floor, floor_dir
from pfsurvey.config import load_config
from pfsurvey.io.building import read_truth, read_wifi, walk_dir
from pfsurvey.io.ilc import import_ilc, list_traces
from pfsurvey.maps.locate import locate_scans
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.pipeline.registry import Role

REPO = Path(__file__).resolve().parents[2]
DEFAULT = default_floor()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("floor", nargs="?", type=Path, default=DEFAULT)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--set", dest="sets", action="append", default=[], help="a config override, key=value"
    )
    a = ap.parse_args()
    a.floor = floor_dir(a.floor)
    cfg = load_config(sets=a.sets)
    print(
        f"# ILC20 maps from half A, positioning of half B\n\n"
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.node()}, "
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; "
        f"sets: {a.sets or 'none'}\n"
    )
    ids = sorted(p.stem for p in list_traces(a.floor))
    half_a, half_b = ids[0::2], ids[1::2]
    tmp = Path(tempfile.mkdtemp(prefix="pfs-ilc-halves-"))
    try:
        import_ilc(a.floor, tmp / "A_b", walks=half_a, workers=a.workers)
        import_ilc(a.floor, tmp / "B_b", walks=half_b, workers=a.workers)
        t0 = time.perf_counter()
        res = run_pipeline(
            [tmp / "A_b"], tmp / "art", cfg, scheduler="processes", workers=a.workers
        )
        print(
            f"- half A ({len(half_a)} walks) through the pipeline: {res.counts} in "
            f"{time.perf_counter() - t0:.0f} s"
        )
        maps = {}
        for role in (Role.MAP, Role.REFERENCE_MAP):
            rec = role_records(res.records, role)[0]
            name = rec["stage"]
            maps[role] = read_role(tmp / "art", rec, role)
            print(
                f"- {name}: {maps[role]['bssid'].nunique()} APs on "
                f"{len(maps[role][['x_m', 'y_m']].drop_duplicates())} grid points"
            )
        errs: dict[str, list[np.ndarray]] = {k: [] for k in maps}
        for w in half_b:
            wd = walk_dir(tmp / "B_b", w)
            if not (wd / "wifi.parquet").exists():
                continue
            wifi, truth = read_wifi(wd / "wifi.parquet"), read_truth(wd / "truth.parquet")
            tt = truth["t_ms"].to_numpy(float)
            for name, m in maps.items():
                loc = locate_scans(
                    m,
                    wifi,
                    cfg.gpmap.unheard_dbm,
                    cfg.locate.unheard_std_db,
                    cfg.locate.estimator,
                    cfg.survey_points.max_age_ms,
                )
                t = loc["t_ms"].to_numpy(float)
                inside = (t >= tt[0]) & (t <= tt[-1])
                tx = np.interp(t[inside], tt, truth["x_m"].to_numpy())
                ty = np.interp(t[inside], tt, truth["y_m"].to_numpy())
                errs[name].append(
                    np.hypot(loc["x_m"].to_numpy()[inside] - tx, loc["y_m"].to_numpy()[inside] - ty)
                )
        print("\n| map (built from half A) | scans of half B | p50 m | p90 m |\n|---|---|---|---|")
        label = {Role.MAP: "PFSurvey (PF2 trajectories)", Role.REFERENCE_MAP: "waypoint truth"}
        for name, parts in errs.items():
            e = np.concatenate(parts) if parts else np.zeros(0)
            print(
                f"| {label[name]} | {e.size} | {np.percentile(e, 50):.2f} | "
                f"{np.percentile(e, 90):.2f} |"
            )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
