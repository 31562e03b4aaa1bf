"""How far off a surveyor's tap is, in place and in time: ILC20's waypoints (issue 22).

    python -W ignore benchmarks/diagnostics/tap_error.py --data DIR [--floors site1/F1]
        [--work DIR] [--workers 1] [--sim-seeds 1 2 3 4 5]

Each floor runs through ``pf2`` with the default config, cached in ``--work`` (the layout
of `heading_limits.py` and `accuracy_real.py`, whose runs a shared ``--work`` reuses). A
waypoint is a tap: a time and a place the surveyor clicked. PF2's trajectory does not use
them (only the first, the start, which is left out here), so they can be compared:

**Place.** PF2 is itself off by metres, mostly by a per-walk rotation and stride error
(`heading_limits.py`), which is smooth along the walk; a tap's error is not. Three numbers,
each an upper bound on the tap's position sigma (per axis):

1. *as is*: the distance from each waypoint to PF2 at its time (PF2's error and the tap's);
2. *best shift*: the same at the time shift within +-5 s that brings PF2 closest;
3. *similarity residual*: per walk with 5+ waypoints after the start, PF2's trajectory at
   the waypoint times mapped onto the waypoints by the least-squares similarity (rotation,
   scale, shift): what is left, sigma = sqrt(RSS / (2 n - 4)) pooled over walks. The fit
   takes out PF2's per-walk heading and stride error; what remains is the tap's error plus
   PF2's local wander.

**Time.** At a corner of the waypoint path (turn of 60 deg or more between legs of 3 m or
more), the surveyor tapped the corner. When they turned there is in the gyro: the time the
walk's step heading (PDR, steps stage; each step's heading at the middle of its two
detections) crosses halfway between its heading along the leg
before and the leg after. The tap's time offset is the waypoint's time minus that.

**The simulator.** Its taps at the default config (`pfsurvey.sim.taps.simulate_taps`) on
simulated 10-minute walks, against the simulated truth at each stamp: the same per-axis
sigma, to be no smaller than the real one.

Prints Markdown.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.diagnostics.heading_limits import load_walks, run_floor

MIN_LEG_M = 3.0
MIN_TURN_DEG = 60.0
SHIFT_S = 5.0


def _interp(t_est: np.ndarray, x: np.ndarray, y: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(t, t_est, x), np.interp(t, t_est, y)])


def place_errors(walk: dict) -> dict[str, np.ndarray | tuple[float, int]]:
    """Per waypoint after the start: the as-is and best-shift distances (m); the walk's
    similarity RSS (m^2) and waypoint count (RSS 0, n 0 when it has fewer than 5)."""
    est, tr = walk["final"], walk["truth"]
    te = est["t_ms"].to_numpy(float)
    ex, ey = est["x_m"].to_numpy(float), est["y_m"].to_numpy(float)
    tt = tr["t_ms"].to_numpy(float)
    wp = tr[["x_m", "y_m"]].to_numpy(float)
    keep = (np.arange(tt.size) >= 1) & (tt >= te[0]) & (tt <= te[-1])
    tt, wp = tt[keep], wp[keep]
    if not tt.size:
        return {"as_is": np.zeros(0), "shift": np.zeros(0), "sim": (0.0, 0), "resid": np.zeros(0)}
    p = _interp(te, ex, ey, tt)
    as_is = np.hypot(*(p - wp).T)
    shifts = np.arange(-SHIFT_S, SHIFT_S + 1e-9, 0.1) * 1000.0
    best = np.full(tt.size, np.inf)
    for s in shifts:
        q = _interp(te, ex, ey, np.clip(tt + s, te[0], te[-1]))
        best = np.minimum(best, np.hypot(*(q - wp).T))
    rss, n, resid = 0.0, 0, np.zeros(0)
    if tt.size >= 5:
        # complex least squares: wp ~ a * p + b (a: rotation and scale, b: shift)
        zp = p[:, 0] + 1j * p[:, 1]
        zw = wp[:, 0] + 1j * wp[:, 1]
        A = np.column_stack([zp, np.ones_like(zp)])
        coef, *_ = np.linalg.lstsq(A, zw, rcond=None)
        resid = np.abs(zw - A @ coef)
        rss, n = float(np.sum(resid**2)), int(tt.size)
    return {"as_is": as_is, "shift": best, "sim": (rss, n), "resid": resid}


def _leg_heading(steps_t, heading, t0, t1) -> float | None:
    """Circular mean of the step heading over the middle 60 % of [t0, t1]."""
    a, b = t0 + 0.2 * (t1 - t0), t1 - 0.2 * (t1 - t0)
    m = (steps_t >= a) & (steps_t <= b)
    if m.sum() < 2:
        return None
    return float(np.angle(np.mean(np.exp(1j * heading[m]))))


def corner_offsets(walk: dict) -> np.ndarray:
    """Per corner waypoint: waypoint time minus the gyro's turn time there, s."""
    st = walk["pdr"]
    # heading_rad[i] is the heading between detections i-1 and i: its time is their middle
    te = st["t_event_ms"].to_numpy(float)
    t = np.concatenate([te[:1], 0.5 * (te[1:] + te[:-1])])
    h = np.unwrap(st["heading_rad"].to_numpy(float))
    tr = walk["truth"]
    tt = tr["t_ms"].to_numpy(float)
    wp = tr[["x_m", "y_m"]].to_numpy(float)
    out = []
    for i in range(1, len(tt) - 1):
        d0, d1 = wp[i] - wp[i - 1], wp[i + 1] - wp[i]
        if np.hypot(*d0) < MIN_LEG_M or np.hypot(*d1) < MIN_LEG_M:
            continue
        turn = np.angle(np.exp(1j * (np.arctan2(d1[1], d1[0]) - np.arctan2(d0[1], d0[0]))))
        if abs(np.degrees(turn)) < MIN_TURN_DEG:
            continue
        h0 = _leg_heading(t, h, tt[i - 1], tt[i])
        h1 = _leg_heading(t, h, tt[i], tt[i + 1])
        if h0 is None or h1 is None:
            continue
        dh = float(np.angle(np.exp(1j * (h1 - h0))))
        if np.sign(dh) != np.sign(turn) or abs(dh) < np.radians(MIN_TURN_DEG) / 2:
            continue  # the gyro does not see this corner as the waypoints draw it
        # unwrapped heading relative to h0, so the halfway level is h0 + dh / 2
        a, b = tt[i - 1] + 0.5 * (tt[i] - tt[i - 1]), tt[i] + 0.5 * (tt[i + 1] - tt[i])
        m = (t >= a) & (t <= b)
        if m.sum() < 3:
            continue
        ts = t[m]
        rel = np.angle(np.exp(1j * (h[m] - h0)))
        rel = np.unwrap(rel) * np.sign(dh)
        half = abs(dh) / 2.0
        cross = np.flatnonzero((rel[:-1] < half) & (rel[1:] >= half))
        if not cross.size:
            continue
        # the crossing nearest the waypoint's time, linearly between the two steps
        k = cross[np.argmin(np.abs(ts[cross] - tt[i]))]
        f = (half - rel[k]) / (rel[k + 1] - rel[k])
        t_turn = ts[k] + f * (ts[k + 1] - ts[k])
        out.append((tt[i] - t_turn) / 1000.0)
    return np.asarray(out)


def sim_taps_at_stamp(seed: int, every_s: float = 10.0) -> tuple[float, float, int]:
    """The simulator's taps at the default config, against its dense truth at each stamp:
    (sigma per axis with the mistakes, m; without them, m; taps) over one 10-minute walk."""
    from pfsurvey.config.sim import SimConfig
    from pfsurvey.sim.build import make_floors, simulate_walk, stream
    from pfsurvey.sim.taps import simulate_taps
    from pfsurvey.sim.wifi import place_aps

    cfg = SimConfig()
    floors = make_floors(seed, 1, "office", cfg)
    aps = place_aps([f.layout for f in floors], stream(seed, "aps"), cfg)
    tr = simulate_walk(floors[0], aps, seed, 0, 1, 600.0, 100, 0, cfg)["truth"]
    taps = simulate_taps(
        tr,
        every_s,
        cfg.tap_sigma_m,
        cfg.tap_dt_sd_s,
        stream(seed, "taps", 0, 0),
        blunder_share=cfg.tap_blunder_share,
        blunder_m=cfg.tap_blunder_m,
        inside=floors[0].layout.walkable,
    )
    t = tr["t_ms"].to_numpy(float)
    ts = taps["t_ms"].to_numpy(float)
    ex = taps["x_m"] - np.interp(ts, t, tr["x_m"])
    ey = taps["y_m"] - np.interp(ts, t, tr["y_m"])
    e2 = (ex**2 + ey**2).to_numpy()
    ok = ~taps["blunder"].to_numpy(bool)
    return float(np.sqrt(e2.mean() / 2)), float(np.sqrt(e2[ok].mean() / 2)), len(taps)


def _p(a, qs=(50, 90)) -> str:
    a = np.asarray(a, float)
    return " / ".join(f"{v:.2f}" for v in np.percentile(a, qs)) if a.size else "-"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--data", type=Path, required=True, help="ILC20 directory (<site>/<floor>)")
    ap.add_argument("--floors", nargs="*", default=["site1/F1"])
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--sim-seeds", type=int, nargs="*", default=[1, 2, 3, 4, 5])
    a = ap.parse_args()
    work = a.work or Path(tempfile.mkdtemp(prefix="pfs-tap-error-"))
    print(f"# Tap error, ILC20 waypoints against PF2 (machine: {platform.node()})\n")
    for fl in a.floors:
        bdir, dirs = run_floor(a.data / fl, work, a.workers)
        walks = load_walks(bdir, dirs)
        as_is, shift, rss, n = [], [], 0.0, 0
        offsets, resid = [], []
        n_sim_walks = 0
        for w in walks:
            e = place_errors(w)
            as_is.append(e["as_is"])
            shift.append(e["shift"])
            r, k = e["sim"]
            rss, n = rss + r, n + k
            n_sim_walks += k > 0
            resid.append(e["resid"])
            offsets.append(corner_offsets(w))
        ai, sh, off = np.concatenate(as_is), np.concatenate(shift), np.concatenate(offsets)
        sigma_sim = float(np.sqrt(rss / max(1, 2 * n - 4 * n_sim_walks)))
        rr = np.concatenate(resid)
        print(f"## {fl}: {len(walks)} walks, {ai.size} waypoints after the start\n")
        print("| place | p50 / p90 m | sigma per axis, m (upper bound) |\n|---|---|---|")
        print(
            f"| as is: PF2 at the waypoint's time | {_p(ai)} | {np.sqrt(np.mean(ai**2) / 2):.2f} |"
        )
        print(
            f"| best shift within +-{SHIFT_S:g} s | {_p(sh)} | {np.sqrt(np.mean(sh**2) / 2):.2f} |"
        )
        print(
            f"| similarity residual ({n_sim_walks} walks, {n} waypoints) | {_p(rr)} | "
            f"{sigma_sim:.2f} |\n"
        )
        # a 2-D Gaussian of that sigma per axis leaves exp(-4.5) = 1.1 % beyond 3 sigma
        for k in (3.0, 5.0):
            print(
                f"Similarity residuals over {k:g} sigma ({k * sigma_sim:.1f} m): "
                f"{(rr > k * sigma_sim).mean():.1%} (a Gaussian: {np.exp(-k * k / 2):.1%})"
            )
        print()
        if off.size:
            mad = 1.4826 * np.median(np.abs(off - np.median(off)))
            print(
                f"Time: {off.size} corner waypoints; tap time minus the gyro's turn time: "
                f"mean {off.mean():+.2f} s, median {np.median(off):+.2f} s, sd {off.std():.2f} s "
                f"(robust {mad:.2f} s), |offset| p50 / p90 {_p(np.abs(off))} s\n"
            )
    if a.sim_seeds:
        got = [sim_taps_at_stamp(s) for s in a.sim_seeds]
        print(
            f"## The simulator's taps (default sim config, office, seeds {a.sim_seeds}, "
            "one 10-minute walk each, a tap every 10 s)\n\n"
            f"Off the true position at their stamps, sigma per axis: "
            + ", ".join(f"{g[0]:.2f}" for g in got)
            + " m (without the mistaken taps: "
            + ", ".join(f"{g[1]:.2f}" for g in got)
            + f" m; {sum(g[2] for g in got)} taps). Compare the real taps' upper bound above.\n"
        )


if __name__ == "__main__":
    main()
