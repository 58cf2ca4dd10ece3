"""The package layering of docs/architecture.md holds: who may import whom."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "vfix"

# package -> vfix packages it must NOT import
FORBIDDEN = {
    "geometry": {
        "robot",
        "control",
        "fixtures",
        "sim",
        "scenarios",
        "report",
        "cli",
        "baselines",
        "campaign",
        "play",
    },
    "robot": {
        "control",
        "fixtures",
        "sim",
        "scenarios",
        "report",
        "cli",
        "baselines",
        "campaign",
        "play",
    },
    "control": {"fixtures", "sim", "scenarios", "report", "cli", "baselines", "campaign", "play"},
    "fixtures": {"sim", "scenarios", "report", "cli", "baselines", "campaign", "play"},
    "sim": {"fixtures", "scenarios", "report", "cli", "baselines", "campaign", "play"},
    "report": {"campaign", "play"},
    "campaign": {"cli", "baselines"},
    "play": {"cli", "baselines", "campaign"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_does_not_import_the_layers_above_it(package):
    for path in (SRC / package).rglob("*.py"):
        for name in _imports(path):
            parts = name.split(".")
            if parts[0] == "vfix" and len(parts) > 1:
                assert parts[1] not in FORBIDDEN[package], f"{path.name} imports {name}"


def test_mujoco_is_imported_only_in_sim():
    for path in SRC.rglob("*.py"):
        if path.is_relative_to(SRC / "sim"):
            continue
        assert not any(n.split(".")[0] == "mujoco" for n in _imports(path)), path
