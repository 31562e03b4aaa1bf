"""Accuracy on the IPIN 2023 track 3 GetSensorData logs (issue 22): check-in taps given,
scored at the other taps.

    python -W ignore benchmarks/accuracy/accuracy_ipin.py --data DIR [--checkins every:2]
        [--work DIR] [--scheduler processes] [--workers 2] [--set key=value ...] [--per-walk]

``--data`` (or the environment variable ``PFSURVEY_IPIN2023``) is the data set's directory
with ``logs/*.txt`` (Torres-Sospedra et al., Datasets and Supporting Materials for the IPIN
2023 Competition Track 3 (Smartphone-based, off-site), Zenodo 2023,
doi:10.5281/zenodo.8362205; it is not part of this repository). There is no floorplan:
the logs are imported with ``--no-floorplan`` (`pfsurvey.io.gsd_import.import_gsd`; POSI
floor 0 -> F0, -2 -> Fm2; the floor-changing trial is split), the pipeline runs up to
``pf2``, and every method is scored at the taps that were NOT given to it: the start (the
first tap) and the check-ins (``checkins.parquet``, chosen by ``--checkins``) are left out
of the score. Methods:

* ``pdr``, ``pf1``, ``pf2``: the pipeline's trajectories (PF2 weighs the check-ins once
  that lands; until then it uses the start only, so its figure is the start-only one);
* ``pdr+taps``: the baseline of the ILC20 toolkit's ``correct_positions``, written here:
  the PDR trajectory between two consecutive given taps is rotated and scaled so that it
  starts and ends on them (after the last given tap, the last segment's rotation and scale
  go on from it).

``--work`` keeps the building and artefact directories (a rerun with other ``--set`` or
``--checkins`` recomputes only what that changes; the import is redone when ``--checkins``
changes). Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.common.artefacts import filter_methods, final_stage

FLOOR_MAP = "0=F0,-2=Fm2"
#: PDR, the toolkit's baseline on it, then the filters (pipeline order)
METHODS = ("pdr", "pdr+taps", *filter_methods())


def import_logs(data: Path, bdir: Path, checkins: str) -> None:
    from pfsurvey.io.checkins import parse_checkin_mode
    from pfsurvey.io.gsd_import import GsdOptions, import_gsd, parse_floor_map

    logs = sorted((data / "logs").glob("*.txt"))
    if not logs:
        raise SystemExit(f"{data / 'logs'}: no *.txt logs")
    rep = import_gsd(
        logs,
        bdir,
        GsdOptions(
            floor_map=parse_floor_map(FLOOR_MAP),
            no_floorplan=True,
            checkins=parse_checkin_mode(checkins),
            building="ipin2023",
            posi_building="100",
        ),
    )
    for name, err in rep.failed:
        print(f"FAILED {name}: {err}")
    print(
        f"imported {len(rep.imported)} walks from {len(logs)} logs in {rep.elapsed_s:.1f} s "
        f"(floors {', '.join(rep.floors)})\n"
    )


def trajectories(art: Path) -> dict[str, dict[str, pd.DataFrame]]:
    """walk -> method -> trajectory (t_ms, x_m, y_m) for pdr, pf1, pf2."""
    from pfsurvey.pipeline.view import RunView
    from pfsurvey.trajectory_accuracy import method_scores

    view = RunView(art)
    by_walk: dict[str, dict[str, dict]] = {}
    for r in view.records():
        if r["status"] in ("ok", "cached") and r.get("walk"):
            m = view.manifest(r)
            if m is not None:
                by_walk.setdefault(r["walk"], {})[r["stage"]] = r
    out: dict[str, dict[str, pd.DataFrame]] = {}
    for w, stages in by_walk.items():
        for stage, sc in method_scores():
            name = sc.method_name()
            rec = stages.get(stage)
            if name not in METHODS or rec is None:
                continue
            p = view.table_path(rec, sc.table)
            if p.exists():
                df = pd.read_parquet(p).sort_values("t_ms")
                out.setdefault(w, {})[name] = df[["t_ms", "x_m", "y_m"]]
    return out


def pdr_with_taps(pdr: pd.DataFrame, given: pd.DataFrame) -> pd.DataFrame:
    """The ``correct_positions`` baseline: PDR segments rotated and scaled onto the taps.

    Parameters
    ----------
    pdr : DataFrame
        t_ms, x_m, y_m of the PDR trajectory (time-sorted).
    given : DataFrame
        t_ms, x_m, y_m of the given taps (the start first), time-sorted.

    Returns
    -------
    DataFrame
        t_ms, x_m, y_m: the corrected trajectory at the PDR's times.
    """
    t = pdr["t_ms"].to_numpy(float)
    z = pdr["x_m"].to_numpy() + 1j * pdr["y_m"].to_numpy()
    tg = given["t_ms"].to_numpy(float)
    pg = given["x_m"].to_numpy() + 1j * given["y_m"].to_numpy()
    zg = np.interp(tg, t, z.real) + 1j * np.interp(tg, t, z.imag)
    out = z - zg[0] + pg[0]  # before the second tap: the start's translation
    ratio = 1.0 + 0j
    for i in range(len(tg) - 1):
        dz = zg[i + 1] - zg[i]
        if abs(dz) > 1e-6:
            ratio = (pg[i + 1] - pg[i]) / dz
        sel = (t >= tg[i]) & (t <= tg[i + 1])
        out[sel] = pg[i] + (z[sel] - zg[i]) * ratio
    if len(tg) > 1:
        sel = t > tg[-1]
        out[sel] = pg[-1] + (z[sel] - zg[-1]) * ratio
    return pd.DataFrame({"t_ms": pdr["t_ms"].to_numpy(), "x_m": out.real, "y_m": out.imag})


def score(bdir: Path, art: Path) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, str]]:
    """walk -> method -> errors (m) at the taps not given; and walk -> floor."""
    from pfsurvey.io.building import read_building, read_truth, walk_dir
    from pfsurvey.io.checkins import CHECKINS_FILE, read_checkins
    from pfsurvey.trajectory_accuracy import trajectory_errors

    meta = read_building(bdir)
    trajs = trajectories(art)
    errs: dict[str, dict[str, np.ndarray]] = {}
    for w, _ in meta.walks:
        if w not in trajs:
            continue
        wd = walk_dir(bdir, w)
        truth = read_truth(wd / "truth.parquet")
        ck = read_checkins(wd / CHECKINS_FILE) if (wd / CHECKINS_FILE).exists() else None
        given_t = {int(truth["t_ms"].iloc[0])} | (
            set(ck["t_ms"].tolist()) if ck is not None else set()
        )
        is_given = truth["t_ms"].isin(given_t).to_numpy()
        held_out = truth[~is_given]
        if held_out.empty:
            continue
        ms = dict(trajs[w])
        if "pdr" in ms:
            ms["pdr+taps"] = pdr_with_taps(ms["pdr"], truth[is_given])
        errs[w] = {m: trajectory_errors(est, held_out, "waypoints") for m, est in ms.items()}
    return errs, dict(meta.walks)


def table(errs: dict[str, dict[str, np.ndarray]], floors: dict[str, str], per_walk: bool) -> None:
    groups = {"all": list(errs)} | {
        f: [w for w in errs if floors[w] == f] for f in sorted(set(floors.values()))
    }
    print(
        "| floor | walks | scored taps | " + " | ".join(f"{m} p50 / p90 m" for m in METHODS) + " |"
    )
    print("|---|---|---|" + "---|" * len(METHODS))
    for g, ws in groups.items():
        if not ws:
            continue
        cells = []
        n = 0
        for m in METHODS:
            e = np.concatenate([errs[w][m] for w in ws if m in errs[w]] or [np.zeros(0)])
            n = max(n, e.size)
            cells.append(
                f"{np.percentile(e, 50):.2f} / {np.percentile(e, 90):.2f}" if e.size else "-"
            )
        print(f"| {g} | {len(ws)} | {n} | " + " | ".join(cells) + " |")
    if per_walk:
        print("\n| walk | taps | " + " | ".join(f"{m} p50 m" for m in METHODS) + " |")
        print("|---|---|" + "---|" * len(METHODS))
        for w in sorted(errs):
            cells = [
                f"{np.median(errs[w][m]):.2f}" if m in errs[w] and errs[w][m].size else "-"
                for m in METHODS
            ]
            print(
                f"| {w} | {errs[w]['pdr'].size if 'pdr' in errs[w] else 0} | "
                + " | ".join(cells)
                + " |"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--data",
        type=Path,
        default=os.environ.get("PFSURVEY_IPIN2023"),
        help="the IPIN 2023 track 3 directory (logs/*.txt); or $PFSURVEY_IPIN2023",
    )
    ap.add_argument("--checkins", default="every:2", help="start | all | every:N | end")
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--scheduler", default="processes")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--per-walk", action="store_true")
    args = ap.parse_args()
    if args.data is None:
        ap.error("give --data DIR (or set PFSURVEY_IPIN2023)")
    from pfsurvey.config import load_config
    from pfsurvey.pipeline.graph import run_pipeline

    work = args.work or Path(tempfile.mkdtemp(prefix="pfs-ipin-"))
    tag = args.checkins.replace(":", "")
    bdir, art = work / f"B-{tag}", work / f"A-{tag}"
    print(
        f"# IPIN 2023 track 3, --no-floorplan, --checkins {args.checkins}\n\n"
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load "
        + ", ".join(f"{x:.1f}" for x in os.getloadavg())
        + "\n"
    )
    if not (bdir / "building.toml").exists():
        import_logs(args.data, bdir, args.checkins)
    t0 = time.perf_counter()
    res = run_pipeline(
        [bdir],
        art,
        config=load_config(sets=args.sets),
        scheduler=args.scheduler,
        workers=args.workers,
        stages=[final_stage()],
    )
    print(f"pipeline to pf2: {time.perf_counter() - t0:.0f} s, {len(res.failed)} tasks failed\n")
    errs, floors = score(bdir, art)
    print("Scored at the taps not given (start and check-ins left out):\n")
    table(errs, floors, args.per_walk)


if __name__ == "__main__":
    main()
