"""Proximity-spring fixture (paper Sec. I, method (i): a simple function of constraint proximity).

A spring and a damper on the distance to the constraint, added as a virtual force to the
operator's force at the input of a Cartesian admittance controller
(:class:`vfix.control.AdmittanceController`, velocity command):

    guidance:          f_vf = −k_vf r − d_vf Nᵀ N ṗ,            r = p − σ_t(θ*)
    forbidden region:  f_vf = Σ_i [k_vf (δ − d_i) − d_vf n_iᵀ(ṗ − ḋ_i)] n_i   patches with d_i < δ
    admittance:        M ẍ^p + D ẋ^p + K (x^p − x^d) = f_op + f_vf

with N the unit normals at the closest point (rows), d_i the signed distance to patch i (> 0 on
the feasible side), n_i its normal pointing into the feasible side, δ >= 0 the margin
(``margin = 0``: only while penetrating), ḋ_i the velocity of a moving patch (0 if static) and
ṗ = J_g q̇ the measured TCP velocity.

What it can express: soft guidance on a path or surface and soft forbidden regions, static,
with any admittance impedance. What it cannot: hard constraints — the deviation under a normal
push f_⊥ is f_⊥ / k_vf at best, and k_vf cannot be raised arbitrarily (Abbott & Okamura: the
coupled operator–robot loop loses stability with growing stiffness; here the limit comes from
the admittance mass and the velocity servo's lag); no dynamic fixtures Δσ(t); the spring acts
on the measured position, so the fixture force lags the servo; the orientation is held fixed
(no σ_r(θ) following) by the admittance's hard orientation mode.
"""

from __future__ import annotations

import logging
import math
from typing import Any, ClassVar

import numpy as np

from vfix._validate import as_nonnegative, as_vector
from vfix.baselines._common import (
    ManifoldTracker,
    RegionTracker,
    check_robot,
    constraint_kind,
    step_wrench,
)
from vfix.control.contract import ControllerBase
from vfix.errors import ConfigurationError

__all__ = ["ProximitySpringFixture"]

logger = logging.getLogger(__name__)


class _HeldRobot:
    """A robot proxy whose next ``compute`` returns a state already computed this sample.

    Lets the fixture compute the robot terms once per sample and hand the same
    :class:`~vfix.robot.RobotState` to the wrapped :class:`AdmittanceController`.
    """

    def __init__(self, robot: Any) -> None:
        self._robot = robot
        self._held: Any = None

    def hold(self, state: Any) -> None:
        self._held = state

    def compute(self, q: np.ndarray, dq: np.ndarray) -> Any:
        state = self._held
        if state is None:
            return self._robot.compute(q, dq)
        self._held = None
        return state

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._robot, name)


class ProximitySpringFixture(ControllerBase):
    """Spring–damper on the constraint distance on top of an admittance law (method (i)).

    Args:
        robot: :class:`vfix.robot.Robot` (6 DOF).
        constraint: a guidance Curve/Surface, or a forbidden region with ``patches``
            (:class:`vfix.fixtures.ForbiddenRegion`).
        dt: sample time [s] (default 1 ms).
        stiffness: k_vf >= 0 [N/m] (default 5000, Table IV's k_⊥).
        damping: d_vf >= 0 [N s/m] on the normal velocity (default 150, Table IV's d_⊥).
        margin: δ >= 0 [m], forbidden region only: the spring engages at d_i < δ (default 0:
            only when penetrating).
        impedance: :class:`~vfix.control.Impedance` of the admittance (translation: the
            ``tangential`` parameters on all three axes; default Table IV).
        gains: :class:`~vfix.control.AdmittanceGains` of its inner loop (default a_t = 5,
            a_r = 12 s⁻¹).
        orientation_reference: R_d as ZYX angles (3,) [rad]; None: the manifold's constant σ_r,
            else the orientation measured at reset.

    Attributes:
        command_mode: ``"velocity"``.
        admittance: the wrapped :class:`~vfix.control.AdmittanceController`.
    """

    command_mode: ClassVar[str] = "velocity"
    name: ClassVar[str] = "proximity_spring"

    def __init__(
        self,
        robot: Any,
        constraint: Any,
        *,
        dt: float = 1e-3,
        stiffness: float = 5000.0,
        damping: float = 150.0,
        margin: float = 0.0,
        impedance: Any = None,
        gains: Any = None,
        orientation_reference: Any = None,
    ) -> None:
        from vfix.control.admittance import AdmittanceController

        self.robot = check_robot(robot)
        self.constraint = constraint
        self.kind = constraint_kind(constraint)
        self.stiffness = as_nonnegative(stiffness, "stiffness")
        self.damping = as_nonnegative(damping, "damping")
        self.margin = as_nonnegative(margin, "margin")
        if self.kind == "region":
            self._tracker: Any = RegionTracker(constraint, max(self.margin, 1e-12))
        else:
            if self.margin != 0.0:
                raise ConfigurationError(
                    f"margin is for forbidden regions; a guidance fixture got margin={margin!r}",
                    name="margin",
                    value=margin,
                )
            self._tracker = ManifoldTracker(constraint)
        if orientation_reference is None and self.kind != "region":
            ori = getattr(constraint, "orientation", None)
            if ori is not None and getattr(ori, "is_constant", False):
                orientation_reference = ori.jet(np.zeros(self._tracker.k)).euler_zyx
        self._held = _HeldRobot(robot)
        self.admittance = AdmittanceController(
            self._held,
            dt=dt,
            impedance=impedance,
            gains=gains,
            orientation="hard",
            orientation_reference=orientation_reference,
        )
        self.dt = self.admittance.dt
        self.mode_names: tuple[str, ...] = (self.name,)
        self._force = np.zeros(3)
        self._distance = float("nan")
        self._engaged = 0
        self._wrench = np.zeros(6)

    def fixture_force(self, p: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Virtual fixture force f_vf (3,) [N] at TCP position ``p`` [m], velocity ``v`` [m/s]
        and time ``t`` [s] (moving patches).

        Guidance: −k_vf r − d_vf NᵀN v. Forbidden region: Σ_i [k_vf (δ − d_i) − d_vf n_iᵀ(v −
        ḋ_i)] n_i over the nearby patches with d_i < δ. Updates the projection warm start.
        """
        k, c = self.stiffness, self.damping
        if self.kind == "region":
            f = np.zeros(3)
            self._engaged = 0
            dmin = float("inf")
            for patch in self._tracker.update(p, t):
                dmin = min(dmin, patch.distance)
                if patch.distance < self.margin:
                    n = patch.normal
                    f += (
                        k * (self.margin - patch.distance) - c * float(n @ (v - patch.velocity))
                    ) * n
                    self._engaged += 1
            self._distance = dmin
            return f
        prox = self._tracker.update(p)
        N = prox.normals
        r = prox.r
        self._distance = math.sqrt(float(r.dot(r)))  # ‖r‖ (np.linalg.norm's formula)
        self._engaged = 1
        return -k * prox.r - c * (N.T @ (N @ v))

    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
        """Reset the admittance (x^p = p, ẋ^p = ṗ) and cold-start the projections."""
        q = as_vector(q, "q", 6)
        dq = as_vector(dq, "dq", 6)
        self._tracker.reset()
        rs = self.robot.compute(q, dq)
        self._held.hold(rs)
        self.admittance.reset(q, dq, t)
        self._force[:] = 0.0
        self._wrench[:] = 0.0

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One sample: q̇_ref (6,) [rad/s] from the operator wrench [f; m] (world, about TCP)."""
        wrench = step_wrench("ProximitySpringFixture", None, wrench)
        rs = self.robot.compute(q, dq)
        self._force = self.fixture_force(rs.p, rs.J[:3] @ dq, t)
        w = self._wrench
        w[:3] = wrench[:3] + self._force
        w[3:] = wrench[3:]
        self._held.hold(rs)
        # q, q̇ and t passed this step's contract check, w is float64 (6,): the admittance's
        # own step without repeating the check
        return self.admittance.step_unchecked(q, dq, w, t)

    def telemetry(self) -> dict[str, Any]:
        """The admittance's telemetry (``force`` is f_op + f_vf) plus ``fixture_force`` (3,)
        [N], ``distance`` [m] (guidance: ‖r‖; region: min d_i of the nearby patches, +inf if
        none) and ``engaged`` (number of engaged springs)."""
        out = self.admittance.telemetry()
        out["fixture_force"] = self._force.copy()
        out["distance"] = self._distance
        out["engaged"] = int(self._engaged)
        return out

    def __repr__(self) -> str:
        return (
            f"ProximitySpringFixture({self.constraint!r}, stiffness={self.stiffness}, "
            f"damping={self.damping})"
        )
