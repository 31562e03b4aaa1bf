"""Closure search cost per closure and per candidate, on the walks of `bench_length.py`.

    python benchmarks/speed/bench_length.py --minutes 10 60 --work DIR     # first: the roots
    python benchmarks/speed/bench_closure_cost.py --work DIR [--minutes 10 60] [--repeat 3]

For each length, reruns the ``closures`` stage on ``DIR/B<min>`` into ``DIR/A<min>`` (its
upstream cached there) in this one process, warm (one untimed run first), ``--repeat``
times (``force``), and prints the fastest task's ``elapsed_s`` and ``cpu_s`` (run.json) with
the stage's output counts: MSPs, candidates (``closure_candidates`` rows: warping-path
pieces, valid or not) and closures (validated step pairs), and the time (CPU time) per
candidate and per closure: the whole stage's, its fixed cost (reading, MSP search, writing)
included, so a short walk's per-item figures are high. Issue 25 keeps the search as it
is: its output grows faster than the walk (a longer walk revisits more), so these per-item
costs, not a 60/10-minute ratio, say whether it scales.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.common.artefacts import Role, record_for, role_rows, stage_for
from benchmarks.common.timing import header
from pfsurvey.pipeline.graph import run_pipeline


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", type=Path, required=True, help="bench_length.py's --work")
    ap.add_argument("--minutes", type=float, nargs="+", default=[10, 60])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    header(f"Closure search cost per item, warm, one process, best of {args.repeat}")
    print(
        "| walk | steps | elapsed s | cpu s | MSPs | candidates | closures | "
        "ms / candidate (cpu) | ms / closure (cpu) |\n|---|---|---|---|---|---|---|---|---|"
    )
    closures = stage_for(Role.CLOSURES)
    for m in args.minutes:
        bdir, art = args.work / f"B{m:g}", args.work / f"A{m:g}"
        best: dict | None = None
        for i in range(args.repeat + 1):
            res = run_pipeline([bdir], art, scheduler="sync", stages=[closures], force=[closures])
            rec = next(r for r in res.records if r["stage"] == closures)
            if rec["status"] != "ok":
                raise SystemExit(f"{closures} {rec['status']}: {rec.get('error')}")
            if i > 0 and (best is None or rec["elapsed_s"] < best["elapsed_s"]):
                best = rec
        assert best is not None
        steps = record_for(res.records, Role.DEAD_RECKONING)
        assert steps is not None
        n_steps = role_rows(art, steps, Role.DEAD_RECKONING)
        cand = role_rows(art, best, Role.CLOSURE_CANDIDATES)
        clos = role_rows(art, best, Role.CLOSURES)
        msps = role_rows(art, best, Role.MATCHING_SEGMENTS)
        el, cpu = best["elapsed_s"], best.get("cpu_s")

        def per(n: int) -> str:
            if not n:
                return "-"
            return f"{1000 * el / n:.3f}" + ("" if cpu is None else f" ({1000 * cpu / n:.3f})")

        per_cand, per_clos = per(cand), per(clos)
        print(
            f"| {m:g} min | {n_steps - 1} | {el:.3f} | "
            f"{'-' if cpu is None else f'{cpu:.3f}'} | {msps} | {cand} | {clos} | "
            f"{per_cand} | {per_clos} |"
        )


if __name__ == "__main__":
    main()
