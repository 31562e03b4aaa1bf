"""Trajectory estimates from a `ParticleHistory`: the pruning smoother and the baselines.

Every scheme has the same signature ``fn(hist, params, floorplan, rng) -> SmoothedTrack``
and is picked by name with `smooth` (names in `SMOOTHERS`):

``none``
    The filtered (weighted) mean of each generation; no smoothing.
``pruning``
    The paper's choice (after Woodman): keep only particles that have a descendant in
    the final generation; the output at step t is the mean of those particles of
    generation t (unweighted, as each generation was drawn from the previous one's
    weights; the final generation uses its weights).
``fl``
    Fixed-lag smoothing: the estimate at t is the weighted mean, over the particles of
    generation ``s = min(t + lag, T - 1)``, of their ancestors at t.
``ffbsi``
    Forward-filtering backward-simulation (Godsill, Doucet & West 2004): ``n_traj``
    trajectories are drawn backwards with weights ``w_t^i f(x_{t+1} | x_t^i)``; a draw whose
    move crosses a wall is redrawn (rejection, so the wall term of f is exact), and after
    ``max_redraws`` rounds the forward parent (always wall-free) is used. Output: the
    mean of the trajectories.
``ffbsm``
    Forward-filtering backward-smoothing (marginal smoother, O(N^2) per step):
    ``w_{t|T}^i = w_t^i sum_j w_{t+1|T}^j f(x_{t+1}^j | x_t^i) / sum_k w_t^k f(x_{t+1}^j | x_t^k)``.
    Generations larger than ``ffbsm_max_particles`` are first thinned by systematic
    resampling (`pfsurvey.filters.resampling.systematic`). Its kernel omits the wall term
    (it would need N^2 crossing tests).

The step transition has a degenerate density (the position is determined by the new
heading and a scalar length), so FFBSi/FFBSm use a regularised kernel (ours)::

    log f = -(e_theta / sigma_dtheta)^2 / 2 - ((rho - l) / sigma_l)^2 / 2
            - (e_phi / sigma_reg)^2 / 2 - log(max(rho, 0.05 m))

with ``e_theta = theta' - theta - dtheta``, ``rho`` and ``phi`` the length and direction of
the move and ``e_phi = phi - theta'`` (angles wrapped), ``sigma_reg`` = ``ffbs_sigma_reg_rad``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from pfsurvey.filters.history import ParticleHistory, mean_range
from pfsurvey.filters.resampling import multinomial, search_cdf, systematic
from pfsurvey.filters.specs import SmootherParams

__all__ = [
    "SmootherParams",
    "SmoothedTrack",
    "SMOOTHERS",
    "smooth",
    "prune_mask",
    "smooth_none",
    "smooth_pruning",
    "smooth_fixed_lag",
    "smooth_ffbsi",
    "smooth_ffbsm",
    "parse_smoother_names",
]


@dataclass
class SmoothedTrack:
    """A trajectory estimate, one row per generation.

    Attributes
    ----------
    x, y : (T,) float64, m
    heading : (T,) float64, rad, in (-pi, pi]
    support : (T,) int64
        Particles (or trajectories) that the estimate at each step averages.
    paths : (T, M) int64 or None
        FFBSi only: the backward trajectories as global particle indices.
    """

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    support: np.ndarray
    paths: np.ndarray | None = None


# --------------------------------------------------------------------------- none


def smooth_none(
    hist: ParticleHistory, params: SmootherParams = SmootherParams(), floorplan=None, rng=None
) -> SmoothedTrack:
    """Filtered weighted mean of each generation."""
    x, y, h = hist.filtered_mean()
    return SmoothedTrack(x, y, h, hist.counts())


# --------------------------------------------------------------------------- pruning


@numba.njit(cache=True, nogil=True)
def _prune(parent, offsets, w):  # pragma: no cover - compiled
    T = offsets.size - 1
    mark = np.zeros(parent.size, np.bool_)
    for i in range(offsets[T - 1], offsets[T]):
        mark[i] = w[i] > 0
    for t in range(T - 1, 0, -1):
        for i in range(offsets[t], offsets[t + 1]):
            if mark[i] and parent[i] >= 0:
                mark[parent[i]] = True
    return mark


@numba.njit(cache=True, nogil=True)
def _marked_means(mark, offsets, w, x, y, th, all_weighted):  # pragma: no cover - compiled
    """Per generation: unweighted mean of the marked particles (the last generation, and
    with ``all_weighted`` every generation, weighted by ``w``) and their count. Any float
    dtype in, float64 out."""
    T = offsets.size - 1
    mx = np.empty(T)
    my = np.empty(T)
    mh = np.empty(T)
    sup = np.empty(T, np.int64)
    for t in range(T):
        mx[t], my[t], mh[t], sup[t] = mean_range(
            x, y, th, w, offsets[t], offsets[t + 1], mark, True, all_weighted or t == T - 1
        )
    return mx, my, mh, sup


def prune_mask(hist: ParticleHistory) -> np.ndarray:
    """(P,) bool: particles with a descendant in the final generation (final ones: w > 0)."""
    return _prune(hist.parent, hist.offsets, hist.w)


def smooth_pruning(
    hist: ParticleHistory, params: SmootherParams = SmootherParams(), floorplan=None, rng=None
) -> SmoothedTrack:
    """The pruning smoother (see the module docstring). A history whose generations carry
    weights (``hist.extra["carried_weights"]``, `pfsurvey.filters.lineage`) is averaged with
    them at every step."""
    mark = prune_mask(hist)
    weighted = bool(hist.extra.get("carried_weights", False))
    x, y, h, support = _marked_means(
        mark, hist.offsets, hist.w, hist.x, hist.y, hist.theta, weighted
    )
    return SmoothedTrack(x, y, h, support)


# --------------------------------------------------------------------------- fixed lag


@numba.njit(cache=True, nogil=True)
def _fixed_lag(parent, offsets, w, x, y, th, lag):  # pragma: no cover - compiled
    T = offsets.size - 1
    ox = np.empty(T)
    oy = np.empty(T)
    oh = np.empty(T)
    sup = np.zeros(T, np.int64)
    for t in range(T):
        s = min(t + lag, T - 1)
        sw = 0.0
        sx = 0.0
        sy = 0.0
        sc = 0.0
        ss = 0.0
        for i in range(offsets[s], offsets[s + 1]):
            a = i
            for _ in range(s - t):
                a = parent[a]
            sw += w[i]
            sx += w[i] * x[a]
            sy += w[i] * y[a]
            sc += w[i] * math.cos(th[a])
            ss += w[i] * math.sin(th[a])
        ox[t] = sx / sw
        oy[t] = sy / sw
        oh[t] = math.atan2(ss, sc)
        sup[t] = offsets[s + 1] - offsets[s]
    return ox, oy, oh, sup


def smooth_fixed_lag(
    hist: ParticleHistory, params: SmootherParams = SmootherParams(), floorplan=None, rng=None
) -> SmoothedTrack:
    """Fixed-lag smoother with lag ``params.fl_lag_steps``."""
    x, y, h, s = _fixed_lag(
        hist.parent,
        hist.offsets,
        hist.w.astype(np.float64),
        hist.x,
        hist.y,
        hist.theta,
        int(max(0, params.fl_lag_steps)),
    )
    return SmoothedTrack(x, y, h, s)


# --------------------------------------------------------------------------- FFBS kernels


@numba.njit(cache=True, nogil=True, inline="always")
def _wrap(a):  # pragma: no cover - compiled
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True, nogil=True)
def _logf(x0, y0, th0, x1, y1, th1, dth, step_m, sl, sdth, sreg):  # pragma: no cover - compiled
    eth = _wrap(th1 - th0 - dth) / sdth
    if abs(eth) > 10.0:
        return -np.inf
    dx = x1 - x0
    dy = y1 - y0
    rho = math.sqrt(dx * dx + dy * dy)
    r = (rho - step_m) / sl
    if abs(r) > 10.0:
        return -np.inf
    ephi = _wrap(math.atan2(dy, dx) - th1) / sreg
    return -0.5 * (eth * eth + r * r + ephi * ephi) - math.log(max(rho, 0.05))


@numba.njit(cache=True, nogil=True)
def _ffbsi_draw(
    xt, yt, tht, lwt, xn, yn, thn, todo, u, dth, step_m, sl, sdth, sreg
):  # pragma: no cover
    """For each trajectory j in ``todo``: draw an index into generation t, or -1 if f = 0."""
    n = xt.size
    out = np.full(todo.size, -1, np.int64)
    lw = np.empty(n)
    for q in range(todo.size):
        j = todo[q]
        mx = -np.inf
        for i in range(n):
            v = lwt[i] + _logf(
                xt[i], yt[i], tht[i], xn[j], yn[j], thn[j], dth, step_m, sl, sdth, sreg
            )
            lw[i] = v
            if v > mx:
                mx = v
        if mx == -np.inf:
            continue
        tot = 0.0
        for i in range(n):
            e = math.exp(lw[i] - mx) if lw[i] > -np.inf else 0.0
            tot += e
            lw[i] = tot
        out[q] = search_cdf(lw, u[q] * tot)
    return out


def smooth_ffbsi(
    hist: ParticleHistory,
    params: SmootherParams = SmootherParams(),
    floorplan=None,
    rng: np.random.Generator | None = None,
) -> SmoothedTrack:
    """FFBSi with ``params.ffbsi_trajectories`` backward trajectories.

    Parameters
    ----------
    floorplan : object with ``crosses``, optional
        Without it the wall term is skipped.
    rng : numpy.random.Generator
    """
    rng = rng if rng is not None else np.random.default_rng(0)
    m = hist.model
    T = hist.n_steps
    M = int(params.ffbsi_trajectories)
    X = np.asarray(hist.x, np.float64)
    Y = np.asarray(hist.y, np.float64)
    TH = np.asarray(hist.theta, np.float64)
    W = np.asarray(hist.w, np.float64)
    traj = np.empty((T, M), np.int64)
    g = hist.generation(T - 1)
    traj[T - 1] = g.start + multinomial(W[g], M, rng)
    for t in range(T - 2, -1, -1):
        g = hist.generation(t)
        xt, yt, tht = X[g], Y[g], TH[g]
        lwt = np.log(np.maximum(W[g], 1e-300))
        cur = traj[t + 1]
        xn, yn, thn = X[cur], Y[cur], TH[cur]
        choice = np.full(M, -1, np.int64)
        todo = np.arange(M, dtype=np.int64)
        for _ in range(max(1, params.max_redraws)):
            d = _ffbsi_draw(
                xt,
                yt,
                tht,
                lwt,
                xn,
                yn,
                thn,
                todo,
                rng.random(todo.size),
                float(hist.dtheta[t + 1]),
                m.step_length_m,
                m.sigma_l_m,
                m.sigma_dtheta_rad,
                params.ffbs_sigma_reg_rad,
            )
            ok = d >= 0
            if floorplan is not None and ok.any():
                gi = g.start + d[ok]
                hit = floorplan.crosses(X[gi], Y[gi], xn[todo[ok]], yn[todo[ok]])
                ok[np.flatnonzero(ok)[hit]] = False
            choice[todo[ok]] = g.start + d[ok]
            todo = todo[~ok]
            if todo.size == 0:
                break
        if todo.size:  # fall back to the forward parent (a wall-free move)
            choice[todo] = hist.parent[cur[todo]]
        traj[t] = choice
    x = X[traj].mean(axis=1)
    y = Y[traj].mean(axis=1)
    h = np.arctan2(np.sin(TH[traj]).mean(axis=1), np.cos(TH[traj]).mean(axis=1))
    support = np.array([np.unique(r).size for r in traj], dtype=np.int64)
    return SmoothedTrack(x, y, h, support, traj)


# --------------------------------------------------------------------------- FFBSm


@numba.njit(cache=True, parallel=True)
def _ffbsm_step(xt, yt, tht, wt, xn, yn, thn, wn, dth, step_m, sl, sdth, sreg):  # pragma: no cover
    n = xt.size
    m = xn.size
    F = np.zeros((m, n))
    for j in numba.prange(m):
        for i in range(n):
            v = _logf(xt[i], yt[i], tht[i], xn[j], yn[j], thn[j], dth, step_m, sl, sdth, sreg)
            if v > -np.inf:
                F[j, i] = math.exp(v)
    coef = np.zeros(m)
    for j in range(m):
        d = 0.0
        for i in range(n):
            d += wt[i] * F[j, i]
        if d > 0:
            coef[j] = wn[j] / d
    out = np.zeros(n)
    for i in numba.prange(n):
        s = 0.0
        for j in range(m):
            s += coef[j] * F[j, i]
        out[i] = wt[i] * s
    return out


def _thin(idx: np.ndarray, w: np.ndarray, cap: int, rng) -> tuple[np.ndarray, np.ndarray]:
    if idx.size <= cap:
        return idx, w / w.sum()
    return idx[systematic(w, cap, rng)], np.full(cap, 1.0 / cap)


def smooth_ffbsm(
    hist: ParticleHistory,
    params: SmootherParams = SmootherParams(),
    floorplan=None,
    rng: np.random.Generator | None = None,
) -> SmoothedTrack:
    """FFBSm (marginal smoother); generations thinned to ``params.ffbsm_max_particles``."""
    rng = rng if rng is not None else np.random.default_rng(0)
    m = hist.model
    T = hist.n_steps
    X = np.asarray(hist.x, np.float64)
    Y = np.asarray(hist.y, np.float64)
    TH = np.asarray(hist.theta, np.float64)
    W = np.asarray(hist.w, np.float64)
    gens = []
    for t in range(T):
        g = hist.generation(t)
        gens.append(_thin(np.arange(g.start, g.stop), W[g], int(params.ffbsm_max_particles), rng))
    ox, oy, oh = np.empty(T), np.empty(T), np.empty(T)
    sup = np.zeros(T, np.int64)
    idx, ws = gens[T - 1]
    for t in range(T - 1, -1, -1):
        if t < T - 1:
            nidx, nws = idx, ws
            idx, wt = gens[t]
            ws = _ffbsm_step(
                X[idx],
                Y[idx],
                TH[idx],
                wt,
                X[nidx],
                Y[nidx],
                TH[nidx],
                nws,
                float(hist.dtheta[t + 1]),
                m.step_length_m,
                m.sigma_l_m,
                m.sigma_dtheta_rad,
                params.ffbs_sigma_reg_rad,
            )
            s = ws.sum()
            ws = ws / s if s > 0 else wt  # kernel underflow everywhere: keep the filter's weights
        ox[t] = np.dot(ws, X[idx])
        oy[t] = np.dot(ws, Y[idx])
        oh[t] = math.atan2(np.dot(ws, np.sin(TH[idx])), np.dot(ws, np.cos(TH[idx])))
        sup[t] = int((ws > 1e-12).sum())
    return SmoothedTrack(ox, oy, oh, sup)


SMOOTHERS: dict[str, Callable[..., SmoothedTrack]] = {
    "none": smooth_none,
    "pruning": smooth_pruning,
    "fl": smooth_fixed_lag,
    "ffbsi": smooth_ffbsi,
    "ffbsm": smooth_ffbsm,
}


def smooth(
    name: str,
    hist: ParticleHistory,
    params: SmootherParams = SmootherParams(),
    floorplan=None,
    rng: np.random.Generator | None = None,
) -> SmoothedTrack:
    """Apply the smoother called ``name`` (one of `SMOOTHERS`).

    Raises
    ------
    ValueError
        For an unknown name, or a smoother other than ``pruning`` on a path-storage history
        (`pfsurvey.filters.paths.PathHistory`: only the final generation's ancestors kept).
    """
    try:
        fn = SMOOTHERS[name]
    except KeyError:
        raise ValueError(f"unknown smoother {name!r} (known: {', '.join(SMOOTHERS)})") from None
    if not hist.complete and name != "pruning":
        raise ValueError(
            f"smoother {name!r} needs every generation; this history has path storage only"
            " (run the filter with history='full')"
        )
    return fn(hist, params, floorplan, rng)


def parse_smoother_names(text: str, key: str = "pf1.baselines") -> list[str]:
    """``"none, fl"`` -> ``["none", "fl"]``; unknown names raise ValueError naming ``key``."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in SMOOTHERS]
    if bad:
        raise ValueError(f"{key}: unknown smoother(s) {bad} (known: {', '.join(SMOOTHERS)})")
    return names
