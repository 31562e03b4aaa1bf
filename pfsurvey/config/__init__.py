"""Configuration: one frozen dataclass per section, each key declared once, loaded from TOML.

Where things are:

- `pfsurvey.config.keys`: how a key is declared (`key`: default, rule, unit, doc, note);
- `pfsurvey.config.sections`, `.filter_sections` (``[pf1]``, ``[pf2]``), `.sim`,
  `.floorplan`: the sections; `.root`: `Config`;
- `pfsurvey.config.rules`: the rule kinds; `.tables`: the per-key tables read off the
  declarations and the value checks;
- `pfsurvey.config.load`: defaults, then ``--config FILE``, then ``--set section.key=value``
  (an unknown section or key is an error);
- `pfsurvey.config.toml_text`: ``configs/default.toml`` generated from the declarations
  (``python -m pfsurvey.config --write-default``) and ``pfsurvey config``'s TOML;
- `pfsurvey.config.explain`: ``pfsurvey config --explain KEY``;
- `pfsurvey.config.units`: degrees to radians, the one place;
- `pfsurvey.config.jsonform`: the strict-JSON spelling of a config (run.json, the index);
- `pfsurvey.config.cache`: a section as a stage's cache key sees it.

Adding a key: docs/decisions.md, "Adding a config key".
"""

from __future__ import annotations

from pfsurvey.config.cache import cache_section, section_hash
from pfsurvey.config.filter_sections import (
    ABLATION_NAMES,
    N_MIN_RULE_NAMES,
    PARENT_DRAW_NAMES,
    SMOOTHER_NAMES,
    STEP_LENGTH_NAMES,
    FilterConfig,
    PF1Config,
    PF2Config,
)
from pfsurvey.config.floorplan import IMDF_OPEN, IMDF_WALKABLE, FloorplanImportConfig, ImageConfig
from pfsurvey.config.jsonform import config_json
from pfsurvey.config.keys import KeyInfo, key, key_info, section_keys
from pfsurvey.config.load import config_from_dict, load_config, parse_set
from pfsurvey.config.root import Config, section_types
from pfsurvey.config.rules import ConfigError
from pfsurvey.config.sections import (
    HEADING_SOURCE_NAMES,
    QUALITY_NAMES,
    SCHEDULER_NAMES,
    START_METHOD_NAMES,
    CheckinsConfig,
    ClosuresConfig,
    FingerprintsConfig,
    GPMapConfig,
    IngestConfig,
    LocateConfig,
    QualityConfig,
    RSS90Config,
    RunConfig,
    StepsConfig,
    StraightConfig,
    SurveyPointsConfig,
)
from pfsurvey.config.sim import SimConfig
from pfsurvey.config.tables import (
    CHOICES,
    NEUTRAL,
    ORDERED,
    RULES,
    UNLISTED,
    check_config,
    check_value,
)
from pfsurvey.config.toml_text import DEFAULT_TOML, config_to_toml, default_toml
from pfsurvey.config.units import in_si

#: the old private name of `section_types` (tests and tools use it)
_section_types = section_types

__all__ = [
    "Config",
    "ConfigError",
    "load_config",
    "cache_section",
    "config_from_dict",
    "config_json",
    "section_hash",
    "section_types",
    "parse_set",
    "DEFAULT_TOML",
    "default_toml",
    "config_to_toml",
    "in_si",
    "KeyInfo",
    "key",
    "key_info",
    "section_keys",
    "RULES",
    "CHOICES",
    "NEUTRAL",
    "ORDERED",
    "UNLISTED",
    "check_config",
    "check_value",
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
    "SimConfig",
    "ImageConfig",
    "FloorplanImportConfig",
    "IMDF_WALKABLE",
    "IMDF_OPEN",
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
