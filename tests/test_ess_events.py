"""benchmarks/diagnostics/ess_events.py: its wrapper of the lineage scheme's plan records the
ESS of the weights as they were before the plan split them, and leaves the plan as it was."""

from __future__ import annotations

import numpy as np

import benchmarks.diagnostics.ess_events as ee
from pfsurvey.filters import lineage


def test_records_the_ess_before_the_split_and_whether_it_resampled():
    plan = lineage.plan_generation
    events: list[tuple[float, bool]] = []
    undo = ee.record_ess(events)
    try:
        w = np.array([4.0, 1.0, 1.0, 0.0, 2.0])  # ESS 64 / 22 = 2.91
        ess = w.sum() ** 2 / (w**2).sum()
        chosen, uniform = lineage.plan_generation(w.copy(), 6, False, 0.25, 0.3)
        assert not uniform and chosen.size == 6  # 2.91 >= 0.25 x 6: kept, 2 refilled
        lineage.plan_generation(w.copy(), 6, False, 0.75, 0.3)  # 2.91 < 4.5: resampled
        lineage.plan_generation(np.ones(4), 6, True, 0.5, 0.3)  # equal weights: not counted
    finally:
        undo()
    assert lineage.plan_generation is plan
    assert [e[1] for e in events] == [False, True, False]
    assert np.isclose(events[0][0], ess / 6) and np.isclose(events[1][0], ess / 6)
    assert np.isnan(events[2][0])
