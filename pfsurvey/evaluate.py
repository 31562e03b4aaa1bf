"""``pfsurvey evaluate``: accuracy of every trajectory method against ground truth.

Truth comes from the ingest artefact's ``truth`` table and the walk's ``truth_kind``:

* ``dense`` (simulator): the truth is interpolated in time at each estimated point;
* ``waypoints`` (ILC20 surveyor clicks): each method's trajectory is interpolated in time at
  each waypoint's time (waypoints outside the trajectory's time span are not scored).

Methods: ``pdr`` (the steps table), every trajectory stage (``pf1``, ``pf2``), and any
table with a ``method`` column holding several (the conventional baselines). Room accuracy
is the share of estimated points whose room (floorplan lookup) is the true room; null where
the truth has no rooms. ``room_accuracy_door_tol`` counts a point right when its room is a
room the surveyor is in at some time within ±`DOOR_TOL_MS` of it, so a door crossing placed
a step early or late is not a wrong room (the paper's sense: rooms entered in error). Loop
closures are counted true when the two true positions are
within 1.5 m (`CLOSURE_TRUE_M`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pfsurvey.io.building import read_walk_toml, walk_dir
from pfsurvey.pipeline.store import ArtefactStore
from pfsurvey.trajectory import interpolate_xy

__all__ = ["evaluate", "evaluate_tasks", "trajectory_errors", "room_hits", "truth_rooms",
           "CLOSURE_TRUE_M", "DOOR_TOL_MS", "METHOD_TABLES"]

CLOSURE_TRUE_M = 1.5
DOOR_TOL_MS = 1500

#: (stage, table) pairs holding a trajectory; a "method" column splits a table further.
METHOD_TABLES = (("steps", "steps", "pdr"), ("pf1", "pf1", "pf1"), ("pf2", "pf2", "pf2"),
                 ("pf1", "baselines", None), ("pf2", "ablations", None))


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


def room_hits(t_est: np.ndarray, est_room: np.ndarray, truth: pd.DataFrame,
              tol_ms: int = 0, fp=None) -> np.ndarray:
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
            ok[i] = got[i] in set(tr[lo[i]:max(hi[i], lo[i] + 1)])
    return ok


def _room_accuracy(est: pd.DataFrame, truth: pd.DataFrame, fp,
                   tol_ms: int = 0) -> float | None:
    """Share of `room_hits`; None without rooms or floorplan."""
    if "room" not in truth or fp is None or len(est) == 0:
        return None
    rooms = fp.room_of(est["x_m"].to_numpy(float), est["y_m"].to_numpy(float))
    return float(room_hits(est["t_ms"].to_numpy(), rooms, truth, tol_ms, fp).mean())


def _closure_counts(store: ArtefactStore, rec: dict | None, truth: pd.DataFrame,
                    kind: str) -> dict[str, Any]:
    """Step-level loop closures true/false after validation (``closures``) and before
    (``closures_all``: every candidate's closures), against dense truth."""
    from pfsurvey.closures.evaluate import count_true_false

    out: dict[str, Any] = {"closures_true": None, "closures_false": None,
                           "closures_true_before": None, "closures_false_before": None}
    if rec is None or kind != "dense":
        return out
    d = store.dir_for("closures", rec["key"])
    for table, suffix in (("closures", ""), ("closures_all", "_before")):
        if (d / f"{table}.parquet").exists():
            t, f = count_true_false(pd.read_parquet(d / f"{table}.parquet"), truth, CLOSURE_TRUE_M)
            out[f"closures_true{suffix}"], out[f"closures_false{suffix}"] = t, f
    return out


def walk_info(stages: dict[str, dict]) -> dict[str, Any]:
    """A walk's heading source and quality verdict from its stages' manifest notes.

    ``stages`` maps a stage name to its run record with a ``manifest`` (as `evaluate`
    builds them). Returns heading_source, heading_start_deg, heading_sigma_deg,
    heading_usable_share (steps), quality and quality_reasons (quality); None where absent.
    """
    def notes(stage):
        rec = stages.get(stage)
        return rec["manifest"].notes if rec is not None and rec.get("manifest") else {}

    st, q = notes("steps"), notes("quality")
    return {"heading_source": st.get("heading_source"),
            "heading_start_deg": st.get("heading_start_deg"),
            "heading_sigma_deg": st.get("heading_sigma_deg"),
            "heading_usable_share": st.get("heading_usable_share"),
            "quality": q.get("quality"), "quality_reasons": q.get("quality_reasons")}


def evaluate(art: str | Path, keep_errors: bool = False) -> dict[str, list[dict[str, Any]]]:
    """Evaluate the last run under ``art`` (DESIGN.md section 3 ``evaluate --json``).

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
    art = Path(art)
    run = json.loads((art / "run.json").read_text())
    return evaluate_tasks(art, run["tasks"], keep_errors=keep_errors)


def evaluate_tasks(art: str | Path, tasks: list[dict[str, Any]],
                   keep_errors: bool = False) -> dict[str, list[dict[str, Any]]]:
    """`evaluate` over the given task records (run.json ``tasks`` entries: stage, building,
    floor, walk, status, key) instead of the last run's."""
    art = Path(art)
    store = ArtefactStore(art)
    by_walk: dict[tuple, dict[str, dict]] = {}
    floors: dict[tuple, dict[str, dict]] = {}
    bdirs: dict[str, str] = {}
    for r in tasks:
        if r["status"] not in ("ok", "cached"):
            continue
        m = store.lookup(r["stage"], r["key"])
        if m is None:
            continue
        r = dict(r, manifest=m)
        bdirs.setdefault(r["building"], m.identity.get("bdir"))
        if r.get("walk"):
            by_walk.setdefault((r["building"], r["floor"], r["walk"]), {})[r["stage"]] = r
        elif r.get("floor"):
            floors.setdefault((r["building"], r["floor"]), {})[r["stage"]] = r
    walks_out: list[dict[str, Any]] = []
    fps: dict[tuple, Any] = {}
    for (b, f, w), stages in sorted(by_walk.items()):
        ing = stages.get("ingest")
        if ing is None or not (store.dir_for("ingest", ing["key"]) / "truth.parquet").exists():
            continue
        truth = pd.read_parquet(store.dir_for("ingest", ing["key"]) / "truth.parquet")
        bdir = bdirs.get(b)
        meta = read_walk_toml(walk_dir(bdir, w) / "walk.toml")
        kind = meta.truth_kind or "dense"
        if (b, f) not in fps and kind == "dense":  # only room accuracy needs the floorplan
            try:
                from pfsurvey.pipeline.context import load_floorplan_cached

                fps[(b, f)] = load_floorplan_cached(str(Path(bdir) / "floors" / f / "floorplan.geojson"))
            except Exception:  # noqa: BLE001 - room accuracy is optional
                fps[(b, f)] = None
        seconds = {s: round(float(r["manifest"].elapsed_s), 4) for s, r in stages.items()}
        info = walk_info(stages)
        closures = _closure_counts(store, stages.get("closures"), truth, kind)
        for stage_name, table, method in METHOD_TABLES:
            rec = stages.get(stage_name)
            if rec is None:
                continue
            path = store.dir_for(stage_name, rec["key"]) / f"{table}.parquet"
            if not path.exists():
                continue
            df = pd.read_parquet(path)
            groups = [(method, df)] if method else list(df.groupby("method", sort=True))
            for meth, est in groups:
                est = est.sort_values("t_ms")
                err = trajectory_errors(est, truth, kind)
                entry = {"building": b, "floor": f, "walk": w, "method": meth,
                         "truth": kind, "n": int(err.size),
                         "error_p50_m": float(np.percentile(err, 50)) if err.size else None,
                         "error_p90_m": float(np.percentile(err, 90)) if err.size else None,
                         "room_accuracy": _room_accuracy(est, truth, fps[(b, f)])
                         if kind == "dense" else None,
                         "room_accuracy_door_tol": _room_accuracy(
                             est, truth, fps[(b, f)], DOOR_TOL_MS) if kind == "dense" else None,
                         "seconds": seconds, **info}
                if keep_errors:
                    entry["errors"] = err
                entry.update(closures if meth in ("pf1", "pf2")
                             else {k: None for k in closures})
                walks_out.append(entry)
    floors_out = []
    for (b, f), stages in sorted(floors.items()):
        entry: dict[str, Any] = {"building": b, "floor": f}
        rec = stages.get("rss90")
        if rec is not None:
            p = store.dir_for("rss90", rec["key"]) / "rss90_summary.parquet"
            if p.exists():
                entry.update({f"rss90_{k}": v for k, v in pd.read_parquet(p).iloc[0].to_dict().items()
                              if k != "floor"})
        rec = stages.get("positioning")
        if rec is not None:
            p = store.dir_for("positioning", rec["key"]) / "positioning.parquet"
            if p.exists():
                entry["positioning"] = [
                    {k: (float(v) if isinstance(v, (float, np.floating)) else v)
                     for k, v in r.items() if k != "floor"}
                    for r in pd.read_parquet(p).to_dict("records")]
        floors_out.append(entry)
    return {"walks": walks_out, "floors": floors_out}
