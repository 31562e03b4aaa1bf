"""The surveyor's view of a walk's check-ins: each tap against the trajectory (issue 22).

A check-in's residual is the distance from its tapped position to the trajectory (PF2 when
it ran, else PF1, else PDR) at the check-in's time. A residual above `FLAG_SIGMAS` times
the check-in's own sigma_m is flagged: a mistaken tap is a normal error, and the surveyor
should see which one it was. Check-ins come from the walk's ``checkins.parquet`` in the
building directory.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pfsurvey.io.checkins import CHECKINS_FILE, read_checkins

__all__ = [
    "FLAG_SIGMAS",
    "checkins_path",
    "checkin_residuals",
    "read_residuals",
    "floor_checkins",
    "floor_summary_html",
    "walk_checkins_html",
]

#: a check-in further than this many of its sigmas from the trajectory is flagged
FLAG_SIGMAS = 3.0


def checkins_path(bdir: str | Path | None, walk: str) -> Path | None:
    """The walk's ``checkins.parquet`` under building directory ``bdir``, if there is one."""
    if not bdir:
        return None
    p = Path(bdir) / "walks" / walk / CHECKINS_FILE
    return p if p.is_file() else None


def checkin_residuals(checkins: pd.DataFrame, traj: pd.DataFrame | None) -> pd.DataFrame:
    """Each check-in against a trajectory at its time.

    Parameters
    ----------
    checkins : DataFrame
        `pfsurvey.io.checkins.read_checkins`'s table, shape (k, 5).
    traj : DataFrame or None
        t_ms (increasing, ms), x_m, y_m (m); None: no trajectory.

    Returns
    -------
    DataFrame, shape (k, 11)
        The check-in columns plus est_x_m, est_y_m (the trajectory at t_ms, m), residual_m
        (m), z (residual_m / sigma_m), flagged (z > `FLAG_SIGMAS`) and outside (t_ms
        before the trajectory's first time or after its last: the trajectory is a step
        table, and a surveyor who has stopped walking is where the last step left them,
        so such a check-in is compared with that end). NaN, and not flagged, when there is
        no trajectory.
    """
    out = checkins.reset_index(drop=True).copy()
    t = out["t_ms"].to_numpy(float)
    ex = np.full(t.size, np.nan)
    ey = np.full(t.size, np.nan)
    outside = np.zeros(t.size, bool)
    if traj is not None and len(traj) >= 1 and t.size:
        tt = traj["t_ms"].to_numpy(float)
        outside = (t < tt[0]) | (t > tt[-1])
        ex = np.interp(t, tt, traj["x_m"].to_numpy(float))
        ey = np.interp(t, tt, traj["y_m"].to_numpy(float))
    out["est_x_m"], out["est_y_m"] = ex, ey
    res = np.hypot(out["x_m"].to_numpy(float) - ex, out["y_m"].to_numpy(float) - ey)
    out["residual_m"] = res
    out["z"] = res / out["sigma_m"].to_numpy(float)
    with np.errstate(invalid="ignore"):
        out["flagged"] = np.nan_to_num(out["z"].to_numpy(float), nan=0.0) > FLAG_SIGMAS
    out["outside"] = outside
    return out


def read_residuals(path: str | Path | None, traj: pd.DataFrame | None) -> pd.DataFrame | None:
    """`checkin_residuals` of the check-ins at ``path`` (None when there is no file)."""
    if path is None:
        return None
    return checkin_residuals(read_checkins(path), traj)


# ----------------------------------------------------------------------------- pages


def _trajectory(w) -> tuple[pd.DataFrame | None, str]:
    """The walk's best trajectory for the residuals: the final filter's (PF2), else the one
    before (PF1), else the dead reckoning (PDR)."""
    import pyarrow.parquet as pq

    from pfsurvey.pipeline.registry import Role, get_stage, tables_for

    order = tables_for(Role.TRAJECTORY)[::-1] + tables_for(Role.DEAD_RECKONING)
    for stage, table in order:
        sc = next((sc for sc in get_stage(stage).scores if sc.table == table), None)
        label = sc.label if sc is not None and sc.label else table
        p = w.table(stage, table)
        if p is not None:
            try:
                return pq.read_table(p, columns=["t_ms", "x_m", "y_m"]).to_pandas(), label
            except (OSError, KeyError, ValueError):
                continue
    return None, ""


def floor_checkins(b, f) -> dict[str, dict]:
    """Per walk of floor ``f`` (of building ``b``) with check-ins: ``res`` (the
    `checkin_residuals` table), ``against`` (PF2, PF1, PDR or ""), ``t0_ms`` (the
    trajectory's first time, ms) and ``next`` (per row, the walk that starts at a chain
    check-in's position, or None). A check-in file that cannot be read gives ``error``."""
    from pfsurvey.errors import InputError

    paths = {w.walk: checkins_path(b.bdir, w.walk) for w in f.walks}
    out: dict[str, dict] = {}
    if not any(paths.values()):
        return out
    starts: dict[tuple[float, float], list[str]] = {}
    for w in f.walks:
        m = w.walk_meta()
        if m is not None:
            starts.setdefault((round(m.start_x_m, 4), round(m.start_y_m, 4)), []).append(w.walk)
    for w in f.walks:
        p = paths[w.walk]
        if p is None:
            continue
        traj, label = _trajectory(w)
        try:
            res = read_residuals(p, traj)
        except InputError as exc:
            out[w.walk] = {"error": str(exc)}
            continue
        assert res is not None
        nxt = [
            next(
                (o for o in starts.get((round(r.x_m, 4), round(r.y_m, 4)), []) if o != w.walk),
                None,
            )
            if r.source == "chain"
            else None
            for r in res.itertuples()
        ]
        t0 = float(traj["t_ms"].iloc[0]) if traj is not None and len(traj) else None
        out[w.walk] = {"res": res, "against": label, "t0_ms": t0, "next": nxt}
    return out


def floor_summary_html(ci: dict[str, dict]) -> str:
    """One box for the floor page: check-ins, chained walk ends and flagged taps."""
    if not ci:
        return ""
    rows = [v["res"] for v in ci.values() if "res" in v]
    n = sum(len(r) for r in rows)
    n_chain = sum(int((r["source"] == "chain").sum()) for r in rows)
    n_flag = sum(int(r["flagged"].sum()) for r in rows)
    return (
        f'<span class="box" title="walks/&lt;walk&gt;/checkins.parquet">check-ins: {n} on '
        f"{len(ci)} walks ({n_chain} from chained walks)"
        + (f', <b class="bad">{n_flag} over {FLAG_SIGMAS:g} σ off</b>' if n_flag else "")
        + "</span>"
    )


def walk_checkins_html(info: dict | None) -> str:
    """The walk page's check-in section: a table of the taps and their residuals."""
    from pfsurvey.report.pages import esc, fmt

    head = '<h2 id="checkins">Check-ins</h2>'
    if info is None:
        return (
            head + '<p class="muted">No check-ins: only the start was given '
            "(walks/&lt;walk&gt;/checkins.parquet).</p>"
        )
    if "error" in info:
        return head + f'<p class="bad">Check-ins not read: {esc(info["error"])}</p>'
    res, against, t0 = info["res"], info["against"], info["t0_ms"]
    n_flag = int(res["flagged"].sum())
    rows = []
    for i, (r, nxt) in enumerate(zip(res.itertuples(), info["next"]), 1):
        src = "tap" if r.source == "tap" else "chain"
        if r.source == "chain":
            src = "chain: next walk's start" + (
                f' (<a href="walk-{esc(nxt)}.html">{esc(nxt)}</a>)' if nxt else ""
            )
        z = r.z if np.isfinite(r.z) else None
        cls = ' class="error"' if r.flagged else ""
        verdict = (
            f'<b class="bad">over {FLAG_SIGMAS:g} σ: a mistaken tap, or the trajectory is off</b>'
            if r.flagged
            else ("no trajectory" if z is None else "ok")
        )
        if r.outside:
            verdict += " (outside the steps' time span: against the nearest end)"
        rows.append(
            f"<tr{cls}><td>{i}</td>"
            f"<td class=num>{fmt((r.t_ms - t0) / 1000.0 if t0 is not None else None, 1)}</td>"
            f"<td>{src}</td><td class=num>{r.x_m:.2f}</td><td class=num>{r.y_m:.2f}</td>"
            f"<td class=num>{r.sigma_m:.2f}</td><td class=num>{fmt(r.residual_m if z is not None else None)}</td>"
            f"<td class=num>{fmt(z, 1)}</td><td>{verdict}</td></tr>"
        )
    summary = (
        f"<p>{len(res)} check-ins; residual = distance from the tap to the "
        f"{esc(against) or 'trajectory'} trajectory at the tap's time"
        + (
            f'; <b class="bad">{n_flag} over {FLAG_SIGMAS:g} σ off</b>: check where you tapped'
            if n_flag
            else f"; none over {FLAG_SIGMAS:g} σ off"
        )
        + ". On the figure: diamonds (taps) and squares (chain ends), each joined to the "
        "trajectory at its time, numbered as here; flagged ones ringed in red.</p>"
    )
    table = (
        "<table><thead><tr><th>#</th><th>t since start (s)</th><th>source</th><th>x (m)</th>"
        "<th>y (m)</th><th>σ (m)</th><th>residual (m)</th><th>residual / σ</th><th></th>"
        "</tr></thead><tbody>" + "".join(rows) + "</tbody></table>"
    )
    return head + summary + table
