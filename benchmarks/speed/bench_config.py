"""Cost of loading the configuration (issue 26: keys declared in field metadata).

    python benchmarks/speed/bench_config.py                       # this tree
    python benchmarks/speed/bench_config.py --code MAIN_TREE --code .   # before/after

Prints the CPU time (`time.process_time`) of ``import pfsurvey.config`` and, best of 5,
of ``load_config()``, ``load_config(sets=[3 keys])`` and ``Config()``. ``--code DIR``
(repeatable) runs the measurement in a fresh interpreter with ``PYTHONPATH=DIR`` for each
source tree in turn, ``--rounds`` times, alternating so that the box's load drifts alike
for each.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

SETS = ["pf1.n_min=600", "pf2.n_max=40000", "steps.step_length_m=0.7"]


def _best(f, n: int, reps: int = 5) -> float:
    out = []
    for _ in range(reps):
        t = time.process_time()
        for _ in range(n):
            f()
        out.append((time.process_time() - t) / n)
    return min(out)


def measure() -> str:
    """One line of figures for the pfsurvey on ``sys.path``."""
    t0 = time.process_time()
    import pfsurvey
    import pfsurvey.config as c

    t_imp = time.process_time() - t0
    return (
        f"{os.path.dirname(os.path.dirname(pfsurvey.__file__))}: import {t_imp * 1e3:.1f} ms; "
        f"load_config() {_best(c.load_config, 100) * 1e3:.3f} ms; "
        f"load_config(sets=3) {_best(lambda: c.load_config(sets=SETS), 100) * 1e3:.3f} ms; "
        f"Config() {_best(c.Config, 1000) * 1e6:.1f} us"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--code", action="append", default=[], help="a source tree (repeatable)")
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    if not a.code:
        print(measure())
        return
    print(f"load average {os.getloadavg()[0]:.1f}")
    for _ in range(a.rounds):
        for tree in a.code:
            env = dict(os.environ, PYTHONPATH=os.path.abspath(tree))
            code = f"import sys; sys.path.insert(0, {os.path.dirname(__file__)!r}); "
            code += "import bench_config; print(bench_config.measure())"
            subprocess.run([sys.executable, "-c", code], env=env, check=True)
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
