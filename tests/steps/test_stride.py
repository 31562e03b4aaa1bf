"""Weinberg's stride (issue 12, item 8)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfsurvey.steps.stride import step_amplitudes, weinberg_stride


def _gait(amp, hz=1.8, seconds=30.0):
    t = np.arange(0, int(seconds * 1000), 10, dtype=np.int64)
    a = np.zeros((t.size, 3))
    a[:, 2] = 9.81 + amp * np.sin(2 * np.pi * hz * t / 1000.0)
    steps = np.arange(int(250 / hz), t[-1], int(1000 / hz), dtype=np.int64)
    return t, a, steps


def test_stride_grows_with_the_fourth_root_of_the_amplitude():
    s1 = weinberg_stride(*_gait(0.5), k=0.4)  # (amplitudes below g: |a| does not fold)
    s16 = weinberg_stride(*_gait(8.0), k=0.4)
    assert s16 / s1 == pytest.approx(2.0, rel=0.02)
    t, a, steps = _gait(2.0)
    amp = step_amplitudes(t, a, steps)
    assert 3.0 < np.nanmedian(amp) < 4.0  # 4 m/s^2 peak to peak, a little less low-passed
    assert weinberg_stride(t, a, steps, k=0.4) == pytest.approx(
        0.4 * np.nanmedian(amp) ** 0.25, rel=1e-9
    )


def test_stride_needs_steps_and_a_constant():
    t, a, steps = _gait(3.0)
    assert math.isnan(weinberg_stride(t, a, steps[:4], k=0.4))
    assert math.isnan(weinberg_stride(t, a, steps, k=0.0))
