"""Simulated human operators (the package :mod:`vfix.sim.operators`, one module per operator
type; this module keeps the names importable from their old place)."""

from vfix.sim.operators import *  # noqa: F403 - the same names
from vfix.sim.operators import __all__ as _names
from vfix.sim.operators.hand import _rotvec

__all__ = [*_names, "_rotvec"]
