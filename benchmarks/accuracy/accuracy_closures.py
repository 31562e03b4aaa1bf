"""Accuracy: loop-closure precision and count on simulated office walks, real pipeline.

Run: ``python benchmarks/accuracy/accuracy_closures.py --seeds 4,5,6,7,8 [--work DIR]`` (prints a
table; record it in benchmarks/results/closures.md).

Each seed is simulated with ``simulate_building(bdir, seed, floors=1, walks_per_floor=1,
duration_s=600, layout="office")`` and run through the pipeline up to ``closures``
(ingest, steps, the real PF1) with each ``[closures]`` variant below; PF1 is cached, so
only the closures stage reruns per variant. A closure is true when the ground-truth
positions at its two step times are within 1.5 m (`pfsurvey.trajectory_accuracy.evaluate`:
closures_true / closures_false, ``_before`` = every candidate before validation).
Recall is reported as validated closures per walk. Seeds 1-3 were used for tuning.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

from pfsurvey.config import ClosuresConfig, Config

PAPER = dict(mag_features="magnitude", gravity_tau_s=1.0, max_cost_ratio=0.0)
VARIANTS = [
    ("paper (magnitude, 4 rules)", PAPER),
    ("components (tau 8 s), 4 rules", dict(max_cost_ratio=0.0)),
    ("magnitude + cost rule 1.5", dict(PAPER, max_cost_ratio=1.5)),
    ("default: components + cost rule 1.5", {}),
    ("default + cost_split_window 10", dict(cost_split_window=10)),
]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="4,5,6,7,8")
    ap.add_argument("--work", default=None, help="keep buildings/artefacts here")
    args = ap.parse_args()
    from benchmarks.common.artefacts import Role, filter_methods, stage_for
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.sim.build import simulate_building
    from pfsurvey.trajectory_accuracy import evaluate

    seeds = [int(s) for s in args.seeds.split(",")]
    work = Path(args.work or tempfile.mkdtemp(prefix="acc_closures_"))
    closures, pf1 = stage_for(Role.CLOSURES), filter_methods()[0]
    totals = {name: [0, 0, 0, 0] for name, _ in VARIANTS}
    for seed in seeds:
        bdir, art = work / f"b{seed}", work / f"art{seed}"
        if not (bdir / "building.toml").exists():
            simulate_building(
                bdir, seed, floors=1, walks_per_floor=1, duration_s=600, layout="office"
            )
        for name, over in VARIANTS:
            cfg = dataclasses.replace(Config(), closures=ClosuresConfig(**over))
            run_pipeline(
                [bdir], art, config=cfg, stages=[closures], scheduler="processes", workers=2
            )
            w = next(e for e in evaluate(art)["walks"] if e["method"] == pf1)
            t, f = w["closures_true"], w["closures_false"]
            tb, fb = w["closures_true_before"], w["closures_false_before"]
            for k, v in enumerate((t, f, tb, fb)):
                totals[name][k] += v
            print(
                f"seed {seed} pf1 p50 {w['error_p50_m']:.2f} m | {name}: true {t} false {f}"
                f" (precision {t / max(t + f, 1):.2f}); before {tb}/{fb}",
                flush=True,
            )
    print(f"\nseeds {args.seeds}: validated true/false (precision), closures per walk, before")
    for name, (t, f, tb, fb) in totals.items():
        print(
            f"| {name} | {t}/{f} ({t / max(t + f, 1):.2f}) | {(t + f) / len(seeds):.1f} |"
            f" {tb}/{fb} ({tb / max(tb + fb, 1):.2f}) |"
        )


if __name__ == "__main__":
    main()
