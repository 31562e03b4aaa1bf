"""Cost against walk length: 10-, 30-, 60- and 120-minute walks (issue 16).

    python benchmarks/speed/bench_length.py [--minutes 10 30 60 120] [--seed 1] [--work DIR]
                                      [--stages ingest steps pf1 straight closures pf2]

For each length, simulates one office floor with one walk of that length
(`pfsurvey simulate --floors 1 --walks-per-floor 1`, start heading withheld, as a real
surveyor's). Then runs the stages one command each (`pfsurvey <stage> B --out A --scheduler
sync`), in pipeline order, every one in a fresh process, so that each command's peak
resident memory (``ru_maxrss`` from ``os.wait4``) is that stage's peak: its upstream is
cached by then, and the process also holds the imports (printed as the ``ingest`` row's
floor). Seconds are the stage's own ``elapsed_s`` from run.json; the wall time of each
command (start-up and imports included) is printed beside it.

Prints one table per length, then the growth ratios of each stage's seconds against the
shortest walk (the issue's targets: PF2 60/10 at most 7x, closures 60/10 at most 8x),
peak memory per stage, and PF2's p90 against the simulator's dense truth (`evaluate`).
With ``--work`` the buildings and artefact roots stay (a rerun simulates nothing it has).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common.artefacts import (
    Role,
    chain_to,
    final_method,
    final_stage,
    record_for,
    role_path,
    role_rows,
    run_records,
    stage_for,
)
from benchmarks.common.timing import header, simulate_office

#: ingest, then every stage the final trajectory needs, pipeline order
STAGES = (stage_for(Role.WALK_META), *chain_to(final_stage()))


def run_child(cmd: list[str], timeout_s: float) -> tuple[int, float, float, str]:
    """Run ``cmd``; returns (exit code, wall s, peak RSS in GB, the tail of its stderr)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
        deadline = time.monotonic() + timeout_s
        while True:
            pid, status, ru = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > deadline:
                p.kill()
                pid, status, ru = os.wait4(p.pid, 0)
                break
            time.sleep(0.05)
        p.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        tail = err.read().decode(errors="replace")[-600:]
    return p.returncode, time.perf_counter() - t0, ru.ru_maxrss / 1024**2, tail


def _elapsed(art: Path, stage: str) -> float | None:
    run = json.loads((art / "run.json").read_text())
    recs = [r for r in run["tasks"] if r["stage"] == stage and r.get("status") == "ok"]
    return sum(float(r["elapsed_s"]) for r in recs) if recs else None


def _steps(art: Path) -> int | None:
    """Number of detected steps of the walk (rows of the dead-reckoning table)."""
    rec = record_for(run_records(art), Role.DEAD_RECKONING)
    if rec is None:
        return None
    return (
        role_rows(art, rec, Role.DEAD_RECKONING)
        if role_path(art, rec, Role.DEAD_RECKONING).exists()
        else None
    )


def _pf2_p90(art: Path) -> float | None:
    from pfsurvey.trajectory_accuracy import evaluate

    rows = [w for w in evaluate(art)["walks"] if w["method"] == final_method()]
    return rows[0]["error_p90_m"] if rows else None


def measure(
    minutes: float, seed: int, work: Path, stages: tuple[str, ...], timeout_s: float
) -> dict:
    bdir, art = work / f"B{minutes:g}", work / f"A{minutes:g}"
    t0 = time.perf_counter()
    simulate_office(bdir, seed, 1, 1, minutes * 60)
    shutil.rmtree(art, ignore_errors=True)
    print(f"## {minutes:g}-minute walk (simulated in {time.perf_counter() - t0:.0f} s)\n")
    print("| stage | elapsed_s | command wall s | peak RSS GB |\n|---|---|---|---|")
    out: dict = {"minutes": minutes, "seconds": {}, "peak_gb": {}}
    for st in stages:
        cmd = [
            sys.executable,
            "-m",
            "pfsurvey",
            st,
            str(bdir),
            "--out",
            str(art),
            "--scheduler",
            "sync",
            "-q",
        ]
        rc, wall, peak, tail = run_child(cmd, timeout_s)
        if rc != 0:
            print(f"| {st} | failed (exit {rc}) | {wall:.1f} | {peak:.2f} |\n\n{tail}\n")
            break
        el = _elapsed(art, st)
        out["seconds"][st], out["peak_gb"][st] = el, peak
        print(f"| {st} | {el if el is None else f'{el:.2f}'} | {wall:.1f} | {peak:.2f} |")
    out["n_steps"] = _steps(art) if stage_for(Role.DEAD_RECKONING) in out["seconds"] else None
    if out["n_steps"] is not None:
        print(f"\n{out['n_steps']} steps")
    if final_stage() in out["seconds"]:
        out["pf2_p90_m"] = _pf2_p90(art)
        print(f"\nPF2 p90 against the dense truth: {out['pf2_p90_m']:.2f} m")
    print()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[10, 30, 60, 120])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--work", type=Path, default=None, help="keep buildings and roots here")
    ap.add_argument("--stages", nargs="+", default=list(STAGES))
    ap.add_argument("--timeout-s", type=float, default=3600.0, help="per stage command")
    args = ap.parse_args()
    header("Cost against walk length")
    work = args.work or Path(tempfile.mkdtemp(prefix="pfs-bench-length-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        res = [
            measure(m, args.seed, work, tuple(args.stages), args.timeout_s) for m in args.minutes
        ]
    finally:
        if args.work is None:
            shutil.rmtree(work, ignore_errors=True)
    base = res[0]
    print(f"## Growth against the {base['minutes']:g}-minute walk\n")
    print(
        "| stage | "
        + " | ".join(f"{r['minutes']:g} min s (x)" for r in res)
        + " | "
        + " | ".join(f"{r['minutes']:g} min peak GB" for r in res)
        + " |"
    )
    print("|---|" + "---|" * (2 * len(res)))
    for st in args.stages:
        cells = []
        for r in res:
            s, b = r["seconds"].get(st), base["seconds"].get(st)
            cells.append("-" if s is None else f"{s:.2f} ({s / b:.1f}x)" if b else f"{s:.2f}")
        mem = [f"{r['peak_gb'][st]:.2f}" if st in r["peak_gb"] else "-" for r in res]
        print(f"| {st} | " + " | ".join(cells) + " | " + " | ".join(mem) + " |")
    print(
        "\nPF2 p90 m: "
        + ", ".join(
            f"{r['minutes']:g} min {r['pf2_p90_m']:.2f}"
            for r in res
            if r.get("pf2_p90_m") is not None
        )
    )


if __name__ == "__main__":
    main()
