"""PF2's closure term, three ways, on the walks of `bench_length.py` (issue 16).

    python benchmarks/speed/bench_closure_term.py --work /tmp/len [--minutes 10 60]
                                            [--variants tree full carry] [--timeout-s 600]

Needs the artefact roots that ``bench_length.py --work DIR`` leaves (``DIR/A<minutes>``, with
the stages up to ``closures`` done). For each walk and variant, reruns the ``pf2`` stage in a
fresh process (``pfsurvey pf2 B --out A --force pf2 --scheduler sync``) and prints its own
``elapsed_s`` and the process's peak RSS; the outputs of all variants are the same (the
closure weights are a deterministic function of the genealogy), which is checked by
comparing the ``pf2`` tables. The variants:

``tree`` (what the stage does)
    path storage (`pfsurvey.filters.paths`): the ancestor at the partner step s of every
    live particle is traced down the compacted tree, all of a step's partners in one walk
    (`pfsurvey.filters.pf2_hooks.ancestors_at`); positions come from the tree's nodes.
``full``
    main's way: the full history, traced the same way, and the hook keeps a float64 copy of
    every partner generation while a later closure still needs it.
``carry`` (option A of the issue)
    path storage, and every particle carries the (x, y) it had at the earlier end of every
    closure still open, inherited through resampling: one gather per open slot and step.
    A prototype defined here (`CarryHook`), patched in for the run.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common.artefacts import Role, final_stage, read_role
from benchmarks.common.timing import header
from benchmarks.speed.bench_length import run_child

VARIANTS = ("tree", "full", "carry")

CHILD = r"""
import sys
import numpy as np
import pfsurvey.filters.paths as paths
import pfsurvey.filters.pf2_hooks as hooks
variant = sys.argv[1]
if variant == "full":
    paths.history_mode = lambda names: "full"
elif variant == "carry":
    sys.path.insert(0, sys.argv[2])  # the repository root, for the benchmarks package
    from benchmarks.speed.bench_closure_term import make_carry_hook
    hooks.PF2Hook = make_carry_hook(hooks.PF2Hook)
from pfsurvey.cli import main
sys.argv = ["pfsurvey", *sys.argv[3:]]
main()
"""


def make_carry_hook(base):
    """Option A on top of `pfsurvey.filters.pf2_hooks.PF2Hook`: per-particle positions at
    the open closures' earlier ends, carried down the resampling (``pos = pos[:, parent]``)."""

    class CarryHook(base):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            self._slot: dict[int, int] = {}  # partner step -> row of _cx, _cy
            self._cx = np.empty((0, 0))
            self._cy = np.empty((0, 0))
            self.max_open = 0
            self._t0 = time.perf_counter()

        def accept(self, t, parent, x, y, theta):
            if not self.closures:
                return
            n = int(np.asarray(x).size)
            if t != len(self._off) - 1:
                raise ValueError(f"accept: generation {t} out of order")
            self._off.append(self._off[-1] + n)
            par = np.maximum(np.asarray(parent, np.int64), 0)
            keep = [s for s in self._slot if self._last_use[s] > t]
            rows = np.array([self._slot[s] for s in keep], np.int64)
            new = t in self._need
            k = len(keep) + new
            cx, cy = np.empty((k, n)), np.empty((k, n))
            if len(keep):
                cx[: len(keep)] = self._cx[np.ix_(rows, par)]
                cy[: len(keep)] = self._cy[np.ix_(rows, par)]
            if new:
                cx[-1], cy[-1] = x, y
                keep.append(t)
            self._cx, self._cy = cx, cy
            self._slot = {s: i for i, s in enumerate(keep)}
            self.max_open = max(self.max_open, k)
            self._anc_cache = None
            if t % 250 == 0:  # progress, for a run killed at the time limit
                el = time.perf_counter() - self._t0
                print(f"carry: step {t}, {k} open, {el:.0f} s", file=sys.stderr, flush=True)

        def _ancestors(self, t, partners):
            return {
                int(s): (self._cx[self._slot[int(s)]], self._cy[self._slot[int(s)]])
                for s in partners
            }

    return CarryHook


def _record(art: Path) -> dict:
    run = json.loads((art / "run.json").read_text())
    return [r for r in run["tasks"] if r["stage"] == final_stage() and r.get("status") == "ok"][-1]


def _pf2_table(art: Path):
    return read_role(art, _record(art), Role.TRAJECTORY)


def run_variant(variant: str, bdir: Path, art: Path, timeout_s: float) -> tuple[str, float, float]:
    """(status, elapsed_s or wall s, peak RSS GB) of one forced pf2 run in a fresh process."""
    pf2 = final_stage()  # its command and its --force
    args = [pf2, str(bdir), "--out", str(art), "--force", pf2, "--scheduler", "sync", "-q"]
    here = str(Path(__file__).resolve().parents[2])
    cmd = [sys.executable, "-c", CHILD, variant, here, *args]
    rc, wall, peak, tail = run_child(cmd, timeout_s)
    if rc != 0:
        last = tail.strip().splitlines()[-1] if tail.strip() else ""
        return (f"killed after {wall:.0f} s ({last})" if rc < 0 else f"failed: {tail}"), wall, peak
    return "ok", float(_record(art)["elapsed_s"]), peak


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", type=Path, required=True, help="bench_length.py's --work")
    ap.add_argument("--minutes", type=float, nargs="+", default=[10, 60])
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    ap.add_argument("--timeout-s", type=float, default=600.0, help="per run")
    args = ap.parse_args()
    header("PF2 closure term: tree trace, full history, carried positions")
    print("| walk | variant | pf2 elapsed_s | peak RSS GB | pf2 table as `tree`'s |")
    print("|---|---|---|---|---|")
    for m in args.minutes:
        bdir, art = args.work / f"B{m:g}", args.work / f"A{m:g}"
        ref = None
        for v in args.variants:
            status, sec, peak = run_variant(v, bdir, art, args.timeout_s)
            same = "-"
            if status == "ok":
                tab = _pf2_table(art)
                ref = tab if ref is None else ref
                same = "yes" if tab.equals(ref) else "NO"
            cell = f"{sec:.2f}" if status == "ok" else status
            print(f"| {m:g} min | {v} | {cell} | {peak:.2f} | {same} |", flush=True)


if __name__ == "__main__":
    main()
