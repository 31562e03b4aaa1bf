"""A config section as a stage's cache key sees it (`cache_section`) and its hash."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

from pfsurvey.config.tables import NEUTRAL

__all__ = ["cache_section", "section_hash"]


def cache_section(name: str, section: Any) -> dict[str, Any]:
    """The config section ``name`` (a frozen dataclass) as a stage's cache key sees it: its
    keys and values, less the `NEUTRAL` keys that hold their neutral value."""
    out = dataclasses.asdict(section)
    for (sec, k), value in NEUTRAL.items():
        if sec == name and k in out and out[k] == value:
            del out[k]
    return out


def section_hash(section: Any, name: str | None = None) -> str:
    """Stable hash of one config section (a frozen dataclass), for cache keys; with its
    ``name``, as `cache_section` sees it. (An internal digest: inf is hashed as Python's
    ``json.dumps`` spells it, ``Infinity``, so that existing cache keys stay valid.)"""
    data = dataclasses.asdict(section) if name is None else cache_section(name, section)
    blob = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
