"""A small TOML writer for parsed scenario documents (the inverse of :mod:`tomllib`).

Writes the value types :func:`tomllib.load` produces (tables, arrays, arrays of tables, strings,
ints, floats, bools); floats are written with :func:`repr`, which round-trips every float64
exactly, so ``tomllib.loads(dumps(doc)) == doc`` bit for bit (NaN and ±inf included). A trial
scenario of a campaign is written with it, and the campaign runs the re-parsed text, so the
written file is exactly what ran.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

from vfix.errors import ConfigurationError

__all__ = ["dumps"]

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k)


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_scalar(x)}" for k, x in v.items()) + "}"
    if hasattr(v, "tolist"):  # numpy scalars and arrays
        return _scalar(v.tolist())
    raise ConfigurationError(
        f"cannot write {type(v).__name__} value {v!r} to TOML (allowed: tables, arrays, str, "
        "int, float, bool)",
        name="value",
        value=v,
    )


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _emit(table: dict[str, Any], prefix: str, lines: list[str]) -> None:
    for k, v in table.items():
        if not isinstance(v, dict) and not _is_table_array(v):
            lines.append(f"{_key(k)} = {_scalar(v)}")
    for k, v in table.items():
        name = f"{prefix}.{_key(k)}" if prefix else _key(k)
        if isinstance(v, dict):
            lines.append("")
            lines.append(f"[{name}]")
            _emit(v, name, lines)
        elif _is_table_array(v):
            for item in v:
                lines.append("")
                lines.append(f"[[{name}]]")
                _emit(item, name, lines)


def dumps(doc: dict[str, Any], header: str = "") -> str:
    """TOML text of a parsed document.

    Args:
        doc: a dict as returned by :func:`tomllib.load` (numpy values are converted).
        header: comment lines put at the top (each prefixed with ``# ``).

    Returns:
        The document as TOML; ``tomllib.loads`` of it equals ``doc``.

    Raises:
        ConfigurationError: a value of a type TOML cannot hold.
    """
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    _emit(doc, "", lines)
    return "\n".join(lines).lstrip("\n") + "\n"
