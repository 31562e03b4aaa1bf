"""Path storage (``history="paths"``): the same pruning track, clouds and closure term as the
full history, bit for bit, in memory bounded by the living particles' genealogy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference_runs import (
    PF2_SMALL,
    RECORDING,
    VERSIONS_KEY,
    arithmetic_versions,
    corridor_floorplan,
    flatten,
    hall_floorplan,
    loop_walk,
    pf1_compass_run,
    pf2_loop_run,
    pf2_recovery_run,
    same_as_recorded,
    table_digest,
)

from pfsurvey.filters.paths import PathHistory, PathStore, compact_tree, history_mode
from pfsurvey.filters.pf import InitSpec, KLDParams, RecoverySpec, StepModel, run_filter
from pfsurvey.filters.pf2_hooks import PF2Hook, ancestors_at, closure_partners, trace_ancestors
from pfsurvey.filters.smoothers import prune_mask, smooth
from pfsurvey.filters.tables import cloud_table, snapshot_steps

SMALL = PF2_SMALL


@pytest.fixture(scope="module")
def recorded():
    with np.load(RECORDING) as z:
        return {k: z[k] for k in z.files}


def _same_as_recorded(recorded, run, tables):
    flat = flatten({run: (tables, "")})
    keys = [k for k in flat if not k.endswith("/digest")]
    assert keys
    exact = str(recorded.get(VERSIONS_KEY)) == arithmetic_versions()
    for k in keys:
        assert flat[k].dtype == recorded[k].dtype, k
        assert same_as_recorded(k, flat[k], recorded[k], exact), f"{k} differs from the recording"


def test_paths_reproduce_the_recorded_pf2_loop(recorded):
    """PF2 with straight-line, closure and compass weights, float32: the pruning track and
    the cloud of the recording made with the full history (tests/data)."""
    steps, r = pf2_loop_run("paths", cloud_snapshots=3)
    assert isinstance(r.history, PathHistory)
    assert r.history.x.size < r.history.counts().sum() / 5  # only the surviving tree
    cloud = table_digest(cloud_table(r.history, 3, steps["t_ms"].to_numpy()))
    _same_as_recorded(recorded, "pf2_loop", {"pf2": r.table, "cloud": cloud})


def test_paths_reproduce_the_recorded_pf2_recovery(recorded):
    r = pf2_recovery_run(history="paths")
    assert r.history.recovered[1:].any()
    _same_as_recorded(recorded, "pf2_recovery", {"pf2": r.table})


def test_paths_reproduce_the_recorded_pf1_compass(recorded):
    steps, _, r = pf1_compass_run(history="paths")
    cloud = table_digest(cloud_table(r.history, 4, steps["t_ms"].to_numpy()))
    _same_as_recorded(recorded, "pf1_compass", {"pf1": r.table, "cloud": cloud})


def _corridor_runs(seed, store_dtype):
    kw = dict(
        init=InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(2)),
        kld=KLDParams(bin_xy_m=1.0, bin_theta_rad=math.radians(15), n_min=200, n_max=400),
        model=StepModel(0.75, 0.02, math.radians(0.5)),
        recovery=RecoverySpec(radius_m=3.0, noise_factor=3.0),
        store_dtype=store_dtype,
    )
    dth = np.zeros(61)
    dth[30] = math.pi  # back along the corridor after the first depletion
    snaps = snapshot_steps(dth.size, 5)
    full = run_filter(dth, corridor_floorplan(), np.random.default_rng(seed), **kw)
    paths = run_filter(
        dth,
        corridor_floorplan(),
        np.random.default_rng(seed),
        **kw,
        history="paths",
        snapshots=snaps,
    )
    return full, paths


@pytest.mark.parametrize("seed,dtype", [(4, np.float64), (5, np.float32), (6, np.float32)])
def test_path_pruning_equals_full_pruning_through_depletion_recoveries(seed, dtype):
    full, paths = _corridor_runs(seed, dtype)
    assert full.recovered[1:].sum() >= 1
    for name in ("recovered", "n_drawn", "dtheta"):
        assert np.array_equal(getattr(full, name), getattr(paths, name)), name
    assert np.array_equal(full.counts(), paths.counts())
    a, b = smooth("pruning", full), smooth("pruning", paths)
    for name in ("x", "y", "heading", "support"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert paths.x.dtype == full.x.dtype and paths.parent.dtype == full.parent.dtype
    # the tree is exactly the marked part of the full history, in order
    m = prune_mask(full)
    pm = prune_mask(paths)
    for t in range(full.n_steps):
        g, p = full.generation(t), paths.generation(t)
        assert np.array_equal(full.x[g][m[g]], paths.x[p][pm[p]])
    ca, cb = cloud_table(full, 5), cloud_table(paths, 5)
    assert len(ca) and ca.equals(cb)


def test_compaction_bounds_the_stored_nodes_on_a_long_walk():
    steps, _, _ = loop_walk(laps=80, side=8)  # 2561 steps around a 6 m square
    N = 400
    kld = KLDParams(bin_xy_m=1.0, bin_theta_rad=math.radians(10), n_min=N, n_max=N)
    h = run_filter(
        steps["dtheta_rad"].to_numpy(),
        hall_floorplan(),
        np.random.default_rng(2),
        init=InitSpec(6.0, 6.0, 0.5, 0.0, math.radians(5)),
        kld=kld,
        history="paths",
    )
    T = h.n_steps
    assert (h.counts() == N).all()
    bound = T + 3 * N * math.log(N)  # Jacob, Murray & Rubenthaler: T + C N log N
    assert h.extra["compactions"] > 10
    assert h.extra["tree_nodes_max"] < bound
    assert h.extra["peak_nodes"] <= 2 * h.extra["tree_nodes_max"] + 17 * N
    assert h.extra["peak_nodes"] < T * N / 20  # the full history: T N
    assert h.x.size <= h.extra["tree_nodes_max"]


def _drive(store: PathStore, T: int = 300, n: int = 50, seed: int = 0) -> PathHistory:
    """Generations of ``n`` with parents drawn among 5 of the last one's particles (most
    lineages die at once), written through the store as `run_filter` writes them."""
    rng = np.random.default_rng(seed)
    for t in range(T):
        vals = rng.random((4, n))
        few = rng.integers(0, n, 5)
        local = few[rng.integers(0, 5, n)]
        lo = store.reserve(n)
        pbase = store.offsets[-2] if t else 0  # read after reserve, as the filter does
        b = store.buf
        b.x[lo : lo + n], b.y[lo : lo + n] = vals[0], vals[1]
        b.th[lo : lo + n], b.w[lo : lo + n] = vals[2], vals[3]
        b.parent[lo : lo + n] = pbase + local if t else -1
        store.commit(n, False, n)
    return store.finish(np.zeros(T), StepModel())


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_a_generation_that_does_not_fit_compacts_before_the_buffer_grows(dtype):
    """`PathStore.reserve` compacts instead of growing while the tree leaves room: the same
    history, node for node, as a store that never runs short, in less buffer than the
    commit rule alone (2 S + gap N) fills, and still a compaction at most every ``gap``
    generations (no compaction at every step when the tree nearly fills the buffer)."""
    snaps = (0, 40, 299)
    small, big = PathStore(dtype, snaps, gap=4, cap=200), PathStore(dtype, snaps, 4, 300 * 50)
    a, b = _drive(small), _drive(big)
    for name in ("x", "y", "theta", "w", "parent", "offsets", "n_particles"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for t in snaps:
        for name in ("x", "y", "theta", "w", "node"):
            assert np.array_equal(getattr(a.snapshots[t], name), getattr(b.snapshots[t], name))
    assert b.extra["compactions"] < a.extra["compactions"] <= 2 * 300 // 4
    assert small.buf.cap < 0.8 * b.extra["peak_nodes"]


def test_ancestors_at_equals_tracing_each_partner():
    """The closure term's one-walk trace gives every partner the ancestors that tracing
    back to each partner separately gives (global parents, as the filter stores them)."""
    steps, clos, _ = loop_walk()
    h = run_filter(
        steps["dtheta_rad"].to_numpy(),
        hall_floorplan(),
        np.random.default_rng(3),
        init=InitSpec(6.0, 6.0, 0.5, 0.0, math.radians(5)),
        kld=KLDParams(bin_xy_m=1.0, bin_theta_rad=math.radians(10), n_min=300, n_max=600),
    )
    scratch = np.full(h.counts().max(), -1, np.int64)
    rng = np.random.default_rng(0)
    for g in (1, 20, 40, h.n_steps - 1):
        steps_desc = np.unique(rng.integers(0, g + 1, 5))[::-1].copy()
        got = ancestors_at(h.parent, h.offsets, g, steps_desc, scratch, True)
        for k, s in enumerate(steps_desc):
            want = trace_ancestors(h.parent, h.offsets, g, int(s), scratch, True)
            assert np.array_equal(got[k], want)
        assert (scratch == -1).all()


class _Recorder(PF2Hook):
    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.seen: list[tuple[int, np.ndarray]] = []

    def weight(self, t, parent, x0, y0, x, y, theta):
        w = super().weight(t, parent, x0, y0, x, y, theta)
        self.seen.append((t, w.copy()))
        return w


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_closure_weights_on_path_storage_equal_the_full_history_ones(dtype):
    steps, clos, _ = loop_walk(laps=3)
    T = len(steps)
    rows = {int(s): i for i, s in enumerate(steps["step"])}
    partners = closure_partners(
        np.array([rows[s] for s in clos["step"]]),
        np.array([rows[s] for s in clos["partner_step"]]),
        T,
    )
    # two partners per closure step: the lap before and the start of the walk
    partners = {t: np.unique(np.r_[p, t % 8]) for t, p in partners.items()}
    runs = {}
    for mode in ("full", "paths"):
        hook = _Recorder(hall_floorplan(), None, partners, sigma_d_m=1.0)
        run_filter(
            steps["dtheta_rad"].to_numpy(),
            hall_floorplan(),
            np.random.default_rng(8),
            init=InitSpec(6.0, 6.0, 0.5, 0.0, math.radians(5)),
            kld=KLDParams(bin_xy_m=1.0, bin_theta_rad=math.radians(10), n_min=300, n_max=600),
            hook=hook,
            store_dtype=dtype,
            history=mode,
        )
        runs[mode] = hook.seen
        assert hook.n_closure_steps == len(partners)
        assert mode == "full" or hook._pos == {}  # path storage: no partner copies
    assert len(runs["full"]) == len(runs["paths"]) > 0
    for (ta, wa), (tb, wb) in zip(runs["full"], runs["paths"]):
        assert ta == tb and np.array_equal(wa, wb)


def test_path_history_refuses_what_it_cannot_give():
    full, paths = _corridor_runs(4, np.float64)
    for name in ("none", "fl", "ffbsi", "ffbsm"):
        smooth(name, full)
        with pytest.raises(ValueError, match="history='full'"):
            smooth(name, paths)
    with pytest.raises(ValueError, match="snapshots"):
        cloud_table(paths, 2)
    with pytest.raises(ValueError, match="unknown history"):
        run_filter(
            np.zeros(3),
            corridor_floorplan(),
            np.random.default_rng(0),
            init=InitSpec(1, 1, 0.5),
            history="x",
        )


def test_history_mode():
    assert history_mode(["pruning"]) == "paths"
    assert history_mode([]) == "paths"
    assert history_mode(["pruning", "none"]) == "full"
    assert history_mode(["ffbsi"]) == "full"


def test_compact_tree_keeps_the_live_generations_ancestors_in_order():
    # generations of 3, 3, 2: the live generation's parents are 3 and 5 (gen 1), whose
    # parents are 0 and 2 (gen 0)
    parent = np.array([-1, -1, -1, 0, 1, 2, 3, 5], np.int64)
    x = np.arange(8, dtype=np.float64)
    y, th, w = x * 2, x * 3, x * 4
    off = np.array([0, 3, 6, 8], np.int64)
    kept, newidx = compact_tree(x, y, th, w, parent, off)
    assert kept == 6
    assert off.tolist() == [0, 2, 4, 6]
    assert x[:6].tolist() == [0, 2, 3, 5, 6, 7]
    assert parent[:6].tolist() == [-1, -1, 0, 1, 2, 3]
    assert newidx.tolist() == [0, -1, 1, 2, -1, 3, 4, 5]
