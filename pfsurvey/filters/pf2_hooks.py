"""PF2's extra particle weights: straight-line steps and loop closures (paper "PF2").

`PF2Hook` is a `pfsurvey.filters.specs.StepHook`. For candidate particle ``i`` of step ``t``
(the wall-crossing weight 0 is applied by `run_filter` itself) it multiplies in:

* straight-line step ``t``: the half-normal density (scale ``sigma_alpha``) of the acute
  angle ``alpha`` between the particle's move and the wall of the current room or area
  closest to parallel to it (`pfsurvey.floorplan.model.Floorplan.parallel_angle`; NaN = no
  candidate wall = factor 1);
* each loop closure ``(t, s)`` (``s < t``, the earlier partner step): the half-normal
  density (scale ``sigma_d``) of the distance between the particle's new position and its
  OWN ancestor's position at step ``s``.

The densities' constant factors ``sqrt(2) / (sigma sqrt(pi))`` are the same for every
particle of a step and cancel in the normalisation, so only ``exp(-a^2 / 2 sigma^2)`` is
computed, in logs. The log weight is floored at ``LOG_FLOOR`` (about 1e-304): a closure whose
partner lies tens of metres from every particle (a false closure that passed validation)
then leaves the cloud's relative weights unchanged instead of killing every particle and
forcing a depletion recovery.

Ancestor positions. The ancestor of a live particle at the partner step s is a deterministic
function of the genealogy, so any way of finding it gives the same weights, bit for bit.
With path storage (`pfsurvey.filters.paths.PathStore`, what the stage uses) the hook walks
the compacted ancestral tree (`bind_history`: the store's parents and offsets) and reads the
ancestors' float64 positions from its nodes (``node_positions``); with the full history it
walks the stored parents the same way and keeps a float64 copy of each partner generation
until its last use; a hook used without a filter keeps its own int32 copy of the parents
(~4 bytes a particle). All the partners of a closure step are found in one walk
(`ancestors_at`): back to the nearest partner with duplicates merged at every level (the
ancestor sets coalesce quickly, to about ``2 N / k`` distinct particles ``k`` steps back, so
this costs about ``2 N ln(t - s)``, not ``N (t - s)``), then only the few distinct ancestors
found there onwards to the next partner; then one (N,) gather per partner.

Why not carry positions down the tree instead (each particle inheriting, through
resampling, the (x, y) it had at the earlier end of every closure still open, so the
ancestor is an O(1) lookup)? Because on a long walk many closures are open at once: on the
simulated office walks of `benchmarks/speed/bench_length.py` up to 2,069 (60 minutes, 1,258 on
average) and 5,491 (120 minutes), so carrying costs a gather of that many (N,) rows at every
step and ``open x N x 16`` bytes, twice while gathering (1.1 GB at 60 minutes, N = 16,433),
both growing with the walk, while the trace costs ``2 N ln(lag)`` only at the steps that
carry a closure. Measured in ``benchmarks/results/length.md`` (`benchmarks/speed/bench_closure_term.py`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pfsurvey.config.units import in_si
from pfsurvey.filters.model import WeightTerm

__all__ = ["PF2Hook", "closure_partners", "LOG_FLOOR", "trace_ancestors", "ancestors_at"]

LOG_FLOOR = -700.0


def closure_partners(
    step: np.ndarray, partner_step: np.ndarray, n_steps: int
) -> dict[int, np.ndarray]:
    """Closures table columns -> ``{later step: sorted unique earlier partner steps}``.

    Rows with ``partner_step >= step`` or a step outside ``1 .. n_steps - 1`` are dropped
    (a closure weighs the later step against an earlier one).

    Examples
    --------
    >>> closure_partners(np.array([5, 5, 3, 2]), np.array([1, 0, 1, 4]), 10)
    {3: array([1]), 5: array([0, 1])}
    """
    step = np.asarray(step, np.int64)
    partner_step = np.asarray(partner_step, np.int64)
    ok = (partner_step < step) & (partner_step >= 0) & (step >= 1) & (step < n_steps)
    out: dict[int, np.ndarray] = {}
    for t in np.unique(step[ok]):
        out[int(t)] = np.unique(partner_step[ok & (step == t)])
    return out


@numba.njit(cache=True, nogil=True)
def _grow(buf, need):  # pragma: no cover - compiled
    if need <= buf.size:
        return buf
    out = np.empty(max(need, 2 * buf.size), buf.dtype)
    out[: buf.size] = buf
    return out


@numba.njit(cache=True, nogil=True)
def trace_ancestors(par, off, g, s, scratch, global_parents=False):  # pragma: no cover
    """Local index in generation ``s`` of the ancestor of every particle of generation ``g``.

    Parameters
    ----------
    par : (P,) int32 or int64
        Parent of each stored particle, local to the previous generation (or a global index
        with ``global_parents``, as in `pfsurvey.filters.history.ParticleHistory`).
    off : (G + 1,) int64
        Generation ``k`` is ``par[off[k]:off[k + 1]]``.
    g, s : int, ``s <= g``
    scratch : (>= max generation size,) int64, all -1 (restored on return)
    global_parents : bool

    Returns
    -------
    (n_g,) int64
    """
    return _trace_from(par, off, g, np.arange(off[g + 1] - off[g]), s, scratch, global_parents)


@numba.njit(cache=True, nogil=True)
def _trace_from(par, off, g, cur, s, scratch, global_parents):  # pragma: no cover - compiled
    """`trace_ancestors` of the particles ``cur`` (local indices in generation ``g``)."""
    n = cur.size
    if g == s:
        return cur.copy()
    levels = g - s
    maps = np.empty(max(2 * n, 16), np.int64)
    lvl = np.empty(levels + 1, np.int64)
    used = 0
    for k in range(levels):
        gen = g - k  # cur holds local indices in generation gen
        m = cur.size
        maps = _grow(maps, used + m)
        lvl[k] = used
        nxt = np.empty(m, np.int64)
        nn = 0
        base = off[gen]
        shift = off[gen - 1] if global_parents else 0
        for j in range(m):
            p = par[base + cur[j]] - shift
            if scratch[p] < 0:
                scratch[p] = nn
                nxt[nn] = p
                nn += 1
            maps[used + j] = scratch[p]
        for j in range(nn):
            scratch[nxt[j]] = -1
        used += m
        cur = nxt[:nn].copy()
    lvl[levels] = used
    # back down: the ancestor (in generation s) of each element of every level
    val = cur
    for k in range(levels - 1, -1, -1):
        a = lvl[k]
        b = lvl[k + 1]
        nv = np.empty(b - a, np.int64)
        for j in range(b - a):
            nv[j] = val[maps[a + j]]
        val = nv
    return val


@numba.njit(cache=True, nogil=True)
def ancestors_at(par, off, g, steps, scratch, global_parents=False):  # pragma: no cover
    """`trace_ancestors` from generation ``g`` to each of several earlier generations, in one
    walk: traced to the nearest, then only the distinct ancestors found there onwards to
    the next, and so on; costs about ``2 N ln(g - steps[0]) + K N`` for ``K`` steps,
    instead of ``K`` full traces.

    Parameters
    ----------
    par, off, scratch, global_parents
        As `trace_ancestors`.
    g : int
    steps : (K,) int64, non-increasing, all ``<= g``

    Returns
    -------
    (K, n_g) int64
        Row k: local index in generation ``steps[k]`` of each particle's ancestor.
    """
    n = off[g + 1] - off[g]
    out = np.empty((steps.size, n), np.int64)
    uniq = np.arange(n)  # the distinct ancestors at generation `level`
    inv = np.arange(n)  # particle j's ancestor is uniq[inv[j]]
    level = g
    for k in range(steps.size):
        s = steps[k]
        a = _trace_from(par, off, level, uniq, s, scratch, global_parents)
        nu = 0
        nxt = np.empty(a.size, np.int64)
        for j in range(a.size):  # dedupe the ancestors found at s
            if scratch[a[j]] < 0:
                scratch[a[j]] = nu
                nxt[nu] = a[j]
                nu += 1
        for j in range(n):
            v = a[inv[j]]
            out[k, j] = v
            inv[j] = scratch[v]
        for j in range(nu):
            scratch[nxt[j]] = -1
        uniq = nxt[:nu].copy()
        level = s
    return out


@numba.njit(cache=True, nogil=True)
def _closure_logw(logw, parent, x, y, ax, ay, inv2s2, outlier):  # pragma: no cover - compiled
    for i in range(x.size):
        p = parent[i]
        dx = x[i] - ax[p]
        dy = y[i] - ay[p]
        q = (dx * dx + dy * dy) * inv2s2
        if outlier > 0.0:
            logw[i] += math.log(math.exp(-q) + outlier)
        else:
            logw[i] -= q


@numba.njit(cache=True, nogil=True)
def _angle_logw(logw, alpha, inv2s2):  # pragma: no cover - compiled
    for i in range(alpha.size):
        a = alpha[i]
        if a == a:  # NaN: no candidate wall, no constraint
            logw[i] -= a * a * inv2s2


@numba.njit(cache=True, nogil=True)
def _exp_floor(logw, floor):  # pragma: no cover - compiled
    out = np.empty(logw.size)
    for i in range(logw.size):
        out[i] = math.exp(logw[i] if logw[i] > floor else floor)
    return out


class PF2Hook(WeightTerm):
    """Straight-line and loop-closure weights for `pfsurvey.filters.run.run_filter`.

    Parameters
    ----------
    floorplan : Floorplan
        Needs ``parallel_angle`` when any step is straight.
    straight : (T,) bool or None
        Straight-line steps (row 0, the start, is ignored). None: no straight-line weight.
    closures : dict of int -> (k,) int, or None
        Later step -> earlier partner steps (`closure_partners`). None: no closure weight.
    sigma_alpha_rad : float, rad
    sigma_d_m : float, m
    parallel_radius_m, parallel_room_radius_m : float, m
        Passed to ``parallel_angle`` as ``radius_m`` and ``room_radius_m``.
    closure_outlier_weight : float
        ``c`` in the robust closure factor ``exp(-d^2 / 2 sigma_d^2) + c`` (0: the paper's
        half-normal). With ``c > 0`` a false closure whose partner is more than about
        ``sigma_d sqrt(-2 ln c)`` from the whole cloud leaves it nearly unweighted.

    Attributes
    ----------
    n_closure_steps, n_straight_steps : int
        Steps that were weighted (for the stage's notes).
    """

    def __init__(
        self,
        floorplan,
        straight=None,
        closures=None,
        *,
        sigma_alpha_rad: float = math.radians(2.5),
        sigma_d_m: float = 1.0,
        parallel_radius_m: float = 5.0,
        parallel_room_radius_m: float = math.inf,
        closure_outlier_weight: float = 0.0,
    ):
        self.fp = floorplan
        self.straight = None if straight is None else np.asarray(straight, bool)
        self.closures = dict(closures or {})
        self.inv2sa = 0.5 / sigma_alpha_rad**2
        self.inv2sd = 0.5 / sigma_d_m**2
        self.outlier = float(closure_outlier_weight)
        self.radius = float(parallel_radius_m)
        self.room_radius = float(parallel_room_radius_m)
        self.partner_steps = sorted({int(s) for v in self.closures.values() for s in v})
        self._need = set(self.partner_steps)
        self._last_use: dict[int, int] = {}
        for t, v in self.closures.items():
            for s in v:
                self._last_use[int(s)] = max(self._last_use.get(int(s), 0), int(t))
        self._pos: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._par = np.empty(0, np.int32)
        self._off = [0]
        self._scratch = np.full(16, -1, np.int64)
        self._hist = None  # the filter's history under construction (bind_history)
        self._nodes = None  # its node_positions method (path storage), if any
        self._anc_cache: tuple[int, dict[int, tuple[np.ndarray, np.ndarray]]] | None = None
        self.n_closure_steps = 0
        self.n_straight_steps = 0
        self._seen: set[int] = set()

    @classmethod
    def from_config(cls, cfg, floorplan, straight=None, closures=None) -> PF2Hook:
        """The hook a ``[pf2]`` section asks for: its ``sigma_alpha_deg``, ``sigma_d_m``,
        ``parallel_radius_m``, ``parallel_room_radius_m`` and ``closure_outlier_weight``
        (``cfg``: `pfsurvey.config.PF2Config`; the other arguments as the constructor's)."""
        return cls(
            floorplan,
            straight,
            closures,
            sigma_alpha_rad=in_si(cfg)["sigma_alpha_rad"],
            sigma_d_m=cfg.sigma_d_m,
            parallel_radius_m=cfg.parallel_radius_m,
            parallel_room_radius_m=cfg.parallel_room_radius_m,
            closure_outlier_weight=cfg.closure_outlier_weight,
        )

    # -------------------------------------------------------------- WeightTerm
    def bind_history(self, hist) -> None:
        """Use the filter's stored parents (``hist.parents_and_offsets()`` -> global parent
        indices, generation offsets) instead of a copy of its own; `run_filter` calls this
        before generation 0."""
        self._hist = hist
        self._nodes = getattr(hist, "node_positions", None)

    def active(self, t: int) -> bool:
        """Does step ``t`` carry a straight-line or closure weight?"""
        return self._is_straight(t) or t in self.closures

    def _is_straight(self, t: int) -> bool:
        return self.straight is not None and 0 < t < self.straight.size and bool(self.straight[t])

    def accept(self, t: int, parent: np.ndarray, x: np.ndarray, y: np.ndarray, theta) -> None:
        if not self.closures:
            return
        n = int(np.asarray(x).size)
        if t != len(self._off) - 1:
            raise ValueError(f"PF2Hook.accept: generation {t} out of order")
        end = self._off[-1] + n
        if self._hist is None:
            if end > self._par.size:
                grown = np.empty(max(end, 2 * self._par.size, 1 << 16), np.int32)
                grown[: self._off[-1]] = self._par[: self._off[-1]]
                self._par = grown
            self._par[self._off[-1] : end] = np.maximum(np.asarray(parent), 0)
        self._off.append(end)
        if n > self._scratch.size:
            self._scratch = np.full(2 * n, -1, np.int64)
        if t in self._need and self._nodes is None:
            self._pos[t] = (np.array(x, np.float64), np.array(y, np.float64))
        for s in [s for s in self._pos if self._last_use[s] <= t]:
            del self._pos[s]  # no later step asks for it
        self._anc_cache = None

    def weight(
        self,
        t: int,
        parent: np.ndarray,
        x0: np.ndarray,
        y0: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        theta: np.ndarray,
    ) -> np.ndarray:
        m = np.asarray(x).size
        is_straight = self._is_straight(t)
        partners = self.closures.get(t)
        if not is_straight and partners is None:
            return np.ones(m)
        logw = np.zeros(m)
        first = t not in self._seen
        self._seen.add(t)
        if is_straight:
            alpha = self.fp.parallel_angle(
                x0, y0, x, y, radius_m=self.radius, room_radius_m=self.room_radius
            )
            _angle_logw(logw, np.ascontiguousarray(alpha, np.float64), self.inv2sa)
            self.n_straight_steps += first
        if partners is not None and len(partners):
            anc = self._ancestors(t, partners)
            par = np.ascontiguousarray(parent, np.int64)
            xx = np.ascontiguousarray(x, np.float64)
            yy = np.ascontiguousarray(y, np.float64)
            for s in partners:
                ax, ay = anc[int(s)]
                _closure_logw(logw, par, xx, yy, ax, ay, self.inv2sd, self.outlier)
            self.n_closure_steps += first
        return _exp_floor(logw, LOG_FLOOR)

    # -------------------------------------------------------------- helpers
    def _ancestors(self, t: int, partners) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Ancestor (x, y) at each partner step for every particle of generation t - 1
        (cached across the batches of step t)."""
        if self._anc_cache is not None and self._anc_cache[0] == t:
            return self._anc_cache[1]
        g = len(self._off) - 2  # the last accepted generation, t - 1
        if self._hist is None:
            par, off = self._par, np.asarray(self._off, np.int64)
        else:
            par, off = self._hist.parents_and_offsets()
        steps = np.unique(np.asarray(partners, np.int64))[::-1].copy()  # nearest first
        idx = ancestors_at(par, off, g, steps, self._scratch, self._hist is not None)
        out = {}
        if self._nodes is not None:  # path storage: the tree holds the float64 positions
            nx, ny = self._nodes()
            for k, s in enumerate(steps.tolist()):
                at = idx[k] + off[s]
                out[s] = (nx[at], ny[at])
        else:
            for k, s in enumerate(steps.tolist()):
                px, py = self._pos[s]
                out[s] = (px[idx[k]], py[idx[k]])
        self._anc_cache = (t, out)
        return out
