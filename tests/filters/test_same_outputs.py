"""PF1 and PF2 give bit-identical outputs for the same seed as the recorded reference runs.

The recording was made before issue 14's refactor of the filter core (see
`reference_runs`); a refactor that changes the random-number consumption or the arithmetic
of any step fails here. The float results depend on numpy's and numba's arithmetic, so a
new numpy/numba (or another CPU architecture) may need a deliberate re-recording.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_runs import (
    RECORDING,
    VERSIONS_KEY,
    arithmetic_versions,
    flatten,
    reference_runs,
    same_as_recorded,
)


@pytest.fixture(scope="module")
def runs():
    return flatten(reference_runs())


@pytest.fixture(scope="module")
def recorded():
    with np.load(RECORDING) as z:
        return {k: z[k] for k in z.files}


#: recorded scenarios no longer run: the own-length step model lost its config keys
#: (pf1/pf2.length_*, experiment keys that were off) when they left default.toml
RETIRED = ("pf1_own_length/", "pf2_loop_own_length/")


def test_the_same_runs_and_tables_as_recorded(runs, recorded):
    assert sorted(runs) == sorted(
        k for k in recorded if not k.startswith(RETIRED) and k != VERSIONS_KEY
    )


@pytest.mark.parametrize(
    "run",
    [
        "pf1_compass",
        "pf1_uniform",
        "pf2_loop",
        "pf2_recovery",
        "pf2_loop_lineage",
        "pf2_recovery_lineage",
        "filter_off_floor",
        "filter_recovery",
    ],
)
def test_identical_outputs_for_the_same_seed(runs, recorded, run):
    keys = sorted(k for k in recorded if k.startswith(run + "/"))
    assert keys
    exact = str(recorded.get(VERSIONS_KEY)) == arithmetic_versions()
    for k in keys:
        got, want = runs[k], recorded[k]
        assert got.dtype == want.dtype, k
        assert same_as_recorded(k, got, want, exact), f"{k} differs from the recording"
