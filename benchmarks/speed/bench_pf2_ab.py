"""The ``pf2`` stage of two checkouts, back to back on the same walks (issue 16's before/after).

    python benchmarks/speed/bench_pf2_ab.py --work /tmp/len --a MAIN_TREE --b . [--minutes 10 60]
                                      [--rounds 2]

Needs the artefact roots that ``bench_length.py --work DIR`` leaves (``DIR/B<m>``,
``DIR/A<m>``). Each round reruns the stage (``pfsurvey pf2 B --out A --force pf2 --scheduler
sync``) once with each checkout on ``PYTHONPATH``, alternating, each in a fresh process run
from a temporary folder (so that the current directory does not decide which pfsurvey
runs), and prints the stage's own ``elapsed_s``, the process's peak RSS and the load
average; then the best seconds of each and whether the two wrote the same ``pf2`` table.
On a shared machine take the best of the rounds for the seconds; the memory is stable.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.common.artefacts import Role, final_stage, read_role
from benchmarks.common.timing import header


def _pf2_record(art: Path) -> dict:
    run = json.loads((art / "run.json").read_text())
    return [r for r in run["tasks"] if r["stage"] == final_stage() and r.get("status") == "ok"][-1]


def _pf2_table(art: Path):
    return read_role(art, _pf2_record(art), Role.TRAJECTORY)


def one(src: Path, bdir: Path, art: Path) -> tuple[float, float]:
    """(pf2 elapsed_s, peak RSS GB) of one forced run with ``src`` on PYTHONPATH."""
    pf2 = final_stage()  # its command and its --force
    cmd = [sys.executable, "-m", "pfsurvey", pf2, str(bdir), "--out", str(art)]
    cmd += ["--force", pf2, "--scheduler", "sync", "-q"]
    env = {**os.environ, "PYTHONPATH": str(src.resolve())}
    with tempfile.TemporaryDirectory() as cwd, tempfile.TemporaryFile() as err:
        p = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=err)
        _, status, ru = os.wait4(p.pid, 0)
        if os.waitstatus_to_exitcode(status) != 0:
            err.seek(0)
            sys.exit(f"{' '.join(cmd)} failed:\n{err.read().decode()[-2000:]}")
    return float(_pf2_record(art)["elapsed_s"]), ru.ru_maxrss / 1024**2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", type=Path, required=True, help="bench_length.py's --work")
    ap.add_argument("--a", type=Path, required=True, help="checkout A (the before)")
    ap.add_argument("--b", type=Path, required=True, help="checkout B (the after)")
    ap.add_argument("--minutes", type=float, nargs="+", default=[10, 60])
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    header(f"pf2 stage, {args.a} (A) against {args.b} (B)")
    print(
        "| walk | round | checkout | pf2 elapsed_s | peak RSS GB | load |\n|---|---|---|---|---|---|"
    )
    summary = []
    for m in args.minutes:
        bdir, art = args.work / f"B{m:g}", args.work / f"A{m:g}"
        best: dict[str, float] = {}
        tables = {}
        for r in range(args.rounds):
            for name, src in (("A", args.a), ("B", args.b)):
                sec, peak = one(src, bdir, art)
                best[name] = min(best.get(name, sec), sec)
                tables[name] = _pf2_table(art)
                load = os.getloadavg()[0]
                print(
                    f"| {m:g} min | {r} | {name} | {sec:.2f} | {peak:.2f} | {load:.1f} |",
                    flush=True,
                )
        same = tables["A"].equals(tables["B"])
        summary.append(
            f"{m:g} min: best A {best['A']:.2f} s, B {best['B']:.2f} s; same pf2: {same}"
        )
    print("\n" + "\n".join(summary))


if __name__ == "__main__":
    main()
