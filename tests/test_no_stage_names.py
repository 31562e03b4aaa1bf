"""No stage or table name outside its own stage module and the registry.

Code outside a stage's module asks the registry for a role (`pfsurvey.pipeline.registry.Role`,
`table_for`, `product_for`) or iterates what the stages declare (`Figure`, `Score`), so that
renaming a stage or a table touches its module only. The check: every string literal in
pfsurvey/ and benchmarks/ that equals a registered stage or table name, found with the
tokenizer (so ``"steps"`` is caught and the word steps in a comment or docstring is not).

A stage module (``pfsurvey/tasks/<module>.py``) may name its own stages, their tables and
products, and the stages and tables of their inputs (``inputs=``: it reads them). The
fingerprint database's module (the one defining ``publish_fingerprints``, wherever it lives)
may name the fingerprints stage's tables: they are the database's tables.
"""

from __future__ import annotations

import ast
import io
import tokenize
from pathlib import Path

from pfsurvey.io.building import ORIENTATION, SENSORS
from pfsurvey.pipeline.registry import STAGE_MODULES, load_all_stages

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("pfsurvey", "benchmarks")
#: the registry and its declared outputs (`Role`, whose values name the roles)
REGISTRY = ("pfsurvey/pipeline/registry.py", "pfsurvey/pipeline/outputs.py")

#: the walk directory's files (docs/contract.md "Building directory"), which ingest copies
#: under the same names: the input format's names, read by the importers and simulators
INPUT_NAMES = {*SENSORS, *ORIENTATION, "wifi", "truth", "checkins"}

#: config sections are named like the stage that reads them (`Stage.config`)
CONFIG_PREFIX = "pfsurvey/config"

#: (file, literal): the same word in another sense, each with what it is there
ORDINARY = {
    # manifest notes and their keys in ``status`` and the report (docs/contract.md)
    ("pfsurvey/cli/artefacts.py", "quality"): "the walk's quality verdict note",
    ("pfsurvey/report/collect.py", "quality"): "the walk's quality verdict note",
    ("pfsurvey/report/checks.py", "quality"): "the walk's quality verdict note",
    ("pfsurvey/report/site.py", "quality"): "the walk's quality verdict note",
    ("pfsurvey/report/site.py", "steps"): "the steps-count note",
    ("pfsurvey/report/site.py", "heading"): "a column header of the walk table",
    ("pfsurvey/report/site.py", "closures"): "a column header of the walk table",
    ("pfsurvey/report/site.py", "provenance"): "a key of summary.json",
    ("pfsurvey/report/collect.py", "provenance"): "a key of summary.json",
    ("pfsurvey/filters/quality.py", "steps"): "a quality signal: the number of steps",
    ("pfsurvey/files.py", "heading"): "the frame's heading convention",
    ("pfsurvey/report/figures_walk.py", "straight"): "the straight table's flag column",
    ("pfsurvey/cli/artefacts.py", "path"): "a column of ``ls``",
    ("pfsurvey/pipeline/show.py", "path"): "a field of ``show``",
    ("pfsurvey/pipeline/publish.py", "path"): "a field of the publish record",
    ("pfsurvey/pipeline/fingerprint_db.py", "path"): "a field of the database's version record",
    ("pfsurvey/maps/rss90.py", "rss90"): "the function's own name in __all__",
    ("pfsurvey/report/checks.py", "closures"): "the closures-count note",
    ("benchmarks/accuracy/floorplan_image.py", "pf2"): "the script's own subcommand",
    ("benchmarks/accuracy/accuracy_real.py", "quality"): "the walk's quality verdict note",
    ("benchmarks/speed/bench_gpmap.py", "path"): "a kind of test walk (along the path)",
    ("benchmarks/speed/bench_pf2.py", "straight"): "the straight table's flag column",
    ("benchmarks/speed/profile_filter.py", "straight"): "the straight table's flag column",
}

#: scripts that still name stages and tables while another branch edits them, converted to
#: roles (`benchmarks.common.artefacts`) once that lands; empty since issue 26 converted the
#: last eight; `test_pending_is_not_stale` keeps the list honest
PENDING: set[str] = set()


def _names() -> tuple[set[str], dict[str, set[str]]]:
    """(every stage and table name, module -> the names its stages may use)."""
    stages = load_all_stages()
    by_name = {}
    for st in stages.values():
        by_name[st.name] = {st.name, *st.outputs}
    every = set().union(*by_name.values()) - INPUT_NAMES
    allowed: dict[str, set[str]] = {}
    for st in stages.values():
        mod = st.fn.__module__
        if mod not in STAGE_MODULES:
            continue
        names = allowed.setdefault(mod, set())
        names |= by_name[st.name]
        if st.publish is not None:
            names.add(st.publish.product)
            if st.publish.writer is not None and (db := _database_module()) is not None:
                allowed.setdefault(db, set()).update(by_name[st.name])
        for up in st.upstream:
            names |= by_name.get(up, {up})
    return every, allowed


def _database_module() -> str | None:
    """The module that defines the fingerprint database's publisher."""
    for top in SCANNED:
        for path in (ROOT / top).rglob("*.py"):
            if "def publish_fingerprints(" in path.read_text(encoding="utf-8"):
                return path.relative_to(ROOT).as_posix()[:-3].replace("/", ".")
    return None


def _literals(path: Path):
    """(line, value) of every plain string literal in ``path``."""
    src = path.read_text(encoding="utf-8")
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type != tokenize.STRING:
            continue
        try:
            v = ast.literal_eval(tok.string)
        except (ValueError, SyntaxError):
            continue  # f-strings
        if isinstance(v, str):
            yield tok.start[0], v


def leaks(pending: bool = False) -> list[str]:
    """``file:line: 'name'`` of every leak (``pending``: in the `PENDING` files only)."""
    every, allowed = _names()
    out = []
    for top in SCANNED:
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel in REGISTRY or rel.startswith(CONFIG_PREFIX) or (rel in PENDING) != pending:
                continue
            mod = rel[:-3].replace("/", ".")
            own = allowed.get(mod, set())
            for line, v in _literals(path):
                if v in every and v not in own and (rel, v) not in ORDINARY:
                    out.append(f"{rel}:{line}: {v!r}")
    return out


def test_no_stage_or_table_name_outside_its_owner():
    found = leaks()
    assert not found, (
        "stage or table names outside their stage module (ask the registry for a role: "
        "pfsurvey.pipeline.registry.table_for / product_for):\n" + "\n".join(found)
    )


def test_every_ordinary_word_is_still_there():
    """An exemption whose literal left its file is dropped, not kept to hide a later leak."""
    stale = [
        f"{rel}: {word!r}"
        for rel, word in ORDINARY
        if not (ROOT / rel).exists() or word not in {v for _, v in _literals(ROOT / rel)}
    ]
    assert not stale, f"exemptions no longer needed: {stale}"


def test_pending_is_not_stale():
    """Every pending script exists and still names a stage or table (else drop it)."""
    missing = sorted(p for p in PENDING if not (ROOT / p).exists())
    assert not missing, f"PENDING names scripts that are not there: {missing}"
    still = {line.split(":")[0] for line in leaks(pending=True)}
    assert still == PENDING, f"converted, drop from PENDING: {sorted(PENDING - still)}"


def test_the_check_sees_a_leak(tmp_path, monkeypatch):
    """A literal naming a table is found, one in a comment or a docstring is not."""
    every, _ = _names()
    name = sorted(every)[0]
    p = tmp_path / "x.py"
    p.write_text(f'"""{name} in a docstring."""\n# {name} in a comment\nt = read("{name}")\n')
    assert [(line, v) for line, v in _literals(p) if v in every] == [(3, name)]
