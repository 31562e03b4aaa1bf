"""Stages ``gpmap`` and ``gpmap_ref``: a floor's GP signal map, from the survey or a reference.

``gpmap`` (scope floor) fits the map from the ``survey_points`` of every walk of the floor
(failed or WiFi-less walks are left out, and so are walks whose ``quality`` verdict
``gpmap.exclude_quality`` lists, by default "lost": each is named in the notes
``excluded_walks`` and in a warning) on the grid of walkable lattice points within
``gpmap.max_dist_from_path_m`` of the walks' paths. ``gpmap_ref`` (scope floor) fits the
same kind of map from reference data, chosen by ``gpmap.reference``:

- ``"manual"``: the floor's ``reference.parquet`` (a manual grid survey: ``point, x_m, y_m,
  bssid, rssi_dbm`` and optional ``scan, t_ms, freq_mhz``; each (point, scan) is one scan);
- ``"truth"``: the walks' WiFi readings labelled by their truth trajectories (ILC20
  waypoints interpolated in time), from ingest's ``wifi`` and ``truth`` tables;
- ``"auto"`` (default): the manual survey when the floor has one, else truth.

Both write the main table (``x_m, y_m, bssid, mean_dbm, var_db2``; see
`pfsurvey.maps.build`) and a parameter table (``gpmap_params`` / ``gpmap_ref_params``);
``gpmap_ref`` also writes ``ref_readings``, the labelled readings it used (test points).
A floor without data is skipped, not failed.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pfsurvey.config import GPMapConfig
from pfsurvey.errors import InputError, StageSkipped
from pfsurvey.io.building import read_table
from pfsurvey.maps.survey import label_readings
from pfsurvey.pipeline.context import StageContext
from pfsurvey.pipeline.registry import MAPS, Figure, Role, Table, stage

__all__ = [
    "gpmap",
    "gpmap_ref",
    "excluded_walks",
    "manual_readings",
    "truth_readings",
    "floor_walkable",
    "empty_map_reason",
    "STAGE_VERSION",
]

STAGE_VERSION = 3  # 3: an empty map notes why (empty_reason), which the report shows
N_STRONGEST = 6  # access points drawn in the report's "strongest APs" figure
#: the columns of a map table (the survey's and the reference's) and of its GP parameters
MAP_COLUMNS = ("x_m", "y_m", "bssid", "mean_dbm", "var_db2")
PARAMS_COLUMNS = ("bssid", "n_heard", "length_scale_m", "signal_std_db", "noise_std_db")


def floor_walkable(ctx: StageContext):
    """The floor's walkable polygon (shapely), from the floorplan model or the GeoJSON."""
    try:
        return ctx.floorplan().walkable
    except ImportError:  # the floorplan model is optional for this stage
        from pfsurvey.floorplan.geojson import read_floorplan

        return read_floorplan(ctx.floor_dir / "floorplan.geojson").walkable


def _run(
    ctx: StageContext,
    cfg: GPMapConfig,
    readings: pd.DataFrame,
    paths: list[np.ndarray],
    points: np.ndarray | None,
    name: str,
) -> dict[str, pd.DataFrame]:
    from pfsurvey.maps.build import (
        make_map,
    )  # lazy: the GP stack (scipy.optimize) is slow to import
    from pfsurvey.maps.grid import map_grid

    grid = map_grid(floor_walkable(ctx), paths, cfg.grid_m, cfg.max_dist_from_path_m, points)
    m, params, info = make_map(readings, grid, cfg, ctx.rng(cfg.seed, name))
    m.attrs["grid_m"] = float(cfg.grid_m)  # the lattice spacing, into the table's frame metadata
    for k, v in info.items():
        ctx.note(k, v)
    if not len(params):
        why = empty_map_reason(readings, cfg.min_points, name)
        ctx.note("empty_reason", why)
        ctx.warn(why)
    elif cfg.fit_hyper:
        for g, row in params.groupby("group").first().iterrows():
            ctx.note(
                f"hyper_{g}",
                {
                    "length_scale_m": row.length_scale_m,
                    "signal_std_db": row.signal_std_db,
                    "noise_std_db": row.noise_std_db,
                },
            )
    return {name: m, f"{name}_params": params}


def empty_map_reason(readings: pd.DataFrame, min_points: int, name: str = "gpmap") -> str:
    """Why a floor's map came out empty, naming ``gpmap.min_points`` and what to do.

    Parameters
    ----------
    readings : DataFrame
        The labelled readings the map was fitted from (``bssid`` column; ``walk`` optional).
    min_points : int
        ``gpmap.min_points``: an access point is mapped when heard at this many readings.
    name : str
        The map's stage (``gpmap`` or ``gpmap_ref``), for the sentence.

    Returns
    -------
    str
        One sentence: the threshold, the most-heard access point's count, and the fix
        (``--set gpmap.min_points=N`` with that count, or survey more of the floor).
    """
    counts = readings["bssid"].astype(str).value_counts() if len(readings) else pd.Series()
    n_walks = readings["walk"].nunique() if "walk" in readings and len(readings) else None
    heard = (
        f"the most heard of its {len(counts)} access points, {counts.index[0]}, at "
        f"{int(counts.iloc[0])}"
        if len(counts)
        else "no WiFi reading at all"
    )
    src = f"{len(readings)} readings" + (f" from {n_walks} walks" if n_walks else "")
    fix = (
        f"lower it (--set gpmap.min_points={int(counts.iloc[0])}) or survey more of the floor"
        if len(counts) and int(counts.iloc[0]) >= 2
        else "survey more of the floor"
    )
    what = "map" if name == "gpmap" else "reference map"
    return (
        f"no {what}: no access point was heard at gpmap.min_points = {min_points} or more "
        f"points ({heard}; {src}); {fix}. A floor without a map has no fingerprints."
    )


def excluded_walks(ctx: StageContext, exclude: str) -> dict[str, str]:
    """Walk -> verdict for the walks whose ``quality`` verdict is in ``exclude`` (a
    comma-separated list, e.g. ``"lost"``)."""
    bad = {v.strip() for v in str(exclude).split(",") if v.strip()}
    out: dict[str, str] = {}
    for r in ctx.refs("quality") if bad else ():
        if r.walk is None:
            raise ValueError(f"quality artefact {r.path} has no walk (quality is walk-scope)")
        q = read_table(r.table_path("quality"))
        if len(q) and str(q["verdict"].iloc[0]) in bad:
            out[r.walk] = str(q["verdict"].iloc[0])
    return out


@stage(
    "gpmap",
    version=STAGE_VERSION,
    scope="floor",
    inputs=("survey_points", "?quality"),
    config="gpmap",
    publish=MAPS,
    extra={"command": ("gpmap", "survey")},
    outputs=(
        Table(
            "gpmap",
            Role.MAP,
            MAP_COLUMNS,
            doc="one access point's predicted RSS at one grid point",
        ),
        Table(
            "gpmap_params",
            None,
            PARAMS_COLUMNS,
            doc="one access point's fitted GP hyperparameters",
        ),
    ),
    figures=(
        Figure(
            "confidence",
            "pfsurvey.report.figures_floor:floor_confidence",
            title="Map confidence: walk here next",
            caption="GP posterior standard deviation at each grid point, the "
            "median over the floor's access points: red where the maps know least. "
            "Numbered: the least certain spots, at least 15 m apart.",
            tables={"map": "gpmap"},
            anchor="next",
            nav="walk here next",
            html="pfsurvey.report.stage_figures:confidence_html",
        ),
        Figure(
            "aps",
            "pfsurvey.report.figures_floor:floor_aps",
            title="Strongest access points",
            caption=f"GP mean maps of the {N_STRONGEST} access points with the "
            "strongest predicted signal, on one colour scale.",
            tables={"map": "gpmap"},
            nav="strongest APs",
            params={"k": N_STRONGEST},
        ),
    ),
)
def gpmap(ctx: StageContext, cfg: GPMapConfig) -> dict[str, pd.DataFrame]:
    """The floor's map from its walks' survey points (walks judged lost left out)."""
    left_out = excluded_walks(ctx, cfg.exclude_quality)
    for w, v in sorted(left_out.items()):
        ctx.warn(
            f"walk {w} left out of the map: its quality verdict is {v!r} (gpmap.exclude_quality)"
        )
    ctx.note("excluded_walks", sorted(left_out))
    refs = [r for r in ctx.refs("survey_points") if r.walk not in left_out]
    if not refs:
        raise StageSkipped(
            "no walk of this floor has survey points"
            + (" (all left out by quality)" if left_out else "")
        )
    readings, paths = [], []
    for r in refs:
        sp = read_table(r.table_path("survey_points"))
        readings.append(sp.assign(walk=r.walk) if "walk" not in sp else sp)
        pp = r.table_path("path")
        path = read_table(pp) if pp.exists() else sp.sort_values("t_ms")
        paths.append(path[["x_m", "y_m"]].to_numpy(float))
    ctx.note("walks", sorted(r.walk for r in refs))
    return _run(ctx, cfg, pd.concat(readings, ignore_index=True), paths, None, "gpmap")


def manual_readings(ref: pd.DataFrame, path: str = "reference.parquet") -> pd.DataFrame:
    """A manual grid survey as labelled readings (one scan per point and ``scan``)."""
    missing = {"point", "x_m", "y_m", "bssid", "rssi_dbm"} - set(ref.columns)
    if missing:
        raise InputError(path, f"missing columns {sorted(missing)}")
    scan = ref["scan"] if "scan" in ref else pd.Series(0, index=ref.index)
    key = pd.MultiIndex.from_arrays([ref["point"].to_numpy(), scan.to_numpy()])
    codes, _ = pd.factorize(key, sort=True)
    t = codes.astype(np.int64) * 10_000  # synthetic scan clock, one scan per 10 s
    x, y = ref["x_m"].to_numpy(float), ref["y_m"].to_numpy(float)
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise InputError(path, "non-finite x_m / y_m")
    return pd.DataFrame(
        {
            "walk": "reference",
            "t_ms": t,
            "bssid": ref["bssid"].astype(str).to_numpy(),
            "rssi_dbm": ref["rssi_dbm"].to_numpy(float),
            "x_m": x,
            "y_m": y,
            "scan_t_ms": t,
            "scan_x_m": x,
            "scan_y_m": y,
            "freq_mhz": ref["freq_mhz"].to_numpy(float) if "freq_mhz" in ref else np.nan,
            "point": ref["point"].to_numpy(),
        }
    )


def truth_readings(ctx: StageContext, max_age_ms: int) -> tuple[pd.DataFrame, list[np.ndarray]]:
    """The floor's walks' WiFi readings labelled on their truth trajectories."""
    readings, paths = [], []
    for r in ctx.refs("ingest"):
        tp, wp = r.table_path("truth"), r.table_path("wifi")
        if not (tp.exists() and wp.exists()):
            continue
        truth = read_table(tp).sort_values("t_ms", kind="stable")
        lab = label_readings(read_table(wp), truth, max_age_ms)
        if len(lab):
            readings.append(lab.assign(walk=r.walk))
            paths.append(truth[["x_m", "y_m"]].to_numpy(float))
    return (pd.concat(readings, ignore_index=True) if readings else pd.DataFrame()), paths


@stage(
    "gpmap_ref",
    version=STAGE_VERSION,
    scope="floor",
    inputs=("ingest",),
    config="gpmap",
    extra={"command": ("gpmap", "reference")},
    outputs=(
        Table(
            "gpmap_ref",
            Role.REFERENCE_MAP,
            MAP_COLUMNS,
            doc="one access point's reference RSS at one grid point",
        ),
        Table(
            "gpmap_ref_params",
            None,
            PARAMS_COLUMNS,
            doc="one access point's fitted GP hyperparameters",
        ),
        Table(
            "ref_readings",
            None,
            ("walk", "t_ms", "bssid", "rssi_dbm", "x_m", "y_m"),
            doc="a reference reading at its true position",
        ),
    ),
)
def gpmap_ref(ctx: StageContext, cfg: GPMapConfig) -> dict[str, pd.DataFrame]:
    """The floor's reference map: manual survey or truth-labelled walks (``gpmap.reference``)."""
    if cfg.reference not in ("auto", "manual", "truth"):
        raise ValueError(f"gpmap.reference must be auto, manual or truth, got {cfg.reference!r}")
    ref_path = ctx.floor_dir / "reference.parquet"
    use_manual = cfg.reference == "manual" or (cfg.reference == "auto" and ref_path.exists())
    if use_manual:
        if not ref_path.exists():
            raise StageSkipped(f"{ref_path}: no manual reference survey")
        readings = manual_readings(read_table(ref_path), str(ref_path))
        points = readings[["x_m", "y_m"]].drop_duplicates().to_numpy(float)
        paths: list[np.ndarray] = []
        ctx.note("reference", "manual")
    else:
        readings, paths = truth_readings(ctx, cfg.ref_max_age_ms)
        points = None
        if not len(readings):
            raise StageSkipped("no manual reference survey and no walk with truth and WiFi")
        ctx.note("reference", "truth")
        ctx.note("walks", sorted(readings["walk"].unique().tolist()))
    out = _run(ctx, cfg, readings, paths, points, "gpmap_ref")
    out["ref_readings"] = readings
    return out
