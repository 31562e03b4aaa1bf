"""benchmarks/README.md is the index `benchmarks.common.index` generates from the scripts'
docstrings: every script in accuracy/, speed/ and diagnostics/ is in it, under its folder."""

from __future__ import annotations

from benchmarks.common import index


def test_the_index_is_current():
    assert index.README.read_text(encoding="utf-8") == index.render(), (
        "benchmarks/README.md is stale: run python -m benchmarks.common.index"
    )


def test_every_script_is_listed_with_its_docstring():
    text = index.render()
    n = 0
    for folder, _ in index.SECTIONS:
        for p in index.scripts(folder):
            assert f"[`{folder}/{p.name}`]({folder}/{p.name}) | {index.first_line(p)[:40]}" in text
            n += 1
    assert n >= 38


def test_no_script_lies_outside_the_folders():
    loose = [p.name for p in index.HERE.glob("*.py") if p.name != "__init__.py"]
    assert not loose, f"benchmark scripts outside accuracy/, speed/, diagnostics/: {loose}"


def test_scripts_import_each_other_through_the_package():
    """No ``sys.path`` games between scripts: a script imports another as
    ``benchmarks.<folder>.<script>``, never by its bare name."""
    import re

    names = {p.stem for folder, _ in index.SECTIONS for p in index.scripts(folder)}
    bare = re.compile(r"^\s*(?:from|import)\s+(" + "|".join(sorted(names)) + r")\b", re.M)
    found = []
    for folder, _ in index.SECTIONS:
        for p in index.scripts(folder):
            text = p.read_text(encoding="utf-8")
            found += [f"{folder}/{p.name}: {m.group(0).strip()}" for m in bare.finditer(text)]
            if "sys.path.insert(0, str(Path(__file__).resolve().parent))" in text:
                found.append(f"{folder}/{p.name}: puts its own folder on sys.path")
    assert not found, "\n".join(found)
