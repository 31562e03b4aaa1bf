"""The survey simulator's config section, ``[sim]``.

The survey simulator's config section (``[sim]``, `SimConfig`), every key declared once
(see `pfsurvey.config.sections` for the form). Defaults are realistic for a consumer phone;
`pfsurvey.sim` imports the section from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pfsurvey.config.keys import key
from pfsurvey.config.rules import COUNT, FINITE, FRAC, FREE, NONNEG, POS

__all__ = ["SimConfig"]


@dataclass(frozen=True)
class SimConfig:
    """``[sim]``: the survey simulator (`pfsurvey.sim`); defaults aim at a consumer phone held flat."""

    ORDERED: ClassVar[tuple[tuple[str, str], ...]] = (
        ("speed_min_ms", "speed_max_ms"),
        ("step_length_min_m", "step_length_max_m"),
        ("cadence_min_hz", "cadence_max_hz"),
        ("pause_min_s", "pause_max_s"),
        ("tilt_pitch_min_deg", "tilt_pitch_max_deg"),
        ("gyro_bias_min_degs", "gyro_bias_max_degs"),
        ("scan_min_s", "scan_max_s"),
        ("mag_dipole_min_ut", "mag_dipole_max_ut"),
        ("on_min_clearance_m", "on_wide_clearance_m"),
    )
    NOTE: ClassVar[str] = (
        "Survey simulator (issue 3; pfsurvey/sim). Defaults aim at a consumer phone held flat."
    )

    # --- surveyor gait
    speed_min_ms: float = key(
        1.0,
        POS,
        "m/s",
        "slowest walking speed",
        note=("issue 3: walking speed 1.0-1.5 m/s."),
    )
    speed_max_ms: float = key(
        1.5,
        POS,
        "m/s",
        "fastest walking speed",
    )
    step_length_min_m: float = key(
        0.6,
        POS,
        "m",
        "shortest true step length",
        note=(
            "issue 3: true step length 0.6-0.85 m, so the paper's fixed 0.75 m has a real "
            "scale error."
        ),
    )
    step_length_max_m: float = key(
        0.85,
        POS,
        "m",
        "longest true step length",
    )
    cadence_min_hz: float = key(
        1.55,
        POS,
        "Hz",
        "slowest walking cadence",
        note=(
            "ours: walking cadence range, Hz (typical adult 1.5-2 steps/s; gives ~800-950 "
            "steps in 10 min)."
        ),
    )
    cadence_max_hz: float = key(
        1.9,
        POS,
        "Hz",
        "fastest walking cadence",
    )
    step_length_jitter: float = key(
        0.05,
        NONNEG,
        "",
        "relative per-step jitter of step length",
        note=("ours: relative per-step jitter of step length and step duration."),
    )
    step_time_jitter: float = key(
        0.04,
        NONNEG,
        "",
        "relative per-step jitter of step duration",
    )
    turn_slowdown: float = key(
        0.25,
        FRAC,
        "",
        ("per radian of turn a step takes this much longer (and is half this much shorter)"),
        note=(
            "ours: slowing in turns: per radian of turn within the next step (up to pi) a "
            "step takes this much longer and is half this much shorter."
        ),
    )
    start_pause_s: float = key(
        4.0,
        NONNEG,
        "s",
        "standing still at the start of a walk",
        note=(
            "ours: standing still at the start of a walk, s (lets a step detector find "
            "gravity and gyro bias)."
        ),
    )
    room_pause_prob: float = key(
        0.5,
        FRAC,
        "fraction",
        "chance of a pause inside a visited room",
        note=("ours: chance of a pause inside a visited room, and pause duration range, s."),
    )
    pause_min_s: float = key(
        2.0,
        NONNEG,
        "s",
        "shortest pause in a room",
    )
    pause_max_s: float = key(
        5.0,
        NONNEG,
        "s",
        "longest pause in a room",
    )
    # --- route geometry
    corner_radius_m: float = key(
        0.5,
        NONNEG,
        "m",
        "corner rounding distance of the planned route",
        note=("ours: corner rounding distance of the planned route (smooth turns), m."),
    )
    room_inset_m: float = key(
        1.0,
        NONNEG,
        "m",
        "distance of the loop walked inside a room from its walls",
        note=(
            "ours: distance of the loop walked inside a room from its walls, m (paper "
            "guideline: within 1-2 m of everywhere)."
        ),
    )
    lateral_sd_m: float = key(
        0.12,
        NONNEG,
        "m",
        "sd of the sideways drift off the planned line",
        note=("ours: sideways drift off the planned line: sd, hard limit, correlation length (m)."),
    )
    lateral_max_m: float = key(
        0.25,
        NONNEG,
        "m",
        "hard limit of the sideways drift",
    )
    lateral_corr_m: float = key(
        3.0,
        POS,
        "m",
        "correlation length of the sideways drift",
    )
    edge_clearance_m: float = key(
        0.5,
        NONNEG,
        "m",
        "navigation graph: clearance of a straight move from walls and tables",
        note=(
            "ours: navigation graph: a straight move keeps this clearance from walls and "
            "tables (> half a 0.9 m door)."
        ),
    )
    graph_radius_m: float = key(
        3.2,
        POS,
        "m",
        "navigation graph: farthest pair of waypoints joined directly",
        note=("ours: navigation graph: farthest pair of waypoints joined directly, m."),
    )
    furniture: bool = key(
        True,
        FREE,
        "",
        "tables in the open plan that are not in the floorplan",
        note=(
            "issue 3 (paper's round tables): furniture in the open plan, not in the "
            "floorplan; share of grid cells with a table."
        ),
    )
    furniture_share: float = key(
        0.35,
        FRAC,
        "fraction",
        "share of grid cells with a table",
    )
    # --- simulate --on: routes on the walkable skeleton of a real floor (sim/on_floor.py)
    on_cell_m: float = key(
        0.2,
        POS,
        "m",
        "simulate --on: raster cell of the walkable skeleton",
        note=(
            "simulate --on (issue 23; pfsurvey/sim/on_floor.py): walks on the walkable "
            "skeleton of an existing floor. ours: raster cell of the skeleton, m."
        ),
    )
    on_min_clearance_m: float = key(
        0.35,
        POS,
        "m",
        "simulate --on: skeleton cells closer than this to a wall are not walked",
        note=(
            "ours: skeleton cells closer than this to a wall are not walked, m (a 0.9 m door "
            "has 0.45)."
        ),
    )
    on_wide_clearance_m: float = key(
        1.0,
        POS,
        "m",
        "simulate --on: route vertices with less clearance are walked as doors",
        note=(
            "ours: route vertices with less clearance than this, m, are walked as doors (no "
            "sideways drift, tight corners), so the walker never meets a wall."
        ),
    )
    on_simplify_m: float = key(
        0.3,
        NONNEG,
        "m",
        "simulate --on: Douglas-Peucker tolerance of the skeleton path",
        note=(
            "ours: Douglas-Peucker tolerance of the skeleton path, m (a chord is kept only "
            "where it clears the walls)."
        ),
    )
    on_stop_spacing_m: float = key(
        15.0,
        POS,
        "m",
        ("simulate --on, a floor without rooms: spacing of corridor stops along the skeleton"),
        note=(
            "ours: a floor without rooms: corridor stops spread this far apart along the "
            "skeleton, m."
        ),
    )
    # --- phone pose and gait signal
    tilt_pitch_min_deg: float = key(
        2.0,
        NONNEG,
        "deg",
        "smallest constant phone pitch",
        note=(
            "ours: constant phone tilt: pitch range and roll limit, deg (so gravity is not "
            "exactly on z)."
        ),
    )
    tilt_pitch_max_deg: float = key(
        6.0,
        NONNEG,
        "deg",
        "largest constant phone pitch",
    )
    tilt_roll_max_deg: float = key(
        3.0,
        NONNEG,
        "deg",
        "largest constant phone roll",
    )
    vertical_amp_ms2: float = key(
        2.2,
        NONNEG,
        "m/s^2",
        "vertical gait acceleration amplitude of a hand-held phone",
        note=(
            "ours: vertical gait acceleration amplitude of a hand-held phone, m/s^2, with "
            "per-step relative jitter."
        ),
    )
    vertical_amp_jitter: float = key(
        0.15,
        NONNEG,
        "",
        "relative per-step jitter of the vertical gait amplitude",
    )
    second_harmonic: float = key(
        0.25,
        NONNEG,
        "",
        "relative second harmonic of the vertical gait signal (heel-strike shape)",
        note=("ours: relative second harmonic of the vertical gait signal (heel-strike shape)."),
    )
    forward_amp_ms2: float = key(
        0.8,
        NONNEG,
        "m/s^2",
        "forward oscillation amplitude (step frequency)",
        note=(
            "ours: forward oscillation (step frequency) and lateral sway (stride frequency) "
            "amplitudes, m/s^2."
        ),
    )
    lateral_amp_ms2: float = key(
        0.5,
        NONNEG,
        "m/s^2",
        "lateral sway amplitude (stride frequency)",
    )
    yaw_sway_deg: float = key(
        1.5,
        NONNEG,
        "deg",
        "phone yaw sway with the stride",
        note=(
            "ours: phone yaw sway with the stride, deg; slow hand yaw wander relative to the "
            "walking direction (sd deg, tau s)."
        ),
    )
    hand_yaw_sd_deg: float = key(
        1.5,
        NONNEG,
        "deg",
        "sd of the slow hand yaw wander relative to the walking direction",
    )
    hand_yaw_tau_s: float = key(
        5.0,
        POS,
        "s",
        "time constant of the slow hand yaw wander",
    )
    # --- accelerometer
    accel_noise_ms2: float = key(
        0.04,
        NONNEG,
        "m/s^2",
        "accelerometer white noise sd",
        note=(
            "ours: consumer MEMS accelerometer white noise and per-axis constant bias sd, m/s^2."
        ),
    )
    accel_bias_sd_ms2: float = key(
        0.05,
        NONNEG,
        "m/s^2",
        "sd of the accelerometer's constant per-axis bias",
    )
    # --- gyroscope
    gyro_noise_rads: float = key(
        0.003,
        NONNEG,
        "rad/s",
        "gyroscope white noise at 100 Hz",
        note=("ours: consumer MEMS gyroscope white noise at 100 Hz, rad/s (~0.17 deg/s)."),
    )
    gyro_bias_min_degs: float = key(
        0.05,
        NONNEG,
        "deg/s",
        "smallest initial |gyro bias| (log-uniform)",
        note=(
            "issue 3: slowly drifting gyro bias of about 0.05-0.5 deg/s (initial |bias|, "
            "log-uniform in this range)."
        ),
    )
    gyro_bias_max_degs: float = key(
        0.5,
        NONNEG,
        "deg/s",
        "largest initial |gyro bias| (log-uniform)",
    )
    gyro_bias_drift_degs: float = key(
        0.03,
        NONNEG,
        "deg/s",
        "sd of the gyro bias drift (Ornstein-Uhlenbeck)",
        note=("ours: bias drift (Ornstein-Uhlenbeck sd deg/s, time constant s)."),
    )
    gyro_bias_tau_s: float = key(
        200.0,
        POS,
        "s",
        "time constant of the gyro bias drift",
    )
    gyro_tremor_rads: float = key(
        0.05,
        NONNEG,
        "rad/s",
        "pitch/roll rate oscillation of the hand while walking",
        note=("ours: pitch/roll rate oscillation of the hand while walking, rad/s."),
    )
    # --- magnetometer
    earth_horizontal_ut: float = key(
        19.0,
        FINITE,
        "uT",
        "Earth field, horizontal component towards magnetic north",
        note=(
            "ours: Earth field (UK, IGRF): horizontal 19 uT towards magnetic north, vertical "
            "-44 uT (down)."
        ),
    )
    earth_vertical_ut: float = key(
        -44.0,
        FINITE,
        "uT",
        "Earth field, vertical component (negative: down)",
    )
    mag_anomaly_sd_ut: float = key(
        8.0,
        NONNEG,
        "uT",
        "sd per component of the building's smooth magnetic anomaly",
        note=(
            "issue 3: building anomaly 5-30 uT with correlation length 1-3 m; sd per "
            "component, length, Fourier features."
        ),
    )
    mag_corr_len_m: float = key(
        2.0,
        POS,
        "m",
        "correlation length of the smooth magnetic anomaly",
    )
    mag_features: int = key(
        96,
        COUNT,
        "",
        "Fourier features of the smooth magnetic anomaly",
    )
    mag_noise_ut: float = key(
        0.4,
        NONNEG,
        "uT",
        "magnetometer white noise sd",
        note=(
            "ours: calibrated phone magnetometer: white noise sd and residual hard-iron "
            "offset sd, uT."
        ),
    )
    mag_hard_iron_ut: float = key(
        0.3,
        NONNEG,
        "uT",
        "sd of the residual hard-iron offset",
    )
    mag_dipole_area_m2: float = key(
        30.0,
        NONNEG,
        "m^2",
        "one strong local anomaly (a point dipole) per this floor area",
        note=(
            "issue 12: strong local anomalies (steel pillars, cabinets, lifts) beside the "
            "smooth field: point dipoles, one per mag_dipole_area_m2 of the floor, "
            "mag_dipole_depth_m above or below the phone, field at 1 m log-uniform in "
            "mag_dipole_min_ut .. mag_dipole_max_ut. With them the tilt-compensated compass "
            "of a simulated walk errs more than ILC20's (benchmarks/results/heading.md)."
        ),
    )
    mag_dipole_min_ut: float = key(
        10.0,
        POS,
        "uT",
        "weakest dipole field at 1 m (log-uniform)",
    )
    mag_dipole_max_ut: float = key(
        80.0,
        POS,
        "uT",
        "strongest dipole field at 1 m (log-uniform)",
    )
    mag_dipole_depth_m: float = key(
        0.8,
        POS,
        "m",
        "height of a dipole above or below the phone",
    )
    # --- WiFi
    ap_area_m2: float = key(
        180.0,
        POS,
        "m^2",
        "one access point per this floor area",
        note=("ours: one access point per this floor area, m^2 (office WLAN density)."),
    )
    scan_min_s: float = key(
        2.0,
        POS,
        "s",
        "shortest interval between WiFi scans",
        note=("issue 3: a WiFi scan every 2-4 s."),
    )
    scan_max_s: float = key(
        4.0,
        POS,
        "s",
        "longest interval between WiFi scans",
    )
    tx_24_dbm: float = key(
        -38.0,
        FINITE,
        "dBm",
        "RSS at 1 m of a 2.4 GHz radio",
        note=("ours: RSS at 1 m of a 2.4 / 5 GHz radio, dBm, with per-radio sd, dB."),
    )
    tx_5_dbm: float = key(
        -45.0,
        FINITE,
        "dBm",
        "RSS at 1 m of a 5 GHz radio",
    )
    tx_sd_db: float = key(
        3.0,
        NONNEG,
        "dB",
        "per-radio sd of the RSS at 1 m",
    )
    path_loss_exp: float = key(
        2.2,
        POS,
        "",
        "log-distance path-loss exponent (walls counted separately)",
        note=(
            "ours: log-distance path-loss exponent (walls counted separately) and its per-AP sd."
        ),
    )
    path_loss_exp_sd: float = key(
        0.15,
        NONNEG,
        "",
        "per-AP sd of the path-loss exponent",
    )
    wall_24_db: float = key(
        3.5,
        NONNEG,
        "dB",
        "attenuation per interior wall at 2.4 GHz",
        note=("ours: attenuation per interior wall (plasterboard/partition), dB, 2.4 / 5 GHz."),
    )
    wall_5_db: float = key(
        5.0,
        NONNEG,
        "dB",
        "attenuation per interior wall at 5 GHz",
    )
    floor_24_db: float = key(
        18.0,
        NONNEG,
        "dB",
        "attenuation per floor slab at 2.4 GHz",
        note=(
            "ours: attenuation per floor (concrete slab), dB, 2.4 / 5 GHz; floor-to-floor "
            "height, m."
        ),
    )
    floor_5_db: float = key(
        22.0,
        NONNEG,
        "dB",
        "attenuation per floor slab at 5 GHz",
    )
    floor_height_m: float = key(
        3.6,
        POS,
        "m",
        "floor-to-floor height",
    )
    ap_height_m: float = key(
        1.5,
        NONNEG,
        "m",
        "ceiling-mounted APs sit this far above the phone",
        note=("ours: ceiling-mounted APs sit this far above the hand-held phone, m."),
    )
    shadow_sd_db: float = key(
        4.0,
        NONNEG,
        "dB",
        "sd of the spatially correlated shadowing",
        note=("ours: spatially correlated shadowing: sd dB, correlation length m."),
    )
    shadow_corr_m: float = key(
        4.0,
        POS,
        "m",
        "correlation length of the shadowing",
    )
    rss_noise_db: float = key(
        2.5,
        NONNEG,
        "dB",
        "per-reading temporal RSS noise",
        note=(
            "ours: per-reading temporal noise, dB; surveyor body loss for an AP behind the "
            "phone, dB."
        ),
    )
    body_loss_db: float = key(
        3.0,
        NONNEG,
        "dB",
        "surveyor body loss for an AP behind the phone",
    )
    miss_prob: float = key(
        0.02,
        FRAC,
        "fraction",
        "chance a heard BSSID is missing from a scan",
        note=("ours: chance a heard BSSID is missing from a scan."),
    )
    rss_floor_dbm: float = key(
        -100.0,
        FINITE,
        "dBm",
        "sensor floor",
        note=(
            "issue 3: -100 dBm sensor floor and a hearing cut-off (weaker readings are not "
            "reported), dBm."
        ),
    )
    hearing_cutoff_dbm: float = key(
        -90.0,
        FINITE,
        "dBm",
        "weaker readings are not reported",
    )
    # --- manual reference survey
    manual_grid_m: float = key(
        2.0,
        POS,
        "m",
        "grid spacing of the manual reference survey",
        note=(
            "issue 3 (paper's manual survey): reference grid spacing m, scans per point, "
            "clearance from walls m."
        ),
    )
    manual_scans: int = key(
        5,
        COUNT,
        "",
        "scans per reference point",
    )
    manual_wall_margin_m: float = key(
        0.4,
        NONNEG,
        "m",
        "clearance of a reference point from the walls",
    )
    # --- output
    truth_rate_hz: float = key(
        10.0,
        POS,
        "Hz",
        "rate of the dense truth table",
        note=("ours: rate of the dense truth table, Hz."),
    )
    tap_sigma_m: float = key(
        1.0,
        NONNEG,
        "m",
        "per-axis sd of a simulated tap's position error",
        note=(
            "ours, measured on ILC20 (benchmarks/diagnostics/tap_error.py, results/checkins.md): a "
            "simulated surveyor tap (simulate --checkins-every) is off the true position by a"
            " Gaussian of tap_sigma_m per axis, m, and its time stamp off the moment of that "
            "position by a Gaussian of tap_dt_sd_s, s. site1/F1: waypoints vs PF2, 1.08 m per"
            " axis at the stamp (an upper bound); corner waypoints vs the gyro's turn, -0.29 "
            "s mean, 0.64 s sd (RMS 0.70 s). With these defaults the simulated taps lie "
            "1.26-1.38 m per axis off the truth at their stamps (seeds 1-5, 10-minute office "
            "walks): no kinder than the real ones."
        ),
    )
    tap_dt_sd_s: float = key(
        1.0,
        NONNEG,
        "s",
        "sd of a simulated tap's time stamp error",
    )
    tap_blunder_share: float = key(
        0.015,
        FRAC,
        "fraction",
        "share of simulated taps that are mistakes",
        note=(
            "ours, measured likewise: mistaken taps. Of site1/F1's similarity residuals 2.4 %"
            " lie over 3 sigma (3.2 m) where a Gaussian leaves 1.1 %, 0.2 % over 5 sigma: "
            "about 1.5 % of taps are mistakes; each is off by tap_blunder_m more, in a random"
            " direction, m."
        ),
    )
    tap_blunder_m: float = key(
        5.0,
        NONNEG,
        "m",
        "extra position error of a mistaken tap, in a random direction",
    )
    start_epoch_ms: int = key(
        1_700_000_000_000,
        NONNEG,
        "ms",
        "clock of the first walk, ms since the Unix epoch",
        note=(
            "ours: clock of the first walk, ms since the Unix epoch (Nov 2023); later walks "
            "start one hour (or one walk duration) apart."
        ),
    )
