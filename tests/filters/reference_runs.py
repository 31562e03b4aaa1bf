"""Fixed-seed PF1 and PF2 runs whose outputs `test_same_outputs.py` compares with a recording.

The recording (``tests/data/filters_reference.npz``) was written with the filter code as it
stood before issue 14's refactor of the filter core, so the test proves that the refactor
kept every output bit-identical for the same seed. The scenarios cover every random draw
the filter core makes: the start disc (given, compass and uniform headings), the alias
resampling of each step with the paper's step model, the per-step
compass factor, PF2's straight-line and closure weights, float32 storage, depletion
recovery (inverse-CDF ancestors, with and without a hook, and a start off the floor) and
every smoother (FFBSi's inverse-CDF draw, FFBSm's systematic thinning).

Each run gives its output tables as ``{name: DataFrame}`` and a BLAKE2b digest of the exact
bytes of its whole particle history. Regenerate the recording only on purpose::

    PYTHONPATH=. python tests/filters/reference_runs.py --write
"""

from __future__ import annotations

import hashlib
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from shapely.geometry import LineString, box

from pfsurvey.config import PF1Config, PF2Config
from pfsurvey.floorplan.geojson import FloorGeometry
from pfsurvey.floorplan.model import Floorplan

RECORDING = Path(__file__).resolve().parents[1] / "data" / "filters_reference.npz"
#: the recording's key naming the numpy and numba it was made with
VERSIONS_KEY = "#versions"


def arithmetic_versions() -> str:
    """The libraries whose float arithmetic the recording depends on, as ``numpy X; numba Y``."""
    import numba

    return f"numpy {np.__version__}; numba {numba.__version__}"


def same_as_recorded(key: str, got: np.ndarray, want: np.ndarray, exact: bool) -> bool:
    """Whether ``got`` reproduces the recorded ``want``.

    ``exact`` (the recording was made with today's numpy and numba): bit for bit. Otherwise
    a new numpy's or numba's arithmetic may move floats by a few ulps (numpy 2.4's SIMD
    trigonometry did, by <= 4e-15 m), so floats must agree to 1e-9 and the byte digests
    are not compared; a change in random-number consumption or in a step's arithmetic
    still moves results by far more.
    """
    if exact:
        return bool(np.array_equal(got, want))
    if key.endswith("/digest"):
        return True
    if got.dtype.kind == "f":
        return got.shape == want.shape and bool(
            np.allclose(got, want, rtol=1e-12, atol=1e-9, equal_nan=True)
        )
    return bool(np.array_equal(got, want))


def rooms_floorplan() -> Floorplan:
    """20 m x 10 m: a corridor y in [0, 3], two rooms above it with 1 m doors, walls between."""
    outline = box(0, 0, 20, 10)
    walls = [
        LineString(outline.exterior.coords),
        LineString([(0, 3), (4, 3)]),
        LineString([(5, 3), (14, 3)]),
        LineString([(15, 3), (20, 3)]),
        LineString([(10, 3), (10, 10)]),
    ]
    rooms = (
        ("corridor", box(0, 0, 20, 3)),
        ("left", box(0, 3, 10, 10)),
        ("right", box(10, 3, 20, 10)),
    )
    return Floorplan.from_geometry(FloorGeometry(outline, tuple(walls), rooms, (), (), {}))


def hall_floorplan(w: float = 24.0, h: float = 24.0) -> Floorplan:
    outline = box(0, 0, w, h)
    return Floorplan.from_geometry(
        FloorGeometry(
            outline, (LineString(outline.exterior.coords),), (("hall", outline),), (), (), {}
        )
    )


def corridor_floorplan(length: float = 10.0, width: float = 3.0) -> Floorplan:
    outline = box(0, 0, length, width)
    return Floorplan.from_geometry(
        FloorGeometry(
            outline, (LineString(outline.exterior.coords),), (("corridor", outline),), (), (), {}
        )
    )


def _steps(dtheta: np.ndarray) -> pd.DataFrame:
    n = dtheta.size
    return pd.DataFrame(
        {
            "step": np.arange(n, dtype=np.int64) * 2,  # step ids are not rows
            "t_ms": np.arange(n, dtype=np.int64) * 550 + 10_000,
            "dtheta_rad": np.asarray(dtheta, np.float64),
        }
    )


def room_walk() -> pd.DataFrame:
    """Corridor -> door at x in [4, 5] -> north into the left room -> east, twice over."""
    d = np.r_[0.0, [0.0] * 4, math.pi / 2, [0.0] * 6, -math.pi / 2, [0.0] * 5]
    noise = np.random.default_rng(11).normal(0.0, math.radians(1.0), d.size)
    noise[0] = 0.0
    return _steps(d + noise)


def loop_walk(laps: int = 2, side: int = 8) -> tuple[pd.DataFrame, pd.DataFrame, np.ndarray]:
    """A square loop with a heading drift; (steps, closures, true heading per row)."""
    rng = np.random.default_rng(5)
    true = [0.0]
    for _ in range(laps):
        for _k in range(4):
            true += [0.0] * (side - 1) + [math.pi / 2]
    true = np.array(true)
    meas = true + math.radians(0.4) + rng.normal(0, math.radians(0.3), true.size)
    meas[0] = 0.0
    steps = _steps(meas)
    per_lap = 4 * side
    later = np.arange(per_lap, true.size)
    clos = pd.DataFrame(
        {
            "step": steps["step"].to_numpy()[later],
            "partner_step": steps["step"].to_numpy()[later - per_lap],
        }
    )
    return steps, clos, np.cumsum(true)


def _digest(named_arrays) -> str:
    h = hashlib.blake2b(digest_size=20)
    for name, a in named_arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def history_digest(hist) -> str:
    """BLAKE2b of the exact bytes (and dtypes) of a `ParticleHistory`'s arrays."""
    return _digest(
        (name, getattr(hist, name))
        for name in ("x", "y", "theta", "w", "parent", "offsets", "recovered", "n_drawn", "dtheta")
    )


def table_digest(df: pd.DataFrame) -> pd.DataFrame:
    """A large table as a one-row table: its row count and the BLAKE2b of its columns."""
    return pd.DataFrame(
        {"rows": [len(df)], "blake2b": [_digest((c, df[c].to_numpy()) for c in df.columns)]}
    )


def _pf1_runs() -> dict[str, tuple[dict[str, pd.DataFrame], str]]:
    from pfsurvey.filters.specs import smoother_params
    from pfsurvey.filters.tables import baselines_table, cloud_table
    from pfsurvey.tasks.pf1 import run_pf1

    fp = rooms_floorplan()
    out = {}
    steps, cfg, r = pf1_compass_run()
    base = baselines_table(
        steps,
        r.history,
        ["none", "pruning", "fl", "ffbsi", "ffbsm"],
        fp,
        smoother_params(replace(cfg, ffbsm_max_particles=300)),
        np.random.default_rng(9),
        "pf1",
    )
    out["pf1_compass"] = (
        {
            "pf1": r.table,
            "cloud": table_digest(cloud_table(r.history, 4, steps["t_ms"].to_numpy())),
            "baselines": base,
        },
        history_digest(r.history),
    )
    # no start heading (uniform), FFBSi as the smoother, rng-derived smoother stream
    cfg = PF1Config(smoother="ffbsi", ffbsi_trajectories=50, parent_draw="multinomial")
    r = run_pf1(steps, fp, cfg, np.random.default_rng(27), x0=1.5, y0=1.5)
    out["pf1_uniform"] = ({"pf1": r.table}, history_digest(r.history))
    return out


def pf1_compass_run(history: str = "full"):
    """The ``pf1_compass`` scenario: PF1 on the rooms walk from a compass start (spread and
    uniform share) with the per-step compass factor. Returns the steps table, the
    `PF1Config` and `run_pf1`'s result."""
    from pfsurvey.tasks.pf1 import run_pf1

    steps = room_walk()
    cfg = PF1Config(compass_sigma_deg=25.0, init_uniform_share=0.1, parent_draw="multinomial")
    head = np.cumsum(steps["dtheta_rad"].to_numpy())
    compass = head + np.random.default_rng(3).normal(0, math.radians(8), head.size)
    compass[::5] = np.nan
    r = run_pf1(
        steps,
        rooms_floorplan(),
        cfg,
        np.random.default_rng(7),
        x0=1.5,
        y0=1.5,
        heading0=0.05,
        heading_sigma=math.radians(12.0),
        compass=compass,
        smoother_rng=np.random.default_rng(8),
        history=history,
    )
    return steps, cfg, r


#: the PF2 scenarios' particle counts and bins
PF2_SMALL = dict(bin_xy_m=1.0, bin_theta_deg=10.0, n_min=300, n_min_rule="fixed", n_max=600)


def pf2_loop_run(history: str = "full", **cfg_kw):
    """The ``pf2_loop`` scenario: PF2 with straight-line, closure and compass weights on the
    hall's loop walk (float32 storage); ``cfg_kw`` override `PF2Config` keys. Returns the
    steps table and `run_pf2`'s result."""
    from pfsurvey.tasks.pf2 import run_pf2

    steps, clos, head = loop_walk()
    straight = np.ones(len(steps), bool)
    straight[::8] = False  # the corners
    compass = head + np.random.default_rng(4).normal(0, math.radians(10), head.size)
    cfg = PF2Config(**{**PF2_SMALL, "resampling": "paper", **cfg_kw}, compass_sigma_deg=30.0)
    r = run_pf2(
        steps,
        hall_floorplan(),
        cfg,
        np.random.default_rng(1),
        straight=straight,
        closures=clos,
        x0=6.0,
        y0=6.0,
        heading0=0.0,
        heading_sigma=math.radians(10),
        compass=compass,
        history=history,
    )
    return steps, r


def _pf2_runs() -> dict[str, tuple[dict[str, pd.DataFrame], str]]:
    from pfsurvey.filters.tables import cloud_table

    out = {}
    steps, r = pf2_loop_run()
    out["pf2_loop"] = (
        {
            "pf2": r.table,
            "cloud": table_digest(cloud_table(r.history, 3, steps["t_ms"].to_numpy())),
        },
        history_digest(r.history),
    )
    r = pf2_recovery_run()
    assert r.history.recovered[1:].any(), "the corridor run must exercise depletion recovery"
    out["pf2_recovery"] = ({"pf2": r.table}, history_digest(r.history))
    # issue 25's scheme (recorded when it was added): carried weights, systematic refills
    steps, r = pf2_loop_run(resampling="lineage")
    out["pf2_loop_lineage"] = (
        {
            "pf2": r.table,
            "cloud": table_digest(cloud_table(r.history, 3, steps["t_ms"].to_numpy())),
        },
        history_digest(r.history),
    )
    r = pf2_recovery_run(resampling="lineage")
    assert r.history.recovered[1:].any(), "the corridor run must exercise depletion recovery"
    out["pf2_recovery_lineage"] = ({"pf2": r.table}, history_digest(r.history))
    return out


def pf2_recovery_run(history: str = "full", resampling: str = "paper"):
    """The ``pf2_recovery`` scenario: depletion at a corridor's end wall, recovered with the
    hook's (straight-line) weights. Returns `run_pf2`'s result."""
    from pfsurvey.tasks.pf2 import run_pf2

    cfg = PF2Config(**PF2_SMALL, sigma_l_frac=0.03, store_float32=False, resampling=resampling)
    return run_pf2(
        _steps(np.zeros(31)),
        corridor_floorplan(),
        cfg,
        np.random.default_rng(3),
        straight=np.ones(31, bool),
        x0=1.5,
        y0=1.5,
        heading0=0.0,
        history=history,
    )


def _filter_runs() -> dict[str, tuple[dict[str, pd.DataFrame], str]]:
    from pfsurvey.filters.pf import InitSpec, KLDParams, RecoverySpec, StepModel, run_filter
    from pfsurvey.filters.smoothers import SmootherParams, smooth

    out = {}
    kld = KLDParams(bin_xy_m=1.0, bin_theta_rad=math.radians(15), n_min=200, n_max=400)
    # a start off the floor: the unconstrained start disc
    h = run_filter(
        np.zeros(6),
        corridor_floorplan(),
        np.random.default_rng(6),
        init=InitSpec(-20.0, -20.0, 1.0, 0.0),
        kld=kld,
    )
    assert h.recovered[0]
    out["filter_off_floor"] = ({}, history_digest(h))
    # depletion at the end wall, recovery without a hook; FFBSm with systematic thinning
    h = run_filter(
        np.zeros(31),
        corridor_floorplan(),
        np.random.default_rng(4),
        init=InitSpec(1.5, 1.5, 0.5, 0.0, math.radians(2)),
        kld=kld,
        model=StepModel(0.75, 0.02, math.radians(0.5)),
        recovery=RecoverySpec(radius_m=3.0, noise_factor=3.0),
    )
    assert h.recovered[1:].any(), "the corridor run must exercise depletion recovery"
    tr = smooth("ffbsm", h, SmootherParams(ffbsm_max_particles=150), rng=np.random.default_rng(5))
    out["filter_recovery"] = (
        {
            "ffbsm": pd.DataFrame(
                {"x_m": tr.x, "y_m": tr.y, "heading_rad": tr.heading, "support": tr.support}
            )
        },
        history_digest(h),
    )
    return out


def reference_runs() -> dict[str, tuple[dict[str, pd.DataFrame], str]]:
    """Every scenario: name -> (tables, history digest)."""
    return {**_pf1_runs(), **_pf2_runs(), **_filter_runs()}


def flatten(runs) -> dict[str, np.ndarray]:
    """``{"run/table/column": array, "run/digest": str array}`` as stored in the recording."""
    flat: dict[str, np.ndarray] = {}
    for run, (tables, digest) in runs.items():
        flat[f"{run}/digest"] = np.array(digest)
        for tname, df in tables.items():
            flat[f"{run}/{tname}/#columns"] = np.array(list(df.columns))
            for col in df.columns:
                a = df[col].to_numpy()
                flat[f"{run}/{tname}/{col}"] = a.astype(str) if a.dtype == object else a
    return flat


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/filters/reference_runs.py --write")
    np.savez_compressed(
        RECORDING, **flatten(reference_runs()), **{VERSIONS_KEY: np.array(arithmetic_versions())}
    )
    print(f"wrote {RECORDING}")
