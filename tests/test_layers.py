"""The package's layers (docs/architecture.md): no upward import and no import cycle.

Every ``import`` of a pfsurvey module in pfsurvey/, at the top of a module or inside a
function, is read with `ast`. A module belongs to the layer of the longest prefix in `LAYERS`
that names it; it may import its own layer and the layers below, never one above. The
imports also form no cycle: neither between modules nor between the units of `LAYERS`
(``pfsurvey.floorplan`` importing ``pfsurvey.sim`` and back would be one).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "pfsurvey"

#: lowest first; each entry a layer of module prefixes. Imports within a layer are allowed
#: (their cycles are not); docs/architecture.md draws this.
LAYERS: tuple[tuple[str, ...], ...] = (
    # ground floor: the version, errors, file plumbing, the config, one interpolator
    (
        "pfsurvey",
        "pfsurvey.errors",
        "pfsurvey.files",
        "pfsurvey.trajectory",
        "pfsurvey.config",
    ),
    # the building directory format, and where work runs
    ("pfsurvey.io.building", "pfsurvey.io.georef", "pfsurvey.io.checkins", "pfsurvey.compute"),
    # algorithms on one walk or floor: geometry, steps
    ("pfsurvey.floorplan", "pfsurvey.steps"),
    # the filters and the loop closures (on steps and floorplans)
    ("pfsurvey.filters", "pfsurvey.closures"),
    # the simulator and the importers: they write building directories
    ("pfsurvey.sim", "pfsurvey.io"),
    # WiFi maps (their synthetic test fields come from the simulator)
    ("pfsurvey.maps",),
    # the cached, resumable graph of stages, and its published outputs
    ("pfsurvey.pipeline",),
    # the stages: each wraps one algorithm for the pipeline
    ("pfsurvey.tasks",),
    # scoring the pipeline's trajectories against truth
    ("pfsurvey.trajectory_accuracy",),
    # the HTML report
    ("pfsurvey.report",),
    # entry points: the Python API, the nightly re-survey, the command line
    ("pfsurvey.api", "pfsurvey.nightly"),
    ("pfsurvey.cli", "pfsurvey.__main__"),
)


def module_name(path: Path, pkg: Path = PKG) -> str:
    """``pfsurvey/io/ilc.py`` -> ``pfsurvey.io.ilc``; a package's ``__init__`` is the package."""
    parts = list(path.relative_to(pkg.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules(pkg: Path = PKG) -> dict[str, Path]:
    """Every module under ``pkg``: dotted name -> file."""
    return {module_name(p, pkg): p for p in sorted(pkg.rglob("*.py"))}


def imports(path: Path, name: str, known: set[str]) -> Iterator[tuple[str, int]]:
    """The pfsurvey modules ``path`` imports, with the line of each import.

    ``from a.b import c`` names the module ``a.b.c`` when that is a module, else ``a.b``.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "pfsurvey":
                    yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "pfsurvey":
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                yield (sub if sub in known else target), node.lineno


def unit_of(name: str, layers: tuple[tuple[str, ...], ...] = LAYERS) -> tuple[int, str] | None:
    """The layer index and the prefix of `LAYERS` that hold module ``name`` (longest prefix).

    ``pfsurvey`` itself (the package's ``__init__``) holds only itself, so that a new
    top-level module is in no layer until `LAYERS` places it.
    """
    best: tuple[int, str] | None = None
    for i, layer in enumerate(layers):
        for prefix in layer:
            if name == prefix or ("." in prefix and name.startswith(prefix + ".")):
                if best is None or len(prefix) > len(best[1]):
                    best = (i, prefix)
    return best


def graph(pkg: Path = PKG) -> dict[str, list[tuple[str, int]]]:
    """Module -> the pfsurvey modules it imports (with lines), itself left out."""
    mods = modules(pkg)
    known = set(mods)
    return {m: [(t, ln) for t, ln in imports(p, m, known) if t != m] for m, p in mods.items()}


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def upward_imports(pkg: Path = PKG) -> list[str]:
    """``file:line: a (layer i) imports b (layer j > i)`` for every upward import."""
    mods = modules(pkg)
    bad = []
    for m, targets in graph(pkg).items():
        here = unit_of(m)
        for t, ln in targets:
            there = unit_of(t)
            if here and there and there[0] > here[0]:
                rel = mods[m].relative_to(pkg.parent)
                bad.append(f"{rel}:{ln}: {m} (layer {here[0]}) imports {t} (layer {there[0]})")
    return bad


def _where(g: dict[str, list[tuple[str, int]]], comp: list[str], key) -> str:
    """The imports that make up one cycle, as ``file:line a -> b``."""
    mods = modules()
    inside = set(comp)
    lines = [
        f"{mods[m].relative_to(PKG.parent)}:{ln} {m} -> {t}"
        for m, targets in sorted(g.items())
        for t, ln in targets
        if key(m) in inside and key(t) in inside and key(m) != key(t)
    ]
    return "\n  ".join(lines)


def test_every_module_has_a_layer():
    missing = [m for m in modules() if unit_of(m) is None]
    assert not missing, f"modules in no layer of LAYERS: {missing}"


def test_no_module_imports_a_layer_above_its_own():
    bad = upward_imports()
    assert not bad, "upward imports (docs/architecture.md):\n" + "\n".join(bad)


def test_no_import_cycle_between_modules():
    g = graph()
    edges = {m: {t for t, _ in ts} for m, ts in g.items()}
    found = cycles(edges)
    assert not found, "import cycles:\n" + "\n".join(
        "  " + _where(g, comp, lambda m: m) for comp in found
    )


def test_no_import_cycle_between_the_layers_units():
    g = graph()

    def unit(m: str) -> str:
        u = unit_of(m)
        return u[1] if u else m

    edges: dict[str, set[str]] = {}
    for m, ts in g.items():
        for t, _ in ts:
            if unit(m) != unit(t):
                edges.setdefault(unit(m), set()).add(unit(t))
    found = cycles(edges)
    assert not found, "cycles between units of LAYERS:\n" + "\n".join(
        "  " + _where(g, comp, unit) for comp in found
    )


@pytest.mark.parametrize(
    "source, expect",
    [
        ("from pfsurvey.pipeline.graph import run_pipeline\n", "pfsurvey.pipeline.graph"),
        ("def f():\n    from pfsurvey.cli import app\n", "pfsurvey.cli"),
        ("from ..pipeline import store\n", "pfsurvey.pipeline.store"),
        ("import pfsurvey.report.build as b\n", "pfsurvey.report.build"),
    ],
)
def test_the_checker_sees_each_form_of_import(tmp_path, source, expect):
    """The checker itself: top-level, in-function, relative and dotted imports are found,
    and one from the io layer to the pipeline or cli is reported with its file and line."""
    pkg = tmp_path / "pfsurvey"
    for sub in ("io", "pipeline", "cli", "report"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "pipeline" / "store.py").write_text("")
    (pkg / "pipeline" / "graph.py").write_text("")
    (pkg / "report" / "build.py").write_text("")
    (pkg / "io" / "ilc.py").write_text(source)
    known = set(modules(pkg))
    found = list(imports(pkg / "io" / "ilc.py", "pfsurvey.io.ilc", known))
    assert [t for t, _ in found] == [expect]
    bad = upward_imports(pkg)
    assert len(bad) == 1 and bad[0].startswith("pfsurvey/io/ilc.py:")


def test_cycles_finds_a_cycle_and_only_that():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(edges) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_a_module_takes_the_longest_prefix_and_a_new_top_level_module_none():
    assert unit_of("pfsurvey.io.ilc") == (4, "pfsurvey.io")
    assert unit_of("pfsurvey.io.building") == (1, "pfsurvey.io.building")
    assert unit_of("pfsurvey") == (0, "pfsurvey")
    assert unit_of("pfsurvey.somewhere_new") is None
