"""No-op rerun of a 100-walk building, as the command a user types (issue 14 target: <= 1.5 s).

    python benchmarks/speed/bench_noop.py --work DIR [--walks 100] [--duration-s 120] [--repeat 5]
    python benchmarks/speed/bench_noop.py --work DIR --profile    # also: where the time goes
    python benchmarks/speed/bench_noop.py --work DIR --code MAIN_TREE --code .   # before/after

Simulates (once) a 4-floor office building of ``--walks`` walks of ``--duration-s`` s
under ``DIR/B`` and runs every stage into ``DIR/A`` (the first time a few minutes on two
cores; both are kept, so later calls start at the timing). Then times ``pfsurvey run
DIR/B --out DIR/A -q`` ``--repeat`` times as the wall clock of the whole command (Python
start-up, imports, planning, the cache checks and run.json), checks that every task was
cached, and prints min and median. ``--profile`` adds ``python -X importtime`` (the
slowest imports) and cProfile's top functions for one more no-op run. ``--code DIR``
(repeatable) times the command with ``PYTHONPATH=DIR`` for each source tree in turn,
alternating run by run so that the box's load drifts alike for each: a before/after
comparison of two checkouts on one artefact root (the cache keys include only the package
version and each stage's STAGE_VERSION, so both trees find every task cached as long as
neither changed those).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path


def _pfsurvey(*args: str, cwd: Path, code: Path | None = None) -> subprocess.CompletedProcess:
    """Run in ``cwd`` (the work folder): ``python -m`` puts the current directory first on
    the path, where a checkout would win over ``PYTHONPATH``."""
    env = dict(os.environ, PYTHONPATH=str(code.resolve())) if code is not None else None
    return subprocess.run(
        [sys.executable, "-m", "pfsurvey", *args], capture_output=True, text=True, env=env, cwd=cwd
    )


def prepare(work: Path, walks: int, duration_s: float, seed: int) -> tuple[Path, Path]:
    """The building and its artefact root, simulated and run unless already there."""
    bdir, art = work / "B", work / "A"
    work.mkdir(parents=True, exist_ok=True)
    if not (bdir / "building.toml").exists():
        done = _pfsurvey(
            "simulate",
            str(bdir),
            "--seed",
            str(seed),
            "--floors",
            "4",
            "--walks-per-floor",
            str(walks // 4),
            "--duration-s",
            str(duration_s),
            "--layout",
            "office",
            cwd=work,
        )
        if done.returncode:
            sys.exit(f"error: simulate failed:\n{done.stderr[-2000:]}")
    t0 = time.perf_counter()
    done = _pfsurvey("run", str(bdir), "--out", str(art), "-q", cwd=work)
    counts = (
        json.loads((art / "run.json").read_text())["counts"] if (art / "run.json").exists() else {}
    )
    print(f"- first run (or catch-up): {counts} in {time.perf_counter() - t0:.1f} s")
    if done.returncode or set(counts) - {"ok", "cached"}:
        sys.exit(f"error: the first run did not finish cleanly:\n{done.stderr[-2000:]}")
    return bdir, art


def _child_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def time_noop(
    bdir: Path, art: Path, repeat: int, codes: list[Path | None]
) -> dict[Path | None, tuple[list[float], list[float], list[float]]]:
    """Per source tree (None: as installed), the wall seconds of ``repeat`` no-op ``pfsurvey
    run`` commands (each must find every task cached), the seconds each spent inside
    `run_pipeline` (run.json's ``elapsed_s``) and the command's own CPU seconds (user +
    sys, less sensitive to the box's load than the wall; a worker server it starts and
    does not wait for is not counted); the trees take turns."""
    out: dict[Path | None, tuple[list[float], list[float], list[float]]] = {
        c: ([], [], []) for c in codes
    }
    for _ in range(repeat):
        for code in codes:
            t0, c0 = time.perf_counter(), _child_cpu()
            done = _pfsurvey("run", str(bdir), "--out", str(art), "-q", cwd=bdir.parent, code=code)
            out[code][0].append(time.perf_counter() - t0)
            out[code][2].append(_child_cpu() - c0)
            doc = json.loads((art / "run.json").read_text())
            if done.returncode or set(doc["counts"]) != {"cached"}:
                sys.exit(
                    f"error: not a no-op rerun with {code or 'the installed package'}: "
                    f"{doc['counts']}\n{done.stderr[-2000:]}"
                )
            out[code][1].append(float(doc["elapsed_s"]))
    return out


def profile(bdir: Path, art: Path, top: int = 15) -> None:
    """The slowest imports and cProfile's top functions of one no-op run."""
    done = subprocess.run(
        [
            sys.executable,
            "-X",
            "importtime",
            "-m",
            "pfsurvey",
            "run",
            str(bdir),
            "--out",
            str(art),
            "-q",
        ],
        capture_output=True,
        text=True,
        cwd=bdir.parent,
    )
    rows = []
    for line in done.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)", line)
        if m:
            rows.append((int(m.group(2)), len(m.group(3)), m.group(4)))
    outer = min((d for _, d, _ in rows), default=0)
    print("\n## slowest imports, two levels deep (cumulative: with what each imports)\n")
    for cum, depth, name in sorted(r for r in rows if r[1] <= outer + 4)[::-1][:top]:
        print(f"    {cum / 1e6:6.3f} s  {' ' * (depth - outer)}{name}")
    print("\n## cProfile, one no-op run (cumulative)\n")
    code = (
        "import cProfile, pstats, sys\np = cProfile.Profile(); p.enable()\n"
        "from pfsurvey.cli import app\n"
        "sys.argv = ['pfsurvey', 'run', sys.argv[1], '--out', sys.argv[2], '-q']\n"
        "try: app()\nexcept SystemExit: pass\n"
        f"p.disable(); pstats.Stats(p).sort_stats('cumulative').print_stats('pfsurvey', {top})"
    )
    done = subprocess.run(
        [sys.executable, "-P", "-c", code, str(bdir), str(art)],
        capture_output=True,
        text=True,
        cwd=bdir.parent,
    )
    print(
        "\n".join("    " + ln for ln in done.stdout.splitlines() if ln.strip())
        or f"    (no profile: {done.stderr.strip()[-500:]})"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--work",
        type=Path,
        required=True,
        help="building and artefact root live here (kept between calls)",
    )
    ap.add_argument("--walks", type=int, default=100)
    ap.add_argument("--duration-s", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument(
        "--code",
        type=Path,
        action="append",
        default=None,
        metavar="DIR",
        help="time with PYTHONPATH=DIR (repeatable: trees take turns)",
    )
    a = ap.parse_args()
    print(
        f"# no-op rerun, {a.walks} walks of {a.duration_s:.0f} s\n\n"
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.node()}, "
        f"{os.cpu_count()} cores, python {platform.python_version()}, "
        f"load average {os.getloadavg()[0]:.1f}\n"
    )
    bdir, art = prepare(a.work.resolve(), a.walks, a.duration_s, a.seed)
    n = len(json.loads((art / "run.json").read_text())["tasks"])
    for code, (walls, inside, cpu) in time_noop(bdir, art, a.repeat, a.code or [None]).items():
        tree = code or os.environ.get("PYTHONPATH") or "installed"
        print(
            f"- {tree}: no-op `pfsurvey run B --out A -q`, {n} tasks cached: "
            f"min {min(walls):.2f} s, median {statistics.median(walls):.2f} s wall over "
            f"{a.repeat} runs ({', '.join(f'{w:.2f}' for w in walls)}); of which inside "
            f"run_pipeline (run.json elapsed_s) median {statistics.median(inside):.2f} s, "
            f"the rest start-up, imports and exit; CPU median {statistics.median(cpu):.2f} s"
        )
    print(f"- load average at the end {os.getloadavg()[0]:.1f}")
    if a.profile:
        profile(bdir, art)


if __name__ == "__main__":
    main()
