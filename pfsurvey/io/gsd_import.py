"""Import GetSensorData logs (`pfsurvey.io.gsd`) into a building directory.

One walk per log, its id the log file's stem; the building directory may exist already
(the walks are added; an existing floor's floorplan, georeference and north are used as
they are). Recording such logs: docs/recording.md; the command: docs/usage.md. Decisions
(issue 22):

* Floors. ``floor`` names the floor of every tap of a log (whatever its POSI floor value,
  which must then be one value throughout the log); ``floor_map`` (``"0=F0,-2=Fm2"``) maps
  POSI floor values to floor ids instead, and is what a log that changes floor needs.
* Floor changes. A log whose taps change floor is split into one walk per run of taps on
  one floor, ids ``<stem>_<k>_<floor>`` (k = 1, 2, ... in time order). Walk k ends at the
  pressure step between its last tap and the next floor's first tap (the largest change of
  the smoothed pressure in that interval); the step must reach ``floor_change_min_hpa``,
  else the log is refused, naming the two taps. A run shorter than `MIN_WALK_S` (nothing to
  survey) is skipped with a warning.
* Start. Each walk's sensor data begins at its first tap, which is its start position
  (walk.toml): before it the phone is often being handled (the IPIN 2023 logs wave it for
  tens of seconds), and after a floor change the position between the stairs and the first
  tap is unknown. The walk runs to the log's end (or to its floor-change cut).
* Taps. truth.parquet keeps every tap of the walk (t_ms on the sensor clock, x_m, y_m);
  checkins.parquet the ones ``checkins`` selects (`pfsurvey.io.checkins`), with the
  config's ``checkins.gsd_sigma_m``. Tap positions: POSI lat/lon through the floor's
  georeference, or (``tap_coords``) a CSV ``counter,x_m,y_m`` for logs whose POSI lines
  carry 0, 0. With ``no_floorplan`` and no georeference, the first tap of the first log is
  the origin, x east and y north (rotation 0), shared by every floor this import creates.
* North. A floor's ``north_deg`` is its georeference's true north (the magnetic
  declination, a few degrees in most places, is ignored: the compass fit's sigma floor
  covers it). A floor without a georeference (taps from ``tap_coords`` only) gets none.
* Building. The POSI building field must equal ``posi_building`` when given (the app
  numbers buildings 0, 1, ...), else the building id imported into (the one named, else
  the directory's, else the first log's POSI building value).
* Errors. Each log fails alone, naming its file (and line): the others are imported.
"""

from __future__ import annotations

import csv
import dataclasses
import logging
import os
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from shapely.geometry import Point, box

from pfsurvey.compute.executor import check_executor, map_jobs
from pfsurvey.config import CheckinsConfig, IngestConfig
from pfsurvey.errors import InputError
from pfsurvey.files import replace_dir
from pfsurvey.floorplan.geojson import read_floorplan, write_floorplan, write_geometry
from pfsurvey.io.building import (
    BuildingMeta,
    WalkMeta,
    read_building,
    walk_dir,
    write_building_toml,
    write_sensor,
    write_truth,
    write_walk_toml,
    write_wifi,
)
from pfsurvey.io.building import floor_dir as building_floor_dir
from pfsurvey.io.chains import Chain, apply_chains
from pfsurvey.io.checkins import CheckinMode, write_checkins
from pfsurvey.io.georef import Georef
from pfsurvey.io.gsd import GsdLog, describe, read_gsd
from pfsurvey.io.ilc import check_import_id

__all__ = [
    "GsdOptions",
    "GsdImportReport",
    "WalkPlan",
    "import_gsd",
    "parse_floor_map",
    "read_tap_coords",
    "pressure_cut",
    "plan_walks",
]

log = logging.getLogger("pfsurvey")

#: a floor run shorter than this (s) is not made a walk
MIN_WALK_S = 5.0


@dataclass(frozen=True)
class GsdOptions:
    """What `import_gsd` is told (the CLI's options).

    Attributes
    ----------
    floor : str or None
        Floor id of every tap (one of ``floor`` and ``floor_map`` is needed).
    floor_map : tuple of (POSI floor value, floor id)
    floorplan : Path or None
        GeoJSON floorplan (building contract) for the one new floor.
    no_floorplan : bool
        New floors get no walls: outline = the taps' bounding box + margin.
    georef : Georef or None
    tap_coords : Path or None
        CSV counter,x_m,y_m.
    checkins : CheckinMode
    building : str or None
    posi_building : str or None
        The POSI building field the logs must carry; default the building id.
    chain : bool
        Give each walk that the next log of the same device on the same floor continues
        within ``checkins.chain_gap_s`` an end check-in there (`pfsurvey.io.chains`).
    """

    floor: str | None = None
    floor_map: tuple[tuple[str, str], ...] = ()
    floorplan: Path | None = None
    no_floorplan: bool = False
    georef: Georef | None = None
    tap_coords: Path | None = None
    checkins: CheckinMode = CheckinMode("all")
    building: str | None = None
    posi_building: str | None = None
    chain: bool = True


@dataclass(frozen=True)
class GsdImportReport:
    """Result of `import_gsd`.

    Attributes
    ----------
    building : str
    floors : tuple of str
        Floors that received walks.
    imported : list of str
        Walk ids written.
    failed : list of (log file, error)
        Logs not imported, with a one-line error naming the file (and line).
    warnings : list of str
    clocks : list of (log file, offset_ms, mad_ms, p99_ms)
        The app -> sensor clock fit of each parsed log.
    n_skipped : dict
        Skipped record type -> lines, over all logs.
    n_bytes : int
    elapsed_s : float
    chains : list of Chain
        The chained walks given an end check-in (``GsdOptions.chain``).
    """

    building: str
    floors: tuple[str, ...] = ()
    imported: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    clocks: list[tuple[str, float, float, float]] = field(default_factory=list)
    n_skipped: dict[str, int] = field(default_factory=dict)
    n_bytes: int = 0
    elapsed_s: float = 0.0
    chains: list[Chain] = field(default_factory=list)


@dataclass(frozen=True)
class WalkPlan:
    """One walk cut from a log: its id, floor, time span and taps.

    Attributes
    ----------
    walk, floor : str
    t0_ms, t1_ms : int
        Sensor-clock span [t0, t1), ms; t0 is the first tap's time.
    taps : DataFrame
        The log's taps of this walk (`GsdLog.taps` rows) with x_m, y_m added.
    k, n : int
        This walk's number and the log's walk count (1, 1 when not split).
    """

    walk: str
    floor: str
    t0_ms: int
    t1_ms: int
    taps: pd.DataFrame
    k: int = 1
    n: int = 1


# --------------------------------------------------------------------------- options


def parse_floor_map(text: str, what: str = "--floor-map") -> tuple[tuple[str, str], ...]:
    """Parse ``VALUE=FLOOR[,VALUE=FLOOR ...]`` (POSI floor value -> floor id).

    Raises
    ------
    ValueError
        Naming ``what``, for an empty or malformed entry, a bad floor id or a value given twice.
    """
    out: dict[str, str] = {}
    for part in str(text).split(","):
        val, sep, fid = (p.strip() for p in part.partition("="))
        if not sep or not val or not fid:
            raise ValueError(f"{what}: expected VALUE=FLOOR[,VALUE=FLOOR ...], got {text!r}")
        if val in out:
            raise ValueError(f"{what}: POSI floor value {val!r} given twice")
        try:
            check_import_id(fid, "floor", what)
        except InputError as exc:
            raise ValueError(f"{what}: {exc.problem}") from None
        out[val] = fid
    return tuple(out.items())


def read_tap_coords(path: str | Path) -> dict[int, tuple[float, float]]:
    """Read a tap-coordinates CSV: header ``counter,x_m,y_m``, one tap a row (floor metres).

    Raises
    ------
    InputError
        Naming the file and line, for a missing column, a bad number or a counter twice.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, f"cannot read tap coordinates: {exc}") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise InputError(path, "empty file; expected a header counter,x_m,y_m")
    head = [h.strip() for h in rows[0]]
    need = ("counter", "x_m", "y_m")
    if not all(h in head for h in need):
        raise InputError(path, f"header {head} lacks {list(need)}", line=1)
    ix = [head.index(h) for h in need]
    out: dict[int, tuple[float, float]] = {}
    for ln, row in enumerate(rows[1:], 2):
        if not any(c.strip() for c in row):
            continue
        try:
            c, x, y = (row[i].strip() for i in ix)
            counter, xy = int(c), (float(x), float(y))
        except (IndexError, ValueError):
            raise InputError(
                path, f"expected counter,x_m,y_m numbers, got {row}", line=ln
            ) from None
        if not np.isfinite(xy).all():
            raise InputError(path, f"non-finite coordinate {row}", line=ln)
        if counter in out:
            raise InputError(path, f"counter {counter} given twice", line=ln)
        out[counter] = xy
    return out


# --------------------------------------------------------------------------- planning


def tap_floors(lg: GsdLog, opts: GsdOptions) -> np.ndarray:
    """Floor id of each tap of ``lg`` ((n,) object array).

    Raises
    ------
    InputError
        Naming the line: a POSI floor value not in ``floor_map``, or (with ``floor``) a
        change of the POSI floor value.
    """
    vals = lg.taps["floor"].to_numpy(dtype=object)
    lines = lg.taps["line"].to_numpy()
    if opts.floor_map:
        fmap = dict(opts.floor_map)
        for v, ln in zip(vals, lines):
            if v not in fmap:
                raise InputError(
                    lg.path,
                    f"POSI floor value {v!r} is not in --floor-map ({sorted(fmap)})",
                    line=int(ln),
                )
        return np.array([fmap[v] for v in vals], dtype=object)
    change = np.flatnonzero(vals[1:] != vals[:-1]) if len(vals) > 1 else np.zeros(0, int)
    if change.size:
        i = int(change[0]) + 1
        app = lg.taps["app_s"].to_numpy()
        raise InputError(
            lg.path,
            f"the POSI floor changes from {vals[i - 1]!r} (app time {app[i - 1]:.1f} s) to "
            f"{vals[i]!r} (app time {app[i]:.1f} s): give --floor-map VALUE=FLOOR,... to split "
            "the log into one walk per floor",
            line=int(lines[i]),
        )
    return np.array([opts.floor] * len(vals), dtype=object)


def tap_xy(
    lg: GsdLog,
    georef: dict[str, Georef],
    floors: np.ndarray,
    coords: dict[int, tuple[float, float]] | None,
    coords_path: Path | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Floor-frame positions (m, shapes (n,)) of the taps of ``lg``.

    Raises
    ------
    InputError
        A counter missing from the tap-coordinates CSV (naming the CSV and the log line),
        POSI lat/lon of 0, 0 without ``tap_coords``, or lat/lon on a floor with no
        georeference.
    """
    t = lg.taps
    n = len(t)
    if coords is not None:
        xy = np.zeros((n, 2))
        for i, (c, ln) in enumerate(zip(t["counter"], t["line"])):
            if int(c) not in coords:
                raise InputError(
                    coords_path or "--tap-coords",
                    f"no row for counter {int(c)} (POSI line {int(ln)} of {lg.path})",
                )
            xy[i] = coords[int(c)]
        return xy[:, 0], xy[:, 1]
    lat, lon = t["lat"].to_numpy(), t["lon"].to_numpy()
    zero = np.flatnonzero((lat == 0) & (lon == 0))
    if zero.size:
        raise InputError(
            lg.path,
            "POSI tap without coordinates (latitude and longitude 0, as the app writes "
            "unless they are filled in): give --tap-coords CSV (counter,x_m,y_m)",
            line=int(t["line"].iloc[int(zero[0])]),
        )
    x, y = np.zeros(n), np.zeros(n)
    for f in dict.fromkeys(floors):
        sel = floors == f
        if f not in georef:
            raise InputError(
                lg.path,
                f"POSI taps carry latitude/longitude but floor {f!r} has no georeference: "
                "give --georef LAT,LON,ROT_DEG (or --tap-coords)",
                line=int(t["line"].to_numpy()[sel][0]),
            )
        x[sel], y[sel] = georef[f].to_floor(lat[sel], lon[sel])
    return x, y


def pressure_cut(
    pressure: tuple[np.ndarray, np.ndarray] | None, t_a: int, t_b: int, min_hpa: float
) -> tuple[int | None, float]:
    """Where the floor changes between two taps: the pressure step in [t_a, t_b].

    Parameters
    ----------
    pressure : (t_ms (n,) int64, hPa (n,) float64) or None
    t_a, t_b : int
        Sensor-clock times of the last tap on one floor and the first on the next, ms.
    min_hpa : float
        Smallest change of level (hPa) accepted as a floor change.

    Returns
    -------
    t_cut : int or None
        Middle of the largest change of the smoothed pressure (over 4 s), ms; None when there
        is no pressure, too few samples, or the levels at the two ends differ by less than
        ``min_hpa``.
    dp : float
        The change of level between the two ends, hPa (nan without data).
    """
    if pressure is None:
        return None, float("nan")
    t, p = pressure
    sel = (t >= t_a) & (t <= t_b)
    if sel.sum() < 5:
        return None, float("nan")
    ts, ps = t[sel].astype(np.float64), p[sel]
    ps = pd.Series(ps).rolling(5, center=True, min_periods=1).median().to_numpy()
    end_s = min(2000.0, (t_b - t_a) / 4.0)
    dp = float(np.median(ps[ts >= t_b - end_s]) - np.median(ps[ts <= t_a + end_s]))
    if not abs(dp) >= min_hpa:
        return None, dp
    grid = np.arange(float(t_a), float(t_b) + 1.0, 250.0)
    half = min(2000.0, (t_b - t_a) / 4.0)
    change = np.interp(grid + half, ts, ps) - np.interp(grid - half, ts, ps)
    c = change * np.sign(dp)
    # the middle of the largest change (a sharp step plateaus over the window's width)
    return int(np.median(grid[c >= 0.9 * c.max()])), dp


def plan_walks(
    lg: GsdLog, floors: np.ndarray, x: np.ndarray, y: np.ndarray, min_hpa: float
) -> tuple[list[WalkPlan], list[str]]:
    """Cut a log into walks, one per run of taps on one floor.

    Returns
    -------
    plans : list of WalkPlan
    warnings : list of str

    Raises
    ------
    InputError
        No tap at all; a floor change without a pressure step (naming both taps); a tap
        outside the log's sensor time span.
    """
    taps = lg.taps.assign(x_m=x, y_m=y)
    if len(taps) == 0:
        raise InputError(lg.path, "no POSI record: the walk has no start position")
    t_acc = lg.accel[0]
    t = taps["t_ms"].to_numpy()
    for i in (int(np.argmin(t)), int(np.argmax(t))):
        if t[i] < t_acc[0] or t[i] > t_acc[-1]:
            raise InputError(
                lg.path,
                f"POSI tap at {t[i]} ms (sensor clock) is "
                f"{'before the walk starts' if t[i] < t_acc[0] else 'after the walk ends'}: "
                f"the sensors run from {int(t_acc[0])} to {int(t_acc[-1])} ms",
                line=int(taps["line"].iloc[i]),
            )
    stem = lg.path.stem
    change = np.flatnonzero(floors[1:] != floors[:-1]) + 1
    bounds = [0, *change.tolist(), len(taps)]
    cuts = [int(t_acc[0])]
    for i in change.tolist():
        ta, tb = int(t[i - 1]), int(t[i])
        cut, dp = pressure_cut(lg.pressure, ta, tb, min_hpa)
        if cut is None:
            app = taps["app_s"].to_numpy()
            raise InputError(
                lg.path,
                f"the floor changes from {floors[i - 1]} (tap at app time {app[i - 1]:.1f} s, "
                f"line {int(taps['line'].iloc[i - 1])}) to {floors[i]} (app time {app[i]:.1f} s) "
                f"but the pressure between them {'is not logged' if np.isnan(dp) else f'changes by {dp:+.2f} hPa'}"
                f" (a floor change needs at least {min_hpa} hPa): refusing to mix floors",
                line=int(taps["line"].iloc[i]),
            )
        cuts.append(cut)
    cuts.append(int(t_acc[-1]) + 1)
    n = len(bounds) - 1
    plans, warnings = [], []
    for k in range(n):
        seg = taps.iloc[bounds[k] : bounds[k + 1]].reset_index(drop=True)
        t0 = int(seg["t_ms"].iloc[0])
        t1 = cuts[k + 1]
        wid = stem if n == 1 else f"{stem}_{k + 1}_{floors[bounds[k]]}"
        if n > 1 and (t1 - t0) < MIN_WALK_S * 1000:
            warnings.append(
                f"{lg.path}: the {len(seg)} tap(s) on floor {floors[bounds[k]]} from line "
                f"{int(seg['line'].iloc[0])} span only {(t1 - t0) / 1000:.1f} s to the "
                f"{'end of the log' if k == n - 1 else 'next floor'}: no walk {wid}"
            )
            continue
        plans.append(WalkPlan(wid, str(floors[bounds[k]]), t0, t1, seg, k + 1, n))
    return plans, warnings


# --------------------------------------------------------------------------- writing


def _slice(tab: tuple[np.ndarray, np.ndarray] | None, t0: int, t1: int):
    if tab is None:
        return None
    t, v = tab
    sel = (t >= t0) & (t < t1)
    return (t[sel], v[sel]) if sel.any() else None


def write_walk(
    lg: GsdLog, plan: WalkPlan, wdir: Path, mode: CheckinMode, sigma_m: float
) -> WalkMeta:
    """Write one planned walk's tables and walk.toml into ``wdir``; return its meta."""
    acc = _slice(lg.accel, plan.t0_ms, plan.t1_ms)
    gyr = _slice(lg.gyro, plan.t0_ms, plan.t1_ms)
    if acc is None or gyr is None:
        raise InputError(lg.path, f"walk {plan.walk}: no ACCE or GYRO rows after its first tap")
    write_sensor(wdir / "accel.parquet", "accel", *acc)
    write_sensor(wdir / "gyro.parquet", "gyro", *gyr)
    for name, tab in (("mag", lg.mag), ("rotvec", lg.rotvec)):
        s = _slice(tab, plan.t0_ms, plan.t1_ms)
        if s is not None:
            write_sensor(wdir / f"{name}.parquet", name, *s)
    w = lg.wifi
    w = w[(w["scan_t_ms"] >= plan.t0_ms) & (w["scan_t_ms"] < plan.t1_ms)]
    if len(w):
        write_wifi(wdir / "wifi.parquet", w)
    taps = plan.taps
    write_truth(wdir / "truth.parquet", taps[["t_ms", "x_m", "y_m"]])
    sel = mode.select(len(taps))
    if sel.size:
        ck = taps.iloc[sel]
        write_checkins(
            wdir / "checkins.parquet",
            pd.DataFrame(
                {
                    "t_ms": ck["t_ms"].to_numpy(),
                    "x_m": ck["x_m"].to_numpy(),
                    "y_m": ck["y_m"].to_numpy(),
                    "sigma_m": np.full(sel.size, float(sigma_m)),
                    "source": ["tap"] * sel.size,
                }
            ),
        )
    extra = describe(lg)
    extra.update(
        first_t_ms=int(acc[0][0]),
        last_t_ms=int(max(acc[0][-1], gyr[0][-1])),
        n_taps=int(len(taps)),
        n_checkins=int(sel.size),
        checkins=str(mode),
        posi_floor=str(taps["floor"].iloc[0]),
        posi_building=str(taps["building"].iloc[0]),
    )
    if plan.n > 1:
        extra.update(part=plan.k, parts=plan.n)
    meta = WalkMeta(
        id=plan.walk,
        floor=plan.floor,
        start_x_m=float(taps["x_m"].iloc[0]),
        start_y_m=float(taps["y_m"].iloc[0]),
        truth_kind="waypoints",
        source="gsd",
        extra=extra,
    )
    write_walk_toml(wdir / "walk.toml", meta)
    return meta


def _stage_walk(lg: GsdLog, plan: WalkPlan, bdir: Path, mode: CheckinMode, sigma_m: float):
    target = walk_dir(bdir, plan.walk)
    staging = target.with_name(f".{plan.walk}.staging-{os.getpid()}")
    if staging.exists():
        shutil.rmtree(staging)
    try:
        write_walk(lg, plan, staging, mode, sigma_m)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return staging, target


@dataclass(frozen=True)
class _Parsed:
    path: Path
    log: GsdLog | None
    error: str | None
    input_error: bool = True


def _parse_job(job: tuple[Path, float, int]) -> _Parsed:
    path, share, warn_lines = job
    try:
        check_import_id(path.stem, "walk", path)
        return _Parsed(path, read_gsd(path, share, warn_lines), None)
    except InputError as exc:
        return _Parsed(path, None, str(exc))
    except Exception as exc:  # one broken log must never stop the others
        return _Parsed(path, None, f"{path}: {type(exc).__name__}: {exc}", False)


# --------------------------------------------------------------------------- import


def import_gsd(
    logs: Sequence[str | Path],
    bdir: str | Path,
    opts: GsdOptions,
    cfg: IngestConfig | None = None,
    checkins_cfg: CheckinsConfig | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    address: str | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> GsdImportReport:
    """Import GetSensorData logs into the building directory ``bdir``.

    Writes ``walks/<walk>/`` (accel, gyro, [mag], [rotvec], [wifi], truth, [checkins]
    Parquet and walk.toml), new floors' ``floorplan.geojson`` and ``building.toml`` (merged
    with the one in ``bdir``). See the module docstring for the decisions.

    Parameters
    ----------
    logs : sequence of path
        GetSensorData ``.txt`` logs; each walk id is the file's stem.
    bdir : path
        Building directory (created if missing).
    opts : GsdOptions
    cfg : IngestConfig, optional
        Bad-line budget, no-floorplan margin, tap tolerance, floor-change pressure.
    checkins_cfg : CheckinsConfig, optional
        The check-ins' sigma_m (``gsd_sigma_m``).
    scheduler, workers, address
        Where the logs are parsed (`pfsurvey.compute.executor.map_jobs`).
    progress : callable(done, total, log file), optional

    Returns
    -------
    GsdImportReport
        Per-log failures are in ``failed``; nothing else of the import is affected.

    Raises
    ------
    InputError
        For what stops the whole import, before any walk is written: bad options (no floor,
        a new floor with neither floorplan nor ``no_floorplan``, a floorplan for several
        new floors, a georeference other than an existing floor's), an unreadable
        ``building.toml``, floorplan or tap-coordinates CSV, or a building id other than
        the directory's.
    ValueError
        For bad scheduler options.
    """
    t_start = time.perf_counter()
    cfg = cfg or IngestConfig()
    sigma = (checkins_cfg or CheckinsConfig()).gsd_sigma_m
    bdir = Path(bdir)
    check_executor(scheduler, workers, address)
    if (opts.floor is None) == (not opts.floor_map):
        raise InputError(bdir, "give one of --floor F and --floor-map VALUE=FLOOR,...")
    if opts.floor is not None:
        check_import_id(opts.floor, "floor", "--floor")
    if opts.floorplan is not None and opts.no_floorplan:
        raise InputError(opts.floorplan, "--floorplan and --no-floorplan exclude each other")
    btoml = bdir / "building.toml"
    existing = read_building(bdir) if btoml.exists() else None
    if opts.building is not None:
        check_import_id(opts.building, "building", "--building")
        if existing is not None and existing.id != opts.building:
            raise InputError(
                btoml,
                f"holds building {existing.id!r}; cannot import into it as building "
                f"{opts.building!r} (use another directory or that id)",
            )
    coords = read_tap_coords(opts.tap_coords) if opts.tap_coords is not None else None
    fp_geom = read_floorplan(opts.floorplan) if opts.floorplan is not None else None
    paths = [Path(p) for p in logs]
    failed: dict[Path, str] = {}
    warnings: list[str] = []

    def warn(msg: str) -> None:
        log.warning(msg)
        warnings.append(msg)

    done = [0]

    def _done(_i: int, res: _Parsed) -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], len(paths), res.path.name)

    stems = [p.stem for p in paths]
    dup = {s for s in stems if stems.count(s) > 1}
    jobs = [(p, cfg.max_bad_line_share, cfg.warn_lines) for p in paths if p.stem not in dup]
    for p in paths:
        if p.stem in dup:
            failed[p] = str(InputError(p, f"another log given has the same walk id {p.stem!r}"))
    order = sorted(range(len(jobs)), key=lambda i: -_size(jobs[i][0]))
    parsed = map_jobs(
        _parse_job, jobs, scheduler, workers, address, order=order, on_result=_done, warn=warn
    )
    logs_ok: list[GsdLog] = []
    for res in parsed:
        if res.log is None:
            failed[res.path] = res.error or "failed"
        else:
            logs_ok.append(res.log)
            for w in res.log.warnings:
                warn(w)

    bid = opts.building or (existing.id if existing else None) or _default_building(logs_ok)
    # floors of the taps, per log
    floors_of: dict[Path, np.ndarray] = {}
    for lg in logs_ok:
        try:
            _check_building(lg, bid, opts.posi_building)
            floors_of[lg.path] = tap_floors(lg, opts)
        except InputError as exc:
            failed[lg.path] = str(exc)
    logs_ok = [lg for lg in logs_ok if lg.path in floors_of]
    old_floors = set(existing.floors) if existing else set()
    new_floors = list(
        dict.fromkeys(f for lg in logs_ok for f in floors_of[lg.path] if f not in old_floors)
    )
    touched = list(dict.fromkeys(f for lg in logs_ok for f in floors_of[lg.path]))
    georef = _georefs(existing, touched, new_floors, opts, logs_ok, coords is not None)
    if new_floors and fp_geom is None and not opts.no_floorplan:
        raise InputError(
            bdir,
            f"floor(s) {new_floors} are new: give --floorplan FILE or --no-floorplan",
        )
    if fp_geom is not None and not new_floors and touched:
        warn(f"{opts.floorplan}: floor(s) {touched} exist already and are used as they are")
    if fp_geom is not None and len(new_floors) > 1:
        raise InputError(
            opts.floorplan or bdir,
            f"--floorplan is one floor's plan but {new_floors} are new: import them one "
            "floor at a time, or with --no-floorplan",
        )
    # tap positions and walk plans, per log
    plans_of: dict[Path, list[WalkPlan]] = {}
    for lg in logs_ok:
        try:
            x, y = tap_xy(lg, georef, floors_of[lg.path], coords, opts.tap_coords)
            plans, w = plan_walks(lg, floors_of[lg.path], x, y, cfg.floor_change_min_hpa)
            for m in w:
                warn(m)
            plans_of[lg.path] = plans
        except InputError as exc:
            failed[lg.path] = str(exc)
    # new floors' plans
    walkable = {}
    for f in (f for f in touched if f in old_floors):
        fp = building_floor_dir(bdir, f) / "floorplan.geojson"
        walkable[f] = read_floorplan(fp).walkable
    for f in new_floors:
        taps = [wp.taps for ps in plans_of.values() for wp in ps if wp.floor == f]
        if not taps:
            continue
        fp_path = building_floor_dir(bdir, f) / "floorplan.geojson"
        if fp_geom is not None:
            props = {**fp_geom.properties, "floor": f}
            props.setdefault("source", "gsd")
            write_geometry(fp_path, fp_geom, props)
            walkable[f] = fp_geom.walkable
        else:
            walkable[f] = _no_floorplan(fp_path, f, pd.concat(taps), cfg.no_floorplan_margin_m)
    # check and write, per log (all of a log's walks or none)
    imported: list[tuple[str, str]] = []
    for lg in logs_ok:
        if lg.path not in plans_of:
            continue
        walk_plans = plans_of[lg.path]
        staged = []
        try:
            for wp in walk_plans:
                _check_inside(lg, wp, walkable[wp.floor], cfg.tap_tolerance_m)
            for wp in walk_plans:
                staged.append(_stage_walk(lg, wp, bdir, opts.checkins, sigma))
            for staging, target in staged:
                replace_dir(staging, target)
            imported += [(wp.walk, wp.floor) for wp in walk_plans]
        except InputError as exc:
            failed[lg.path] = str(exc)
        except Exception as exc:
            failed[lg.path] = f"{lg.path}: {type(exc).__name__}: {exc}"
        finally:
            for staging, _ in staged:
                if staging.exists():
                    shutil.rmtree(staging, ignore_errors=True)
    for p, err in failed.items():
        log.error("log %s failed: %s", p.name, err)
    floors_used = list(dict.fromkeys(f for _, f in imported))
    _write_building(bdir, existing, bid, imported, floors_used, georef)
    ccfg = checkins_cfg or CheckinsConfig()
    chains = [
        c
        for f in (floors_used if opts.chain else [])
        for c in apply_chains(bdir, f, ccfg.chain_gap_s, ccfg.chain_sigma_m)
    ]
    skipped: dict[str, int] = {}
    for lg in logs_ok:
        for k, v in lg.n_skipped.items():
            skipped[k] = skipped.get(k, 0) + v
    return GsdImportReport(
        building=bid,
        floors=tuple(floors_used),
        imported=[w for w, _ in imported],
        failed=[(str(p), e) for p, e in failed.items()],
        warnings=warnings,
        clocks=[
            (lg.path.name, lg.clock.offset_ms, lg.clock.mad_ms, lg.clock.p99_ms) for lg in logs_ok
        ],
        n_skipped=skipped,
        n_bytes=sum(_size(p) for p in paths),
        elapsed_s=time.perf_counter() - t_start,
        chains=chains,
    )


def _size(p: Path) -> int:
    try:
        return p.stat().st_size
    except OSError:
        return 0


def _default_building(logs: list[GsdLog]) -> str:
    for lg in logs:
        for b in lg.taps["building"]:
            try:
                return check_import_id(str(b), "building", lg.path)
            except InputError:
                break
    return "gsd"


def _check_building(lg: GsdLog, bid: str, posi_building: str | None) -> None:
    """Refuse a log whose POSI building field is not ``posi_building`` (default ``bid``)."""
    want = bid if posi_building is None else posi_building
    b = lg.taps["building"].to_numpy(dtype=object)
    bad = np.flatnonzero((b != "") & (b != want))
    if bad.size:
        i = int(bad[0])
        named = f"--posi-building {want!r}" if posi_building is not None else f"building {bid!r}"
        raise InputError(
            lg.path,
            f"POSI building {b[i]!r} is not the one named ({named}): a log from another "
            "building (give --posi-building VALUE if the app's building number stands for "
            "this building)",
            line=int(lg.taps["line"].iloc[i]),
        )


def _georefs(
    existing: BuildingMeta | None,
    touched: list[str],
    new_floors: list[str],
    opts: GsdOptions,
    logs: list[GsdLog],
    have_coords: bool,
) -> dict[str, Georef]:
    """The georeference of every floor the taps land on (existing ones are kept).

    A new floor gets ``--georef``, else an existing floor's (one building frame), else,
    with ``no_floorplan`` and lat/lon taps, the first tap as the origin (x east, y north).
    """
    geo = dict(existing.georef) if existing else {}
    if opts.georef is not None:
        for f in touched:
            if f in geo and geo[f] != opts.georef:
                raise InputError(
                    (existing.root if existing and existing.root else Path(".")) / "building.toml",
                    f"floor {f!r} already has the georeference {geo[f].to_table()}; it is "
                    f"used as it is (drop --georef, or give that one)",
                )
    shared = opts.georef or (next(iter(geo.values())) if geo else None)
    if shared is None and opts.no_floorplan and not have_coords:
        for lg in logs:
            t = lg.taps[(lg.taps["lat"] != 0) | (lg.taps["lon"] != 0)]
            if len(t):
                shared = Georef(float(t["lat"].iloc[0]), float(t["lon"].iloc[0]), 0.0)
                break
    if shared is not None:
        for f in touched:
            geo.setdefault(f, shared)
    return geo


def _no_floorplan(fp_path: Path, floor: str, taps: pd.DataFrame, margin: float):
    """Write a wall-less floor: the taps' bounding box grown by ``margin`` (m)."""
    x, y = taps["x_m"].to_numpy(), taps["y_m"].to_numpy()
    outline = box(x.min() - margin, y.min() - margin, x.max() + margin, y.max() + margin)
    b = outline.bounds
    write_floorplan(
        fp_path,
        outline,
        [],
        properties={
            "floor": floor,
            "source": "gsd-no-floorplan",
            "width_m": round(b[2] - b[0], 6),
            "height_m": round(b[3] - b[1], 6),
        },
    )
    return outline


def _check_inside(lg: GsdLog, plan: WalkPlan, walkable, tol: float) -> None:
    for x, y, ln in zip(plan.taps["x_m"], plan.taps["y_m"], plan.taps["line"]):
        d = walkable.distance(Point(float(x), float(y)))
        if d > tol:
            raise InputError(
                lg.path,
                f"POSI tap at ({x:.2f}, {y:.2f}) m is {d:.1f} m outside floor {plan.floor}'s "
                f"walkable area (tolerance {tol} m)",
                line=int(ln),
            )


def _write_building(
    bdir: Path,
    existing: BuildingMeta | None,
    bid: str,
    imported: list[tuple[str, str]],
    floors_used: list[str],
    georef: dict[str, Georef],
) -> None:
    if existing is None and not imported:
        return
    floors = list(existing.floors) if existing else []
    floors += [f for f in floors_used if f not in floors]
    done = {w for w, _ in imported}
    walks = [(w, f) for w, f in (existing.walks if existing else ()) if w not in done]
    walks += imported
    north = dict(existing.north_deg) if existing else {}
    geo = dict(existing.georef) if existing else {}
    for f in floors_used:
        if f not in geo and f in georef:
            geo[f] = georef[f]
        if f not in north and f in geo:
            north[f] = round(geo[f].true_north_deg, 6)
    base = existing or BuildingMeta(id=bid, floors=(), walks=())
    write_building_toml(
        bdir,
        dataclasses.replace(
            base,
            floors=tuple(floors),
            walks=tuple(walks),
            north_deg=tuple(north.items()),
            georef=tuple(geo.items()),
        ),
    )
