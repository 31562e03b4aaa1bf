"""Every command's ``--help``: click-style value names, every option explained, BDIR before ART."""

from __future__ import annotations

import re

import pytest
import typer.main
from typer.testing import CliRunner

from pfsurvey.cli import app
from pfsurvey.cli.common import bdir_and_art

GROUP = typer.main.get_command(app)
COMMANDS = sorted(GROUP.commands)


def _help(*args: str) -> str:
    r = CliRunner().invoke(app, [*args, "--help"], env={"COLUMNS": "200", "TERM": "dumb"})
    assert r.exit_code == 0, r.output
    return r.output


@pytest.mark.parametrize("name", COMMANDS)
def test_help_names_values_as_click_does(name):
    out = _help(name)
    usage = next(line for line in out.splitlines() if "Usage:" in line)
    assert "{" not in usage, usage
    assert not re.search(r"<(list\[|bool>|str>|int>|path>)", out), out


@pytest.mark.parametrize("name", COMMANDS)
def test_every_argument_and_option_has_help(name):
    missing = [p.name for p in GROUP.commands[name].params if not getattr(p, "help", None)]
    assert not missing, f"{name}: no help for {missing}"


def test_a_stage_commands_summary_is_a_whole_sentence():
    out = _help("steps")
    assert "(the compass heading when walk.toml gives none)" in " ".join(out.split())


def test_scheduler_and_workers_show_their_defaults():
    out = " ".join(_help("run").split())
    assert "[default: (config run.scheduler = distributed)]" in out
    assert "[default: (config run.workers = 2)]" in out
    assert "[default: sync]" in " ".join(_help("steps").split())


def test_usage_names_building_directories_then_the_artefact_root():
    assert "run [OPTIONS] BDIR..." in _help("run")
    assert "locate [OPTIONS] BDIR ART" in _help("locate")
    assert "floor [OPTIONS] BDIR ART" in _help("floor")
    assert "import-gsd [OPTIONS] LOG... BDIR" in _help("import-gsd")
    assert "status [OPTIONS] ART" in _help("status")


def test_bdir_and_art_take_either_order(tmp_path):
    bdir, art = tmp_path / "B", tmp_path / "A"
    bdir.mkdir()
    art.mkdir()
    (bdir / "building.toml").write_text('id = "B"\n')
    assert bdir_and_art(bdir, art) == (bdir, art)
    assert bdir_and_art(art, bdir) == (bdir, art)  # the older ART BDIR order
    # neither is a building: the order given, and the command's own error names it
    assert bdir_and_art(art, tmp_path) == (art, tmp_path)


def test_locate_gives_the_same_answer_in_both_orders(tiny_building, tmp_path):
    art = tmp_path / "art"
    art.mkdir()
    new = CliRunner().invoke(app, ["locate", str(tiny_building), str(art), "--walk", "w1"])
    old = CliRunner().invoke(app, ["locate", str(art), str(tiny_building), "--walk", "w1"])
    assert new.exit_code == old.exit_code == 2
    assert new.output == old.output and "error:" in new.output
