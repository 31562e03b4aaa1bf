"""One filter config shared by PF1 and PF2, and the specs built from it."""

from __future__ import annotations

import dataclasses
import math

import pytest

from pfsurvey.config import FilterConfig, PF1Config, PF2Config, load_config
from pfsurvey.filters.specs import SmootherParams, filter_specs, smoother_params


def test_pf1_and_pf2_share_the_filter_keys_in_flat_sections():
    shared = {f.name for f in dataclasses.fields(FilterConfig)}
    for cls in (PF1Config, PF2Config):
        assert issubclass(cls, FilterConfig)
        assert shared <= {f.name for f in dataclasses.fields(cls)}
    own1 = {f.name for f in dataclasses.fields(PF1Config)} - shared
    own2 = {f.name for f in dataclasses.fields(PF2Config)} - shared
    assert own1 == {
        "fl_lag_steps",
        "ffbsi_trajectories",
        "ffbsm_max_particles",
        "ffbs_sigma_reg_deg",
        "baselines",
    }
    assert "sigma_d_m" in own2 and not own1 & own2
    # the TOML sections stay flat, a shared key is set per section
    d = load_config(sets=["pf2.sigma_l_frac=0.3", "pf1.recovery_radius_m=2"]).to_dict()
    assert d["pf2"]["sigma_l_frac"] == 0.3 and d["pf1"]["sigma_l_frac"] == 0.5
    assert d["pf1"]["recovery_radius_m"] == 2.0 and d["pf2"]["recovery_radius_m"] == 3.0
    assert all(not isinstance(v, dict) for sec in ("pf1", "pf2") for v in d[sec].values())


def test_filter_specs_from_each_section():
    s1 = filter_specs(PF1Config(), 0.7, 1.0, 2.0, None)
    assert s1.kld.n_min == 504 and s1.kld.n_max == 100000
    assert s1.kld.bin_theta_rad == pytest.approx(math.radians(30))
    assert s1.model.sigma_l_m == pytest.approx(0.35) and not s1.model.own_lengths
    assert (s1.init.x_m, s1.init.y_m, s1.init.heading_rad) == (1.0, 2.0, None)
    assert s1.recovery.heading_sigma_rad == pytest.approx(3 * math.radians(10))
    s2 = filter_specs(PF2Config(sigma_l_frac=0.3), 0.7, 0.0, 0.0, 0.5)
    assert (s2.kld.n_min, s2.kld.n_max) == (16433, 16433)
    assert (s1.kld.resampling, s2.kld.resampling) == ("paper", "lineage")
    assert not s2.model.own_lengths and s2.model.sigma_l_m == pytest.approx(0.3 * 0.7)
    assert set(s2.kwargs()) == {"model", "kld", "init", "recovery"}


def test_smoother_params_come_from_pf1_and_default_to_the_same_values():
    sp = smoother_params(PF1Config(fl_lag_steps=7, ffbs_sigma_reg_deg=2.0))
    assert sp.fl_lag_steps == 7 and sp.ffbs_sigma_reg_rad == pytest.approx(math.radians(2.0))
    assert smoother_params(PF1Config()) == SmootherParams()


def test_unknown_parent_draw_is_refused():
    from pfsurvey.config import PARENT_DRAW_NAMES
    from pfsurvey.filters.specs import PARENT_DRAWS, KLDParams

    assert PARENT_DRAWS == PARENT_DRAW_NAMES  # the library and the config name the same draws
    with pytest.raises(ValueError, match="unknown parent_draw 'systematic'"):
        KLDParams(parent_draw="systematic")
