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

Hot path. A kinematic law needs only p, R and J_g: with a :class:`vfix.robot.Robot` one sample
is one compiled kernel (the robot's forward kinematics, wrench, law) on one persistent
workspace (``A_*`` layout) that also holds the state, the parameters and the telemetry. Other
robots (proxies) go through ``robot.compute``.
"""

from __future__ import annotations

import logging
from typing import Any, ClassVar

import numpy as np
from numba import njit

from vfix._validate import as_positive, as_vector
from vfix.control.contract import ControllerBase
from vfix.control.controller import OrientationMode, ReferenceState
from vfix.control.gains import AdmittanceGains, Impedance
from vfix.control.law_kernels import nb_law_step
from vfix.control.telemetry import (
    fill_telemetry_row,
    nb_gather,
    telemetry_spec_of,
    workspace_index_table,
)
from vfix.control.workspace import (
    E_SIZE,
    F_BAD_INPUT,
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
)
from vfix.errors import ConfigurationError, SingularityError
from vfix.geometry.primitives import nb_sensor_wrench, nb_T_inv
from vfix.geometry.rotations import euler_zyx_from_matrix, matrix_from_euler_zyx
from vfix.robot.robot import (
    OUT_EULER,
    OUT_J,
    OUT_JDQ,
    OUT_N,
    OUT_P,
    OUT_R,
    OUT_SIZE,
    OUT_YDOT,
    RobotState,
    _chain_kinematics_into,
)

__all__ = ["AdmittanceController"]

logger = logging.getLogger(__name__)

_F64 = np.dtype(np.float64)
_SHAPE6 = (6,)

# One float64 workspace per admittance controller (the kernel reads everything from it):
A_P = 0  # (7, 6) law parameters (P_* rows)
A_S = A_P + 42  # (6, 6) reference state (ReferenceState.buffer)
A_TEL = A_S + 36  # (TEL_SIZE) telemetry, the command at TEL_CMD
A_ORI = A_TEL + TEL_SIZE  # (5, 3) orientation reference: σ_r = R_d's ZYX angles, S_r = c_r = 0
A_ROBOT = A_ORI + 15  # robot block, vfix.robot.robot.OUT_* layout (OUT_SIZE)
A_WRENCH = A_ROBOT + OUT_SIZE  # (6) the wrench [f; m] (world axes, about the TCP) last used
A_SENSOR = A_WRENCH + 6  # (12) sensor pose in TCP coordinates: R_ts (9, row-major), p_ts (3)
A_EYE = A_SENSOR + 12  # (3, 3) identity: the manifold map E of free motion
A_ZERO6 = A_EYE + 9  # (6) zeros: J̇̂q̇ (not used by the kinematic law)
A_DT = A_ZERO6 + 6  # sample time [s]
A_ZERO = A_DT + 1  # constant 0.0 (telemetry gather)
A_ONE = A_ZERO + 1  # constant 1.0 (telemetry gather)
A_END = A_ONE + 1  # (E_SIZE) zeros: nb_law_step's domain-end block, off (END_* mode 0)
A_SIZE = A_END + E_SIZE


@njit(cache=True)
def nb_admittance_law(ws: np.ndarray, w: np.ndarray, sensor: bool) -> int:
    """The wrench (``sensor``: converted from sensor axes) and one sample of the law on the
    workspace (``A_*`` layout, robot block filled). Returns a STATUS_* code."""
    rb = ws[A_ROBOT : A_ROBOT + OUT_SIZE]
    R = rb[OUT_R : OUT_R + 9].reshape((3, 3))
    wo = ws[A_WRENCH : A_WRENCH + 6]
    if sensor:
        nb_sensor_wrench(R, ws[A_SENSOR : A_SENSOR + 12], w, wo)
    else:
        for i in range(6):
            wo[i] = w[i]
    J = rb[OUT_J : OUT_J + 36].reshape((6, 6))
    zero6 = ws[A_ZERO6 : A_ZERO6 + 6]
    # the flags as run-time bools (False: kinematic law, geometric Jacobian) and the (off) end
    # block: the argument types of the manifold laws, so nb_law_step compiles once, not twice
    off = ws[A_ZERO] != 0.0
    return nb_law_step(
        off,
        off,
        J,
        zero6,
        J,
        J,  # D: not read by the kinematic law
        zero6,  # n: not read
        rb[OUT_P : OUT_P + 3],
        zero6[:0],
        rb[OUT_EULER : OUT_EULER + 3],
        rb[OUT_YDOT : OUT_YDOT + 6],
        ws[A_EYE : A_EYE + 9].reshape((3, 3)),
        R,
        ws[A_ORI : A_ORI + 15].reshape((5, 3)),
        wo,
        ws[A_P : A_P + 42].reshape((7, 6)),
        ws[A_S : A_S + 36].reshape((6, 6)),
        ws[A_DT],
        ws[A_TEL : A_TEL + TEL_SIZE],
        ws[A_END : A_END + E_SIZE],
    )


@njit(cache=True)
def nb_admittance_sample(q, dq, w, sensor, chain, params, ws):  # type: ignore[no-untyped-def]
    """One sample: the robot's compiled forward kinematics into the workspace's robot block,
    then :func:`nb_admittance_law`. Returns a STATUS_* code or F_BAD_INPUT."""
    if _chain_kinematics_into(chain, q, dq, params, ws[A_ROBOT : A_ROBOT + OUT_SIZE]):
        return F_BAD_INPUT
    return nb_admittance_law(ws, w, sensor)


class AdmittanceController(ControllerBase):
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
        ws = self._ws = np.zeros(A_SIZE)
        self.robot = robot
        self.dt = dt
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
        self.state = ReferenceState(3, ws[A_S : A_S + 36].reshape(6, 6))
        tr, rot = self.impedance.tangential, self.impedance.rotational
        if tr.nonlinear or rot.nonlinear:
            raise ConfigurationError(
                "the admittance controller needs constant stiffnesses (got a callable k)",
                name="impedance",
                value=self.impedance,
            )
        P = ws[A_P : A_P + 42].reshape(7, 6)
        P[P_M, :3], P[P_D, :3], P[P_K, :3] = tr.m, tr.d, tr.stiffness(0.0)
        P[P_M, 3:], P[P_D, 3:], P[P_K, 3:] = rot.m, rot.d, rot.stiffness(0.0)
        P[P_A1, :3] = self.gains.a_t
        P[P_A1, 3:] = self.gains.a_r
        P[P_HARD, 3:] = 1.0 if orientation == "hard" else 0.0
        self._P = P
        self._ori = ws[A_ORI : A_ORI + 15].reshape(5, 3)  # kernel layout: σ_r, S_r = 0, c_r = 0
        self._sigma = self._ori[0]
        self._tel = ws[A_TEL : A_TEL + TEL_SIZE]
        self._cmd = self._tel[TEL_CMD : TEL_CMD + 6]
        ws[A_EYE : A_EYE + 9] = np.eye(3).ravel()
        ws[A_ONE] = 1.0
        self._wbuf = ws[A_WRENCH : A_WRENCH + 6]
        self._wbuf_ro = self._wbuf.view()
        self._wbuf_ro.flags.writeable = False
        rb = ws[A_ROBOT : A_ROBOT + OUT_SIZE]
        self._rbuf = rb
        self._ws_rs = RobotState(
            rb[OUT_P : OUT_P + 3],
            rb[OUT_R : OUT_R + 9].reshape(3, 3),
            rb[OUT_EULER : OUT_EULER + 3],
            rb[OUT_J : OUT_J + 36].reshape(6, 6),
            rb[OUT_JDQ : OUT_JDQ + 6],
            np.zeros((6, 6)),  # D, n: not computed by the kinematic pass
            rb[OUT_N : OUT_N + 6],
        )
        self._sensor_local = self._load_sensor_pose()
        self._rs: Any = None
        self._is_reset = False
        self._hot: tuple[Any, ...] | None = None
        self._tel_spec: tuple[tuple[str, tuple[int, ...], str], ...] | None = None
        self._tel_index: np.ndarray | None = None

    @property
    def dt(self) -> float:
        """Sample time T_s > 0 [s] (reference integration)."""
        return float(self._ws[A_DT])

    @dt.setter
    def dt(self, value: float) -> None:
        self._ws[A_DT] = as_positive(value, "dt")

    def _load_sensor_pose(self) -> bool:
        """R_ts, p_ts into the workspace if the sensor frame is fixed to the TCP's link."""
        robot = self.robot
        if getattr(robot, "sensor_frame", None) is None or not hasattr(robot, "sensor_to_tcp"):
            return False
        pose = robot.sensor_to_tcp()
        if pose is None:
            return False
        self._ws[A_SENSOR : A_SENSOR + 9] = np.asarray(pose[0], dtype=np.float64).ravel()
        self._ws[A_SENSOR + 9 : A_SENSOR + 12] = np.asarray(pose[1], dtype=np.float64)
        return True

    def _hot_path(self) -> tuple[Any, ...] | None:
        """``(robot, (chain, params) or None)`` for a vfix Robot (None: its joints need the
        Pinocchio pass, ``Robot._pass_into``), else None (``robot.compute``)."""
        from vfix.robot import robot as rob

        if type(self.robot) is not rob.Robot:
            return None
        kit = self.robot._hot_kit(False)
        return (self.robot, None if kit is None else kit[3])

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
        self._hot = self._hot_path()
        if self._hot is not None:
            self.robot._pass_into(q, dq, self._rbuf, False)
            rs = self._ws_rs
        else:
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
        self._wbuf[:] = 0.0
        self._tel_spec = None
        self._tel_index = None
        self._is_reset = True

    def set_desired_position(self, x_desired: Any) -> None:
        """Move the spring anchor x^d (3,) [m]."""
        self.state.buffer[S_XD, :3] = as_vector(x_desired, "x_desired", 3)

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One sample: q̇_ref (6,) [rad/s] from the operator wrench [f; m] (world, about TCP).

        Raises:
            ConfigurationError: before :meth:`reset`; q, q̇ or the wrench not finite or (6,).
            SingularityError: J_g singular.
        """
        return self._sample(q, dq, wrench, t, False)

    def step_sensor(
        self, q: np.ndarray, dq: np.ndarray, wrench_sensor: np.ndarray, t: float
    ) -> np.ndarray:
        """:meth:`step` with the wrench in sensor axes about the sensor origin (6,) [N; N m].

        The same as ``step(q, dq, robot.wrench_sensor_to_world_tcp(q, wrench_sensor), t)``,
        converted with the TCP pose of the sample and the constant sensor pose on the TCP's
        link (:meth:`vfix.robot.Robot.sensor_to_tcp`); the general conversion if the frames are
        on different joints. :attr:`last_wrench` holds the converted wrench.
        """
        if self._sensor_local:
            return self._sample(q, dq, wrench_sensor, t, True)
        return self._sample(
            q, dq, self.robot.wrench_sensor_to_world_tcp(q, wrench_sensor), t, False
        )

    @property
    def last_wrench(self) -> np.ndarray:
        """The wrench [f; m] (6,) [N; N m], world axes about the TCP, that the last sample used
        (a read-only view updated in place by every sample; zeros after :meth:`reset`)."""
        return self._wbuf_ro

    def _sample(self, q: Any, dq: Any, w: Any, t: float, sensor: bool) -> np.ndarray:
        if not self._is_reset:
            raise ConfigurationError(
                "AdmittanceController.step called before reset(q, dq, t)", name="reset"
            )
        name = "wrench_sensor" if sensor else "wrench"
        hot = self._hot
        if hot is not None and hot[0] is self.robot:
            _r, views = hot
            # q, dq (6,) and w (6,) are float64 arrays: the controller contract checked them
            if views is not None:
                status = nb_admittance_sample(q, dq, w, sensor, *views, self._ws)
                if status == F_BAD_INPUT:
                    as_vector(q, "q", 6)  # raises with the offending value
                    as_vector(dq, "dq", 6)
            else:
                self.robot._pass_into(q, dq, self._rbuf, False)
                status = nb_admittance_law(self._ws, w, sensor)
            self._rs = self._ws_rs
        else:
            rs = self.robot.compute(q, dq)
            self._rs = rs
            w = self._as_wrench(w, name)
            if sensor:
                w = self.robot.wrench_sensor_to_world_tcp(q, w)
            wb = self._wbuf
            wb[:] = w
            J = rs.J
            status = nb_law_step(
                False,
                False,
                J,
                self._ws[A_ZERO6 : A_ZERO6 + 6],
                J,
                rs.D,
                rs.n,
                rs.p,
                self._ws[A_ZERO6:A_ZERO6],
                rs.euler_zyx,
                J @ dq,
                self._ws[A_EYE : A_EYE + 9].reshape(3, 3),
                rs.R,
                self._ori,
                wb,
                self._P,
                self.state.buffer,
                self.dt,
                self._tel,
                self._ws[A_END : A_END + E_SIZE],
            )
        if status == STATUS_BAD_WRENCH:
            wc = self._wbuf.copy()
            raise ConfigurationError(
                f"wrench must be finite, got {wc.tolist()}", name="wrench", value=wc
            )
        if status != STATUS_OK:
            raise SingularityError(
                "admittance control: the geometric Jacobian J_g is singular at "
                f"q = {np.asarray(q).tolist()}",
                value=np.asarray(q).tolist(),
            )
        return self._cmd.copy()

    @staticmethod
    def _as_wrench(wrench: Any, name: str) -> np.ndarray:
        wrench = np.asarray(wrench, dtype=np.float64)
        if wrench.shape != _SHAPE6:
            raise ConfigurationError(
                f"{name} must have shape (6,) [f; m], got shape {wrench.shape}",
                name=name,
                value=wrench,
            )
        return wrench

    # ------------------------------------------------------------------ telemetry
    def telemetry(self) -> dict[str, Any]:
        """Signals of the last sample (copies): ``mode`` (0), ``p``, ``p_ref``, ``p_dot_ref``,
        ``p_ddot_ref``, ``p_desired`` (3,) [m...], ``force`` (3,) [N], ``mu`` (3,) [N m],
        ``phi_ed``/``phi_pd``/``phi_pd_dot``/``phi_ep`` (3,) [rad], ``v`` (6,), ``command`` (6,),
        ``feasible`` (always True)."""
        rs = self._rs
        return dict(self._telemetry_items(self._tel.copy(), None if rs is None else np.array(rs.p)))

    @staticmethod
    def _telemetry_items(tel: np.ndarray, p: Any) -> list[tuple[str, Any]]:
        return [
            ("mode", 0),
            ("p", p),
            ("p_ref", tel[TEL_XP : TEL_XP + 3]),
            ("p_dot_ref", tel[TEL_VP : TEL_VP + 3]),
            ("p_ddot_ref", tel[TEL_AP : TEL_AP + 3]),
            ("p_desired", tel[TEL_XD : TEL_XD + 3]),
            ("force", tel[TEL_FORCE : TEL_FORCE + 3]),
            ("mu", tel[TEL_FORCE + 3 : TEL_FORCE + 6]),
            ("phi_pd", tel[TEL_XP + 3 : TEL_XP + 6]),
            ("phi_pd_dot", tel[TEL_VP + 3 : TEL_VP + 6]),
            ("phi_ed", tel[TEL_PHI_ED : TEL_PHI_ED + 3]),
            ("phi_ep", tel[TEL_PHI_EP : TEL_PHI_EP + 3]),
            ("omega_d", tel[TEL_OMEGA_D : TEL_OMEGA_D + 3]),
            ("v", tel[TEL_V : TEL_V + 6]),
            ("command", tel[TEL_CMD : TEL_CMD + 6]),
            ("feasible", True),
        ]

    def telemetry_spec(self) -> tuple[tuple[str, tuple[int, ...], str], ...]:
        """``(key, shape, kind)`` of :meth:`telemetry` in order (kind 'f', 'i' or 'b'), the
        layout of :meth:`telemetry_into`; fixed from :meth:`reset` to the next reset.

        Raises:
            ConfigurationError: before :meth:`reset`.
        """
        spec = self._tel_spec
        if spec is None:
            if not self._is_reset:
                raise ConfigurationError(
                    "AdmittanceController.telemetry_spec called before reset(q, dq, t)",
                    name="reset",
                )
            spec = self._tel_spec = telemetry_spec_of(self.telemetry())
            if self._hot is not None:
                items = self._telemetry_items(self._tel, self._ws_rs.p)
                self._tel_index = workspace_index_table(self._ws, items, spec, A_ZERO, A_ONE)
        return spec

    def telemetry_into(self, out: np.ndarray) -> None:
        """Write the last sample's :meth:`telemetry` values into ``out`` (float64 (N,), N =
        Σ prod(shape) of :meth:`telemetry_spec`), flattened in spec order (bools/ints as
        floats): one compiled gather from the workspace with a vfix Robot.

        Raises:
            ConfigurationError: before :meth:`reset`, or ``out`` not a float64 (N,) array.
        """
        if self._tel_spec is None:
            self.telemetry_spec()
        idx = self._tel_index
        if (
            idx is not None
            and self._rs is self._ws_rs
            and out.__class__ is np.ndarray
            and out.dtype is _F64
            and out.ndim == 1
            and nb_gather(self._ws, idx, out)
        ):
            return
        fill_telemetry_row(self.telemetry(), self.telemetry_spec(), out)
