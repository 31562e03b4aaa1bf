"""How the filter core is laid out: small modules, public names only across modules, stages
that borrow nothing from each other, and runnable docstring examples."""

from __future__ import annotations

import ast
import doctest
import importlib
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[2] / "pfsurvey"


def _imports(path: Path):
    """(module, name) for every ``from pfsurvey... import name`` in a file."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pfsurvey"):
            for alias in node.names:
                yield node.module, alias.name
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("pfsurvey"):
                    yield alias.name, None


@pytest.mark.parametrize("path", sorted((PKG / "filters").glob("*.py")), ids=lambda p: p.name)
def test_filter_modules_stay_small(path):
    assert len(path.read_text(encoding="utf-8").splitlines()) < 500


@pytest.mark.parametrize(
    "path",
    sorted(
        [
            *(PKG / "filters").glob("*.py"),
            *(PKG / "tasks").glob("*.py"),
            *(PKG / "steps").glob("*.py"),
        ]
    ),
    ids=lambda p: f"{p.parent.name}/{p.name}",
)
def test_no_private_name_is_imported_from_another_module(path):
    private = [
        f"{m}.{n}" for m, n in _imports(path) if n and n.startswith("_") and not n.endswith("__")
    ]
    assert not private, f"{path.name} imports private names {private}"


@pytest.mark.parametrize("path", sorted((PKG / "tasks").glob("*.py")), ids=lambda p: p.name)
def test_no_stage_imports_another_stage(path):
    borrowed = [m for m, _ in _imports(path) if m.startswith("pfsurvey.tasks")]
    assert not borrowed, f"tasks/{path.name} imports {borrowed}"


@pytest.mark.parametrize("mod", ["resampling", "kld", "pf2_hooks"])
def test_docstring_examples(mod):
    res = doctest.testmod(importlib.import_module(f"pfsurvey.filters.{mod}"))
    assert res.attempted > 0 and res.failed == 0
