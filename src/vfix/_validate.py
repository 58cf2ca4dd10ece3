"""Validators that return clean float64 arrays and name the offending value.

Modelled on pytransform3d's ``check_*`` functions."""

from __future__ import annotations

from typing import Any

import numpy as np

from vfix.errors import ConfigurationError

__all__ = ["as_array", "as_finite_float", "as_nonnegative", "as_positive", "as_vector"]


def as_array(
    value: Any,
    name: str,
    shape: tuple[int | None, ...],
    error: type[ConfigurationError] = ConfigurationError,
) -> np.ndarray:
    """Return ``value`` as a finite float64 array of ``shape`` (``None`` = any length)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be numeric, got {value!r}", name=name, value=value) from exc
    if arr.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise error(f"{name} must have shape {want}, got shape {arr.shape}", name=name, value=value)
    if not np.all(np.isfinite(arr)):
        raise error(f"{name} must be finite, got {arr!r}", name=name, value=value)
    return arr


def as_vector(
    value: Any, name: str, n: int, error: type[ConfigurationError] = ConfigurationError
) -> np.ndarray:
    """Return ``value`` as a finite float64 vector of length ``n``."""
    return as_array(value, name, (n,), error)


def as_finite_float(
    value: Any, name: str, error: type[ConfigurationError] = ConfigurationError
) -> float:
    """Return ``value`` as a finite Python float."""
    try:
        f = float(value)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be a number, got {value!r}", name=name, value=value) from exc
    if not np.isfinite(f):
        raise error(f"{name} must be finite, got {value!r}", name=name, value=value)
    return f


def as_positive(
    value: Any, name: str, error: type[ConfigurationError] = ConfigurationError
) -> float:
    """Return ``value`` as a float > 0."""
    f = as_finite_float(value, name, error)
    if f <= 0.0:
        raise error(f"{name} must be > 0, got {value!r}", name=name, value=value)
    return f


def as_nonnegative(
    value: Any, name: str, error: type[ConfigurationError] = ConfigurationError
) -> float:
    """Return ``value`` as a float >= 0."""
    f = as_finite_float(value, name, error)
    if f < 0.0:
        raise error(f"{name} must be >= 0, got {value!r}", name=name, value=value)
    return f
