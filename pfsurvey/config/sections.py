"""The pipeline's config sections other than the filters'.

The pipeline's config sections but the filters' (those are
`pfsurvey.config.filter_sections`), one frozen dataclass each, every key declared once.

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

from pfsurvey.config.keys import key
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
    "StraightConfig",
    "ClosuresConfig",
    "SurveyPointsConfig",
    "QualityConfig",
    "GPMapConfig",
    "RSS90Config",
    "LocateConfig",
    "FingerprintsConfig",
    "RunConfig",
    "SCHEDULER_NAMES",
    "START_METHOD_NAMES",
    "HEADING_SOURCE_NAMES",
    "QUALITY_NAMES",
]

#: names the stages accept (checked against the stage modules by tests/test_config_rules.py;
#: not imported from them, which would load numba at config time)
SCHEDULER_NAMES = ("sync", "threads", "processes", "distributed")
START_METHOD_NAMES = ("forkserver", "spawn")
HEADING_SOURCE_NAMES = ("auto", "rotvec", "compass", "none")
QUALITY_NAMES = ("ok", "ambiguous", "lost")


@dataclass(frozen=True)
class IngestConfig:
    """``[ingest]``: reading a walk's traces and the importers' checks."""

    max_bad_line_share: float = key(
        0.01,
        FRAC,
        "fraction",
        "share of malformed lines in a trace above which the walk fails",
        note="ours: share of malformed lines in a trace above which the walk fails (issue 2).",
    )
    warn_lines: int = key(
        3,
        NONNEG,
        "",
        "how many offending lines are quoted in the warning",
        note="ours: how many offending lines are quoted in the warning.",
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
            " 1.08 m (an upper bound: PF2's local wander is in it; benchmarks/diagnostics/tap_error.py, "
            "results/checkins.md), so 1.0 m (GetSensorData's POSI taps: gsd_sigma_m)."
        ),
    )
    gsd_sigma_m: float = key(
        0.3,
        POS,
        "m",
        "position sigma of a GetSensorData POSI tap (per axis)",
        note=(
            "ours, measured (issue 22): position sigma of a GetSensorData POSI tap (per "
            "axis), m, as import-gsd declares it. GetSensorData taps are pressed on the "
            "survey's reference marks, whose coordinates are surveyed: on IPIN 2023 the "
            "rotate-and-scale baseline (PDR between the taps of every:2) lies 0.46 m (p50) "
            "from the other taps, so at most 0.39 m per axis (Rayleigh), PDR's error "
            "included. PF2 every:2 (accuracy/accuracy_ipin.py, results/checkins.md): "
            "0.55 / 1.37 m at 0.3, 0.56 / 1.26 at 0.4, 0.70 / 1.44 at 1.0 (checkins.sigma_m)."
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
            "(benchmarks/diagnostics/chains.py, results/ checkins.md): 17 consecutive pairs within 5 s "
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
        note='paper "PF1": fixed step length l = 0.75 m.',
    )
    lowpass_hz: float = key(
        3.0,
        POS,
        "Hz",
        "low-pass cut-off of the accelerometer magnitude before peak picking",
        note="ours: low-pass cut-off of the accelerometer magnitude before peak picking, Hz.",
    )
    min_step_interval_s: float = key(
        0.3,
        POS,
        "s",
        "minimum time between two steps, s (a brisk walk is < 2.5 steps/s)",
        note="ours: minimum time between two steps, s (a brisk walk is < 2.5 steps/s).",
    )
    min_peak_height_ms2: float = key(
        0.6,
        NONNEG,
        "m/s^2",
        "minimum peak height above gravity of the filtered magnitude",
        note="ours: minimum peak height above gravity of the filtered magnitude, m/s^2.",
    )
    min_prominence_ms2: float = key(
        0.5,
        NONNEG,
        "m/s^2",
        "minimum peak prominence of the filtered magnitude",
        note="ours: minimum peak prominence of the filtered magnitude, m/s^2.",
    )
    gravity_tau_s: float = key(
        1.0,
        POS,
        "s",
        "time constant of the gravity estimate (low-pass of the accelerometer)",
        note="ours: time constant of the gravity estimate (low-pass of the accelerometer), s.",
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
        "lower bound of the estimate's sd",
        note=(
            "ours: lower bound of the estimate's sd, deg (systematic errors the fit cannot "
            "see: the local declination, the phone held askew, an anomaly along most of a "
            "short walk)."
        ),
    )
    compass_max_field_dev: float = key(
        0.15,
        POS,
        "fraction",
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
        note='paper "MSP search": R = 3 m.',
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
        note="ours: shortest segment of an MSP worth matching, steps.",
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
        note='paper "Closure validation": length(N) or length(M) > 2.5 m.',
    )
    max_length_ratio: float = key(
        2.0,
        COUNT,
        "",
        "a closure's segments: longer / shorter below this",
        note="paper: longer/shorter < 2.0.",
    )
    max_mean_dist_m: float = key(
        3.0,
        POS,
        "m",
        "a closure: mean distance of matched points on PF1 below this",
        note="paper: mean distance of matched points on PF1 < 3.0 m.",
    )
    max_dist_var_m2: float = key(
        1.0,
        POS,
        "m^2",
        "a closure: variance of those distances below this",
        note="paper: variance of those distances < 1.0 m^2.",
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
        "> 0: also cut a warping path where its cost over this many path points exceeds the limit",
        note=(
            "ours, an experiment that is off: cut the warping path where the matching cost "
            "averaged over this many path points exceeds max_cost_ratio's limit (0 = off); "
            "it did not help (benchmarks/accuracy/accuracy_closures.py compares it)."
        ),
        unlisted="benchmarks/accuracy/accuracy_closures.py",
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
            '(pfsurvey/filters/quality.py; stage "quality"). "lost" when PF2\'s particles all died, '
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
        note='ours: "constant" or "logdistance" mean function.',
    )
    unheard_dbm: float = key(
        -100.0,
        FINITE,
        "dBm",
        "RSS given to places where an AP is not heard (the sensor floor)",
        note="ours: RSS given to places where an AP is not heard (the sensor floor), dBm.",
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
        "lower bound of the fitted reading noise",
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
        note="ours: support points used for each grid point's variance (exact up to this many).",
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
        note="ours: seed of the hyperparameter-fit subsample.",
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
        note="decisions: r with P(|X1 - X2| <= r) = 0.9 for Gaussian maps.",
    )
    cdf_points: int = key(
        101,
        Num(2),
        "",
        "points of the per-floor RSS90 CDF table",
        note="ours: points of the per-floor RSS90 CDF table.",
    )


@dataclass(frozen=True)
class LocateConfig:
    """``[locate]``: positioning against the maps."""

    unheard_std_db: float = key(
        6.0,
        POS,
        "dB",
        "std of an unheard AP's reading at the sensor floor",
        note='ours: std of an unheard AP\'s "reading" at the sensor floor, dB.',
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
        note="ours: database layout version.",
    )


@dataclass(frozen=True)
class RunConfig:
    """``[run]``: the scheduler of ``pfsurvey run``."""

    scheduler: str = key(
        "distributed",
        OneOf(SCHEDULER_NAMES),
        "",
        "default scheduler of pfsurvey run",
        note="ours: default scheduler and worker count for `pfsurvey run`.",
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
