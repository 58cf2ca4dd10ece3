"""The operator interface, the zero operator and the sum of operators.

Every operator answers ``wrench(t, p, R, v, omega) -> (6,)``: the wrench [f (3,) N; m (3,) Nm]
the operator exerts on the tool, in world axes about the TCP point, computed from the PLANT's
true TCP pose (p (3,) [m], R (3, 3)) and twist (v (3,) [m/s], ω (3,) [rad/s], world axes) at
time t [s]. An operator writes its wrench once, as ``add_wrench(t, p, R, v, omega, acc)``
(``acc (6,) +=`` the wrench, the sum's hot path); :meth:`Operator.wrench` is that added into
zeros. A subclass written for an older version that only defines ``wrench`` still works (the
default ``add_wrench`` adds what it returns).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError

__all__ = ["CompositeOperator", "Operator", "Vec", "ZeroOperator"]

Vec = np.ndarray
"""A float64 array: p (3,), R (3, 3), v (3,), ω (3,) or a wrench accumulator (6,)."""


class Operator:
    """A simulated operator: ``wrench(t, p, R, v, omega) -> (6,)`` (world axes, about the TCP).

    Subclasses define :meth:`add_wrench` (or, the slower way, :meth:`wrench`); a subclass that
    defines neither is refused at its definition, and the base class itself has no wrench.
    """

    def __new__(cls, *args: Any, **kwargs: Any) -> Operator:
        if cls is Operator:
            raise TypeError("Operator is the interface: use a subclass (e.g. HandOperator)")
        return super().__new__(cls)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.wrench is Operator.wrench and cls.add_wrench is Operator.add_wrench:
            raise TypeError(f"{cls.__name__} must define add_wrench() or wrench()")

    def reset(self) -> None:
        """Clear internal state before a run (default: nothing)."""

    def wrench(self, t: float, p: Vec, R: Vec, v: Vec, omega: Vec) -> Vec:
        """Operator wrench [f; m] (6,) [N, Nm] in world axes about the TCP point.

        Args:
            t: time [s].
            p: true TCP position (3,) [m], world frame.
            R: true TCP orientation (3, 3) (tool-to-world).
            v: true TCP linear velocity (3,) [m/s], world axes.
            omega: true TCP angular velocity (3,) [rad/s], world axes.
        """
        out = np.zeros(6)
        self.add_wrench(t, p, R, v, omega, out)
        return out

    def add_wrench(self, t: float, p: Vec, R: Vec, v: Vec, omega: Vec, acc: Vec) -> None:
        """acc (6,) += :meth:`wrench` (t, p, R, v, omega) [N, Nm] (arguments as there)."""
        acc += self.wrench(t, p, R, v, omega)

    def __add__(self, other: Operator) -> CompositeOperator:
        return CompositeOperator([self, other])


class ZeroOperator(Operator):
    """No operator: the wrench is always zero."""

    def add_wrench(self, t: float, p: Vec, R: Vec, v: Vec, omega: Vec, acc: Vec) -> None:
        """Add nothing."""
        return


class CompositeOperator(Operator):
    """The sum of several operators' wrenches, added in order into one buffer.

    Args:
        operators: the operators to add (at least one): :class:`Operator` instances, or any
            object with a ``wrench(t, p, R, v, omega)`` method.
    """

    def __init__(self, operators: Iterable[Operator]) -> None:
        ops: list[Operator] = []
        for op in operators:
            if isinstance(op, CompositeOperator):
                ops.extend(op.operators)
            elif hasattr(op, "wrench"):
                ops.append(op)
            else:
                raise ConfigurationError(
                    f"operators must have a wrench() method, got {op!r}", name="operators", value=op
                )
        if not ops:
            raise ConfigurationError("operators must not be empty", name="operators", value=ops)
        self.operators = ops
        self._adders_for: list[Any] = []
        self._adders: list[Any] = []

    def reset(self) -> None:
        """Reset every member."""
        for op in self.operators:
            reset = getattr(op, "reset", None)
            if reset is not None:
                reset()

    def _members(self) -> list[Any]:
        """Per member a callable (t, p, R, v, ω, acc) adding its wrench into acc (cached)."""
        if self._adders_for != self.operators:
            adders = []
            for op in self.operators:
                if isinstance(op, Operator):
                    adders.append(op.add_wrench)
                else:

                    def add(t: float, p: Any, R: Any, v: Any, om: Any, acc: Any, op: Any = op):
                        acc += op.wrench(t, p, R, v, om)

                    adders.append(add)
            self._adders, self._adders_for = adders, list(self.operators)
        return self._adders

    def add_wrench(self, t: float, p: Vec, R: Vec, v: Vec, omega: Vec, acc: Vec) -> None:
        """acc (6,) += the members' wrenches, in order."""
        for add in self._members():
            add(t, p, R, v, omega, acc)
