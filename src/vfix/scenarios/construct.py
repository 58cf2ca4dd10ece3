"""Build library objects from scenario tables by their constructors' signatures.

A scenario table's keys are the constructor's keyword arguments (documented in each class's
docstring), so the file format and the Python API cannot drift apart. Unknown keys are errors
with a close-match hint; errors raised by a constructor are re-raised as
:class:`vfix.errors.ScenarioError` naming the file and the dotted key.
"""

from __future__ import annotations

import collections.abc
import difflib
import inspect
import types
import typing
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError, ScenarioError, VfixError
from vfix.scenarios.reader import Table

__all__ = ["check_list", "construct", "mismatch", "parameters_of", "to_python", "type_hints"]


def _leaves(value: Any) -> Iterator[Any]:
    if isinstance(value, list):
        for x in value:
            yield from _leaves(x)
    else:
        yield value


def _numeric_text(x: Any) -> bool:
    if not isinstance(x, str):
        return False
    try:
        float(x)
    except ValueError:
        return False
    return True


def check_list(value: Any, table: Table, key: str) -> None:
    """Refuse lists holding numbers written as strings or booleans mixed with numbers (NumPy
    would silently read ``"0.5"`` as 0.5 and ``true`` as 1.0)."""
    if not isinstance(value, list):
        return
    leaves = list(_leaves(value))
    if any(_numeric_text(x) for x in leaves):
        bad = next(x for x in leaves if _numeric_text(x))
        raise table.error(key, f"holds the string {bad!r}: write numbers without quotes", bad)
    nums = any(isinstance(x, int | float) and not isinstance(x, bool) for x in leaves)
    if nums and any(isinstance(x, bool) for x in leaves):
        raise table.error(key, "mixes true/false with numbers: give numbers only", value)


def _describe(hint: Any) -> str:
    return {bool: "true or false", float: "a number", int: "an integer", str: "a string"}.get(
        hint, getattr(hint, "__name__", str(hint))
    )


def mismatch(value: Any, hint: Any) -> str | None:
    """None if the TOML ``value`` fits the annotation ``hint`` (or the hint is not checked
    here: arrays, objects, Any), else what was expected. No coercion: ``"0.001"`` is not a
    number, ``"false"`` not a boolean, 1.7 not an integer."""
    origin = typing.get_origin(hint)
    if origin is typing.Union or origin is types.UnionType:
        results = [mismatch(value, a) for a in typing.get_args(hint) if a is not type(None)]
        if not results or any(r is None for r in results):
            return None
        return " or ".join(results)
    if origin is typing.Literal:
        choices = typing.get_args(hint)
        ok = any(type(value) is type(c) and value == c for c in choices)
        return None if ok else f"one of {list(choices)}"
    if origin in (tuple, list, collections.abc.Sequence):
        return None if isinstance(value, list) else "a list"
    if hint is bool:
        return None if isinstance(value, bool) else "true or false"
    if hint is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        return None if ok else "a number"
    if hint is int:
        return None if isinstance(value, int) and not isinstance(value, bool) else "an integer"
    if hint is str:
        return None if isinstance(value, str) else "a string"
    return None


def type_hints(factory: Callable[..., Any]) -> dict[str, Any]:
    """Resolved annotations of ``factory``'s parameters ({} where they cannot be resolved)."""
    targets = [factory.__init__, factory] if inspect.isclass(factory) else [factory]
    for target in targets:
        try:
            hints = typing.get_type_hints(target)
        except Exception:  # unresolvable forward references: check nothing
            continue
        hints.pop("return", None)
        if hints:
            return hints
    return {}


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
    hints = type_hints(factory)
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
        expected = mismatch(raw, hints.get(key, Any))
        if expected is not None:
            raise table.error(key, f"must be {expected}, got {raw!r}", raw)
        check_list(raw, table, key)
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
    except VfixError as exc:
        raise ScenarioError(
            f"{type(exc).__name__}: {exc}", file=table.file, key=table.path or None
        ) from exc
    except (TypeError, ValueError, KeyError, IndexError, AttributeError, ArithmeticError) as exc:
        # a constructor that did not validate a value itself: still the file's fault
        what = getattr(factory, "__qualname__", str(factory))
        raise ScenarioError(
            f"{what} refused its arguments ({type(exc).__name__}: {exc}); check the values "
            "against docs/scenarios.md",
            file=table.file,
            key=table.path or None,
        ) from exc
