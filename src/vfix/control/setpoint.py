"""Kinematic set-point stabilization of the TCP at a point (vertex state of Fig. 3, Sec. III-A).

Where three surfaces of a forbidden region meet in a vertex p_v, no tangential motion is left:
the paper adds "set-point stabilization" as a control state. With an ideal velocity loop
(q̇ = q̇_ref, (3)) and the geometric Jacobian J_g (48), the law is

    q̇_ref = J_g⁻¹ [ṗ_v − a_ξ (p − p_v);  ω_p − B_p(φ_ep) a_r φ_ep]            (32)

so that the position error obeys ė + a_ξ e = 0 and the orientation error (33)
φ̇_ep + a_r φ_ep = 0 (R_p = R_d for a hard orientation, or the compliant frame of the
impedance (25) for a soft one). ṗ_v is the velocity of a moving set point (zero for a static
vertex; the moving forbidden regions of :mod:`vfix.fixtures.region` use it).

Implementation: one small numba kernel per sample (position law, φ_ep = ZYX(R_pᵀR_e), T(φ_ep)
of (47), an LU solve of J_g); a soft orientation integrates the impedance (25) with
:class:`vfix.control.orientation.CompliantOrientation` (explicit Euler).
"""

from __future__ import annotations

import logging
import math
from typing import Any, ClassVar

import numpy as np
from numba import njit

from vfix._validate import as_positive, as_vector
from vfix.control.contract import ControllerBase
from vfix.control.controller import _choice
from vfix.control.gains import Impedance, KinematicGains
from vfix.control.orientation import CompliantOrientation
from vfix.control.redundancy import (
    NullSpace,
    nb_posture_velocity,
    nb_resolve_velocity,
    null_space_dtype,
    robot_null_space_record,
)
from vfix.control.square_arm import TASK_DOF, require_arm
from vfix.errors import ConfigurationError, SingularityError
from vfix.geometry.primitives import nb_solve, t_euler, t_mat, t_mtm, t_mv, t_scale, t_T
from vfix.geometry.rotations import (
    euler_rate_matrix_zyx,
    euler_zyx_from_matrix,
    matrix_from_euler_zyx,
)

__all__ = ["SetpointController"]

logger = logging.getLogger(__name__)


@njit(cache=True)
def _setpoint_kernel(
    J: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    p: np.ndarray,
    R_e: np.ndarray,
    p_v: np.ndarray,
    v_v: np.ndarray,
    R_p: np.ndarray,
    omega_p: np.ndarray,
    a_xi: float,
    a_r: float,
    ns: Any,
    out: np.ndarray,
) -> bool:
    """(32): out[0:n] = q̇_ref, out[n:n+3] = φ_ep, out[n+3:n+6] = ṗ = J q̇ (translational);
    False if J is singular. The rotations, T(φ_ep) of (47) and the LU solve are
    :mod:`vfix.geometry.primitives`; for n > 6 (``ns.active``, the null-space record of
    :mod:`vfix.control.redundancy`) q̇_ref = J⁺ v + (I − J⁺J) q̇0 with the posture velocity
    q̇0 (:func:`~vfix.control.redundancy.nb_posture_velocity`,
    :func:`~vfix.control.redundancy.nb_resolve_velocity`, the velocity laws' resolution with
    W = B_n)."""
    n = q.shape[0]
    Rp = t_mat(R_p)
    phi = t_euler(t_mtm(Rp, t_mat(R_e)))  # φ_ep = ZYX(R_pᵀ R_e)
    w = t_mv(Rp, t_mv(t_T(phi), t_scale(a_r, phi)))  # R_p T(φ_ep) a_r φ_ep
    v = np.empty(6)
    for i in range(3):
        v[i] = v_v[i] - a_xi * (p[i] - p_v[i])
        v[3 + i] = omega_p[i] - w[i]
    if ns.active != 0.0:
        dq0 = np.empty(n)
        nb_posture_velocity(ns, q, dq0)
        if not nb_resolve_velocity(ns, J, v, dq0, out[:n]):
            return False
    elif not nb_solve(J, v, out[:6]):
        return False
    for i in range(3):
        out[n + i] = phi[i]
        s = 0.0
        for j in range(n):
            s += J[i, j] * dq[j]
        out[n + 3 + i] = s
    return True


class SetpointController(ControllerBase):
    """Kinematic set-point controller (velocity command), law (32) with a position set point.

    Args:
        robot: :class:`vfix.robot.Robot` (n >= 6 joints; ``compute(q, dq) -> RobotState``).
        point: set point p_v (3,) [m] in the world frame, or None: hold the TCP position
            measured at :meth:`reset`.
        dt: sample time [s] (> 0; integration of a soft orientation's impedance).
        gains: :class:`KinematicGains`; ``a_xi`` [1/s] is the position gain, ``a_r`` [1/s] the
            orientation gain (default Table VII: a_ξ = 5, a_r = 12 s⁻¹).
        impedance: :class:`Impedance`; only ``rotational`` is used (soft orientation (25)).
        orientation: ``"hard"`` (default: R_p = R_d) or ``"soft"`` (compliant about R_d).
        orientation_reference: R_d as ZYX angles (3,) [rad], or None: the orientation measured
            at :meth:`reset`.
        null_space: the null-space behaviour of a redundant arm (n > 6):
            :class:`~vfix.control.redundancy.NullSpace` (None: its defaults; the rest posture
            None is q at :meth:`reset`); refused for n = 6 (no null space).

    Attributes:
        command_mode: ``"velocity"``.
    """

    command_mode: ClassVar[str] = "velocity"
    name: ClassVar[str] = "setpoint"

    def __init__(
        self,
        robot: Any,
        point: Any = None,
        *,
        dt: float = 1e-3,
        gains: KinematicGains | None = None,
        impedance: Impedance | None = None,
        orientation: str = "hard",
        orientation_reference: Any = None,
        null_space: NullSpace | None = None,
    ) -> None:
        self.nq = nq = require_arm(robot, type(self).__name__)
        self.robot = robot
        if null_space is not None and not isinstance(null_space, NullSpace):
            raise ConfigurationError(
                f"null_space must be a vfix.control.NullSpace or None, got {null_space!r}",
                name="null_space",
                value=null_space,
            )
        if nq == TASK_DOF and null_space is not None:
            raise ConfigurationError(
                "SetpointController: null_space given for a 6-joint robot, which has no null "
                "space (J_g (6, 6) is square): leave null_space out (None)",
                name="null_space",
                value=null_space,
            )
        self.null_space = None
        self._ns = np.zeros(1, dtype=null_space_dtype(nq))  # n = 6: not active, not read
        if nq > TASK_DOF:  # filled again at reset (rest posture None: that q)
            self.null_space = NullSpace() if null_space is None else null_space
            robot_null_space_record(self.null_space, robot, np.zeros(nq), self._ns)
        self.dt = as_positive(dt, "dt")
        self.gains = KinematicGains.paper_table7() if gains is None else gains
        if not isinstance(self.gains, KinematicGains):
            raise ConfigurationError(
                f"gains must be a KinematicGains, got {gains!r}", name="gains", value=gains
            )
        self.impedance = Impedance.paper() if impedance is None else impedance
        if not isinstance(self.impedance, Impedance):
            raise ConfigurationError(
                f"impedance must be an Impedance, got {impedance!r}", name="impedance"
            )
        self.orientation = _choice(orientation, "orientation", ("hard", "soft"))
        self._fixed_sigma = (
            None
            if orientation_reference is None
            else as_vector(orientation_reference, "orientation_reference", 3)
        )
        self._point = None if point is None else as_vector(point, "point", 3)
        self._velocity = np.zeros(3)
        self.mode_names: tuple[str, ...] = (self.name,)
        self._compliant = CompliantOrientation(self.impedance.rotational, self.dt)
        self._R_d = np.eye(3)
        self._R_p = np.eye(3)
        self._omega_p = np.zeros(3)
        self._out = np.zeros(nq + 6)
        self._p = np.full(3, np.nan)
        self._p_used = np.full(3, np.nan)
        self._v_used = np.zeros(3)
        self._phi_pd = np.zeros(3)
        self._is_reset = False

    # ------------------------------------------------------------------ set point
    @property
    def point(self) -> np.ndarray | None:
        """The set point p_v (3,) [m] (None before :meth:`reset` if not given)."""
        return None if self._point is None else self._point.copy()

    def set_point(self, point: Any, velocity: Any = None) -> None:
        """Move the set point: p_v (3,) [m] and its velocity ṗ_v (3,) [m/s] (default 0)."""
        self._point = as_vector(point, "point", 3)
        self._velocity = np.zeros(3) if velocity is None else as_vector(velocity, "velocity", 3)

    # ------------------------------------------------------------------ protocol
    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0, *, point: Any = None) -> None:
        """Initialise from the measured state.

        Args:
            q: joint positions (n,) [rad].
            dq: joint velocities (n,) [rad/s].
            t: time [s].
            point: new set point (3,) [m]; None keeps the configured one, or holds the
                measured TCP position if none is configured.

        Raises:
            SingularityError: a soft orientation starting at a relative ZYX ϑ of ±90°.
        """
        q = as_vector(q, "q", self.nq)
        dq = as_vector(dq, "dq", self.nq)
        rs = self.robot.compute(q, dq)
        if self.nq > TASK_DOF:  # the posture (rest posture None: this q)
            robot_null_space_record(self.null_space, self.robot, q, self._ns)
        if point is not None:
            self._point = as_vector(point, "point", 3)
        if self._point is None:
            self._point = np.array(rs.p, dtype=np.float64)
        sigma = euler_zyx_from_matrix(rs.R) if self._fixed_sigma is None else self._fixed_sigma
        self._R_d = matrix_from_euler_zyx(sigma)
        self._compliant.reset()
        if self.orientation == "soft":
            phi = euler_zyx_from_matrix(self._R_d.T @ rs.R)
            if abs(math.cos(float(phi[1]))) < 1e-6:
                raise SingularityError(
                    f"relative orientation to the reference has ZYX theta = {phi[1]!r} rad; "
                    "the compliant orientation (25) needs |theta_pd| < pi/2",
                    value=float(phi[1]),
                )
            self._compliant.reset(phi)
        self._p[:] = rs.p
        self._out[:] = 0.0
        self._is_reset = True

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One sample of (32): q̇_ref (n,) [rad/s] (n > 6: with the null-space posture).

        Args:
            q: joint positions (n,) [rad].
            dq: joint velocities (n,) [rad/s].
            wrench: operator wrench [f (3,) N; m (3,) N m], world axes about the TCP (used by
                a soft orientation only).
            t: time [s] (unused; a moving set point is given through :meth:`set_point`).

        Raises:
            ConfigurationError: called before :meth:`reset`, or a wrench of wrong shape.
            SingularityError: J_g is singular.
        """
        if not self._is_reset:
            raise ConfigurationError(
                "SetpointController.step called before reset(q, dq, t)", name="reset"
            )
        rs = self.robot.compute(q, dq)
        if self.orientation == "soft":
            w = np.asarray(wrench, dtype=np.float64)
            if w.shape != (6,):
                raise ConfigurationError(
                    f"wrench must have shape (6,) [f; m], got shape {w.shape}",
                    name="wrench",
                    value=wrench,
                )
            phi, phi_dot, _ = self._compliant.step(self._R_d, w[3:])
            R_rel = matrix_from_euler_zyx(phi)
            self._R_p = self._R_d @ R_rel
            self._omega_p = self._R_d @ (euler_rate_matrix_zyx(phi) @ phi_dot)
            self._phi_pd = phi
        else:
            self._R_p = self._R_d
        ok = _setpoint_kernel(
            rs.J,
            np.ascontiguousarray(q, dtype=np.float64),
            np.ascontiguousarray(dq, dtype=np.float64),
            rs.p,
            rs.R,
            self._point,
            self._velocity,
            self._R_p,
            self._omega_p,
            self.gains.a_xi,
            self.gains.a_r,
            self._ns[0],
            self._out,
        )
        if not ok:
            raise SingularityError(
                "set-point control: the geometric Jacobian J_g is singular at "
                f"q = {np.asarray(q).tolist()}",
                value=np.asarray(q).tolist(),
            )
        self._p = rs.p
        self._p_used = self._point
        self._v_used = self._velocity
        return self._out[: self.nq].copy()

    def telemetry(self) -> dict[str, Any]:
        """Signals of the last sample (copies): ``mode`` (0), ``p`` (3,) [m], ``p_ref`` (3,)
        the set point used [m], ``p_dot_ref`` (3,) [m/s], ``error`` (3,) p − p_v [m],
        ``phi_ep`` (3,) [rad], ``phi_pd`` (3,) [rad], ``command`` (n,) [rad/s]; for n > 6, as
        the manifold laws, the null space's ``posture_error`` (1,) ‖q_r − q‖ [rad] and
        ``null_task`` (n,) the posture velocity q̇0 before projection [rad/s]
        (docs/redundancy.md)."""
        out = {
            "mode": 0,
            "p": np.array(self._p, dtype=float),
            "p_ref": np.array(self._p_used, dtype=float),
            "p_dot_ref": np.array(self._v_used, dtype=float),
            "error": np.asarray(self._p, dtype=float) - np.asarray(self._p_used, dtype=float),
            "phi_ep": self._out[self.nq : self.nq + 3].copy(),
            "phi_pd": np.array(self._phi_pd, dtype=float),
            "command": self._out[: self.nq].copy(),
        }
        if self.null_space is not None:
            ns = self._ns[0]
            out["posture_error"] = np.array([ns["e_norm"]], dtype=float)
            out["null_task"] = np.array(ns["x0"], dtype=float)
        return out
