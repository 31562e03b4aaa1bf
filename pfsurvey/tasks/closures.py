"""Stage ``closures``: loop closures from magnetic sequences on the PF1 trajectory.

Paper "Loop Closure Detection and Validation": MSP search on PF1 (`find_msps`),
OBE-DTW on the magnetic sequences of each pair (`obe_dtw`), splitting of the warping
path, the four validation rules, and mapping to closures between step end points.

Outputs (tables):

``closures``
    The PDR loop closures PF2 weighs: step (the later step), partner_step (the earlier
    one), t_ms, partner_t_ms (their end times, ms) and candidate (row of
    ``closure_candidates`` it came from).
``closures_all``
    The step closures of every candidate before validation (same columns plus
    ``valid``), for the paper's before/after-validation counts.
``closure_candidates``
    One row per warping-path piece, valid or not, with its lengths, matched-distance
    mean and variance, ``cost_ratio`` (mean matching cost / the walk's cost scale, the
    ``closures.max_cost_ratio`` rule, ours) and ``rejected_by`` (the first failing rule,
    empty when valid): the "before / after validation" figures of the paper's evaluation.
``msps``
    a_start, a_end, b_start, b_end: trajectory row indices (b descending when the pair
    runs anti-parallel).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pfsurvey.config import ClosuresConfig
from pfsurvey.errors import InputError
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import Role, Table, stage

__all__ = ["closures", "STAGE_VERSION"]

STAGE_VERSION = 2


@stage(
    "closures",
    version=STAGE_VERSION,
    scope="walk",
    inputs=("ingest", "steps", "pf1"),
    config="closures",
    requires=("mag",),
    outputs=(
        Table(
            "closures",
            Role.CLOSURES,
            ("step", "partner_step", "t_ms", "partner_t_ms", "candidate"),
            units={"step": "", "partner_step": "", "candidate": ""},
            doc="a validated loop closure between two step end points",
        ),
        Table(
            "closures_all",
            Role.CLOSURES_BEFORE,
            ("step", "partner_step", "t_ms", "partner_t_ms", "candidate", "valid"),
            units={"step": "", "partner_step": "", "candidate": "", "valid": ""},
            doc="a step closure of any candidate, before validation",
        ),
        Table(
            "closure_candidates",
            Role.CLOSURE_CANDIDATES,
            ("candidate", "msp", "len_n_m", "len_m_m", "mean_dist_m", "cost_ratio", "valid"),
            units={"candidate": "", "msp": "", "cost_ratio": "1", "valid": ""},
            doc="a warping-path piece, valid or not, with the rule that rejected it",
        ),
        Table(
            "msps",
            Role.MATCHING_SEGMENTS,
            ("a_start", "a_end", "b_start", "b_end"),
            doc="a matching segment pair",
        ),
    ),
)
def closures(ctx: StageContext, cfg: ClosuresConfig) -> dict[str, pd.DataFrame]:
    """Detect and validate loop closures for one walk."""
    from pfsurvey.closures.detect import detect_closures  # lazy: keeps planning fast
    from pfsurvey.closures.magnetic import mag_features, resample_bins

    pf1 = ctx.read("pf1")
    if "t_ms" not in pf1.columns:
        pf1 = pf1.merge(ctx.read("steps")[["step", "t_ms"]], on="step", how="left")
    pf1 = pf1.sort_values("t_ms", kind="stable")
    mag = ctx.read("ingest", "mag")
    if len(mag) < 2:
        raise InputError(ctx.walk_dir / "mag.parquet", f"only {len(mag)} magnetometer samples")
    t_mag = mag["t_ms"].to_numpy(np.int64)
    xyz = mag[["x", "y", "z"]].to_numpy(np.float64)
    t_s, xyz_s = resample_bins(t_mag, xyz, cfg.mag_rate_hz)
    if cfg.mag_features == "components":
        acc = ctx.read("ingest", "accel")
        feats = mag_features(
            t_s,
            xyz_s,
            "components",
            t_acc_ms=acc["t_ms"].to_numpy(np.int64),
            acc=acc[["x", "y", "z"]].to_numpy(np.float64),
            gravity_tau_s=cfg.gravity_tau_s,
        )
    else:
        feats = mag_features(t_s, xyz_s, cfg.mag_features)
    out = detect_closures(
        pf1["step"].to_numpy(np.int64),
        pf1["t_ms"].to_numpy(np.int64),
        pf1[["x_m", "y_m"]].to_numpy(np.float64),
        t_s,
        feats,
        cfg,
    )
    cand = out.candidates
    ctx.note("msps", int(len(out.msps)))
    ctx.note("candidates", int(len(cand)))
    ctx.note("candidates_valid", int(cand["valid"].sum()))
    ctx.note(
        "rejected_by",
        {r: int(n) for r, n in cand.loc[~cand["valid"], "rejected_by"].value_counts().items()},
    )
    ctx.note("closures", int(len(out.valid)))
    return {
        "closures": out.valid,
        "closures_all": out.pairs,
        "closure_candidates": out.candidates,
        "msps": out.msps,
    }
