"""Build library objects from scenario tables by their constructors' signatures.

A scenario table's keys are the constructor's keyword arguments (documented in each class's
docstring), so the file format and the Python API cannot drift apart. Unknown keys are errors
with a close-match hint; errors raised by a constructor are re-raised as
:class:`vfix.errors.ScenarioError` naming the file and the dotted key.
"""

from __future__ import annotations

import difflib
import inspect
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError, ScenarioError
from vfix.scenarios.reader import Table

__all__ = ["construct", "parameters_of", "to_python"]


def to_python(value: Any) -> Any:
    """TOML value → argument: numeric lists become float arrays, tables stay dicts."""
    if (
        isinstance(value, list)
        and value
        and all(isinstance(x, int | float | list) and not isinstance(x, bool) for x in value)
    ):
        try:
            return np.asarray(value, dtype=float)
        except ValueError:
            return value
    return value


def parameters_of(factory: Callable[..., Any]) -> dict[str, inspect.Parameter]:
    """Keyword-usable parameters of ``factory`` (``self`` and ``*args`` excluded)."""
    sig = inspect.signature(factory)
    return {
        n: p
        for n, p in sig.parameters.items()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and n != "self"
    }


def construct(
    factory: Callable[..., Any],
    table: Table,
    *,
    skip: tuple[str, ...] = ("type",),
    extra: Mapping[str, Any] | None = None,
    convert: Mapping[str, Callable[[Any], Any]] | None = None,
) -> Any:
    """Call ``factory(**table, **extra)`` with validation of every key.

    Args:
        factory: a class or function.
        table: the scenario table; keys in ``skip`` are consumed elsewhere.
        extra: arguments supplied by the builder (not from the file).
        convert: per-key converters applied to the file's value.
    """
    params = parameters_of(factory)
    kwargs: dict[str, Any] = dict(extra or {})
    for key in table.data:
        if key in skip:
            continue
        if key not in params:
            hint = difflib.get_close_matches(key, list(params), n=1)
            more = f" (did you mean {hint[0]!r}?)" if hint else ""
            allowed = sorted(set(params) - set(kwargs))
            raise table.error(
                key,
                f"is not a parameter of {getattr(factory, '__qualname__', factory)}{more}; "
                f"allowed: {allowed}",
                key,
            )
        raw = table.raw(key)
        kwargs[key] = convert[key](raw) if convert and key in convert else to_python(raw)
    for key in skip:
        if key in table.data:
            table.raw(key)
    missing = [
        n for n, p in params.items() if p.default is inspect.Parameter.empty and n not in kwargs
    ]
    if missing:
        raise table.error(missing[0], "is required but missing")
    try:
        return factory(**kwargs)
    except ScenarioError:
        raise
    except ConfigurationError as exc:
        name = exc.name if exc.name in table.data else None
        raise ScenarioError(
            str(exc), file=table.file, key=table.key(name) if name else table.path, value=exc.value
        ) from exc
