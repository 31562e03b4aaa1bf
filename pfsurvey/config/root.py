"""`Config`: every config section, by its TOML name, in the order of ``configs/default.toml``."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from pfsurvey.config.filter_sections import PF1Config, PF2Config
from pfsurvey.config.floorplan import FloorplanImportConfig, ImageConfig
from pfsurvey.config.rules import ConfigError
from pfsurvey.config.sections import (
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

__all__ = ["Config", "section_types"]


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
        if name not in section_types():
            raise ConfigError(f"unknown config section {name!r}")
        return getattr(self, name)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return dataclasses.asdict(self)


def section_types() -> dict[str, type]:
    """Section name -> its dataclass, in `Config`'s order."""
    return {f.name: f.default_factory for f in dataclasses.fields(Config)}  # type: ignore[misc]
