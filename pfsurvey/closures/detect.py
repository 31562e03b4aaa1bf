"""Loop-closure detection end to end: MSPs -> OBE-DTW -> split -> validate -> map to steps.

Pure function over arrays, callable without the pipeline (the ``closures`` stage is a
thin wrapper). Paper "Loop Closure Detection and Validation".

For each MSP, segment A (earlier) and B (later) give the magnetic samples within their
time spans; B's sequence is reversed for an anti-parallel MSP so both run the same way
in space. The shorter sequence is the DTW query (A on a tie). Each piece of the split
warping path is a candidate with N = its samples on B (later) and M = its samples on A
(earlier); validated candidates are thinned to step closures (`map_closures`).

Ours: after the paper's four rules a candidate must also pass the relative matching-cost
rule (``closures.max_cost_ratio``, `pfsurvey.closures.validate.cost_scale`); optionally
(``closures.cost_split_window``) the path is first cut where the local cost is too high.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from pfsurvey.closures.dtw import obe_dtw
from pfsurvey.closures.magnetic import positions_at, samples_in_span
from pfsurvey.closures.mapping import map_closures
from pfsurvey.closures.msp import find_msps
from pfsurvey.closures.validate import cost_scale, split_at_cost, split_warping_path, validate_match
from pfsurvey.config import ClosuresConfig

__all__ = [
    "detect_closures",
    "DetectedClosures",
    "CLOSURE_COLUMNS",
    "CANDIDATE_COLUMNS",
    "MSP_COLUMNS",
]

CLOSURE_COLUMNS = ["step", "partner_step", "t_ms", "partner_t_ms", "candidate"]
CANDIDATE_COLUMNS = [
    "candidate",
    "msp",
    "n_start_ms",
    "n_end_ms",
    "m_start_ms",
    "m_end_ms",
    "len_n_m",
    "len_m_m",
    "mean_dist_m",
    "var_dist_m2",
    "dtw_norm_dist",
    "cost_ratio",
    "valid",
    "rejected_by",
]
MSP_COLUMNS = ["a_start", "a_end", "b_start", "b_end"]


@dataclass(frozen=True)
class DetectedClosures:
    """What `detect_closures` finds on one trajectory.

    Attributes
    ----------
    valid : DataFrame
        `CLOSURE_COLUMNS`: the validated step closures, one row per (step, partner_step).
    pairs : DataFrame
        The step closures of every candidate before validation, with a ``valid`` column
        (the paper's "before" counts).
    candidates : DataFrame
        `CANDIDATE_COLUMNS`: one row per warping-path piece, ``rejected_by`` empty when
        valid.
    msps : DataFrame
        `MSP_COLUMNS`: the matching segment pairs, trajectory row indices.
    """

    valid: pd.DataFrame
    pairs: pd.DataFrame
    candidates: pd.DataFrame
    msps: pd.DataFrame


def _frame(rows: list[dict], columns: list[str], dtypes: dict[str, str]) -> pd.DataFrame:
    df = pd.DataFrame(rows, columns=columns)
    return df.astype(dtypes)


def _step_closures(
    found: list[tuple[np.ndarray, np.ndarray, int, bool]], step_ids: np.ndarray, st: np.ndarray
) -> pd.DataFrame:
    """The step closures of every candidate, in candidate order (``closures_all``, unsorted).

    Parameters
    ----------
    found : list of (later, partner, candidate, valid)
        Per candidate, the (c,) int64 trajectory row indices of its later steps and of
        their partners (`map_closures`), its candidate number and whether it is valid.
    step_ids : (s,) int64
        Step numbers of the trajectory rows.
    st : (s,) float64, ms
        Step end times.

    Returns
    -------
    DataFrame with `CLOSURE_COLUMNS` and ``valid``; times rounded half to even, ms.
    """
    none = np.zeros(0, dtype=np.int64)
    later = np.concatenate([none] + [f[0] for f in found]).astype(np.int64)
    partner = np.concatenate([none] + [f[1] for f in found]).astype(np.int64)
    counts = [len(f[0]) for f in found]
    return pd.DataFrame(
        {
            "step": step_ids[later].astype(np.int64),
            "partner_step": step_ids[partner].astype(np.int64),
            "t_ms": np.rint(st[later]).astype(np.int64),
            "partner_t_ms": np.rint(st[partner]).astype(np.int64),
            "candidate": np.repeat([f[2] for f in found], counts).astype(np.int64),
            "valid": np.repeat([f[3] for f in found], counts).astype(bool),
        },
        columns=CLOSURE_COLUMNS + ["valid"],
    )


def detect_closures(
    step_ids: np.ndarray,
    step_t_ms: np.ndarray,
    step_xy: np.ndarray,
    sample_t_ms: np.ndarray,
    features: np.ndarray,
    cfg: ClosuresConfig = ClosuresConfig(),
) -> DetectedClosures:
    """Find validated PDR loop closures on a PF1 trajectory.

    Parameters
    ----------
    step_ids : (s,) int
        Step numbers of the trajectory rows.
    step_t_ms : (s,) int, ms, increasing
        Step end times.
    step_xy : (s, 2) float, m
        PF1 positions at the step end points.
    sample_t_ms : (n,) float, ms, increasing
        Magnetic sample times (already resampled).
    features : (n,) or (n, k) float
        Magnetic features per sample (uT).
    cfg : ClosuresConfig

    Returns
    -------
    DetectedClosures
        The validated closures, every candidate's step pairs, the candidates and the MSPs.
    """
    step_ids = np.asarray(step_ids, dtype=np.int64)
    st = np.asarray(step_t_ms, dtype=np.float64)
    xy = np.asarray(step_xy, dtype=np.float64)
    t = np.asarray(sample_t_ms, dtype=np.float64)
    f = np.asarray(features, dtype=np.float64)
    f = f[:, None] if f.ndim == 1 else f
    inside = (t >= st[0]) & (t <= st[-1]) if len(st) else np.zeros(len(t), bool)
    t, f = t[inside], f[inside]
    sxy = positions_at(t, st, xy) if len(st) else np.zeros((0, 2))

    scale = cost_scale(f)
    limit = cfg.max_cost_ratio * scale if cfg.max_cost_ratio > 0 else np.inf
    msps = find_msps(
        xy, cfg.msp_radius_m, cfg.msp_min_sep_steps, cfg.min_segment_steps, cfg.msp_max_sep_steps
    )
    closures: list[tuple[np.ndarray, np.ndarray, int, bool]] = []
    cands: list[dict] = []
    for mi, msp in enumerate(msps):
        a0, a1 = samples_in_span(t, st[msp.a_start], st[msp.a_end])
        b0, b1 = samples_in_span(t, st[msp.b_lo], st[msp.b_hi])
        a_idx = np.arange(a0, a1)
        b_idx = np.arange(b0, b1)
        if not msp.parallel:
            b_idx = b_idx[::-1]
        if len(a_idx) < 2 or len(b_idx) < 2:
            continue
        q_is_a = len(a_idx) <= len(b_idx)
        q_idx, r_idx = (a_idx, b_idx) if q_is_a else (b_idx, a_idx)
        res = obe_dtw(f[q_idx], f[r_idx])
        pieces = split_warping_path(res.index1, res.index2, cfg.split_run_samples)
        if cfg.cost_split_window > 0 and np.isfinite(limit):
            pieces = [
                pc
                for p1, p2 in pieces
                for pc in split_at_cost(
                    p1,
                    p2,
                    np.linalg.norm(f[q_idx[p1]] - f[r_idx[p2]], axis=1),
                    limit,
                    cfg.cost_split_window,
                )
            ]
        for p1, p2 in pieces:
            qa, ra = q_idx[p1], r_idx[p2]
            m_s, n_s = (qa, ra) if q_is_a else (ra, qa)  # M on A (earlier), N on B (later)
            n_lo, n_hi = int(n_s.min()), int(n_s.max())
            m_lo, m_hi = int(m_s.min()), int(m_s.max())
            v = validate_match(
                sxy[n_lo : n_hi + 1],
                sxy[m_lo : m_hi + 1],
                sxy[n_s],
                sxy[m_s],
                min_length_m=cfg.min_length_m,
                max_length_ratio=cfg.max_length_ratio,
                max_mean_dist_m=cfg.max_mean_dist_m,
                max_dist_var_m2=cfg.max_dist_var_m2,
            )
            cost = float(np.linalg.norm(f[n_s] - f[m_s], axis=1).mean())
            if v.valid and not cost <= limit:  # ours, after the paper's four rules
                v = replace(v, rejected_by="cost")
            cid = len(cands)
            cands.append(
                {
                    "candidate": cid,
                    "msp": mi,
                    "n_start_ms": round(t[n_lo]),
                    "n_end_ms": round(t[n_hi]),
                    "m_start_ms": round(t[m_lo]),
                    "m_end_ms": round(t[m_hi]),
                    "len_n_m": v.len_n_m,
                    "len_m_m": v.len_m_m,
                    "mean_dist_m": v.mean_dist_m,
                    "var_dist_m2": v.var_dist_m2,
                    "dtw_norm_dist": res.normalized_distance,
                    "cost_ratio": cost / scale if scale > 0 else np.inf,
                    "valid": v.valid,
                    "rejected_by": v.rejected_by,
                }
            )
            later, partner, _ = map_closures(st, t[n_s], t[m_s], cfg.msp_min_sep_steps)
            closures.append((later, partner, cid, v.valid))
    every = _step_closures(closures, step_ids, st)
    every = every.sort_values(["step", "partner_step"], kind="stable").reset_index(drop=True)
    cl = (
        every.loc[every["valid"], CLOSURE_COLUMNS]
        .drop_duplicates(["step", "partner_step"])
        .reset_index(drop=True)
    )
    cd = _frame(
        cands,
        CANDIDATE_COLUMNS,
        {
            "candidate": "int64",
            "msp": "int64",
            "n_start_ms": "int64",
            "n_end_ms": "int64",
            "m_start_ms": "int64",
            "m_end_ms": "int64",
            "len_n_m": "float64",
            "len_m_m": "float64",
            "mean_dist_m": "float64",
            "var_dist_m2": "float64",
            "dtw_norm_dist": "float64",
            "cost_ratio": "float64",
            "valid": "bool",
            "rejected_by": "str",
        },
    )
    ms = _frame([vars(m) for m in msps], MSP_COLUMNS, {c: "int64" for c in MSP_COLUMNS})
    return DetectedClosures(valid=cl, pairs=every, candidates=cd, msps=ms)
