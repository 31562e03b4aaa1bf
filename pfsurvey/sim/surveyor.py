"""The simulated dedicated surveyor: route planning and walking kinematics.

The route follows the paper's survey guidelines ("A Dedicated Surveyor"): a tour round
the corridor(s) that enters every room (door, a loop about ``room_inset_m`` inside the
walls, back out), sweeps the open plan in rows 2.5 m apart (so every point is within
about 1.25 m of the path), then further laps in alternating directions that repeat a
random share of the rooms, until the walk is long enough. Walk ``k`` of a floor runs the
tour in the opposite direction to walk ``k-1``, so truncated walks cover complementary
rooms and every corridor is walked both ways.

Kinematics: corners are rounded (quadratic Bezier, ``corner_radius_m``), the walker
drifts smoothly sideways (``lateral_sd_m``, tapered to zero at doors), steps have a
per-walk length in [0.6, 0.85] m and cadence chosen so the speed is 1.0-1.5 m/s, with
per-step jitter and slower, shorter steps in turns; pauses stand still; starts and stops
take about a second (the walked distance is smoothed in time).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.signal import lfilter

from pfsurvey.config.sim import SimConfig
from pfsurvey.sim.layout import FloorLayout
from pfsurvey.sim.navgraph import NavGraph

__all__ = ["Route", "Trajectory", "plan_route", "walk_route", "ou_process"]

DOOR_CORNER_M = 0.15
UTURN_M = 0.15
SPEED_SMOOTH_S = 0.25


@dataclass(frozen=True)
class Route:
    """Planned waypoints.

    Attributes
    ----------
    pts : (n, 2) float, m
    door : (n,) bool
        Vertex is a door centre (small rounding, no sideways drift near it).
    pause_s : (n,) float
        Standing time at the vertex, s (0 for none).
    """

    pts: np.ndarray
    door: np.ndarray
    pause_s: np.ndarray

    @property
    def length_m(self) -> float:
        return float(np.hypot(*np.diff(self.pts, axis=0).T).sum())


@dataclass(frozen=True)
class Trajectory:
    """A walk sampled at the sensor rate.

    Attributes
    ----------
    t_s : (n,) float, s since the walk start
    xy : (n, 2) float, m
    heading : (n,) float, rad, walking direction (0 = +x, counter-clockwise), unwrapped
    phase : (n,) float
        Continuous step count (integer at each heel strike).
    walking : (n,) float in [0, 1]
        Smoothed walking indicator (0 while standing).
    step_t_s : (k,) float, s
        Completion time of each true step within the walk.
    step_len_m : (k,) float
    """

    t_s: np.ndarray
    xy: np.ndarray
    heading: np.ndarray
    phase: np.ndarray
    walking: np.ndarray
    step_t_s: np.ndarray
    step_len_m: np.ndarray
    step_length0_m: float
    cadence_hz: float


# --------------------------------------------------------------------------- planning


def _room_loop(layout: FloorLayout, k: int, rng: np.random.Generator, cfg: SimConfig):
    """Waypoints inside the room of door ``k``: inside point, loop corners, inside point."""
    door = layout.doors[k]
    x0, y0, x1, y1 = layout.room(door.room).polygon.bounds
    r = min(cfg.room_inset_m, (x1 - x0) / 2 - 0.3, (y1 - y0) / 2 - 0.3)
    xi = float(np.clip(door.centre[0], x0 + r, x1 - r))
    if door.normal[1] < 0:  # room below the door: door wall is the top wall
        ye, yf = y1 - r, y0 + r
    else:
        ye, yf = y0 + r, y1 - r
    inside = np.array([xi, ye])
    left, right = np.array([x0 + r, ye]), np.array([x1 - r, ye])
    fl, fr = np.array([x0 + r, yf]), np.array([x1 - r, yf])
    loop = [left, fl, fr, right] if rng.random() < 0.5 else [right, fr, fl, left]
    pause = np.zeros(4)
    if rng.random() < cfg.room_pause_prob:
        pause[rng.choice([1, 2])] = rng.uniform(cfg.pause_min_s, cfg.pause_max_s)
    # a door next to a corner: cut that corner instead of a jog of a few decimetres
    keep = [np.hypot(*(loop[0] - inside)) >= 0.8, True, True, np.hypot(*(loop[3] - inside)) >= 0.8]
    pts = [inside] + [p for p, k in zip(loop, keep) if k] + [inside]
    pause = np.r_[0.0, pause[keep], 0.0]
    return np.array(pts), pause


class _Builder:
    def __init__(
        self,
        layout: FloorLayout,
        graph: NavGraph,
        rng: np.random.Generator,
        cfg: SimConfig,
        start: int,
    ):
        self.layout, self.g, self.rng, self.cfg = layout, graph, rng, cfg
        self.pts: list[np.ndarray] = [graph.nodes[start]]
        self.door: list[bool] = [False]
        self.pause: list[float] = [0.0]
        self.cur = start
        self.length = 0.0

    def _add(self, p, door=False, pause=0.0):
        p = np.asarray(p, float)
        d = float(np.hypot(*(p - self.pts[-1])))
        if d < 1e-6:
            self.pause[-1] += pause
            self.door[-1] = self.door[-1] or door
            return
        self.length += d
        self.pts.append(p)
        self.door.append(door)
        self.pause.append(pause)

    def goto(self, node: int, pause: float = 0.0):
        path = self.g.path(self.cur, node)
        for i in path[1:]:
            self._add(self.g.nodes[i])
        self.pause[-1] += pause
        self.cur = node

    def room(self, k: int):
        c = int(self.g.door_front[k])
        self.goto(c)
        d = self.layout.doors[k].centre
        loop, pause = _room_loop(self.layout, k, self.rng, self.cfg)
        self._add(d, door=True)
        for p, w in zip(loop, pause):
            self._add(p, pause=float(w))
        self._add(d, door=True)
        self._add(self.g.nodes[c])

    def sweep(self):
        """Serpentine over the open-plan grid along its longer axis."""
        grid = np.array([list(r) for r in self.g.open_rows])  # (ny, nx) node ids
        if grid.shape[0] > grid.shape[1]:
            grid = grid.T
        corners = [grid[0, 0], grid[0, -1], grid[-1, 0], grid[-1, -1]]
        best = int(np.argmin([self.g.dist[self.cur, c] for c in corners]))
        if best >= 2:
            grid = grid[::-1]
        if best % 2 == 1:
            grid = grid[:, ::-1]
        seq = [row if i % 2 == 0 else row[::-1] for i, row in enumerate(grid)]
        order = np.concatenate(seq)
        pauses = set(self.rng.choice(len(order), size=min(2, len(order)), replace=False).tolist())
        for j, node in enumerate(order):
            w = self.rng.uniform(self.cfg.pause_min_s, self.cfg.pause_max_s) if j in pauses else 0.0
            self.goto(int(node), pause=w)

    def through(self):
        """Cross the open plan via two random grid nodes (repeat laps)."""
        nodes = np.concatenate(self.g.open_rows)
        for node in self.rng.choice(nodes, size=2, replace=False):
            self.goto(int(node))

    def route(self) -> Route:
        return Route(pts=np.array(self.pts), door=np.array(self.door), pause_s=np.array(self.pause))


def plan_route(
    layout: FloorLayout,
    graph: NavGraph,
    rng: np.random.Generator,
    walk_index: int,
    n_walks: int,
    length_m: float,
    cfg: SimConfig | None = None,
) -> Route:
    """Plan a survey route of at least ``length_m`` metres.

    Parameters
    ----------
    layout, graph
        The floor and its navigation graph.
    rng : np.random.Generator
    walk_index, n_walks : int
        This walk's index among the floor's walks (sets tour direction and start).
    length_m : float
        Minimum route length, m (use duration x the fastest speed plus a margin).
    """
    cfg = cfg or SimConfig()
    tasks = [("room", k) for k in range(len(layout.doors))] + [("open", -1)]
    ang = []
    for kind, k in tasks:
        p = layout.doors[k].centre if kind == "room" else layout.portals.mean(axis=0)
        a = np.arctan2(p[1] - layout.centre[1], p[0] - layout.centre[0])
        ang.append(a)
    order = [tasks[i] for i in np.argsort(ang, kind="stable")]
    if walk_index % 2 == 1:
        order = order[::-1]
    shift = (walk_index // 2) * len(order) // max(1, (n_walks + 1) // 2)
    order = order[shift:] + order[:shift]

    first = order[0]
    entry = (
        int(graph.door_front[first[1]]) if first[0] == "room" else graph.nearest(layout.portals[0])
    )
    d = graph.dist[entry, graph.corridor]
    cand = graph.corridor[(d >= 2.0) & (d <= 6.0)]
    start = int(rng.choice(cand)) if len(cand) else entry
    b = _Builder(layout, graph, rng, cfg, start)

    lap, direction = 0, 1
    while b.length < length_m:
        seq = order if direction > 0 else order[::-1]
        for kind, k in seq:
            if lap > 0 and kind == "room" and rng.random() > 0.4:
                continue
            if kind == "room":
                b.room(k)
            elif lap == 0:
                b.sweep()
            else:
                b.through()
            if b.length >= length_m:
                break
        lap += 1
        direction = -direction
    return b.route()


# --------------------------------------------------------------------------- kinematics


def ou_process(rng: np.random.Generator, n: int, sd: float, corr_steps: float) -> np.ndarray:
    """Stationary AR(1)/Ornstein-Uhlenbeck sequence of length ``n`` with marginal ``sd``."""
    rho = float(np.exp(-1.0 / max(corr_steps, 1e-9)))
    e = rng.normal(0.0, sd * np.sqrt(1 - rho**2), size=n)
    e[0] = rng.normal(0.0, sd)
    return lfilter([1.0], [1.0, -rho], e)


def _round_corners(route: Route, cfg: SimConfig, ds: float = 0.05):
    """Round the route's corners and resample it every ``ds`` m.

    Returns (pts (N, 2), s (N,), s_pause list of (s, seconds), s_tight array)
    """
    P = route.pts
    out = [P[:1]]
    vert_s_idx = np.zeros(len(P), dtype=np.int64)
    tight = np.zeros(len(P), bool)
    total = 1
    for i in range(1, len(P) - 1):
        a, v, c = P[i - 1], P[i], P[i + 1]
        lin, lout = np.hypot(*(v - a)), np.hypot(*(c - v))
        uin, uout = (v - a) / lin, (c - v) / lout
        cosang = float(np.clip(np.dot(uin, uout), -1.0, 1.0))
        rmax = DOOR_CORNER_M if route.door[i] else cfg.corner_radius_m
        d = min(rmax, 0.45 * lin, 0.45 * lout)
        if cosang > 0.9998 or d < 1e-3:
            out.append(v[None])
        elif cosang < -0.95 and not route.door[i]:
            # turning round: a small semicircle (radius UTURN_M) instead of a cusp
            tight[i] = True
            nrm = np.array([-uin[1], uin[0]])
            phi = np.linspace(0.0, np.pi, 13)[:, None]
            out.append(v + UTURN_M * (nrm * (1 - np.cos(phi)) + uin * np.sin(phi)))
        else:
            tight[i] = d < 0.35 or cosang < -0.5
            pin, pout = v - d * uin, v + d * uout
            t = np.linspace(0.0, 1.0, 9)[:, None]
            out.append((1 - t) ** 2 * pin + 2 * t * (1 - t) * v + t**2 * pout)
        total += len(out[-1])
        vert_s_idx[i] = total - 1 - (len(out[-1]) // 2)
    out.append(P[-1:])
    vert_s_idx[-1] = total
    Q = np.vstack(out)
    seg = np.hypot(*np.diff(Q, axis=0).T)
    keep = np.r_[True, seg > 1e-9]
    cum_all = np.r_[0.0, np.cumsum(seg)]
    Q, cum = Q[keep], cum_all[keep]
    s = np.arange(0.0, cum[-1], ds)
    pts = np.column_stack([np.interp(s, cum, Q[:, 0]), np.interp(s, cum, Q[:, 1])])
    vs = cum_all[vert_s_idx]
    pauses = [
        (float(vs[i]), float(route.pause_s[i])) for i in range(len(P)) if route.pause_s[i] > 0
    ]
    s_tight = np.sort(vs[route.door | tight])
    return pts, s, pauses, s_tight


def _unwrap_heading(pts: np.ndarray) -> np.ndarray:
    d = np.gradient(pts, axis=0)
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


def walk_route(
    route: Route,
    duration_s: float,
    rate_hz: int,
    rng: np.random.Generator,
    cfg: SimConfig | None = None,
    start_pause_s: float | None = None,
    furniture: np.ndarray | None = None,
) -> Trajectory:
    """Walk ``route`` for ``duration_s`` seconds, sampled at ``rate_hz``.

    ``furniture`` (k, 3: cx, cy, radius, m) damps the sideways drift near tables.

    Raises
    ------
    ValueError
        If the route is too short for the duration.
    """
    cfg = cfg or SimConfig()
    # gait parameters of this walk first: they depend only on the seed, not on the route
    L0 = rng.uniform(cfg.step_length_min_m + 0.02, cfg.step_length_max_m - 0.03)
    f0 = float(
        np.clip(
            rng.uniform(cfg.cadence_min_hz, cfg.cadence_max_hz),
            cfg.speed_min_ms / L0,
            cfg.speed_max_ms / L0,
        )
    )
    n_rand = rng.normal(size=(int(duration_s * 3) + 10, 2))
    ds = 0.05
    base, s, pauses, s_tight = _round_corners(route, cfg, ds)
    # sideways drift: smooth in s, tapered to zero near doors and tight corners
    off = gaussian_filter1d(rng.normal(size=len(s)), cfg.lateral_corr_m / ds / 2, mode="nearest")
    off *= cfg.lateral_sd_m / max(float(off.std()), 1e-12)
    off = cfg.lateral_max_m * np.tanh(off / cfg.lateral_max_m)
    if len(s_tight):
        j = np.searchsorted(s_tight, s)
        near = np.minimum(
            np.abs(s - s_tight[np.clip(j - 1, 0, len(s_tight) - 1)]),
            np.abs(s_tight[np.clip(j, 0, len(s_tight) - 1)] - s),
        )
        off *= np.clip((near - 0.3) / 1.2, 0.0, 1.0)
    if furniture is not None and len(furniture):
        # no drift towards tables: fade it out within 0.3 m of the planned line's clearance
        gap = np.min(
            np.hypot(
                base[:, None, 0] - furniture[None, :, 0], base[:, None, 1] - furniture[None, :, 1]
            )
            - furniture[None, :, 2],
            axis=1,
        )
        off *= np.clip((gap - cfg.edge_clearance_m) / 0.3 + 0.2, 0.0, 1.0)
    tang = np.gradient(base, axis=0)
    tang = gaussian_filter1d(tang, 2.0, axis=0)
    tang /= np.maximum(np.hypot(tang[:, 0], tang[:, 1]), 1e-12)[:, None]
    pts = base + off[:, None] * np.column_stack([-tang[:, 1], tang[:, 0]])
    seg = np.hypot(*np.diff(pts, axis=0).T)
    S = np.r_[0.0, np.cumsum(seg)]
    s_map = lambda sb: np.interp(sb, s, S)  # noqa: E731  base arc length -> walked arc length
    psi = gaussian_filter1d(_unwrap_heading(pts), 5.0, mode="nearest")

    T0 = 1.0 / f0
    t = float(cfg.start_pause_s if start_pause_s is None else start_pause_s)
    pos = 0.0
    ev_t, ev_s, ev_n = [0.0, t], [0.0, 0.0], [0, 0]
    step_t, step_l = [], []
    pq = sorted((s_map(ps), w) for ps, w in pauses)
    pi = 0
    nstep = 0
    S_end = S[-1] - 1.0
    while t < duration_s:
        if pos + L0 > S_end:
            raise ValueError("route too short for the walk duration")
        turn = min(abs(float(np.interp(pos + L0, S, psi) - np.interp(pos, S, psi))), np.pi)
        nr = n_rand[nstep % len(n_rand)]
        L = float(
            np.clip(
                L0 * (1 + cfg.step_length_jitter * nr[0]) * (1 - 0.5 * cfg.turn_slowdown * turn),
                cfg.step_length_min_m,
                cfg.step_length_max_m,
            )
        )
        T = T0 * (1 + cfg.step_time_jitter * nr[1]) * (1 + cfg.turn_slowdown * turn)
        pos += L
        t += T
        nstep += 1
        ev_t.append(t)
        ev_s.append(pos)
        ev_n.append(nstep)
        step_t.append(t)
        step_l.append(L)
        while pi < len(pq) and pq[pi][0] <= pos:
            t += pq[pi][1]
            ev_t.append(t)
            ev_s.append(pos)
            ev_n.append(nstep)
            pi += 1
    ev_ta, ev_sa, ev_na = np.array(ev_t), np.array(ev_s), np.array(ev_n, float)

    n = int(round(duration_s * rate_hz))
    ts = np.arange(n) / rate_hz
    # smooth the walked distance in time so that starts and stops take about a second
    st = gaussian_filter1d(np.interp(ts, ev_ta, ev_sa), SPEED_SMOOTH_S * rate_hz, mode="nearest")
    xy = np.column_stack([np.interp(st, S, pts[:, 0]), np.interp(st, S, pts[:, 1])])
    heading = np.interp(st, S, psi)
    phase = np.interp(ts, ev_ta, ev_na)
    moving = (np.gradient(phase) > 0).astype(float)
    walking = np.clip(gaussian_filter1d(moving, 0.15 * rate_hz), 0.0, 1.0)
    step_ta = np.array(step_t)
    step_la = np.array(step_l)
    keep = step_ta <= ts[-1]
    return Trajectory(
        t_s=ts,
        xy=xy,
        heading=heading,
        phase=phase,
        walking=walking,
        step_t_s=step_ta[keep],
        step_len_m=step_la[keep],
        step_length0_m=float(L0),
        cadence_hz=f0,
    )
