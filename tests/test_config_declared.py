"""Each config key is declared once (issue 26): default.toml is generated from the
declarations, the defaults and cache hashes did not move, ``--explain`` and the unit
conversion read the same metadata."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pfsurvey.config import (
    DEFAULT_TOML,
    UNLISTED,
    Config,
    ConfigError,
    KeyInfo,
    config_from_dict,
    default_toml,
    in_si,
    load_config,
    section_hash,
    section_keys,
    section_types,
)
from pfsurvey.config.explain import explain
from pfsurvey.config.jsonform import from_json_value

BEFORE = Path(__file__).parent / "data" / "config" / "defaults_before_declared.json"

#: keys whose defaults changed on purpose since BEFORE was recorded ("section.key": why);
#: a key added since needs no entry (only BEFORE's keys are compared)
CHANGED_ON_PURPOSE: dict[str, str] = {
    "pf2.n_max": "issue 25: 16433 with the lineage scheme (benchmarks/results/n_curve.md)",
}


def test_committed_default_toml_is_the_generated_one():
    assert DEFAULT_TOML.read_text(encoding="utf-8") == default_toml(), (
        "configs/default.toml is out of date: python -m pfsurvey.config --write-default"
    )


def test_check_entry_point_agrees():
    from pfsurvey.config.__main__ import main

    assert main(["--check"]) == 0


def test_generated_toml_loads_to_the_defaults():
    doc = tomllib.loads(default_toml())
    want = Config().to_dict()
    for sec, k in UNLISTED:
        del want[sec][k]
    assert doc == want
    assert load_config([DEFAULT_TOML]) == Config()


def test_defaults_and_hashes_equal_those_before_the_declarations():
    from pfsurvey.config import NEUTRAL

    before = json.loads(BEFORE.read_text())
    cfg = Config()
    assert set(before["values"]) <= set(cfg.to_dict())
    for sec, values in before["values"].items():
        now = cfg.to_dict()[sec]
        changed = {k for k in values if f"{sec}.{k}" in CHANGED_ON_PURPOSE}
        for k, v in values.items():
            if k not in changed:
                assert from_json_value(v) == now[k], f"{sec}.{k}"
        if changed:
            continue
        added = set(now) - set(values)
        if not added:  # the same keys with the same values: the same hashes
            assert section_hash(cfg.section(sec)) == before["section_hash"][sec], sec
        if all(NEUTRAL.get((sec, k), object()) == now[k] for k in added):
            # keys added at their neutral value keep every cache key
            assert section_hash(cfg.section(sec), sec) == before["cache_hash"][sec], sec


def test_every_key_declares_rule_unit_and_one_line_doc():
    for sec, typ in section_types().items():
        for name, (f, info) in section_keys(typ).items():
            where = f"{sec}.{name}"
            assert isinstance(info, KeyInfo), where
            assert info.doc and "\n" not in info.doc and len(info.doc) <= 120, where
            assert isinstance(info.unit, str) and isinstance(info.rule.describe(), str), where
            assert info.rule.check(f.default) is None, where  # the default obeys its rule
            if name.endswith("_deg"):
                assert info.unit == "deg", where


def test_the_notes_are_the_toml_comments():
    text = DEFAULT_TOML.read_text()
    assert "# ours: hard cap on particles per step (memory guard)." in text
    lines = text.splitlines()
    i = lines.index("n_max = 16433")
    assert lines[i - 1].startswith(
        "# of the CPU (1.9 against 5.7 s on a 10-minute walk). Was 32866"
    )


def test_explain_prints_default_unit_rule_doc_and_note():
    out = explain("pf2.n_max")
    assert out.splitlines()[0] == "pf2.n_max: hard cap on particles per generation"
    assert "default: 16433" in out and "unit:    particles" in out
    assert "rule:    a value >= 1" in out and "note:    ours: cap on particles" in out
    assert "radians" in explain("pf2.sigma_alpha_deg")
    assert "default: inf" in explain("pf2.parallel_room_radius_m")
    assert "a value > 0 (or inf)" in explain("pf2.parallel_room_radius_m")
    assert "one of pruning" not in explain("pf1.smoother")  # the rule lists every name
    assert "one of none, pruning, fl, ffbsi, ffbsm" in explain("pf1.smoother")
    with pytest.raises(ConfigError, match="unknown key"):
        explain("pf2.nmax")
    with pytest.raises(ConfigError, match="section.key"):
        explain("nmax")
    rows = explain("pf2").splitlines()
    assert rows[0] == "[pf2]" and len(rows) == 1 + len(section_keys(Config().pf2))
    assert any(r.split()[:3] == ["n_max", "16433", "particles"] for r in rows)


def test_cli_config_explain(tmp_path):
    from pfsurvey.cli import app

    r = CliRunner().invoke(app, ["config", "--explain", "steps.step_length_m"])
    assert r.exit_code == 0, r.output
    assert "steps.step_length_m: fixed step length l" in r.output and "unit:    m" in r.output
    r = CliRunner().invoke(app, ["config", "--explain", "steps.nope"])
    assert r.exit_code == 2 and "unknown key" in r.output


def test_in_si_converts_every_degree_key_by_its_unit():
    for sec, typ in section_types().items():
        cfg = Config().section(sec)
        si = in_si(cfg)
        for name, (_, info) in section_keys(typ).items():
            if info.unit == "deg":
                rad = name[: -len("_deg")] + "_rad"
                assert si[rad] == math.radians(getattr(cfg, name)) and name not in si
            elif info.unit == "deg/s":
                assert si[name[:-5] + "_rads"] == math.radians(getattr(cfg, name))
            else:
                assert si[name] == getattr(cfg, name)
    pf2 = in_si(load_config(sets=["pf2.sigma_alpha_deg=3.0"]).pf2)
    assert pf2["sigma_alpha_rad"] == math.radians(3.0)


def test_inherited_keys_keep_the_base_rule_with_their_own_default():
    from pfsurvey.config import FilterConfig, PF2Config, key_info

    assert key_info(PF2Config, "n_max").rule == key_info(FilterConfig, "n_max").rule
    assert PF2Config().n_max == 16433 and FilterConfig().n_max == 100000
    assert key_info(PF2Config, "n_max").note != key_info(FilterConfig, "n_max").note


def test_json_spelling_round_trips_and_old_infinity_still_reads():
    from pfsurvey.config import config_json

    text = json.dumps(config_json(Config()), allow_nan=False)
    assert '"parallel_room_radius_m": "inf"' in text
    assert config_from_dict(json.loads(text)) == Config()
    old = json.loads(json.dumps(Config().to_dict()))  # Python's default: Infinity
    assert config_from_dict(old) == Config()
    assert load_config(sets=['pf2.parallel_room_radius_m="inf"']) == Config()


def test_the_config_modules_examples_run():
    import doctest
    import importlib

    for name in ("keys", "jsonform", "units", "toml_text"):
        mod = importlib.import_module(f"pfsurvey.config.{name}")
        res = doctest.testmod(mod)
        assert res.attempted and not res.failed, name


def test_the_filter_specs_defaults_are_pf1s_declared_defaults():
    """`pfsurvey.filters.specs` keeps defaults for direct callers, taken from the ``[pf1]``
    and ``[steps]`` declarations; they must be what the builders give from those sections
    (so a changed default or unit cannot drift between the two)."""
    from pfsurvey.config import PF1Config, StepsConfig
    from pfsurvey.filters.specs import (
        InitSpec,
        KLDParams,
        RecoverySpec,
        SmootherParams,
        StepModel,
        filter_specs,
        smoother_params,
    )

    specs = filter_specs(PF1Config(), StepsConfig().step_length_m, 1.0, 2.0, None)
    assert specs.model == StepModel() and specs.kld == KLDParams()
    assert specs.init == InitSpec(1.0, 2.0) and specs.recovery == RecoverySpec()
    assert smoother_params(PF1Config()) == SmootherParams()
