"""Accuracy on the real ILC20 walks with the default config: PDR, PF1 and PF2 at the waypoints,
the heading source per walk, and the quality verdict's precision and recall for lost walks.

    python -W ignore benchmarks/accuracy/accuracy_real.py [--floors site1/F1 site2/F8]
        [--data DIR | $PFSURVEY_ILC20] [--work DIR] [--workers 2] [--set key=value ...]
        [--per-walk]

Each floor is imported (`pfsurvey.io.ilc.import_ilc`) and run through ``quality`` (or
``--last-stage``) by `pfsurvey.pipeline.graph.run_pipeline` with the processes scheduler,
then scored by `pfsurvey.trajectory_accuracy.evaluate`: errors at the
waypoints pooled over all walks (p50/p90), the share of walks whose own p50 is over 5 m
("lost" by the truth), and for the pipeline's quality verdict (pf2's ``quality`` note) the
precision and recall of "flagged" (ambiguous or lost) against those lost walks. ``--work``
keeps the building and artefact directories (a rerun with another ``--set`` recomputes only
what that changes); by default a temporary directory is used.

Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

from benchmarks.common.artefacts import Role, filter_methods, final_method, stage_for

LOST_P50_M = 5.0
#: the stage that gives each walk its quality verdict: run up to it by default
VERDICT_STAGE = stage_for(Role.VERDICT)
#: the evaluation rows' methods: PDR, then the filters (the final one last)
METHODS = ("pdr", *filter_methods())


def run_floor(
    floor_dir: Path, work: Path, workers: int, sets: list[str], last_stage: str = VERDICT_STAGE
) -> dict:
    from pfsurvey.config import load_config
    from pfsurvey.io.ilc import import_ilc
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.trajectory_accuracy import evaluate

    bdir = work / f"B-{floor_dir.parent.name}-{floor_dir.name}"
    art = work / f"A-{floor_dir.parent.name}-{floor_dir.name}"
    if not (bdir / "building.toml").exists():
        import_ilc(floor_dir, bdir)
    t0 = time.perf_counter()
    res = run_pipeline(
        [bdir],
        art,
        config=load_config(sets=sets),
        scheduler="processes",
        workers=workers,
        stages=[last_stage],
    )
    wall = time.perf_counter() - t0
    ev = evaluate(art, keep_errors=True)
    return {"walks": ev["walks"], "wall": wall, "failed": len(res.failed)}


def summarise(name: str, r: dict, per_walk: bool) -> list[str]:
    by = {}
    for e in r["walks"]:
        by.setdefault(e["walk"], {})[e["method"]] = e
    errs = {m: [] for m in METHODS}
    lost, flagged, sources, verdicts = set(), set(), Counter(), Counter()
    rows = []
    for w, ms in sorted(by.items()):
        if not all(m in ms for m in errs):
            continue
        for m in errs:
            errs[m].append(ms[m]["errors"])
        p2 = ms[final_method()]
        sources[p2.get("heading_source")] += 1
        verdicts[p2.get("quality")] += 1
        if p2["error_p50_m"] is not None and p2["error_p50_m"] > LOST_P50_M:
            lost.add(w)
        if p2.get("quality") in ("ambiguous", "lost"):
            flagged.add(w)
        rows.append((w, p2))
    n = len(rows)
    out = [
        f"## ILC20 {name}: {n} walks, run {r['wall']:.1f} s on 2 workers, "
        f"{r['failed']} failed tasks",
        "",
        "| method | p50 m | p90 m |",
        "|---|---|---|",
    ]
    for m, lst in errs.items():
        a = np.concatenate(lst) if lst else np.zeros(0)
        if a.size:
            out.append(f"| {m} | {np.percentile(a, 50):.2f} | {np.percentile(a, 90):.2f} |")
    tp = len(lost & flagged)
    prec = tp / len(flagged) if flagged else float("nan")
    rec = tp / len(lost) if lost else float("nan")
    out += [
        "",
        f"heading sources: {dict(sources)}; verdicts: {dict(verdicts)}",
        f"walks with PF2 p50 > {LOST_P50_M:g} m: {len(lost)}; flagged (ambiguous/lost): "
        f"{len(flagged)}; flagged and lost {tp}: precision {prec:.2f}, recall {rec:.2f}; "
        f"lost but not flagged: {sorted(lost - flagged)}",
    ]
    if per_walk:
        out += [
            "",
            "| walk | steps src | sigma deg | PF2 p50 m | p90 m | verdict | reasons |",
            "|---|---|---|---|---|---|---|",
        ]
        for w, p2 in rows:
            out.append(
                f"| {w} | {p2.get('heading_source')} | {p2.get('heading_sigma_deg')} | "
                f"{p2['error_p50_m']:.2f} | {p2['error_p90_m']:.2f} | {p2.get('quality')} "
                f"| {'; '.join(p2.get('quality_reasons') or [])} |"
            )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--floors", nargs="*", default=["site1/F1", "site2/F8"])
    ap.add_argument(
        "--data",
        type=Path,
        default=os.environ.get("PFSURVEY_ILC20"),
        help="the ILC20 data directory (<site>/<floor> folders); or $PFSURVEY_ILC20",
    )
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--per-walk", action="store_true")
    ap.add_argument(
        "--last-stage",
        default=VERDICT_STAGE,
        help="the stage to run up to (default: the quality verdict's; the final filter's for "
        "a checkout without it)",
    )
    args = ap.parse_args()
    if args.data is None:
        ap.error("give --data DIR (the ILC20 data directory) or set PFSURVEY_ILC20")
    print(
        f"# Real-walk accuracy ({platform.node()}, {platform.processor() or platform.machine()}, "
        f"{time.strftime('%Y-%m-%d')}; sets: {args.sets or 'defaults'})\n"
    )
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        for fl in args.floors:
            r = run_floor(args.data / fl, work, args.workers, args.sets, args.last_stage)
            print("\n".join(summarise(fl, r, args.per_walk)) + "\n")


if __name__ == "__main__":
    main()
