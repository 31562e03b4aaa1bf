"""The runnable examples in the maps modules' docstrings."""

from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize("mod", ["survey", "grid", "rss90", "fingerprints"])
def test_docstring_examples(mod):
    m = importlib.import_module(f"pfsurvey.maps.{mod}")
    res = doctest.testmod(m)
    assert res.attempted > 0 and res.failed == 0
