"""``status`` names every walk that is not ``ok``: the ambiguous ones as well as the lost."""

from __future__ import annotations

from pfsurvey.cli.artefacts import quality_lines


def _rec(walk, quality, reasons=(), heading="compass"):
    return {
        "stage": "quality",
        "state": "cached",
        "building": "B",
        "floor": "F1",
        "walk": walk,
        "quality": quality,
        "quality_reasons": list(reasons),
        "heading_source": heading,
    }


def test_status_names_the_ambiguous_and_the_lost_walks():
    recs = [
        _rec("w1", "ok"),
        _rec("w2", "ambiguous", ["second mode 0.6 of the first"]),
        _rec("w3", "lost", ["spread 9.0 m at the end"], heading="given"),
        {"stage": "pf2", "state": "cached", "building": "B", "floor": "F1", "walk": "w1"},
    ]
    lines = quality_lines(recs)
    assert lines[0] == "walk quality: ok 1, ambiguous 1, lost 1; heading source: compass 2, given 1"
    assert lines[1:] == [
        "  LOST B/F1/w3: spread 9.0 m at the end",
        "  AMBIGUOUS B/F1/w2: second mode 0.6 of the first",
    ]


def test_no_verdict_no_quality_lines():
    assert quality_lines([{"stage": "pf2", "state": "ok", "building": "B"}]) == []
