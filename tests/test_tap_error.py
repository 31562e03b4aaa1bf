"""benchmarks/diagnostics/tap_error.py and chains.py: the measurements behind the check-in defaults.

The figures come from real pipeline runs; these pin the geometry on walks whose answer is
known: a trajectory that is the waypoints rotated and scaled leaves no similarity residual,
a turn tapped late shows its delay, and a chain's own error is interpolated in time.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import benchmarks.diagnostics.chains as ch
import benchmarks.diagnostics.tap_error as te


def _l_walk(delay_s: float = 0.0) -> dict:
    """An L walk at 1 m/s: 20 s east, 20 s north; waypoints every 5 s (the corner at 20 s
    tapped ``delay_s`` late), steps every 0.5 s with their heading."""
    ts = np.arange(0, 40.01, 0.5)
    xy = np.where(ts[:, None] <= 20, np.c_[ts, 0 * ts], np.c_[20 + 0 * ts, ts - 20])
    heading = np.where(ts <= 20, 0.0, np.pi / 2)
    steps = pd.DataFrame({"t_ms": ts * 1000, "t_event_ms": ts * 1000, "heading_rad": heading})
    tw = np.arange(0, 40.01, 5.0)
    wp = np.where(tw[:, None] <= 20, np.c_[tw, 0 * tw], np.c_[20 + 0 * tw, tw - 20])
    tw_stamp = tw + np.where(tw == 20, delay_s, 0.0)
    truth = pd.DataFrame({"t_ms": tw_stamp * 1000, "x_m": wp[:, 0], "y_m": wp[:, 1]})
    # PF2: the true path rotated by 10 deg and scaled by 1.1 about the start
    z = (xy[:, 0] + 1j * xy[:, 1]) * 1.1 * np.exp(1j * np.radians(10))
    pf2 = pd.DataFrame({"t_ms": ts * 1000, "x_m": z.real, "y_m": z.imag})
    return {"pdr": steps, "truth": truth, "final": pf2}


def test_similarity_takes_out_rotation_and_scale():
    e = te.place_errors(_l_walk())
    rss, n = e["sim"]
    assert n == 8 and rss == pytest.approx(0.0, abs=1e-18)
    assert e["as_is"].max() > 3.0  # as is, PF2's rotation and scale are all there
    assert e["shift"].min() <= e["as_is"].min()


def test_a_late_or_early_corner_tap_shows_its_offset():
    # the step at 20.5 s is the first heading north; its heading stands at 20.25 s (the
    # middle of its two detections), the one before at 19.75 s: the turn is at 20.0 s
    for delay in (0.8, -0.6):
        off = te.corner_offsets(_l_walk(delay_s=delay))
        assert off.size == 1 and off[0] == pytest.approx(delay, abs=1e-6)


def test_chain_own_error_is_interpolated_in_time(tmp_path):
    from pfsurvey.io.building import walk_dir, write_truth
    from pfsurvey.io.chains import Chain

    bdir = tmp_path / "B"
    for w, rows in (
        ("a", {"t_ms": [0, 10_000], "x_m": [0.0, 0.0], "y_m": [0.0, 0.0]}),
        ("b", {"t_ms": [14_000, 20_000], "x_m": [4.0, 9.0], "y_m": [0.0, 0.0]}),
    ):
        walk_dir(bdir, w).mkdir(parents=True)
        write_truth(walk_dir(bdir, w) / "truth.parquet", pd.DataFrame(rows))
    # a ends at 12 s: half way between its last waypoint (10 s, x 0) and b's first (14 s, x 4)
    c = Chain("a", "b", "F1", "p", 2.0, 12_000, 4.0, 0.0)
    dist, err = ch.chain_geometry(bdir, [c])
    assert dist.tolist() == [4.0] and err == pytest.approx([2.0])
