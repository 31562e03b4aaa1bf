"""The config as strict JSON, with non-finite floats spelled as strings.

The config as strict JSON (run.json, the index): a non-finite float is the string
``"inf"``, ``"-inf"`` or ``"nan"`` (JSON has no such numbers), read back to the float by
`pfsurvey.config.load.config_from_dict`. docs/contract.md, "run.json".

Examples
--------
>>> import json
>>> from pfsurvey.config.root import Config
>>> json.dumps(config_json(Config())["pf2"]["parallel_room_radius_m"])
'"inf"'
>>> from_json_value("inf"), from_json_value(2.5)
(inf, 2.5)
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["config_json", "json_value", "from_json_value"]

_SPELLING = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


def json_value(v: Any) -> Any:
    """One config value in its JSON spelling (a non-finite float as a string)."""
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


def from_json_value(v: Any) -> Any:
    """The float that a JSON spelling stands for (``"inf"`` -> inf); anything else as is."""
    return _SPELLING.get(v, v) if isinstance(v, str) else v


def config_json(cfg: Any) -> dict[str, Any]:
    """``cfg.to_dict()`` (``cfg`` a `pfsurvey.config.Config`, or already such a dict of
    sections, as an old run.json holds it) with every value in its JSON spelling."""
    data = cfg if isinstance(cfg, dict) else cfg.to_dict()
    return {
        sec: {k: json_value(v) for k, v in body.items()} if isinstance(body, dict) else body
        for sec, body in data.items()
    }
