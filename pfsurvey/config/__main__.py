"""Command line for the config package: write, check or explain the declared defaults.

``python -m pfsurvey.config --write-default`` writes ``configs/default.toml`` from the key
declarations; ``--check`` exits 1 when the committed file differs (what
tests/test_config_declared.py checks); ``--explain section.key`` prints one key."""

from __future__ import annotations

import argparse
import sys

from pfsurvey.config.explain import explain
from pfsurvey.config.rules import ConfigError
from pfsurvey.config.toml_text import DEFAULT_TOML, default_toml


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m pfsurvey.config", description=__doc__)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--write-default", action="store_true", help=f"write {DEFAULT_TOML.name}")
    g.add_argument("--check", action="store_true", help="exit 1 if it is not up to date")
    g.add_argument("--explain", metavar="SECTION.KEY", help="print one key")
    a = p.parse_args(argv)
    if a.explain:
        try:
            sys.stdout.write(explain(a.explain))
        except ConfigError as exc:
            print(exc, file=sys.stderr)
            return 2
        return 0
    text = default_toml()
    if a.check:
        same = DEFAULT_TOML.is_file() and DEFAULT_TOML.read_text(encoding="utf-8") == text
        if not same:
            print(f"{DEFAULT_TOML} is out of date: python -m pfsurvey.config --write-default")
        return 0 if same else 1
    if not DEFAULT_TOML.parent.is_dir():
        print(f"{DEFAULT_TOML.parent} does not exist: run this in a source checkout")
        return 2
    DEFAULT_TOML.write_text(text, encoding="utf-8")
    print(f"wrote {DEFAULT_TOML}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
