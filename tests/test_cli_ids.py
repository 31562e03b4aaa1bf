"""Issue 24 item 13: every id from the command line (walk, floor, building, stage, table) is
validated before any work: exit 2 naming the option, nothing read or written outside."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from pfsurvey.cli import app

runner = CliRunner()

ESCAPE = "../../B1/walks/w1"


def _cases(b: str, a: str) -> list[tuple[list[str], str]]:
    return [
        (["run", b, "--out", a, "--walk", ESCAPE], "--walk"),
        (["run", b, "--out", a, "--walk", "w1", "--walk", ".."], "--walk"),
        (["run", b, "--out", a, "--force", "../ingest"], "--force"),
        (["run", b, "--out", a, "--walk", ESCAPE, "--dry-run"], "--walk"),
        (["steps", b, "--out", a, "--walk", ESCAPE], "--walk"),
        (["survey-points", b, "--out", a, "--walk", "w1/../../x"], "--walk"),
        (["locate", a, b, "--walk", ESCAPE], "--walk"),
        (["locate", a, b, "--walk", "w1", "--floor", "../F1"], "--floor"),
        (["floor", a, b, "--walk", ESCAPE], "--walk"),
        (["import-ilc", b, a, "--building", "../b"], "--building"),
        (["import-ilc", b, a, "--floor", "F1/x"], "--floor"),
        (["show", a, "--building", ".."], "--building"),
        (["show", a, "--floor", "../F1"], "--floor"),
        (["show", a, "--walk", ESCAPE], "--walk"),
        (["show", a, "--stage", "../ingest"], "--stage"),
        (["show", a, "--stage", "ingest", "--table", "../../x"], "--table"),
    ]


@pytest.mark.parametrize("i", range(len(_cases("b", "a"))))
def test_bad_ids_exit_2_naming_the_option(tiny_building, tmp_path, i):
    art = tmp_path / "art"
    args, option = _cases(str(tiny_building), str(art))[i]
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert f"error: {option}: invalid" in r.output
    assert not art.exists()  # no work began
