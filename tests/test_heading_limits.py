"""benchmarks/diagnostics/heading_limits.py: the oracles and the compass budget on walks with known errors.

Issue 12's "blocked" rests on these figures, so their arithmetic is pinned here: a
trajectory rotated (or scaled) about its start is undone exactly by the matching oracle,
and a compass with a constant per-walk error shows up as the compass's own error while the
estimate that followed it leaves nothing for the compass to say.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import benchmarks.diagnostics.heading_limits as hl


def _walk(i: int, rot_deg: float = 0.0, scale: float = 1.0, compass_err_deg: float = 0.0):
    """A 40 m walk east along y = 0 (waypoints every 5 m, 1 m/s, a step every 0.5 s).

    PF2 is the truth rotated by ``rot_deg`` and scaled by ``scale`` about the start; the
    compass reads the true heading plus ``compass_err_deg`` and the PDR heading follows it.
    """
    t_wp = np.arange(0, 40_001, 5_000)
    truth = pd.DataFrame({"t_ms": t_wp, "x_m": t_wp / 1000.0, "y_m": np.zeros(t_wp.size)})
    t = np.arange(0, 40_001, 500)
    z = scale * np.exp(1j * math.radians(rot_deg)) * (t / 1000.0)
    pf2 = pd.DataFrame({"t_ms": t, "x_m": z.real, "y_m": z.imag})
    err = math.radians(compass_err_deg)
    steps = pd.DataFrame(
        {"t_ms": t, "heading_rad": np.full(t.size, err), "compass_rad": np.full(t.size, err)}
    )
    return {
        "walk": f"w{i}",
        "wd": Path("/nonexistent"),
        "pdr": steps,
        "final": pf2,
        "truth": truth,
        "t0": i * 100_000,
        "field_ut": 45.0 + i,
    }


def test_oracles_undo_a_rotation_and_a_scale_about_the_start():
    o = hl.oracles([_walk(0, rot_deg=20.0)])
    assert o["as run"].max() == pytest.approx(2 * 40 * math.sin(math.radians(10)), rel=1e-6)
    assert o["rotation"].max() < 1e-9 and o["both"].max() < 1e-9
    assert o["scale"].max() > 1.0  # a scale cannot undo a rotation
    o = hl.oracles([_walk(0, scale=1.1)])
    assert o["as run"].max() == pytest.approx(4.0)
    assert o["scale"].max() < 1e-9 and o["rotation"].max() == pytest.approx(4.0)


@pytest.mark.filterwarnings("ignore:An input array is constant")  # equal walks: rho undefined
def test_compass_budget_puts_a_followed_compass_error_on_the_compass():
    errs = [12.0, -7.0, 3.0, 20.0]
    cb = hl.compass_budget([_walk(i, compass_err_deg=e) for i, e in enumerate(errs)])
    assert cb["walks"] == 4
    assert np.sort(cb["compass"]) == pytest.approx(np.sort(np.abs(errs)))
    assert np.sort(cb["pdr"]) == pytest.approx(np.sort(np.abs(errs)))
    assert np.max(cb["left"]) < 1e-9  # the estimate took everything the compass said
    assert set(cb["rho"]) == {"residual spread", "field strength off the floor's", "step count"}
