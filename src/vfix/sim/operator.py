"""Simulated human operators (the package :mod:`vfix.sim.operators`, one module per operator
type; this module keeps the names importable from their old place)."""

from vfix.sim.operators import (
    NOISE_BLOCK,
    CompositeOperator,
    ConstantWrench,
    HandOperator,
    Operator,
    ScriptedPush,
    TremorNoise,
    ZeroOperator,
    rotation_vector,
    smooth_window,
)
from vfix.sim.operators.hand import _rotvec

__all__ = [
    "NOISE_BLOCK",
    "CompositeOperator",
    "ConstantWrench",
    "HandOperator",
    "Operator",
    "ScriptedPush",
    "TremorNoise",
    "ZeroOperator",
    "_rotvec",
    "rotation_vector",
    "smooth_window",
]
