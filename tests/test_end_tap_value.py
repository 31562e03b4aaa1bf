"""benchmarks/diagnostics/end_tap_value.py: the end-tap weight, and that the wrapped stage is put back.

The script's figures (issue 12's note) come from a real pipeline run; these tests pin the
two things that run relies on: the weight is the tap's Gaussian at its step only, and the
package's functions are restored however the block ends.
"""

from __future__ import annotations

import numpy as np
import pytest
from bldfixtures import make_building

import benchmarks.diagnostics.end_tap_value as et  # noqa: E402
import pfsurvey.filters.compass_hook as compass_hook
import pfsurvey.tasks.pf2 as pf2_stage


def test_end_tap_weighs_its_step_only_relative_to_the_nearest_particle():
    h = et.EndTapHook(row=5, x=10.0, y=0.0, sigma_m=1.0)
    x = np.array([10.0, 11.0, 40.0])
    y = np.zeros(3)
    assert h.active(5) and not h.active(4)
    assert h.weight(4, None, None, None, x, y, None) == pytest.approx(np.ones(3))
    assert h.weight(5, None, None, None, x, y, None) == pytest.approx([1.0, np.exp(-0.5), 0.0])
    # 30 m from every particle: still relative weights, not all zero
    w = h.weight(5, None, None, None, x + 30.0, y, None)
    assert w.max() == pytest.approx(1.0)


def test_end_taps_restore_the_stage_functions(tmp_path):
    bdir = tmp_path / "b"
    make_building(bdir, walks=("w1",))
    before = (pf2_stage.run_pf2, compass_hook.compass_hook_from_config)
    with pytest.raises(RuntimeError), et.end_taps(bdir, 1.0):
        assert pf2_stage.run_pf2 is not before[0]
        raise RuntimeError("a failed run")
    assert (pf2_stage.run_pf2, compass_hook.compass_hook_from_config) == before
