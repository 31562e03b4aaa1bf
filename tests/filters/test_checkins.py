"""PF2's check-in weight (`pfsurvey.filters.checkin_hook`): it pulls the smoothed path to the
tap, corrects a walk's heading offset and stride, and a tap far from every particle re-seeds
the cloud around it instead of killing it."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd
from shapely.geometry import LineString, box

from pfsurvey.config import PF2Config
from pfsurvey.filters.checkin_hook import CheckinHook, checkin_rows, mean_tap_interval_s
from pfsurvey.filters.specs import checkin_specs, filter_specs
from pfsurvey.floorplan.geojson import FloorGeometry
from pfsurvey.floorplan.model import Floorplan, wall_free
from pfsurvey.tasks.pf2 import run_pf2, wallfree_model

CFG = PF2Config(
    n_min=800,
    n_max=1600,
    bin_xy_m=0.5,
    bin_theta_deg=2.0,
    use_straight=False,
    checkin_time_sigma_s=0.0,  # the taps here are exact in time
    # the hall below has walls on its outline only (`wall_free`): these tests are of the
    # weight under the walls' motion model; the wall-free model's are at the end
    checkin_wallfree_stride_sd_frac=0.0,
    checkin_wallfree_sigma_l_frac=0.0,
    checkin_wallfree_sigma_dtheta_deg=0.0,
)


def _hall(w=60.0, h=60.0) -> Floorplan:
    outline = box(0, 0, w, h)
    return Floorplan.from_geometry(
        FloorGeometry(
            outline, (LineString(outline.exterior.coords),), (("hall", outline),), (), (), {}
        )
    )


def _walk(n=80, turn_every=20, stride=0.75, offset_deg=0.0, seed=0):
    """A walk of ``n`` steps, a staircase (turns alternately left and right) from (10, 10),
    true stride ``stride``; the
    step table's heading changes are exact, the start heading is given ``offset_deg`` off.
    Returns the step table and the true positions (n + 1, 2)."""
    rng = np.random.default_rng(seed)
    dth = np.zeros(n + 1)
    turns = np.arange(turn_every + 1, n + 1, turn_every)
    dth[turns] = math.pi / 2 * (-1.0) ** np.arange(turns.size)
    th = np.cumsum(dth)
    pos = np.zeros((n + 1, 2))
    pos[0] = (10.0, 10.0)
    for i in range(1, n + 1):
        pos[i] = pos[i - 1] + stride * np.array([math.cos(th[i]), math.sin(th[i])])
    meas = dth + rng.normal(0, math.radians(0.1), n + 1)
    meas[0] = 0.0
    steps = pd.DataFrame(
        {"step": np.arange(n + 1), "t_ms": np.arange(n + 1) * 500, "dtheta_rad": meas}
    )
    return steps, pos, math.radians(offset_deg)


def _taps(steps, pos, rows, sigma=0.5, shift=(0.0, 0.0)):
    t = steps["t_ms"].to_numpy()[rows]
    return pd.DataFrame(
        {
            "t_ms": t,
            "x_m": pos[rows, 0] + shift[0],
            "y_m": pos[rows, 1] + shift[1],
            "sigma_m": sigma,
            "source": "tap",
        }
    )


def _run(steps, pos, h0, checkins, seed=0, cfg=CFG):
    return run_pf2(
        steps,
        _hall(),
        cfg,
        np.random.default_rng(seed),
        x0=float(pos[0, 0]),
        y0=float(pos[0, 1]),
        heading0=h0,
        checkins=checkins,
    )


def test_checkin_rows_nearest_and_clipped():
    t = np.array([0, 500, 1000, 1500, 2000])
    assert checkin_rows(t, np.array([0, 740, 760, 2000, 5000])).tolist() == [1, 1, 2, 3, 3]
    assert checkin_rows(t[:2], np.array([100])).tolist() == [-1]


def test_weight_is_gaussian_of_distance_with_a_common_shift():
    h = CheckinHook([3], [5.0], [0.0], [2.0], reach_m=1.0)
    h.accept(2, None, np.array([0.0, 9.0]), np.array([0.0, 0.0]), None)  # nearest 4 m away
    x = np.array([5.0, 7.0, 1.0])
    w = h.weight(3, None, None, None, x, np.zeros(3), None)
    d2 = (x - 5.0) ** 2
    assert np.allclose(w / w[0], np.exp(-d2 / 8.0))
    assert np.isclose(w[0], math.exp(3.0**2 / 8.0))  # shifted by ref = 4 - 1 m
    assert h.active(3) and not h.active(2)
    assert np.array_equal(h.weight(2, None, None, None, x, np.zeros(3), None), np.ones(3))
    assert h.reseed(3) is None and h.far == []


def test_path_passes_the_tap_and_stride_is_corrected():
    """True stride 0.65 m, PF2 given 0.75 m: without taps the path overshoots; a tap at the
    middle and one at the end pull the path within about sigma of them and, with own strides
    (``checkin_stride_sd_frac``), correct the stride for the steps between."""
    steps, pos, h0 = _walk(stride=0.65)
    plain = _run(steps, pos, h0, None)
    rows = np.array([40, 79])
    own = PF2Config(**{**CFG.__dict__, "checkin_stride_sd_frac": 0.07})
    tapped = _run(steps, pos, h0, _taps(steps, pos, rows, sigma=0.5), cfg=own)
    assert tapped.checkins is not None and tapped.checkins.n_weighted == 2
    assert not tapped.history.recovered.any()
    e_plain = np.hypot(plain.track.x - pos[:, 0], plain.track.y - pos[:, 1])
    e_tap = np.hypot(tapped.track.x - pos[:, 0], tapped.track.y - pos[:, 1])
    assert e_plain[rows].min() > 2.0
    assert (e_tap[rows] < 1.0).all()  # within ~sigma of the taps (0.5 m)
    assert np.percentile(e_tap, 90) < 0.5 * np.percentile(e_plain, 90)
    # the smoothed path's stride between the taps is the true one, not PF2's 0.75 m
    seg = np.hypot(np.diff(tapped.track.x[5:40]), np.diff(tapped.track.y[5:40])).mean()
    assert abs(seg - 0.65) < 0.04


def test_single_end_tap_corrects_a_heading_offset():
    """Start heading given 12 deg off: one tap at the end selects the lineages with the right
    heading, and the smoothed path is right along the walk, not only at the tap."""
    steps, pos, h0 = _walk(n=60, turn_every=60, offset_deg=12.0)
    cfg = PF2Config(**{**CFG.__dict__, "init_heading_sigma_deg": 10.0})
    plain = _run(steps, pos, h0, None, cfg=cfg)
    tapped = _run(steps, pos, h0, _taps(steps, pos, np.array([59]), sigma=0.5), cfg=cfg)
    e_plain = np.hypot(plain.track.x - pos[:, 0], plain.track.y - pos[:, 1])
    e_tap = np.hypot(tapped.track.x - pos[:, 0], tapped.track.y - pos[:, 1])
    mid = slice(25, 35)  # halfway: the tap's rotation, not its position, corrects it here
    assert e_plain[mid].mean() > 2.0
    assert e_tap[mid].mean() < 0.5 * e_plain[mid].mean()


def test_far_tap_reseeds_around_it_and_is_reported():
    steps, pos, h0 = _walk(n=60)
    ck = _taps(steps, pos, np.array([30]), sigma=0.5, shift=(25.0, 20.0))  # 32 m off
    r = _run(steps, pos, h0, ck)
    assert r.checkins is not None and len(r.checkins.far) == 1
    k, d = r.checkins.far[0]
    assert k == 0 and d > 25.0
    assert r.history.recovered[30] and r.history.recovered.sum() == 1
    assert np.isfinite(r.track.x).all() and (r.history.counts() > 0).all()
    # the cloud went to the tap and carried on from there
    tap = ck[["x_m", "y_m"]].to_numpy()[0]
    assert math.hypot(r.track.x[30] - tap[0], r.track.y[30] - tap[1]) < 3.0


def test_no_checkins_is_bit_identical():
    steps, pos, h0 = _walk(n=40)
    a = _run(steps, pos, h0, None)
    b = _run(steps, pos, h0, _taps(steps, pos, np.array([], np.int64)))
    c = _run(
        steps,
        pos,
        h0,
        _taps(steps, pos, np.array([20])),
        cfg=CFG.__class__(**{**CFG.__dict__, "use_checkins": False}),
    )
    for r in (b, c):
        assert r.checkins is None
        assert np.array_equal(a.table.to_numpy(), r.table.to_numpy())


def test_tap_time_sigma_widens_the_weight_by_the_walking_speed():
    from pfsurvey.tasks.pf2 import checkin_hook

    steps, pos, _ = _walk(n=20)  # a step every 0.5 s
    ck = _taps(steps, pos, np.array([10]), sigma=1.0)
    cfg = PF2Config(**{**CFG.__dict__, "checkin_time_sigma_s": 1.0})
    h = checkin_hook(cfg, steps, ck, 0.75)  # 1.5 m/s
    assert h is not None and np.isclose(h.sigma[0], math.hypot(1.0, 1.5))
    assert np.isclose(checkin_hook(CFG, steps, ck, 0.75).sigma[0], 1.0)
    over = PF2Config(**{**CFG.__dict__, "checkin_sigma_m": 0.3})
    assert np.isclose(checkin_hook(over, steps, ck, 0.75).sigma[0], 0.3)
    assert (
        checkin_hook(PF2Config(**{**CFG.__dict__, "use_checkins": False}), steps, ck, 0.75) is None
    )


def test_interpolated_rows_and_weight_along_the_move():
    from pfsurvey.filters.checkin_hook import checkin_rows_lead

    t = np.array([0, 500, 1000, 1500, 2000])
    rows, lead = checkin_rows_lead(t, np.array([750, 1000, 1900, 100]))
    assert rows.tolist() == [2, 2, 3, 1] and np.allclose(lead, [-0.5, 0.0, 0.8, -0.8])
    # a candidate that moved from (0, 0) to (1, 0): at lead -0.5 it was at (0.5, 0)
    h = CheckinHook([2], [0.5], [0.0], [1.0], lead=[-0.5])
    h.accept(1, None, np.array([0.0]), np.array([0.0]), None)
    w = h.weight(
        2, None, np.array([0.0, 0.0]), np.zeros(2), np.array([1.0, 2.0]), np.zeros(2), None
    )
    assert np.isclose(w[1] / w[0], math.exp(-(0.5**2) / 2.0))  # (1.0, 0) vs (0.5, 0) on the tap


def test_wall_free_floor_detected():
    assert wall_free(_hall())
    outline = box(0, 0, 60, 60)
    inner = LineString([(30, 0), (30, 40)])
    walled = Floorplan.from_geometry(
        FloorGeometry(
            outline, (LineString(outline.exterior.coords), inner), (("hall", outline),), (), (), {}
        )
    )
    assert not wall_free(walled)
    ell = box(0, 0, 60, 60).difference(box(30, 30, 60, 60))  # not convex: walls do stop walks
    assert not wall_free(Floorplan.from_geometry(FloorGeometry(ell, (), (), (), (), {})))


def test_wall_free_keys_apply_only_without_walls():
    specs = filter_specs(PF2Config(), 0.6, 0.0, 0.0, 0.0, None)
    cfg = PF2Config()
    walled, free = checkin_specs(cfg, specs, False), checkin_specs(cfg, specs, True)
    assert walled.model == replace(specs.model, length_sd_m=0.0, length_drift_m=0.0)
    assert free.model.length_sd_m == cfg.checkin_wallfree_stride_sd_frac * 0.6 > 0
    assert free.model.length_drift_m == cfg.checkin_wallfree_stride_drift_frac * 0.6
    assert free.model.sigma_l_m == cfg.checkin_wallfree_sigma_l_frac * 0.6
    assert free.model.sigma_dtheta_rad == math.radians(cfg.checkin_wallfree_sigma_dtheta_deg)
    off = PF2Config(
        checkin_wallfree_stride_sd_frac=0.0,
        checkin_wallfree_sigma_l_frac=0.0,
        checkin_wallfree_sigma_dtheta_deg=0.0,
    )
    assert checkin_specs(off, specs, True) == checkin_specs(off, specs, False)


def test_wall_free_model_follows_dense_taps_between_them():
    """No walls, true stride 0.6 m against PF2's 0.75 m and the start heading 8 deg off,
    taps every 10 steps (0.3 m): scored halfway between taps, the wall-free model (own
    strides, a tap-calibrated heading) beats the walls' model, which can only be pulled to
    each tap and overshoots again after it."""
    steps, pos, h0 = _walk(n=80, turn_every=20, stride=0.6, offset_deg=8.0, seed=3)
    rows = np.arange(10, 80, 10)
    mid = rows[:-1] + 5
    walls_model = CFG
    free_model = PF2Config(
        **{
            **CFG.__dict__,
            **{
                k: getattr(PF2Config(), k)
                for k in (
                    "checkin_wallfree_stride_sd_frac",
                    "checkin_wallfree_sigma_l_frac",
                    "checkin_wallfree_sigma_dtheta_deg",
                )
            },
        }
    )
    errs = {}
    for name, cfg in (("walls", walls_model), ("free", free_model)):
        e = []
        for seed in range(3):
            r = _run(steps, pos, h0, _taps(steps, pos, rows, sigma=0.3), seed=seed, cfg=cfg)
            e.append(np.hypot(r.track.x - pos[:, 0], r.track.y - pos[:, 1])[mid])
        errs[name] = float(np.mean(e))
    assert errs["free"] < 0.7 * errs["walls"], errs


def test_wallfree_model_needs_taps_often_enough():
    steps, pos, _ = _walk(n=400)  # 200 s
    cfg = PF2Config()
    often = _taps(steps, pos, np.arange(40, 400, 40))  # every 20 s
    rare = _taps(steps, pos, np.array([380]))  # one tap 190 s in
    assert wallfree_model(cfg, _hall(), steps, often)
    assert not wallfree_model(cfg, _hall(), steps, rare)
    assert wallfree_model(PF2Config(checkin_wallfree_max_interval_s=math.inf), _hall(), steps, rare)
    assert not wallfree_model(cfg, _hall(), steps, None)
    assert mean_tap_interval_s(0, np.array([])) == math.inf
