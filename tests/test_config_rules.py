"""Every configuration value is checked at load (issue 13, cases 5 and 6)."""

from __future__ import annotations

import dataclasses

import pytest
from typer.testing import CliRunner

from pfsurvey.config import (
    CHOICES,
    RULES,
    Config,
    ConfigError,
    _section_types,
    config_from_dict,
    load_config,
)


def test_every_config_field_has_exactly_one_rule():
    fields = {
        (sec, f.name) for sec, typ in _section_types().items() for f in dataclasses.fields(typ)
    }
    assert set(RULES) == fields  # read off the declarations: one rule per key
    assert set(CHOICES) <= fields


def test_defaults_pass_their_rules():
    assert load_config() == Config()
    config_from_dict(Config().to_dict())


def test_name_lists_match_the_stages():
    from pfsurvey import config as c
    from pfsurvey.compute.executor import SCHEDULERS
    from pfsurvey.compute.forkserver import START_METHODS
    from pfsurvey.filters.kld import N_MIN_RULES
    from pfsurvey.filters.smoothers import SMOOTHERS
    from pfsurvey.tasks.pf2 import ABLATIONS

    assert c.SMOOTHER_NAMES == tuple(SMOOTHERS) and c.ABLATION_NAMES == tuple(ABLATIONS)
    assert c.N_MIN_RULE_NAMES == N_MIN_RULES and c.SCHEDULER_NAMES == SCHEDULERS
    assert c.START_METHOD_NAMES == START_METHODS


BAD = [
    # 5. out-of-range numbers
    "steps.step_length_m=0",
    "steps.step_length_m=-0.75",
    "pf2.n_max=-1",
    "pf1.n_min=0",
    "run.workers=0",
    "rss90.quantile=2",
    "rss90.quantile=0",
    "gpmap.grid_m=0",
    "steps.step_length_m=nan",
    "steps.step_length_m=inf",
    "pf2.n_max=100",
    "pf1.kld_delta=1",
    "ingest.max_bad_line_share=1.5",
    # 6. string choices and lists
    "pf1.smoother=nope",
    "pf2.smoother=nope",
    "pf1.baselines=none,nope",
    "pf2.ablations=nope",
    "pf1.n_min_rule=nope",
    "pf2.n_min_rule=nope",
    "closures.mag_features=nope",
    "gpmap.reference=nope",
    "gpmap.mean=nope",
    "gpmap.hyper_groups=nope",
    "locate.estimator=nope",
    "run.scheduler=nope",
    "run.start_method=nope",
    "pf2.step_length=nope",
]


@pytest.mark.parametrize("expr", BAD)
def test_bad_values_are_refused_at_load(expr):
    key = expr.split("=")[0]
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(sets=[expr])


def test_good_edge_values_are_accepted():
    c = load_config(
        sets=[
            "pf2.parallel_room_radius_m=inf",
            "pf1.baselines=",
            "pf2.ablations=",
            "pf1.baselines=ffbsi, fl",
            "pf2.ablations=noclosures,nostraight",
            "pf2.n_min=600",
            "pf2.n_max=2000",
            "closures.mag_rate_hz=0",
        ]
    )
    assert c.pf2.n_max == 2000


def test_bad_config_file_and_run_json_refused(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[pf1]\nn_max = 10\nn_min = 20\n")
    with pytest.raises(ConfigError, match="n_min .* must be <="):
        load_config([f])
    with pytest.raises(ConfigError, match="gpmap.mean"):
        config_from_dict({"gpmap": {"mean": "nope"}})


@pytest.mark.parametrize("expr", ["pf1.smoother=nope", "run.workers=0", "gpmap.grid_m=0"])
def test_cli_exits_2_before_any_work(tiny_building, tmp_path, expr):
    from pfsurvey.cli import app

    art = tmp_path / "a"
    r = CliRunner().invoke(
        app,
        ["run", str(tiny_building), "--out", str(art), "--scheduler", "sync", "-q", "--set", expr],
    )
    assert r.exit_code == 2 and expr.split("=")[0] in r.output
    assert not art.exists()  # nothing written


@pytest.mark.parametrize("n", ["0", "-1"])
def test_cli_workers_below_one_exit_2(tiny_building, tmp_path, n):
    from pfsurvey.cli import app

    r = CliRunner().invoke(
        app, ["run", str(tiny_building), "--out", str(tmp_path / "a"), "--workers", n, "-q"]
    )
    assert r.exit_code == 2 and "workers" in r.output


def test_numba_cache_goes_to_a_user_cache_dir_not_the_package(tmp_path):
    """docs/operations.md, security notes: numba's pickle cache never lands in the package tree."""
    import os
    import subprocess
    import sys

    mod = tmp_path / "src" / "kern.py"  # stands for a package module with cache=True kernels
    mod.parent.mkdir()
    mod.write_text("import numba\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\n")
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"))
    env.pop("NUMBA_CACHE_DIR", None)
    code = (
        f"import sys; sys.path.insert(0, {str(mod.parent)!r})\n"
        "import pfsurvey, numba, kern\n"
        "assert kern.f(1) == 2\n"
        "print(numba.config.CACHE_DIR)\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(tmp_path / "cache" / "pfsurvey" / "numba")
    assert list((tmp_path / "cache" / "pfsurvey" / "numba").rglob("*.nbi"))
    assert not list(mod.parent.rglob("*.nbi"))  # nothing beside the source
