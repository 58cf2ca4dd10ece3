"""Cartesian admittance control (position-based impedance) for free motion (Sec. V-D).

Used inside forbidden-region fixtures while no boundary is active. The reference pose follows

    M ẍ^p + D ẋ^p + K (x^p − x^d) = f_op                  (translation, per world axis)
    m_r φ̈_pd + d_r φ̇_pd + k_r φ_pd = Tᵀ(φ_pd) R_dᵀ m_op     (rotation, (25), R_p = R_d R(φ_pd))

(M, D, K the tangential parameters m_∥, d_∥, k_∥ of Table IV, isotropic) and an ideal velocity
loop tracks it with

    q̇_ref = J_g⁻¹ [ẋ^p − a_t (p − x^p); ω_p − B_p(φ_ep) a_r φ_ep]     ((32) for the rotation).

For a redundant arm (n > 6 joints) J_g⁻¹ is the kinematic laws' projected secondary task
(:mod:`vfix.control.redundancy`): q̇_ref = J_g⁺ v + (I − J_g⁺ J_g) q̇0 with the posture velocity
q̇0 of a :class:`~vfix.control.redundancy.NullSpace` (the same kernel as the manifold laws'
(29)), so J_g q̇_ref = v and the TCP's admittance is the 6-joint one.

The reference integration (explicit Euler) and its ordering are those of
:mod:`vfix.control.controller`; in fact the same kernel runs, with the identity as manifold map
(E = I, Ĵ = J_g, "η" = p).

Hot path. A kinematic law needs only p, R and J_g: with a :class:`vfix.robot.Robot` one sample
is one compiled kernel (the robot's forward kinematics, wrench, law) on one persistent
workspace (``A_*`` layout) that also holds the state, the parameters and the telemetry. Other
robots (proxies) go through ``robot.compute``.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numba import njit

from vfix._validate import as_positive, as_vector
from vfix.control.contract import ControllerBase
from vfix.control.controller import OrientationMode, ReferenceState, _choice
from vfix.control.gains import AdmittanceGains, Impedance
from vfix.control.hot_path import compiled_entry
from vfix.control.law_kernels import CoordinateTerms, nb_law_step
from vfix.control.redundancy import NullSpace, robot_null_space_record
from vfix.control.square_arm import TASK_DOF, require_arm
from vfix.control.telemetry import (
    fill_telemetry_row,
    nb_gather,
    telemetry_spec_of_dtype,
    workspace_index_table,
)
from vfix.control.workspace import (
    F_BAD_INPUT,
    ORIENTATION_REFERENCE,
    SHARED_TELEMETRY_KEYS,
    STATUS_BAD_WRENCH,
    STATUS_OK,
    RecordViews,
    field_offset,
    field_slices,
    law_dtype,
    law_telemetry_dtype,
    record_view,
)
from vfix.errors import ConfigurationError, SingularityError
from vfix.geometry.primitives import nb_sensor_wrench, nb_T_inv
from vfix.geometry.rotations import euler_zyx_from_matrix, matrix_from_euler_zyx
from vfix.robot.kinematics_kernels import chain_kinematics_into
from vfix.robot.records import robot_state_dtype
from vfix.robot.robot import RobotState

__all__ = ["AdmittanceController"]

logger = logging.getLogger(__name__)

_F64 = np.dtype(np.float64)
_SHAPE6 = (6,)
_STRIDE1 = (8,)  # a C-contiguous float64 vector


@functools.cache
def admittance_telemetry_keys(n: int) -> np.dtype:
    """The law's telemetry keys of an admittance controller with n joints, as a dtype over its
    telemetry record (:func:`~vfix.control.workspace.record_view`): rows 0..2 the position,
    3..5 the orientation."""
    return record_view(law_telemetry_dtype(n), (
        ("p_ref", "x_p", 0, 3),
        ("p_dot_ref", "v_p", 0, 3),
        ("p_ddot_ref", "a_p", 0, 3),
        ("p_desired", "x_d", 0, 3),
        ("force", "force", 0, 3),
        *SHARED_TELEMETRY_KEYS,
        ("command", "cmd", 0, None),
    ))  # fmt: skip


@functools.cache
def admittance_workspace_dtype(n: int) -> np.dtype:
    """The workspace of an admittance controller with n joints (one record, read by name)."""
    f8 = np.float64
    return np.dtype(
        [
            ("law", law_dtype(n)),  # parameters, reference state, telemetry, dt of the law
            ("ori", ORIENTATION_REFERENCE),  # σ_r = R_d's ZYX angles, S_r = c_r = 0
            ("robot", robot_state_dtype(n)),  # the robot pass (p, R, J_g, ...)
            ("wrench", f8, (6,)),  # the wrench [f; m] (world, about the TCP) last used
            ("sensor_pose", f8, (12,)),  # sensor in TCP coordinates: R_ts (9, row-major), p_ts
            ("eye", f8, (3, 3)),  # identity: the manifold map E of free motion
            ("zeros", f8, (6,)),  # zeros: J̇̂q̇ (not used by the kinematic law)
            ("zero", f8),  # constant 0.0 (telemetry gather)
            ("one", f8),  # constant 1.0 (telemetry gather)
        ]
    )


@njit(cache=True)
def nb_admittance_law(ws: np.ndarray, w_in: np.ndarray, sensor: bool) -> int:
    """The wrench (``sensor``: converted from sensor axes) and one sample of the law on the
    workspace (its (1,) array, robot block filled). Returns a LawStatus int."""
    a = ws[0]
    rb = a.robot  # its fields as plain C arrays ([:]), as the manifold laws pass them
    R = rb.R[:]
    wo = a.wrench
    if sensor:
        nb_sensor_wrench(R, a.sensor_pose[:], w_in, wo[:])
    else:
        for i in range(6):
            wo[i] = w_in[i]
    J = rb.J[:]
    zeros = a.zeros
    # free motion as a manifold law with the identity map: Ĵ = J_g, E = I, "η" = p (k = 3);
    # a kinematic law (a.law.dynamic = 0) reads neither D, n nor J̇̂q̇
    coords = CoordinateTerms(
        J,
        zeros[:6],
        rb.p[:],
        zeros[:0],
        rb.y_dot[:],
        a.eye.reshape((3, 3)),
    )
    return nb_law_step(a.law, rb, coords, a.ori, wo)


@njit(cache=True)
def nb_admittance_sample(model, ws, q, dq, w, sensor):  # type: ignore[no-untyped-def]
    """One sample: the robot's compiled forward kinematics (``model`` its chain record) into
    the workspace's robot block, then :func:`nb_admittance_law`. Returns a LawStatus int or
    F_BAD_INPUT."""
    if chain_kinematics_into(model, q, dq, ws[0].robot):
        return F_BAD_INPUT
    return nb_admittance_law(ws, w, sensor)


class AdmittancePath(NamedTuple):
    """The admittance's hot path for a :class:`vfix.robot.Robot` (built at :meth:`reset`).

    Attributes:
        robot: the robot it was built for.
        sample: ``sample(q, q̇, w, sensor) -> status``: :func:`nb_admittance_sample` with the
            robot's chain record and the workspace bound by name, through its compiled entry
            (C-contiguous float64 inputs only); None: the robot's joints need the Pinocchio
            pass (``Robot._pass_into``, then :func:`nb_admittance_law`).
        sample_any: the same through the dispatcher (any strides).
    """

    robot: Any
    sample: Callable[..., int] | None
    sample_any: Callable[..., int] | None


class AdmittanceController(ControllerBase):
    """Kinematic Cartesian admittance controller (velocity command).

    Args:
        robot: :class:`vfix.robot.Robot` (n >= 6 joints).
        dt: sample time [s] (default 1 ms).
        impedance: :class:`Impedance`; ``tangential`` gives M, D, K of all three translational
            axes, ``rotational`` the rotational impedance (default Table IV).
        gains: :class:`AdmittanceGains` (default a_t = 5, a_r = 12 s⁻¹).
        orientation: ``"soft"`` (default: compliant about R_d, (25)) or ``"hard"`` (hold R_d).
        orientation_reference: R_d as ZYX angles (3,) [rad], or None: the orientation measured
            at :meth:`reset`.
        null_space: the null-space behaviour of a redundant arm (n > 6 joints,
            :class:`vfix.control.redundancy.NullSpace`: posture toward a rest posture, joint-limit
            avoidance); None: ``NullSpace()`` for n > 6 (rest posture: q at :meth:`reset`).
            Refused for n = 6 (no null space).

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
        null_space: NullSpace | None = None,
    ) -> None:
        nq = require_arm(robot, type(self).__name__)
        self.nq = nq
        self._wsr = np.zeros(1, dtype=admittance_workspace_dtype(nq))
        self._ws = self._wsr.view(np.float64)  # flat view (telemetry gather)
        a = RecordViews(self._ws, self._wsr.dtype)  # the fields by name, as views
        tel_at = field_offset(self._wsr.dtype, "law", "tel")
        self._tel_flat = self._ws[tel_at : tel_at + law_telemetry_dtype(nq).itemsize // 8]
        self._tel_keys = field_slices(admittance_telemetry_keys(nq))
        law = a["law"]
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
        self.orientation = _choice(orientation, "orientation", ("hard", "soft"))
        self._fixed_sigma = (
            None
            if orientation_reference is None
            else as_vector(orientation_reference, "orientation_reference", 3)
        )
        self.mode_names: tuple[str, ...] = (self.name,)
        self.state = ReferenceState(3, self._wsr["law"]["S"].view(np.float64).reshape(6, 6))
        tr, rot = self.impedance.tangential, self.impedance.rotational
        if tr.nonlinear or rot.nonlinear:
            raise ConfigurationError(
                "the admittance controller needs constant stiffnesses (got a callable k)",
                name="impedance",
                value=self.impedance,
            )
        P = law["P"]
        P["m"][:3], P["d"][:3], P["k"][:3] = tr.m, tr.d, tr.stiffness(0.0)
        P["m"][3:], P["d"][3:], P["k"][3:] = rot.m, rot.d, rot.stiffness(0.0)
        P["a1"][:3] = self.gains.a_t
        P["a1"][3:] = self.gains.a_r
        P["hard"][3:] = 1.0 if orientation == "hard" else 0.0
        self._P = P
        self._S = law["S"]
        self._sigma = a["ori"]["sigma_r"]  # R_d's ZYX angles (S_r = c_r = 0)
        self._tel = law["tel"]
        self._cmd = self._tel["cmd"]
        self._zeros = a["zeros"]
        self._eye = a["eye"]
        self._eye[:] = np.eye(3)
        a["one"] = 1.0
        self._wbuf = a["wrench"]
        self._wbuf_ro = self._wbuf.view()
        self._wbuf_ro.flags.writeable = False
        self._rbuf = self._wsr["robot"]  # (1,) view of the robot record
        # D, n: not computed by the kinematic pass
        self._ws_rs = RobotState.from_record(self._rbuf)._replace(D=np.zeros((nq, nq)))
        self._sensor_local = self._load_sensor_pose()
        self.null_space = self._null_space(null_space, np.zeros(nq))
        self._rs: Any = None
        self._is_reset = False
        self._hot: AdmittancePath | None = None
        self._tel_spec: tuple[tuple[str, tuple[int, ...], str], ...] | None = None
        self._tel_index: np.ndarray | None = None

    @property
    def dt(self) -> float:
        """Sample time T_s > 0 [s] (reference integration)."""
        return float(self._wsr["law"]["dt"][0])

    @dt.setter
    def dt(self, value: float) -> None:
        self._wsr["law"]["dt"] = as_positive(value, "dt")

    def _null_space(self, null_space: NullSpace | None, q: np.ndarray) -> NullSpace | None:
        """The null-space behaviour (n > 6) into the law's record ``ns`` at the posture q
        (n,) [rad] (the rest posture if it gives none); None for n = 6.

        Raises:
            ConfigurationError: not a NullSpace, one for a 6-joint robot, or one that does not
                fit the robot (:func:`~vfix.control.redundancy.null_space_record`).
        """
        if null_space is not None and not isinstance(null_space, NullSpace):
            raise ConfigurationError(
                f"null_space must be a vfix.control.NullSpace or None, got {null_space!r}",
                name="null_space",
                value=null_space,
            )
        if self.nq == TASK_DOF:
            if null_space is not None:
                raise ConfigurationError(
                    "AdmittanceController: null_space given for a 6-joint robot, which has no "
                    "null space (J_g (6, 6) is square): leave null_space out (None)",
                    name="null_space",
                    value=null_space,
                )
            return None
        ns = NullSpace() if null_space is None else null_space
        robot_null_space_record(ns, self.robot, q, self._wsr["law"]["ns"])
        return ns

    def _load_sensor_pose(self) -> bool:
        """R_ts, p_ts into the workspace if the sensor frame is fixed to the TCP's link."""
        robot = self.robot
        if getattr(robot, "sensor_frame", None) is None or not hasattr(robot, "sensor_to_tcp"):
            return False
        pose = robot.sensor_to_tcp()
        if pose is None:
            return False
        sensor_pose = self._wsr[0]["sensor_pose"]
        sensor_pose[:9] = np.asarray(pose[0], dtype=np.float64).ravel()
        sensor_pose[9:] = np.asarray(pose[1], dtype=np.float64)
        return True

    def _hot_path(self) -> AdmittancePath | None:
        """The :class:`AdmittancePath` for a vfix Robot, else None (``robot.compute``)."""
        from vfix.robot import robot as rob

        if type(self.robot) is not rob.Robot:
            return None
        kit = self.robot._hot_kit(False)
        if kit is None:
            return AdmittancePath(self.robot, None, None)
        (model,) = kit[3]  # the robot's chain record
        vec = np.zeros(self.nq)
        entry = compiled_entry(
            nb_admittance_sample, (model, self._wsr, vec, vec, np.zeros(6), False)
        )
        return AdmittancePath(
            self.robot,
            functools.partial(entry, model, self._wsr),
            functools.partial(nb_admittance_sample, model, self._wsr),
        )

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
        q = as_vector(q, "q", self.nq)
        dq = as_vector(dq, "dq", self.nq)
        if self.null_space is not None:  # the rest posture (None: this q)
            self._null_space(self.null_space, q)
        self._hot = self._hot_path()
        if self._hot is not None:
            self.robot._pass_into(q, dq, self._rbuf, False)
            rs = self._ws_rs
        else:
            rs = self.robot.compute(q, dq)
        self._rs = rs
        ydot = rs.J @ dq
        self.state.buffer[:] = 0.0
        S = self._S
        S["x_p"][:3] = rs.p
        S["v_p"][:3] = ydot[:3] if velocity is None else as_vector(velocity, "velocity", 3)
        S["x_d"][:3] = rs.p if x_desired is None else as_vector(x_desired, "x_desired", 3)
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
            S["x_p"][3:] = phi
            S["v_p"][3:] = Ti @ (R_d.T @ ydot[3:])
        self._wsr["law"]["tel"] = 0
        self._wbuf[:] = 0.0
        self._tel_spec = None
        self._tel_index = None
        self._is_reset = True

    def set_desired_position(self, x_desired: Any) -> None:
        """Move the spring anchor x^d (3,) [m]."""
        self._S["x_d"][:3] = as_vector(x_desired, "x_desired", 3)

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One sample: q̇_ref (n,) [rad/s] from the operator wrench [f; m] (world, about TCP).

        Raises:
            ConfigurationError: before :meth:`reset`; q, q̇ not finite or (n,), the wrench not
                finite or (6,).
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
        if hot is not None and hot.robot is self.robot:
            # q, dq (n,) and w (6,) are float64 arrays: the controller contract checked them
            sample = hot.sample
            if sample is not None:
                if q.strides == _STRIDE1 and dq.strides == _STRIDE1 and w.strides == _STRIDE1:
                    status = sample(q, dq, w, sensor)  # C-contiguous: no typing
                else:
                    status = hot.sample_any(q, dq, w, sensor)
                if status == F_BAD_INPUT:
                    as_vector(q, "q", self.nq)  # raises with the offending value
                    as_vector(dq, "dq", self.nq)
            else:
                self.robot._pass_into(q, dq, self._rbuf, False)
                status = nb_admittance_law(self._wsr, w, sensor)
            self._rs = self._ws_rs
        else:
            rs = self.robot.compute(q, dq)
            self._rs = rs
            w = self._as_wrench(w, name)
            if sensor:
                w = self.robot.wrench_sensor_to_world_tcp(q, w)
            # the robot's terms into the workspace's robot block, then the same law kernel
            rb = self._rbuf
            rb["p"][0] = rs.p
            rb["R"][0] = rs.R
            rb["euler_zyx"][0] = rs.euler_zyx
            rb["J"][0] = rs.J
            rb["y_dot"][0] = rs.J @ np.asarray(dq, dtype=np.float64)
            if self.null_space is not None:  # the null-space behaviour (n > 6) reads q
                rb["q"][0] = q
                rb["dq"][0] = dq
            status = nb_admittance_law(self._wsr, w, False)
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
        ``phi_ed``/``phi_pd``/``phi_pd_dot``/``phi_ep`` (3,) [rad], ``v`` (6,), ``command`` (n,),
        ``feasible`` (always True); for n > 6, as the manifold laws, the null space's
        ``posture_error`` (1,) ‖q_r − q‖ [rad] and ``null_task`` (n,) the posture velocity q̇0
        before projection [rad/s] (docs/redundancy.md)."""
        rs = self._rs
        return dict(
            self._telemetry_items(
                self._tel_flat.copy(), None if rs is None else np.array(rs.p), True
            )
        )

    def _telemetry_items(self, tel: np.ndarray, p: Any, copy: bool) -> list[tuple[str, Any]]:
        """(key, value) pairs of :meth:`telemetry`; ``tel`` the flat telemetry record;
        ``copy``: copy the null-space record's arrays (else views of the workspace, for the
        index table)."""
        items: list[tuple[str, Any]] = [("mode", 0), ("p", p)]
        items += [(key, tel[at]) for key, at in self._tel_keys]
        items.append(("feasible", True))
        if self.null_space is not None:
            ns = self._wsr["law"]["ns"]  # (1,) view of the null-space record
            e, x0 = ns["e_norm"], ns["x0"][0]  # (1,), (n,) views
            items += [
                ("posture_error", e.copy() if copy else e),
                ("null_task", x0.copy() if copy else x0),
            ]
        return items

    def telemetry_dtype(self) -> np.dtype:
        """The fields of one telemetry row in order: ``mode`` int64, ``p`` (3,) [m], the fields
        of :func:`admittance_telemetry_keys`, ``feasible`` bool, for n > 6 ``posture_error``
        (1,) and ``null_task`` (n,) (the keys and shapes of :meth:`telemetry`)."""
        keys = admittance_telemetry_keys(self.nq)
        fields: list[tuple[Any, ...]] = [("mode", np.int64), ("p", np.float64, (3,))]
        fields += [(name, np.float64, keys.fields[name][0].shape) for name in keys.names]
        fields.append(("feasible", np.bool_))
        if self.null_space is not None:
            fields += [("posture_error", np.float64, (1,)), ("null_task", np.float64, (self.nq,))]
        return np.dtype(fields)

    def telemetry_spec(self) -> tuple[tuple[str, tuple[int, ...], str], ...]:
        """``(key, shape, kind)`` per field of :meth:`telemetry_dtype` (kind 'f', 'i' or 'b'),
        the layout of :meth:`telemetry_into`; fixed from :meth:`reset` to the next reset.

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
            spec = self._tel_spec = telemetry_spec_of_dtype(self.telemetry_dtype())
            if self._hot is not None:
                items = self._telemetry_items(self._tel_flat, self._ws_rs.p, False)
                dtype = self._wsr.dtype
                self._tel_index = workspace_index_table(
                    self._ws, items, spec, field_offset(dtype, "zero"), field_offset(dtype, "one")
                )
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
