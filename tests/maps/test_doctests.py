"""The runnable examples in the maps modules' docstrings (and the fingerprint database's)."""

from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize(
    "mod",
    ["maps.survey", "maps.grid", "maps.rss90", "pipeline.fingerprint_db"],
)
def test_docstring_examples(mod):
    m = importlib.import_module(f"pfsurvey.{mod}")
    res = doctest.testmod(m)
    assert res.attempted > 0 and res.failed == 0
