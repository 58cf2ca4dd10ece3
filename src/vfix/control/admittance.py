"""Cartesian admittance control (position-based impedance) for free motion (Sec. V-D).

Used inside forbidden-region fixtures while no boundary is active. The reference pose follows

    M ẍ^p + D ẋ^p + K (x^p − x^d) = f_op                  (translation, per world axis)
    m_r φ̈_pd + d_r φ̇_pd + k_r φ_pd = Tᵀ(φ_pd) R_dᵀ m_op     (rotation, (25), R_p = R_d R(φ_pd))

(M, D, K the tangential parameters m_∥, d_∥, k_∥ of Table IV, isotropic) and an ideal velocity
loop tracks it with

    q̇_ref = J_g⁻¹ [ẋ^p − a_t (p − x^p); ω_p − B_p(φ_ep) a_r φ_ep]     ((32) for the rotation).

The reference integration (explicit Euler) and its ordering are those of
:mod:`vfix.control.controller`; in fact the same kernel runs, with the identity as manifold map
(E = I, Ĵ = J_g, "η" = p).
"""

from __future__ import annotations

import logging
from typing import Any, ClassVar

import numpy as np

from vfix._validate import as_positive, as_vector
from vfix.control.controller import (
    P_A1,
    P_D,
    P_HARD,
    P_K,
    P_M,
    S_VP,
    S_XD,
    S_XP,
    STATUS_BAD_WRENCH,
    STATUS_OK,
    TEL_AP,
    TEL_CMD,
    TEL_FORCE,
    TEL_OMEGA_D,
    TEL_PHI_ED,
    TEL_PHI_EP,
    TEL_SIZE,
    TEL_V,
    TEL_VP,
    TEL_XD,
    TEL_XP,
    OrientationMode,
    ReferenceState,
    nb_law_step,
    nb_T_inv,
)
from vfix.control.gains import AdmittanceGains, Impedance
from vfix.errors import ConfigurationError, SingularityError
from vfix.geometry.rotations import euler_zyx_from_matrix, matrix_from_euler_zyx

__all__ = ["AdmittanceController"]

logger = logging.getLogger(__name__)

_EYE3 = np.eye(3)
_EMPTY = np.zeros(0)
_ZERO6 = np.zeros(6)


class AdmittanceController:
    """Kinematic Cartesian admittance controller (velocity command).

    Args:
        robot: :class:`vfix.robot.Robot` (6 DOF).
        dt: sample time [s] (default 1 ms).
        impedance: :class:`Impedance`; ``tangential`` gives M, D, K of all three translational
            axes, ``rotational`` the rotational impedance (default Table IV).
        gains: :class:`AdmittanceGains` (default a_t = 5, a_r = 12 s⁻¹).
        orientation: ``"soft"`` (default: compliant about R_d, (25)) or ``"hard"`` (hold R_d).
        orientation_reference: R_d as ZYX angles (3,) [rad], or None: the orientation measured
            at :meth:`reset`.

    Attributes:
        command_mode: ``"velocity"``.
        state: :class:`ReferenceState` with k = 3: ``eta_ref`` = x^p [m], ``eta_dot_ref`` = ẋ^p,
            ``eta_desired`` = x^d (the spring anchor), ``phi_pd``/``phi_pd_dot``.
    """

    command_mode: ClassVar[str] = "velocity"
    name: ClassVar[str] = "admittance"

    def __init__(
        self,
        robot: Any,
        *,
        dt: float = 1e-3,
        impedance: Impedance | None = None,
        gains: AdmittanceGains | None = None,
        orientation: OrientationMode = "soft",
        orientation_reference: Any = None,
    ) -> None:
        self.robot = robot
        self.dt = as_positive(dt, "dt")
        self.impedance = Impedance.paper() if impedance is None else impedance
        if not isinstance(self.impedance, Impedance):
            raise ConfigurationError(
                f"impedance must be an Impedance, got {impedance!r}", name="impedance"
            )
        self.gains = AdmittanceGains.paper() if gains is None else gains
        if not isinstance(self.gains, AdmittanceGains):
            raise ConfigurationError(
                f"gains must be an AdmittanceGains, got {gains!r}", name="gains", value=gains
            )
        if orientation not in ("hard", "soft"):
            raise ConfigurationError(
                f"orientation must be 'hard' or 'soft', got {orientation!r}",
                name="orientation",
                value=orientation,
            )
        self.orientation = orientation
        self._fixed_sigma = (
            None
            if orientation_reference is None
            else as_vector(orientation_reference, "orientation_reference", 3)
        )
        self.mode_names: tuple[str, ...] = (self.name,)
        self.state = ReferenceState(3)
        tr, rot = self.impedance.tangential, self.impedance.rotational
        if tr.nonlinear or rot.nonlinear:
            raise ConfigurationError(
                "the admittance controller needs constant stiffnesses (got a callable k)",
                name="impedance",
                value=self.impedance,
            )
        P = np.zeros((7, 6))
        P[P_M, :3], P[P_D, :3], P[P_K, :3] = tr.m, tr.d, tr.stiffness(0.0)
        P[P_M, 3:], P[P_D, 3:], P[P_K, 3:] = rot.m, rot.d, rot.stiffness(0.0)
        P[P_A1, :3] = self.gains.a_t
        P[P_A1, 3:] = self.gains.a_r
        P[P_HARD, 3:] = 1.0 if orientation == "hard" else 0.0
        self._P = P
        self._ori = np.zeros((5, 3))  # kernel layout: σ_r, S_r (zero), c_r (zero)
        self._sigma = self._ori[0]
        self._tel = np.zeros(TEL_SIZE)
        self._cmd = self._tel[TEL_CMD : TEL_CMD + 6]
        self._rs: Any = None
        self._is_reset = False

    def reset(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        t: float = 0.0,
        *,
        x_desired: Any = None,
        velocity: Any = None,
    ) -> None:
        """Start from the measured pose: x^p = p, ẋ^p = ṗ (or ``velocity``), x^d = p (or
        ``x_desired`` [m]); R_d = the measured orientation unless fixed; soft orientation starts
        at φ_pd = ZYX(R_dᵀ R_e) with the measured rate (no jump)."""
        q = as_vector(q, "q", 6)
        dq = as_vector(dq, "dq", 6)
        rs = self.robot.compute(q, dq)
        self._rs = rs
        ydot = rs.J @ dq
        S = self.state.buffer
        S[:] = 0.0
        S[S_XP, :3] = rs.p
        S[S_VP, :3] = ydot[:3] if velocity is None else as_vector(velocity, "velocity", 3)
        S[S_XD, :3] = rs.p if x_desired is None else as_vector(x_desired, "x_desired", 3)
        if self._fixed_sigma is None:
            self._sigma[:] = euler_zyx_from_matrix(rs.R)
        else:
            self._sigma[:] = self._fixed_sigma
        if self.orientation == "soft":
            R_d = matrix_from_euler_zyx(self._sigma)
            phi = euler_zyx_from_matrix(R_d.T @ rs.R)
            Ti = np.empty((3, 3))
            if not nb_T_inv(phi, Ti):
                raise SingularityError(
                    f"relative orientation to the reference has ZYX theta = {float(phi[1])!r} rad",
                    value=float(phi[1]),
                )
            S[S_XP, 3:] = phi
            S[S_VP, 3:] = Ti @ (R_d.T @ ydot[3:])
        self._tel[:] = 0.0
        self._is_reset = True

    def set_desired_position(self, x_desired: Any) -> None:
        """Move the spring anchor x^d (3,) [m]."""
        self.state.buffer[S_XD, :3] = as_vector(x_desired, "x_desired", 3)

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One sample: q̇_ref (6,) [rad/s] from the operator wrench [f; m] (world, about TCP)."""
        if not self._is_reset:
            raise ConfigurationError(
                "AdmittanceController.step called before reset(q, dq, t)", name="reset"
            )
        rs = self.robot.compute(q, dq)
        self._rs = rs
        wrench = np.asarray(wrench, dtype=np.float64)
        if wrench.shape != (6,):
            raise ConfigurationError(
                f"wrench must have shape (6,) [f; m], got shape {wrench.shape}",
                name="wrench",
                value=wrench,
            )
        J = rs.J
        status = nb_law_step(
            False,
            False,
            J,
            _ZERO6,
            J,
            rs.D,
            rs.n,
            rs.p,
            _EMPTY,
            rs.euler_zyx,
            J @ dq,
            _EYE3,
            rs.R,
            self._ori,
            wrench,
            self._P,
            self.state.buffer,
            self.dt,
            self._tel,
        )
        if status == STATUS_BAD_WRENCH:
            raise ConfigurationError(
                f"wrench must be finite, got {wrench.tolist()}", name="wrench", value=wrench
            )
        if status != STATUS_OK:
            raise SingularityError(
                "admittance control: the geometric Jacobian J_g is singular at "
                f"q = {np.asarray(q).tolist()}",
                value=np.asarray(q).tolist(),
            )
        return self._cmd.copy()

    def telemetry(self) -> dict[str, Any]:
        """Signals of the last sample (copies): ``mode`` (0), ``p``, ``p_ref``, ``p_dot_ref``,
        ``p_ddot_ref``, ``p_desired`` (3,) [m...], ``force`` (3,) [N], ``mu`` (3,) [N m],
        ``phi_ed``/``phi_pd``/``phi_pd_dot``/``phi_ep`` (3,) [rad], ``v`` (6,), ``command`` (6,),
        ``feasible`` (always True)."""
        tel = self._tel.copy()
        rs = self._rs
        return {
            "mode": 0,
            "p": None if rs is None else np.array(rs.p),
            "p_ref": tel[TEL_XP : TEL_XP + 3],
            "p_dot_ref": tel[TEL_VP : TEL_VP + 3],
            "p_ddot_ref": tel[TEL_AP : TEL_AP + 3],
            "p_desired": tel[TEL_XD : TEL_XD + 3],
            "force": tel[TEL_FORCE : TEL_FORCE + 3],
            "mu": tel[TEL_FORCE + 3 : TEL_FORCE + 6],
            "phi_pd": tel[TEL_XP + 3 : TEL_XP + 6],
            "phi_pd_dot": tel[TEL_VP + 3 : TEL_VP + 6],
            "phi_ed": tel[TEL_PHI_ED : TEL_PHI_ED + 3],
            "phi_ep": tel[TEL_PHI_EP : TEL_PHI_EP + 3],
            "omega_d": tel[TEL_OMEGA_D : TEL_OMEGA_D + 3],
            "v": tel[TEL_V : TEL_V + 6],
            "command": self._cmd.copy(),
            "feasible": True,
        }
