"""What every consumer of a manifold checks first: is it a curve or a surface."""

from __future__ import annotations

from typing import Any

from vfix.errors import ConfigurationError

__all__ = ["manifold_dimension"]


def manifold_dimension(manifold: Any) -> int:
    """k of a manifold: 1 for a :class:`~vfix.geometry.curve.Curve` (a path, (37)–(38)),
    2 for a :class:`~vfix.geometry.surface.Surface` ((7), (33)–(34)).

    Raises:
        ConfigurationError: ``manifold`` is neither (names the value).
    """
    k = getattr(manifold, "k", None)
    if k not in (1, 2):
        raise ConfigurationError(
            f"manifold must be a Curve (k=1) or Surface (k=2), got {manifold!r}",
            name="manifold",
            value=manifold,
        )
    return int(k)
