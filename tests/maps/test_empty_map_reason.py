"""A floor without a map says why: the threshold's key, what was heard, and what to do."""

from __future__ import annotations

import pandas as pd

from pfsurvey.pipeline.store import Manifest
from pfsurvey.report.stage_figures import no_map_html, no_map_reasons
from pfsurvey.tasks.gpmap import empty_map_reason


def _readings(counts: dict[str, int], walks: int = 2) -> pd.DataFrame:
    rows = [(b, i % walks) for b, n in counts.items() for i in range(n)]
    return pd.DataFrame(rows, columns=["bssid", "walk"])


def test_the_reason_names_the_key_the_best_count_and_the_fix():
    why = empty_map_reason(_readings({"aa": 17, "bb": 3}), 20)
    assert "gpmap.min_points = 20" in why
    assert "aa, at 17" in why and "2 access points" in why and "from 2 walks" in why
    assert "--set gpmap.min_points=17" in why and "survey more" in why


def test_without_wifi_only_more_survey_helps():
    why = empty_map_reason(pd.DataFrame({"bssid": []}), 20)
    assert "no WiFi reading at all" in why and "--set" not in why and "survey more" in why
    assert "--set" not in empty_map_reason(_readings({"aa": 1}), 20)


def test_the_floor_page_shows_each_empty_maps_reason():
    def rec(notes):
        m = Manifest.__new__(Manifest)
        object.__setattr__(m, "notes", notes)
        return {"manifest": m}

    stages = {"gpmap": rec({"empty_reason": "no map: <why>"}), "gpmap_ref": rec({"n_aps": 3})}
    assert no_map_reasons(stages) == ["no map: <why>"]
    assert "no map: &lt;why&gt;" in no_map_html(stages)
    assert no_map_html({"gpmap": rec({})}) == "" and no_map_html({}) == ""
