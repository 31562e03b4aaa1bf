"""PF2 with surveyor check-ins on ILC20, against the toolkit's rotate-and-scale (issue 22).

    python -W ignore benchmarks/accuracy/checkin_density.py DATA [--floors site1/F1 site2/F8]
        [--work DIR] [--modes start end 60s 30s every:2] [--sigma 1.0] [--workers 1]
        [--max-walks N] [--set key=value ...]

``DATA`` is the ILC20 directory (``<site>/<floor>`` under it). Each floor is imported once
(`pfsurvey.io.ilc.import_ilc`, into ``--work/B-<site>-<floor>``, the layout of
``accuracy_real.py``). For each tap density a copy of that building (hard links) gets a
``checkins.parquet`` per walk built from the walk's own waypoints (truth.parquet), as
``import-ilc --checkins`` writes it: waypoint 0 is the start and never a check-in; the modes

    start    no check-ins (today's PF2)
    end      the last waypoint (`pfsurvey.io.checkins.CheckinMode`)
    every:N  waypoints N, 2N, ...
    <S>s     one waypoint per S seconds: the first at least S s after the last tap given
    chain    no waypoint: each chained walk's end check-in at the next walk's start
             (`pfsurvey.io.chains.apply_chains`, the config's chain_gap_s and sigma)

each with ``--sigma`` m. The whole pipeline then runs to pf2 with the default config (one
artefact root per floor, shared by the modes, so a walk without check-ins in a mode is a
cache hit); the check-ins go through ingest like any walk's.

Scores: errors at the waypoints NOT given (never the start), pooled over the walks, p50 /
p90 m, for PF2 and for the ILC20 toolkit's own method with the same taps (`correct_positions`,
written here as a baseline: each PDR segment between consecutive taps rotated and scaled
about its start so that its ends land on the taps, the last segment's rotation and scale
continued after the last tap; the PDR is the steps stage's).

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

from pfsurvey.config import Config
from pfsurvey.io.building import read_truth
from pfsurvey.io.chains import apply_chains
from pfsurvey.io.checkins import CHECKINS_FILE, parse_checkin_mode, write_checkins
from pfsurvey.trajectory_accuracy import trajectory_errors

__all__ = ["select_taps", "correct_positions", "write_mode_building", "main"]


def select_taps(t_ms: np.ndarray, mode: str) -> np.ndarray:
    """Indices (0 = the start, never returned) of the waypoints given as check-ins.

    Parameters
    ----------
    t_ms : (n,) int, ms, the walk's waypoint times in order
    mode : str
        ``start | all | end | every:N`` (`pfsurvey.io.checkins.CheckinMode`), ``<S>s`` or
        ``chain`` (none: the chained walks' end check-ins, `pfsurvey.io.chains`).

    Examples
    --------
    >>> select_taps(np.array([0, 20_000, 50_000, 70_000, 130_000]), "60s").tolist()
    [3]
    >>> select_taps(np.arange(5), "every:2").tolist()
    [2, 4]
    """
    t = np.asarray(t_ms, np.int64)
    if mode == "chain":  # no waypoint is given: the check-in is the next walk's start
        return np.zeros(0, np.int64)
    if mode.endswith("s") and mode[:-1].replace(".", "", 1).isdigit():
        gap = float(mode[:-1]) * 1000.0
        out, last = [], t[0] if t.size else 0
        for i in range(1, t.size):
            if t[i] - last >= gap:
                out.append(i)
                last = t[i]
        return np.asarray(out, np.int64)
    return parse_checkin_mode(mode).select(int(t.size))


def correct_positions(
    t_ms: np.ndarray, x: np.ndarray, y: np.ndarray, taps: pd.DataFrame
) -> tuple[np.ndarray, np.ndarray]:
    """The ILC20 toolkit's correction of a PDR track onto taps (our own baseline code).

    Between consecutive taps (t_a, p_a), (t_b, p_b) the PDR segment is rotated and scaled
    about its point at t_a so that its points at t_a and t_b land on p_a and p_b (a
    similarity transform: the complex ratio (p_b - p_a) / (q_b - q_a) of the tap and PDR
    displacements). After the last tap the last segment's rotation and scale continue;
    before the first tap the track is only translated onto it.

    Parameters
    ----------
    t_ms, x, y : (T,) ms, m, m
        The PDR track (time-sorted).
    taps : DataFrame with t_ms, x_m, y_m, time-sorted (the start first)

    Returns
    -------
    x, y : (T,) m
    """
    t = np.asarray(t_ms, np.float64)
    q = np.asarray(x, np.float64) + 1j * np.asarray(y, np.float64)
    tt = taps["t_ms"].to_numpy(np.float64)
    p = taps["x_m"].to_numpy(np.float64) + 1j * taps["y_m"].to_numpy(np.float64)
    qt = np.interp(tt, t, q.real) + 1j * np.interp(tt, t, q.imag)
    out = q - qt[0] + p[0]
    ratio = 1.0 + 0j
    for k in range(tt.size):
        if k + 1 < tt.size:
            dq = qt[k + 1] - qt[k]
            ratio = (p[k + 1] - p[k]) / dq if abs(dq) > 1e-6 else 1.0 + 0j
        sel = t >= tt[k] if k + 1 == tt.size else (t >= tt[k]) & (t < tt[k + 1])
        out[sel] = p[k] + ratio * (q[sel] - qt[k])
    return out.real, out.imag


def write_mode_building(bdir: Path, out: Path, mode: str, sigma_m: float) -> Path:
    """``bdir`` copied (hard links) to ``out`` with each walk's check-ins for ``mode``."""
    if mode == "start":
        return bdir
    if out.exists():
        shutil.rmtree(out)
    shutil.copytree(bdir, out, copy_function=os.link)
    if mode == "chain":  # the import's --chain, at the config's gap and sigma
        cfg = Config().checkins
        apply_chains(out, None, cfg.chain_gap_s, cfg.chain_sigma_m)
        return out
    for wd in sorted((out / "walks").iterdir()):
        tr = read_truth(wd / "truth.parquet")
        idx = select_taps(tr["t_ms"].to_numpy(), mode)
        if idx.size:
            sel = tr.iloc[idx]
            write_checkins(
                wd / CHECKINS_FILE,
                pd.DataFrame(
                    {
                        "t_ms": sel["t_ms"].to_numpy(np.int64),
                        "x_m": sel["x_m"].to_numpy(),
                        "y_m": sel["y_m"].to_numpy(),
                        "sigma_m": sigma_m,
                        "source": "tap",
                    }
                ),
            )
    return out


def score(bdir: Path, art: Path, records: list[dict], mode: str) -> dict:
    """Errors at the waypoints not given, PF2 and the toolkit baseline, pooled."""
    from benchmarks.common.artefacts import Role, read_role, role_records

    def by_walk(role: Role) -> dict[str, dict]:
        ok = (r for r in role_records(records, role) if r.get("status") != "failed")
        return {r["walk"]: r for r in ok if r.get("walk")}

    final, dead_reckoning = by_walk(Role.TRAJECTORY), by_walk(Role.DEAD_RECKONING)
    pf2_e, tk_e, n_taps, n_walks, recov = [], [], [], 0, 0
    for walk, rec in sorted(final.items()):
        if walk not in dead_reckoning:
            continue
        est = read_role(art, rec, Role.TRAJECTORY)
        steps = read_role(art, dead_reckoning[walk], Role.DEAD_RECKONING)
        tr = read_truth(bdir / "walks" / walk / "truth.parquet")
        given = select_taps(tr["t_ms"].to_numpy(), mode)
        keep = np.setdiff1d(np.arange(1, len(tr)), given)
        n_walks += 1
        n_taps.append(given.size)
        recov += int(np.asarray(est["recovered"]).any()) if given.size else 0
        if not keep.size:
            continue
        scored = tr.iloc[keep]
        pf2_e.append(trajectory_errors(est, scored, "waypoints"))
        taps = tr.iloc[np.concatenate([[0], given])]
        cx, cy = correct_positions(steps["t_ms"], steps["x_m"], steps["y_m"], taps)
        tk = pd.DataFrame({"t_ms": steps["t_ms"], "x_m": cx, "y_m": cy})
        tk_e.append(trajectory_errors(tk, scored, "waypoints"))
    cat = np.concatenate
    return {
        "walks": n_walks,
        "taps": float(np.mean(n_taps)) if n_taps else 0.0,
        "final": cat(pf2_e) if pf2_e else np.zeros(0),
        "toolkit": cat(tk_e) if tk_e else np.zeros(0),
        "recovered_walks": recov,
    }


def _p(a: np.ndarray) -> str:
    return " / ".join(f"{v:.2f}" for v in np.percentile(a, [50, 90])) if a.size else "-"


def main() -> None:
    from benchmarks.common.artefacts import final_stage
    from pfsurvey.config import load_config
    from pfsurvey.io.ilc import import_ilc
    from pfsurvey.pipeline.graph import run_pipeline

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("data", type=Path, help="the ILC20 directory (<site>/<floor> under it)")
    ap.add_argument("--floors", nargs="*", default=["site1/F1", "site2/F8"])
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--modes", nargs="*", default=["start", "end", "60s", "30s", "every:2"])
    ap.add_argument("--sigma", type=float, default=1.0, help="the check-ins' sigma_m, m")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--max-walks", type=int, default=0, help="only the first N walks (tuning)")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    a = ap.parse_args()
    cfg = load_config(sets=a.sets)
    print(
        f"# PF2 with check-ins ({platform.node()}, {time.strftime('%Y-%m-%d')}; sigma_m"
        f" {a.sigma:g}; sets: {a.sets or 'defaults'})\n\n"
        "| floor | mode | walks | check-ins a walk | waypoints scored | PF2 p50 / p90 m |"
        " toolkit p50 / p90 m | PF2 p90 / toolkit p90 | walks re-seeded at a tap | wall s |\n"
        "|---|---|---|---|---|---|---|---|---|---|"
    )
    for fl in a.floors:
        floor_dir = a.data / fl
        tag = f"{floor_dir.parent.name}-{floor_dir.name}"
        bdir = a.work / f"B-{tag}"
        if not (bdir / "building.toml").exists():
            import_ilc(floor_dir, bdir)
        walks = sorted(p.name for p in (bdir / "walks").iterdir())
        walks = walks[: a.max_walks] if a.max_walks > 0 else None
        for mode in a.modes:
            mdir = write_mode_building(
                bdir, a.work / f"C-{tag}-{mode.replace(':', '')}-{a.sigma:g}", mode, a.sigma
            )
            t0 = time.perf_counter()
            res = run_pipeline(
                [mdir],
                a.work / f"A-{tag}",
                config=cfg,
                scheduler="processes" if a.workers > 1 else "sync",
                workers=a.workers,
                stages=[final_stage()],
                walks=walks,
            )
            wall = time.perf_counter() - t0
            s = score(mdir, a.work / f"A-{tag}", res.records, mode)
            pf, tk = s["final"], s["toolkit"]
            ratio = (
                f"{np.percentile(pf, 90) / np.percentile(tk, 90):.3f}"
                if pf.size and tk.size
                else "-"
            )
            print(
                f"| {fl} | {mode} | {s['walks']} | {s['taps']:.1f} | {pf.size} | {_p(pf)} |"
                f" {_p(tk)} | {ratio} | {s['recovered_walks']} | {wall:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
