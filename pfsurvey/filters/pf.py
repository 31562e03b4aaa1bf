"""Wall-constrained particle filter over step events, with KLD resampling and an ancestor tree.

State of a particle: ``(x, y, theta)`` (m, m, rad). A step event ``m_t = (l, dtheta_t)``
moves every particle by (paper "PF1")::

    theta' = theta + dtheta_t + e_theta,   e_theta ~ N(0, sigma_dtheta^2)
    l'     = l + e_l,                      e_l     ~ N(0, sigma_l^2)
    (x', y') = (x, y) + l' (cos theta', sin theta')

A move that crosses a wall gets weight 0; an optional `StepHook` multiplies further
weights in (PF2: straight-line angle, loop-closure distance). Each generation is drawn
by KLD-sampling (`pfsurvey.filters.kld`): ancestors are drawn i.i.d. from the previous
generation's weights, propagated and weighted, and drawing stops as soon as the alive
(non-zero weight) samples number at least ``max(n_min, n_req(k))`` for the ``k`` bins
they occupy. Dead samples are discarded; they count towards the draw budget only.

Row ``t`` of the input (see `pfsurvey.steps.pdr`) is generation ``t``: generation 0 is
the initial cloud at the start, generation ``t >= 1`` the cloud after step ``t``. The
whole history is kept (`ParticleHistory`) with each particle's parent in the previous
generation, so smoothers (`pfsurvey.filters.smoothers`) can walk the ancestor tree.

Depletion recovery. When no sample survives within the draw budget
(``draw_factor * max(n_min, previous N)`` draws; a floorplan error or a bad PDR step),
the filter does not fail: it re-seeds generation ``t`` around the last estimate (the
previous generation's weighted mean): position = estimate + a uniform point in a disc of
``radius_m`` + one step with length noise ``noise_factor * sigma_l`` and heading noise
``heading_sigma_rad``, kept where it lies in the walkable area (hook weights still
apply). If even that finds nothing (an estimate far outside the floor), the re-seeded
samples are kept unconstrained. Re-seeded particles keep a parent (drawn from the previous
generation) so the ancestor tree stays connected. Either way ``recovered[t]`` is True;
the stage reports the count and flags the rows.

Floorplan protocol: any object with vectorised ``crosses(x0, y0, x1, y1) -> bool`` and
``contains(x, y) -> bool`` (`pfsurvey.floorplan.model.Floorplan`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numba
import numpy as np

from pfsurvey.filters.kld import _key, bin_keys, kld_n_min, kld_truncate, n_req_table

__all__ = ["StepModel", "KLDParams", "InitSpec", "RecoverySpec", "StepHook", "ParticleHistory",
           "AncestorPositions", "run_filter", "circular_mean"]


@dataclass(frozen=True)
class StepModel:
    """Step-event noise model.

    Attributes
    ----------
    step_length_m : float, m
        The fixed step length l.
    sigma_l_m : float, m
        Std of the step length error.
    sigma_dtheta_rad : float, rad
        Std of the per-step heading change error.
    length_sd_m : float, m
        Ours. > 0: every particle carries its own step length, drawn at the start from
        N(step_length_m, length_sd_m^2) (clipped to [0.5, 1.5] x step_length_m) and
        inherited by its descendants; a move is then that length + N(0, sigma_l_m^2).
        0: the paper's model, every move is step_length_m + N(0, sigma_l_m^2).
    length_drift_m : float, m
        Ours. Per-step random-walk std of a particle's own step length (length_sd_m > 0).
    """

    step_length_m: float = 0.75
    sigma_l_m: float = 0.375
    sigma_dtheta_rad: float = math.radians(0.5)
    length_sd_m: float = 0.0
    length_drift_m: float = 0.0


@dataclass(frozen=True)
class KLDParams:
    """KLD-sampling parameters.

    Attributes
    ----------
    bin_xy_m : float, m
    bin_theta_rad : float, rad
    epsilon, delta : float
    n_min : int
        Already resolved (see `kld_n_min` and `from_config`).
    n_max : int
        Hard cap on alive particles per generation.
    """

    bin_xy_m: float = 2.0
    bin_theta_rad: float = math.radians(30.0)
    epsilon: float = 0.0109238
    delta: float = 0.01
    n_min: int = 504
    n_max: int = 100_000

    @classmethod
    def from_config(cls, cfg: Any) -> "KLDParams":
        """From a config section with bin_xy_m, bin_theta_deg, kld_epsilon, kld_delta, n_min,
        n_min_rule and n_max (PF1Config, PF2Config)."""
        n_min = kld_n_min(cfg.n_min_rule, cfg.bin_theta_deg, cfg.kld_epsilon, cfg.kld_delta,
                          cfg.n_min)
        return cls(cfg.bin_xy_m, math.radians(cfg.bin_theta_deg), cfg.kld_epsilon, cfg.kld_delta,
                   n_min, cfg.n_max)


@dataclass(frozen=True)
class InitSpec:
    """Initial cloud: a uniform disc around the surveyor's start.

    Attributes
    ----------
    x_m, y_m : float, m
    radius_m : float, m
    heading_rad : float or None
        Start heading; None draws headings uniformly.
    heading_sigma_rad : float, rad
        Gaussian heading spread when the heading is given.
    uniform_share : float in [0, 1)
        With a heading, this share of the samples draws a uniform heading instead (a
        defensive mixture for a heading that may be wrong, as a compass's; 0 = none, and
        then the random stream is that of a plain Gaussian start).

    Samples outside the walkable area, or separated from the start by a wall, are dead.
    """

    x_m: float
    y_m: float
    radius_m: float = 1.0
    heading_rad: float | None = None
    heading_sigma_rad: float = math.radians(10.0)
    uniform_share: float = 0.0


@dataclass(frozen=True)
class RecoverySpec:
    """Depletion recovery (see the module docstring) and the draw budget.

    Attributes
    ----------
    radius_m : float, m
    noise_factor : float
        Inflation of the step-length noise during re-seeding.
    heading_sigma_rad : float, rad
        Heading noise of the re-seeding step.
    draw_factor : int
        A generation may draw up to ``draw_factor * max(n_min, previous N)`` samples.
    """

    radius_m: float = 3.0
    noise_factor: float = 3.0
    heading_sigma_rad: float = math.radians(30.0)
    draw_factor: int = 50


class StepHook(Protocol):
    """Extra per-step weighting (PF2). Both methods see the candidates of generation ``t``.

    ``weight`` is called on every batch of candidates before the KLD stopping rule and
    returns non-negative multipliers (0 kills a candidate); ``parent`` indexes the previous
    generation, ``x0, y0`` are the parents' positions. ``accept`` is called once with the
    kept generation so the hook can carry per-particle state down the ancestor tree
    (e.g. ``pos_at_partner = pos_at_partner[parent]``), which makes "the particle's own
    ancestor at step s" an O(N) lookup per step.
    """

    def weight(self, t: int, parent: np.ndarray, x0: np.ndarray, y0: np.ndarray,
               x: np.ndarray, y: np.ndarray, theta: np.ndarray) -> np.ndarray: ...

    def accept(self, t: int, parent: np.ndarray, x: np.ndarray, y: np.ndarray,
               theta: np.ndarray) -> None: ...


class AncestorPositions:
    """Each particle's own ancestor position at chosen earlier steps (for PF2's closures).

    Call `accept` from a `StepHook`'s ``accept``; in ``weight``, `at` gives the ancestor
    positions at step ``s`` of candidates with parents ``parent`` (indices into the previous
    generation). Cost per step: one gather per step still needed later.

    Parameters
    ----------
    uses : dict of int -> int
        Partner step ``s`` -> the last step ``t`` (> s) that will ask for it; a column is
        dropped after that.

    Examples
    --------
    >>> ap = AncestorPositions({0: 2})
    >>> ap.accept(0, np.array([-1, -1]), np.array([1.0, 2.0]), np.array([0.0, 0.0]), None)
    >>> ap.accept(1, np.array([1, 1, 0]), np.zeros(3), np.zeros(3), None)
    >>> ap.at(0, np.array([2, 0]))[0].tolist()
    [1.0, 2.0]
    """

    def __init__(self, uses: dict[int, int]):
        self.uses = {int(k): int(v) for k, v in uses.items()}
        self.cols: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def accept(self, t: int, parent: np.ndarray, x: np.ndarray, y: np.ndarray, theta) -> None:
        if t > 0:
            self.cols = {s: (cx[parent], cy[parent]) for s, (cx, cy) in self.cols.items()
                         if self.uses[s] > t}
        if t in self.uses and self.uses[t] > t:
            self.cols[t] = (np.array(x, dtype=np.float64), np.array(y, dtype=np.float64))

    def at(self, s: int, parent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ancestor (x, y) at step ``s`` for candidates whose parents are ``parent``."""
        cx, cy = self.cols[s]
        return cx[parent], cy[parent]


def circular_mean(theta: np.ndarray, w: np.ndarray | None = None) -> float:
    """Weighted circular mean of angles (rad), in (-pi, pi]."""
    c = np.cos(theta)
    s = np.sin(theta)
    if w is None:
        return float(math.atan2(s.sum(), c.sum()))
    return float(math.atan2((w * s).sum(), (w * c).sum()))


@dataclass
class ParticleHistory:
    """Every generation of a filter run, flattened.

    Attributes
    ----------
    x, y, theta : (P,) float64 (or float32, see `run_filter`), m, m, rad
        Particles of all generations; generation t is ``offsets[t]:offsets[t + 1]``;
        theta wrapped to [-pi, pi).
    w : (P,) float
        Normalised weights within each generation.
    parent : (P,) int64 (int32 with float32 storage)
        Global index of the parent in generation t - 1; -1 for generation 0.
    offsets : (T + 1,) int64
    recovered : (T,) bool
        Generation re-seeded by depletion recovery.
    n_drawn : (T,) int64
        Samples drawn (alive and dead) for each generation.
    dtheta : (T,) float64, rad
        The step inputs (element 0 unused).
    model : StepModel
    """

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    w: np.ndarray
    parent: np.ndarray
    offsets: np.ndarray
    recovered: np.ndarray
    n_drawn: np.ndarray
    dtheta: np.ndarray
    model: StepModel
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        """Number of generations T."""
        return int(self.offsets.size - 1)

    def counts(self) -> np.ndarray:
        """(T,) int64 particles per generation."""
        return np.diff(self.offsets)

    def generation(self, t: int) -> slice:
        return slice(int(self.offsets[t]), int(self.offsets[t + 1]))

    def ancestors(self, idx: np.ndarray, steps_back: int) -> np.ndarray:
        """Global indices of the ancestors ``steps_back`` generations before ``idx``."""
        return _trace(self.parent, np.asarray(idx, dtype=np.int64), int(steps_back))

    def filtered_mean(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Weighted mean of each generation: x, y (m) and circular-mean heading (rad), (T,)."""
        return _gen_means(self.x, self.y, self.theta, self.w.astype(np.float64), self.offsets)


@numba.njit(cache=True, nogil=True)
def _trace(parent, idx, steps_back):  # pragma: no cover - compiled
    out = idx.copy()
    for _ in range(steps_back):
        for i in range(out.size):
            if out[i] >= 0:
                out[i] = parent[out[i]]
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _mean_range(x, y, th, w, lo, hi, mark, use_mark, use_w):  # pragma: no cover - compiled
    """Mean x, y (m) and circular-mean heading (rad) of particles ``lo .. hi - 1``: weighted by
    ``w`` (``use_w``) or not, only the ``mark``ed ones (``use_mark``); NaNs when no weight.
    Also the count of particles taken (marked ones, zero weights included)."""
    n = 0
    sw = 0.0
    sx = 0.0
    sy = 0.0
    sc = 0.0
    ss = 0.0
    for i in range(lo, hi):
        if use_mark and not mark[i]:
            continue
        n += 1
        wi = np.float64(w[i]) if use_w else 1.0
        if wi == 0.0:
            continue
        sw += wi
        sx += wi * x[i]
        sy += wi * y[i]
        sc += wi * math.cos(th[i])
        ss += wi * math.sin(th[i])
    if sw > 0:
        return sx / sw, sy / sw, math.atan2(ss, sc), n
    return np.nan, np.nan, np.nan, n


@numba.njit(cache=True, nogil=True)
def _gen_means(x, y, th, w, offsets):  # pragma: no cover - compiled
    T = offsets.size - 1
    mx = np.empty(T)
    my = np.empty(T)
    mh = np.empty(T)
    none = np.zeros(0, np.bool_)
    for t in range(T):
        mx[t], my[t], mh[t], _ = _mean_range(x, y, th, w, offsets[t], offsets[t + 1], none,
                                             False, True)
    return mx, my, mh


@numba.njit(cache=True, nogil=True)
def _alias_table(w):  # pragma: no cover - compiled
    """Walker/Vose alias table: O(1) i.i.d. draws from the weights ``w`` (n,)."""
    n = w.size
    total = 0.0
    for i in range(n):
        total += w[i]
    prob = np.empty(n)
    alias = np.arange(n)
    small = np.empty(n, np.int64)
    large = np.empty(n, np.int64)
    ns = 0
    nl = 0
    for i in range(n):
        prob[i] = w[i] * n / total
        if prob[i] < 1.0:
            small[ns] = i
            ns += 1
        else:
            large[nl] = i
            nl += 1
    while ns > 0 and nl > 0:
        ns -= 1
        s = small[ns]
        g = large[nl - 1]
        alias[s] = g
        prob[g] = (prob[g] + prob[s]) - 1.0
        if prob[g] < 1.0:
            nl -= 1
            small[ns] = g
            ns += 1
    for i in range(nl):
        prob[large[i]] = 1.0
    for i in range(ns):
        prob[small[i]] = 1.0
    return prob, alias


@numba.njit(cache=True, nogil=True, inline="always")
def _wrap_from(a, lo):  # pragma: no cover - compiled
    """``a`` wrapped to [lo, lo + 2 pi): a few subtractions for headings a few turns away
    (fmod costs ~10 ns a particle), fmod beyond."""
    two_pi = 2.0 * math.pi
    if abs(a) > 100.0:
        return (a - lo) % two_pi + lo
    while a >= lo + two_pi:
        a -= two_pi
    while a < lo:
        a += two_pi
    return a


@numba.njit(cache=True, nogil=True)
def _propagate(rng, m, off, px, py, pth, pl, prob, alias, dtheta, own, l0, sl, sdrift, sth, bxy,
               bth, out_x0, out_y0, out_x, out_y, out_th, out_l, out_par,
               out_keys):  # pragma: no cover - compiled
    """Draw ``m`` ancestors (alias table) and move them one step; writes candidates
    ``off .. off + m - 1`` of the ``out_*`` batch arrays (start and end points, heading,
    parent, KLD bin key and, with ``own``, the own length).

    ``own``: ``pl`` are the particles' own step lengths (random walk ``sdrift``); otherwise
    every particle steps ``l0`` + noise (the paper's model; ``pl`` and ``out_l`` are not
    touched). Random numbers come from ``rng`` (a numpy Generator; numba draws the same
    streams)."""
    n = prob.size
    for i in range(m):
        v = rng.random() * n
        j = int(v)
        if j >= n:
            j = n - 1
        a = j if v - j < prob[j] else alias[j]
        th = pth[a] + dtheta + sth * rng.standard_normal()
        la = l0
        if own:
            la = pl[a]
            if sdrift > 0.0:
                la = la + sdrift * rng.standard_normal()
            out_l[off + i] = la
        ln = la + sl * rng.standard_normal()
        xx = px[a] + ln * math.cos(th)
        yy = py[a] + ln * math.sin(th)
        q = off + i
        out_par[q] = a
        out_x0[q] = px[a]
        out_y0[q] = py[a]
        out_x[q] = xx
        out_y[q] = yy
        out_th[q] = th
        out_keys[q] = _key(xx, yy, _wrap_from(th, 0.0), bxy, bth)


@numba.njit(cache=True, nogil=True)
def _compact(x, y, th, w, parent, ln, chosen, uniform, own, ox, oy, oth, ow, op, ol, hx, hy,
             hth, hw, hpar, hbase, pbase):  # pragma: no cover - compiled
    """Keep candidates ``chosen``: the next working generation (``o*``, float64, weights
    normalised, local parents) and its stored copy at ``h*[hbase:]`` (history dtype, parents
    made global by adding ``pbase``; -1 stays -1). ``uniform``: every candidate weighs 1 (``w``
    is not read); ``own``: copy the own lengths ``ln``."""
    n = chosen.size
    tot = 0.0
    if not uniform:
        for q in range(n):
            tot += w[chosen[q]]
    for q in range(n):
        i = chosen[q]
        t = _wrap_from(th[i], -math.pi)
        wq = w[i] / tot if tot > 0 else 1.0 / n
        p = parent[i]
        ox[q] = x[i]
        oy[q] = y[i]
        oth[q] = t
        ow[q] = wq
        op[q] = p
        if own:
            ol[q] = ln[i]
        r = hbase + q
        hx[r] = x[i]
        hy[r] = y[i]
        hth[r] = t
        hw[r] = wq
        hpar[r] = p + pbase if p >= 0 else -1


_BATCH_KEYS = (("x", np.float64), ("y", np.float64), ("th", np.float64), ("ln", np.float64),
               ("parent", np.int32), ("keys", np.int64), ("alive", np.bool_),
               ("w", np.float64), ("x0", np.float64), ("y0", np.float64))
_WORK_KEYS = (("x", np.float64), ("y", np.float64), ("th", np.float64), ("w", np.float64),
              ("parent", np.int32), ("ln", np.float64))


class _Arrays:
    """Named 1-d buffers that grow (keeping their contents) and are reused across steps, so
    that a 16k-particle step does not fault in fresh pages for every temporary."""

    def __init__(self, spec, cap: int = 0):
        self._spec = spec
        self.cap = 0
        for k, dt in spec:
            setattr(self, k, np.empty(0, dt))
        self.ensure(cap)

    def ensure(self, n: int, keep: int = 0) -> None:
        """Room for ``n`` entries; the first ``keep`` survive a reallocation."""
        if n <= self.cap:
            return
        cap = max(int(n), int(1.5 * self.cap), 64)
        for k, dt in self._spec:
            new = np.empty(cap, dt)
            if keep:
                new[:keep] = getattr(self, k)[:keep]
            setattr(self, k, new)
        self.cap = cap


class _Working:
    """The current generation, float64 (local parents): views into a reused buffer."""

    __slots__ = ("x", "y", "th", "w", "parent", "ln")

    def __init__(self, buf: _Arrays, n: int):
        for k in self.__slots__:
            setattr(self, k, getattr(buf, k)[:n])


class _HistoryStore:
    """The flattened history under construction (see `ParticleHistory`): generations are
    written in place into buffers sized for the whole walk, grown 1.5x when a generation
    does not fit (a copy, rare)."""

    def __init__(self, dtype, est: int):
        self.dtype = np.dtype(dtype)
        self.pdt = np.int32 if self.dtype == np.float32 else np.int64
        self.buf = _Arrays([("x", self.dtype), ("y", self.dtype), ("th", self.dtype),
                            ("w", self.dtype), ("parent", self.pdt)], est)
        self.offsets = [0]
        self.recovered: list[bool] = []
        self.drawn: list[int] = []

    def reserve(self, n: int) -> int:
        """Make room for a generation of ``n``; returns its start index."""
        end = self.offsets[-1]
        if self.pdt == np.int32 and end + n >= 2**31:
            raise OverflowError("particle history exceeds 2^31 particles with float32 storage;"
                                " use float64 storage")
        self.buf.ensure(end + n, keep=end)
        return end

    def parents_and_offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """(global parent indices so far, (G + 1,) int64 offsets of the G kept generations)."""
        return self.buf.parent, np.array(self.offsets, np.int64)

    def finish(self, dtheta: np.ndarray, model: StepModel) -> ParticleHistory:
        P = self.offsets[-1]
        b = self.buf
        return ParticleHistory(
            x=b.x[:P], y=b.y[:P], theta=b.th[:P], w=b.w[:P], parent=b.parent[:P],
            offsets=np.array(self.offsets, np.int64),
            recovered=np.array(self.recovered, dtype=bool),
            n_drawn=np.array(self.drawn, dtype=np.int64), dtheta=dtheta.copy(), model=model)


def _draw_until(sample, batch: _Arrays, kld: KLDParams, table: np.ndarray, max_draws: int,
                first_batch: int):
    """Draw batches with ``sample(m, off)`` (writes candidates ``off .. off + m - 1`` of
    ``batch``) until the KLD rule holds or ``max_draws`` samples were drawn.

    Returns (indices of the kept candidates, samples consumed)."""
    drawn = 0
    m = max(16, int(first_batch))
    while True:
        batch.ensure(drawn + m, keep=drawn)
        sample(m, drawn)
        drawn += m
        used, n, k, done = kld_truncate(batch.keys[:drawn], batch.alive[:drawn], kld.n_min,
                                        kld.n_max, table)
        if done or drawn >= max_draws:
            return np.flatnonzero(batch.alive[:used]), used
        # expected remaining need at the observed acceptance rate
        rate = max(n / drawn, 1.0 / max_draws)
        need = min(max(int(table[min(k, table.size - 1)]), kld.n_min), kld.n_max) - n
        m = int(min(max_draws - drawn, max(64, 1.1 * need / rate)))


def _put(batch: _Arrays, off: int, d: dict[str, np.ndarray], kld: KLDParams) -> None:
    """Write a sampler's dict of (m,) arrays into ``batch`` at ``off`` (+ the bin keys)."""
    m = d["x"].size
    for k in ("x", "y", "th", "ln", "parent", "alive", "w"):
        getattr(batch, k)[off:off + m] = d[k]
    batch.keys[off:off + m] = bin_keys(d["x"], d["y"], d["th"], kld.bin_xy_m, kld.bin_theta_rad)


def _crossing_fn(floorplan):
    """``f(x0, y0, x1, y1) -> (m,) bool`` for contiguous float64 (m,) arrays.

    A `pfsurvey.floorplan.model.Floorplan` is called through its njit kernel directly
    (``crosses_kernel(x0, y0, x1, y1, *fp.kernel_args(), out)``), skipping the
    broadcasting wrapper, into a reused buffer (valid until the next call); any other object
    through its ``crosses`` method."""
    kargs = getattr(floorplan, "kernel_args", None)
    if kargs is None:
        return floorplan.crosses
    from pfsurvey.floorplan.kernels import crosses_kernel

    args = tuple(kargs())
    buf = [np.empty(0, np.bool_)]

    def f(x0, y0, x1, y1):
        n = x0.shape[0]
        if buf[0].size < n:
            buf[0] = np.empty(max(n, int(1.5 * buf[0].size)), np.bool_)
        out = buf[0][:n]
        crosses_kernel(x0, y0, x1, y1, *args, out)
        return out

    return f


def run_filter(dtheta: np.ndarray, floorplan, rng: np.random.Generator, *,
               model: StepModel = StepModel(), kld: KLDParams = KLDParams(),
               init: InitSpec, recovery: RecoverySpec = RecoverySpec(),
               hook: StepHook | None = None, store_dtype=np.float64) -> ParticleHistory:
    """Run the particle filter over a walk's steps.

    Parameters
    ----------
    dtheta : (T,) float, rad
        Heading change per row of the step table (row 0, the start, is ignored).
    floorplan
        Object with ``crosses`` and ``contains`` (see the module docstring).
    rng : numpy.random.Generator
        All randomness comes from here: same seed, same result.
    model : StepModel
    kld : KLDParams
    init : InitSpec
    recovery : RecoverySpec
    hook : StepHook, optional
        Extra weighting (PF2). If it has a method ``active(t) -> bool``, ``weight`` is only
        called on the steps where that is True (the others weigh 1); if it has
        ``bind_history(h)``, that is called before generation 0 with the history under
        construction (``h.parents_and_offsets()``: global parents and offsets of the kept
        generations). The arrays it is given are only valid during the call (the filter
        reuses its buffers): keep copies.
    store_dtype : numpy dtype
        Dtype of the stored history. float32 (with int32 parents) more than halves PF2's
        memory; the working generation stays float64.

    Returns
    -------
    ParticleHistory
        T generations; ``recovered`` flags depletion recoveries.
    """
    dtheta = np.asarray(dtheta, dtype=np.float64)
    T = int(dtheta.size)
    if T == 0:
        raise ValueError("run_filter needs at least the start row")
    table = n_req_table(max(kld.n_max, 2), kld.epsilon, kld.delta)
    batch = _Arrays(_BATCH_KEYS)
    work = [_Arrays(_WORK_KEYS), _Arrays(_WORK_KEYS)]  # two generations: previous and new
    store: _HistoryStore | None = None

    own = model.length_sd_m > 0

    def keep(chosen: np.ndarray, recovered: bool, drawn: int, uniform: bool = False
             ) -> _Working:
        nonlocal store
        n = chosen.size
        if store is None:  # sized for T generations like the first one
            store = _HistoryStore(store_dtype, T * max(n, kld.n_min if T > 1 else n))
            if hasattr(hook, "bind_history"):
                hook.bind_history(store)
        hbase = store.reserve(n)
        pbase = store.offsets[-2] if len(store.offsets) > 1 else 0
        wb = work[len(store.offsets) % 2]
        wb.ensure(n)
        hb = store.buf
        _compact(batch.x, batch.y, batch.th, batch.w, batch.parent, batch.ln,
                 np.asarray(chosen, np.int64), uniform, own, wb.x, wb.y, wb.th, wb.w, wb.parent,
                 wb.ln, hb.x, hb.y, hb.th, hb.w, hb.parent, hbase, pbase)
        store.offsets.append(hbase + n)
        store.recovered.append(recovered)
        store.drawn.append(drawn)
        return _Working(wb, n)

    # ---- generation 0: the start disc
    sx, sy = float(init.x_m), float(init.y_m)

    def sample_init(m: int, constrained: bool = True) -> dict[str, np.ndarray]:
        r = init.radius_m * np.sqrt(rng.random(m))
        phi = rng.random(m) * 2.0 * np.pi
        x = sx + r * np.cos(phi)
        y = sy + r * np.sin(phi)
        if init.heading_rad is None:
            th = rng.random(m) * 2.0 * np.pi - np.pi
        else:
            th = init.heading_rad + init.heading_sigma_rad * rng.standard_normal(m)
            if init.uniform_share > 0:
                wild = rng.random(m) < init.uniform_share
                th[wild] = rng.random(int(wild.sum())) * 2.0 * np.pi - np.pi
        if constrained:
            alive = floorplan.contains(x, y) & ~floorplan.crosses(np.full(m, sx), np.full(m, sy), x, y)
        else:
            alive = np.ones(m, np.bool_)
        return {"x": x, "y": y, "th": th, "alive": alive, "parent": np.full(m, -1, np.int64),
                "w": np.ones(m), "ln": _draw_lengths(model, rng, m)}

    max_draws = recovery.draw_factor * kld.n_min
    chosen, drawn = _draw_until(lambda m, o: _put(batch, o, sample_init(m), kld), batch, kld,
                                table, max_draws, 2 * kld.n_min)
    rec0 = False
    if chosen.size == 0:
        chosen, drawn = _draw_until(lambda m, o: _put(batch, o, sample_init(m, False), kld),
                                    batch, kld, table, max_draws, 2 * kld.n_min)
        rec0 = True
    prev = keep(chosen, rec0, drawn)
    if hook is not None:
        hook.accept(0, prev.parent, prev.x, prev.y, prev.th)
    accept_rate = max(chosen.size / max(drawn, 1), 0.05)

    sl, sth = model.sigma_l_m, model.sigma_dtheta_rad
    sdrift = model.length_drift_m  # used by _propagate with own lengths only
    crosses = _crossing_fn(floorplan)
    active = getattr(hook, "active", None) if hook is not None else None
    for t in range(1, T):
        prob, alias = _alias_table(prev.w)
        dth = float(dtheta[t])
        weigh = hook is not None and (active is None or active(t))

        def sample_step(m: int, off: int) -> None:
            b = batch
            _propagate(rng, m, off, prev.x, prev.y, prev.th, prev.ln, prob, alias, dth, own,
                       model.step_length_m, sl, sdrift, sth, kld.bin_xy_m, kld.bin_theta_rad,
                       b.x0, b.y0, b.x, b.y, b.th, b.ln, b.parent, b.keys)
            sl_ = slice(off, off + m)
            x0, y0, x1, y1 = b.x0[sl_], b.y0[sl_], b.x[sl_], b.y[sl_]
            alive = b.alive[sl_]
            np.logical_not(crosses(x0, y0, x1, y1), out=alive)
            if weigh:
                w = np.asarray(hook.weight(t, b.parent[sl_], x0, y0, x1, y1, b.th[sl_]),
                               dtype=np.float64)
                b.w[sl_] = w
                alive &= w > 0

        n_target = max(kld.n_min, prev.x.size)
        max_draws = recovery.draw_factor * n_target
        first = 1.03 * n_target / accept_rate + 64
        chosen, drawn = _draw_until(sample_step, batch, kld, table, max_draws, first)
        recovered = False
        if chosen.size == 0:
            chosen, drawn2 = _recover(prev, dth, model, recovery, floorplan, kld, table,
                                      n_target, max_draws, rng, hook, t, batch)
            drawn += drawn2
            recovered = True
            accept_rate = 0.5
        else:
            accept_rate = min(1.0, max(chosen.size / max(drawn, 1), 0.02))
        prev = keep(chosen, recovered, drawn, uniform=not (weigh or recovered))
        if hook is not None:
            hook.accept(t, prev.parent, prev.x, prev.y, prev.th)
    return store.finish(dtheta, model)


def _recover(prev: _Working, dth: float, model: StepModel, rs: RecoverySpec, floorplan,
             kld: KLDParams, table, n_target, max_draws, rng, hook, t, batch):
    cx = float(np.dot(prev.w, prev.x))
    cy = float(np.dot(prev.w, prev.y))
    cumw = np.cumsum(prev.w)

    def sample(m: int, constrained: bool = True) -> dict[str, np.ndarray]:
        u = rng.random(m)
        anc = np.minimum(np.searchsorted(cumw, u * cumw[-1], side="right"), prev.x.size - 1)
        r = rs.radius_m * np.sqrt(rng.random(m))
        phi = rng.random(m) * 2.0 * np.pi
        th = prev.th[anc] + dth + rs.heading_sigma_rad * rng.standard_normal(m)
        own = _draw_lengths(model, rng, m)
        ln = own + rs.noise_factor * model.sigma_l_m * rng.standard_normal(m)
        x = cx + r * np.cos(phi) + ln * np.cos(th)
        y = cy + r * np.sin(phi) + ln * np.sin(th)
        w = np.ones(m)
        if constrained:
            alive = floorplan.contains(x, y)
            if hook is not None:
                w = np.asarray(hook.weight(t, anc, prev.x[anc], prev.y[anc], x, y, th), np.float64)
                alive &= w > 0
        else:
            alive = np.ones(m, np.bool_)
        return {"x": x, "y": y, "th": th, "alive": alive, "parent": anc, "w": w, "ln": own}

    chosen, drawn = _draw_until(lambda m, o: _put(batch, o, sample(m), kld), batch, kld, table,
                                max_draws, 4 * n_target)
    if chosen.size == 0:
        chosen, d2 = _draw_until(lambda m, o: _put(batch, o, sample(m, False), kld), batch,
                                 kld, table, max_draws, n_target)
        drawn += d2
    return chosen, drawn


def _draw_lengths(model: StepModel, rng: np.random.Generator, m: int) -> np.ndarray:
    """(m,) fresh per-particle step lengths, m (constant in the paper's model)."""
    l0 = model.step_length_m
    if model.length_sd_m <= 0:
        return np.full(m, l0)
    return np.clip(l0 + model.length_sd_m * rng.standard_normal(m), 0.5 * l0, 1.5 * l0)
