"""Gaussian-process signal maps with kernel hyperparameters shared across access points.

Model (after Ferris, Haehnel & Fox 2006): for access point ``a`` the RSS at position
``p`` is ``y_a(p) = m_a(p) + f_a(p) + e``, with ``f_a ~ GP(0, k)``, the squared-exponential
kernel ``k(p, q) = s^2 exp(-|p - q|^2 / (2 l^2))`` and reading noise ``e ~ N(0, sigma_n^2)``.
``(l, s, sigma_n)`` are shared by all APs of a floor (or of a group, e.g. a frequency band)
and fitted by maximising the log marginal likelihood summed over a subset of APs.

The observations (support points, the unheard policy) come from
`pfsurvey.maps.observations`.

Mean functions: ``"constant"`` (per AP, the mean of its cell values) or ``"logdistance"``
(per AP, ``max(P0 - 10 n log10(max(d, 1 m)), unheard_dbm)`` with ``d`` the distance to the
power-weighted centroid of its strongest cells and ``P0, n`` by least squares over its
heard cells). The GP models the residual.

The map's variance ``var_db2`` is the predictive variance of a *reading*: latent variance
plus ``sigma_n^2`` (``include_noise``). With shared inputs and noise it is the same for
every AP of a group. It is computed from the ``var_neighbours`` support points nearest to
each tile of grid points (exact when the support has no more points than that; otherwise
slightly above the exact value): the dense ``L^-1 K`` for 10^4 grid points and 3,000
support points would cost ~10^11 flops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize
from scipy.spatial import cKDTree

from pfsurvey.maps.observations import Observations, band_of, build_observations

__all__ = [
    "Observations",
    "GPHyper",
    "MeanFunction",
    "GPMap",
    "build_observations",
    "se_kernel",
    "log_marginal_likelihood",
    "fit_hyperparameters",
    "fit_mean",
    "fit_gp",
    "predict",
    "band_of",
]

_LOG2PI = math.log(2 * math.pi)


# --------------------------------------------------------------------------- kernel, LML


@dataclass(frozen=True)
class GPHyper:
    """Shared kernel hyperparameters: length scale (m), signal and noise std (dB)."""

    length_scale_m: float
    signal_std_db: float
    noise_std_db: float


def se_kernel(
    a: np.ndarray, b: np.ndarray, length_scale_m: float, signal_std_db: float
) -> np.ndarray:
    """Squared-exponential kernel matrix between (n, 2) and (m, 2) points, dB^2."""
    d2 = np.sum(a * a, 1)[:, None] + np.sum(b * b, 1)[None, :] - 2.0 * (a @ b.T)
    np.maximum(d2, 0.0, out=d2)
    d2 *= -0.5 / (length_scale_m * length_scale_m)
    np.exp(d2, out=d2)
    d2 *= signal_std_db * signal_std_db
    return d2


def _sqdist(a: np.ndarray) -> np.ndarray:
    d2 = np.sum(a * a, 1)[:, None] + np.sum(a * a, 1)[None, :] - 2.0 * (a @ a.T)
    return np.maximum(d2, 0.0)


def log_marginal_likelihood(
    theta: np.ndarray,
    xy: np.ndarray,
    resid: np.ndarray,
    n_scans: np.ndarray,
    d2: np.ndarray | None = None,
    grad: bool = True,
):
    """Summed log marginal likelihood of the APs' residuals under shared hyperparameters.

    Parameters
    ----------
    theta : (3,) float
        ``log l`` (m), ``log s`` (dB), ``log sigma_n`` (dB).
    xy : (n, 2) support points, m
    resid : (n, k) residuals (observations minus mean function), dB
    n_scans : (n,) noise divisor per point
    d2 : (n, n) squared distances, optional (reused across calls)
    grad : bool
        Also return the gradient with respect to ``theta``.

    Returns
    -------
    lml : float
        ``sum_a log N(resid_a; 0, K + sigma_n^2 diag(1 / n_scans))``.
    g : (3,) float, only with ``grad``
    """
    ell, s, sn = np.exp(theta)
    d2 = _sqdist(xy) if d2 is None else d2
    k = s * s * np.exp(-0.5 * d2 / (ell * ell))
    nd = sn * sn / np.asarray(n_scans, float)
    a = k.copy()
    a[np.diag_indices_from(a)] += nd
    try:
        c = sla.cho_factor(a, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        return (-np.inf, np.zeros(3)) if grad else -np.inf
    alpha = sla.cho_solve(c, resid, check_finite=False)
    n, m = resid.shape
    lml = (
        -0.5 * float(np.sum(resid * alpha))
        - m * float(np.sum(np.log(np.diag(c[0]))))
        - 0.5 * m * n * _LOG2PI
    )
    if not grad:
        return lml
    ainv = sla.cho_solve(c, np.eye(n), check_finite=False)
    w = alpha @ alpha.T - m * ainv
    g = np.array(
        [
            0.5 * np.sum(w * k * (d2 / (ell * ell))),
            np.sum(w * k),
            np.sum(np.diag(w) * nd),
        ]
    )
    return lml, g


def fit_hyperparameters(
    obs: Observations,
    mean: MeanFunction,
    init: GPHyper,
    rng: np.random.Generator,
    max_points: int = 600,
    max_aps: int = 30,
    bounds: tuple = ((0.5, 50.0), (0.5, 60.0), (0.3, 30.0)),
) -> tuple[GPHyper, dict]:
    """Maximise the summed log marginal likelihood over a subset of points and APs.

    The APs heard most often (up to ``max_aps``) and a random subset of support points (up
    to ``max_points``, drawn with ``rng``) are used; L-BFGS-B over log parameters with the
    analytic gradient (scipy.optimize).

    Returns
    -------
    GPHyper, info dict (``lml_per_ap`` at the optimum, ``n_points``, ``n_aps``, ``success``)
    """
    n, a_all = obs.y.shape
    cols = np.argsort(-obs.n_heard, kind="stable")[:max_aps]
    rows = np.sort(rng.choice(n, size=min(n, max_points), replace=False))
    xy = obs.xy[rows]
    resid = obs.y[np.ix_(rows, cols)] - mean.at(xy)[:, cols]
    ns = obs.n_scans[rows]
    d2 = _sqdist(xy)
    m = resid.shape[1]
    scale = 1.0 / max(1, m * len(rows))

    def f(theta):
        lml, g = log_marginal_likelihood(theta, xy, resid, ns, d2)
        if not np.isfinite(lml):
            return 1e10, np.zeros(3)
        return -lml * scale, -g * scale

    x0 = np.log([init.length_scale_m, init.signal_std_db, init.noise_std_db])
    lb = np.log(bounds)
    x0 = np.clip(x0, lb[:, 0], lb[:, 1])
    res = minimize(
        f, x0, jac=True, method="L-BFGS-B", bounds=[tuple(b) for b in lb], options={"maxiter": 200}
    )
    ell, s, sn = np.exp(res.x)
    info = {
        "lml_per_ap": float(-res.fun / scale / m),
        "n_points": int(len(rows)),
        "n_aps": int(m),
        "success": bool(res.success),
        "iterations": int(res.nit),
    }
    return GPHyper(float(ell), float(s), float(sn)), info


# --------------------------------------------------------------------------- mean function


@dataclass(frozen=True)
class MeanFunction:
    """Per-AP mean function.

    Attributes
    ----------
    kind : {"constant", "logdistance"}
    c : (A,) dBm (constant) or P0 at 1 m (logdistance)
    n : (A,) path-loss exponent (logdistance)
    ap_xy : (A, 2) estimated AP position, m (logdistance)
    floor_dbm : float
    """

    kind: str
    c: np.ndarray
    n: np.ndarray
    ap_xy: np.ndarray
    floor_dbm: float

    def at(self, xy: np.ndarray) -> np.ndarray:
        """Mean at (G, 2) points -> (G, A) dBm."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        if self.kind == "constant":
            return np.broadcast_to(self.c[None, :], (xy.shape[0], self.c.size)).copy()
        d = np.sqrt(
            (xy[:, None, 0] - self.ap_xy[None, :, 0]) ** 2
            + (xy[:, None, 1] - self.ap_xy[None, :, 1]) ** 2
        )
        v = self.c[None, :] - 10.0 * self.n[None, :] * np.log10(np.maximum(d, 1.0))
        return np.maximum(v, self.floor_dbm)


def fit_mean(obs: Observations, kind: str, unheard_dbm: float) -> MeanFunction:
    """Fit the per-AP mean function (see the module docstring)."""
    a = obs.y.shape[1]
    if kind == "constant":
        return MeanFunction(
            "constant",
            obs.y.mean(axis=0) if a else np.empty(0),
            np.zeros(a),
            np.zeros((a, 2)),
            float(unheard_dbm),
        )
    if kind != "logdistance":
        raise ValueError(f"unknown GP mean function {kind!r} (constant, logdistance)")
    c = np.empty(a)
    n = np.empty(a)
    ap_xy = np.empty((a, 2))
    for j in range(a):
        yj = obs.y[:, j]
        heard = yj > unheard_dbm + 1e-6
        if heard.sum() < 3:
            c[j], n[j], ap_xy[j] = yj.mean(), 0.0, obs.xy.mean(axis=0)
            continue
        top = np.argsort(-yj)[: max(3, int(0.1 * heard.sum()))]
        w = 10.0 ** ((yj[top] - yj[top].max()) / 10.0)
        ap_xy[j] = (obs.xy[top] * w[:, None]).sum(0) / w.sum()
        ld = np.log10(np.maximum(np.hypot(*(obs.xy[heard] - ap_xy[j]).T), 1.0))
        if np.ptp(ld) < 1e-6:
            c[j], n[j] = yj[heard].mean(), 0.0
            continue
        slope, icpt = np.polyfit(ld, yj[heard], 1)
        n[j] = float(np.clip(-slope / 10.0, 1.0, 6.0))
        c[j] = float(np.mean(yj[heard] + 10.0 * n[j] * ld))
    return MeanFunction("logdistance", c, n, ap_xy, float(unheard_dbm))


# --------------------------------------------------------------------------- fit / predict


@dataclass(frozen=True)
class GPMap:
    """A fitted map for the APs of one hyperparameter group.

    Attributes
    ----------
    xy : (n, 2) support, m
    chol : (n, n) lower Cholesky factor of ``K + sigma_n^2 diag(1/n_scans)``
    alpha : (n, A) ``(K + N)^-1 (y - m)``
    hyper : GPHyper
    mean : MeanFunction
    n_scans : (n,)
    bssids : tuple of str
    """

    xy: np.ndarray
    chol: np.ndarray
    alpha: np.ndarray
    hyper: GPHyper
    mean: MeanFunction
    n_scans: np.ndarray
    bssids: tuple[str, ...]


def fit_gp(obs: Observations, hyper: GPHyper, mean: MeanFunction) -> GPMap:
    """One Cholesky of the shared kernel matrix, one solve with all APs as right-hand sides."""
    k = se_kernel(obs.xy, obs.xy, hyper.length_scale_m, hyper.signal_std_db)
    k[np.diag_indices_from(k)] += hyper.noise_std_db**2 / obs.n_scans
    chol = sla.cholesky(k, lower=True, overwrite_a=True, check_finite=False)
    alpha = sla.cho_solve((chol, True), obs.y - mean.at(obs.xy), check_finite=False)
    return GPMap(obs.xy, chol, alpha, hyper, mean, obs.n_scans, obs.bssids)


def _latent_var(gp: GPMap, grid: np.ndarray, neighbours: int, chunk: int) -> np.ndarray:
    h = gp.hyper
    s2 = h.signal_std_db**2
    n = gp.xy.shape[0]
    out = np.empty(grid.shape[0])
    if n <= neighbours:
        for i in range(0, grid.shape[0], chunk):
            kg = se_kernel(gp.xy, grid[i : i + chunk], h.length_scale_m, h.signal_std_db)
            v = sla.solve_triangular(gp.chol, kg, lower=True, check_finite=False)
            out[i : i + chunk] = s2 - np.sum(v * v, axis=0)
        return np.maximum(out, 0.0)
    # grid points of one tile (side ~ length_scale / 2) share the tile centre's neighbours
    tile = max(0.5 * h.length_scale_m, 1e-6)
    tij = np.floor(grid / tile).astype(np.int64)
    _, tid = np.unique(tij, axis=0, return_inverse=True)
    tid = tid.ravel()
    order = np.argsort(tid, kind="stable")
    tid_sorted = tid[order]
    starts = np.flatnonzero(np.r_[True, np.diff(tid_sorted) > 0])
    counts = np.diff(np.r_[starts, tid_sorted.size])
    centres = np.c_[np.bincount(tid, grid[:, 0]), np.bincount(tid, grid[:, 1])] / counts[:, None]
    tree = cKDTree(gp.xy)
    noise = h.noise_std_db**2 / gp.n_scans
    width = int(counts.max())
    slot = np.arange(tid_sorted.size) - np.repeat(starts, counts)
    gidx = np.full((counts.size, width), -1)
    gidx[tid_sorted, slot] = order
    inv_l2 = 1.0 / h.length_scale_m**2
    step = max(1, chunk // width)
    kr = np.arange(neighbours)
    for t0 in range(0, counts.size, step):
        tc = slice(t0, t0 + step)
        _, idx = tree.query(centres[tc], k=neighbours)
        p = gp.xy[idx]  # (c, k, 2)
        sq = np.einsum("ckd,ckd->ck", p, p)
        dd = sq[:, :, None] + sq[:, None, :] - 2.0 * np.matmul(p, p.transpose(0, 2, 1))
        kk = s2 * np.exp(-0.5 * inv_l2 * np.maximum(dd, 0.0))
        kk[:, kr, kr] += noise[idx]
        gi = gidx[tc]  # (c, w)
        g = grid[np.maximum(gi, 0)]  # (c, w, 2)
        dg = (
            np.einsum("cwd,cwd->cw", g, g)[:, :, None]
            + sq[:, None, :]
            - 2.0 * np.matmul(g, p.transpose(0, 2, 1))
        )
        kg = s2 * np.exp(-0.5 * inv_l2 * np.maximum(dg, 0.0))  # (c, w, k)
        x = np.linalg.solve(kk, kg.transpose(0, 2, 1))  # (c, k, w)
        q = np.einsum("cwk,ckw->cw", kg, x)
        ok = gi >= 0
        out[gi[ok]] = s2 - q[ok]
    return np.maximum(out, 0.0)


def predict(
    gp: GPMap,
    grid: np.ndarray,
    include_noise: bool = True,
    var_neighbours: int = 64,
    chunk: int = 2048,
) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean per AP and (shared) variance at grid points.

    Parameters
    ----------
    gp : GPMap
    grid : (G, 2) points, m
    include_noise : bool
        Add ``sigma_n^2`` (the variance of a reading rather than of the latent field).
    var_neighbours : int
        Support points used for the variance of each grid point (exact when the support
        has no more points than this).
    chunk : int
        Grid points per block (memory).

    Returns
    -------
    mean : (G, A) dBm
    var : (G,) dB^2
    """
    grid = np.asarray(grid, float).reshape(-1, 2)
    h = gp.hyper
    mean = np.empty((grid.shape[0], gp.alpha.shape[1]))
    for i in range(0, grid.shape[0], chunk):
        g = grid[i : i + chunk]
        mean[i : i + chunk] = se_kernel(
            g, gp.xy, h.length_scale_m, h.signal_std_db
        ) @ gp.alpha + gp.mean.at(g)
    var = _latent_var(gp, grid, int(var_neighbours), max(1, chunk // 4))
    if include_noise:
        var = var + h.noise_std_db**2
    return mean, var
