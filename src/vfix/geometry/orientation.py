"""Orientation part σ_r(θ) of a manifold (paper Sec. II-A.1): ZYX Euler angles as a function
of the manifold parameter θ (k = 1 for curves, k = 2 for surfaces)."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from vfix._validate import as_vector
from vfix.errors import InvalidGeometry

__all__ = ["ConstantOrientation", "FunctionOrientation", "Orientation", "OrientationJet"]


class OrientationJet(NamedTuple):
    """σ_r and its θ-derivatives at one θ.

    Attributes:
        euler_zyx: σ_r(θ), (3,) [rad].
        d1: ∂σ_r/∂θ, (3, k) [rad per unit θ].
        d2: ∂²σ_r/∂θ², (3, k, k).
    """

    euler_zyx: np.ndarray
    d1: np.ndarray
    d2: np.ndarray


class Orientation:
    """Base class: ``jet(theta) -> OrientationJet`` for θ of shape (k,)."""

    k: int

    def jet(self, theta: np.ndarray) -> OrientationJet:  # pragma: no cover - interface
        raise NotImplementedError

    @property
    def is_constant(self) -> bool:
        return False


class ConstantOrientation(Orientation):
    """σ_r(θ) = const, e.g. the paper's [0, π/4, π − 0.1] rad (36)."""

    def __init__(self, euler_zyx: np.ndarray, k: int) -> None:
        self.euler_zyx = as_vector(euler_zyx, "euler_zyx", 3, InvalidGeometry)
        self.k = int(k)
        self._jet = OrientationJet(
            self.euler_zyx.copy(), np.zeros((3, self.k)), np.zeros((3, self.k, self.k))
        )

    def jet(self, theta: np.ndarray) -> OrientationJet:
        return self._jet

    @property
    def is_constant(self) -> bool:
        return True

    def __repr__(self) -> str:
        return f"ConstantOrientation({self.euler_zyx.tolist()}, k={self.k})"


class FunctionOrientation(Orientation):
    """σ_r(θ) given by a user function ``fn(theta) -> (euler (3,), d1 (3,k), d2 (3,k,k))``."""

    def __init__(
        self,
        fn: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
        k: int,
    ) -> None:
        if not callable(fn):
            raise InvalidGeometry(f"orientation fn must be callable, got {fn!r}", name="fn")
        self.fn = fn
        self.k = int(k)

    def jet(self, theta: np.ndarray) -> OrientationJet:
        e, d1, d2 = self.fn(theta)
        return OrientationJet(np.asarray(e, float), np.asarray(d1, float), np.asarray(d2, float))
