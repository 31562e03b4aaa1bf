"""Per-key tables read off the declarations (`pfsurvey.config.keys`), and the value checks.

Nothing here is written by hand: `RULES`, `CHOICES`, `NEUTRAL`, `UNLISTED` and `ORDERED` are
built from the sections' field metadata and ``ORDERED`` class attributes, for the loader
(`pfsurvey.config.load`), the cache key (`pfsurvey.config.cache`) and the tests.
"""

from __future__ import annotations

from typing import Any

from pfsurvey.config.keys import NO_NEUTRAL, KeyInfo, section_keys
from pfsurvey.config.root import section_types
from pfsurvey.config.rules import ConfigError, OneOf, Rule

__all__ = [
    "RULES",
    "CHOICES",
    "NEUTRAL",
    "UNLISTED",
    "ORDERED",
    "INFO",
    "check_value",
    "check_config",
]

#: (section, key) -> its `KeyInfo`, every key of every section
INFO: dict[tuple[str, str], KeyInfo] = {
    (sec, name): info
    for sec, typ in section_types().items()
    for name, (_, info) in section_keys(typ).items()
}

#: (section, key) -> its value rule
RULES: dict[tuple[str, str], Rule] = {k: info.rule for k, info in INFO.items()}

#: string keys with a fixed set of values (the `OneOf` rules)
CHOICES: dict[tuple[str, str], tuple[str, ...]] = {
    k: r.values for k, r in RULES.items() if isinstance(r, OneOf)
}

#: keys added after their stage's outputs were fixed, with the value that reproduces those
#: outputs: while a key holds that value it is left out of the stage's cache key
#: (`pfsurvey.config.cache.cache_section`), so that adding the key keeps every cached
#: result; ``tests/filters/test_same_outputs.py`` guards the "reproduces" for the filters
NEUTRAL: dict[tuple[str, str], Any] = {
    k: info.neutral for k, info in INFO.items() if info.neutral is not NO_NEUTRAL
}

#: keys the loader accepts that configs/default.toml leaves out: experiments that are off
#: and did not help, kept only because a benchmark still compares them (key -> that script)
UNLISTED: dict[tuple[str, str], str] = {
    k: info.unlisted for k, info in INFO.items() if info.unlisted
}

#: rules across keys of one section: (section, a, b) means a <= b
ORDERED: tuple[tuple[str, str, str], ...] = tuple(
    (sec, a, b) for sec, typ in section_types().items() for a, b in getattr(typ, "ORDERED", ())
)


def check_value(section: str, key: str, value: Any) -> None:
    """Raise `ConfigError` when ``value`` breaks the rule of ``section.key``."""
    problem = RULES[(section, key)].check(value)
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
