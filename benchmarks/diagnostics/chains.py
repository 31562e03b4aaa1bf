"""Chained walks on the ILC20 floors: how many, and how good a free end tap they are (issue 22).

    python -W ignore benchmarks/diagnostics/chains.py --data DIR [--floors site1/F1 site2/F8]
        [--work DIR] [--gap-s 10] [--pf2] [--sigma-m 2.5] [--floor-wide]
        [--set pf2.seed=2 ...]

``--data`` is the ILC20 directory holding ``<site>/<floor>/`` (no default: the data live
outside the repository). Each floor is imported (``--checkins start``, cached in ``--work``
as ``B-<site>-<floor>``, the layout of `accuracy_real.py` and `heading_limits.py`), then
`pfsurvey.io.chains.find_chains` lists the consecutive walk pairs of one phone up to 60 s
apart. Per floor it prints:

1. the chains at ``--gap-s`` (``checkins.chain_gap_s``): count, the gap (s), the distance
   from walk k's last waypoint to walk k+1's first (m: a real chain has both small), and
   the chain's own error: where the surveyor was at walk k's end, interpolated in time
   between those two waypoints, against walk k+1's start (m);
2. the same for other gaps, to choose the default.

With ``--pf2`` (site1/F1 and site2/F8 take minutes each on 2 cores), also PF2's error at
the chained walks' waypoints, p50 / p90, before (the default config's run, cached in
``--work/A-<site>-<floor>``) and after, where "after" is a diagnostic stand-in for PF2's
own check-in weight: `end_tap_value.py`'s hook weighs the particles at the step nearest
the chain's time by a Gaussian of ``--sigma-m``. Scored on all of walk k's waypoints (the
chain position is walk k+1's, not one of them).

Prints Markdown.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from benchmarks.common.artefacts import Role, final_stage, read_role, role_records
from pfsurvey.io.building import read_truth, walk_dir
from pfsurvey.io.chains import Chain, find_chains
from pfsurvey.io.ilc import import_ilc

GAPS_S = (2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 60.0)


def _pct(a, qs=(50, 90)) -> str:
    a = np.asarray(a, float)
    if not a.size:
        return "-"
    return " / ".join(f"{v:.2f}" for v in np.percentile(a, qs)) + f" (max {a.max():.2f})"


def chain_geometry(bdir: Path, chains: list[Chain]) -> tuple[np.ndarray, np.ndarray]:
    """Per chain: the waypoint distance (m) and the chain position's own error (m).

    The distance is from walk k's last waypoint to walk k+1's first. The error is the
    distance from the chain position (walk k+1's start) to where the surveyor was at walk
    k's end, interpolated in time between those two waypoints.
    """
    dist, err = [], []
    for c in chains:
        a = read_truth(walk_dir(bdir, c.walk) / "truth.parquet").iloc[-1]
        b = read_truth(walk_dir(bdir, c.next_walk) / "truth.parquet").iloc[0]
        d = float(np.hypot(a["x_m"] - b["x_m"], a["y_m"] - b["y_m"]))
        span = float(b["t_ms"] - a["t_ms"])
        frac = float(np.clip((b["t_ms"] - c.t_ms) / span, 0.0, 1.0)) if span > 0 else 0.0
        dist.append(d)
        err.append(d * frac)
    return np.asarray(dist), np.asarray(err)


def import_floor(data: Path, fl: str, work: Path) -> Path:
    floor_dir = data / fl
    bdir = work / f"B-{floor_dir.parent.name}-{floor_dir.name}"
    if not (bdir / "building.toml").exists():
        rep = import_ilc(floor_dir, bdir, workers=1)
        if rep.failed:
            sys.exit(f"{fl}: {len(rep.failed)} walks failed to import")
    return bdir


@contextmanager
def chain_taps(chains: list[Chain], bdir: Path, sigma_m: float):
    """Within the block, PF2 runs of the chained walks weigh their chain (`EndTapHook`)."""
    import benchmarks.diagnostics.end_tap_value as etv  # the hook and its wrapping of pf2
    from pfsurvey.io.building import read_walk_toml

    taps = {}
    for c in chains:
        m = read_walk_toml(walk_dir(bdir, c.walk) / "walk.toml")
        taps[(round(m.start_x_m, 4), round(m.start_y_m, 4))] = (float(c.t_ms), c.x_m, c.y_m)
    with etv.tapped_pf2(taps, sigma_m):
        yield


def pf2_errors(bdir: Path, art: Path, walks: list[str], sets: list[str]) -> np.ndarray:
    """PF2 errors (m) at the waypoints of ``walks`` (pipeline run, cached in ``art``)."""
    from pfsurvey.config import load_config
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.trajectory_accuracy import trajectory_errors

    res = run_pipeline(
        [bdir],
        art,
        config=load_config(sets=sets),
        scheduler="sync",
        stages=[final_stage()],
        walks=walks,
    )
    errs = []
    for r in role_records(res.records, Role.TRAJECTORY):
        if r.get("walk") in walks:
            est = read_role(art, r, Role.TRAJECTORY)
            tr = read_truth(walk_dir(bdir, r["walk"]) / "truth.parquet")
            errs.append(trajectory_errors(est, tr, "waypoints"))
    return np.concatenate(errs) if errs else np.zeros(0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--data", type=Path, required=True, help="ILC20 directory (<site>/<floor>)")
    ap.add_argument("--floors", nargs="*", default=["site1/F1", "site2/F8"])
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--gap-s", type=float, default=10.0, help="checkins.chain_gap_s")
    ap.add_argument("--pf2", action="store_true", help="PF2 before / after on the chained walks")
    ap.add_argument("--sigma-m", type=float, default=2.5, help="chain sigma for --pf2, m")
    ap.add_argument(
        "--floor-wide", action="store_true", help="with --pf2: also the whole floor's error"
    )
    ap.add_argument(
        "--set", action="append", default=[], help="config override for --pf2 (pf2.seed=2)"
    )
    a = ap.parse_args()
    work = a.work or Path(tempfile.mkdtemp(prefix="pfs-chains-"))
    print(f"# Chained walks, ILC20 (machine: {platform.node()}, {platform.machine()})\n")
    for fl in a.floors:
        bdir = import_floor(a.data, fl, work)
        every = find_chains(bdir, chain_gap_s=max(GAPS_S))
        n_walks = len(list((bdir / "walks").iterdir()))
        chosen = [c for c in every if c.gap_s <= a.gap_s]
        dist, err = chain_geometry(bdir, chosen)
        print(f"## {fl}: {n_walks} walks, {len(chosen)} chained at gap <= {a.gap_s:g} s\n")
        print("| measure | p50 / p90 |\n|---|---|")
        print(f"| gap, s | {_pct([c.gap_s for c in chosen])} |")
        print(f"| distance, walk k's last waypoint to walk k+1's first, m | {_pct(dist)} |")
        rms = float(np.sqrt(np.mean(err**2))) if err.size else float("nan")
        print(f"| chain position's own error, m | {_pct(err)}, RMS {rms:.2f} |")
        print(f"| chains at the same waypoint (distance 0) | {int((dist < 0.01).sum())} |\n")
        print("| gap <= s | chains | distance p50 / p90 m | own error p50 / p90 m, RMS |")
        print("|---|---|---|---|")
        for g in GAPS_S:
            cs = [c for c in every if c.gap_s <= g]
            d, e = chain_geometry(bdir, cs)
            r = float(np.sqrt(np.mean(e**2))) if e.size else float("nan")
            print(f"| {g:g} | {len(cs)} | {_pct(d)} | {_pct(e)}, {r:.2f} |")
        print()
        if a.pf2 and chosen:
            walks = [c.walk for c in chosen]
            base_art = work / f"A-{bdir.name[2:]}"
            before = pf2_errors(bdir, base_art, walks, a.set)
            with chain_taps(chosen, bdir, a.sigma_m):
                after = pf2_errors(
                    bdir, work / f"chain-{a.sigma_m:g}-{bdir.name[2:]}", walks, a.set
                )
            line = (
                f"PF2 at the {len(walks)} chained walks' {before.size} waypoints, p50 / p90 m: "
                f"start only {_pct(before)}; with the chain end tap (diagnostic hook, sigma "
                f"{a.sigma_m:g} m) {_pct(after)}"
            )
            if a.floor_wide:  # runs the floor's other walks too (cached after the first time)
                others = sorted(
                    {p.name for p in (bdir / "walks").iterdir() if p.is_dir()} - set(walks)
                )
                rest = pf2_errors(bdir, base_art, others, a.set)
                line += (
                    f". The whole floor ({before.size + rest.size} waypoints): "
                    f"{_pct(np.concatenate([before, rest]))} -> "
                    f"{_pct(np.concatenate([after, rest]))}"
                )
            print(line + "\n")


if __name__ == "__main__":
    main()
