"""How a config key is declared, and how its declaration is read back.

How a config key is declared: `key` puts its default, rule, unit, doc and provenance note
in the dataclass field's metadata; `inherit` re-declares a base section's key with another
default; `key_info` and `section_keys` read them back (loader, TOML writer, ``--explain``).

Examples
--------
>>> from dataclasses import dataclass
>>> from pfsurvey.config.rules import POS
>>> @dataclass(frozen=True)
... class Demo:
...     radius_m: float = key(3.0, POS, "m", "search radius", note="ours: a guess.")
>>> key_info(Demo, "radius_m").unit, Demo().radius_m
('m', 3.0)
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any, TypeVar

from pfsurvey.config.rules import Rule

__all__ = ["KeyInfo", "key", "inherit", "key_info", "section_keys", "NO_NEUTRAL"]

T = TypeVar("T")

_META = "pfsurvey.config"


class _NoNeutral:
    def __repr__(self) -> str:
        return "NO_NEUTRAL"


#: `inherit`'s default for ``neutral``: keep the base key's
_KEEP: Any = object()

#: `KeyInfo.neutral` of a key that has no neutral value (the usual case)
NO_NEUTRAL: Any = _NoNeutral()


@dataclass(frozen=True)
class KeyInfo:
    """What one config key declares besides its name, type and default.

    Attributes
    ----------
    rule : Rule
        The value rule checked at load (`pfsurvey.config.rules`).
    unit : str
        Unit of the value ("m", "deg", "s", ...; "" for a name, switch or plain number).
        A key in "deg" or "deg/s" is handed to the algorithms in radians by
        `pfsurvey.config.units.in_si`.
    doc : str
        One line: what the key does.
    note : str
        Where the default comes from ("paper ...", "ours ...", with the measurement):
        the comment above the key in ``configs/default.toml``. "" = none, the key is
        described by the comment of the key before it there.
    neutral : Any
        For a key added after its stage's outputs were fixed: the value that reproduces
        them. While the key holds it, it stays out of the stage's cache key
        (`pfsurvey.config.cache.cache_section`). `NO_NEUTRAL` for every other key.
    unlisted : str
        A benchmark-only experiment key left out of ``configs/default.toml``: the script
        that still compares it ("" for every listed key).
    """

    rule: Rule
    unit: str
    doc: str
    note: str = ""
    neutral: Any = NO_NEUTRAL
    unlisted: str = ""


def key(
    default: T,
    rule: Rule,
    unit: str,
    doc: str,
    note: str = "",
    *,
    neutral: Any = NO_NEUTRAL,
    unlisted: str = "",
) -> T:
    """A config key: a frozen dataclass field with ``default`` and its `KeyInfo`.

    Parameters
    ----------
    default : bool, int, float or str
    rule, unit, doc, note, neutral, unlisted
        As `KeyInfo`'s attributes.
    """
    info = KeyInfo(rule, unit, doc, note, neutral, unlisted)
    out: T = dataclasses.field(default=default, metadata={_META: info})
    return out


def inherit(base: type, name: str, default: T, note: str | None = None, neutral: Any = _KEEP) -> T:
    """Re-declare the key ``name`` of the section class ``base`` in a subclass with another
    ``default`` (and ``note``, the comment above it in default.toml); rule, unit and doc stay
    the base's. ``neutral`` replaces the base's neutral value (`NO_NEUTRAL`: none), for a
    key whose subclass default is not the value that reproduces the outputs from before the
    key existed."""
    info = key_info(base, name)
    if note is not None:
        info = dataclasses.replace(info, note=note)
    if neutral is not _KEEP:
        info = dataclasses.replace(info, neutral=neutral)
    out: T = dataclasses.field(default=default, metadata={_META: info})
    return out


def key_info(section: Any, name: str) -> KeyInfo:
    """The `KeyInfo` of key ``name`` of a section class (or instance)."""
    return section_keys(section)[name][1]


def section_keys(section: Any) -> dict[str, tuple[dataclasses.Field[Any], KeyInfo]]:
    """Every key of a section class (or instance), in declaration order: name -> (field,
    `KeyInfo`). A field declared without `key` is a programming error (``KeyError``).
    The dict is shared (cached per class): do not change it."""
    return _keys_of(section if isinstance(section, type) else type(section))


@functools.cache
def _keys_of(typ: type) -> dict[str, tuple[dataclasses.Field[Any], KeyInfo]]:
    return {f.name: (f, f.metadata[_META]) for f in dataclasses.fields(typ)}
