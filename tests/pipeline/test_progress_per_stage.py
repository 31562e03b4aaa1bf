"""Progress comes per stage, not per unit: a distributed worker reports each task as it
ends, and the display hears of every task exactly once."""

from __future__ import annotations

from pfsurvey.pipeline.graph import PROGRESS_KEYS, _Reported, _tell_progress, run_pipeline


def test_each_task_is_told_once_whether_by_event_or_by_result():
    told: list[dict] = []
    r = _Reported(told.append)
    r.event((1.0, {"tid": "a", "stage": "pf1", "status": "ok"}))
    r.tell("a", {"stage": "pf1", "status": "ok"})  # the unit's result, later
    r.event((2.0, {"tid": "a", "stage": "pf1", "status": "ok"}))  # a retried unit's event
    r.tell("b", {"stage": "pf2", "status": "ok"})
    r.event("not an event")
    assert [t["stage"] for t in told] == ["pf1", "pf2"]


def test_outside_a_worker_telling_progress_does_nothing():
    _tell_progress("a", {"stage": "pf1"})  # no dask worker here: no error, nothing sent


class _Recorder:
    def __init__(self):
        self.updates: list[dict] = []

    def start(self, tasks):
        self.planned = [t.id for t in tasks]

    def update(self, rec):
        self.updates.append(rec)

    def finish(self):
        pass


def test_a_distributed_run_reports_every_task_once(tiny_building, tmp_path):
    prog = _Recorder()
    res = run_pipeline(  # a toy stage another test registered stays unknown to the workers
        [tiny_building],
        tmp_path / "A",
        scheduler="distributed",
        workers=1,
        progress=prog,
        stages=["survey_points"],
    )
    assert res.ok, [(r["stage"], r["error"]) for r in res.failed]
    seen = [(u["stage"], u.get("walk")) for u in prog.updates]
    assert len(seen) == len(set(seen)) == len(prog.planned)
    assert {"stage", "status"} <= set(PROGRESS_KEYS)
