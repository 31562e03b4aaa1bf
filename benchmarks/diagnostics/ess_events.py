"""How often PF2's "lineage" scheme meets a weighted step, and how far its ESS falls there.

    python -W ignore benchmarks/diagnostics/ess_events.py BDIR [BDIR ...] --work DIR
        [--walks N] [--set key=value ...]

Each building directory runs up to ``pf2`` with the sync scheduler into its own artefact
root ``--work/A-<name>`` (``pf2`` forced, so it is computed here, in this process; the
stages before it are cached there), with ``pfsurvey.filters.lineage.plan_generation``
wrapped: every generation the scheme forms with unequal weights (a step the hook weighed:
straight lines, closures, check-ins, compass, or one that still carries the last weighted
step's weights) records its effective sample size ``(sum w)^2 / sum w^2`` over the KLD
rule's N. Prints, per building: the generations, the weighted ones, the ESS / N quantiles
there, and how many of them fell below ``ess_threshold`` x N (resampled in this run) and
below 0.25 / 0.5 / 0.75 / 1.0 x N. The last columns are read off this run's carried
weights: a run at another threshold carries other weights, so they are a guide, not that
run's count. ``--walks N``: the first N walks of each building only.

Prints Markdown.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

from benchmarks.common.artefacts import final_stage

THRESHOLDS = (0.25, 0.5, 0.75, 1.0)


def record_ess(events: list[tuple[float, bool]]):
    """Wrap `pfsurvey.filters.lineage.plan_generation` so that each call with unequal
    weights appends (ESS / N, resampled?) to ``events``; returns the undo function."""
    from pfsurvey.filters import lineage

    plan = lineage.plan_generation

    def wrapped(w, n_target, equal, ess_threshold, u):
        ratio = float("nan")
        if not equal:  # before the call: `plan` splits the kept copies' weights in place
            a = np.asarray(w, np.float64)
            s2 = float(np.dot(a, a))
            ratio = (float(a.sum()) ** 2 / s2 if s2 > 0 else 0.0) / int(n_target)
        chosen, uniform = plan(w, n_target, equal, ess_threshold, u)
        events.append((ratio, bool(uniform) and not equal))
        return chosen, uniform

    lineage.plan_generation = wrapped

    def undo() -> None:
        lineage.plan_generation = plan

    return undo


def main() -> None:
    from pfsurvey.config import load_config
    from pfsurvey.pipeline.graph import run_pipeline

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("bdirs", type=Path, nargs="+", help="building directories")
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--walks", type=int, default=0, help="the first N walks only (0: all)")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    a = ap.parse_args()
    cfg = load_config(sets=a.sets)
    print(
        f"# ESS at PF2's weighted generations ({platform.node()}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; resampling "
        f"{cfg.pf2.resampling}, ess_threshold {cfg.pf2.ess_threshold:g}, n_max "
        f"{cfg.pf2.n_max}, seed {cfg.pf2.seed}; sets: {a.sets or 'defaults'})\n"
    )
    heads = " | ".join(f"< {t:g} N" for t in THRESHOLDS)
    print(
        "| building | walks | generations | weighted | ESS / N p10 / p50 / p90 | resampled | "
        + heads
        + " |\n|---|---|---|---|---|---|"
        + "---|" * len(THRESHOLDS)
    )
    for bdir in a.bdirs:
        walks = sorted(p.name for p in (bdir / "walks").iterdir())
        if a.walks > 0:
            walks = walks[: a.walks]
        events: list[tuple[float, bool]] = []
        undo = record_ess(events)
        try:
            res = run_pipeline(
                [bdir],
                a.work / f"A-{bdir.name}",
                config=cfg,
                scheduler="sync",
                stages=[final_stage()],
                walks=walks,
                force=[final_stage()],
            )
        finally:
            undo()
        if res.failed:
            raise RuntimeError(f"{len(res.failed)} failed tasks: {res.failed[:2]}")
        r = np.array([e[0] for e in events if e[0] == e[0]])
        res_n = sum(e[1] for e in events if e[0] == e[0])
        q = " / ".join(f"{v:.2f}" for v in np.percentile(r, [10, 50, 90])) if r.size else "-"
        below = " | ".join(f"{int((r < t).sum())}" for t in THRESHOLDS)
        print(
            f"| {bdir.name} | {len(walks)} | {len(events)} | {r.size} | {q} | {res_n} | {below} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
