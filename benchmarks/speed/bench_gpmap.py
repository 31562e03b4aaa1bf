"""Signal-map benchmarks (issue 6): speed of one floor's map, positioning, RSS90, floors.

    python benchmarks/speed/bench_gpmap.py            # everything (~1-2 min on 2 cores)
    python benchmarks/speed/bench_gpmap.py --speed    # only the 3,000 points x 200 APs timing
    python benchmarks/speed/bench_gpmap.py --traj-sd 0   # survey on the true trajectory

Speed runs on one core (BLAS limited to one thread). Accuracy uses synthetic log-distance
fields with shadowing (`pfsurvey.maps.synthetic`): a path survey whose trajectory carries a
smooth position error (a PF-like trajectory), a manual grid survey, and test walks.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd
from shapely.geometry import box
from threadpoolctl import threadpool_limits

from pfsurvey.config import GPMapConfig
from pfsurvey.maps.build import make_map
from pfsurvey.maps.floorclass import classify_floors
from pfsurvey.maps.grid import map_grid
from pfsurvey.maps.locate import locate_scans, positioning_errors
from pfsurvey.maps.rss90 import compare_maps, summarise
from pfsurvey.maps.survey import label_readings
from pfsurvey.maps.synthetic import grid_survey, serpentine_path, synthetic_aps, synthetic_walk
from pfsurvey.tasks.gpmap import manual_readings


def speed(n_aps: int = 200, repeats: int = 2) -> None:
    rng = np.random.default_rng(0)
    bounds = (0.0, 0.0, 120.0, 80.0)
    aps = synthetic_aps(rng, n_aps, bounds)
    traj, wifi = synthetic_walk(rng, aps, serpentine_path(bounds, 3.0), scan_s=1.0)
    lab = label_readings(wifi, traj, 5000)
    grid = map_grid(box(*bounds), [traj[["x_m", "y_m"]].to_numpy()], 1.0, 5.0)
    print(
        f"speed: scans {lab['scan_t_ms'].nunique()}, readings {len(lab)}, APs {n_aps}, "
        f"grid {len(grid)}"
    )
    with threadpool_limits(1):
        for support_m in [2.0] * repeats + [1.0]:  # 1 m cells: ~3,300 support points
            t0 = time.perf_counter()
            m, params, info = make_map(
                lab, grid, GPMapConfig(support_m=support_m), np.random.default_rng(0)
            )
            total = time.perf_counter() - t0
            print(
                f"  support_m {support_m:.0f}: support points {info['n_support']}, APs mapped {info['n_aps']}: "
                f"build {info['build_s']:.2f} s, hyper+fit {info['fit_s']:.2f} s, "
                f"predict {info['predict_s']:.2f} s, total {total:.2f} s (one core); "
                f"l={params['length_scale_m'].iloc[0]:.2f} m s={params['signal_std_db'].iloc[0]:.2f} dB "
                f"sn={params['noise_std_db'].iloc[0]:.2f} dB"
            )


def _pf_like(traj: pd.DataFrame, rng, sd_m: float = 0.7, corr_s: float = 20.0) -> pd.DataFrame:
    """Truth plus a smooth position error (AR(1) at the trajectory rate)."""
    dt = np.median(np.diff(traj["t_ms"])) / 1000.0
    a = np.exp(-dt / corr_s)
    e = np.zeros((len(traj), 2))
    w = rng.normal(0, sd_m * np.sqrt(1 - a * a), e.shape)
    e[0] = rng.normal(0, sd_m, 2)
    for i in range(1, len(e)):
        e[i] = a * e[i - 1] + w[i]
    return traj.assign(x_m=traj["x_m"] + e[:, 0], y_m=traj["y_m"] + e[:, 1])


def accuracy(seeds=(0, 1, 2), traj_sd_m: float = 0.7) -> None:
    rows = []
    for seed in seeds:
        rng = np.random.default_rng(100 + seed)
        bounds = (0.0, 0.0, 60.0, 40.0)
        walk_area = box(*bounds)
        aps = synthetic_aps(rng, 60, bounds, shadow_sd_db=4.0, shadow_len_m=4.0)
        cfg = GPMapConfig()
        # path survey: corridor-like rows 6 m apart, PF-like trajectory error
        traj, wifi = synthetic_walk(rng, aps, serpentine_path((1, 1, 59, 39), 6.0), noise_db=2.5)
        est = _pf_like(traj, rng, sd_m=traj_sd_m)
        lab = label_readings(wifi, est, 5000)
        grid = map_grid(
            walk_area, [est[["x_m", "y_m"]].to_numpy()], cfg.grid_m, cfg.max_dist_from_path_m
        )
        pfs, pfs_par, info = make_map(lab, grid, cfg, np.random.default_rng(0))
        # manual grid survey, 2 m spacing, 5 scans a point
        gx, gy = np.meshgrid(np.arange(1.0, 60.0, 2.0), np.arange(1.0, 40.0, 2.0))
        pts = np.c_[gx.ravel(), gy.ravel()]
        ref = manual_readings(grid_survey(rng, aps, pts, scans=5, noise_db=2.5))
        mgrid = map_grid(walk_area, [], cfg.grid_m, cfg.max_dist_from_path_m, points=pts)
        ms, ms_par, _ = make_map(ref, mgrid, cfg, np.random.default_rng(0))
        per = compare_maps(pfs, ms, cfg.grid_m)
        summ, _, _ = summarise(per)
        # the same with the latent (field) variance only: agreement of the fields themselves
        lat = compare_maps(
            pfs.assign(var_db2=pfs["var_db2"] - pfs_par["noise_std_db"].iloc[0] ** 2),
            ms.assign(var_db2=ms["var_db2"] - ms_par["noise_std_db"].iloc[0] ** 2),
            cfg.grid_m,
        )
        # test walks: along the surveyed corridors (reversed; the paper's PFS_path), between
        # them (3 m off the survey path), and the manual survey points (PFS_MS)
        walks = {
            "path": synthetic_walk(
                rng, aps, serpentine_path((1, 1, 59, 39), 6.0)[::-1], noise_db=2.5, t0_ms=9_000_000
            ),
            "off": synthetic_walk(
                rng, aps, serpentine_path((1, 4, 59, 34), 6.0), noise_db=2.5, t0_ms=19_000_000
            ),
        }
        test_pts = grid_survey(rng, aps, pts, scans=1, noise_db=2.5)
        test_wifi = test_pts.assign(scan_t_ms=test_pts["t_ms"])
        test_truth = test_pts.groupby("t_ms")[["x_m", "y_m"]].first().reset_index()
        res = {
            "seed": seed,
            "rss90_median_db": summ["median_db"].iloc[0],
            "rss90_p90_db": summ["p90_db"].iloc[0],
            "rss90_latent_median_db": lat["rss90_db"].median(),
        }
        for name, mp in (("PFS", pfs), ("MS", ms)):
            for wname, (ttraj, twifi) in walks.items():
                e = positioning_errors(
                    locate_scans(mp, twifi, cfg.unheard_dbm, 6.0, "mean", 5000), ttraj
                )
                res[f"{name}_{wname}_p50"], res[f"{name}_{wname}_p90"] = np.quantile(e, [0.5, 0.9])
            e_ms = positioning_errors(
                locate_scans(mp, test_wifi, cfg.unheard_dbm, 6.0, "mean"), test_truth
            )
            res[f"{name}_ms_p50"], res[f"{name}_ms_p90"] = np.quantile(e_ms, [0.5, 0.9])
        rows.append(res)
    df = pd.DataFrame(rows)
    pd.set_option("display.width", 200)
    print(
        "accuracy (errors in m; PFS = path-survey map, MS = manual-survey map;"
        "\n _path = test walk on the survey rows, _off = between them, _ms = manual survey points"
        " as test scans)"
    )
    print(df.round(2).to_string(index=False))
    print("mean over seeds:")
    print(df.drop(columns="seed").mean().round(2).to_string())


def floors(n_floors: int = 3, seeds=(0, 1)) -> None:
    acc = []
    for seed in seeds:
        rng = np.random.default_rng(200 + seed)
        bounds = (0.0, 0.0, 50.0, 30.0)
        aps = synthetic_aps(rng, 40 * n_floors, bounds, n_floors=n_floors, floor_loss_db=18.0)
        cfg = GPMapConfig()
        maps, tests = {}, []
        for f in range(n_floors):
            traj, wifi = synthetic_walk(
                rng, aps, serpentine_path((1, 1, 49, 29), 5.0), floor=f, t0_ms=10_000_000 * (f + 1)
            )
            lab = label_readings(wifi, traj, 5000)
            grid = map_grid(box(*bounds), [traj[["x_m", "y_m"]].to_numpy()], 1.0, 5.0)
            maps[f"F{f}"], _, _ = make_map(lab, grid, cfg, np.random.default_rng(0))
            _, twifi = synthetic_walk(
                rng,
                aps,
                serpentine_path((3, 3, 47, 27), 8.0)[::-1],
                floor=f,
                t0_ms=10_000_000 * (f + 1) + 5_000_000,
            )
            tests.append((f"F{f}", twifi))
        for f, twifi in tests:
            out = classify_floors(maps, twifi, cfg.unheard_dbm, 6.0, 5000)
            acc.append((out["floor"] == f).to_numpy())
    a = np.concatenate(acc)
    print(
        f"floor classification: {n_floors}-floor synthetic buildings x {len(seeds)}, "
        f"{a.size} test scans, accuracy {a.mean():.4f}"
    )


def simulated(seeds=(1, 2), floors_n: int = 3, traj_sd_m: float = 0.7) -> None:
    """The simulator's buildings (`pfsurvey.sim`): PFS map from two 10-min walks per floor
    (labelled on truth, and on truth + PF-like error), MS map from the floor's manual
    reference survey, test = the floor's third walk; floor classification of every test scan."""
    import tempfile
    from pathlib import Path

    from pfsurvey.floorplan.geojson import read_floorplan
    from pfsurvey.io.building import floor_dir, read_table, read_truth, read_wifi, walk_dir
    from pfsurvey.sim.build import simulate_building

    cfg = GPMapConfig()
    rows, right, total = [], 0, 0
    for seed in seeds:
        with tempfile.TemporaryDirectory() as tmp:
            meta = simulate_building(Path(tmp) / "b", seed=seed, floors=floors_n, walks_per_floor=3)
            bdir = Path(tmp) / "b"
            pfs_maps, tests = {}, {}
            for f in meta.floors:
                walkable = read_floorplan(floor_dir(bdir, f) / "floorplan.geojson").walkable
                walks = meta.walks_on(f)
                rng = np.random.default_rng(seed)
                res = {"seed": seed, "floor": f}
                wt = {
                    w: (
                        read_wifi(walk_dir(bdir, w) / "wifi.parquet"),
                        read_truth(walk_dir(bdir, w) / "truth.parquet"),
                    )
                    for w in walks
                }
                test_wifi, test_truth = wt[walks[-1]]
                tests[f] = test_wifi
                for label, sd in (("PFS_true", 0.0), ("PFS", traj_sd_m)):
                    labs, paths = [], []
                    for w in walks[:-1]:
                        wifi, truth = wt[w]
                        est = _pf_like(truth, rng, sd_m=sd) if sd > 0 else truth
                        labs.append(label_readings(wifi, est, 5000).assign(walk=w))
                        paths.append(est[["x_m", "y_m"]].to_numpy())
                    grid = map_grid(walkable, paths, cfg.grid_m, cfg.max_dist_from_path_m)
                    m, par, _ = make_map(pd.concat(labs), grid, cfg, np.random.default_rng(0))
                    e = positioning_errors(
                        locate_scans(m, test_wifi, cfg.unheard_dbm, 6.0), test_truth
                    )
                    res[f"{label}_p50"], res[f"{label}_p90"] = np.quantile(e, [0.5, 0.9])
                    if label == "PFS":
                        pfs_maps[f] = m
                        pfs, pfs_par = m, par
                ref = manual_readings(read_table(floor_dir(bdir, f) / "reference.parquet"))
                pts = ref[["x_m", "y_m"]].drop_duplicates().to_numpy()
                mgrid = map_grid(walkable, [], cfg.grid_m, cfg.max_dist_from_path_m, points=pts)
                ms, ms_par, _ = make_map(ref, mgrid, cfg, np.random.default_rng(0))
                e = positioning_errors(
                    locate_scans(ms, test_wifi, cfg.unheard_dbm, 6.0), test_truth
                )
                res["MS_p50"], res["MS_p90"] = np.quantile(e, [0.5, 0.9])
                summ, _, _ = summarise(compare_maps(pfs, ms, cfg.grid_m))
                res["rss90_median_db"], res["rss90_p90_db"] = (
                    summ["median_db"].iloc[0],
                    summ["p90_db"].iloc[0],
                )
                lat = compare_maps(
                    pfs.assign(var_db2=pfs["var_db2"] - pfs_par["noise_std_db"].iloc[0] ** 2),
                    ms.assign(var_db2=ms["var_db2"] - ms_par["noise_std_db"].iloc[0] ** 2),
                    cfg.grid_m,
                )
                res["rss90_latent_median_db"] = lat["rss90_db"].median()
                res["noise_pfs_db"] = pfs_par["noise_std_db"].iloc[0]
                res["noise_ms_db"] = ms_par["noise_std_db"].iloc[0]
                rows.append(res)
            for f, w in tests.items():
                out = classify_floors(pfs_maps, w, cfg.unheard_dbm, 6.0, 5000)
                right += int((out["floor"] == f).sum())
                total += len(out)
    df = pd.DataFrame(rows)
    print(
        f"simulator ({floors_n}-floor office buildings, seeds {list(seeds)}; errors in m; "
        f"PFS_true = survey on the true trajectory, PFS = with a {traj_sd_m} m AR(1) error; "
        "test = each floor's third walk)"
    )
    print(df.round(2).to_string(index=False))
    print(df.drop(columns=["seed", "floor"]).mean().round(2).to_string())
    print(f"floor classification (PFS maps): {right}/{total} = {right / max(total, 1):.4f}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--speed", action="store_true")
    ap.add_argument(
        "--traj-sd",
        type=float,
        default=0.7,
        help="std of the survey trajectory's smooth position error, m",
    )
    args = ap.parse_args()
    speed()
    if not args.speed:
        print(f"survey trajectory error: AR(1), sd {args.traj_sd} m, 20 s correlation")
        accuracy(traj_sd_m=args.traj_sd)
        floors()
        simulated(traj_sd_m=args.traj_sd)
