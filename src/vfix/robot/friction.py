"""Joint friction model: viscous plus smoothed Coulomb friction.

The paper's robot model D(q) q̈ + n(q, q̇) = τ (eq. (14)) lumps Coriolis, centrifugal, gravity and
friction torques into n. vfix models the joint friction as

    τ_f(q̇) = d_v ⊙ q̇ + τ_c ⊙ tanh(q̇ / v_s)

with viscous coefficients d_v [Nms/rad], Coulomb torques τ_c [Nm] and a smoothing velocity v_s
[rad/s] that replaces sign(q̇) by a C^∞ function (so the dynamic laws, which feed n forward,
stay smooth at standstill). The coefficients come from the description file: URDF
``<dynamics damping="d_v" friction="τ_c"/>``, MJCF ``damping`` / ``frictionloss``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vfix._validate import as_array, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError

__all__ = ["DEFAULT_V_SMOOTH", "JointFriction"]

DEFAULT_V_SMOOTH = 0.01
"""Default smoothing velocity v_s of the Coulomb term [rad/s]."""


class JointFriction:
    """Viscous + smoothed Coulomb joint friction τ_f = d_v ⊙ q̇ + τ_c ⊙ tanh(q̇ / v_s).

    Args:
        viscous: viscous coefficients d_v, shape (n,), in [Nms/rad], each >= 0.
        coulomb: Coulomb friction torques τ_c, shape (n,), in [Nm], each >= 0.
        v_smooth: smoothing velocity v_s > 0 in [rad/s]; at |q̇| = 2 v_s the Coulomb term has
            reached 96 % of τ_c.

    Raises:
        ConfigurationError: on a wrong shape, a negative coefficient or v_smooth <= 0.
    """

    __slots__ = ("_coulomb_list", "_n", "_viscous_list", "coulomb", "v_smooth", "viscous")

    def __init__(self, viscous: Any, coulomb: Any, v_smooth: float = DEFAULT_V_SMOOTH) -> None:
        self.viscous = as_array(viscous, "viscous", (None,)).copy()
        n = self.viscous.shape[0]
        self.coulomb = as_vector(coulomb, "coulomb", n).copy()
        for name, arr in (("viscous", self.viscous), ("coulomb", self.coulomb)):
            if np.any(arr < 0.0):
                raise ConfigurationError(
                    f"{name} friction coefficients must be >= 0, got {arr.tolist()!r}",
                    name=name,
                    value=arr,
                )
        self.viscous.setflags(write=False)
        self.coulomb.setflags(write=False)
        self.v_smooth = as_positive(v_smooth, "v_smooth")
        self._n = n
        self._viscous_list = self.viscous.tolist()
        self._coulomb_list = self.coulomb.tolist()

    @property
    def n(self) -> int:
        """Number of joints."""
        return self._n

    def torque(self, dq: Any) -> np.ndarray:
        """Friction torque τ_f(q̇) = d_v ⊙ q̇ + τ_c ⊙ tanh(q̇ / v_s), shape (n,) in [Nm].

        Args:
            dq: joint velocities q̇, shape (n,), in [rad/s].

        Returns:
            The torque the friction exerts *against* the motor, i.e. the term added to n in
            D q̈ + n = τ (positive along q̇).
        """
        dq_arr = as_vector(dq, "dq", self._n)
        return self.viscous * dq_arr + self.coulomb * np.tanh(dq_arr / self.v_smooth)

    def torque_list(self, dq: list[float]) -> list[float]:
        """Like :meth:`torque` on plain floats (no validation, for hot loops). Returns a list."""
        vs = self.v_smooth
        return [
            d * v + c * math.tanh(v / vs)
            for d, c, v in zip(self._viscous_list, self._coulomb_list, dq, strict=True)
        ]

    def is_zero(self) -> bool:
        """True if all coefficients are zero (no friction)."""
        return not (np.any(self.viscous) or np.any(self.coulomb))

    def with_smoothing(self, v_smooth: float) -> JointFriction:
        """A copy with another smoothing velocity v_s [rad/s]."""
        return JointFriction(self.viscous, self.coulomb, v_smooth)

    def scaled(self, factor: float) -> JointFriction:
        """A copy with both coefficient vectors multiplied by ``factor`` >= 0 (mismatch studies)."""
        factor = as_nonnegative(factor, "factor")
        return JointFriction(self.viscous * factor, self.coulomb * factor, self.v_smooth)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (JointFriction, (self.viscous.tolist(), self.coulomb.tolist(), self.v_smooth))

    def __repr__(self) -> str:
        return (
            f"JointFriction(viscous={self.viscous.tolist()!r}, "
            f"coulomb={self.coulomb.tolist()!r}, v_smooth={self.v_smooth!r})"
        )
