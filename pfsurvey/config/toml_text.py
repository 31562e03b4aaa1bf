"""The config as TOML: the generated default file and the effective configuration.

The config as TOML: ``configs/default.toml`` generated from the declarations
(`default_toml`, ``python -m pfsurvey.config --write-default``) and the effective
configuration (``pfsurvey config``, `config_to_toml`), loadable back with ``--config``.

Examples
--------
>>> from pfsurvey.config.load import load_config
>>> text = config_to_toml(load_config(sets=["pf1.n_min=600"]))
>>> [ln for ln in text.splitlines() if ln.startswith("n_min")][0]
'n_min = 600  # default: 504'
>>> import tomllib; tomllib.loads(text)["pf1"]["n_min"]
600
"""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path
from typing import Any

from pfsurvey.config.keys import section_keys
from pfsurvey.config.root import Config, section_types

__all__ = ["config_to_toml", "toml_value", "default_toml", "DEFAULT_TOML", "HEADER"]

#: the committed file that `default_toml` writes (tests/test_config_declared.py compares)
DEFAULT_TOML = Path(__file__).resolve().parents[2] / "configs" / "default.toml"

#: the comment that opens configs/default.toml
HEADER = """\
PFSurvey default configuration. GENERATED from the key declarations in pfsurvey/config/
(sections.py, filter_sections.py, sim.py, floorplan.py) by `python -m pfsurvey.config
--write-default`: edit those, not this file (tests/test_config_declared.py checks the two
agree).

Every parameter of every stage, with the place it comes from. "paper" refers to Gao &
Harle, "Semi-automated Signal Surveying Using Smartphones and Floorplans", by section name
("PF1", "PF2", "Loop Closure Detection and Validation", ...: sections of "PFSurvey Design"
and "Evaluation"); "decisions" to docs/decisions.md; "ours" marks a decision the paper
leaves open. An unknown key is an error. Override with --config FILE or
--set section.key=value; `pfsurvey config --explain section.key` prints one key's default,
unit, rule and note."""

_WIDTH = 92  # comment lines, "# " included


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


def _comment(text: str) -> list[str]:
    return ["# " + ln for ln in textwrap.wrap(text, _WIDTH - 2, break_on_hyphens=False)]


def default_toml() -> str:
    """``configs/default.toml``: every listed key of every section with its default, under
    its note (the section's ``NOTE`` first); the `UNLISTED` keys left out."""
    lines = [("# " + h).rstrip() for h in HEADER.splitlines()]
    for sec, typ in section_types().items():
        lines += ["", f"[{sec}]"]
        if getattr(typ, "NOTE", ""):
            lines += _comment(typ.NOTE)  # type: ignore[attr-defined]
        for name, (f, info) in section_keys(typ).items():
            if info.unlisted:
                continue
            if info.note:
                lines += _comment(info.note)
            lines.append(f"{name} = {toml_value(f.default)}")
    return "\n".join(lines) + "\n"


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
