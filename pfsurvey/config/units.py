"""Config values in the units the algorithms take (degrees become radians here).

Config values in the units the algorithms take: the one place where a key declared in
degrees becomes radians (`in_si`), driven by each key's declared unit.

Examples
--------
>>> from pfsurvey.config.filter_sections import PF2Config
>>> si = in_si(PF2Config())
>>> round(si["sigma_alpha_rad"], 6), si["sigma_d_m"]
(0.043633, 1.0)
"""

from __future__ import annotations

import math
from typing import Any

from pfsurvey.config.keys import section_keys

__all__ = ["in_si", "SI_UNITS"]

#: declared unit -> (its name suffix, the unit the algorithms take and its suffix, conversion)
SI_UNITS = {
    "deg": ("_deg", "_rad", math.radians),
    "deg/s": ("_degs", "_rads", math.radians),
}


def in_si(section: Any) -> dict[str, Any]:
    """Every key of a config section (a frozen dataclass instance) by name, with each key in
    degrees (``*_deg``, ``*_degs``) given instead in radians under its radian name
    (``sigma_alpha_deg`` -> ``sigma_alpha_rad``); the other keys as they are."""
    out: dict[str, Any] = {}
    for name, (_, info) in section_keys(section).items():
        value = getattr(section, name)
        conv = SI_UNITS.get(info.unit)
        if conv is not None and name.endswith(conv[0]):
            out[name[: -len(conv[0])] + conv[1]] = conv[2](value)
        else:
            out[name] = value
    return out
