"""Configuration: one frozen dataclass per stage section, loaded from TOML.

The defaults below are the paper's parameters; ``configs/default.toml`` documents
each one with its source (all but the benchmark-only experiment keys of `UNLISTED`) and a
test asserts the two agree. Load order: dataclass
defaults, then ``--config FILE`` (any subset of sections/keys), then each
``--set section.key=value``. An unknown section or key is an error.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pfsurvey.config_floorplan import FloorplanImportConfig
from pfsurvey.config_image import ImageConfig
from pfsurvey.config_rules import ConfigError
from pfsurvey.config_sim import SimConfig
from pfsurvey.config_values import (  # noqa: F401 - the value rules, re-exported
    ABLATION_NAMES,
    CHOICES,
    HEADING_SOURCE_NAMES,
    N_MIN_RULE_NAMES,
    NEUTRAL,
    ORDERED,
    QUALITY_NAMES,
    RULES,
    SCHEDULER_NAMES,
    SMOOTHER_NAMES,
    START_METHOD_NAMES,
    UNLISTED,
    check_config,
    check_value,
)

__all__ = [
    "Config",
    "ConfigError",
    "load_config",
    "cache_section",
    "config_from_dict",
    "section_hash",
    "DEFAULT_TOML",
]

DEFAULT_TOML = Path(__file__).resolve().parents[1] / "configs" / "default.toml"


@dataclass(frozen=True)
class IngestConfig:
    max_bad_line_share: float = 0.01
    warn_lines: int = 3
    no_floorplan_margin_m: float = 5.0
    tap_tolerance_m: float = 1.0
    floor_change_min_hpa: float = 0.2


@dataclass(frozen=True)
class CheckinsConfig:
    """Surveyor check-ins (``walks/<walk>/checkins.parquet``, `pfsurvey.io.checkins`).

    Attributes
    ----------
    sigma_m : float
        Position sigma of a tap written by an importer, m.
    chain_gap_s : float
        Walk k+1 chains onto walk k (same floor and device) when it starts at most this
        long after walk k ends, s (`pfsurvey.io.chains`).
    chain_sigma_m : float
        Position sigma of a chain check-in (walk k+1's start as walk k's end), m: the tap's
        own error plus where the surveyor walked during the gap.
    """

    sigma_m: float = 1.0
    chain_gap_s: float = 10.0
    chain_sigma_m: float = 2.5


@dataclass(frozen=True)
class StepsConfig:
    step_length_m: float = 0.75
    lowpass_hz: float = 3.0
    min_step_interval_s: float = 0.3
    min_peak_height_ms2: float = 0.6
    min_prominence_ms2: float = 0.5
    gravity_tau_s: float = 1.0
    gyro_bias_at_rest: bool = True
    rest_accel_std_ms2: float = 0.3
    rest_min_s: float = 1.0
    position_lag_steps: float = 0.5
    heading_source: str = "auto"
    compass_sigma_floor_deg: float = 10.0
    compass_max_field_dev: float = 0.15
    compass_min_usable_share: float = 0.2
    compass_max_spread_deg: float = 30.0
    weinberg_k: float = 0.40


@dataclass(frozen=True)
class FilterConfig:
    """The particle filter's keys, shared by the ``[pf1]`` and ``[pf2]`` sections.

    Each section is flat in TOML; `PF1Config` and `PF2Config` extend this class with their
    own keys (and PF2 with its own defaults for the KLD bins, n_min, n_max and seed).
    `pfsurvey.filters.specs.filter_specs` turns one into the filter's specs. The defaults
    are PF1's (the paper's, see configs/default.toml).
    """

    sigma_l_frac: float = 0.5
    sigma_dtheta_deg: float = 0.5
    bin_xy_m: float = 2.0
    bin_theta_deg: float = 30.0
    kld_delta: float = 0.01
    kld_epsilon: float = 0.0109238
    n_min: int = 504
    n_min_rule: str = "paper"
    n_max: int = 100000
    parent_draw: str = "multinomial"
    resampling: str = "paper"
    ess_threshold: float = 0.5
    init_radius_m: float = 1.0
    init_heading_sigma_deg: float = 10.0
    init_uniform_share: float = 0.0
    compass_sigma_deg: float = 0.0
    compass_outlier_weight: float = 0.5
    smoother: str = "pruning"
    recovery_radius_m: float = 3.0
    recovery_noise_factor: float = 3.0
    cloud_snapshots: int = 4
    seed: int = 0


@dataclass(frozen=True)
class PF1Config(FilterConfig):
    """``[pf1]``: the shared filter keys, the smoothers' parameters and the baselines."""

    fl_lag_steps: int = 20
    ffbsi_trajectories: int = 100
    ffbsm_max_particles: int = 2000
    ffbs_sigma_reg_deg: float = 5.0
    baselines: str = ""


@dataclass(frozen=True)
class StraightConfig:
    turn_threshold_deg: float = 5.0
    min_run_steps: int = 10


@dataclass(frozen=True)
class ClosuresConfig:
    msp_radius_m: float = 3.0
    msp_min_sep_steps: int = 10
    msp_max_sep_steps: int = 0
    min_segment_steps: int = 4
    mag_features: str = "components"
    mag_rate_hz: float = 10.0
    gravity_tau_s: float = 8.0
    min_length_m: float = 2.5
    max_length_ratio: float = 2.0
    max_mean_dist_m: float = 3.0
    max_dist_var_m2: float = 1.0
    split_run_samples: int = 2
    max_cost_ratio: float = 1.5
    cost_split_window: int = 0


@dataclass(frozen=True)
class PF2Config(FilterConfig):
    """``[pf2]``: the shared filter keys with PF2's bins, n_min, n_max and seed, and the
    straight-line and loop-closure weights. Its smoother runs with the default
    `pfsurvey.filters.specs.SmootherParams` (no keys for them here)."""

    bin_xy_m: float = 0.5
    bin_theta_deg: float = 1.0
    n_min: int = 16433
    n_max: int = 16433
    resampling: str = "lineage"
    seed: int = 1
    sigma_alpha_deg: float = 2.5
    sigma_d_m: float = 1.0
    use_straight: bool = True
    use_closures: bool = True
    parallel_radius_m: float = 5.0
    parallel_room_radius_m: float = float("inf")
    store_float32: bool = True
    ablations: str = ""
    closure_outlier_weight: float = 0.05
    step_length: str = "pf1"
    step_length_min_steps: int = 200
    use_checkins: bool = True
    checkin_sigma_m: float = 0.0
    checkin_time_sigma_s: float = 0.0
    checkin_outlier_sigmas: float = 5.0
    checkin_stride_sd_frac: float = 0.0
    checkin_stride_drift_frac: float = 0.0
    checkin_heading_sigma_factor: float = 1.0
    checkin_interpolate: bool = False


@dataclass(frozen=True)
class SurveyPointsConfig:
    max_age_ms: int = 5000


@dataclass(frozen=True)
class QualityConfig:
    spread_ambiguous_m: float = 2.0
    spread_lost_m: float = 6.0
    spread_max_factor: float = 0.5
    second_mode_ambiguous: float = 0.5
    pf1_pf2_ambiguous_m: float = 3.0
    heading_ambiguous_deg: float = 30.0
    heading_lost_deg: float = 60.0
    mode_sep_m: float = 6.0


@dataclass(frozen=True)
class GPMapConfig:
    grid_m: float = 1.0
    max_dist_from_path_m: float = 5.0
    min_points: int = 20
    mean: str = "constant"
    unheard_dbm: float = -100.0
    length_scale_m: float = 5.0
    signal_std_db: float = 8.0
    noise_std_db: float = 4.0
    support_m: float = 2.0
    min_noise_std_db: float = 3.0
    hyper_groups: str = "floor"
    fit_hyper: bool = True
    fit_points: int = 600
    fit_aps: int = 30
    include_noise: bool = True
    var_neighbours: int = 64
    reference: str = "auto"
    ref_max_age_ms: int = 5000
    seed: int = 0
    exclude_quality: str = "lost"


@dataclass(frozen=True)
class RSS90Config:
    quantile: float = 0.9
    cdf_points: int = 101


@dataclass(frozen=True)
class LocateConfig:
    unheard_std_db: float = 6.0
    estimator: str = "mean"


@dataclass(frozen=True)
class FingerprintsConfig:
    schema_version: int = 1


@dataclass(frozen=True)
class RunConfig:
    scheduler: str = "distributed"
    workers: int = 2
    start_method: str = "forkserver"
    dashboard: str = ""


@dataclass(frozen=True)
class Config:
    """All sections. Attribute names are the TOML section names."""

    ingest: IngestConfig = field(default_factory=IngestConfig)
    checkins: CheckinsConfig = field(default_factory=CheckinsConfig)
    steps: StepsConfig = field(default_factory=StepsConfig)
    pf1: PF1Config = field(default_factory=PF1Config)
    straight: StraightConfig = field(default_factory=StraightConfig)
    closures: ClosuresConfig = field(default_factory=ClosuresConfig)
    pf2: PF2Config = field(default_factory=PF2Config)
    survey_points: SurveyPointsConfig = field(default_factory=SurveyPointsConfig)
    quality: QualityConfig = field(default_factory=QualityConfig)
    gpmap: GPMapConfig = field(default_factory=GPMapConfig)
    rss90: RSS90Config = field(default_factory=RSS90Config)
    locate: LocateConfig = field(default_factory=LocateConfig)
    fingerprints: FingerprintsConfig = field(default_factory=FingerprintsConfig)
    run: RunConfig = field(default_factory=RunConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    floorplan_image: ImageConfig = field(default_factory=ImageConfig)
    floorplan_import: FloorplanImportConfig = field(default_factory=FloorplanImportConfig)

    def section(self, name: str) -> Any:
        """Return one section by name; ``ConfigError`` if there is none."""
        if name not in _section_types():
            raise ConfigError(f"unknown config section {name!r}")
        return getattr(self, name)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return dataclasses.asdict(self)


def _section_types() -> dict[str, type]:
    return {f.name: f.default_factory for f in dataclasses.fields(Config)}  # type: ignore[misc]


def _coerce(section: str, key: str, value: Any, typ: Any) -> Any:
    where = f"{section}.{key}"
    choices = CHOICES.get((section, key))
    if choices is not None and value not in choices:
        raise ConfigError(f"{where}: expected one of {', '.join(choices)}, got {value!r}")
    typ = {"float": float, "int": int, "str": str, "bool": bool}.get(typ, typ)
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def _checked(section: str, key: str, value: Any, typ: Any) -> Any:
    value = _coerce(section, key, value, typ)
    check_value(section, key, value)
    return value


def _merge(base: dict[str, dict[str, Any]], new: dict[str, Any], source: str) -> None:
    types = _section_types()
    for sec, body in new.items():
        if sec not in types:
            raise ConfigError(f"{source}: unknown config section [{sec}]")
        if not isinstance(body, dict):
            raise ConfigError(f"{source}: [{sec}] must be a table")
        ftypes = {f.name: f.type for f in dataclasses.fields(types[sec])}
        for key, value in body.items():
            if key not in ftypes:
                raise ConfigError(
                    f"{source}: unknown key {sec}.{key} (known: {', '.join(sorted(ftypes))})"
                )
            base[sec][key] = _checked(sec, key, value, ftypes[key])


def parse_set(expr: str) -> dict[str, dict[str, Any]]:
    """Parse ``section.key=value`` (value in TOML syntax, bare words taken as strings)."""
    if "=" not in expr or "." not in expr.split("=", 1)[0]:
        raise ConfigError(f"--set {expr!r}: expected section.key=value")
    lhs, rhs = expr.split("=", 1)
    sec, key = lhs.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {rhs.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs.strip()
    return {sec: {key: value}}


def load_config(files: Iterable[str | Path] = (), sets: Iterable[str] = ()) -> Config:
    """Build a `Config` from defaults, TOML files and ``section.key=value`` overrides.

    Parameters
    ----------
    files : iterable of path
        TOML files applied in order; each may hold any subset of sections and keys.
    sets : iterable of str
        Overrides such as ``"pf1.n_min=1000"`` applied after the files.

    Raises
    ------
    ConfigError
        On an unreadable file, an unknown section or key, or a value of the wrong type.
    """
    merged = Config().to_dict()
    for f in files:
        path = Path(f)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{path}: config file not found") from None
        except UnicodeDecodeError as exc:
            from pfsurvey.errors import not_utf8

            raise ConfigError(f"{path}: {not_utf8(path.read_bytes(), exc)}") from None
        except OSError as exc:
            raise ConfigError(f"{path}: cannot read config file: {exc.strerror or exc}") from None
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{path}: invalid TOML: {exc}") from None
        _merge(merged, data, str(path))
    for expr in sets:
        _merge(merged, parse_set(expr), f"--set {expr}")
    check_config(merged, "config")
    types = _section_types()
    return Config(**{sec: types[sec](**vals) for sec, vals in merged.items()})


def config_from_dict(data: dict[str, Any], source: str = "<dict>") -> Config:
    """A `Config` from a dict of sections (as `Config.to_dict` gives), validated."""
    merged = Config().to_dict()
    _merge(merged, data, source)
    check_config(merged, source)
    types = _section_types()
    return Config(**{sec: types[sec](**vals) for sec, vals in merged.items()})


def cache_section(name: str, section: Any) -> dict[str, Any]:
    """The config section ``name`` (a frozen dataclass) as a stage's cache key sees it: its
    keys and values, less the `NEUTRAL` keys that hold their neutral value."""
    out = dataclasses.asdict(section)
    for (sec, key), value in NEUTRAL.items():
        if sec == name and key in out and out[key] == value:
            del out[key]
    return out


def section_hash(section: Any, name: str | None = None) -> str:
    """Stable hash of one config section (a frozen dataclass), for cache keys; with its
    ``name``, as `cache_section` sees it."""
    data = dataclasses.asdict(section) if name is None else cache_section(name, section)
    blob = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
