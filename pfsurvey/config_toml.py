"""The effective configuration as TOML (``pfsurvey config``), loadable back with ``--config``.

Examples
--------
>>> from pfsurvey.config import load_config
>>> text = config_to_toml(load_config(sets=["pf1.n_min=600"]))
>>> [ln for ln in text.splitlines() if ln.startswith("n_min")][0]
'n_min = 600  # default: 504'
>>> import tomllib; tomllib.loads(text)["pf1"]["n_min"]
600
"""

from __future__ import annotations

import json
import math
from typing import Any

from pfsurvey.config import Config

__all__ = ["config_to_toml", "toml_value"]


def toml_value(v: Any) -> str:
    """One TOML value: a bool, int, float (``inf``, ``nan`` included), string or list."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)  # shortest repr that round-trips; always has "." or "e"
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {type(v).__name__} value {v!r}")


def config_to_toml(cfg: Config, header: str = "") -> str:
    """Every section and key of ``cfg``; a key that differs from the default says so.

    Parameters
    ----------
    cfg : Config
    header : comment lines put first (without the ``#``)

    Returns
    -------
    str
        TOML text that `pfsurvey.config.load_config` reads back into ``cfg``.
    """
    default = Config().to_dict()
    lines = [f"# {h}" if h else "#" for h in header.splitlines()]
    for sec, values in cfg.to_dict().items():
        lines += ["", f"[{sec}]"]
        for k, v in values.items():
            line = f"{k} = {toml_value(v)}"
            d = default.get(sec, {}).get(k)
            if d != v and not (isinstance(v, float) and math.isnan(v) and d != d):
                line += f"  # default: {toml_value(d)}"
            lines.append(line)
    return "\n".join(lines).lstrip("\n") + "\n"
