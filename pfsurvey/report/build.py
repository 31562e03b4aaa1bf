"""`write_report`: gather, render the figures in parallel, write the pages."""

from __future__ import annotations

import functools
import json
import multiprocessing
import os
import shutil
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from pfsurvey.files import json_text
from pfsurvey.pipeline.lease import OutputError, reader_lease, stale_temp_dirs, temp_dir_name
from pfsurvey.pipeline.registry import (
    Role,
    load_all_stages,
    product_for,
)
from pfsurvey.report.checkins import checkins_path
from pfsurvey.report.collect import BuildingInfo, WalkInfo, collect, lost_walks
from pfsurvey.report.coverage import COVER_RADIUS_M
from pfsurvey.report.site import core_methods, floor_dir, published_file, rel_link, write_pages
from pfsurvey.report.stage_figures import (
    declared_jobs,
    declared_walk_jobs,
    table_paths,
    walk_tables,
)

__all__ = ["write_report"]


def _image_extent(floorplan: Path) -> tuple[float, float, float, float] | None:
    """The floor image's extent (left, right, bottom, top), m (`floorplan.files.floor_image`)."""
    from pfsurvey.floorplan.files import floor_image

    got = floor_image(floorplan)
    return got[1] if got else None


class _Pool:
    """A process pool when there are several cores, else in-process; results by order."""

    def __init__(self, workers: int):
        self.ex = None
        if workers > 1:
            import threading

            # fork is cheap (the parent's imports are shared) but unsafe once the caller
            # runs threads; then fresh interpreters
            methods = multiprocessing.get_all_start_methods()
            method = (
                "fork"
                if "fork" in methods and threading.active_count() == 1
                else "forkserver"
                if "forkserver" in methods
                else "spawn"
            )
            self.ex = ProcessPoolExecutor(
                max_workers=workers, mp_context=multiprocessing.get_context(method)
            )

    def submit(self, job: dict[str, Any]):
        from pfsurvey.report.figures import render

        if self.ex is None:
            f: Future = Future()
            f.set_result(render(job))
            return f
        return self.ex.submit(render, job)

    def close(self):
        if self.ex is not None:
            self.ex.shutdown(wait=True)


def write_report(
    art: str | Path,
    progress: Callable[[str], None] | None = None,
    workers: int | None = None,
    reuse: bool = True,
) -> list[Path]:
    """Write the report under ``<art>/report/``: ``index.html``, one page per floor
    (``buildings/<building>/<floor>/index.html``) and per walk
    (``buildings/<building>/<floor>/walk-<walk>.html``), PNG figures beside them and
    ``summary.json``. Building pages lie under ``buildings/`` so that no building id (say
    ``index.html``) can take the place of a file of the report's own.

    The report holds a reader lease on the root while it reads the cache (a gc waits for
    it) and first removes the temp folders of killed reports.

    Covers every building of the artefact root's index (`pfsurvey.pipeline.view.RunView`).
    The folder is self-contained: relative links, no network.

    Parameters
    ----------
    art : artefact root
    progress : callable taking one line of text, optional
    workers : figure-rendering processes (default: up to 2, the cores there are)
    reuse : link the previous report's figures whose inputs are unchanged (same job, same
        input files by size and mtime; `FIGURES_VERSION`) instead of drawing them again

    Returns
    -------
    list of Path
        The HTML pages written, index first.

    Raises
    ------
    OutputError
        The root cannot be written (read-only, full): before any work.
    RootBusy
        A gc held the root for longer than the lease's wait.
    """
    t0 = time.perf_counter()
    art = Path(art)
    clear_stale_temps(art)
    with reader_lease(art, "report"):  # gc waits: the figures read the cache
        return _write_report(art, progress or (lambda s: None), workers, reuse, t0)


def clear_stale_temps(art: Path) -> list[Path]:
    """Remove the temp folders of killed reports (their process gone; real folders only)."""
    gone = []
    for d in stale_temp_dirs(art):
        if not os.path.islink(d):
            shutil.rmtree(d, ignore_errors=True)
            gone.append(d)
    return gone


def _write_report(
    art: Path, say: Callable[[str], None], workers: int | None, reuse: bool, t0: float
) -> list[Path]:
    run, buildings = collect(art)
    final = art / "report"
    out = art / temp_dir_name(".report-tmp-")
    shutil.rmtree(out, ignore_errors=True)
    try:
        out.mkdir(parents=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot write the report ({exc.strerror or exc})") from None
    workers = workers or max(1, min(2, os.cpu_count() or 1))
    n_walks = sum(len(f.walks) for b in buildings for f in b.floors.values())
    say(
        f"report: {len(buildings)} building{'s' if len(buildings) != 1 else ''}, "
        f"{sum(len(b.floors) for b in buildings)} floors, {n_walks} walks; "
        f"rendering with {workers} processes"
    )
    # what the workers need too, imported once before they fork (numba-backed modules)
    import PIL.Image  # noqa: F401
    import pyarrow.parquet  # noqa: F401
    import scipy.spatial  # noqa: F401

    import pfsurvey.closures.truth  # noqa: F401
    import pfsurvey.floorplan.geojson  # noqa: F401
    import pfsurvey.report.figures  # noqa: F401

    try:
        ev, results, colors = _render(art, out, run, buildings, workers, say, reuse)
        pages = write_pages(art, out, run, buildings, ev, results, colors)
        summary_path = out / "summary.json"
        summary = json.loads(summary_path.read_text())
        summary["elapsed_s"] = round(time.perf_counter() - t0, 3)
        summary["figures_not_drawn"] = {
            k: v.get("error") for k, v in results.items() if not v["ok"]
        }
        summary_path.write_text(json_text(summary, indent=1, default=str))
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    # swap the new report in
    old = art / temp_dir_name(".report-old-")
    if final.exists():
        os.rename(final, old)
    os.rename(out, final)
    shutil.rmtree(old, ignore_errors=True)
    pages = [final / p.relative_to(out) for p in pages]
    say(f"report: {len(pages)} pages in {time.perf_counter() - t0:.1f} s -> {final / 'index.html'}")
    return pages


#: Bump when the figures change, so that a report does not reuse older drawings.
FIGURES_VERSION = "2"  # 2: check-ins on the walk figure
FIGURE_INDEX = "figures.json"


def _figures_code() -> bytes:
    """The drawing code's bytes: a changed figure module redraws every figure."""
    from pfsurvey.report import figures

    return Path(figures.__file__).read_bytes()


@functools.lru_cache(maxsize=64)
def _module_code(spec: str) -> bytes:
    """The source of the module a declared figure's ``draw`` (``"module:function"``) names:
    a changed plugin figure redraws."""
    import importlib

    path = getattr(importlib.import_module(spec.partition(":")[0]), "__file__", None)
    return Path(path).read_bytes() if path else b""


def _job_key(job: dict[str, Any]) -> str:
    """What a figure depends on: the drawing code, the job (paths, options, arrays) and, for
    every file it names, the file's size and mtime (published files are replaced in place)."""
    import hashlib

    import numpy as np

    h = hashlib.blake2b(digest_size=16)
    h.update(FIGURES_VERSION.encode())
    h.update(_figures_code())
    if job.get("draw"):
        h.update(_module_code(str(job["draw"])))

    def feed(v):
        if isinstance(v, dict):
            for k in sorted(v):
                h.update(str(k).encode())
                feed(v[k])
        elif isinstance(v, (list, tuple)):
            h.update(b"[")
            for x in v:
                feed(x)
            h.update(b"]")
        elif isinstance(v, np.ndarray):
            h.update(str(v.dtype).encode() + str(v.shape).encode())
            h.update(np.ascontiguousarray(v).tobytes())
        else:
            h.update(repr(v).encode())
            if isinstance(v, str) and v.endswith((".parquet", ".png", ".geojson", ".toml")):
                try:
                    st = os.stat(v)
                    h.update(f"{st.st_size}:{st.st_mtime_ns}".encode())
                except OSError:
                    h.update(b"missing")

    feed({k: v for k, v in job.items() if k != "out"})
    return h.hexdigest()


class _Reuse:
    """Figures of the previous report whose inputs have not changed are linked, not drawn."""

    def __init__(self, final: Path, out: Path, read: bool = True):
        self.final, self.out = final, out
        try:
            self.old = json.loads((final / FIGURE_INDEX).read_text()) if read else {}
        except (OSError, ValueError):
            self.old = {}
        self.new: dict[str, dict[str, Any]] = {}

    def get(self, job: dict[str, Any]) -> dict[str, Any] | None:
        rel = rel_link(Path(job["out"]), self.out)
        key = _job_key(job)
        self.new[rel] = {"key": key}
        hit = self.old.get(rel)
        src = self.final / rel
        if not hit or hit.get("key") != key or not src.is_file():
            return None
        dst = Path(job["out"])
        dst.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.link(src, dst)
        except OSError:
            shutil.copyfile(src, dst)
        res = dict(hit.get("result") or {}, out=job["out"], ok=True, error=None, reused=True)
        return res

    def done(self, res: dict[str, Any]) -> None:
        rel = rel_link(Path(res["out"]), self.out)
        if rel in self.new and res.get("ok"):
            self.new[rel]["result"] = {
                k: v
                for k, v in res.items()
                if k not in ("out", "ok", "error", "reused", "seconds", "traceback")
            }
        elif rel in self.new:
            self.new.pop(rel)

    def save(self) -> None:
        (self.out / FIGURE_INDEX).write_text(json_text(self.new, default=float))


def _render(
    art: Path,
    out: Path,
    run: dict,
    buildings: list[BuildingInfo],
    workers: int,
    say: Callable[[str], None],
    reuse: bool = True,
):
    """Render every figure (in ``workers`` processes) while evaluating against truth here.

    Returns the evaluation, the figures' results by output path, and the method colours.
    """
    import numpy as np

    from pfsurvey.report.figures import method_colors
    from pfsurvey.trajectory_accuracy import evaluate_tasks

    # method colours are fixed for the whole report (baselines named by the config)
    methods = set(core_methods())
    rc = run.get("config") or {}
    for st in load_all_stages().values():
        for sc in st.scores:
            if sc.methods_from and st.config:
                sec = st.config
                for name in str((rc.get(sec) or {}).get(sc.methods_from) or "").split(","):
                    if name.strip():
                        methods.add(f"{sec}-{name.strip()}")
    pool = _Pool(workers)
    futures: list[tuple[str, Future]] = []
    old = _Reuse(art / "report", out, read=reuse)

    def submit(job):
        hit = old.get(job)
        if hit is not None:
            f: Future = Future()
            f.set_result(hit)
            return f
        return pool.submit(job)

    try:
        # heavy floor figures first, then walks, largest first
        jobs = _figure_jobs(buildings, out, method_colors(methods))
        for label, job in jobs:
            futures.append((label, submit(job)))
        say(f"report: {len(jobs)} figures queued; evaluating against truth")
        t_ev = time.perf_counter()
        ev = evaluate_tasks(art, [r for b in buildings for r in b.records()], keep_errors=True)
        say(f"report: evaluated in {time.perf_counter() - t_ev:.1f} s")
        colors = method_colors(methods | {e["method"] for e in ev["walks"]})
        for b in buildings:
            for f in b.floors.values():
                errs: dict[str, list] = {}
                for e in ev["walks"]:
                    if (e["building"], e["floor"]) == (b.id, f.floor) and e["n"]:
                        errs.setdefault(e["method"], []).append(e["errors"])
                if errs:
                    job = {
                        "kind": "error_cdf",
                        "out": str(floor_dir(out, f) / "error_cdf.png"),
                        "colors": colors,
                        "title": f"Position error against truth, all walks of {b.id} / {f.floor}",
                        "errors": {m: np.concatenate(v) for m, v in errs.items()},
                    }
                    futures.append((f"{b.id}/{f.floor} error CDF", submit(job)))
        results: dict[str, dict[str, Any]] = {}
        for n_done, (label, fut) in enumerate(futures, 1):
            res = fut.result()
            results[res["out"]] = res
            old.done(res)
            say(
                f"report: [{n_done}/{len(futures)}] {label}"
                + (" (unchanged, reused)" if res.get("reused") else "")
                + ("" if res["ok"] else f"  (not drawn: {res.get('error')})")
            )
    finally:
        pool.close()
    old.save()
    if reuse:
        n_reused = sum(1 for r in results.values() if r.get("reused"))
        if n_reused:
            say(f"report: {n_reused} of {len(results)} figures unchanged since the last report")
    return ev, results, colors


def floor_inputs(art: Path, walks: list[WalkInfo]) -> tuple[list, list, list, list]:
    """The published files a floor's figures draw, as (walk id, path) pairs.

    Returns
    -------
    every_path, paths, lost_paths, points : list of (str, str)
        Every published trajectory; those of walks not lost (what counts as coverage);
        those of lost walks (drawn apart); the survey points of walks not lost.
    """
    lost = lost_walks(walks)
    traj, sp = product_for(Role.TRAJECTORY), product_for(Role.SURVEY_POINTS)
    every_path = [
        (w.walk, str(p))
        for w in walks
        if traj is not None and (p := published_file(art, traj, w)) is not None
    ]
    points = [
        (w.walk, str(p))
        for w in walks
        if w.walk not in lost and sp is not None and (p := published_file(art, sp, w)) is not None
    ]
    paths = [(w, p) for w, p in every_path if w not in lost]
    lost_paths = [(w, p) for w, p in every_path if w in lost]
    return every_path, paths, lost_paths, points


def _figure_jobs(buildings: list[BuildingInfo], out: Path, colors) -> list[tuple[str, dict]]:
    from pfsurvey.floorplan.files import plan_inputs

    floor_jobs: list[tuple[str, dict[str, Any]]] = []  # (label, job)
    walk_jobs: list[tuple[int, str, dict[str, Any]]] = []  # (size, label, job)
    art = out.parent
    for b in buildings:
        for f in b.floors.values():
            fd = floor_dir(out, f)
            base: dict[str, Any] = {
                "floorplan": str(f.floorplan),
                "image": str(f.image) if f.image else None,
                "image_extent": _image_extent(f.floorplan) if f.image else None,
            }
            if f.image and base["image_extent"] is None:
                base["image"] = None
            if not (fp := f.floorplan).exists():
                continue
            every_path, paths, lost_paths, points = floor_inputs(art, f.walks)
            lost = {w for w, _ in lost_paths}
            numbers = {w.walk: i for i, w in enumerate(f.walks, 1)}
            truths = [str(p) for w in f.walks if (p := w.role_table(Role.TRUTH)) is not None]
            dense = all(
                (m := w.walk_meta()) is not None and m.truth_kind == "dense" for w in f.walks
            )
            lab = f"{b.id}/{f.floor}"
            ref = f.role_manifest(Role.REFERENCE_MAP)
            ref_names: dict[str | None, str] = {
                Role.TRUTH: "walk truth",
                "manual": "the manual survey",
            }
            reference = ref_names.get(
                ref.notes.get("reference") if ref else None, "the reference readings"
            )
            if reference == "walk truth" and not dense:
                reference = "walk truth (surveyor waypoints)"
            floor_jobs += [
                (
                    f"{lab} coverage",
                    dict(
                        base,
                        kind="floor_coverage",
                        out=str(fd / "coverage.png"),
                        paths=paths,
                        lost_paths=lost_paths,
                        radius_m=COVER_RADIUS_M,
                        truth_paths=truths
                        if truths and dense and len(truths) == len(f.walks)
                        else None,
                    ),
                ),
                (
                    f"{lab} walks",
                    dict(
                        base,
                        kind="floor_walks",
                        out=str(fd / "walks.png"),
                        paths=every_path,
                        lost=sorted(lost),
                        numbers=numbers,
                    ),
                ),
                (
                    f"{lab} survey-point density",
                    dict(base, kind="floor_density", out=str(fd / "density.png"), points=points),
                ),
                (
                    f"{lab} floorplan",
                    dict(base, kind="floor_plan", out=str(fd / "plan.png"), inputs=plan_inputs(fp)),
                ),
            ]
            floor_jobs += declared_jobs(f, base, fd, lab, paths, points, reference)
            for w in f.walks:
                meta = w.walk_meta()
                for label, job in declared_walk_jobs(w, base, fd, lab):
                    walk_jobs.append((0, label, job))
                tables = walk_tables(w)
                if not (tables[Role.DEAD_RECKONING] or tables["trajectories"]):
                    continue
                size = sum(Path(p).stat().st_size for p in table_paths(tables))
                walk_jobs.append(
                    (
                        size,
                        f"{lab} walk {w.walk}",
                        dict(
                            base,
                            kind="walk",
                            out=str(fd / "img" / f"walk-{w.walk}.png"),
                            tables=tables,
                            colors=colors,
                            truth_kind=meta.truth_kind if meta else None,
                            start=(meta.start_x_m, meta.start_y_m) if meta else None,
                            checkins=str(cp) if (cp := checkins_path(b.bdir, w.walk)) else None,
                            title=f"{b.id} / {f.floor} / walk {w.walk}",
                        ),
                    )
                )
    walk_jobs.sort(key=lambda x: -x[0])
    return floor_jobs + [(lab, job) for _, lab, job in walk_jobs]
