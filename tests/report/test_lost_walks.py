"""A walk whose verdict is lost is drawn apart (grey, dashed) and is no coverage: its path
covers nothing and its survey points are not counted."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from shapely.geometry import LineString, box

import pfsurvey.report.collect as collect
from pfsurvey.floorplan.geojson import write_floorplan
from pfsurvey.report.figures_floor import floor_coverage, floor_walks
from pfsurvey.report.site import lost_note


@pytest.fixture
def floor(tmp_path) -> dict:
    fp = tmp_path / "floorplan.geojson"
    walkable = box(0, 0, 20, 5)
    write_floorplan(fp, walkable, [LineString(walkable.exterior.coords)], rooms=[])
    good = tmp_path / "good.parquet"
    lost = tmp_path / "lost.parquet"
    pd.DataFrame({"x_m": [1.0, 5.0], "y_m": [2.5, 2.5]}).to_parquet(good)
    pd.DataFrame({"x_m": [12.0, 19.0], "y_m": [2.5, 2.5]}).to_parquet(lost)
    return {"floorplan": str(fp), "image": None, "good": str(good), "lost": str(lost)}


def _job(floor, out: Path, **kw) -> dict:
    base = {"floorplan": floor["floorplan"], "image": None, "out": str(out)}
    return base | kw


def test_a_lost_path_covers_nothing(floor, tmp_path):
    alone = floor_coverage(
        _job(floor, tmp_path / "a.png", paths=[("g", floor["good"])], radius_m=2.0)
    )
    with_lost = floor_coverage(
        _job(
            floor,
            tmp_path / "b.png",
            paths=[("g", floor["good"])],
            lost_paths=[("l", floor["lost"])],
            radius_m=2.0,
        )
    )
    assert with_lost["coverage_share"] == pytest.approx(alone["coverage_share"])
    assert with_lost["lost_walks"] == ["l"] and alone["lost_walks"] == []
    assert (tmp_path / "b.png").stat().st_size > 0


def test_the_walks_figure_draws_lost_walks_apart(floor, tmp_path):
    paths = [("g", floor["good"]), ("l", floor["lost"])]
    res = floor_walks(_job(floor, tmp_path / "w.png", paths=paths, numbers={}, lost=["l"]))
    assert res == {"n_lost": 1}


def test_lost_walks_are_those_whose_verdict_is_lost(monkeypatch):
    class W:
        def __init__(self, walk, quality):
            self.walk, self.quality = walk, quality

    monkeypatch.setattr(collect, "walk_notes", lambda w: {"quality": w.quality})
    walks = [W("a", "ok"), W("b", "lost"), W("c", None), W("d", "ambiguous")]
    assert collect.lost_walks(walks) == {"b"}  # type: ignore[arg-type]


def test_the_coverage_box_names_the_lost_walks():
    assert lost_note(None) == "" and lost_note([]) == ""
    assert lost_note(["w<1>"]) == "; not counting 1 lost walk: w&lt;1&gt;"
    assert "2 lost walks" in lost_note(["a", "b"])


def test_a_floors_figures_get_no_lost_path_as_coverage_and_no_lost_survey_points(
    tmp_path, monkeypatch
):
    import pfsurvey.report.build as build

    class W:
        def __init__(self, walk):
            self.walk = walk
            self.published = {}
            for product in ("trajectories", "survey_points"):
                p = tmp_path / f"{product}-{walk}.parquet"
                p.write_bytes(b"x")
                self.published[product] = p

    walks = [W("good"), W("bad")]
    monkeypatch.setattr(build, "lost_walks", lambda ws: {"bad"})
    every, paths, lost, points = build.floor_inputs(tmp_path, walks)  # type: ignore[arg-type]
    assert [w for w, _ in every] == ["good", "bad"]
    assert [w for w, _ in paths] == ["good"] and [w for w, _ in lost] == ["bad"]
    assert [w for w, _ in points] == ["good"]
