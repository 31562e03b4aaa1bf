"""``pfsurvey evaluate``: accuracy of every trajectory method against ground truth.

Truth comes from the ingest artefact's ``truth`` table and the walk's ``truth_kind``:

* ``dense`` (simulator): the truth is interpolated in time at each estimated point;
* ``waypoints`` (ILC20 surveyor clicks): each method's trajectory is interpolated in time at
  each waypoint's time (waypoints outside the trajectory's time span are not scored).

Methods: what the stages declare with ``@stage(scores=...)``
(`pfsurvey.pipeline.registry.Score`): each filter's own table (``pdr``, ``pf1``, ``pf2``, a
plugin's), then the tables whose ``method`` column holds several (the conventional
baselines, the ablations); floor entries gather the floor stages' summary scores (RSS90,
positioning). The walk's truth, its metadata and its loop closures come from the stages
that provide those roles (`pfsurvey.pipeline.registry.provider`), read through the
artefact root's `pfsurvey.pipeline.view.RunView`. Room accuracy
is the share of estimated points whose room (floorplan lookup) is the true room; null where
the truth has no rooms. ``room_accuracy_door_tol`` counts a point right when its room is a
room the surveyor is in at some time within ±`DOOR_TOL_MS` of it, so a door crossing placed
a step early or late is not a wrong room (the paper's sense: rooms entered in error). Loop
closures are counted true when the two true positions are
within 1.5 m (`CLOSURE_TRUE_M`).

A walk's surveyor check-ins (``checkins.parquet``) are taps the pipeline was given: their
waypoints are left out of the waypoint score (`scored_truth`), so that a walk's figures say
how well the walk is known between and beyond its taps; ``given_checkins`` counts them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pfsurvey.pipeline.registry import Role, Score, provider, topo_order, walk_summary_notes
from pfsurvey.pipeline.view import RunView
from pfsurvey.trajectory import interpolate_xy

__all__ = [
    "evaluate",
    "evaluate_tasks",
    "trajectory_errors",
    "room_hits",
    "truth_rooms",
    "CLOSURE_TRUE_M",
    "DOOR_TOL_MS",
    "method_scores",
    "walk_info",
    "floor_lines",
    "text_cell",
]

CLOSURE_TRUE_M = 1.5
DOOR_TOL_MS = 1500


def method_scores() -> list[tuple[str, Score]]:
    """(stage, score) of every trajectory score in pipeline order: the tables of one method
    first, then those whose ``method`` column names several."""
    scores = [(st.name, sc) for st in topo_order() for sc in st.scores if sc.kind == "trajectory"]
    return [x for x in scores if x[1].method is not None] + [
        x for x in scores if x[1].method is None
    ]


def _interp_xy(t_src: np.ndarray, x: np.ndarray, y: np.ndarray, t: np.ndarray):
    return interpolate_xy(t, t_src, x, y, outside="clamp")[:2]


def trajectory_errors(est: pd.DataFrame, truth: pd.DataFrame, kind: str) -> np.ndarray:
    """Position errors (m) of an estimated trajectory against truth.

    Parameters
    ----------
    est : DataFrame with t_ms, x_m, y_m (time-sorted)
    truth : DataFrame with t_ms, x_m, y_m
    kind : "dense" (truth interpolated at estimate times) or "waypoints"
        (estimate interpolated at waypoint times inside its span)
    """
    te, tt = est["t_ms"].to_numpy(float), truth["t_ms"].to_numpy(float)
    if kind == "dense":
        inside = (te >= tt[0]) & (te <= tt[-1])
        tx, ty = _interp_xy(tt, truth["x_m"].to_numpy(), truth["y_m"].to_numpy(), te[inside])
        ex, ey = est["x_m"].to_numpy()[inside], est["y_m"].to_numpy()[inside]
    else:
        inside = (tt >= te[0]) & (tt <= te[-1])
        ex, ey = _interp_xy(te, est["x_m"].to_numpy(), est["y_m"].to_numpy(), tt[inside])
        tx, ty = truth["x_m"].to_numpy()[inside], truth["y_m"].to_numpy()[inside]
    return np.hypot(ex - tx, ey - ty)


def truth_rooms(t: np.ndarray, truth: pd.DataFrame, fp=None) -> np.ndarray:
    """(n,) str: the surveyor's room at times ``t`` (ms).

    With a floorplan, the room holding the truth position interpolated at ``t`` (as
    `trajectory_errors` compares positions); where that lies in no room (a chord across a
    corner), and without a floorplan, the label of the truth sample nearest in time. Taking
    the next sample instead would judge an estimate against the truth up to one sample
    period later: at 10 Hz truth even the true positions at the step times scored 99.5-99.7 %
    per step on simulated walks.
    """
    t = np.asarray(t, dtype=np.int64)
    tt = truth["t_ms"].to_numpy()
    tr = truth["room"].to_numpy(object).astype(str)
    if len(tt) > 1:
        j = np.clip(np.searchsorted(tt, t), 1, len(tt) - 1)
        near = np.where(t - tt[j - 1] <= tt[j] - t, j - 1, j)
    else:
        near = np.zeros(t.size, np.int64)
    out = tr[near]
    if fp is not None and len(tt) > 1:
        x, y = _interp_xy(tt, truth["x_m"].to_numpy(), truth["y_m"].to_numpy(), t)
        room = np.asarray(fp.room_of(x, y), dtype=object)
        have = np.array([r is not None for r in room], dtype=bool)
        out = out.copy()
        out[have] = room[have].astype(str)
    return out


def room_hits(
    t_est: np.ndarray, est_room: np.ndarray, truth: pd.DataFrame, tol_ms: int = 0, fp=None
) -> np.ndarray:
    """(n,) bool: each estimated point's room is the true room at its time (`truth_rooms`),
    or (``tol_ms`` > 0) a room the truth is in at some time within ±tol_ms of it.

    Parameters
    ----------
    t_est : (n,) int64, ms
    est_room : (n,) room names of the estimated points (floorplan lookup)
    truth : DataFrame with t_ms and room (and x_m, y_m with ``fp``)
    tol_ms : int, ms
    fp : Floorplan, optional
        Gives the true room at the exact time (see `truth_rooms`).
    """
    tt = truth["t_ms"].to_numpy()
    tr = truth["room"].to_numpy(object).astype(str)
    got = np.asarray(est_room, dtype=object).astype(str)
    ok = got == truth_rooms(t_est, truth, fp)
    if tol_ms > 0:
        lo = np.searchsorted(tt, t_est - tol_ms, side="left")
        hi = np.searchsorted(tt, t_est + tol_ms, side="right")
        for i in np.flatnonzero(~ok):
            ok[i] = got[i] in set(tr[lo[i] : max(hi[i], lo[i] + 1)])
    return ok


def _room_accuracy(est: pd.DataFrame, truth: pd.DataFrame, fp, tol_ms: int = 0) -> float | None:
    """Share of `room_hits`; None without rooms or floorplan."""
    if "room" not in truth or fp is None or len(est) == 0:
        return None
    rooms = fp.room_of(est["x_m"].to_numpy(float), est["y_m"].to_numpy(float))
    return float(room_hits(est["t_ms"].to_numpy(), rooms, truth, tol_ms, fp).mean())


def _closure_counts(
    view: RunView, by_stage: dict[str, dict], truth: pd.DataFrame, kind: str
) -> dict[str, Any]:
    """Step-level loop closures true/false after validation (the ``closures`` role) and
    before (``closures_before``: every candidate's closures), against dense truth."""
    from pfsurvey.closures.truth import count_true_false

    out: dict[str, Any] = {
        "closures_true": None,
        "closures_false": None,
        "closures_true_before": None,
        "closures_false_before": None,
    }
    if kind != "dense":
        return out
    for role, suffix in ((Role.CLOSURES, ""), (Role.CLOSURES_BEFORE, "_before")):
        prov = provider(role, by_stage)
        if prov is None:
            continue
        p = view.table_path(by_stage[prov[0]], prov[1])
        if p.exists():
            t, f = count_true_false(pd.read_parquet(p), truth, CLOSURE_TRUE_M)
            out[f"closures_true{suffix}"], out[f"closures_false{suffix}"] = t, f
    return out


def walk_info(stages: dict[str, dict]) -> dict[str, Any]:
    """A walk's summary notes (``@stage(summary_notes=...)``) from its stages' manifests.

    ``stages`` maps a stage name to its run record with a ``manifest`` (as `evaluate`
    builds them). Returns heading_source, heading_start_deg, heading_sigma_deg,
    heading_usable_share, heading_reason (steps), quality and quality_reasons (quality);
    None where absent.
    """
    out: dict[str, Any] = {}
    for name, keys in walk_summary_notes().items():
        rec = stages.get(name)
        notes = rec["manifest"].notes if rec is not None and rec.get("manifest") else {}
        out.update({k: notes.get(k) for k in keys})
    return out


def evaluate(art: str | Path, keep_errors: bool = False) -> dict[str, list[dict[str, Any]]]:
    """Evaluate every building's current artefacts under ``art`` (docs/contract.md
    ``evaluate --json``).

    Returns
    -------
    dict
        ``{"walks": [...], "floors": [...]}``; one walk entry per walk and method with
        building, floor, walk, method, n, error_p50_m, error_p90_m, room_accuracy,
        room_accuracy_door_tol, closures_true, closures_false, seconds per stage and the walk's
        `walk_info` (heading source, quality verdict). With ``keep_errors`` each
        walk entry also holds ``errors``, the per-point errors (m, ndarray) behind its
        percentiles (not JSON-serialisable; for the report's CDFs).
    """
    view = RunView(art)
    return evaluate_tasks(art, list(view.records()), keep_errors=keep_errors, view=view)


def scored_truth(truth: pd.DataFrame, checkins: pd.DataFrame | None) -> pd.DataFrame:
    """The waypoints a walk is scored on: those that are not a given check-in.

    Parameters
    ----------
    truth : DataFrame
        Waypoints: t_ms, x_m, y_m.
    checkins : DataFrame or None
        The walk's check-ins (t_ms, source, ...); only ``source == "tap"`` rows are taps
        from the truth (a ``chain`` check-in is the next walk's start).

    Returns
    -------
    DataFrame
        ``truth`` without the rows whose t_ms is a tap check-in's.

    Examples
    --------
    >>> t = pd.DataFrame({"t_ms": [0, 10, 20], "x_m": [0.0, 1, 2], "y_m": [0.0, 0, 0]})
    >>> c = pd.DataFrame({"t_ms": [10, 20], "source": ["tap", "chain"]})
    >>> scored_truth(t, c)["t_ms"].tolist()
    [0, 20]
    """
    if checkins is None or not len(checkins):
        return truth
    given = checkins.loc[checkins["source"] == "tap", "t_ms"].to_numpy()
    return truth[~truth["t_ms"].isin(given)]


def _walk_entries(
    view: RunView, b: str, f: str, w: str, stages: dict[str, dict], keep_errors: bool
) -> list[dict[str, Any]]:
    """The scored methods of one walk (none without truth)."""
    prov = provider(Role.TRUTH, stages)
    if prov is None or not view.table_path(stages[prov[0]], prov[1]).exists():
        return []
    truth = pd.read_parquet(view.table_path(stages[prov[0]], prov[1]))
    meta = view.walk_meta(b, w)
    kind = (meta.truth_kind if meta is not None else None) or "dense"
    n_given = 0
    ck = provider(Role.CHECKINS, stages)
    if kind == "waypoints" and ck is not None:
        ck_path = view.table_path(stages[ck[0]], ck[1])
        if ck_path.exists():
            n_all = len(truth)
            truth = scored_truth(truth, pd.read_parquet(ck_path))
            n_given = n_all - len(truth)
    fp = view.floorplan(b, f) if kind == "dense" else None  # only room accuracy needs it
    seconds = {s: round(float(r["manifest"].elapsed_s), 4) for s, r in stages.items()}
    info = walk_info(stages)
    closures = _closure_counts(view, stages, truth, kind)
    out = []
    for stage_name, sc in method_scores():
        rec = stages.get(stage_name)
        if rec is None or not (path := view.table_path(rec, sc.table)).exists():
            continue
        df = pd.read_parquet(path)
        groups = (
            [(sc.method_name(), df)]
            if sc.method is not None
            else list(df.groupby("method", sort=True))
        )
        for meth, est in groups:
            est = est.sort_values("t_ms")
            err = trajectory_errors(est, truth, kind)
            entry = {
                "building": b,
                "floor": f,
                "walk": w,
                "method": meth,
                "truth": kind,
                "n": int(err.size),
                "given_checkins": n_given,
                "error_p50_m": float(np.percentile(err, 50)) if err.size else None,
                "error_p90_m": float(np.percentile(err, 90)) if err.size else None,
                "room_accuracy": _room_accuracy(est, truth, fp) if kind == "dense" else None,
                "room_accuracy_door_tol": _room_accuracy(est, truth, fp, DOOR_TOL_MS)
                if kind == "dense"
                else None,
                "seconds": seconds,
                **info,
            }
            if keep_errors:
                entry["errors"] = err
            entry.update(closures if sc.closures else {k: None for k in closures})
            out.append(entry)
    return out


def _floor_entry(view: RunView, b: str, f: str, stages: dict[str, dict]) -> dict[str, Any]:
    entry: dict[str, Any] = {"building": b, "floor": f}
    for st in topo_order():
        rec = stages.get(st.name)
        if rec is None:
            continue
        for sc in st.scores:
            p = view.table_path(rec, sc.table)
            if sc.kind == "trajectory" or not p.exists():
                continue
            df = pd.read_parquet(p)
            name = sc.name or st.name
            if sc.kind == "floor_row":
                entry.update(
                    {f"{name}_{k}": v for k, v in df.iloc[0].to_dict().items() if k != "floor"}
                )
            else:
                entry[name] = [
                    {
                        k: (float(v) if isinstance(v, (float, np.floating)) else v)
                        for k, v in r.items()
                        if k != "floor"
                    }
                    for r in df.to_dict("records")
                ]
    return entry


def evaluate_tasks(
    art: str | Path,
    tasks: list[dict[str, Any]],
    keep_errors: bool = False,
    view: RunView | None = None,
) -> dict[str, list[dict[str, Any]]]:
    """`evaluate` over the given task records (run.json ``tasks`` entries: stage, building,
    floor, walk, status, key) instead of every current one."""
    view = view or RunView(art)
    by_walk: dict[tuple, dict[str, dict]] = {}
    floors: dict[tuple, dict[str, dict]] = {}
    for r in tasks:
        if r["status"] not in ("ok", "cached"):
            continue
        m = view.manifest(r)
        if m is None:
            continue
        r = dict(r, manifest=m)
        if r.get("walk"):
            by_walk.setdefault((r["building"], r["floor"], r["walk"]), {})[r["stage"]] = r
        elif r.get("floor"):
            floors.setdefault((r["building"], r["floor"]), {})[r["stage"]] = r
    walks_out: list[dict[str, Any]] = []
    for (b, f, w), stages in sorted(by_walk.items()):
        walks_out += _walk_entries(view, b, f, w, stages, keep_errors)
    floors_out = [_floor_entry(view, b, f, stages) for (b, f), stages in sorted(floors.items())]
    return {"walks": walks_out, "floors": floors_out}


def text_cell(v: Any, fmt: str = ".4g") -> str:
    """One value of a text table: numbers in ``fmt``, missing or non-finite ones as ``-``."""
    if v is None:
        return "-"
    if isinstance(v, (float, np.floating)):
        return format(float(v), fmt) if np.isfinite(v) else "-"
    return str(v)


def floor_lines(entry: dict[str, Any]) -> list[str]:
    """One floor entry of `evaluate_tasks` as plain text lines (what ``evaluate`` prints).

    Parameters
    ----------
    entry : dict
        ``building``, ``floor``, scalar figures and lists of records (a table each).

    Returns
    -------
    list of str
        ``floor B/F``, then one ``key value`` line per scalar figure, then each table
        under its name, columns aligned. No JSON.
    """
    out = [f"floor {entry['building']}/{entry['floor']}"]
    rest = {k: v for k, v in entry.items() if k not in ("building", "floor")}
    width = max((len(k) for k, v in rest.items() if not isinstance(v, list)), default=0)
    out += [f"  {k:<{width}}  {text_cell(v)}" for k, v in rest.items() if not isinstance(v, list)]
    for name, rows in rest.items():
        if not isinstance(rows, list) or not rows:
            continue
        cols = list(dict.fromkeys(c for r in rows for c in r))
        cells = [[text_cell(r.get(c)) for c in cols] for r in rows]
        w = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
        out.append(f"  {name}:")
        out.append("    " + "  ".join(f"{c:>{w[i]}}" for i, c in enumerate(cols)))
        out += ["    " + "  ".join(f"{x:>{w[i]}}" for i, x in enumerate(row)) for row in cells]
    return out
