"""benchmarks/speed/bench_peer.py's conventional filter on a tiny corridor: it runs, and it
kills the particles whose move crosses a wall (the timing run is the benchmark itself)."""

from __future__ import annotations

import importlib.util
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("particles")
shapely = pytest.importorskip("shapely")

from pfsurvey.filters.specs import InitSpec, StepModel  # noqa: E402

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "speed" / "bench_peer.py"
_spec = importlib.util.spec_from_file_location("bench_peer", _PATH)
bp = importlib.util.module_from_spec(_spec)
sys.modules["bench_peer"] = bp  # its dataclass looks its module up
# the script pins NUMBA_NUM_THREADS & co. to 1 when imported (as a script must, before numba
# starts); in the test process numba's threads may already run with another count, and a
# changed variable makes numba's next config reload fail: put the environment back
_THREAD_VARS = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
_saved = {v: os.environ.get(v) for v in _THREAD_VARS}
try:
    _spec.loader.exec_module(bp)
finally:
    for _v, _val in _saved.items():
        if _val is None:
            os.environ.pop(_v, None)
        else:
            os.environ[_v] = _val

# a 10 m x 2 m corridor, closed at x = 5 by a wall across it
WALLS = np.array(
    [[0, 0, 10, 0], [10, 0, 10, 2], [10, 2, 0, 2], [0, 2, 0, 0], [5, 0, 5, 2]], np.float64
)


def _peer(n: int = 200) -> bp.PeerFilter:
    model = StepModel(0.75, 0.1, math.radians(0.5))
    init = InitSpec(1.0, 1.0, 0.5, 0.0, math.radians(2.0))
    return bp.PeerFilter(WALLS, shapely.box(0, 0, 10, 2), model, init, n)


def test_crosses_is_shapely_intersects_on_the_moves():
    pf = _peer()
    x0, y0 = np.array([4.0, 1.0, 4.5, 6.0]), np.array([1.0, 1.0, 1.0, 1.0])
    x1, y1 = np.array([6.0, 2.0, 5.0, 7.0]), np.array([1.0, 1.0, 1.5, 1.0])
    assert pf.crosses(x0, y0, x1, y1).tolist() == [True, False, True, False]


def test_peer_filter_runs_and_stops_at_the_wall():
    pf = _peer()
    np.random.seed(0)
    tr = pf.run(np.zeros(15), np.random.default_rng(0))  # 14 steps east: ~10 m of walking
    assert tr.x.shape == tr.y.shape == (15,)
    assert tr.support[-1] > 0 and (tr.support >= 1).all()
    assert np.all(tr.x < 5.0) and np.all((tr.y > 0) & (tr.y < 2))
    assert tr.x[-1] > 4.0 and tr.depleted > 0  # up to the wall, then it stands
    assert bp.matches(1.1, 1.0) and not bp.matches(1.5, 1.0) and bp.matches(0.35, 0.3)
