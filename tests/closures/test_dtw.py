"""OBE-DTW equals dtw-python's asymmetric open-begin-end alignment (distance and path).

dtw-python (GPL) is the oracle here only; the package never imports it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pfsurvey.closures.dtw import obe_dtw
from pfsurvey.closures.magnetic import mag_features, resample_bins

dtw_python = pytest.importorskip("dtw")

REPO = Path(__file__).resolve().parents[2]
TRACE_DIRS = [REPO / "tests/data/ilc20/site1/F1/path_data_files"]


def _oracle(q, r):
    return dtw_python.dtw(q, r, step_pattern=dtw_python.asymmetric, open_begin=True, open_end=True)


def _same(q, r):
    a, b = obe_dtw(q, r), _oracle(q, r)
    assert a.distance == pytest.approx(b.distance, rel=1e-12, abs=1e-12)
    assert a.normalized_distance == pytest.approx(b.normalizedDistance, rel=1e-12, abs=1e-12)
    np.testing.assert_array_equal(a.index1, b.index1)
    np.testing.assert_array_equal(a.index2, b.index2)
    assert a.jmin == b.jmin
    return a


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize(
    "n,m,k", [(1, 5, 1), (7, 7, 1), (25, 60, 1), (60, 200, 1), (30, 80, 2), (15, 40, 3)]
)
def test_random_sequences(seed, n, m, k):
    rng = np.random.default_rng(1000 * seed + n)
    q = rng.normal(size=(n, k))
    r = rng.normal(size=(m, k))
    _same(q[:, 0] if k == 1 else q, r[:, 0] if k == 1 else r)


@pytest.mark.parametrize("seed", range(20))
def test_ties_break_like_the_oracle(seed):
    # small integer alphabets give many exactly equal costs: the path must still agree
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 30))
    q = rng.integers(0, 3, n).astype(float)
    r = rng.integers(0, 3, int(rng.integers(n, 3 * n))).astype(float)
    _same(q, r)


def test_subsequence_is_found():
    rng = np.random.default_rng(3)
    r = rng.normal(size=120).cumsum()
    q = r[40:70] + rng.normal(0, 0.01, 30)
    res = _same(q, r)
    assert abs(res.index2[0] - 40) <= 1 and abs(res.index2[-1] - 69) <= 1


def _real_trace() -> Path:
    for d in TRACE_DIRS:
        files = sorted(d.glob("*.txt")) if d.is_dir() else []
        if files:
            return files[0]
    pytest.skip("no ILC20 walk available")


def test_real_magnetic_sequences():
    from pfsurvey.io.ilc import parse_trace

    tr = parse_trace(_real_trace())
    assert tr.mag is not None
    t, xyz = tr.mag
    ts, xs = resample_bins(t, xyz, 10.0)
    f = mag_features(ts, xs, "magnitude")[:, 0]
    assert len(f) > 150
    _same(f[50:100], f[20:160])  # overlapping windows: a true match inside
    _same(f[:40], f[len(f) // 2 :])  # disjoint windows
    acc_t, acc = tr.accel
    comp = mag_features(ts, xs, "components", t_acc_ms=acc_t, acc=acc)
    _same(comp[60:90], comp[10:150])  # multivariate, Euclidean local distance


def test_bad_input():
    with pytest.raises(ValueError):
        obe_dtw(np.zeros(0), np.zeros(3))
    with pytest.raises(ValueError):
        obe_dtw(np.zeros((3, 2)), np.zeros((4, 1)))
