"""The benchmark scripts in bench/ still import against the library (they are not run here).

A refactor that renames or removes a name a bench script imports breaks ``python
bench/run_all.py`` silently (the suite reports the script as failed); importing each script
as a module (its ``main()`` is guarded by ``__name__ == "__main__"``) catches that in the tests.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench"
SCRIPTS = sorted(BENCH.glob("*.py"))


def test_there_are_bench_scripts() -> None:
    assert len(SCRIPTS) >= 5, SCRIPTS


@pytest.mark.parametrize("path", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_the_bench_script_imports(path: Path) -> None:
    spec = importlib.util.spec_from_file_location(f"_bench_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # raises ImportError / NameError on a stale import
    assert callable(getattr(module, "main", None)), f"{path.name} has no main()"
