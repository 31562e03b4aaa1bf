"""Knobs of the survey simulator (the ``[sim]`` config section), with their value rules.

Defaults are realistic for a consumer phone; every value is documented in the ``[sim]``
section of ``configs/default.toml`` with its source. This module sits on the config floor
beside `pfsurvey.config`, which adds it as the ``sim`` section; `pfsurvey.sim` imports it
from here.
"""

from __future__ import annotations

from dataclasses import dataclass

from pfsurvey.config_rules import COUNT, FINITE, FRAC, FREE, NONNEG, POS

__all__ = ["SimConfig", "SIM_RULES", "SIM_ORDERED"]


@dataclass(frozen=True)
class SimConfig:
    """Simulator configuration (units in the field names).

    Groups: surveyor gait and route; phone pose; accelerometer; gyroscope;
    magnetometer; WiFi; manual reference survey; output.
    """

    # --- surveyor gait
    speed_min_ms: float = 1.0
    speed_max_ms: float = 1.5
    step_length_min_m: float = 0.6
    step_length_max_m: float = 0.85
    cadence_min_hz: float = 1.55
    cadence_max_hz: float = 1.9
    step_length_jitter: float = 0.05
    step_time_jitter: float = 0.04
    turn_slowdown: float = 0.25
    start_pause_s: float = 4.0
    room_pause_prob: float = 0.5
    pause_min_s: float = 2.0
    pause_max_s: float = 5.0
    # --- route geometry
    corner_radius_m: float = 0.5
    room_inset_m: float = 1.0
    lateral_sd_m: float = 0.12
    lateral_max_m: float = 0.25
    lateral_corr_m: float = 3.0
    edge_clearance_m: float = 0.5
    graph_radius_m: float = 3.2
    furniture: bool = True
    furniture_share: float = 0.35
    # --- simulate --on: routes on the walkable skeleton of a real floor (sim/on_floor.py)
    on_cell_m: float = 0.2
    on_min_clearance_m: float = 0.35
    on_wide_clearance_m: float = 1.0
    on_simplify_m: float = 0.3
    on_stop_spacing_m: float = 15.0
    # --- phone pose and gait signal
    tilt_pitch_min_deg: float = 2.0
    tilt_pitch_max_deg: float = 6.0
    tilt_roll_max_deg: float = 3.0
    vertical_amp_ms2: float = 2.2
    vertical_amp_jitter: float = 0.15
    second_harmonic: float = 0.25
    forward_amp_ms2: float = 0.8
    lateral_amp_ms2: float = 0.5
    yaw_sway_deg: float = 1.5
    hand_yaw_sd_deg: float = 1.5
    hand_yaw_tau_s: float = 5.0
    # --- accelerometer
    accel_noise_ms2: float = 0.04
    accel_bias_sd_ms2: float = 0.05
    # --- gyroscope
    gyro_noise_rads: float = 0.003
    gyro_bias_min_degs: float = 0.05
    gyro_bias_max_degs: float = 0.5
    gyro_bias_drift_degs: float = 0.03
    gyro_bias_tau_s: float = 200.0
    gyro_tremor_rads: float = 0.05
    # --- magnetometer
    earth_horizontal_ut: float = 19.0
    earth_vertical_ut: float = -44.0
    mag_anomaly_sd_ut: float = 8.0
    mag_corr_len_m: float = 2.0
    mag_features: int = 96
    mag_noise_ut: float = 0.4
    mag_hard_iron_ut: float = 0.3
    mag_dipole_area_m2: float = 30.0
    mag_dipole_min_ut: float = 10.0
    mag_dipole_max_ut: float = 80.0
    mag_dipole_depth_m: float = 0.8
    # --- WiFi
    ap_area_m2: float = 180.0
    scan_min_s: float = 2.0
    scan_max_s: float = 4.0
    tx_24_dbm: float = -38.0
    tx_5_dbm: float = -45.0
    tx_sd_db: float = 3.0
    path_loss_exp: float = 2.2
    path_loss_exp_sd: float = 0.15
    wall_24_db: float = 3.5
    wall_5_db: float = 5.0
    floor_24_db: float = 18.0
    floor_5_db: float = 22.0
    floor_height_m: float = 3.6
    ap_height_m: float = 1.5
    shadow_sd_db: float = 4.0
    shadow_corr_m: float = 4.0
    rss_noise_db: float = 2.5
    body_loss_db: float = 3.0
    miss_prob: float = 0.02
    rss_floor_dbm: float = -100.0
    hearing_cutoff_dbm: float = -90.0
    # --- manual reference survey
    manual_grid_m: float = 2.0
    manual_scans: int = 5
    manual_wall_margin_m: float = 0.4
    # --- output
    truth_rate_hz: float = 10.0
    tap_sigma_m: float = 1.0
    tap_dt_sd_s: float = 1.0
    tap_blunder_share: float = 0.015
    tap_blunder_m: float = 5.0
    start_epoch_ms: int = 1_700_000_000_000


#: one rule per ``sim`` key, listed key by key like the rest (see `pfsurvey.config.RULES`)
SIM_RULES: dict[tuple[str, str], object] = {
    ("sim", k): POS
    for k in (
        "speed_min_ms",
        "speed_max_ms",
        "step_length_min_m",
        "step_length_max_m",
        "cadence_min_hz",
        "cadence_max_hz",
        "lateral_corr_m",
        "graph_radius_m",
        "hand_yaw_tau_s",
        "gyro_bias_tau_s",
        "mag_corr_len_m",
        "ap_area_m2",
        "scan_min_s",
        "scan_max_s",
        "path_loss_exp",
        "floor_height_m",
        "shadow_corr_m",
        "manual_grid_m",
        "truth_rate_hz",
    )
}
SIM_RULES.update(
    {
        ("sim", k): NONNEG
        for k in (
            "step_length_jitter",
            "step_time_jitter",
            "start_pause_s",
            "pause_min_s",
            "pause_max_s",
            "corner_radius_m",
            "room_inset_m",
            "lateral_sd_m",
            "lateral_max_m",
            "edge_clearance_m",
            "tilt_pitch_min_deg",
            "tilt_pitch_max_deg",
            "tilt_roll_max_deg",
            "vertical_amp_ms2",
            "vertical_amp_jitter",
            "second_harmonic",
            "forward_amp_ms2",
            "lateral_amp_ms2",
            "yaw_sway_deg",
            "hand_yaw_sd_deg",
            "accel_noise_ms2",
            "accel_bias_sd_ms2",
            "gyro_noise_rads",
            "gyro_bias_min_degs",
            "gyro_bias_max_degs",
            "gyro_bias_drift_degs",
            "gyro_tremor_rads",
            "mag_anomaly_sd_ut",
            "mag_noise_ut",
            "mag_hard_iron_ut",
            "tx_sd_db",
            "path_loss_exp_sd",
            "wall_24_db",
            "wall_5_db",
            "floor_24_db",
            "floor_5_db",
            "ap_height_m",
            "shadow_sd_db",
            "rss_noise_db",
            "body_loss_db",
            "manual_wall_margin_m",
            "start_epoch_ms",
            "tap_sigma_m",
            "tap_dt_sd_s",
            "tap_blunder_m",
        )
    }
)
SIM_RULES.update(
    {
        ("sim", k): FRAC
        for k in (
            "turn_slowdown",
            "room_pause_prob",
            "furniture_share",
            "miss_prob",
            "tap_blunder_share",
        )
    }
)
SIM_RULES.update(
    {
        ("sim", k): FINITE
        for k in (
            "earth_horizontal_ut",
            "earth_vertical_ut",
            "tx_24_dbm",
            "tx_5_dbm",
            "rss_floor_dbm",
            "hearing_cutoff_dbm",
        )
    }
)
SIM_RULES.update(
    {
        ("sim", "furniture"): FREE,
        ("sim", "mag_features"): COUNT,
        ("sim", "manual_scans"): COUNT,
        ("sim", "mag_dipole_area_m2"): NONNEG,
        ("sim", "mag_dipole_min_ut"): POS,
        ("sim", "mag_dipole_max_ut"): POS,
        ("sim", "mag_dipole_depth_m"): POS,
        ("sim", "on_cell_m"): POS,
        ("sim", "on_min_clearance_m"): POS,
        ("sim", "on_wide_clearance_m"): POS,
        ("sim", "on_simplify_m"): NONNEG,
        ("sim", "on_stop_spacing_m"): POS,
    }
)

#: rules across keys: (section, a, b) means a <= b
SIM_ORDERED: tuple[tuple[str, str, str], ...] = (
    ("sim", "speed_min_ms", "speed_max_ms"),
    ("sim", "step_length_min_m", "step_length_max_m"),
    ("sim", "cadence_min_hz", "cadence_max_hz"),
    ("sim", "pause_min_s", "pause_max_s"),
    ("sim", "tilt_pitch_min_deg", "tilt_pitch_max_deg"),
    ("sim", "gyro_bias_min_degs", "gyro_bias_max_degs"),
    ("sim", "scan_min_s", "scan_max_s"),
    ("sim", "mag_dipole_min_ut", "mag_dipole_max_ut"),
    ("sim", "on_min_clearance_m", "on_wide_clearance_m"),
)
