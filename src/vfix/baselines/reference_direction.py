"""Reference-direction fixture (paper Sec. I, method (v); Castillo-Cruces & Wahrburg).

The operator's force, passed through a Cartesian admittance, is projected onto the tangent of
the guidance manifold and used as the Cartesian velocity reference of the velocity-servoed
robot; a proportional term makes the manifold attractive:

    v_adm = f_filt / d,           τ ḟ_filt + f_filt = f_op,   τ = m / d     (admittance gain)
    v_ref = (I − (1 − α) Nᵀ N) v_adm − a_ξ Nᵀ ξ,   ξ = N (p − σ_t(θ*))
    ω_ref = a_r log(R_d Rᵀ),      R_d = R(σ_r(θ*))
    q̇_ref = J_g⁻¹ [v_ref; ω_ref]

with N the unit normals of the manifold at the closest point θ* (rows; path: e_⊥, e_⋔ — the
tangent line; surface: e_⊥ — the tangent plane). ``normal_fraction`` α = 0 is the hard
variant (only tangential motion from the force), 0 < α <= 1 the soft one (a fraction of the
normal force passes through as normal velocity, against the proportional pull a_ξ ξ).

What it can express: static guidance on a path or a surface, hard (α = 0) or soft (α > 0),
with a velocity-servoed (kinematic) robot and a force sensor. What it cannot: the stiffness
of the soft variant is not a spring but the ratio α/(d a_ξ) [m/N] (no impedance shaping, no
nonlinear spring); no dynamic fixtures Δσ(t); no forbidden regions (there is no "free side");
the pull-back is proportional to the distance, so the tool reaches the manifold only
exponentially and a constant normal push leaves a deviation of α f_⊥ / (d a_ξ); the velocity
direction is a kinematic projection, so at a curved manifold the tool leaves it at second order
between samples (the a_ξ term corrects it afterwards); the orientation is held (no compliant
orientation); stability can be argued only on the manifold.
"""

from __future__ import annotations

import logging
from typing import Any, ClassVar

import numpy as np

from vfix._validate import as_finite_float, as_positive, as_vector
from vfix.baselines._common import (
    ForceAdmittance,
    ManifoldProximity,
    ManifoldTracker,
    OrientationTarget,
    check_robot,
    nb_orientation_rate,
    nb_tangent_velocity,
    nb_twist_solve,
    step_wrench,
)
from vfix.control.contract import ControllerBase
from vfix.control.gains import KinematicGains
from vfix.errors import ConfigurationError, SingularityError

__all__ = ["ReferenceDirectionFixture"]

logger = logging.getLogger(__name__)


class ReferenceDirectionFixture(ControllerBase):
    """Reference-direction guidance fixture (method (v) of Sec. I), velocity command.

    Args:
        robot: :class:`vfix.robot.Robot` (6 DOF).
        manifold: guidance path (vfix.geometry Curve) or surface (Surface).
        dt: sample time [s] (default 1 ms).
        gains: :class:`~vfix.control.KinematicGains`: ``a_xi`` is the proportional gain towards
            the manifold [1/s], ``a_r`` the orientation gain [1/s]; ``a_eta`` is not used
            (there is no tangential position loop). Default Table VI (a_ξ = 15, a_r = 12).
        mass: admittance mass m >= 0 [kg] (default 3, Table IV m_∥; 0: pure gain 1/d).
        damping: admittance damping d > 0 [N s/m] (default 90, Table IV d_∥).
        normal_fraction: α in [0, 1], the fraction of the normal force that passes (0: hard).
        orientation_reference: R_d as ZYX angles (3,) [rad]; None: σ_r(θ*) of the manifold, or
            the orientation measured at :meth:`reset` if the manifold has none.

    Attributes:
        command_mode: ``"velocity"``.
        mode_names: ``("reference_direction",)``.
    """

    command_mode: ClassVar[str] = "velocity"
    name: ClassVar[str] = "reference_direction"

    def __init__(
        self,
        robot: Any,
        manifold: Any,
        *,
        dt: float = 1e-3,
        gains: KinematicGains | None = None,
        mass: float = 3.0,
        damping: float = 90.0,
        normal_fraction: float = 0.0,
        orientation_reference: Any = None,
    ) -> None:
        self.robot = check_robot(robot)
        self.tracker = ManifoldTracker(manifold)
        self.manifold = manifold
        self.k = self.tracker.k
        self.dt = as_positive(dt, "dt")
        self.gains = KinematicGains.paper_table6() if gains is None else gains
        if not isinstance(self.gains, KinematicGains):
            raise ConfigurationError(
                f"gains must be a KinematicGains (a_xi, a_r used), got {gains!r}",
                name="gains",
                value=gains,
            )
        self.admittance = ForceAdmittance(mass, damping, self.dt)
        alpha = as_finite_float(normal_fraction, "normal_fraction")
        if not 0.0 <= alpha <= 1.0:
            raise ConfigurationError(
                f"normal_fraction must be in [0, 1], got {normal_fraction!r}",
                name="normal_fraction",
                value=normal_fraction,
            )
        self.normal_fraction = alpha
        fixed = (
            None
            if orientation_reference is None
            else as_vector(orientation_reference, "orientation_reference", 3)
        )
        self.orientation_target = OrientationTarget(fixed, manifold)
        self.mode_names: tuple[str, ...] = (self.name,)
        self._prox: ManifoldProximity | None = None
        self._twist = np.zeros(6)
        self._cmd = np.zeros(6)
        self._is_reset = False

    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
        """Cold-start the projection, start the admittance at rest, latch R_d if needed."""
        q = as_vector(q, "q", 6)
        dq = as_vector(dq, "dq", 6)
        rs = self.robot.compute(q, dq)
        self.tracker.reset()
        self._prox = self.tracker.update(rs.p)
        self.admittance.reset()
        self.orientation_target.reset(rs.R)
        self._twist[:] = 0.0
        self._cmd[:] = 0.0
        self._is_reset = True

    def velocity_reference(self, prox: ManifoldProximity, v_adm: np.ndarray) -> np.ndarray:
        """v_ref (3,) [m/s] = (I − (1 − α) NᵀN) v_adm − a_ξ Nᵀ ξ for one sample."""
        out = np.empty(3)
        nb_tangent_velocity(
            np.asarray(v_adm, dtype=np.float64),
            prox.normals,
            prox.xi,
            self.normal_fraction,
            self.gains.a_xi,
            out,
        )
        return out

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One sample: q̇_ref (6,) [rad/s] from the operator wrench [f; m] (world, about TCP)."""
        wrench = step_wrench("ReferenceDirectionFixture", self._is_reset, wrench)
        rs = self.robot.compute(q, dq)
        prox = self.tracker.update(rs.p)
        self._prox = prox
        v_adm = self.admittance.step(wrench[:3])
        tw = self._twist
        nb_tangent_velocity(v_adm, prox.normals, prox.xi, self.normal_fraction, self.gains.a_xi, tw)
        R_d = self.orientation_target.matrix(prox.theta)
        nb_orientation_rate(rs.R, R_d, self.gains.a_r, tw, 3)
        if not nb_twist_solve(rs.J, tw, self._cmd):
            raise SingularityError(
                f"reference-direction fixture: J_g is singular at q = {np.asarray(q).tolist()}",
                value=np.asarray(q).tolist(),
            )
        return self._cmd.copy()

    def telemetry(self) -> dict[str, Any]:
        """``mode`` (0), ``v_ref``/``omega_ref`` (3,) [m/s, rad/s], ``xi`` (3 − k,) [m],
        ``distance`` [m] (‖p − σ_t(θ*)‖), ``point`` (3,), ``feasible``, ``command`` (6,)."""
        prox = self._prox
        out: dict[str, Any] = {
            "mode": 0,
            "v_ref": self._twist[:3].copy(),
            "omega_ref": self._twist[3:].copy(),
            "command": self._cmd.copy(),
        }
        if prox is not None:
            out.update(
                xi=prox.xi.copy(),
                distance=float(np.linalg.norm(prox.r)),
                point=prox.point.copy(),
                feasible=bool(prox.feasible),
            )
        return out

    def __repr__(self) -> str:
        return (
            f"ReferenceDirectionFixture({self.manifold!r}, a_xi={self.gains.a_xi}, "
            f"normal_fraction={self.normal_fraction})"
        )
