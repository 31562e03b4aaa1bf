"""The particle filters' config sections, ``[pf1]`` and ``[pf2]``.

The particle filters' config sections, ``[pf1]`` and ``[pf2]``: the keys they share
(`FilterConfig`) and each one's own, every key declared once (see
`pfsurvey.config.sections` for the form). `pfsurvey.filters.specs` turns a section into
the filter's specs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pfsurvey.config.keys import NO_NEUTRAL, inherit, key
from pfsurvey.config.rules import COUNT, FRAC, FREE, NONNEG, POS, NameList, Num, OneOf

__all__ = [
    "FilterConfig",
    "PF1Config",
    "PF2Config",
    "SMOOTHER_NAMES",
    "ABLATION_NAMES",
    "N_MIN_RULE_NAMES",
    "PARENT_DRAW_NAMES",
    "RESAMPLING_NAMES",
    "STEP_LENGTH_NAMES",
]

#: names the filter stages accept (checked against the stage modules by
#: tests/test_config_rules.py; not imported from them, which would load numba at config time)
SMOOTHER_NAMES = ("none", "pruning", "fl", "ffbsi", "ffbsm")
ABLATION_NAMES = ("noclosures", "nostraight")
N_MIN_RULE_NAMES = ("paper", "wilson-hilferty", "fixed")
PARENT_DRAW_NAMES = ("multinomial", "stratified")
RESAMPLING_NAMES = ("paper", "lineage")
STEP_LENGTH_NAMES = ("pf1", "fixed")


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
        note='paper "PF1": sigma_l = lambda * l with lambda = 0.5.',
    )
    sigma_dtheta_deg: float = key(
        0.5,
        NONNEG,
        "deg",
        "per-step heading change noise sigma_dtheta",
        note='paper "PF1": sigma_dtheta = 0.5 deg.',
    )
    bin_xy_m: float = key(
        2.0,
        POS,
        "m",
        "KLD bin size in x and y",
        note='paper "PF1": KLD bins 2 m x 2 m x 30 deg.',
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
        note='paper "PF1": delta = 0.01, epsilon = 0.0109238.',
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
        note="ours: hard cap on particles per step (memory guard).",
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
    resampling: str = key(
        "paper",
        OneOf(RESAMPLING_NAMES),
        "",
        "how a generation is formed: the paper's KLD loop or lineage-keeping",
        note=(
            'ours (issue 25): how a generation is formed. "paper": the paper\'s KLD loop, every '
            "candidate's parent drawn again from the last generation (parent_draw says how); "
            '"lineage": every particle moves once, survivors keep their child, the dead and '
            "the KLD growth are refilled by systematic resampling, and hook weights are "
            "carried until the effective sample size drops below ess_threshold x N "
            '(pfsurvey/filters/lineage.py). PF1 stays "paper": PF2 takes short walks\' stride '
            'from PF1\'s track, and that was not measured with "lineage" (at a fixed 504 '
            'particles "lineage" keeps a simulated walk that "paper" loses: p90 2.7 against '
            "37 m, benchmarks/results/n_curve.md)."
        ),
        neutral="paper",
    )
    ess_threshold: float = key(
        0.5,
        FRAC,
        "fraction",
        "lineage: resample a weighted generation whose ESS is below this share of N",
        note=(
            'ours (issue 25): "lineage" resamples a weighted generation whose effective '
            "sample size is below this share of its particle count (the textbook 0.5; "
            "tuned for PF2 only, see [pf2])."
        ),
        neutral=0.5,
    )
    init_radius_m: float = key(
        1.0,
        NONNEG,
        "m",
        "start disc radius around the surveyor's start",
        note="ours: start disc radius around the surveyor's start position, m.",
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
        note="ours: base seed; each walk derives its own seed from this and its id.",
    )


@dataclass(frozen=True)
class PF1Config(FilterConfig):
    """``[pf1]``: the shared filter keys, the smoothers' parameters and the baselines."""

    fl_lag_steps: int = key(
        20,
        NONNEG,
        "steps",
        "fixed-lag smoother lag",
        note="ours: fixed-lag smoother lag, steps.",
    )
    ffbsi_trajectories: int = key(
        100,
        COUNT,
        "",
        "FFBSi backward trajectories",
        note="ours: FFBSi backward trajectories; FFBSm particle cap (O(N^2) per step).",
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
class PF2Config(FilterConfig):
    """``[pf2]``: the shared filter keys with PF2's bins, n_min, n_max and seed, and the
    straight-line, loop-closure and check-in weights. Its smoother runs with the default
    `pfsurvey.filters.specs.SmootherParams` (no keys for them here)."""

    bin_xy_m: float = inherit(
        FilterConfig,
        "bin_xy_m",
        0.5,
        note='paper "PF2": KLD bins 0.5 m x 0.5 m x 1 deg.',
    )
    bin_theta_deg: float = inherit(FilterConfig, "bin_theta_deg", 1.0)
    n_min: int = inherit(
        FilterConfig,
        "n_min",
        16433,
        note='paper "PF2": n_min = 16433 (n_min_rule as in [pf1]).',
    )
    n_max: int = inherit(
        FilterConfig,
        "n_max",
        16433,
        note=(
            "ours: cap on particles per generation. With 0.5 m x 1 deg bins the KLD bound asks "
            "for 50k-200k particles on most steps of a 10-minute walk, so the cap is met on "
            "almost every step. Issue 25: chosen from the measured curve "
            "(benchmarks/results/n_curve.md: n_max 8216 / 16433 / 32866, 3 filter seeds, "
            '"paper" and "lineage"): with "lineage", 16433 is the fewest without a loss beyond '
            'the seed spread against "paper" at 32866 on ILC20 site1/F1 and simulated seeds '
            "1-5 (8216 loses on the simulated p90: 0.73 against 0.64 m), at a third of the CPU "
            "(1.9 against 5.7 s on a 10-minute walk). Was 32866 (twice n_min)."
        ),
    )
    parent_draw: str = inherit(
        FilterConfig,
        "parent_draw",
        "multinomial",
        note=(
            'ours: the parent draw of "paper", as in [pf1]. Stratified gives PF2 the same '
            "accuracy on ILC20 and simulated walks at PF2's particle counts and costs ~0.5 ms a "
            "step."
        ),
    )
    resampling: str = inherit(
        FilterConfig,
        "resampling",
        "lineage",
        note=(
            'ours (issue 25): as in [pf1]. "lineage" (the default since issue 25): at n_max '
            '16433 as accurate as "paper" at 32866 (ILC20 site1/F1 PF2 p50/p90 1.89/4.79 '
            "against 1.84/4.98 m, simulated seeds 1-5 0.23/0.64 against 0.25/0.64 m, medians "
            'over filter seeds 1-3; benchmarks/results/n_curve.md). "paper" reproduces the '
            "outputs before issue 25."
        ),
        neutral=NO_NEUTRAL,
    )
    ess_threshold: float = inherit(
        FilterConfig,
        "ess_threshold",
        0.5,
        note=(
            "ours (issue 25): as in [pf1]. Tuned over 0.25 / 0.5 / 0.75 / 1.0 (1.0: resample "
            "at every weighted step), n_max 16433, filter seeds 1-3 (1-6 with taps): no value "
            "beats 0.5 beyond the seed spread on ILC20 site1/F1 (start only, end tap, every "
            "2nd waypoint) or simulated seeds 1-5 (no taps, a tap every 60 s); 0.25 loses "
            "with dense taps (site1/F1 every:2 p90 1.97 against 1.93 m). 0.5 resamples 40-70 "
            "times in a 10-minute walk's 170-280 weighted steps (benchmarks/results/n_curve.md)."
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
        note='paper "PF2": half-normal sigma_alpha = 2.5 deg for straight-line steps.',
    )
    sigma_d_m: float = key(
        1.0,
        POS,
        "m",
        "half-normal sigma_d of the loop-closure weight",
        note='paper "PF2": half-normal sigma_d = 1.0 m for loop closures.',
    )
    use_straight: bool = key(
        True,
        FREE,
        "",
        "weigh straight-line steps (false: the nostraight ablation)",
        note="ablations (issue 5): switch the constraints off.",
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
        note="ours: sigma, m, for every check-in; 0 = each check-in's own sigma_m from the file.",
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
    checkin_wallfree_stride_sd_frac: float = key(
        0.2,
        Num(0, 0.5),
        "fraction",
        "on a floor without walls: own-stride sd of a walk with check-ins (0 = as with walls)",
        note=(
            "ours (issue 22): on a walk with check-ins on a floor without interior walls "
            "(import-gsd --no-floorplan) the taps are the only position information, so "
            "PF2's motion model there is one the taps can calibrate: every particle carries "
            "its own stride (this sd, a fraction of l, drawn at the start; 0 = "
            "checkin_stride_sd_frac), drifting by checkin_wallfree_stride_drift_frac a step, "
            "with the i.i.d. length noise checkin_wallfree_sigma_l_frac and the heading noise "
            "checkin_wallfree_sigma_dtheta_deg. Measured on IPIN 2023 (--checkins every:2, "
            "taps declared 0.3 m; accuracy/accuracy_ipin.py, results/checkins.md): PF2 "
            "0.70 / 2.03 m with the walls' model, 0.46-0.50 / 1.25-1.30 m (filter seeds 1-3) "
            "with 0.2 / 0.01 / 0.2 / 1.5 deg, against the rotate-and-scale baseline's "
            "0.46 / 1.34; without the own stride 1.11 / 3.32 m. On floors with walls the same "
            "model cost the simulated walks with taps every 60 s (p90 0.69 -> 1.16 m), so it "
            "applies without walls only."
        ),
    )
    checkin_wallfree_max_interval_s: float = key(
        60.0,
        Num(0, inf_ok=True),
        "s",
        "the wall-free model needs taps on average at most this far apart",
        note=(
            "ours (issue 22): the checkin_wallfree_* model applies on a wall-free floor "
            "when the walk's taps (the start included) come on average at most this far "
            "apart, s: its own strides and wider heading noise need taps often enough to "
            "stay calibrated. IPIN 2023 (accuracy/accuracy_ipin.py, pf2 p50 / p90 m, wall-free"
            " model against the walls'): every:2 (18 s apart, median of the walks) 0.46 / "
            "1.25 against 0.70 / 2.03, every:4 (40 s) 0.80 / 2.08 against 1.35 / 3.44, the "
            "end tap alone (~100 s) 4.74 / 19.27 against 3.02 / 10.88; 60 s lies between."
        ),
    )
    checkin_wallfree_stride_drift_frac: float = key(
        0.01,
        Num(0, 0.5),
        "fraction",
        "on a floor without walls: per-step drift sd of a particle's own stride (fraction of l)",
        note=(
            "ours (issue 22): see checkin_wallfree_stride_sd_frac. IPIN 2023 every:2: 0.01 "
            "and 0.02 alike (0.55 / 1.37 and 0.54 / 1.33 m at 1 deg heading noise, seed 1), "
            "0 a little worse (0.58 / 1.29 m, seed 1, length noise 0.1)."
        ),
    )
    checkin_wallfree_sigma_l_frac: float = key(
        0.2,
        Num(0, 1),
        "fraction",
        "on a floor without walls: a walk with check-ins' step length noise (0 = sigma_l_frac)",
        note=(
            "ours (issue 22): see checkin_wallfree_stride_sd_frac; the paper's 0.5 swamps "
            "the own stride (IPIN 2023 every:2 with own strides: 0.67 / 1.84 m at 0.5, "
            "0.50 / 1.28 at 0.2, 0.51 / 1.32 at 0.1, heading noise 1 deg)."
        ),
    )
    checkin_wallfree_sigma_dtheta_deg: float = key(
        1.5,
        Num(0, 10),
        "deg",
        "on a floor without walls: a walk with check-ins' heading noise (0 = sigma_dtheta_deg)",
        note=(
            "ours (issue 22): see checkin_wallfree_stride_sd_frac; the heading diversity a "
            "tap chooses the walk's heading offset from. IPIN 2023 every:2, filter seeds "
            "1 / 2: 0.55 / 1.37, 0.48 / 1.29 m at 1 deg; 0.46 / 1.25, 0.48 / 1.27 at 1.5; "
            "0.54 / 1.17, 0.51 / 1.25 at 2 (0.5, the paper's: 0.67 / 1.84 at length noise 0.5)."
        ),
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
