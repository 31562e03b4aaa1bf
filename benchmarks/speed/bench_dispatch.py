"""The filter's fixed cost a step: kernel dispatch and the step loop's Python (issue 25).

    python -m benchmarks.speed.bench_dispatch [--steps 2000] [--particles 16] [--repeat 5]

A cloud of ``--particles`` (KLD n_min = n_max) walks ``--steps`` straight steps down a long
corridor, so the kernels' own work is near nothing and a step's time is what every step
pays whatever its size: numba dispatch of the step's kernels and the Python around them.
Runs on a tree from before issue 25 too (``PYTHONPATH=OLD_TREE``: the per-step table only),
for before / after side by side. Prints CPU seconds per step (`time.process_time`, best and median of ``--repeat`` runs)
for both generation schemes, with and without a hook (`pfsurvey.filters.model.WeightTerm`
that weighs every step, so that the unfused path runs), and the dispatch cost of one call
of `pfsurvey.filters.kernels.propagate` (m = 0: nothing but dispatch, best of 5 x 20,000
calls) with its structs as plain tuples (as the filter passes them) and as the named tuples,
against an njit function of the 26 positional arguments it took before issue 25 (same
types, same arrays, an empty body), each with a plain numpy Generator and with
`pfsurvey.filters.kernels.kernel_rng`'s.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import time

import numba
import numpy as np
import shapely

from pfsurvey.filters.buffers import CandidateBatch
from pfsurvey.filters.run import run_filter
from pfsurvey.filters.specs import InitSpec, KLDParams
from pfsurvey.floorplan.model import Floorplan

try:  # the filter core of issue 25; a tree before it runs the per-step table only
    from pfsurvey.filters import kernels
    from pfsurvey.filters.model import WeightTerm as _Base

    HAVE_STRUCTS = hasattr(kernels, "plain")
except ImportError:
    _Base, HAVE_STRUCTS = object, False  # type: ignore[assignment,misc]


class _Flat(_Base):  # type: ignore[valid-type,misc]
    """Weighs every step 1 (the unfused path's fixed cost)."""

    def weight(self, t, parent, x0, y0, x, y, theta):
        return np.ones(np.asarray(x).size)

    def accept(self, t, parent, x, y, theta):
        return None


def _corridor(length_m: float) -> Floorplan:
    """A 4 m wide corridor ``length_m`` long, walled all round."""
    x, y = length_m, 4.0
    walls = np.array([[0, 0, x, 0], [x, 0, x, y], [x, y, 0, y], [0, y, 0, 0]], np.float64)
    return Floorplan(shapely.box(0.0, 0.0, x, y), walls)


@numba.njit(cache=True)
def _takes_rng(rng, x):  # pragma: no cover - compiled
    return x[0]


@numba.njit(cache=True)
def _takes_array(x):  # pragma: no cover - compiled
    return x[0]


@numba.njit(cache=True)
def _flat26(
    rng,
    m,
    off,
    px,
    py,
    pth,
    pl,
    prob,
    table,
    dtheta,
    own,
    l0,
    sl,
    sdrift,
    sth,
    bxy,
    bth,
    x0,
    y0,
    x,
    y,
    th,
    ln,
    par,
    keys,
    given,
):  # pragma: no cover - compiled
    return m


def _dispatch_rows(n: int) -> list[tuple[str, float]]:
    """(call, us a call) of `propagate` (structs) and of `_flat26` (the old argument list)."""
    from pfsurvey.filters.kernels import (
        Ancestors,
        Candidates,
        Cloud,
        kernel_rng,
        move_params,
        plain,
        propagate,
    )
    from pfsurvey.filters.specs import StepModel

    b = CandidateBatch(n)
    z = np.zeros(n)
    prev = Cloud(z, z.copy(), z.copy(), np.full(n, 1.0 / n), np.zeros(n, np.int32), z.copy())
    anc = Ancestors(np.empty(0), np.empty(0, np.int64), np.arange(n, dtype=np.int64))
    mp = move_params(StepModel(), KLDParams(), 0.0)
    out = Candidates(*b.candidates())
    flat = (prev.x, prev.y, prev.th, prev.ln, anc.prob, anc.alias, *mp[:2], *mp[2:])
    outs = (b.x0, b.y0, b.x, b.y, b.th, b.ln, b.parent, b.keys, anc.given)
    structs = plain(prev, anc, mp, out)
    rows = []
    for label, rng in (
        ("numpy Generator", np.random.default_rng(0)),
        ("kernel_rng", kernel_rng(np.random.default_rng(0))),
    ):
        calls = (
            (
                "propagate, plain-tuple structs (as the filter calls it)",
                lambda r: propagate(r, 0, 0, *structs),
            ),
            (
                "propagate, the named tuples themselves",
                lambda r: propagate(r, 0, 0, prev, anc, mp, out),
            ),
            ("26 positional arguments (before issue 25)", lambda r: _flat26(r, 0, 0, *flat, *outs)),
        )
        for name, f in calls:
            rows.append((f"{name}, {label}", _per_call_us(lambda f=f, rng=rng: f(rng))))
    return rows


def _per_call_us(f, n: int = 20000, repeat: int = 5) -> float:
    """Best of ``repeat`` means over ``n`` calls, CPU us."""
    f()
    best = math.inf
    for _ in range(repeat):
        t0 = time.process_time()
        for _ in range(n):
            f()
        best = min(best, (time.process_time() - t0) / n * 1e6)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--particles", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    T = args.steps
    fp = _corridor(1.0 * T + 20.0)
    dth = np.zeros(T)
    init = InitSpec(5.0, 2.0, 0.3, 0.0, math.radians(2.0))
    n = args.particles
    print(
        f"# fixed cost a filter step ({platform.node()}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load {os.getloadavg()[0]:.2f})\n"
    )
    print(f"{T} steps, {n} particles; CPU us a step (best / median of {args.repeat})\n")
    print("| scheme | hook | best us | median us |\n|---|---|---|---|")
    for scheme in ("paper", "lineage"):
        kld = KLDParams(n_min=n, n_max=n, resampling=scheme)
        for hook in (None, _Flat()):

            def run(kld=kld, hook=hook):
                return run_filter(dth, fp, np.random.default_rng(0), kld=kld, init=init, hook=hook)

            run()  # JIT warm-up
            times = []
            for _ in range(args.repeat):
                t0 = time.process_time()
                run()
                times.append((time.process_time() - t0) / (T - 1) * 1e6)
            name = "none" if hook is None else "weighs every step"
            print(f"| {scheme} | {name} | {min(times):.1f} | {statistics.median(times):.1f} |")
    if HAVE_STRUCTS:
        print("\n| one kernel call (m = 0) | us |\n|---|---|")
        for label, us in _dispatch_rows(n):
            print(f"| {label} | {us:.2f} |")
    x = np.zeros(3)
    rng = np.random.default_rng(0)
    print(
        f"\none njit call: with a numpy Generator argument {_per_call_us(lambda: _takes_rng(rng, x)):.1f} us,"
        f" with one array {_per_call_us(lambda: _takes_array(x)):.1f} us"
    )


if __name__ == "__main__":
    main()
