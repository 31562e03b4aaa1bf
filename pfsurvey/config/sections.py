"""The pipeline's config sections, one frozen dataclass each, every key declared once.

A key is one field: ``name: type = key(default, rule, unit, doc, note=...)`` (see
`pfsurvey.config.keys`). From these declarations come the value checks at load
(`pfsurvey.config.tables`), ``configs/default.toml`` (`pfsurvey.config.toml_text`),
``pfsurvey config --explain`` and the degree-to-radian conversion
(`pfsurvey.config.units`). A section's ``NOTE`` opens its part of default.toml, and its
``ORDERED`` pairs ``(a, b)`` require ``a <= b``. "paper" in a note refers to Gao & Harle,
"Semi-automated Signal Surveying Using Smartphones and Floorplans", by section name;
"decisions" to docs/decisions.md; "ours" marks a decision the paper leaves open.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pfsurvey.config.keys import inherit, key
from pfsurvey.config.rules import (
    COUNT,
    FINITE,
    FRAC,
    FREE,
    NONNEG,
    POS,
    NameList,
    Num,
    OneOf,
)

__all__ = [
    "IngestConfig",
    "CheckinsConfig",
    "StepsConfig",
    "FilterConfig",
    "PF1Config",
    "StraightConfig",
    "ClosuresConfig",
    "PF2Config",
    "SurveyPointsConfig",
    "QualityConfig",
    "GPMapConfig",
    "RSS90Config",
    "LocateConfig",
    "FingerprintsConfig",
    "RunConfig",
    "SMOOTHER_NAMES",
    "ABLATION_NAMES",
    "N_MIN_RULE_NAMES",
    "PARENT_DRAW_NAMES",
    "SCHEDULER_NAMES",
    "START_METHOD_NAMES",
    "HEADING_SOURCE_NAMES",
    "QUALITY_NAMES",
    "STEP_LENGTH_NAMES",
]

#: names the stages accept (checked against the stage modules by tests/test_config_rules.py;
#: not imported from them, which would load numba at config time)
SMOOTHER_NAMES = ("none", "pruning", "fl", "ffbsi", "ffbsm")
ABLATION_NAMES = ("noclosures", "nostraight")
N_MIN_RULE_NAMES = ("paper", "wilson-hilferty", "fixed")
PARENT_DRAW_NAMES = ("multinomial", "stratified")
SCHEDULER_NAMES = ("sync", "threads", "processes", "distributed")
START_METHOD_NAMES = ("forkserver", "spawn")
HEADING_SOURCE_NAMES = ("auto", "rotvec", "compass", "none")
QUALITY_NAMES = ("ok", "ambiguous", "lost")
STEP_LENGTH_NAMES = ("pf1", "fixed")


@dataclass(frozen=True)
class IngestConfig:
    """``[ingest]``: reading a walk's traces and the importers' checks."""

    max_bad_line_share: float = key(
        0.01,
        FRAC,
        "fraction",
        "share of malformed lines in a trace above which the walk fails",
        note=("ours: share of malformed lines in a trace above which the walk fails (issue 2)."),
    )
    warn_lines: int = key(
        3,
        NONNEG,
        "",
        "how many offending lines are quoted in the warning",
        note=("ours: how many offending lines are quoted in the warning."),
    )
    no_floorplan_margin_m: float = key(
        5.0,
        NONNEG,
        "m",
        ("import-gsd --no-floorplan: the floor outline is the taps' bounding box grown by this"),
        note=(
            "ours (issue 22, import-gsd --no-floorplan): the wall-less floor's outline is the"
            " taps' bounding box grown by this margin, m."
        ),
    )
    tap_tolerance_m: float = key(
        1.0,
        NONNEG,
        "m",
        "a tap farther than this outside the walkable area is an error",
        note=(
            "ours (import-gsd): a tap farther than this outside the floor's walkable area is "
            "an error, m."
        ),
    )
    floor_change_min_hpa: float = key(
        0.2,
        POS,
        "hPa",
        "smallest pressure step that cuts a log whose floor changes",
        note=(
            "ours (import-gsd): a log whose POSI floor changes is cut at the pressure step "
            "between the two floors' taps; a change smaller than this (hPa; one storey is "
            "about 0.35 hPa) refuses it."
        ),
    )


@dataclass(frozen=True)
class CheckinsConfig:
    """``[checkins]``: surveyor check-ins (`pfsurvey.io.checkins`, `pfsurvey.io.chains`)."""

    NOTE: ClassVar[str] = (
        "Surveyor check-ins (issue 22; pfsurvey/io/checkins.py, pfsurvey/io/chains.py)."
    )

    sigma_m: float = key(
        1.0,
        POS,
        "m",
        "position sigma of an imported tap (per axis)",
        note=(
            "ours, measured: position sigma of an imported tap (per axis), m. ILC20 "
            "site1/F1's 583 waypoints after the start against PF2's trajectory at their "
            "times, after a per-walk similarity fit takes out PF2's heading and stride error:"
            " 1.08 m (an upper bound: PF2's local wander is in it; benchmarks/tap_error.py, "
            "results/checkins.md), so 1.0 m; the GetSensorData importer's POSI taps declare "
            "the same."
        ),
    )
    chain_gap_s: float = key(
        10.0,
        NONNEG,
        "s",
        ("walk k+1 chains onto walk k when it starts at most this long after walk k ends"),
        note=(
            "ours, measured: walk k+1 chains onto walk k (same floor, same device) when it "
            "starts at most this long after walk k ends, s. ILC20 site1/F1 "
            "(benchmarks/chains.py, results/ checkins.md): 17 consecutive pairs within 5 s "
            "(the issue's hand count), 42 within 10 s, where walk k+1's first waypoint lies "
            "2.0 / 6.8 m (p50 / p90) from walk k's last; beyond 10 s the distances reach "
            "15-33 m. PF2 with the chain end tap (a diagnostic weight, sigma 2.5 m): the "
            "chained walks' p90 4.13-4.19 -> 3.41-3.63 m at 5 s (3 filter seeds), 4.83 -> "
            "4.21-4.26 m at 10 s (2 seeds); the whole floor 4.89 -> 4.84 m at 5 s, 4.70 m at "
            "10 s."
        ),
    )
    chain_sigma_m: float = key(
        2.5,
        POS,
        "m",
        "position sigma of a chain check-in",
        note=(
            "ours, measured: position sigma of a chain check-in, m. Where the surveyor was at"
            " walk k's end, interpolated between walk k's last waypoint and walk k+1's first,"
            " is off the chain position by RMS 1.84 m within 5 s, 2.96 m within 10 s "
            "(site1/F1); 2.5 m gained at both gaps in the PF2 runs above."
        ),
    )


@dataclass(frozen=True)
class StepsConfig:
    """``[steps]``: step detection, stride and heading (`pfsurvey.steps`)."""

    step_length_m: float = key(
        0.75,
        POS,
        "m",
        "fixed step length l",
        note=('paper "PF1": fixed step length l = 0.75 m.'),
    )
    lowpass_hz: float = key(
        3.0,
        POS,
        "Hz",
        "low-pass cut-off of the accelerometer magnitude before peak picking, Hz",
        note=("ours: low-pass cut-off of the accelerometer magnitude before peak picking, Hz."),
    )
    min_step_interval_s: float = key(
        0.3,
        POS,
        "s",
        "minimum time between two steps, s (a brisk walk is < 2.5 steps/s)",
        note=("ours: minimum time between two steps, s (a brisk walk is < 2.5 steps/s)."),
    )
    min_peak_height_ms2: float = key(
        0.6,
        NONNEG,
        "m/s^2",
        "minimum peak height above gravity of the filtered magnitude, m/s^2",
        note=("ours: minimum peak height above gravity of the filtered magnitude, m/s^2."),
    )
    min_prominence_ms2: float = key(
        0.5,
        NONNEG,
        "m/s^2",
        "minimum peak prominence of the filtered magnitude, m/s^2",
        note=("ours: minimum peak prominence of the filtered magnitude, m/s^2."),
    )
    gravity_tau_s: float = key(
        1.0,
        POS,
        "s",
        "time constant of the gravity estimate (low-pass of the accelerometer), s",
        note=("ours: time constant of the gravity estimate (low-pass of the accelerometer), s."),
    )
    gyro_bias_at_rest: bool = key(
        True,
        FREE,
        "",
        "subtract the turn-rate bias measured while standing still",
        note=(
            "ours: subtract the turn-rate bias measured while standing still (accelerometer "
            "magnitude std below rest_accel_std_ms2 over 1 s, for at least rest_min_s); not "
            "in the paper."
        ),
    )
    rest_accel_std_ms2: float = key(
        0.3,
        POS,
        "m/s^2",
        "accelerometer magnitude std below which the phone is at rest (over 1 s)",
    )
    rest_min_s: float = key(
        1.0,
        POS,
        "s",
        "shortest rest that measures the turn-rate bias",
    )
    position_lag_steps: float = key(
        0.5,
        FRAC,
        "steps",
        "a step's end point lies this fraction of the step interval after its peak",
        note=(
            "ours: a step's end point is reached this fraction of the step interval after its"
            " detected acceleration peak (a heel strike: starting from standing, the body has"
            " moved half a step at the first one); 0 = the detection times, as the paper. "
            'Measured effect: benchmarks/RESULTS.md, "Figures behind configs/default.toml".'
        ),
    )
    heading_source: str = key(
        "auto",
        OneOf(HEADING_SOURCE_NAMES),
        "",
        "where the walk's absolute heading comes from when walk.toml gives none",
        note=(
            "ours (issue 12): where the walk's absolute heading comes from when walk.toml "
            'gives none. "auto": the rotation vector (rotvec.parquet) when logged, else (or '
            'when it contradicts itself) the tilt-compensated magnetometer; "rotvec", '
            '"compass" (magnetometer only) or "none" (uniform start heading, as the paper). '
            "Needs the floor's north_deg in building.toml. The walk's offset between compass "
            "and gyro headings is fitted over all of its steps by a redescending circular "
            "estimator (pfsurvey/steps/compass.py). Why the rotation vector first: "
            'benchmarks/RESULTS.md, "Figures behind configs/default.toml".'
        ),
    )
    compass_sigma_floor_deg: float = key(
        10.0,
        NONNEG,
        "deg",
        "lower bound of the estimate's sd, deg",
        note=(
            "ours: lower bound of the estimate's sd, deg (systematic errors the fit cannot "
            "see: the local declination, the phone held askew, an anomaly along most of a "
            "short walk)."
        ),
    )
    compass_max_field_dev: float = key(
        0.15,
        POS,
        "",
        ("a compass sample counts only when the field strength is within this share of the median"),
        note=(
            "ours: a compass sample counts only when the field strength is within this share "
            "of the walk's median (and its dip within 10 deg of the median dip)."
        ),
    )
    compass_min_usable_share: float = key(
        0.2,
        FRAC,
        "fraction",
        ('the compass is "none" when fewer than this share of the steps agree with the fit'),
        note=(
            'ours: "none" when fewer than this share of the steps agree with the fit (within '
            "30 deg) ..."
        ),
    )
    compass_max_spread_deg: float = key(
        30.0,
        Num(0, 180, lo_open=True),
        "deg",
        'the compass is "none" when the agreeing steps spread more than this',
        note=(
            "ours: ... or when the agreeing steps spread more than this, deg (or a second "
            "offset scores over 70 % of the best: the compass points two ways)."
        ),
    )
    weinberg_k: float = key(
        0.4,
        NONNEG,
        "m/(m/s^2)^(1/4)",
        ("K of Weinberg's step-length model L = K (a_max - a_min)^(1/4) (0 = fixed step_length_m)"),
        note=(
            "ours (issue 12, item 8): K of Weinberg's step-length model, L = K (a_max - "
            "a_min)^(1/4) with the peak-to-peak low-passed accelerometer magnitude of each "
            'step, m/(m/s^2)^(1/4) (pfsurvey/steps/stride.py; the steps table\'s "stride" '
            "table). PF2 steps by it on walks too short for PF1's walls to measure the stride"
            " (pf2.step_length_min_steps); 0 = the fixed step_length_m there, as the paper. "
            "0.40 = 1.05 x the median of waypoint path / steps over (a_max - a_min)^(1/4) on "
            "ILC20 site1/F1 (0.38; the 1.05: a walk is longer than its waypoint polyline); "
            "one phone model and its surveyors, so other phones may want their own K."
        ),
    )


@dataclass(frozen=True)
class FilterConfig:
    """The particle filter's keys, shared by the ``[pf1]`` and ``[pf2]`` sections.

    Each section is flat in TOML; `PF1Config` and `PF2Config` extend this class with their
    own keys (and PF2 re-declares the KLD bins, n_min, n_max and seed with its defaults).
    `pfsurvey.filters.specs.filter_specs` turns one into the filter's specs. The defaults
    and notes are PF1's (the paper's).
    """

    ORDERED: ClassVar[tuple[tuple[str, str], ...]] = (("n_min", "n_max"),)

    sigma_l_frac: float = key(
        0.5,
        NONNEG,
        "fraction",
        "step length noise sigma_l as a fraction lambda of the step length",
        note=('paper "PF1": sigma_l = lambda * l with lambda = 0.5.'),
    )
    sigma_dtheta_deg: float = key(
        0.5,
        NONNEG,
        "deg",
        "per-step heading change noise sigma_dtheta",
        note=('paper "PF1": sigma_dtheta = 0.5 deg.'),
    )
    bin_xy_m: float = key(
        2.0,
        POS,
        "m",
        "KLD bin size in x and y",
        note=('paper "PF1": KLD bins 2 m x 2 m x 30 deg.'),
    )
    bin_theta_deg: float = key(
        30.0,
        Num(0, 360, lo_open=True),
        "deg",
        "KLD bin size in heading",
    )
    kld_delta: float = key(
        0.01,
        Num(0, 1, lo_open=True, hi_open=True),
        "",
        "KLD-sampling delta (bound holds with probability 1 - delta)",
        note=('paper "PF1": delta = 0.01, epsilon = 0.0109238.'),
    )
    kld_epsilon: float = key(
        0.0109238,
        POS,
        "",
        "KLD-sampling epsilon (the bound on the KL divergence)",
    )
    n_min: int = key(
        504,
        COUNT,
        "particles",
        "smallest particle count per generation (resolved by n_min_rule)",
        note=(
            'paper "PF1": n_min = 504; decisions: rule "paper" = ceil((k-1)/(2 eps)) at k = '
            '2pi/dtheta, "wilson-hilferty" = the printed formula at that k (1134); "fixed" '
            "uses n_min as given."
        ),
    )
    n_min_rule: str = key(
        "paper",
        OneOf(N_MIN_RULE_NAMES),
        "",
        (
            "how n_min is found: the paper's rule, the printed Wilson-Hilferty formula, or "
            "n_min as given"
        ),
    )
    n_max: int = key(
        100000,
        COUNT,
        "particles",
        "hard cap on particles per generation",
        note=("ours: hard cap on particles per step (memory guard)."),
    )
    parent_draw: str = key(
        "multinomial",
        OneOf(PARENT_DRAW_NAMES),
        "",
        "how each candidate's parent is drawn from the last generation",
        note=(
            "ours: how each candidate's parent is drawn from the last generation: "
            '"multinomial" (independent draws, the paper\'s) or "stratified" (stratified '
            "resampling of each batch of candidates, shuffled so that the KLD loop's prefix "
            "is a random subset; lower variance). Stratified lowers PF1's p90 on ILC20 and "
            "simulated walks but not PF2's, and moves PF1's stride estimate: kept off "
            "(benchmarks/results/peer.md)."
        ),
        neutral="multinomial",
    )
    init_radius_m: float = key(
        1.0,
        NONNEG,
        "m",
        "start disc radius around the surveyor's start",
        note=("ours: start disc radius around the surveyor's start position, m."),
    )
    init_heading_sigma_deg: float = key(
        10.0,
        NONNEG,
        "deg",
        "heading spread of the start cloud when the start heading is given",
        note=(
            "ours: heading spread when the start heading is given, deg (uniform heading "
            "otherwise; from the compass, the estimate's own sd, "
            "steps.compass_sigma_floor_deg at least)."
        ),
    )
    init_uniform_share: float = key(
        0.0,
        Num(0, 1, hi_open=True),
        "fraction",
        ("with a compass start heading, this share of the start cloud draws a uniform heading"),
        note=(
            "ours: with a compass start heading, this share of the start cloud draws its "
            "heading uniformly instead (a compass that is wrong along the whole walk then "
            "still lets the walls find the heading)."
        ),
    )
    compass_sigma_deg: float = key(
        0.0,
        NONNEG,
        "deg",
        "sigma of the per-step compass factor on each particle's heading (0 = off)",
        note=(
            "ours, issue 12 (0 = off, the paper's model): a per-step compass factor on each "
            "particle's heading, (1 - c) exp(-e^2 / 2 sigma^2) + c with e the particle's "
            "heading minus the step's compass heading (steps table compass_rad, "
            "field-checked), sigma = compass_sigma_deg and c = compass_outlier_weight "
            "(pfsurvey/filters/compass_hook.py); only when the walk's heading came from the "
            "compass."
        ),
    )
    compass_outlier_weight: float = key(
        0.5,
        FRAC,
        "",
        "c, the floor of the per-step compass factor",
    )
    smoother: str = key(
        "pruning",
        OneOf(SMOOTHER_NAMES),
        "",
        "the smoother that gives the trajectory",
        note=(
            'paper "PF1": pruning smoother. Baselines (paper "Path Surveys"): none, pruning, '
            "fl, ffbsi, ffbsm."
        ),
    )
    recovery_radius_m: float = key(
        3.0,
        NONNEG,
        "m",
        "radius of the depletion recovery's re-seeding around the last estimate",
        note=(
            "ours: depletion recovery: re-seed around the last estimate, radius m, noise "
            "inflation (step length noise x factor, heading noise = factor x "
            "init_heading_sigma_deg)."
        ),
    )
    recovery_noise_factor: float = key(
        3.0,
        POS,
        "",
        "noise inflation of the depletion recovery's re-seeding",
    )
    cloud_snapshots: int = key(
        4,
        NONNEG,
        "",
        "particle clouds kept in the section's cloud table",
        note=(
            "ours: particle clouds kept in the section's cloud table (pf1_cloud, pf2_cloud; "
            "evenly spaced steps, last included)."
        ),
    )
    seed: int = key(
        0,
        FREE,
        "",
        "base seed; each walk derives its own from it and its id",
        note=("ours: base seed; each walk derives its own seed from this and its id."),
    )


@dataclass(frozen=True)
class PF1Config(FilterConfig):
    """``[pf1]``: the shared filter keys, the smoothers' parameters and the baselines."""

    fl_lag_steps: int = key(
        20,
        NONNEG,
        "steps",
        "fixed-lag smoother lag",
        note=("ours: fixed-lag smoother lag, steps."),
    )
    ffbsi_trajectories: int = key(
        100,
        COUNT,
        "",
        "FFBSi backward trajectories",
        note=("ours: FFBSi backward trajectories; FFBSm particle cap (O(N^2) per step)."),
    )
    ffbsm_max_particles: int = key(
        2000,
        COUNT,
        "particles",
        "FFBSm particle cap (O(N^2) per step)",
    )
    ffbs_sigma_reg_deg: float = key(
        5.0,
        POS,
        "deg",
        "FFBSi/FFBSm regularised kernel: tolerance on the move direction",
        note=(
            "ours: FFBSi/FFBSm regularised transition kernel: tolerance on the move direction, deg."
        ),
    )
    baselines: str = key(
        "",
        NameList(SMOOTHER_NAMES),
        "",
        ("extra smoothers run on the same filter for the baselines table, comma-separated"),
        note=(
            'ours: extra smoothers run on the same filter for the "baselines" table (paper '
            'Figure 5), comma-separated from none, pruning, fl, ffbsi, ffbsm. "" = none, the '
            'default: "none,fl" cost ~30 % of the pf1 stage '
            "(benchmarks/results/first_task.md); accuracy_pf2.py and `--set "
            'pf1.baselines="none,fl"` ask for them (ffbsi/ffbsm cost seconds).'
        ),
    )


@dataclass(frozen=True)
class StraightConfig:
    """``[straight]``: the straight-line detector (paper "Straight Line Filter")."""

    turn_threshold_deg: float = key(
        5.0,
        POS,
        "deg",
        "largest |turn| per step of a straight-line step",
        note=(
            'paper "Straight Line Filter": |turn| < t = 5 deg per step, runs of at least l = '
            "10 steps."
        ),
    )
    min_run_steps: int = key(
        10,
        COUNT,
        "steps",
        "shortest straight run",
    )


@dataclass(frozen=True)
class ClosuresConfig:
    """``[closures]``: loop-closure search and validation (`pfsurvey.closures`)."""

    msp_radius_m: float = key(
        3.0,
        POS,
        "m",
        "MSP search radius R",
        note=('paper "MSP search": R = 3 m.'),
    )
    msp_min_sep_steps: int = key(
        10,
        COUNT,
        "steps",
        "links between steps closer than this in sequence are ignored",
        note=(
            "ours: links between steps closer than this in sequence are ignored (a point is "
            "always within R of its ~2R/l = 8 neighbours); also the smallest step gap of a "
            "PDR closure."
        ),
    )
    msp_max_sep_steps: int = key(
        0,
        NONNEG,
        "steps",
        "links between steps further apart than this are ignored (0 = no limit)",
        note=(
            "ours: links between steps further apart than this are ignored (0 = no limit, the"
            " paper's search)."
        ),
        neutral=0,
    )
    min_segment_steps: int = key(
        4,
        COUNT,
        "steps",
        "shortest segment of an MSP worth matching",
        note=("ours: shortest segment of an MSP worth matching, steps."),
    )
    mag_features: str = key(
        "components",
        OneOf(("components", "magnitude")),
        "",
        ("DTW feature: horizontal and vertical field components, or the magnitude (the paper's)"),
        note=(
            'ours: "components" (horizontal and vertical field, phone held flat: two signals,'
            " so far fewer false matches with the cost rule, benchmarks/results/closures.md) "
            'or "magnitude" (the paper\'s feature).'
        ),
    )
    mag_rate_hz: float = key(
        10.0,
        FINITE,
        "Hz",
        ("magnetometer averaged into bins at this rate before DTW (<= 0: raw samples)"),
        note=(
            "ours: magnetometer averaged into bins at this rate before DTW, Hz (<= 0: raw samples)."
        ),
    )
    gravity_tau_s: float = key(
        8.0,
        POS,
        "s",
        "gravity low-pass time constant for the components feature",
        note=(
            'ours: gravity low-pass time constant for "components", s. Longer than steps\' 1 '
            's: walking accelerations leaking into "up" tilt it and swap field between the '
            "two components."
        ),
    )
    min_length_m: float = key(
        2.5,
        NONNEG,
        "m",
        "a closure's segments: length(N) or length(M) above this",
        note=('paper "Closure validation": length(N) or length(M) > 2.5 m.'),
    )
    max_length_ratio: float = key(
        2.0,
        COUNT,
        "",
        "a closure's segments: longer / shorter below this",
        note=("paper: longer/shorter < 2.0."),
    )
    max_mean_dist_m: float = key(
        3.0,
        POS,
        "m",
        "a closure: mean distance of matched points on PF1 below this",
        note=("paper: mean distance of matched points on PF1 < 3.0 m."),
    )
    max_dist_var_m2: float = key(
        1.0,
        POS,
        "m^2",
        "a closure: variance of those distances below this",
        note=("paper: variance of those distances < 1.0 m^2."),
    )
    split_run_samples: int = key(
        2,
        COUNT,
        "samples",
        "a horizontal run of the warping path longer than this splits it",
        note=(
            "ours: a horizontal run of the warping path longer than this many samples splits it."
        ),
    )
    max_cost_ratio: float = key(
        1.5,
        NONNEG,
        "",
        (
            "a closure's mean matching cost at most this times the walk's median feature "
            "change (0 = off)"
        ),
        note=(
            "ours, a 5th rule after the paper's four: mean matching cost of a candidate <= "
            "this times the walk's median sample-to-sample feature change (relative, as the "
            "paper found a global DTW-distance threshold hard); 0 disables. Tuned on sim "
            "seeds 1-3."
        ),
    )
    cost_split_window: int = key(
        0,
        NONNEG,
        "",
        "experiment, off: window of the cost split (benchmark only)",
        unlisted="benchmarks/accuracy_closures.py",
    )


@dataclass(frozen=True)
class PF2Config(FilterConfig):
    """``[pf2]``: the shared filter keys with PF2's bins, n_min, n_max and seed, and the
    straight-line, loop-closure and check-in weights. Its smoother runs with the default
    `pfsurvey.filters.specs.SmootherParams` (no keys for them here)."""

    bin_xy_m: float = inherit(
        FilterConfig,
        "bin_xy_m",
        0.5,
        note=('paper "PF2": KLD bins 0.5 m x 0.5 m x 1 deg.'),
    )
    bin_theta_deg: float = inherit(
        FilterConfig,
        "bin_theta_deg",
        1.0,
        note="",
    )
    n_min: int = inherit(
        FilterConfig,
        "n_min",
        16433,
        note='paper "PF2": n_min = 16433 (n_min_rule as in [pf1]).',
    )
    n_max: int = inherit(
        FilterConfig,
        "n_max",
        32866,
        note=(
            "ours: cap on particles per generation, twice n_min. With 0.5 m x 1 deg bins the "
            "KLD bound asks for 50k-200k particles on most steps of a 10-minute walk, beyond "
            "the time and memory targets; the cap is then met on almost every step (figures: "
            "benchmarks/RESULTS.md)."
        ),
    )
    parent_draw: str = inherit(
        FilterConfig,
        "parent_draw",
        "multinomial",
        note=(
            "ours: the parent draw, as in [pf1]. Stratified gives PF2 the same accuracy on "
            "ILC20 and simulated walks at PF2's particle counts and costs ~0.5 ms a step."
        ),
    )
    seed: int = inherit(FilterConfig, "seed", 1, note="ours: base seed, as in [pf1].")
    step_length: str = key(
        "pf1",
        OneOf(STEP_LENGTH_NAMES),
        "",
        ("the step length l PF2 moves its particles by: the walk's own stride from PF1, or fixed"),
        note=(
            'ours: the step length l PF2 moves its particles by. "pf1": the walk\'s own '
            "stride, the mean step of PF1's trajectory (|p_k - p_k-1| over its rows, clipped "
            "to 0.5-1.5 x steps.step_length_m), for walks of at least step_length_min_steps "
            "steps (a survey walk; on ILC20's short walks PF1's mean step does not follow the"
            " waypoints' stride, so shorter walks take Weinberg's stride, steps.weinberg_k, "
            'or the fixed length when that is 0); "fixed": steps.step_length_m, as the paper.'
            " The noise stays the paper's sigma_l_frac x l. Figures for both: "
            "benchmarks/RESULTS.md."
        ),
    )
    step_length_min_steps: int = key(
        200,
        NONNEG,
        "steps",
        "shortest walk whose stride comes from PF1 (shorter: Weinberg's stride)",
    )
    sigma_alpha_deg: float = key(
        2.5,
        POS,
        "deg",
        "half-normal sigma_alpha of the straight-line weight",
        note=('paper "PF2": half-normal sigma_alpha = 2.5 deg for straight-line steps.'),
    )
    sigma_d_m: float = key(
        1.0,
        POS,
        "m",
        "half-normal sigma_d of the loop-closure weight",
        note=('paper "PF2": half-normal sigma_d = 1.0 m for loop closures.'),
    )
    use_straight: bool = key(
        True,
        FREE,
        "",
        "weigh straight-line steps (false: the nostraight ablation)",
        note=("ablations (issue 5): switch the constraints off."),
    )
    use_closures: bool = key(
        True,
        FREE,
        "",
        "weigh loop closures (false: the noclosures ablation)",
    )
    parallel_radius_m: float = key(
        5.0,
        POS,
        "m",
        ("out of every room: the walls within this distance count for the straight-line weight"),
        note=(
            'ours (paper "PF2" step 3 leaves the candidate walls open): the walls of the room'
            " holding the move's end point count, or all walls within parallel_radius_m, m, "
            "where it is in no room; parallel_room_radius_m, m, keeps only room walls that "
            "near (inf = all; a finite radius is for huge open areas, at a few times the "
            "cost). pfsurvey/floorplan/model.py."
        ),
    )
    parallel_room_radius_m: float = key(
        float("inf"),
        Num(0, lo_open=True, inf_ok=True),
        "m",
        "only room walls this near count for the straight-line weight (inf = all)",
    )
    store_float32: bool = key(
        True,
        FREE,
        "",
        "keep the particle history as float32/int32",
        note=(
            "ours: keep the particle history as float32/int32 (PF2's memory; results equal to"
            " float64's within float32 rounding of the stored positions)."
        ),
    )
    ablations: str = key(
        "",
        NameList(ABLATION_NAMES),
        "",
        "ablation runs written to the ablations table (comma-separated)",
        note=(
            'issue 5: ablation runs written to the "ablations" table, comma separated, from '
            '"noclosures", "nostraight". Each costs a full PF2 run, so none in the nightly '
            'pipeline; the benchmarks set pf2.ablations="noclosures,nostraight".'
        ),
    )
    closure_outlier_weight: float = key(
        0.05,
        FRAC,
        "",
        ("c in the robust closure factor exp(-d^2 / 2 sigma_d^2) + c (0 = the paper's)"),
        note=(
            "ours: c in the robust closure factor exp(-d^2 / 2 sigma_d^2) + c (0 = the "
            "paper's half-normal). A false closure (after validation the paper keeps 12-24%, "
            "ours more) far from the whole cloud then leaves it unweighted instead of "
            "dragging it to the partner (benchmarks/results/pf2.md)."
        ),
    )
    use_checkins: bool = key(
        True,
        FREE,
        "",
        "weigh surveyor check-ins (when the walk has them)",
        note=(
            "ours (issue 22): surveyor check-ins (walks/<walk>/checkins.parquet, read by "
            "ingest) weigh PF2's particles at the step nearest each tap by exp(-d^2 / 2 "
            "sigma^2), always when the file exists (pfsurvey/filters/checkin_hook.py). A walk"
            " without one runs exactly as before."
        ),
    )
    checkin_sigma_m: float = key(
        0.0,
        NONNEG,
        "m",
        "sigma of every check-in (0 = each check-in's own sigma_m)",
        note=("ours: sigma, m, for every check-in; 0 = each check-in's own sigma_m from the file."),
    )
    checkin_time_sigma_s: float = key(
        0.0,
        NONNEG,
        "s",
        "sd of a tap's time against the moment the surveyor was at the tapped spot",
        note=(
            "ours: sd, s, of a tap's time against the moment the surveyor was at the tapped "
            "spot; the weight's sigma grows by the walking speed times it, in quadrature. 0: "
            "ILC20's waypoint taps are better taken as exact in time (site1/F1 end tap p50 / "
            "p90 1.58 / 3.58 m at 0 against 1.70 / 3.95 m at 1 s); on simulated taps 1 m / 1 "
            "s off, 1 s helps a little (PF2 p90 1.05 -> 0.98 m) but neither beats no taps "
            "(0.64 m). benchmarks/results/checkins.md."
        ),
        neutral=0.0,
    )
    checkin_outlier_sigmas: float = key(
        5.0,
        Num(0, lo_open=True, inf_ok=True),
        "",
        (
            "a check-in beyond every particle's reach by more than this many sigma re-seeds "
            "(inf = never)"
        ),
        note=(
            "ours: a check-in more than this many sigma beyond the reach of every particle "
            "re-seeds the cloud around the tap (a recovery, noted and warned; inf = never)."
        ),
    )
    checkin_stride_sd_frac: float = key(
        0.0,
        Num(0, 0.5),
        "fraction",
        ("> 0: every particle carries its own stride with this sd (a fraction of the step length)"),
        note=(
            "ours: > 0: with check-ins every particle carries its own stride, drawn at the "
            "start with this sd (a fraction of the step length) and inherited, so that a tap "
            "selects the lineages with the walk's stride and they keep it after the tap. Off:"
            " it made no difference on ILC20 site1/F1 (end tap p50 / p90 1.57 / 3.55 m at 0, "
            "1.57 / 3.57 at 0.04, 1.58 / 3.58 at 0.07, 1.71 / 3.71 at 0.12; every:2 1.95 "
            "against 1.94 m at 0.07) and cost the simulated walks (taps every 60 s: p90 0.90 "
            "m at 0, 1.05 m at 0.07): the surviving lineages soon share one stride, drawn at "
            "random. benchmarks/results/checkins.md."
        ),
    )
    checkin_stride_drift_frac: float = key(
        0.0,
        Num(0, 0.5),
        "fraction",
        "per-step random-walk sd of a particle's own stride (a fraction of l)",
        note=(
            "ours: per-step random-walk sd of a particle's own stride, a fraction of the step"
            " length."
        ),
    )
    checkin_heading_sigma_factor: float = key(
        1.0,
        Num(1, 10),
        "",
        "start heading spread multiplied by this on a walk with check-ins",
        note=(
            "ours: on a walk with check-ins the start cloud's heading spread (the compass's "
            "sd, or init_heading_sigma_deg) is multiplied by this, so that a tap can choose "
            "the walk's heading offset from a wider set (1 = as without check-ins). 1: on "
            "ILC20 site1/F1 1.5 gave the end tap 1.56 / 3.45 m (1.57 / 3.55 at 1) but every:2"
            " 1.99 m (1.95 at 1), 2 gave 1.60 / 3.52 m: within the filter seed's spread, so "
            "no change (benchmarks/results/checkins.md)."
        ),
        neutral=1.0,
    )
    checkin_interpolate: bool = key(
        False,
        FREE,
        "",
        "weigh a check-in against the position interpolated to the tap's time",
        note=(
            "ours: true: weigh a check-in at the first row at or after its time, against the "
            "candidate's position interpolated along its move to the tap's time (extrapolated"
            " for a tap after the second-to-last row); false: the nearest row's position. "
            "Off: on ILC20 site1/F1 true gave the end tap 1.55 / 3.64 m (1.57 / 3.55 off) and"
            " every:2 1.96 m (1.95 off), no better."
        ),
    )


@dataclass(frozen=True)
class SurveyPointsConfig:
    """``[survey_points]``: WiFi readings placed on the trajectory."""

    max_age_ms: int = key(
        5000,
        NONNEG,
        "ms",
        "drop a WiFi reading last seen longer than this before its scan",
        note=(
            "ours: drop a WiFi reading whose last-seen time is older than this before its scan, ms."
        ),
    )


@dataclass(frozen=True)
class QualityConfig:
    """``[quality]``: a walk's verdict ok / ambiguous / lost (`pfsurvey.quality`)."""

    ORDERED: ClassVar[tuple[tuple[str, str], ...]] = (
        ("spread_ambiguous_m", "spread_lost_m"),
        ("heading_ambiguous_deg", "heading_lost_deg"),
    )

    spread_ambiguous_m: float = key(
        2.0,
        POS,
        "m",
        "cloud spread over which a walk is ambiguous",
        note=(
            "ours (issue 12): the walk's verdict ok / ambiguous / lost from its own signals "
            '(pfsurvey/quality.py; stage "quality"). "lost" when PF2\'s particles all died, '
            "the trajectory runs more than heading_lost_deg off a trusted compass (median "
            "over steps), or the cloud's spread (at the end, or spread_max_factor x its "
            'largest over the snapshots) exceeds spread_lost_m; "ambiguous" on a PF1 '
            "depletion, a heading deviation over heading_ambiguous_deg, a spread over "
            "spread_ambiguous_m, a second place more than mode_sep_m away holding over "
            "second_mode_ambiguous of the final weight, or PF1 and PF2 apart by more than "
            "pf1_pf2_ambiguous_m (median). Chosen on ILC20 site1/F1 so that no walk off by "
            "more than 5 m (median) goes unflagged (precision: benchmarks/RESULTS.md)."
        ),
    )
    spread_lost_m: float = key(
        6.0,
        POS,
        "m",
        "cloud spread over which a walk is lost",
    )
    spread_max_factor: float = key(
        0.5,
        NONNEG,
        "",
        "the spread checked is also this times the largest over the snapshots",
    )
    second_mode_ambiguous: float = key(
        0.5,
        NONNEG,
        "",
        ("a second place holding over this share of the final weight makes the walk ambiguous"),
    )
    pf1_pf2_ambiguous_m: float = key(
        3.0,
        POS,
        "m",
        "PF1 and PF2 apart by more than this (median) makes the walk ambiguous",
    )
    heading_ambiguous_deg: float = key(
        30.0,
        Num(0, 180),
        "deg",
        ("heading deviation from a trusted compass (median) over which a walk is ambiguous"),
    )
    heading_lost_deg: float = key(
        60.0,
        Num(0, 180),
        "deg",
        ("heading deviation from a trusted compass (median) over which a walk is lost"),
    )
    mode_sep_m: float = key(
        6.0,
        POS,
        "m",
        "a second place counts when it lies more than this from the first",
    )


@dataclass(frozen=True)
class GPMapConfig:
    """``[gpmap]``: the Gaussian-process signal maps (`pfsurvey.maps`)."""

    grid_m: float = key(
        1.0,
        POS,
        "m",
        "map grid spacing",
        note=(
            'paper "Signal Map": GP regression after Ferris et al. 2006. Grid and coverage '
            "are ours."
        ),
    )
    max_dist_from_path_m: float = key(
        5.0,
        POS,
        "m",
        "the map covers grid points within this distance of a walked path",
    )
    min_points: int = key(
        20,
        COUNT,
        "",
        ("an AP needs this many heard readings (survey points) on a floor to be mapped"),
        note=(
            "ours: an AP needs this many heard readings (survey points) on a floor to be mapped."
        ),
    )
    mean: str = key(
        "constant",
        OneOf(("constant", "logdistance")),
        "",
        '"constant" or "logdistance" mean function',
        note=('ours: "constant" or "logdistance" mean function.'),
    )
    unheard_dbm: float = key(
        -100.0,
        FINITE,
        "dBm",
        "RSS given to places where an AP is not heard (the sensor floor), dBm",
        note=("ours: RSS given to places where an AP is not heard (the sensor floor), dBm."),
    )
    length_scale_m: float = key(
        5.0,
        POS,
        "m",
        "initial kernel length scale",
        note=(
            "ours: initial kernel hyperparameters (shared across APs of a floor, fitted by "
            "marginal likelihood)."
        ),
    )
    signal_std_db: float = key(
        8.0,
        POS,
        "dB",
        "initial kernel signal std",
    )
    noise_std_db: float = key(
        4.0,
        POS,
        "dB",
        "initial reading noise std",
    )
    support_m: float = key(
        2.0,
        POS,
        "m",
        "support positions are pooled into cells of this size",
        note=(
            "ours: support positions (each reading's own-time position and each scan's "
            "position) are pooled into cells of this size, m (pfsurvey/maps/gp.py, unheard "
            "policy). About one scan interval of walking: smaller cells hold interpolated "
            "copies of one reading, which the fit mistakes for independent readings (noise "
            "collapses, the map is overconfident)."
        ),
    )
    min_noise_std_db: float = key(
        3.0,
        NONNEG,
        "dB",
        "lower bound of the fitted reading noise, dB",
        note=(
            "ours: lower bound of the fitted reading noise, dB (phone RSS is integer and "
            "jitters by 3-5 dB; a smaller fitted noise makes locate overconfident and pulls "
            "fixes off the path)."
        ),
    )
    hyper_groups: str = key(
        "floor",
        OneOf(("floor", "band")),
        "",
        "share hyperparameters across all APs of a floor or per band",
        note=(
            'ours: share hyperparameters across all APs of a floor ("floor") or per band '
            '("band": 2.4/5 GHz).'
        ),
    )
    fit_hyper: bool = key(
        True,
        FREE,
        "",
        "fit the hyperparameters by marginal likelihood (false: the initial values)",
        note=(
            "ours: fit the hyperparameters by marginal likelihood (false: use the initial "
            "values above)."
        ),
    )
    fit_points: int = key(
        600,
        COUNT,
        "",
        ("the hyperparameter fit uses at most this many support points (a random subset)"),
        note=(
            "ours: the hyperparameter fit uses at most this many support points (a random "
            "subset) ..."
        ),
    )
    fit_aps: int = key(
        30,
        COUNT,
        "",
        "the hyperparameter fit uses at most this many APs (the most heard)",
        note=(
            "ours: ... and this many APs (the most heard); the summed marginal likelihood is "
            "maximised."
        ),
    )
    include_noise: bool = key(
        True,
        FREE,
        "",
        ("var_db2 is the variance of a reading (latent + noise); false: of the latent field"),
        note=(
            "ours: var_db2 is the variance of a reading (latent + noise); false: of the "
            "latent field."
        ),
    )
    var_neighbours: int = key(
        64,
        COUNT,
        "",
        "support points used for each grid point's variance (exact up to this many)",
        note=("ours: support points used for each grid point's variance (exact up to this many)."),
    )
    reference: str = key(
        "auto",
        OneOf(("auto", "manual", "truth")),
        "",
        ("gpmap_ref source: auto (reference.parquet, else walk truth), manual or truth"),
        note=(
            'ours: gpmap_ref source: "auto" (the floor\'s reference.parquet when present, else'
            ' walk truth), "manual" or "truth".'
        ),
    )
    ref_max_age_ms: int = key(
        5000,
        NONNEG,
        "ms",
        ("as survey_points.max_age_ms, for the truth-labelled readings of gpmap_ref, ms"),
        note=(
            "ours: as survey_points.max_age_ms, for the truth-labelled readings of gpmap_ref, ms."
        ),
    )
    seed: int = key(
        0,
        FREE,
        "",
        "seed of the hyperparameter-fit subsample",
        note=("ours: seed of the hyperparameter-fit subsample."),
    )
    exclude_quality: str = key(
        "lost",
        NameList(QUALITY_NAMES),
        "",
        ("walks with these quality verdicts are left out of the map (comma-separated)"),
        note=(
            "ours (issue 12): walks whose quality verdict is listed here (comma separated, "
            'from ok, ambiguous, lost; "" = none) are left out of the floor\'s map, each named'
            " in the stage's notes and warnings."
        ),
    )


@dataclass(frozen=True)
class RSS90Config:
    """``[rss90]``: the RSS90 measure of a map."""

    quantile: float = key(
        0.9,
        Num(0, 1, lo_open=True, hi_open=True),
        "",
        "r with P(|X1 - X2| <= r) equal to this for Gaussian maps",
        note=("decisions: r with P(|X1 - X2| <= r) = 0.9 for Gaussian maps."),
    )
    cdf_points: int = key(
        101,
        Num(2),
        "",
        "points of the per-floor RSS90 CDF table",
        note=("ours: points of the per-floor RSS90 CDF table."),
    )


@dataclass(frozen=True)
class LocateConfig:
    """``[locate]``: positioning against the maps."""

    unheard_std_db: float = key(
        6.0,
        POS,
        "dB",
        "std of an unheard AP's reading at the sensor floor",
        note=('ours: std of an unheard AP\'s "reading" at the sensor floor, dB.'),
    )
    estimator: str = key(
        "mean",
        OneOf(("mean", "map")),
        "",
        "position estimate from the grid likelihood: posterior mean or argmax",
        note=(
            'ours: position estimate from the grid likelihood: "mean" (posterior mean) or '
            '"map" (argmax).'
        ),
    )


@dataclass(frozen=True)
class FingerprintsConfig:
    """``[fingerprints]``: the published fingerprint database."""

    schema_version: int = key(
        1,
        COUNT,
        "",
        "database layout version",
        note=("ours: database layout version."),
    )


@dataclass(frozen=True)
class RunConfig:
    """``[run]``: the scheduler of ``pfsurvey run``."""

    scheduler: str = key(
        "distributed",
        OneOf(SCHEDULER_NAMES),
        "",
        "default scheduler of pfsurvey run",
        note=("ours: default scheduler and worker count for `pfsurvey run`."),
    )
    workers: int = key(
        2,
        COUNT,
        "",
        "default worker count of pfsurvey run",
    )
    start_method: str = key(
        "forkserver",
        OneOf(START_METHOD_NAMES),
        "",
        "how an own LocalCluster starts its worker processes",
        note=(
            'ours: how an own LocalCluster starts its worker processes: "forkserver" (POSIX; '
            "workers fork from a clean server that has imported dask and pfsurvey once, and "
            'start and exit faster) or "spawn" (every platform; a fresh interpreter per '
            "worker)."
        ),
    )
    dashboard: str = key(
        "",
        FREE,
        "",
        'the dask dashboard of an own LocalCluster ("" = off, or an address)',
        note=(
            'ours: the dask dashboard of an own LocalCluster: "" = off (default; the cluster '
            'listens on 127.0.0.1 only), or an address such as "127.0.0.1:8787" (needs '
            "bokeh)."
        ),
    )
