"""The value rules of the configuration: each config key is checked by one of these.

A rule's ``check(value)`` returns None when the value is fine, else what was expected
(e.g. ``"a value > 0"``); `pfsurvey.config.tables.check_value` turns that into a `ConfigError`.
Type checks (a number, an integer, a string) come first, in `pfsurvey.config.load`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = [
    "ConfigError",
    "Num",
    "OneOf",
    "NameList",
    "Free",
    "Rule",
    "POS",
    "NONNEG",
    "COUNT",
    "FRAC",
    "FINITE",
    "FREE",
]


class ConfigError(ValueError):
    """A configuration file or override is invalid."""


@dataclass(frozen=True)
class Num:
    """A finite number in a range (``None``: unbounded); ``inf_ok`` also allows +inf."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    inf_ok: bool = False

    def check(self, v: Any) -> str | None:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return None  # the type check reports it
        if v != v or (v in (float("inf"), float("-inf")) and not (self.inf_ok and v > 0)):
            return "a finite number" + (" (or inf)" if self.inf_ok else "")
        lo_ok = self.lo is None or (v > self.lo if self.lo_open else v >= self.lo)
        hi_ok = self.hi is None or (v < self.hi if self.hi_open else v <= self.hi)
        if lo_ok and hi_ok:
            return None
        return self.describe()

    def describe(self) -> str:
        return self._range() + (" (or inf)" if self.inf_ok else "")

    def _range(self) -> str:
        if self.lo is not None and self.hi is not None:
            return (
                f"a value in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}"
                f"{')' if self.hi_open else ']'}"
            )
        if self.lo is not None:
            return f"a value {'>' if self.lo_open else '>='} {self.lo:g}"
        if self.hi is not None:
            return f"a value {'<' if self.hi_open else '<='} {self.hi:g}"
        return "a finite number"


@dataclass(frozen=True)
class OneOf:
    """One of a fixed set of strings."""

    values: tuple[str, ...]

    def check(self, v: Any) -> str | None:
        return None if v in self.values else self.describe()

    def describe(self) -> str:
        return f"one of {', '.join(self.values)}"


@dataclass(frozen=True)
class NameList:
    """Comma-separated names from a fixed set ("" = none)."""

    values: tuple[str, ...]

    def describe(self) -> str:
        return f'comma-separated names from {", ".join(self.values)} ("" = none)'

    def check(self, v: Any) -> str | None:
        if not isinstance(v, str):
            return None
        bad = [n.strip() for n in v.split(",") if n.strip() and n.strip() not in self.values]
        return (
            None
            if not bad
            else (
                f"comma-separated names from {', '.join(self.values)} (unknown: {', '.join(bad)})"
            )
        )


@dataclass(frozen=True)
class Free:
    """Any value of the field's type (a seed, a switch)."""

    def check(self, v: Any) -> str | None:
        return None

    def describe(self) -> str:
        return "any value of the key's type"


#: what every rule kind offers: ``check(value) -> problem or None`` and ``describe()``
Rule = Num | OneOf | NameList | Free

POS = Num(0, lo_open=True)  # > 0
NONNEG = Num(0)  # >= 0
COUNT = Num(1)  # an integer >= 1
FRAC = Num(0, 1)  # [0, 1]
FINITE = Num()
FREE = Free()
