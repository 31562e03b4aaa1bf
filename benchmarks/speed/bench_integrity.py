"""What the artefact integrity checks cost (issue 13 targets: <= 3 % of a cold run; the
no-op rerun of a 100-walk building under 3 s).

    python benchmarks/speed/bench_integrity.py cold [--walks 16] [--duration-s 120]
    python benchmarks/speed/bench_integrity.py noop [--walks 100] [--duration-s 120] [--dir DIR]

``cold``: simulates a building (2 floors) and runs every stage in this process (``sync``
scheduler), timing every call of the integrity code: hashing each written table and
published file (`file_record`), checking files before reuse (`check_file`, `lookup`'s
manifest digest) and the published-file checks. Prints that time as a share of the run.

``noop``: simulates a building of ``--walks`` walks (4 floors; kept in ``--dir`` for
reuse), runs it cold once (``processes``, 2 workers) unless already done, then times the
no-op rerun as the command ``pfsurvey run B --out A`` (start-up included, best of 3) and
as a library call, the latter also with the file checks switched off.
"""

from __future__ import annotations

import argparse
import functools
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common.timing import header
from pfsurvey.config import load_config
from pfsurvey.pipeline.graph import run_pipeline

REPO = Path(__file__).resolve().parents[2]


def _simulate(bdir: Path, walks: int, floors: int, duration_s: float) -> None:
    from pfsurvey.sim.build import simulate_building

    if (bdir / "building.toml").exists():
        return
    simulate_building(
        bdir,
        11,
        floors=floors,
        walks_per_floor=walks // floors,
        duration_s=duration_s,
        rate_hz=100,
        layout="office",
        cfg=load_config().sim,
    )


class Timer:
    """Accumulates the time spent in wrapped functions (this process only)."""

    def __init__(self):
        self.s = 0.0
        self.calls = 0
        self.depth = 0

    def wrap(self, fn):
        @functools.wraps(fn)
        def inner(*a, **k):
            if self.depth:
                return fn(*a, **k)
            self.depth += 1
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.s += time.perf_counter() - t
                self.calls += 1
                self.depth -= 1

        return inner


def _instrument() -> Timer:
    import pfsurvey.pipeline.fingerprint_db as fpm
    import pfsurvey.pipeline.publish as pub
    import pfsurvey.pipeline.store as st

    tm = Timer()
    st.file_record = tm.wrap(st.file_record)
    st.check_file = tm.wrap(st.check_file)
    st.Manifest.from_json = classmethod(tm.wrap(st.Manifest.from_json.__func__))
    pub.file_record = st.file_record
    pub.check_file = st.check_file
    pub._is_current = tm.wrap(pub._is_current)
    fpm.file_record = st.file_record
    fpm.version_problem = tm.wrap(fpm.version_problem)
    return tm


def cold(args) -> None:
    header("integrity checks on a cold run")
    work = Path(args.dir or tempfile.mkdtemp(prefix="pfsurvey-integrity-"))
    bdir, art = work / "B", work / "A-cold"
    _simulate(bdir, args.walks, 2, args.duration_s)
    import shutil

    shutil.rmtree(art, ignore_errors=True)
    tm = _instrument()
    t0 = time.perf_counter()
    res = run_pipeline([bdir], art, load_config(), scheduler="sync")
    wall = time.perf_counter() - t0
    size = sum(p.stat().st_size for p in art.rglob("*") if p.is_file() and not p.is_symlink())
    print(
        f"building: {args.walks} walks x {args.duration_s:.0f} s, {len(res.records)} tasks "
        f"({res.counts}); artefacts {size / 1e6:.1f} MB"
    )
    print(
        f"cold run (sync, one process): {wall:.1f} s; integrity code {tm.s:.3f} s in "
        f"{tm.calls} calls = {100 * tm.s / wall:.2f} % of the run"
    )
    tm2 = _instrument()
    t0 = time.perf_counter()
    run_pipeline([bdir], art, load_config(), scheduler="sync")
    wall2 = time.perf_counter() - t0
    print(
        f"no-op rerun (library call): {wall2:.3f} s; integrity code {tm2.s:.3f} s "
        f"({100 * tm2.s / wall2:.1f} %)"
    )


def noop(args) -> None:
    header("integrity checks on the no-op rerun")
    work = Path(args.dir or tempfile.mkdtemp(prefix="pfsurvey-integrity-"))
    work.mkdir(parents=True, exist_ok=True)
    bdir, art = work / "B", work / "A"
    _simulate(bdir, args.walks, 4, args.duration_s)
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])
    )
    cmd = [sys.executable, "-m", "pfsurvey", "run", str(bdir), "--out", str(art), "-q"]
    if not (art / "run.json").exists():
        t0 = time.perf_counter()
        r = subprocess.run(
            cmd + ["--scheduler", "processes", "--workers", "2"],
            env=env,
            capture_output=True,
            text=True,
        )
        print(
            f"cold run (processes, 2 workers): {time.perf_counter() - t0:.1f} s, exit "
            f"{r.returncode}: {r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ''}"
        )
    walls = []
    for _ in range(3):
        t0 = time.perf_counter()
        r = subprocess.run(cmd, env=env, capture_output=True, text=True)
        walls.append(time.perf_counter() - t0)
    print(
        f"no-op rerun as the command: best {min(walls):.2f} s of {', '.join(f'{w:.2f}' for w in walls)} "
        f"({r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ''})"
    )
    tm = _instrument()
    best = min(_timed(bdir, art) for _ in range(3))
    print(f"no-op rerun, library call: best {best:.3f} s; integrity code {tm.s / 3:.3f} s a run")
    import pfsurvey.pipeline.publish as pub
    import pfsurvey.pipeline.store as st

    st.check_file = lambda path, rec, memo=None: None
    pub.check_file = st.check_file
    best_off = min(_timed(bdir, art) for _ in range(3))
    print(
        f"no-op rerun, library call, file checks off: best {best_off:.3f} s "
        f"(the checks cost {best - best_off:+.3f} s)"
    )


def _timed(bdir: Path, art: Path) -> float:
    t0 = time.perf_counter()
    res = run_pipeline([bdir], art, load_config())
    assert set(res.counts) <= {"cached", "skipped"}, res.counts
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["cold", "noop"])
    ap.add_argument("--walks", type=int, default=None)
    ap.add_argument("--duration-s", type=float, default=120.0)
    ap.add_argument("--dir", default=None)
    args = ap.parse_args()
    if args.walks is None:
        args.walks = 16 if args.what == "cold" else 100
    {"cold": cold, "noop": noop}[args.what](args)


if __name__ == "__main__":
    main()
