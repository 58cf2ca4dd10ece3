"""The package layering of docs/architecture.md holds: who may import whom, no cycles.

Every ``import`` / ``from ... import`` of every module of ``src/vfix`` (private modules and
function-level imports included, relative imports resolved; imports under ``if TYPE_CHECKING:``
count for the layering but not for cycles, they never run) is checked against the table
"may import" of docs/architecture.md, which is parsed here: the doc and the test cannot drift
apart.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "vfix"
DOC = ROOT / "docs" / "architecture.md"

BASE = ("errors", "_validate", "_lazy", "_progress", "_jit", "_cache")
"""Top-level modules every package may import (errors, validation, lazy exports, the terminal
progress bars, the compile notice, the stale-cache guard); they import nothing of vfix but each
other."""

KNOWN_PRIVATE_IMPORTS = {
    # the control core's coordinates and controller read the geometry kernels' IO blocks
    # (issue 12, the named records of the control core are to replace these offsets)
    ("control", "vfix.geometry._curve_kernels"),
    ("control", "vfix.geometry._surface_kernels"),
    # the forbidden region's compiled patch queries
    ("fixtures", "vfix.geometry._surface_kernels"),
}
"""(importing package, private module of another package) pairs that are known and owned by
other work; any other such import fails (sim uses :mod:`vfix.geometry.kernels`, the public
compiled API)."""

ONLY = {("sim", "control"): "contract"}
"""(package, dependency) -> the one module of the dependency the package may import (the doc's
table says "`control` (its `contract` module only)")."""


# ----------------------------------------------------------------------------- the import graph
def _module_name(path: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    is_package = parts[-1] == "__init__"
    if is_package:
        parts = parts[:-1]
    return ".".join(parts), is_package


MODULES = {_module_name(p)[0]: p for p in sorted(SRC.rglob("*.py"))}


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the import nodes inside ``if TYPE_CHECKING:`` blocks."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else getattr(test, "attr", None)
            if name == "TYPE_CHECKING":
                for sub in node.body:
                    out.update(id(n) for n in ast.walk(sub))
    return out


def _imports(path: Path) -> list[tuple[str, bool]]:
    """(imported vfix module, runs at run time) for every import statement of the file,
    resolved to the deepest existing module (``from vfix import sim`` -> ``vfix.sim``)."""
    name, is_package = _module_name(path)
    tree = ast.parse(path.read_text())
    typing_only = _type_checking_nodes(tree)
    out: list[tuple[str, bool]] = []
    for node in ast.walk(tree):
        runtime = id(node) not in typing_only
        if isinstance(node, ast.Import):
            out += [(a.name, runtime) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            subs = [f"{module}.{a.name}" for a in node.names if f"{module}.{a.name}" in MODULES]
            if subs and len(subs) == len(node.names):
                out += [(s, runtime) for s in subs]
            else:
                out += [(module, runtime), *((s, runtime) for s in subs)]
    return [(m, r) for m, r in out if m == "vfix" or m.startswith("vfix.")]


EDGES = {name: _imports(path) for name, path in MODULES.items()}


def _unit(module: str) -> str:
    """The layer a module belongs to: its package under vfix (or a base module's name)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "vfix"


def _allowed() -> dict[str, set[str]]:
    """The table of docs/architecture.md: ``| package | may import |`` rows."""
    table: dict[str, set[str]] = {}
    for line in DOC.read_text().splitlines():
        m = re.match(r"^\|\s*`(\w+)`\s*\|\s*([^|]*)\|", line)
        if m:
            names = set(re.findall(r"`(\w+)`", m.group(2)))
            table[m.group(1)] = names - {module for (_pkg, _dep), module in ONLY.items()}
    return table


ALLOWED = _allowed()


def _sccs(adjacency: dict[str, set[str]]) -> list[set[str]]:
    """Strongly connected components with more than one node (Tarjan, iterative enough)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(adjacency.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(comp)

    for v in sorted(adjacency):
        if v not in index:
            visit(v)
    return found


# ----------------------------------------------------------------------------- tests
def test_the_doc_table_places_every_package_and_base_module():
    units = {_unit(m) for m in MODULES} - {"vfix"}
    assert units - set(BASE) <= set(ALLOWED), f"not in docs/architecture.md: {units - set(BASE)}"
    assert set(ALLOWED) <= units, f"packages in the doc that do not exist: {set(ALLOWED) - units}"
    for package, names in ALLOWED.items():
        assert names <= set(ALLOWED), f"{package} may import unknown packages {names}"


def test_the_parser_sees_relative_private_and_function_level_imports():
    # the checks below are only as good as the edges: spot-check kinds that are easy to miss
    edges = {m: {t for t, _ in e} for m, e in EDGES.items()}
    assert "vfix.scenarios.fit" in edges["vfix.scenarios.factories"]  # function-level
    assert "vfix.baselines._common" in edges["vfix.baselines.qp_fixture"]  # private module
    assert "vfix.sim.operators.base" in edges["vfix.sim.operators"]  # __init__ re-exports
    assert "vfix.geometry.kernels" in edges["vfix.sim.trajectory"]  # from vfix.geometry import
    assert any(m.split(".")[-1].startswith("_") for m in MODULES)  # private modules are scanned


def test_the_doc_table_is_closed_so_the_picture_reads_as_arrows_lead_to():
    # the picture draws the transitive reduction: "may import" = "arrows lead to"
    for package, names in ALLOWED.items():
        for name in names:
            assert ALLOWED[name] <= names, f"{package} -> {name} -> {ALLOWED[name] - names}"


def test_the_picture_shows_every_package_of_the_table():
    # docs/figures/architecture.svg is drawn from the table (python tools/architecture_figure.py)
    svg = (ROOT / "docs" / "figures" / "architecture.svg").read_text()
    shown = set(re.findall(r">(\w+)</text>", svg))
    assert set(ALLOWED) <= shown, f"redraw the picture: {set(ALLOWED) - shown} missing"


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_imports_only_what_the_doc_allows(package):
    allowed = ALLOWED[package] | {package, *BASE}
    bad = sorted(
        f"{m} imports {t}"
        for m, e in EDGES.items()
        if _unit(m) == package
        for t, _ in e
        if _unit(t) not in allowed and t != "vfix"
    )
    assert not bad, "\n".join(bad)


def test_base_modules_import_only_base_modules():
    for m, e in EDGES.items():
        if _unit(m) in BASE or m == "vfix":
            assert {_unit(t) for t, _ in e} <= {*BASE, "vfix"}, (m, e)


def test_no_module_imports_another_packages_private_module():
    bad = []
    for m, e in EDGES.items():
        for t, _ in e:
            parts = t.split(".")
            private = [p for p in parts[2:] if p.startswith("_") and p != "__init__"]
            if private and _unit(t) != _unit(m) and (_unit(m), t) not in KNOWN_PRIVATE_IMPORTS:
                bad.append(f"{m} imports {t}")
    assert not bad, "\n".join(bad)


def test_no_import_cycles_between_packages():
    adjacency: dict[str, set[str]] = {}
    for m, e in EDGES.items():
        for t, runtime in e:
            if runtime and _unit(t) != _unit(m):
                adjacency.setdefault(_unit(m), set()).add(_unit(t))
    assert _sccs(adjacency) == []


def test_no_import_cycles_between_modules():
    adjacency: dict[str, set[str]] = {}
    for m, e in EDGES.items():
        for t, runtime in e:
            # a module importing its own package's __init__ (lazy exports) is not a cycle
            if runtime and t in MODULES and t != m and not m.startswith(t + "."):
                adjacency.setdefault(m, set()).add(t)
    assert _sccs(adjacency) == []


@pytest.mark.parametrize(
    ("library", "home"),
    [("mujoco", "sim"), ("viser", "play")],
)
def test_third_party_engines_are_imported_in_one_package_only(library, home):
    for path in SRC.rglob("*.py"):
        if path.is_relative_to(SRC / home):
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names = [node.module]
            assert not any(n.split(".")[0] == library for n in names), path


MACHINE_PATHS = re.compile(
    r"(/work/|/tmp/|/home/\w|/root/|/Users/\w|[A-Z]:\\\\Users|venv/bin/python)"
)
"""Absolute paths of a developer's machine, its scratch directory included (a relative
``.venv/bin/activate`` is fine)."""


def test_no_doc_docstring_or_example_names_a_path_of_a_developers_machine():
    files = [ROOT / "README.md"]
    for folder, suffixes in (
        ("docs", (".md", ".svg")),
        ("src", (".py", ".toml", ".md")),
        ("examples", (".py", ".md")),
        ("bench", (".py", ".md")),
        ("tools", (".py",)),
    ):
        files += [p for p in (ROOT / folder).rglob("*") if p.suffix in suffixes]
    bad = [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()[:80]}"
        for p in files
        for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
        if MACHINE_PATHS.search(line)
    ]
    assert not bad, "\n".join(bad)
