"""Typed, validated access to a parsed TOML table.

Every read records the dotted key path and the file, so a bad value produces a
:class:`vfix.errors.ScenarioError` that names the file, the key and the reason. Unknown keys are
errors too (a typo must never be ignored silently): call :meth:`Table.finish` after reading.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Any

import numpy as np

from vfix.errors import ScenarioError

__all__ = ["MISSING", "Table"]


class _Missing:
    def __repr__(self) -> str:
        return "MISSING"


MISSING: Any = _Missing()


class Table:
    """A TOML table with its file name and key path; reads mark keys as used."""

    def __init__(self, data: dict[str, Any], file: str, path: str = "") -> None:
        if not isinstance(data, dict):
            raise ScenarioError(f"expected a table, got {data!r}", file=file, key=path or None)
        self.data = data
        self.file = file
        self.path = path
        self._used: set[str] = set()

    # -- helpers ------------------------------------------------------------------------------
    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str | None, message: str, value: Any = None) -> ScenarioError:
        return ScenarioError(
            message,
            file=self.file,
            key=self.key(name) if name else (self.path or None),
            value=value,
        )

    def __contains__(self, name: str) -> bool:
        return name in self.data

    def _get(self, name: str, default: Any) -> Any:
        self._used.add(name)
        if name in self.data:
            return self.data[name]
        if default is MISSING:
            raise self.error(name, "is required but missing")
        return default

    # -- typed reads --------------------------------------------------------------------------
    def raw(self, name: str, default: Any = MISSING) -> Any:
        return self._get(name, default)

    def str(self, name: str, default: Any = MISSING, choices: Sequence[str] | None = None) -> Any:
        v = self._get(name, default)
        if v is None and default is None:
            return None
        if not isinstance(v, str):
            raise self.error(name, f"must be a string, got {v!r}", v)
        if choices is not None and v not in choices:
            hint = difflib.get_close_matches(v, list(choices), n=1)
            more = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise self.error(name, f"must be one of {list(choices)}, got {v!r}{more}", v)
        return v

    def bool(self, name: str, default: Any = MISSING) -> Any:
        v = self._get(name, default)
        if not isinstance(v, bool):
            raise self.error(name, f"must be true or false, got {v!r}", v)
        return v

    def float(
        self,
        name: str,
        default: Any = MISSING,
        *,
        min: float | None = None,
        max: float | None = None,
        strict_min: bool = False,
    ) -> Any:
        v = self._get(name, default)
        if v is None and default is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
            raise self.error(name, f"must be a finite number, got {v!r}", v)
        if min is not None and (v < min or (strict_min and v <= min)):
            op = ">" if strict_min else ">="
            raise self.error(name, f"must be {op} {min}, got {v!r}", v)
        if max is not None and v > max:
            raise self.error(name, f"must be <= {max}, got {v!r}", v)
        return float(v)

    def int(self, name: str, default: Any = MISSING, *, min: int | None = None) -> Any:
        v = self._get(name, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(name, f"must be an integer, got {v!r}", v)
        if min is not None and v < min:
            raise self.error(name, f"must be >= {min}, got {v!r}", v)
        return v

    def vector(self, name: str, n: int | None = None, default: Any = MISSING) -> Any:
        v = self._get(name, default)
        if v is None and default is None:
            return None
        self._numbers_only(name, v)
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise self.error(name, f"must be a list of numbers, got {v!r}", v) from None
        if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
            want = f"{n} numbers" if n is not None else "a flat list of numbers"
            raise self.error(name, f"must be {want}, got {v!r}", v)
        if not np.all(np.isfinite(arr)):
            raise self.error(name, f"must be finite, got {v!r}", v)
        return arr

    def matrix(self, name: str, cols: int | None = None, default: Any = MISSING) -> Any:
        v = self._get(name, default)
        if v is None and default is None:
            return None
        self._numbers_only(name, v)
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise self.error(name, f"must be a list of rows of numbers, got {v!r}", v) from None
        if arr.ndim != 2 or (cols is not None and arr.shape[1] != cols):
            want = f"rows of {cols} numbers" if cols is not None else "a list of rows"
            raise self.error(name, f"must be {want}, got shape {arr.shape}", v)
        if not np.all(np.isfinite(arr)):
            raise self.error(name, "must be finite", v)
        return arr

    def _numbers_only(self, name: str, v: Any) -> None:
        """Refuse a value that is not a (nested) list of numbers: no strings, no booleans."""
        stack = [v]
        while stack:
            x = stack.pop()
            if isinstance(x, list):
                stack.extend(x)
            elif isinstance(x, np.ndarray):  # a default given by the caller
                continue
            elif isinstance(x, bool) or not isinstance(x, int | float):
                raise self.error(name, f"must hold numbers only, got {x!r} in it", v)

    def table(self, name: str, default: Any = MISSING) -> Any:
        v = self._get(name, default)
        if v is None and default is None:
            return None
        if not isinstance(v, dict):
            raise self.error(name, f"must be a table, got {v!r}", v)
        return Table(v, self.file, self.key(name))

    def tables(self, name: str) -> list[Table]:
        """An array of tables (``[[name]]``); missing → []."""
        v = self._get(name, [])
        if isinstance(v, dict):
            v = [v]
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            raise self.error(name, f"must be an array of tables, got {v!r}", v)
        return [Table(x, self.file, f"{self.key(name)}[{i}]") for i, x in enumerate(v)]

    def finish(self) -> None:
        """Raise on keys that were never read (typos, unsupported options)."""
        unknown = [k for k in self.data if k not in self._used]
        if unknown:
            k = unknown[0]
            hint = difflib.get_close_matches(k, list(self._used), n=1)
            more = f"; did you mean {hint[0]!r}?" if hint else ""
            raise self.error(k, f"unknown key{more} (known here: {sorted(self._used)})", k)
