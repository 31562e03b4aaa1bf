"""Config: default.toml documents exactly the dataclass defaults; strict overrides."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

from pfsurvey.config import DEFAULT_TOML, UNLISTED, Config, ConfigError, load_config, section_hash


def test_default_toml_equals_dataclass_defaults():
    doc = tomllib.loads(DEFAULT_TOML.read_text())
    want = Config().to_dict()
    for sec, key in UNLISTED:  # benchmark-only experiment keys: accepted, not listed
        assert key not in doc.get(sec, {})
        del want[sec][key]
    assert doc == want
    assert load_config([DEFAULT_TOML]) == Config()


def test_unlisted_keys_are_still_compared_by_their_benchmark():
    from pathlib import Path

    root = Path(DEFAULT_TOML).parents[1]
    for (sec, key), script in UNLISTED.items():
        assert key in (root / script).read_text(), (sec, key, script)
        assert load_config(sets=[f"{sec}.{key}=0"]) == Config()


def test_every_default_key_is_commented():
    lines = DEFAULT_TOML.read_text().splitlines()
    for i, line in enumerate(lines):
        if "=" in line and not line.lstrip().startswith("#") and not line.startswith("["):
            # the line above (or a run of comments above) documents the key's source
            j = i - 1
            while j >= 0 and "=" in lines[j] and not lines[j].lstrip().startswith("#"):
                j -= 1
            assert j >= 0 and lines[j].lstrip().startswith("#"), f"undocumented key: {line}"


def test_paper_parameters():
    c = Config()
    assert c.steps.step_length_m == 0.75
    assert (c.pf1.bin_xy_m, c.pf1.bin_theta_deg, c.pf1.n_min) == (2.0, 30.0, 504)
    assert (c.pf1.kld_delta, c.pf1.kld_epsilon) == (0.01, 0.0109238)
    assert (c.pf2.bin_xy_m, c.pf2.bin_theta_deg, c.pf2.n_min) == (0.5, 1.0, 16433)
    assert (c.pf2.sigma_alpha_deg, c.pf2.sigma_d_m) == (2.5, 1.0)
    assert (c.straight.turn_threshold_deg, c.straight.min_run_steps) == (5.0, 10)
    assert c.closures.msp_radius_m == 3.0
    assert (
        c.closures.min_length_m,
        c.closures.max_length_ratio,
        c.closures.max_mean_dist_m,
        c.closures.max_dist_var_m2,
    ) == (2.5, 2.0, 3.0, 1.0)


def test_overrides_and_errors(tmp_path):
    c = load_config(
        sets=[
            "pf1.n_min=1000",
            'pf1.smoother="fl"',
            "pf2.use_closures=false",
            "steps.step_length_m=0.7",
        ]
    )
    assert c.pf1.n_min == 1000 and c.pf1.smoother == "fl" and c.pf2.use_closures is False
    assert c.steps.step_length_m == 0.7
    assert load_config(sets=["pf1.smoother=ffbsi"]).pf1.smoother == "ffbsi"  # bare word = string
    with pytest.raises(ConfigError, match="unknown key pf1.nmin"):
        load_config(sets=["pf1.nmin=3"])
    with pytest.raises(ConfigError, match="unknown config section"):
        load_config(sets=["nope.x=1"])
    with pytest.raises(ConfigError, match="expected an integer"):
        load_config(sets=["pf1.n_min=1.5"])
    with pytest.raises(ConfigError, match="section.key=value"):
        load_config(sets=["pf1"])
    f = tmp_path / "c.toml"
    f.write_text("[pf1]\nn_min = 800\nbogus = 1\n")
    with pytest.raises(ConfigError, match=r"c.toml: unknown key pf1.bogus"):
        load_config([f])
    f.write_text("[pf1\n")
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_config([f])


def test_frozen_and_hash_changes_with_section():
    c = Config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.pf1.n_min = 3  # type: ignore[misc]
    assert section_hash(c.pf1) == section_hash(Config().pf1)
    assert section_hash(c.pf1) != section_hash(load_config(sets=["pf1.n_min=505"]).pf1)


def test_neutral_keys_stay_out_of_the_cache_key_only_at_their_neutral_value():
    from pfsurvey.config import NEUTRAL, RULES, cache_section

    for (sec, key), value in NEUTRAL.items():
        assert (sec, key) in RULES
        default = cache_section(sec, Config().section(sec))
        assert key not in default  # the neutral value is the default
        explicit = load_config(sets=[f"{sec}.{key}={value!r}".replace("'", '"')])
        assert section_hash(explicit.section(sec), sec) == section_hash(Config().section(sec), sec)
    strat = load_config(sets=['pf1.parent_draw="stratified"'])
    assert cache_section("pf1", strat.pf1)["parent_draw"] == "stratified"
    assert section_hash(strat.pf1, "pf1") != section_hash(Config().pf1, "pf1")
    # other sections' keys of the same name are not touched
    assert "n_min" in cache_section("pf1", Config().pf1)
