"""Room accuracy in `pfsurvey.trajectory_accuracy`: per step, and with the door-crossing tolerance."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pfsurvey.trajectory_accuracy import DOOR_TOL_MS, _room_accuracy, room_hits, truth_rooms


class _TwoRooms:
    """Room "A" for x < 5 m, "B" for 5 <= x < 20 m, "C" beyond (never visited)."""

    def room_of(self, x, y):
        return np.where(x < 5.0, "A", np.where(x < 20.0, "B", "C")).astype(object)


def _walk(shift_m=0.0, far_from=None):
    t = np.arange(0, 10_001, 100, dtype=np.int64)  # 1 m/s along x, door at x = 5 m (t = 5 s)
    truth = pd.DataFrame(
        {"t_ms": t, "x_m": t / 1000.0, "y_m": 0.0, "room": np.where(t / 1000.0 < 5.0, "A", "B")}
    )
    x = t / 1000.0 + shift_m
    if far_from is not None:
        x = np.where(t >= far_from, 25.0, x)
    return pd.DataFrame({"t_ms": t, "x_m": x, "y_m": 0.0}), truth


def test_door_crossing_a_step_early_is_wrong_per_step_but_right_with_the_tolerance():
    est, truth = _walk(shift_m=0.4)  # the estimate crosses the door 400 ms early
    per_step = _room_accuracy(est, truth, _TwoRooms())
    assert per_step == pytest.approx(1 - 4 / 101)
    assert _room_accuracy(est, truth, _TwoRooms(), DOOR_TOL_MS) == 1.0


def test_a_room_never_visited_stays_wrong_with_the_tolerance():
    est, truth = _walk(far_from=9000)  # the last 11 points in room "C"
    assert _room_accuracy(est, truth, _TwoRooms(), DOOR_TOL_MS) == pytest.approx(1 - 11 / 101)


def test_no_rooms_no_figure():
    est, truth = _walk()
    assert _room_accuracy(est, truth.drop(columns="room"), _TwoRooms()) is None
    assert _room_accuracy(est, truth, None, DOOR_TOL_MS) is None


def test_true_positions_between_truth_samples_score_every_step():
    # steps at times between the 10 Hz truth samples; the true position at those times is
    # in room A just before the door (x = 4.97 m at t = 4970 ms), though the next truth
    # sample (t = 5000 ms, x = 5.0 m) is already in room B
    _, truth = _walk()
    t = np.arange(70, 10_000, 100, dtype=np.int64)
    x = t / 1000.0
    rooms = _TwoRooms().room_of(x, 0 * x)
    assert room_hits(t, rooms, truth, fp=_TwoRooms()).all()
    assert room_hits(t, rooms, truth).sum() == t.size - 1  # sample labels only: 4970 ms
    assert truth_rooms(np.array([4970]), truth, _TwoRooms()).tolist() == ["A"]
    # without a floorplan: the nearest sample's label (4970 -> the 5000 ms sample, B)
    assert truth_rooms(np.array([4970, 4930]), truth).tolist() == ["B", "A"]


def test_evaluate_examples():
    import doctest

    import pfsurvey.trajectory_accuracy as ev

    res = doctest.testmod(ev)
    assert res.attempted > 0 and res.failed == 0


def test_given_checkins_are_not_scored(tmp_path):
    """A real ILC20 walk with every second waypoint given as a check-in is scored on the
    other waypoints only, so its figures are not flattered by the taps it was given."""
    from pathlib import Path

    from pfsurvey.io.checkins import read_checkins
    from pfsurvey.io.ilc import import_ilc
    from pfsurvey.pipeline.graph import run_pipeline
    from pfsurvey.trajectory_accuracy import evaluate

    src = Path(__file__).resolve().parent / "data" / "ilc20" / "site2" / "F8"
    bdir, art = tmp_path / "B", tmp_path / "A"
    rep = import_ilc(src, bdir, workers=1, checkins="every:2")
    res = run_pipeline([bdir], art, scheduler="sync", stages=["pf2"])
    assert res.ok, [r["error"] for r in res.failed]
    walks = {e["walk"]: e for e in evaluate(art)["walks"] if e["method"] == "pf2"}
    for w in rep.imported:
        given = len(read_checkins(bdir / "walks" / w / "checkins.parquet"))
        n_truth = len(pd.read_parquet(bdir / "walks" / w / "truth.parquet"))
        assert walks[w]["given_checkins"] == given > 0
        assert walks[w]["n"] <= n_truth - given
