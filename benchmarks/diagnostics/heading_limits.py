"""Where the real walks' PF2 error comes from, and what the compass can still give (issue 12).

    python -W ignore benchmarks/diagnostics/heading_limits.py [--floors site1/F1 site2/F8]
        [--data DIR | $PFSURVEY_ILC20] [--work DIR] [--workers 2] [--no-wifi]

Runs each ILC20 floor through ``pf2`` with the default config (cached in ``--work``, the
same layout as `accuracy_real.py`, so a shared ``--work`` reuses its artefacts), then
prints, against the surveyor's waypoints:

1. **Oracles on PF2.** PF2's trajectory, rotated and/or scaled about its start by the
   least-squares fit to the walk's own waypoints (diagnostics only: they use the truth).
   They bound what a perfect per-walk heading offset or stride could give.
2. **The compass budget.** Over the steps that lie on a waypoint segment of 3 m or more
   (middle 60 % of its time; the segment's direction is the truth), per walk: the error of
   the PDR heading (the walk's estimate plus the gyro), what the compass still says about
   it (its circular mean minus the estimate over the same steps), and the compass's own
   error there. When the second is small and the third large, the estimate has taken all
   the compass knows and the rest is the compass's error.
3. **Is that error shared?** Its correlation with the other walks' compass error near the
   same place (leave-one-walk-out, 4 m), with the previous walk's (in start time), and how
   much a heading-dependent term (hard iron: ``a cos h + b sin h`` fitted to compass minus
   gyro) moves the offset towards the truth. **Can a walk see it?** Spearman's rho of the
   walk's heading error with what the walk has: the spread of its compass residuals, the
   deviation of its median field strength from the floor's, its number of steps.
   **Do the two compasses share it?** The steps stage again with
   ``steps.heading_source`` = ``rotvec`` and = ``compass`` (own artefact roots under
   ``--work``): the correlation of their walk heading errors, and the error of their mean.
4. **Other walks' signals.** The compass-free cues a floor-level second pass could use:
   WiFi fingerprints of the other walks labelled by their PF2 positions (k = 5 nearest in
   signal space, leave-one-walk-out; ``--no-wifi`` skips it) and the magnetic magnitude
   near the waypoints (leave-one-walk-out median within 2 m).

Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree
from scipy.stats import spearmanr

from benchmarks.common.artefacts import (
    Role,
    final_stage,
    read_role,
    role_dir,
    role_records,
    stage_for,
    table_name,
)
from benchmarks.common.data import ILC20, add_data_argument, data_dir
from pfsurvey.config import load_config
from pfsurvey.io.building import read_sensor, read_truth, read_walk_toml, read_wifi, walk_dir
from pfsurvey.io.ilc import import_ilc
from pfsurvey.pipeline.graph import run_pipeline
from pfsurvey.steps.compass import wrap


def _cmean(a) -> float:
    return float(np.angle(np.mean(np.exp(1j * np.asarray(a)))))


def _p(a, digits: int = 2) -> str:
    a = np.asarray(a, float)
    a = a[np.isfinite(a)]
    if not a.size:
        return "- / -"
    return " / ".join(f"{v:.{digits}f}" for v in np.percentile(a, [50, 90]))


def run_floor(floor_dir: Path, work: Path, workers: int):
    """Import (once) and run through pf2 with the default config; (walks dir, {walk: {stage: dir}})."""
    bdir = work / f"B-{floor_dir.parent.name}-{floor_dir.name}"
    art = work / f"A-{floor_dir.parent.name}-{floor_dir.name}"
    if not (bdir / "building.toml").exists():
        import_ilc(floor_dir, bdir)
    res = run_pipeline(
        [bdir],
        art,
        config=load_config(),
        scheduler="processes",
        workers=workers,
        stages=[final_stage()],
    )
    dirs: dict[str, dict[str, Path]] = {}
    for key, role in (("pdr", Role.DEAD_RECKONING), ("final", Role.TRAJECTORY)):
        for r in role_records(res.records, role):
            if r.get("walk"):
                dirs.setdefault(r["walk"], {})[key] = (
                    role_dir(art, r) / f"{table_name(role)}.parquet"
                )
    return bdir, {w: d for w, d in dirs.items() if len(d) == 2}


def _median_field(wd: Path) -> float:
    p = wd / "mag.parquet"
    if not p.exists():
        return float("nan")
    b = read_sensor(p, "mag")[["x", "y", "z"]].to_numpy()
    return float(np.median(np.sqrt((b * b).sum(axis=1))))


def load_walks(bdir: Path, dirs: dict[str, dict[str, Path]]) -> list[dict]:
    """Per walk: the PDR (``pdr``) and final (``final``, PF2) trajectories, waypoints, start
    time (ms)."""
    out = []
    for w, d in sorted(dirs.items()):
        wd = walk_dir(bdir, w)
        meta = read_walk_toml(wd / "walk.toml")
        out.append(
            {
                "walk": w,
                "wd": wd,
                "pdr": pd.read_parquet(d["pdr"]),
                "final": pd.read_parquet(d["final"]),
                "truth": read_truth(wd / "truth.parquet"),
                "t0": int(meta.extra.get("start_time_ms", 0)),
                "field_ut": _median_field(wd),
            }
        )
    return out


def oracles(walks: list[dict]) -> dict[str, np.ndarray]:
    """PF2 errors at the waypoints, as is and after the best rotation / scale about its start."""
    errs: dict[str, list[np.ndarray]] = {k: [] for k in ("as run", "rotation", "scale", "both")}
    for w in walks:
        est, tr = w["final"], w["truth"]
        te, tt = est["t_ms"].to_numpy(float), tr["t_ms"].to_numpy(float)
        ins = (tt >= te[0]) & (tt <= te[-1])
        x0, y0 = float(est["x_m"].iloc[0]), float(est["y_m"].iloc[0])
        z = np.interp(tt[ins], te, est["x_m"]) - x0 + 1j * (np.interp(tt[ins], te, est["y_m"]) - y0)
        zt = tr["x_m"].to_numpy()[ins] - x0 + 1j * (tr["y_m"].to_numpy()[ins] - y0)
        zz = max(float((np.conj(z) @ z).real), 1e-9)
        a = complex(np.conj(z) @ zt) / zz
        errs["as run"].append(np.abs(z - zt))
        errs["rotation"].append(np.abs((a / abs(a) if abs(a) > 0 else 1) * z - zt))
        errs["scale"].append(np.abs(a.real * z - zt))
        errs["both"].append(np.abs(a * z - zt))
    return {k: np.concatenate(v) for k, v in errs.items()}


def segment_steps(w: dict):
    """Steps on a waypoint segment of >= 3 m (middle 60 %): mask, truth direction, position."""
    s, tr = w["pdr"], w["truth"]
    tt, tx, ty = (tr[c].to_numpy(float) for c in ("t_ms", "x_m", "y_m"))
    ts = s["t_ms"].to_numpy(float)
    seg = np.clip(np.searchsorted(tt, ts) - 1, 0, tt.size - 2)
    length = np.hypot(tx[seg + 1] - tx[seg], ty[seg + 1] - ty[seg])
    frac = (ts - tt[seg]) / np.maximum(tt[seg + 1] - tt[seg], 1.0)
    ok = (ts >= tt[0]) & (ts <= tt[-1]) & (length >= 3.0) & (frac > 0.2) & (frac < 0.8)
    th = np.arctan2(ty[seg + 1] - ty[seg], tx[seg + 1] - tx[seg])
    return ok, th, np.interp(ts, tt, tx), np.interp(ts, tt, ty)


def compass_budget(walks: list[dict]) -> dict:
    """Per-walk heading errors (deg) and the pooled per-step compass errors with positions."""
    pdr, left, comp, sinus, t0s, feats = [], [], [], [], [], []
    W, X, Y, E = [], [], [], []
    for i, w in enumerate(walks):
        ok, th, px, py = segment_steps(w)
        h = w["pdr"]["heading_rad"].to_numpy()
        c = w["pdr"]["compass_rad"].to_numpy()
        fin = np.isfinite(c)
        m = ok & fin
        if m.sum() < 5 or fin.sum() < 20:
            continue
        pdr.append(_cmean(th[m] - h[m]))
        left.append(_cmean(c[m] - h[m]))
        comp.append(_cmean(th[m] - c[m]))
        t0s.append(w["t0"])
        # heading-dependent compass error: fit compass - gyro = off + a cos h + b sin h
        r = wrap(c[fin] - h[fin])
        base = _cmean(r)
        r = wrap(r - base)
        A = np.c_[np.ones(fin.sum()), np.cos(h[fin]), np.sin(h[fin])]
        wt = np.ones(fin.sum())
        for _ in range(5):  # Huber IRLS, 10 deg
            coef = np.linalg.lstsq(A * wt[:, None], r * wt, rcond=None)[0]
            wt = np.sqrt(np.minimum(1.0, np.radians(10.0) / np.maximum(np.abs(r - A @ coef), 1e-9)))
        sinus.append(wrap(_cmean(th[m] - h[m]) - coef[0]))
        feats.append((float(np.std(r)), w["field_ut"], float(fin.sum())))
        W.append(np.full(m.sum(), i))
        X.append(px[m])
        Y.append(py[m])
        E.append(wrap(c[m] - th[m]))
    order = np.argsort(t0s)
    comp_t = np.asarray(comp)[order]
    Wa, Xa, Ya, Ea = (np.concatenate(v) for v in (W, X, Y, E))
    loo = np.full(Wa.size, np.nan)
    tree = cKDTree(np.c_[Xa, Ya])
    for k, js in enumerate(tree.query_ball_point(np.c_[Xa, Ya], 4.0)):
        js = np.asarray(js, int)
        js = js[Wa[js] != Wa[k]]
        if js.size >= 5:
            loo[k] = _cmean(Ea[js])
    fin = np.isfinite(loo)
    deg = np.degrees
    F = np.asarray(feats)
    F[:, 1] = np.abs(F[:, 1] / np.median(F[:, 1]) - 1.0)
    rho = [float(spearmanr(np.abs(pdr), F[:, j])[0]) for j in range(3)]
    return {
        "rho": dict(zip(("residual spread", "field strength off the floor's", "step count"), rho)),
        "walks": len(pdr),
        "pdr": deg(np.abs(pdr)),
        "left": deg(np.abs(left)),
        "compass": deg(np.abs(comp)),
        "sinusoid": deg(np.abs(sinus)),
        "corr_place": float(np.corrcoef(Ea[fin], loo[fin])[0, 1]),
        "covered_place": float(fin.mean()),
        "corr_previous": float(np.corrcoef(comp_t[:-1], comp_t[1:])[0, 1]),
    }


def source_agreement(bdir: Path, work: Path, workers: int) -> dict:
    """Walk heading errors (deg) of the rotation vector's and the magnetometer's estimates."""
    tabs: dict[str, dict[str, pd.DataFrame]] = {}
    for src in ("rotvec", "compass"):
        art = work / f"src-{src}-{bdir.name}"
        res = run_pipeline(
            [bdir],
            art,
            config=load_config(sets=[f"steps.heading_source={src}"]),
            scheduler="processes",
            workers=workers,
            stages=[stage_for(Role.DEAD_RECKONING)],
        )
        for r in role_records(res.records, Role.DEAD_RECKONING):
            if read_role(art, r, Role.START_HEADING)["source"].iloc[0] == src:
                tabs.setdefault(r["walk"], {})[src] = read_role(art, r, Role.DEAD_RECKONING)
    err: dict[str, list[float]] = {"rotvec": [], "compass": [], "mean": []}
    for w, t in sorted(tabs.items()):
        if len(t) < 2:
            continue
        truth = read_truth(walk_dir(bdir, w) / "truth.parquet")
        ok, th, _, _ = segment_steps({"pdr": t["rotvec"], "truth": truth})
        if ok.sum() < 5:
            continue
        e = {k: _cmean(th[ok] - t[k]["heading_rad"].to_numpy()[ok]) for k in ("rotvec", "compass")}
        for k, v in e.items():
            err[k].append(v)
        err["mean"].append(float(wrap(e["rotvec"] + wrap(e["compass"] - e["rotvec"]) / 2)))
    return {
        "walks": len(err["mean"]),
        "corr": float(np.corrcoef(err["rotvec"], err["compass"])[0, 1]),
        **{k: np.degrees(np.abs(v)) for k, v in err.items()},
    }


def wifi_fixes(walks: list[dict], k: int = 5, max_age_ms: int = 5000) -> np.ndarray:
    """Errors (m) of leave-one-walk-out k-NN WiFi fixes on a PF2-labelled fingerprint set."""
    scans, bss = [], {}
    for w in walks:
        if not (w["wd"] / "wifi.parquet").exists():
            continue
        wf = read_wifi(w["wd"] / "wifi.parquet")
        wf = wf[(wf["scan_t_ms"] - wf["t_ms"]) <= max_age_ms]
        est, tr = w["final"], w["truth"]
        te, tt = est["t_ms"].to_numpy(float), tr["t_ms"].to_numpy(float)
        for st, g in wf.groupby("scan_t_ms"):
            if not (max(te[0], tt[0]) <= st <= min(te[-1], tt[-1])):
                continue
            v = {bss.setdefault(b, len(bss)): r for b, r in zip(g["bssid"], g["rssi_dbm"])}
            lab = (np.interp(st, te, est["x_m"]), np.interp(st, te, est["y_m"]))
            true = (np.interp(st, tt, tr["x_m"]), np.interp(st, tt, tr["y_m"]))
            scans.append((w["walk"], v, lab, true))
    M = np.full((len(scans), len(bss)), -100.0, np.float32)
    for i, (_, v, _, _) in enumerate(scans):
        for j, r in v.items():
            M[i, j] = r
    walk = np.array([s[0] for s in scans])
    lab = np.array([s[2] for s in scans])
    true = np.array([s[3] for s in scans])
    err = np.empty(len(scans))
    for i in range(len(scans)):
        other = walk != walk[i]
        heard = M[i] > -100.0
        d = np.sqrt(((M[other][:, heard] - M[i, heard]) ** 2).mean(axis=1))
        idx = np.argsort(d)[:k]
        wt = 1.0 / (d[idx] + 1.0)
        fix = (lab[other][idx] * wt[:, None]).sum(axis=0) / wt.sum()
        err[i] = np.hypot(*(fix - true[i]))
    return err


def magnetic_map(walks: list[dict], radius_m: float = 2.0) -> dict:
    """Leave-one-walk-out magnetic magnitude near the waypoints (uT): correlation and residuals."""
    W, X, Y, B = [], [], [], []
    for i, w in enumerate(walks):
        p = w["wd"] / "mag.parquet"
        if not p.exists():
            continue
        mg = read_sensor(p, "mag")
        tm = mg["t_ms"].to_numpy(float)
        mag = np.sqrt((mg[["x", "y", "z"]].to_numpy() ** 2).sum(axis=1))
        tr = w["truth"]
        tt = tr["t_ms"].to_numpy(float)
        for tc in (tt[:, None] + np.array([-1000.0, -500.0, 0.0, 500.0, 1000.0])).ravel():
            near = np.abs(tm - tc) < 250
            if tt[0] <= tc <= tt[-1] and near.sum() >= 3:
                W.append(i)
                X.append(np.interp(tc, tt, tr["x_m"]))
                Y.append(np.interp(tc, tt, tr["y_m"]))
                B.append(mag[near].mean())
    Wa, Xa, Ya, Ba = (np.asarray(v) for v in (W, X, Y, B))
    pred = np.full(Ba.size, np.nan)
    for k, js in enumerate(cKDTree(np.c_[Xa, Ya]).query_ball_point(np.c_[Xa, Ya], radius_m)):
        js = np.asarray(js, int)
        js = js[Wa[js] != Wa[k]]
        if js.size >= 3:
            pred[k] = np.median(Ba[js])
    ok = np.isfinite(pred)
    return {
        "corr": float(np.corrcoef(Ba[ok], pred[ok])[0, 1]),
        "resid": np.abs(Ba[ok] - pred[ok]),
        "spread": np.abs(Ba[ok] - np.median(Ba)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--floors", nargs="*", default=["site1/F1", "site2/F8"])
    add_data_argument(ap, ILC20)
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-wifi", action="store_true")
    a = ap.parse_args()
    a.data = data_dir(a.data, ILC20)
    work = a.work or Path(tempfile.mkdtemp(prefix="pfs-heading-limits-"))
    print(
        f"# Heading limits on ILC20 ({platform.node()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{os.cpu_count()} cores; default config)\n"
    )
    for fl in a.floors:
        bdir, dirs = run_floor(a.data / fl, work, a.workers)
        walks = load_walks(bdir, dirs)
        o = oracles(walks)
        print(f"## {fl}: {len(walks)} walks\n\n| PF2 at the waypoints | p50 / p90 m |\n|---|---|")
        for k, v in o.items():
            label = k if k == "as run" else f"{k} fitted to the waypoints (oracle)"
            print(f"| {label} | {_p(v)} |")
        cb = compass_budget(walks)
        print(
            f"\n| per walk ({cb['walks']} walks), abs deg | p50 / p90 |\n|---|---|\n"
            f"| PDR heading error (estimate + gyro against the segments) | {_p(cb['pdr'], 1)} |\n"
            f"| what the compass still says (its mean minus the estimate) | {_p(cb['left'], 1)} |\n"
            f"| the compass's own error there | {_p(cb['compass'], 1)} |\n"
            f"| PDR heading error with a hard-iron term fitted | {_p(cb['sinusoid'], 1)} |\n"
        )
        print(
            f"- per-step compass error against the other walks' within 4 m: correlation "
            f"{cb['corr_place']:.2f} ({cb['covered_place']:.0%} of steps have neighbours)\n"
            f"- walk compass error against the previous walk's: correlation "
            f"{cb['corr_previous']:.2f}\n"
            "- the walk's heading error against what the walk can see (Spearman): "
            + ", ".join(f"{k} {v:.2f}" for k, v in cb["rho"].items())
        )
        sa = source_agreement(bdir, work, a.workers)
        print(
            f"- the rotation vector's and the magnetometer's walk heading errors "
            f"({sa['walks']} walks with both): correlation {sa['corr']:.2f}; abs deg p50 / p90 "
            f"rotation vector {_p(sa['rotvec'], 1)}, magnetometer {_p(sa['compass'], 1)}, "
            f"their mean {_p(sa['mean'], 1)}"
        )
        mm = magnetic_map(walks)
        print(
            f"- magnetic magnitude against the other walks' within 2 m: correlation "
            f"{mm['corr']:.2f}; |residual| p50 / p90 {_p(mm['resid'], 1)} uT "
            f"(|B - floor median| {_p(mm['spread'], 1)})"
        )
        if not a.no_wifi:
            e = wifi_fixes(walks)
            print(
                f"- WiFi k-NN fixes on the other walks' PF2 labels: {e.size} scans, p50 / p90 {_p(e)} m"
            )
        print()


if __name__ == "__main__":
    main()
