"""Loading a `Config` from defaults, config files and ``--set`` overrides.

Loading a `Config`: defaults, then ``--config FILE`` (any subset of sections/keys), then
each ``--set section.key=value``; a dict of sections (run.json, the index) likewise.

An unknown section or key is an error; every value is type-checked against its field and
then against its declared rule (`pfsurvey.config.tables.check_value`).
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pfsurvey.config.jsonform import from_json_value
from pfsurvey.config.keys import section_keys
from pfsurvey.config.root import Config, section_types
from pfsurvey.config.rules import ConfigError
from pfsurvey.config.tables import check_config, check_value

__all__ = ["load_config", "config_from_dict", "parse_set"]


def _coerce(where: str, value: Any, typ: Any) -> Any:
    typ = {"float": float, "int": int, "str": str, "bool": bool}.get(typ, typ)
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if typ is float:
        value = from_json_value(value)  # "inf", "-inf", "nan": how JSON spells them
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def _merge(base: dict[str, dict[str, Any]], new: dict[str, Any], source: str) -> None:
    types = section_types()
    for sec, body in new.items():
        if sec not in types:
            raise ConfigError(f"{source}: unknown config section [{sec}]")
        if not isinstance(body, dict):
            raise ConfigError(f"{source}: [{sec}] must be a table")
        keys = section_keys(types[sec])
        for k, value in body.items():
            if k not in keys:
                raise ConfigError(
                    f"{source}: unknown key {sec}.{k} (known: {', '.join(sorted(keys))})"
                )
            value = _coerce(f"{sec}.{k}", value, keys[k][0].type)
            check_value(sec, k, value)
            base[sec][k] = value


def parse_set(expr: str) -> dict[str, dict[str, Any]]:
    """Parse ``section.key=value`` (value in TOML syntax, bare words taken as strings)."""
    if "=" not in expr or "." not in expr.split("=", 1)[0]:
        raise ConfigError(f"--set {expr!r}: expected section.key=value")
    lhs, rhs = expr.split("=", 1)
    sec, k = lhs.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {rhs.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs.strip()
    return {sec: {k: value}}


def _build(merged: dict[str, dict[str, Any]], source: str) -> Config:
    check_config(merged, source)
    types = section_types()
    return Config(**{sec: types[sec](**vals) for sec, vals in merged.items()})


def load_config(files: Iterable[str | Path] = (), sets: Iterable[str] = ()) -> Config:
    """Build a `Config` from defaults, TOML files and ``section.key=value`` overrides.

    Parameters
    ----------
    files : iterable of path
        TOML files applied in order; each may hold any subset of sections and keys.
    sets : iterable of str
        Overrides such as ``"pf1.n_min=1000"`` applied after the files.

    Raises
    ------
    ConfigError
        On an unreadable file, an unknown section or key, or a value of the wrong type.
    """
    merged = Config().to_dict()
    for f in files:
        path = Path(f)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{path}: config file not found") from None
        except UnicodeDecodeError as exc:
            from pfsurvey.errors import not_utf8

            raise ConfigError(f"{path}: {not_utf8(path.read_bytes(), exc)}") from None
        except OSError as exc:
            raise ConfigError(f"{path}: cannot read config file: {exc.strerror or exc}") from None
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{path}: invalid TOML: {exc}") from None
        _merge(merged, data, str(path))
    for expr in sets:
        _merge(merged, parse_set(expr), f"--set {expr}")
    return _build(merged, "config")


def config_from_dict(data: dict[str, Any], source: str = "<dict>") -> Config:
    """A `Config` from a dict of sections (as `Config.to_dict` or `config_json` give; an old
    run.json's ``Infinity`` read by `json.loads` too), validated."""
    merged = Config().to_dict()
    _merge(merged, data, source)
    return _build(merged, source)
