"""The habits' tools run at pinned versions: pre-commit's hooks and pyproject's dev extra agree.

A hook that brings its own environment pins its packages (``name==version``); a hook that
runs from the project's environment runs a tool the ``dev`` extra pins. A remote hook
repository would be pinned to a tag or commit, never a branch.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
PIN = re.compile(r"^([A-Za-z0-9_.-]+)==([0-9][0-9A-Za-z.+-]*)$")


def dev_pins(pyproject: dict) -> dict[str, str]:
    """``{package: version}`` of the ``==`` pins in the ``dev`` extra."""
    deps = pyproject["project"]["optional-dependencies"]["dev"]
    return {m[1].lower(): m[2] for d in deps if (m := PIN.match(d.replace(" ", "")))}


def pin_problems(config: dict, pins: dict[str, str]) -> list[str]:
    """What is unpinned or disagrees with ``pins`` in a pre-commit config (empty: nothing)."""
    out = []
    for repo in config["repos"]:
        if repo["repo"] not in ("local", "meta"):
            rev = str(repo.get("rev", ""))
            if not rev or rev in ("main", "master", "HEAD") or not re.search(r"\d", rev):
                out.append(f"{repo['repo']}: rev {rev!r} is not a tag or commit")
            continue
        for hook in repo.get("hooks", []):
            name = hook["id"]
            if hook.get("language") == "system":
                tool = hook["entry"].split()[0]
                if tool not in pins:
                    out.append(f"{name}: runs {tool}, which the dev extra does not pin")
                continue
            for dep in hook.get("additional_dependencies", []):
                m = PIN.match(dep.replace(" ", ""))
                if not m:
                    out.append(f"{name}: {dep} is not pinned with ==")
                elif m[1].lower() in pins and pins[m[1].lower()] != m[2]:
                    out.append(f"{name}: {dep}, but the dev extra pins {pins[m[1].lower()]}")
    return out


def test_pre_commit_hooks_and_the_dev_extra_pin_the_same_versions():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    config = yaml.safe_load((ROOT / ".pre-commit-config.yaml").read_text(encoding="utf-8"))
    pins = dev_pins(pyproject)
    assert {"ruff", "mypy"} <= set(pins)
    assert pin_problems(config, pins) == []


def test_the_check_finds_each_kind_of_unpinned_hook():
    pins = {"ruff": "0.17.8", "mypy": "2.5.0"}
    config = {
        "repos": [
            {"repo": "https://example.org/hooks", "rev": "main", "hooks": []},
            {
                "repo": "local",
                "hooks": [
                    {"id": "a", "language": "python", "additional_dependencies": ["ruff>=0.17"]},
                    {"id": "b", "language": "python", "additional_dependencies": ["ruff==0.1.0"]},
                    {"id": "c", "language": "system", "entry": "othertool --check"},
                    {"id": "d", "language": "system", "entry": "mypy"},
                ],
            },
        ]
    }
    found = pin_problems(config, pins)
    assert len(found) == 4 and not any(p.startswith("d:") for p in found)
