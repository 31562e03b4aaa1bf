"""``pfsurvey config --explain KEY``: one key's default, unit, rule, doc and note."""

from __future__ import annotations

import textwrap

from pfsurvey.config.keys import section_keys
from pfsurvey.config.root import section_types
from pfsurvey.config.rules import ConfigError
from pfsurvey.config.toml_text import toml_value
from pfsurvey.config.units import SI_UNITS

__all__ = ["explain"]


def explain(name: str) -> str:
    """What ``section.key`` is, as text lines (ends with a newline); for a bare ``section``,
    one line per key (default, unit, doc).

    Raises
    ------
    ConfigError
        No such section or key.
    """
    sec, _, k = name.partition(".")
    types = section_types()
    if sec not in types:
        raise ConfigError(f"--explain {name!r}: expected section.key, sections: {', '.join(types)}")
    keys = section_keys(types[sec])
    if not k:  # a whole section: one line per key
        width = max(len(n) for n in keys)
        rows = [f"[{sec}]"]
        for n, (f, info) in keys.items():
            value = f"{toml_value(f.default)} {info.unit}".strip()
            rows.append(f"  {n:<{width}}  {value:<14} {info.doc}")
        return "\n".join(rows) + "\n"
    if k not in keys:
        raise ConfigError(f"--explain {name!r}: unknown key (known: {', '.join(keys)})")
    f, info = keys[k]
    unit = info.unit or "-"
    if info.unit in SI_UNITS:
        unit += " (radians to the algorithms)"
    lines = [
        f"{sec}.{k}: {info.doc}",
        f"  default: {toml_value(f.default)}",
        f"  type:    {f.type}",
        f"  unit:    {unit}",
        f"  rule:    {info.rule.describe()}",
    ]
    if info.unlisted:
        lines.append(f"  not in default.toml: an experiment kept for {info.unlisted}")
    note, owner = info.note, k
    if not note and not info.unlisted:  # described by the comment of the key before it
        names = list(keys)
        for prev in reversed(names[: names.index(k)]):
            if keys[prev][1].note:
                note, owner = keys[prev][1].note, prev
                break
    if note:
        head = "  note:    " if owner == k else f"  note (with {sec}.{owner}): "
        lines += textwrap.wrap(note, 92, initial_indent=head, subsequent_indent=" " * 11)
    return "\n".join(lines) + "\n"
