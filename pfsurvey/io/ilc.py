"""Import Indoor Location Competition 2.0 (ILC20) walks into a building directory.

An ILC20 floor directory holds ``geojson_map.json`` (lon/lat), ``floor_info.json`` and
``path_data_files/<walk>.txt``. The floor goes through `pfsurvey.io.ilc_floor`, each trace
file through `pfsurvey.io.ilc_trace` (parsing and validation, the decisions of issue 2);
this module orchestrates: one job per walk on the executor `run` uses
(`pfsurvey.compute.executor.map_jobs`: ``sync``, ``threads``, ``processes`` or
``distributed``), each walk written to a staging directory and swapped into place whole.
The first waypoint is the walk's start (``walk.toml``); all go to ``truth.parquet``
(``truth_kind = "waypoints"``). ``checkins`` (`pfsurvey.io.checkins.CheckinMode`, default
``start``: none, so that the ILC20 benchmark figures stay comparable) chooses the
waypoints written to ``checkins.parquet`` as taps; ``chain=True`` adds the chained walks'
end check-ins (`pfsurvey.io.chains.apply_chains`) after the floor is imported.
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import os
import shutil
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from shapely.geometry import Point

from pfsurvey.compute.executor import check_executor, map_jobs
from pfsurvey.config import CheckinsConfig, IngestConfig
from pfsurvey.errors import InputError
from pfsurvey.files import replace_dir
from pfsurvey.floorplan.geojson import read_floorplan, write_geometry
from pfsurvey.io.building import (
    BuildingMeta,
    WalkMeta,
    read_building,
    validate_id,
    walk_dir,
    write_building_toml,
    write_sensor,
    write_truth,
    write_walk_toml,
    write_wifi,
)
from pfsurvey.io.building import floor_dir as building_floor_dir
from pfsurvey.io.chains import Chain, apply_chains
from pfsurvey.io.checkins import CHECKINS_FILE, CheckinMode, parse_checkin_mode, write_checkins
from pfsurvey.io.georef import Georef
from pfsurvey.io.ilc_floor import read_ilc_floor

# the parser's names, importable from here as before the split (tests/io pins the two
# tokenisers under their old private names)
from pfsurvey.io.ilc_records import KEPT_TYPES
from pfsurvey.io.ilc_records import records_fast as _records_fast  # noqa: F401
from pfsurvey.io.ilc_records import records_slow as _records_slow  # noqa: F401
from pfsurvey.io.ilc_trace import IlcTrace, parse_trace, read_trace

__all__ = [
    "IlcTrace",
    "ImportReport",
    "KEPT_TYPES",
    "ILC_NORTH_DEG",
    "parse_trace",
    "import_ilc",
    "list_traces",
    "check_import_id",
]

log = logging.getLogger("pfsurvey")

#: magnetic north in the ILC20 floor frame (x east, y north), deg counter-clockwise from +x
ILC_NORTH_DEG = 90.0


@dataclass(frozen=True)
class ImportReport:
    """Result of `import_ilc`.

    Attributes
    ----------
    building, floor : str
        Ids written to the building directory.
    imported : list of str
        Walk ids written (in file order).
    failed : list of (walk, error)
        Walks that could not be imported, with a one-line error naming the file (and line).
    warnings : list of str
        Per-walk warnings (bad lines, missing magnetometer/WiFi, start off the floor ...).
    n_bad_lines : int
        Malformed lines skipped over all imported walks.
    n_bytes : int
        Size of the trace files read, bytes.
    elapsed_s : float
        Wall-clock time of the import, s.
    n_checkins : int
        Tap check-ins written over the imported walks.
    chains : list of Chain
        The floor's chained walks written as check-ins (``chain=True``), else empty.
    """

    building: str
    floor: str
    imported: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    n_bad_lines: int = 0
    n_bytes: int = 0
    elapsed_s: float = 0.0
    n_checkins: int = 0
    chains: list[Chain] = field(default_factory=list)


# --------------------------------------------------------------------------- ids


def check_import_id(value: str, what: str, path: str | Path) -> str:
    """`validate_id`, and also refuse any id containing ``..`` (issue 2)."""
    validate_id(value, what, path)
    if ".." in value:
        raise InputError(path, f"invalid {what} id {value!r}: ids may not contain '..'")
    return value


# --------------------------------------------------------------------------- import


def list_traces(floor_dir: str | Path) -> list[Path]:
    """The trace files of an ILC20 floor directory, sorted by name."""
    d = Path(floor_dir) / "path_data_files"
    if not d.is_dir():
        raise InputError(d, "no path_data_files directory in the ILC20 floor directory")
    return sorted(p for p in d.iterdir() if p.suffix == ".txt" and p.is_file())


@dataclass(frozen=True)
class _WalkResult:
    walk: str
    error: str | None
    warnings: tuple[str, ...] = ()
    start: tuple[float, float] | None = None
    n_bad: int = 0
    n_bytes: int = 0
    n_checkins: int = 0


_START = CheckinMode("start")


def _write_checkins(tr: IlcTrace, wdir: Path, mode: CheckinMode, sigma_m: float) -> int:
    """Write the waypoints ``mode`` chooses as tap check-ins; their number (0: no file)."""
    idx = mode.select(len(tr.waypoints))
    if not idx.size:
        return 0
    wp = tr.waypoints.iloc[idx]
    write_checkins(
        wdir / CHECKINS_FILE,
        wp.assign(sigma_m=float(sigma_m), source="tap")[
            ["t_ms", "x_m", "y_m", "sigma_m", "source"]
        ],
    )
    return int(idx.size)


def _write_walk(tr: IlcTrace, wdir: Path, meta: WalkMeta) -> None:
    write_sensor(wdir / "accel.parquet", "accel", *tr.accel)
    write_sensor(wdir / "gyro.parquet", "gyro", *tr.gyro)
    if tr.mag is not None:
        write_sensor(wdir / "mag.parquet", "mag", *tr.mag)
    if tr.rotvec is not None:
        write_sensor(wdir / "rotvec.parquet", "rotvec", *tr.rotvec)
    if len(tr.wifi):
        write_wifi(wdir / "wifi.parquet", tr.wifi)
    write_truth(wdir / "truth.parquet", tr.waypoints)
    write_walk_toml(wdir / "walk.toml", meta)


def _import_one(
    path: Path,
    bdir: Path,
    floor: str,
    cfg: IngestConfig,
    mode: CheckinMode = _START,
    sigma_m: float = 1.0,
) -> _WalkResult:
    walk = path.stem
    staging = None
    try:
        n_bytes = path.stat().st_size
        check_import_id(walk, "walk", path)
        tr = read_trace(path, cfg.max_bad_line_share, cfg.warn_lines)
        if len(tr.waypoints) == 0:
            raise InputError(path, "no TYPE_WAYPOINT record: the walk has no start position")
        wp = tr.waypoints
        h = tr.header
        extra = {"trace_file": path.name, "n_waypoints": len(wp), "n_bad_lines": tr.n_bad}
        for key, name in (
            ("SiteID", "ilc_site_id"),
            ("FloorId", "ilc_floor_id"),
            ("FloorName", "ilc_floor_name"),
            ("Model", "phone_model"),
            ("startTime", "start_time_ms"),
            ("endTime", "end_time_ms"),
        ):
            if key in h:
                v = h[key]
                extra[name] = int(v) if name.endswith("_ms") and v.isdigit() else v
        meta = WalkMeta(
            id=walk,
            floor=floor,
            start_x_m=float(wp["x_m"].iloc[0]),
            start_y_m=float(wp["y_m"].iloc[0]),
            truth_kind="waypoints",
            source="ilc20",
            extra=extra,
        )
        target = walk_dir(bdir, walk)
        staging = target.with_name(f".{walk}.staging-{os.getpid()}")
        if staging.exists():
            shutil.rmtree(staging)
        _write_walk(tr, staging, meta)
        n_ci = _write_checkins(tr, staging, mode, sigma_m)
        replace_dir(staging, target)
        staging = None
        return _WalkResult(
            walk, None, tr.warnings, (meta.start_x_m, meta.start_y_m), tr.n_bad, n_bytes, n_ci
        )
    except InputError as exc:
        return _WalkResult(walk, str(exc))
    except Exception as exc:  # one broken walk must never stop the others
        return _WalkResult(walk, f"{path}: {type(exc).__name__}: {exc}")
    finally:
        if staging is not None and staging.exists():
            shutil.rmtree(staging, ignore_errors=True)


def _run_job(job: tuple) -> _WalkResult:
    return _import_one(*job)  # looked up at call time, in the worker


def _file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def import_ilc(
    floor_dir: str | Path,
    bdir: str | Path,
    building_id: str | None = None,
    floor_id: str | None = None,
    cfg: IngestConfig | None = None,
    walks: Iterable[str] | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    address: str | None = None,
    checkins: str | CheckinMode = "start",
    chain: bool = False,
    checkins_cfg: CheckinsConfig | None = None,
) -> ImportReport:
    """Import one ILC20 floor directory into the building directory ``bdir``.

    Writes ``floors/<floor>/floorplan.geojson`` (floor metres; walkable = outline minus
    shops), ``walks/<walk>/`` (accel, gyro, [mag], [wifi], truth Parquet and walk.toml)
    and ``building.toml``, merged with one already in ``bdir`` so that several floors
    (of one site or not) share a building directory. Re-importing a walk replaces its
    directory as a whole; a walk that fails keeps whatever an earlier import left.

    Parameters
    ----------
    floor_dir : path
        ``.../<site>/<floor>`` with ``geojson_map.json`` and ``path_data_files/``.
    bdir : path
        Building directory (created if missing; on a filesystem every worker reaches).
    building_id : str, optional
        Default: the id in an existing ``bdir/building.toml``, else the site directory's
        name (``site1``).
    floor_id : str, optional
        Default: the floor directory's name (``F1``).
    cfg : IngestConfig, optional
        ``max_bad_line_share`` and ``warn_lines``.
    walks : iterable of str, optional
        Walk ids (trace file stems) to import; default all. An id with no trace file
        fails alone.
    progress : callable(done, total, walk), optional
        Called after each walk finishes.
    workers : int, optional
        Workers; default ``min(2, os.cpu_count())``. 1 runs in-process.
    scheduler : {"sync", "threads", "processes", "distributed"}, optional
        Where the per-walk jobs run (`pfsurvey.compute.executor.map_jobs`); default
        ``processes`` (forked workers), or ``distributed`` with an ``address``.
    address : str, optional
        ``tcp://host:port`` of a running dask scheduler.
    checkins : str or CheckinMode
        Which waypoints become tap check-ins (``start|all|every:N|end``, see
        `pfsurvey.io.checkins`); default ``start``: none, as the ILC20 benchmark assumes.
    chain : bool
        Also write the floor's chained walks' end check-ins (`pfsurvey.io.chains`), over
        every walk ``bdir`` holds on the floor. Default off, for the same reason.
    checkins_cfg : CheckinsConfig, optional
        ``sigma_m`` of the taps, ``chain_gap_s`` and ``chain_sigma_m`` of the chains.

    Returns
    -------
    ImportReport

    Raises
    ------
    InputError
        For what stops the whole floor: bad building/floor id, missing or invalid floor
        GeoJSON, no ``path_data_files``, an unreadable ``building.toml`` in ``bdir``, a
        building id other than the one ``bdir`` holds, or a floor id that ``bdir``
        already uses for a different floorplan. Per-walk problems go to ``report.failed``.
    ValueError, ClusterError
        For an unknown scheduler, a bad worker count, or a cluster that cannot start.
    """
    t0 = time.perf_counter()
    cfg = cfg or IngestConfig()
    ccfg = checkins_cfg or CheckinsConfig()
    mode = parse_checkin_mode(checkins) if isinstance(checkins, str) else checkins
    floor_dir, bdir = Path(floor_dir), Path(bdir)
    check_executor(scheduler, workers, address)  # refused before anything is written
    bid, fid, existing = _target_ids(floor_dir, bdir, building_id, floor_id)
    geom, georef = _write_floor(floor_dir, bdir, fid, existing)
    rep = ImportReport(building=bid, floor=fid)
    traces = _select_traces(floor_dir, walks, rep)
    (bdir / "walks").mkdir(parents=True, exist_ok=True)

    jobs = [(p, bdir, fid, cfg, mode, ccfg.sigma_m) for p in traces]
    n_done = [0]

    def _done(_i: int, res: _WalkResult) -> None:
        n_done[0] += 1
        if progress is not None:
            progress(n_done[0], len(jobs), res.walk)

    def warn(msg: str) -> None:
        log.warning(msg)
        rep.warnings.append(msg)

    # largest files first, so that no big walk is left running alone at the end
    order = sorted(range(len(jobs)), key=lambda i: -jobs[i][0].stat().st_size)
    results = map_jobs(
        _run_job, jobs, scheduler, workers, address, order=order, on_result=_done, warn=warn
    )
    n_bad, n_bytes = _collect(results, existing, fid, geom.walkable, rep, warn)
    floors = list(existing.floors) if existing else []
    if fid not in floors:
        floors.append(fid)
    done = set(rep.imported)
    walk_list = [(w, f) for w, f in (existing.walks if existing else ()) if w not in done]
    walk_list += [(w, fid) for w in rep.imported]
    # the ILC20 frame is x east, y north: magnetic north at 90 deg (the local declination,
    # a few degrees, is left to the heading estimate's uncertainty)
    north = dict(existing.north_deg) if existing else {}
    north[fid] = ILC_NORTH_DEG
    # the georeference the data set's own lon/lat -> metre conversion implies (an
    # equirectangular sphere; the exact ENU plane differs from it by < 0.4 % of the extent)
    geo = dict(existing.georef) if existing else {}
    geo[fid] = georef
    write_building_toml(
        bdir,
        BuildingMeta(
            id=bid,
            floors=tuple(floors),
            walks=tuple(walk_list),
            north_deg=tuple(north.items()),
            georef=tuple(geo.items()),
        ),
    )
    chains = apply_chains(bdir, fid, ccfg.chain_gap_s, ccfg.chain_sigma_m) if chain else []
    return dataclasses.replace(
        rep,
        n_bad_lines=n_bad,
        n_bytes=n_bytes,
        elapsed_s=time.perf_counter() - t0,
        n_checkins=sum(r.n_checkins for r in results if r.error is None),
        chains=chains,
    )


def _target_ids(
    floor_dir: Path, bdir: Path, building_id: str | None, floor_id: str | None
) -> tuple[str, str, BuildingMeta | None]:
    """The building and floor ids to import as, and the building ``bdir`` holds already."""
    if not floor_dir.is_dir():
        raise InputError(floor_dir, "ILC20 floor directory not found")
    fid = check_import_id(
        floor_id if floor_id is not None else floor_dir.resolve().name, "floor", floor_dir
    )
    btoml = bdir / "building.toml"
    existing = read_building(bdir) if btoml.exists() else None
    if building_id is None:
        building_id = existing.id if existing else floor_dir.resolve().parent.name
    bid = check_import_id(building_id, "building", floor_dir)
    if existing is not None and existing.id != bid:
        raise InputError(
            btoml,
            f"holds building {existing.id!r}; cannot import into it as "
            f"building {bid!r} (use another directory or that id)",
        )
    return bid, fid, existing


def _write_floor(floor_dir: Path, bdir: Path, fid: str, existing: BuildingMeta | None):
    """Write the floor's floorplan (and picture); refuse a different plan under one id."""
    geom, info = read_ilc_floor(floor_dir)
    gj_hash = _file_sha256(floor_dir / "geojson_map.json")
    fp_path = building_floor_dir(bdir, fid) / "floorplan.geojson"
    if existing is not None and fid in existing.floors and fp_path.exists():
        old = read_floorplan(fp_path).properties.get("ilc_geojson_sha256")
        if old != gj_hash:
            raise InputError(
                fp_path,
                f"floor {fid!r} already holds a different floorplan; "
                "import this floor under another floor id",
            )
    props = {
        "floor": fid,
        "width_m": info["width_m"],
        "height_m": info["height_m"],
        "source": "ilc20",
        "ilc_geojson_sha256": gj_hash,
        "ilc_floor_dir": f"{floor_dir.resolve().parent.name}/{floor_dir.resolve().name}",
    }
    for k in ("floor_info_width_m", "floor_info_height_m"):
        if k in info:
            props[k] = info[k]
    write_geometry(fp_path, geom, props)
    if (floor_dir / "floor_image.png").is_file():  # the floor's picture, for the report
        shutil.copyfile(floor_dir / "floor_image.png", fp_path.parent / "floor_image.png")
    return geom, Georef(info["origin_lat"], info["origin_lon"], 0.0)


def _select_traces(floor_dir: Path, walks: Iterable[str] | None, rep: ImportReport) -> list[Path]:
    """The trace files to import; a wanted walk without one fails in ``rep``."""
    traces = list_traces(floor_dir)
    if not traces:
        rep.warnings.append(f"{floor_dir / 'path_data_files'}: no trace files (*.txt)")
        log.warning(rep.warnings[-1])
    if walks is None:
        return traces
    wanted = list(dict.fromkeys(walks))
    by_stem = {p.stem: p for p in traces}
    for w in wanted:
        if w not in by_stem:
            rep.failed.append(
                (
                    w,
                    str(
                        InputError(floor_dir / "path_data_files" / f"{w}.txt", "no such trace file")
                    ),
                )
            )
    return [by_stem[w] for w in wanted if w in by_stem]


def _collect(
    results: list[_WalkResult],
    existing: BuildingMeta | None,
    fid: str,
    walkable,
    rep: ImportReport,
    warn: Callable[[str], None],
) -> tuple[int, int]:
    """Fold the per-walk results into ``rep`` (in file order), warning as they say.

    Returns
    -------
    (n_bad_lines, n_bytes) over the imported walks.
    """
    old_floor = dict(existing.walks) if existing else {}
    n_bad = n_bytes = 0
    for res in results:
        for w in res.warnings:
            warn(w)
        if res.error is not None:
            log.error("walk %s failed: %s", res.walk, res.error)
            rep.failed.append((res.walk, res.error))
            if res.walk in old_floor:
                warn(f"walk {res.walk}: re-import failed; the earlier import is kept")
            continue
        rep.imported.append(res.walk)
        n_bad += res.n_bad
        n_bytes += res.n_bytes
        if res.walk in old_floor and old_floor[res.walk] != fid:
            warn(f"walk {res.walk}: moved from floor {old_floor[res.walk]} to {fid}")
        if res.start is None:  # a successful import always carries its start
            raise RuntimeError(f"walk {res.walk}: imported without a start position")
        d = walkable.distance(Point(res.start))
        if d > 1.0:
            warn(
                f"walk {res.walk}: first waypoint ({res.start[0]:.2f}, {res.start[1]:.2f}) m "
                f"is {d:.1f} m outside the walkable area"
            )
    return n_bad, n_bytes
