"""A constant wrench over a time window."""

from __future__ import annotations

import math
from typing import Any

from vfix._validate import as_finite_float, as_vector
from vfix.errors import ConfigurationError
from vfix.sim.operators.base import Operator, Vec

__all__ = ["ConstantWrench"]


class ConstantWrench(Operator):
    """A constant wrench (6,) [N, Nm] (world axes, about the TCP) on [start, stop).

    Args:
        wrench: [f; m] (6,).
        start: [s].
        stop: [s] (default: forever).
    """

    def __init__(self, wrench: Any, start: float = 0.0, stop: float = math.inf) -> None:
        self.value = as_vector(wrench, "wrench", 6)
        self.start = as_finite_float(start, "start")
        self.stop = float(stop)
        if not self.stop > self.start:
            raise ConfigurationError(
                f"stop must be > start = {self.start}, got {stop!r}", name="stop", value=stop
            )

    def add_wrench(self, t: float, p: Vec, R: Vec, v: Vec, omega: Vec, acc: Vec) -> None:
        """acc += the constant wrench inside [start, stop) (nothing outside)."""
        if self.start <= t < self.stop:
            acc += self.value
