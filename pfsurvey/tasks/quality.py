"""Stage ``quality``: the walk's verdict ok / ambiguous / lost from its own signals.

Output table ``quality`` (one row): verdict, reasons (``"; "``-joined), and the signals of
`pfsurvey.filters.quality.quality_signals` (steps, spread_end_m, spread_max_m, second_mode,
pf1_pf2_m, heading_dev_deg, recoveries_pf1, recoveries_pf2). The manifest notes carry
``quality`` and ``quality_reasons`` (a list); `pfsurvey.trajectory_accuracy`, ``status`` and the report
show them, and ``gpmap`` leaves out the walks whose verdict ``gpmap.exclude_quality`` lists.
"""

from __future__ import annotations

import pandas as pd

from pfsurvey.config import QualityConfig
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import Role, Table, stage

__all__ = ["quality", "STAGE_VERSION"]

STAGE_VERSION = 2  # 2: a walk of no steps is lost


@stage(
    "quality",
    version=STAGE_VERSION,
    scope="walk",
    inputs=("steps", "pf1", "pf2"),
    config="quality",
    summary_notes=("quality", "quality_reasons"),
    outputs=(
        Table(
            "quality",
            Role.VERDICT,
            ("verdict", "reasons", "steps", "spread_end_m", "spread_max_m", "pf1_pf2_m"),
            units={"verdict": "", "reasons": "", "steps": "1"},
            doc="the walk's verdict (ok / ambiguous / lost) and its signals (one row)",
        ),
    ),
)
def quality(ctx: StageContext, cfg: QualityConfig) -> dict[str, pd.DataFrame]:
    """Judge whether the walk's trajectory can be trusted (ok / ambiguous / lost)."""
    from pfsurvey.filters.quality import quality_signals, verdict
    from pfsurvey.steps.heading import start_heading, step_compass

    steps = ctx.read("steps")
    _, _, src = start_heading(ctx.read("steps", "heading"))
    sig = quality_signals(
        ctx.read("pf1"),
        ctx.read("pf2"),
        ctx.read("pf2", "pf2_cloud"),
        step_compass(steps, src),
        mode_sep_m=cfg.mode_sep_m,
    )
    v, reasons = verdict(sig, cfg)
    ctx.note("quality", v)
    ctx.note("quality_reasons", reasons)
    ctx.note(
        "quality_signals",
        {k: (round(float(x), 4) if isinstance(x, float) else x) for k, x in sig.items()},
    )
    if v == "lost":
        ctx.warn("the walk looks lost: " + "; ".join(reasons))
    return {"quality": pd.DataFrame([{"verdict": v, "reasons": "; ".join(reasons), **sig}])}
