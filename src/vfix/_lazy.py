"""PEP 562 lazy attribute loading for package ``__init__`` modules.

Keeps ``import vfix`` cheap (Pinocchio, MuJoCo and numba kernels load on first use) and lets
subpackages be imported independently.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy_exports(package: str, table: dict[str, str]) -> tuple[Callable[[str], Any], list[str]]:
    """Return ``(__getattr__, __all__)`` for a package exporting ``name -> module`` lazily."""

    def __getattr__(name: str) -> Any:  # noqa: N807 - PEP 562 module hook
        try:
            module = table[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        return getattr(importlib.import_module(module, package), name)

    return __getattr__, sorted(table)
