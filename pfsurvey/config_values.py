"""The value rules of every config key (`RULES`, `ORDERED`, `CHOICES`, `UNLISTED`), checked
when a config is loaded; `pfsurvey.config` re-exports them. The rule kinds are
`pfsurvey.config_rules`; the ``sim`` section's rules stand with `SimConfig` in
`pfsurvey.config_sim`."""

from __future__ import annotations

from typing import Any

from pfsurvey.config_floorplan import FLOORPLAN_RULES
from pfsurvey.config_image import IMAGE_RULES
from pfsurvey.config_rules import (
    COUNT,
    FINITE,
    FRAC,
    FREE,
    NONNEG,
    POS,
    ConfigError,
    NameList,
    Num,
    OneOf,
)
from pfsurvey.config_sim import SIM_ORDERED, SIM_RULES

#: keys the loader accepts that configs/default.toml leaves out: experiments that are off
#: and did not help, kept only because a benchmark still compares them (key -> that script;
#: their figures are in benchmarks/RESULTS.md)
UNLISTED: dict[tuple[str, str], str] = {
    ("closures", "cost_split_window"): "benchmarks/accuracy_closures.py",
}

#: string keys with a fixed set of values: checked when the config is built
#: keys added after their stage's outputs were fixed, with the value that reproduces those
#: outputs: while a key holds that value it is left out of the stage's cache key
#: (`pfsurvey.config.cache_section`), so that adding the key keeps every cached result; any
#: other value is part of the key as usual. ``tests/filters/test_same_outputs.py`` guards
#: the "reproduces" for the filters.
NEUTRAL: dict[tuple[str, str], Any] = {
    ("pf1", "parent_draw"): "multinomial",
    ("pf2", "parent_draw"): "multinomial",
    ("pf1", "resampling"): "paper",
    ("pf1", "ess_threshold"): 0.5,
    ("closures", "msp_max_sep_steps"): 0,
    ("pf2", "checkin_time_sigma_s"): 0.0,
    ("pf2", "checkin_heading_sigma_factor"): 1.0,
}

CHOICES: dict[tuple[str, str], tuple[str, ...]] = {("pf2", "step_length"): ("pf1", "fixed")}


# --------------------------------------------------------------------------- value rules
#
# Every key of every section has exactly one rule here, checked when the config is loaded
# (``--config``, ``--set``, run.json): a bad value is a `ConfigError` (exit 2) before any
# work. tests/test_config_rules.py fails for a dataclass field without a rule. Keys listed
# in `CHOICES` above count as having one. The rule kinds are `pfsurvey.config_rules`; the
# ``sim`` section's rules stand with `SimConfig` in `pfsurvey.config_sim`.


#: names the stages accept (checked against the stage modules by tests/test_config.py;
#: not imported from them, which would load numba at config time)
SMOOTHER_NAMES = ("none", "pruning", "fl", "ffbsi", "ffbsm")
ABLATION_NAMES = ("noclosures", "nostraight")
N_MIN_RULE_NAMES = ("paper", "wilson-hilferty", "fixed")
PARENT_DRAW_NAMES = ("multinomial", "stratified")
RESAMPLING_NAMES = ("paper", "lineage")
SCHEDULER_NAMES = ("sync", "threads", "processes", "distributed")
START_METHOD_NAMES = ("forkserver", "spawn")
HEADING_SOURCE_NAMES = ("auto", "rotvec", "compass", "none")
QUALITY_NAMES = ("ok", "ambiguous", "lost")


def _pf_rules(sec: str) -> dict[tuple[str, str], Any]:
    """Rules of the `FilterConfig` keys, shared by the pf1 and pf2 sections (each key
    listed, no defaults)."""
    return {
        (sec, "sigma_l_frac"): NONNEG,
        (sec, "sigma_dtheta_deg"): NONNEG,
        (sec, "bin_xy_m"): POS,
        (sec, "bin_theta_deg"): Num(0, 360, lo_open=True),
        (sec, "kld_delta"): Num(0, 1, True, True),
        (sec, "kld_epsilon"): POS,
        (sec, "n_min"): COUNT,
        (sec, "n_min_rule"): OneOf(N_MIN_RULE_NAMES),
        (sec, "parent_draw"): OneOf(PARENT_DRAW_NAMES),
        (sec, "resampling"): OneOf(RESAMPLING_NAMES),
        (sec, "ess_threshold"): FRAC,
        (sec, "n_max"): COUNT,
        (sec, "init_radius_m"): NONNEG,
        (sec, "init_heading_sigma_deg"): NONNEG,
        (sec, "smoother"): OneOf(SMOOTHER_NAMES),
        (sec, "recovery_radius_m"): NONNEG,
        (sec, "recovery_noise_factor"): POS,
        (sec, "cloud_snapshots"): NONNEG,
        (sec, "init_uniform_share"): Num(0, 1, hi_open=True),
        (sec, "compass_sigma_deg"): NONNEG,
        (sec, "compass_outlier_weight"): FRAC,
        (sec, "seed"): FREE,
    }


RULES: dict[tuple[str, str], Any] = {
    ("ingest", "max_bad_line_share"): FRAC,
    ("ingest", "warn_lines"): NONNEG,
    ("checkins", "sigma_m"): POS,
    ("checkins", "chain_gap_s"): NONNEG,
    ("checkins", "chain_sigma_m"): POS,
    ("ingest", "no_floorplan_margin_m"): NONNEG,
    ("ingest", "tap_tolerance_m"): NONNEG,
    ("ingest", "floor_change_min_hpa"): POS,
    ("steps", "step_length_m"): POS,
    ("steps", "lowpass_hz"): POS,
    ("steps", "min_step_interval_s"): POS,
    ("steps", "min_peak_height_ms2"): NONNEG,
    ("steps", "min_prominence_ms2"): NONNEG,
    ("steps", "gravity_tau_s"): POS,
    ("steps", "gyro_bias_at_rest"): FREE,
    ("steps", "rest_accel_std_ms2"): POS,
    ("steps", "rest_min_s"): POS,
    ("steps", "position_lag_steps"): FRAC,
    ("steps", "heading_source"): OneOf(HEADING_SOURCE_NAMES),
    ("steps", "compass_sigma_floor_deg"): NONNEG,
    ("steps", "compass_max_field_dev"): POS,
    ("steps", "compass_min_usable_share"): FRAC,
    ("steps", "compass_max_spread_deg"): Num(0, 180, lo_open=True),
    ("steps", "weinberg_k"): NONNEG,
    ("quality", "spread_ambiguous_m"): POS,
    ("quality", "spread_lost_m"): POS,
    ("quality", "spread_max_factor"): NONNEG,
    ("quality", "second_mode_ambiguous"): NONNEG,
    ("quality", "pf1_pf2_ambiguous_m"): POS,
    ("quality", "heading_ambiguous_deg"): Num(0, 180),
    ("quality", "heading_lost_deg"): Num(0, 180),
    ("quality", "mode_sep_m"): POS,
    ("gpmap", "exclude_quality"): NameList(QUALITY_NAMES),
    **_pf_rules("pf1"),
    ("pf1", "fl_lag_steps"): NONNEG,
    ("pf1", "ffbsi_trajectories"): COUNT,
    ("pf1", "ffbsm_max_particles"): COUNT,
    ("pf1", "ffbs_sigma_reg_deg"): POS,
    ("pf1", "baselines"): NameList(SMOOTHER_NAMES),
    ("straight", "turn_threshold_deg"): POS,
    ("straight", "min_run_steps"): COUNT,
    ("closures", "msp_radius_m"): POS,
    ("closures", "msp_min_sep_steps"): COUNT,
    ("closures", "msp_max_sep_steps"): NONNEG,
    ("closures", "min_segment_steps"): COUNT,
    ("closures", "mag_features"): OneOf(("components", "magnitude")),
    ("closures", "mag_rate_hz"): FINITE,  # <= 0: raw samples
    ("closures", "gravity_tau_s"): POS,
    ("closures", "min_length_m"): NONNEG,
    ("closures", "max_length_ratio"): Num(1),
    ("closures", "max_mean_dist_m"): POS,
    ("closures", "max_dist_var_m2"): POS,
    ("closures", "split_run_samples"): COUNT,
    ("closures", "max_cost_ratio"): NONNEG,
    ("closures", "cost_split_window"): NONNEG,
    **_pf_rules("pf2"),
    ("pf2", "sigma_alpha_deg"): POS,
    ("pf2", "sigma_d_m"): POS,
    ("pf2", "use_straight"): FREE,
    ("pf2", "use_closures"): FREE,
    ("pf2", "parallel_radius_m"): POS,
    ("pf2", "parallel_room_radius_m"): Num(0, lo_open=True, inf_ok=True),
    ("pf2", "store_float32"): FREE,
    ("pf2", "ablations"): NameList(ABLATION_NAMES),
    ("pf2", "closure_outlier_weight"): FRAC,
    ("pf2", "step_length_min_steps"): NONNEG,
    ("pf2", "use_checkins"): FREE,
    ("pf2", "checkin_sigma_m"): NONNEG,
    ("pf2", "checkin_time_sigma_s"): NONNEG,
    ("pf2", "checkin_outlier_sigmas"): Num(0, lo_open=True, inf_ok=True),
    ("pf2", "checkin_stride_sd_frac"): Num(0, 0.5),
    ("pf2", "checkin_stride_drift_frac"): Num(0, 0.5),
    ("pf2", "checkin_heading_sigma_factor"): Num(1, 10),
    ("pf2", "checkin_interpolate"): FREE,
    ("survey_points", "max_age_ms"): NONNEG,
    ("gpmap", "grid_m"): POS,
    ("gpmap", "max_dist_from_path_m"): POS,
    ("gpmap", "min_points"): COUNT,
    ("gpmap", "mean"): OneOf(("constant", "logdistance")),
    ("gpmap", "unheard_dbm"): FINITE,
    ("gpmap", "length_scale_m"): POS,
    ("gpmap", "signal_std_db"): POS,
    ("gpmap", "noise_std_db"): POS,
    ("gpmap", "support_m"): POS,
    ("gpmap", "min_noise_std_db"): NONNEG,
    ("gpmap", "hyper_groups"): OneOf(("floor", "band")),
    ("gpmap", "fit_hyper"): FREE,
    ("gpmap", "fit_points"): COUNT,
    ("gpmap", "fit_aps"): COUNT,
    ("gpmap", "include_noise"): FREE,
    ("gpmap", "var_neighbours"): COUNT,
    ("gpmap", "reference"): OneOf(("auto", "manual", "truth")),
    ("gpmap", "ref_max_age_ms"): NONNEG,
    ("gpmap", "seed"): FREE,
    ("rss90", "quantile"): Num(0, 1, True, True),
    ("rss90", "cdf_points"): Num(2),
    ("locate", "unheard_std_db"): POS,
    ("locate", "estimator"): OneOf(("mean", "map")),
    ("fingerprints", "schema_version"): COUNT,
    ("run", "scheduler"): OneOf(SCHEDULER_NAMES),
    ("run", "workers"): COUNT,
    ("run", "start_method"): OneOf(START_METHOD_NAMES),
    ("run", "dashboard"): FREE,
}
RULES.update(SIM_RULES)  # the simulator: listed key by key like the rest
RULES.update(IMAGE_RULES)  # the floorplan image import (pfsurvey.config_image)
RULES.update(FLOORPLAN_RULES)  # import-floorplan (pfsurvey/config_floorplan.py)

#: rules across keys of one section: (section, a, b) means a <= b
ORDERED: tuple[tuple[str, str, str], ...] = (
    ("pf1", "n_min", "n_max"),
    ("pf2", "n_min", "n_max"),
    ("quality", "spread_ambiguous_m", "spread_lost_m"),
    ("quality", "heading_ambiguous_deg", "heading_lost_deg"),
) + SIM_ORDERED


def check_value(section: str, key: str, value: Any) -> None:
    """Raise `ConfigError` when ``value`` breaks the rule of ``section.key``."""
    rule = RULES.get((section, key))
    if rule is None:
        # CHOICES (and any other table of its kind) checked it already; a key with no
        # rule at all fails tests/test_config_rules.py, never a user's run
        return
    problem = rule.check(value)
    if problem is not None:
        raise ConfigError(f"{section}.{key}: expected {problem}, got {value!r}")


def check_config(merged: dict[str, dict[str, Any]], source: str) -> None:
    """Cross-key rules (see `ORDERED`) over a merged dict of sections."""
    for sec, a, b in ORDERED:
        body = merged.get(sec, {})
        if a in body and b in body and body[a] > body[b]:
            raise ConfigError(
                f"{source}: {sec}.{a} = {body[a]!r} must be <= {sec}.{b} = {body[b]!r}"
            )
