"""Nothing in the repository refers to a path outside it (a plain clone has none of them)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# Built from pieces so that this file does not match itself.
OUTSIDE = re.compile(
    "|".join([re.escape("DESIGN" + ".md"), re.escape(".." + "/shared"), "/" + "work/"])
)


def repository_files(root: Path) -> list[Path]:
    """Tracked and untracked-but-not-ignored files under ``root`` (git's view of a clone)."""
    out = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
        cwd=root,
        capture_output=True,
        check=True,
    ).stdout
    return [root / p for p in out.decode().split("\0") if p]


def outside_refs(paths: list[Path], root: Path) -> list[str]:
    """``file:line: text`` for every line of a text file that names a path outside ``root``."""
    hits = []
    for path in paths:
        try:
            text = path.read_bytes()
        except (FileNotFoundError, IsADirectoryError):
            continue
        if b"\0" in text:
            continue
        for n, line in enumerate(text.decode("utf-8", "replace").splitlines(), 1):
            if OUTSIDE.search(line):
                hits.append(f"{path.relative_to(root)}:{n}: {line.strip()}")
    return hits


def test_no_reference_leaves_the_repository():
    hits = outside_refs(repository_files(REPO), REPO)
    assert not hits, "references to paths outside the repository:\n" + "\n".join(hits)


def test_the_check_names_file_and_line(tmp_path):
    (tmp_path / "a.md").write_text("fine\nsee " + "DESIGN" + ".md section 3\n")
    (tmp_path / "b.py").write_text("p = '/" + "work/shared/x'\n")
    (tmp_path / "c.bin").write_bytes(b"\0" + b".." + b"/shared")
    hits = outside_refs(sorted(tmp_path.iterdir()), tmp_path)
    assert [h.split(": ")[0] for h in hits] == ["a.md:2", "b.py:1"]
