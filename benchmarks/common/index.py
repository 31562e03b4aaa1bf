"""Write benchmarks/README.md: the index of every benchmark script, from its docstring.

    python -m benchmarks.common.index          # rewrite benchmarks/README.md
    python -m benchmarks.common.index --check  # exit 1 when it is not current

tests/test_benchmarks_index.py runs the check, so a new or moved script, or a changed
first docstring line, shows up as a stale index until this is run.
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
README = HERE / "README.md"

#: the subfolders, in the index's order, and what their scripts measure
SECTIONS = (
    ("accuracy", "Accuracy: how close the outputs come to the truth."),
    ("speed", "Speed: seconds, CPU time and memory of the stages and commands."),
    ("diagnostics", "Diagnostics: the measurements behind defaults and checks."),
    ("common", "Helpers the scripts share (run on their own: this index only)."),
)

HEAD = """# Benchmarks

The scripts that measure PFSurvey, by what they measure. Run one from the repository root:

    python -m benchmarks.<folder>.<script> --help
    python benchmarks/<folder>/<script>.py --help    # with the root on PYTHONPATH

Real data come from `--data` or an environment variable: `$PFSURVEY_ILC20` (the ILC20
directory, `<site>/<floor>` folders; site1/F1 is the tuning set, site2/F8 is held out) and
`$PFSURVEY_IPIN2023` (the IPIN 2023 track 3 logs); `benchmarks.common.data` reads them and
says what to set when they are absent. Measured figures are in [RESULTS.md](RESULTS.md) and
[results/](results/).

This index is generated from the scripts' docstrings (`python -m benchmarks.common.index`)."""


def first_line(path: Path) -> str:
    """The first paragraph of the module docstring of ``path``, on one line."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    para = doc.strip().split("\n\n")[0]
    return " ".join(para.split())


def scripts(folder: str) -> list[Path]:
    return sorted(p for p in (HERE / folder).glob("*.py") if p.name != "__init__.py")


def render() -> str:
    """The index's Markdown."""
    out = [HEAD]
    for folder, what in SECTIONS:
        col = "what it is" if folder == "common" else "what it measures"
        out.append(f"\n## {folder}/\n\n{what}\n\n| script | {col} |\n|---|---|")
        for p in scripts(folder):
            doc = first_line(p).replace("|", "\\|")
            out.append(f"| [`{folder}/{p.name}`]({folder}/{p.name}) | {doc} |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when README.md is stale")
    args = ap.parse_args(argv)
    text = render()
    if args.check:
        current = README.read_text(encoding="utf-8") if README.exists() else ""
        if current != text:
            print(f"{README} is stale: run python -m benchmarks.common.index", file=sys.stderr)
            return 1
        return 0
    README.write_text(text, encoding="utf-8")
    print(f"wrote {README}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
