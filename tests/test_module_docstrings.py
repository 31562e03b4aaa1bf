"""Every module of pfsurvey says what it is for in the first line of its docstring.

The first line is one sentence (ending with a period, at most 100 characters) and, when
more follows, a blank line separates it, so that ``help()``, the docs and the architecture
page can quote it alone.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "pfsurvey"
MODULES = sorted(PKG.rglob("*.py"))


def summary_problems(source: str) -> list[str]:
    """What is wrong with a module's docstring summary line (empty list: nothing)."""
    doc = ast.get_docstring(ast.parse(source), clean=False)
    if not doc or not doc.strip():
        return ["no module docstring"]
    lines = doc.splitlines()
    first = lines[0].strip()
    problems = []
    if not first:
        problems.append("the docstring does not start on its first line")
    elif not first.endswith("."):
        problems.append(f"the first line is not a whole sentence: {first!r}")
    if len(first) > 100:
        problems.append(f"the first line is {len(first)} characters long (at most 100)")
    if len(lines) > 1 and lines[1].strip():
        problems.append("no blank line after the first line")
    return problems


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PKG.parent)))
def test_module_docstring_starts_with_a_one_line_summary(path):
    assert summary_problems(path.read_text(encoding="utf-8")) == []


@pytest.mark.parametrize(
    "source, ok",
    [
        ('"""Parse ILC20 traces."""\n', True),
        ('"""Parse ILC20 traces.\n\nMore here.\n"""\n', True),
        ("import os\n", False),
        ('"""\nParse ILC20 traces.\n"""\n', False),
        ('"""Parse ILC20 traces, and the\nwaypoints."""\n', False),
    ],
)
def test_the_check_itself(source, ok):
    assert (summary_problems(source) == []) is ok
