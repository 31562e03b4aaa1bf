"""Shared fixtures: a tiny hand-made building (no simulator needed)."""

from __future__ import annotations

from pathlib import Path

import pytest
from bldfixtures import make_building


@pytest.fixture
def tiny_building(tmp_path) -> Path:
    bdir = tmp_path / "bld"
    make_building(bdir)
    return bdir
