"""Robot model on Pinocchio: kinematics and dynamics at the tool centre point (TCP).

Conventions (SPEC §2, docs/architecture.md):

* output y = [p (3,); φ_e (3,)]: TCP position in the world (robot base) frame [m] and ZYX Euler
  angles [rad] with R = Rz(φ) Ry(ϑ) Rx(ψ) (:func:`vfix.geometry.rotations.euler_zyx_from_matrix`);
* n joints (n >= 6, each revolute or prismatic with one coordinate; fixed base);
* geometric Jacobian J_g (48), shape (6, n): rows [ṗ; ω], ω in world axes — Pinocchio's
  ``LOCAL_WORLD_ALIGNED`` frame Jacobian at the TCP;
* analytic Jacobian J_a = blockdiag(I, T⁻¹(φ_e)) J_g (50);
* J̇_g q̇ = the TCP's classical acceleration at q̈ = 0 ([m/s²; rad/s²], world axes);
* joint-space model D(q) q̈ + n(q, q̇) = τ (14) with n = C(q, q̇) q̇ + g(q) + τ_f(q̇): the paper's n
  includes the joint friction τ_f (:class:`vfix.robot.friction.JointFriction`);
* wrenches [f (3,); m (3,)] in [N; Nm], world axes, moment about the TCP point.

A :class:`Robot` owns one Pinocchio ``Data`` work buffer: an instance is not thread-safe (use one
instance per thread). Every returned array is a fresh copy.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from vfix._jit import compiled_entry
from vfix._validate import as_array, as_nonnegative, as_vector
from vfix.errors import ConfigurationError, InvalidRobotModel
from vfix.geometry.rotations import (
    euler_rate_matrix_zyx_dot,
    euler_rate_matrix_zyx_inv,
    euler_zyx_from_matrix,
)
from vfix.robot.builtin import builtin_arm
from vfix.robot.friction import DEFAULT_V_SMOOTH, JointFriction
from vfix.robot.kinematics_kernels import (
    add_friction,
    chain_fk,
    pass_chain,
    pass_full,
    pass_kinematics,
    symmetric_from_upper,
)
from vfix.robot.records import (
    PRISMATIC,
    REVOLUTE,
    TASK_ROWS,
    robot_model_dtype,
    robot_state_dtype,
)
from vfix.robot.wrench import wrench_fk
from vfix.robot.wrench import wrench_transform as _wrench_transform  # noqa: F401 (old path)

__all__ = ["Robot", "RobotKinematics", "RobotState"]

logger = logging.getLogger(__name__)

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_BIG = 1e300  # Pinocchio's stand-in for "no limit" is +-max(double)
_F64 = np.dtype(np.float64)
_WRENCH = (TASK_ROWS,)  # shape of a wrench [f; m]
_STRIDE1 = (8,)  # a C-contiguous float64 vector
_ONE = (1,)
MIN_JOINTS = 6  # the TCP's 6 task coordinates need at least 6 joints (J_g of full row rank)


class RobotState(NamedTuple):
    """Everything one control step needs, from :meth:`Robot.compute` (one Pinocchio pass).

    Attributes:
        p: TCP position in the world frame, (3,) [m].
        R: TCP orientation (TCP axes in world coordinates), (3, 3).
        euler_zyx: ZYX Euler angles [φ, ϑ, ψ] of ``R``, (3,) [rad].
        J: geometric Jacobian J_g (48), (6, n): rows [ṗ; ω] in the world frame.
        Jdot_qdot: J̇_g q̇ = TCP classical acceleration at q̈ = 0, (6,) [m/s²; rad/s²].
        D: joint-space mass matrix D(q) (14), symmetric (n, n) [kg m²].
        n: n(q, q̇) = C q̇ + g + τ_f(q̇) (14), (n,) [Nm].

    The fields are views of one :func:`vfix.robot.records.robot_state_dtype` record
    (:meth:`from_record`).
    """

    p: np.ndarray
    R: np.ndarray
    euler_zyx: np.ndarray
    J: np.ndarray
    Jdot_qdot: np.ndarray
    D: np.ndarray
    n: np.ndarray

    @classmethod
    def from_record(cls, rec: np.ndarray) -> RobotState:
        """Views of the fields of ``rec``, a (1,) array of a robot-state record."""
        return cls(
            rec["p"][0],
            rec["R"][0],
            rec["euler_zyx"][0],
            rec["J"][0],
            rec["Jdot_qdot"][0],
            rec["D"][0],
            rec["nle"][0],
        )


class RobotKinematics(NamedTuple):
    """The kinematic part of :class:`RobotState`, from :meth:`Robot.compute_kinematics`.

    Attributes:
        p: TCP position in the world frame, (3,) [m].
        R: TCP orientation (TCP axes in world coordinates), (3, 3).
        euler_zyx: ZYX Euler angles [φ, ϑ, ψ] of ``R``, (3,) [rad].
        J: geometric Jacobian J_g (48), (6, n): rows [ṗ; ω] in the world frame.
    """

    p: np.ndarray
    R: np.ndarray
    euler_zyx: np.ndarray
    J: np.ndarray


def _check_joints(m: pin.Model, where: str) -> None:
    """Refuse what the robot passes do not model: a floating base, a joint with more than one
    coordinate (or nq != nv), fewer than :data:`MIN_JOINTS` joints. Messages name the joint
    and what to do."""
    joints = [f"{m.names[i]} ({m.joints[i].shortname()})" for i in range(1, m.njoints)]
    for i in range(1, m.njoints):
        jm = m.joints[i]
        kind = jm.shortname()
        if jm.nq == 1 and jm.nv == 1:
            continue
        if "FreeFlyer" in kind or "Planar" in kind:
            what = (
                "a floating base: vfix models fixed-base arms; fix the base to the world "
                "(remove the <freejoint/> of the MJCF, do not load the URDF with a root joint)"
            )
        elif jm.nv == 1:
            what = (
                f"a joint with nq = {jm.nq} coordinates for one velocity (a URDF "
                "'continuous' joint): make it 'revolute' with <limit lower=... upper=...>"
            )
        else:
            what = (
                f"a joint with {jm.nv} degrees of freedom: model it as {jm.nv} one-axis "
                "revolute joints"
            )
        raise InvalidRobotModel(
            f"{where}: every joint must have one coordinate (revolute or prismatic); joint "
            f"{m.names[i]!r} is {kind} with nq = {jm.nq}, nv = {jm.nv}, {what}; joints: "
            f"{joints}",
            name="model",
            value=m.names[i],
        )
    if m.nq < MIN_JOINTS:
        raise InvalidRobotModel(
            f"{where}: the robot must have at least {MIN_JOINTS} degrees of freedom (one per "
            f"joint; the TCP's position and orientation are 6 coordinates), got nq = {m.nq}; "
            f"joints: {joints}. Check that the file describes the whole arm (joints of type "
            "'fixed' do not count)",
            name="model",
            value=m.nq,
        )


def _flat_field(dtype: np.dtype, name: str) -> slice:
    """The float64 field ``name`` as a slice of the flat memory of ``dtype``."""
    sub, offset = dtype.fields[name][:2]
    return slice(offset // 8, (offset + sub.itemsize) // 8)


def _limit_vector(values: np.ndarray) -> np.ndarray:
    """Pinocchio limits with +-max(double) ("no limit") mapped to +-inf; read-only copy."""
    out = np.array(values, dtype=np.float64)
    out[out >= _BIG] = np.inf
    out[out <= -_BIG] = -np.inf
    out.setflags(write=False)
    return out


def _readonly(values: Any) -> np.ndarray:
    out = np.array(values, dtype=np.float64)
    out.setflags(write=False)
    return out


class Robot:
    """A fixed-base serial arm of n >= 6 one-coordinate joints on Pinocchio, seen at its TCP.

    Build it with :meth:`builtin`, :meth:`from_urdf` or :meth:`from_mjcf`; the constructor takes a
    ready ``pinocchio.Model`` (it is copied, never modified). n = 6 is the paper's arm (square
    J_g); n > 6 is a redundant arm, which this class models fully (J_g (6, n), D (n, n)); the
    controllers give its null space a posture behaviour (docs/redundancy.md).

    Args:
        model: Pinocchio model with n >= 6 joints of one coordinate each (revolute or
            prismatic; nq = nv = n), fixed base.
        description_path: file the model came from (kept for MuJoCo and for messages).
        tcp_frame: name of the TCP frame in the model.
        sensor_frame: name of the force/torque-sensor frame, or None (no wrench transforms).
        friction: joint friction model; default: from the model's ``damping`` (viscous) and
            ``friction`` (Coulomb) read from the file, smoothed with ``friction_smoothing``.
        friction_smoothing: smoothing velocity v_s of the Coulomb term [rad/s].
        q_home: ready posture (n,) [rad] that inverse kinematics prefers; default: zeros moved
            inside the joint limits.

    Attributes:
        description_path: the description file (URDF or MJCF).
        tcp_frame, sensor_frame: frame names.
        nq: number of joints n.
        joint_names: the n joint names, base to tool.
        q_min, q_max: position limits (n,) [rad] (±inf where the file gives none).
        dq_max: velocity limits (n,) [rad/s]; tau_max: effort limits (n,) [Nm].
        friction: :class:`JointFriction`.
        q_home: preferred posture (n,) [rad].
        payload_mass: extra mass added by :meth:`with_payload` [kg] (0 for a plain model).

    Raises:
        InvalidRobotModel: fewer than 6 joints, a floating base, a joint with more than one
            coordinate, missing frame, bad limits, or a mass matrix that is not positive
            definite.
    """

    description: Any = None
    """:class:`vfix.robot.description.Description` of a robot loaded from a file (the plant
    rebuilds the same arm from it), None for a robot built from a ``pinocchio.Model``."""

    def __init__(
        self,
        model: pin.Model,
        *,
        description_path: str | Path,
        tcp_frame: str,
        sensor_frame: str | None = None,
        friction: JointFriction | None = None,
        friction_smoothing: float = DEFAULT_V_SMOOTH,
        q_home: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        self.description_path = Path(description_path)
        where = str(self.description_path)
        if not isinstance(model, pin.Model):
            raise InvalidRobotModel(
                f"{where}: model must be a pinocchio.Model, got {type(model).__name__}",
                name="model",
                value=model,
            )
        self._model = pin.Model(model)  # own copy: never touch the caller's object
        m = self._model
        _check_joints(m, where)
        n = m.nq
        self.nq = n
        self._shape = (n,)
        self.joint_names: tuple[str, ...] = tuple(m.names[i] for i in range(1, m.njoints))
        self.tcp_frame = str(tcp_frame)
        self.sensor_frame = None if sensor_frame is None else str(sensor_frame)
        self._frame_ids: dict[str, int] = {}
        self._tcp_id = self._resolve_frame(self.tcp_frame, "tcp_frame", InvalidRobotModel)
        self._sensor_id = (
            None
            if self.sensor_frame is None
            else self._resolve_frame(self.sensor_frame, "sensor_frame", InvalidRobotModel)
        )

        self.q_min = _limit_vector(m.lowerPositionLimit)
        self.q_max = _limit_vector(m.upperPositionLimit)
        if np.any(self.q_min >= self.q_max):
            raise InvalidRobotModel(
                f"{where}: joint position limits must satisfy lower < upper, got lower = "
                f"{self.q_min.tolist()}, upper = {self.q_max.tolist()}",
                name="limits",
                value=(self.q_min, self.q_max),
            )
        self.dq_max = _limit_vector(m.velocityLimit)
        self.tau_max = _limit_vector(m.effortLimit)
        if friction is None:
            friction = JointFriction(
                np.array(m.damping), np.array(m.friction), v_smooth=friction_smoothing
            )
        elif not isinstance(friction, JointFriction) or friction.n != n:
            raise ConfigurationError(
                f"friction must be a JointFriction for {n} joints, got {friction!r}",
                name="friction",
                value=friction,
            )
        self.friction = friction

        if q_home is None:
            home = np.clip(np.zeros(n), self.q_min, self.q_max)
        else:
            home = as_vector(q_home, "q_home", n)
            if np.any(home < self.q_min) or np.any(home > self.q_max):
                raise ConfigurationError(
                    f"q_home must lie inside the joint limits [{self.q_min.tolist()}, "
                    f"{self.q_max.tolist()}], got {home.tolist()}",
                    name="q_home",
                    value=home,
                )
        self.q_home = _readonly(home)
        self.payload_mass = 0.0

        self._data = m.createData()
        self._zeros = np.zeros(n)
        self._state_dtype = robot_state_dtype(n)
        # RobotState's fields as slices of the record's flat float64 memory
        self._slices = tuple(
            _flat_field(self._state_dtype, name)
            for name in ("p", "R", "euler_zyx", "J", "Jdot_qdot", "D", "nle")
        )
        self._J_shape, self._D_shape = (TASK_ROWS, n), (n, n)
        self._entries: dict[str, Any] = {}  # compiled entries of the passes, by kind
        # the record compute() fills (creating a structured array costs microseconds; a copy
        # of its flat float64 memory a fraction of one)
        self._out = np.zeros(1, dtype=self._state_dtype)
        self._out_flat = self._out.view(np.float64)
        self._set_fast_buffers()
        D = self.mass_matrix(self.q_home)
        try:
            np.linalg.cholesky(D)
        except np.linalg.LinAlgError:
            raise InvalidRobotModel(
                f"{where}: the joint-space mass matrix is not positive definite at q_home = "
                f"{self.q_home.tolist()} (links without mass/inertia?): D = {D.tolist()}",
                name="inertia",
                value=D,
            ) from None
        logger.debug("loaded %s: joints %s, tcp %r", where, self.joint_names, self.tcp_frame)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def builtin(cls, name: str = "vfix6", **kwargs: Any) -> Robot:
        """A built-in arm (docs/robot.md): ``vfix6`` (six axes, default) or ``vfix7`` (a Franka
        Emika Panda class arm); TCP ``tcp``, sensor ``ft_sensor``.

        Keyword arguments go to the constructor (``friction_smoothing``, ``friction``, ``q_home``).
        """
        arm = builtin_arm(name)
        kwargs.setdefault("q_home", arm.q_home)
        return cls.from_urdf(
            arm.description_path, tcp_frame=arm.tcp_frame, sensor_frame=arm.sensor_frame, **kwargs
        )

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        tcp_frame: str | None = "tcp",
        sensor_frame: str | None = None,
        *,
        package_dirs: Sequence[str | Path] | None = None,
        locked_joints: Sequence[str] | Mapping[str, float] | None = None,
        **kwargs: Any,
    ) -> Robot:
        """Load a fixed-base arm of n >= 6 joints from a URDF file (``pin.buildModelFromUrdf``).

        Args:
            path: the URDF file. Limits come from ``<limit>``, friction from ``<dynamics>``.
            tcp_frame: link or fixed-joint name of the TCP; None: the only link at the end of
                a chain (:func:`vfix.robot.description.tcp_candidates`).
            sensor_frame: link or fixed-joint name of the force/torque sensor, or None.
            package_dirs: directories searched first for ``package://`` mesh paths (the
                plant's meshes; :mod:`vfix.robot.description`).
            locked_joints: joints fixed at a position (names: at 0 clipped into the limits;
                or a mapping name → position [rad or m]); joints that do not move the TCP
                (gripper fingers) are locked in any case.
            **kwargs: further constructor arguments (``friction_smoothing``, ``q_home``, ...).

        Raises:
            InvalidRobotModel: file missing or unparsable, fewer than 6 joints, a joint with
                more than one coordinate (e.g. ``continuous``: give it ``<limit>`` and type
                ``revolute``), frame or joint missing.
        """
        return cls._from_description(
            path, "urdf", tcp_frame, sensor_frame, package_dirs, locked_joints, kwargs
        )

    @classmethod
    def from_mjcf(
        cls,
        path: str | Path,
        tcp_frame: str | None,
        sensor_frame: str | None = None,
        *,
        package_dirs: Sequence[str | Path] | None = None,
        locked_joints: Sequence[str] | Mapping[str, float] | None = None,
        **kwargs: Any,
    ) -> Robot:
        """Load a fixed-base arm of n >= 6 joints from an MJCF file (``pin.buildModelFromMJCF``).

        Args:
            path: the MJCF file. Friction from joint ``damping`` / ``frictionloss``; limits from
                ``range`` (velocity limits are +inf: MJCF has none).
            tcp_frame: body name of the TCP (None: the only body at the end of a chain).
            sensor_frame: body name of the force/torque sensor, or None.
            package_dirs, locked_joints: as in :meth:`from_urdf`.
            **kwargs: further constructor arguments.

        Raises:
            InvalidRobotModel: file missing or unparsable, fewer than 6 joints, a floating base
                (a ``freejoint``) or a ball joint, frame missing.
        """
        return cls._from_description(
            path, "mjcf", tcp_frame, sensor_frame, package_dirs, locked_joints, kwargs
        )

    @classmethod
    def _from_description(
        cls,
        path: str | Path,
        kind: Any,
        tcp_frame: str | None,
        sensor_frame: str | None,
        package_dirs: Any,
        locked_joints: Any,
        kwargs: dict[str, Any],
    ) -> Robot:
        """:func:`vfix.robot.description.load_model`, then the constructor."""
        from vfix.robot.description import load_model

        loaded = load_model(
            path,
            kind,
            tcp_frame=tcp_frame,
            sensor_frame=sensor_frame,
            package_dirs=package_dirs,
            locked_joints=locked_joints,
        )
        robot = cls(
            loaded.model,
            description_path=Path(path),
            tcp_frame=loaded.tcp_frame,
            sensor_frame=sensor_frame,
            **kwargs,
        )
        robot.description = loaded.description
        return robot

    # ------------------------------------------------------------------ helpers
    @property
    def model(self) -> pin.Model:
        """The (private copy of the) Pinocchio model. Read it; do not modify it."""
        return self._model

    @property
    def frame_names(self) -> tuple[str, ...]:
        """All frame names of the model."""
        return tuple(f.name for f in self._model.frames)

    def _resolve_frame(
        self, name: str, what: str = "frame", error: type[ConfigurationError] = ConfigurationError
    ) -> int:
        fid = self._frame_ids.get(name)
        if fid is not None:
            return fid
        if not isinstance(name, str) or not self._model.existFrame(name):
            raise error(
                f"{self.description_path}: {what} {name!r} is not a frame of the model; "
                f"frames: {list(self.frame_names)}",
                name=what,
                value=name,
            )
        fid = self._model.getFrameId(name)
        self._frame_ids[name] = fid
        return fid

    def _frame_id(self, frame: str | None) -> int:
        return self._tcp_id if frame is None else self._resolve_frame(frame)

    def _set_fast_buffers(self) -> None:
        m, d = self._model, self._data
        pin.computeAllTerms(m, d, self._zeros, self._zeros)
        # Persistent numpy views of Data buffers that the algorithms overwrite in place (the
        # vectors of Data are sized once by createData, so the views stay valid).
        self._Mt_view = d.M.T  # C-contiguous view (Eigen is column-major)
        self._nle_view = d.nle
        if not (self._Mt_view.flags.c_contiguous and self._nle_view.flags.c_contiguous):
            raise RuntimeError("unexpected memory layout of pinocchio Data.M / Data.nle")
        frame = m.frames[self._tcp_id]
        joint = frame.parentJoint
        # the model record the compiled passes read (vfix.robot.records.robot_model_dtype)
        rec = np.zeros(1, dtype=robot_model_dtype(self.nq))
        par = rec["params"][0]
        par["viscous"] = self.friction.viscous
        par["coulomb"] = self.friction.coulomb
        par["inv_v_smooth"] = 1.0 / self.friction.v_smooth
        par["t_pl"] = np.asarray(frame.placement.translation, dtype=np.float64)
        par["R_pl"] = np.asarray(frame.placement.rotation, dtype=np.float64)
        for i in m.supports[joint]:
            if i > 0:
                jm = m.joints[i]
                par["support"][jm.idx_v : jm.idx_v + jm.nv] = 1.0
        self._rec = rec
        # views for pass_full: oMi of the TCP's parent joint, joint Jacobians, v and a
        # (F-ordered rotation and Jacobian, as chain_fk hands them on: one specialization)
        self._views = (
            d.oMi[joint].rotation,
            d.oMi[joint].translation,
            d.J,
            self._Mt_view,
            self._nle_view,
            d.v[joint].vector,
            d.a[joint].vector,
        )
        self._fast = (m, d, *self._views, rec)  # everything _pass_into needs
        self._chain = rec if self._build_chain() else None
        # sensor wrench transforms: oMi views of both frames' parent joints and placements
        self._wrench_fast: tuple[Any, ...] | None = None
        self._sensor_tcp: tuple[np.ndarray, np.ndarray] | None = None
        if self._sensor_id is not None:
            sframe = m.frames[self._sensor_id]
            sjoint = sframe.parentJoint
            pl = np.concatenate(
                (
                    np.asarray(sframe.placement.rotation, dtype=np.float64).ravel(),
                    np.asarray(sframe.placement.translation, dtype=np.float64),
                    np.asarray(frame.placement.rotation, dtype=np.float64).ravel(),
                    np.asarray(frame.placement.translation, dtype=np.float64),
                )
            )
            self._wrench_fast = (
                m,
                d,
                d.oMi[sjoint].rotation,
                d.oMi[sjoint].translation,
                d.oMi[joint].rotation,
                d.oMi[joint].translation,
                pl,
            )
            if sjoint == joint:
                H_ts = frame.placement.inverse() * sframe.placement
                self._sensor_tcp = (
                    _readonly(H_ts.rotation),
                    _readonly(H_ts.translation),
                )

    def _build_chain(self) -> bool:
        """Fill the joint chain of the model record (:func:`chain_fk`); False if a joint is
        not a plain revolute or prismatic joint (then the kinematic pass stays on Pinocchio).

        Each joint's motion subspace S = [v; ω] (Pinocchio's, at q = 0) gives its type and
        unit axis u; its transform is checked against exp(q u) at a few q, and the chain's
        placements and Jacobians against ``computeJointJacobians`` at random postures.
        """
        m = self._model
        rec = self._rec
        rec["tcp"] = m.frames[self._tcp_id].parentJoint - 1
        chain = rec["chain"][0]
        qz = np.zeros(m.nq)
        for i in range(1, m.njoints):
            jm = m.joints[i]
            jd = jm.createData()
            jm.calc(jd, qz)
            S = np.asarray(jd.S, dtype=np.float64).reshape(6)
            lin, ang = S[:3], S[3:]
            if np.all(lin == 0.0) and abs(np.linalg.norm(ang) - 1.0) < 1e-12:
                kind, u = REVOLUTE, ang
            elif np.all(ang == 0.0) and abs(np.linalg.norm(lin) - 1.0) < 1e-12:
                kind, u = PRISMATIC, lin
            else:
                return False
            for x in (0.3, -1.2, 2.5):
                qx = qz.copy()
                qx[jm.idx_q] = x
                jm.calc(jd, qx)
                M = pin.exp6(pin.Motion(np.concatenate((lin, ang)) * x))
                if not np.allclose(jd.M.homogeneous, M.homogeneous, rtol=0.0, atol=1e-12):
                    return False
            joint = chain[i - 1]
            pl = m.jointPlacements[i]
            joint["type"] = kind
            joint["parent"] = m.parents[i] - 1
            joint["iq"] = jm.idx_v
            joint["axis"] = u
            joint["R_pl"] = np.asarray(pl.rotation)
            joint["t_pl"] = np.asarray(pl.translation)
        d = m.createData()
        rng = np.random.default_rng(0)
        R_T, ot, J_T = rec["R_T"][0], rec["t"][0], rec["J_T"][0]
        for _ in range(3):
            q = rng.uniform(-2.0, 2.0, m.nq)
            pin.computeJointJacobians(m, d, q)
            chain_fk(rec, q)
            for i in range(1, m.njoints):
                if not (
                    np.allclose(R_T[i - 1].T, d.oMi[i].rotation, rtol=0.0, atol=1e-12)
                    and np.allclose(ot[i - 1], d.oMi[i].translation, rtol=0.0, atol=1e-12)
                ):
                    return False
            if not np.allclose(J_T.T, d.J, rtol=0.0, atol=1e-12):
                return False
        return True

    def _q(self, q: Any, name: str = "q") -> np.ndarray:
        """Fast check of a finite (n,) float64 vector; falls back to the full validator."""
        if q.__class__ is np.ndarray and q.shape == self._shape and q.dtype is _F64:
            if math.isfinite(q @ q):
                return q
        return as_vector(q, name, self.nq)

    def limit_margin(self, q: Any) -> np.ndarray:
        """Distance of each joint to its nearer position limit, (n,) [rad] (< 0: outside)."""
        q = self._q(q)
        return np.minimum(q - self.q_min, self.q_max - q)

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: Any, frame: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics of the TCP (or of ``frame``).

        Args:
            q: joint positions (n,) [rad].
            frame: frame name; default the TCP.

        Returns:
            ``(p, R)``: position (3,) [m] in the world frame and rotation (3, 3) (frame axes in
            world coordinates).
        """
        q = self._q(q)
        fid = self._frame_id(frame)
        pin.forwardKinematics(self._model, self._data, q)
        H = pin.updateFramePlacement(self._model, self._data, fid).homogeneous
        return np.ascontiguousarray(H[:3, 3]), np.ascontiguousarray(H[:3, :3])

    def output(self, q: Any) -> np.ndarray:
        """Output y = [p; φ_e] (6,): TCP position [m] and ZYX Euler angles [rad] (SPEC §2)."""
        p, R = self.fk(q)
        return np.concatenate((p, euler_zyx_from_matrix(R)))

    def jacobian(self, q: Any, frame: str | None = None) -> np.ndarray:
        """Geometric Jacobian J_g (48) at the TCP (or ``frame``), (6, n): rows [ṗ; ω], world."""
        q = self._q(q)
        return pin.computeFrameJacobian(self._model, self._data, q, self._frame_id(frame), _LWA)

    def jacobian_analytic(self, q: Any) -> np.ndarray:
        """Analytic Jacobian J_a = blockdiag(I, T⁻¹(φ_e)) J_g (50), (6, n): ẏ = J_a q̇.

        Raises:
            SingularityError: at the ZYX representation singularity |cos ϑ| ≈ 0.
        """
        q = self._q(q)
        m, d = self._model, self._data
        pin.computeJointJacobians(m, d, q)
        H = pin.updateFramePlacement(m, d, self._tcp_id).homogeneous
        J = pin.getFrameJacobian(m, d, self._tcp_id, _LWA)
        Tinv = euler_rate_matrix_zyx_inv(euler_zyx_from_matrix(H[:3, :3]))
        J[3:] = Tinv @ J[3:]
        return J

    def jdot_qdot(self, q: Any, dq: Any, frame: str | None = None) -> np.ndarray:
        """J̇_g q̇ (6,): classical acceleration of the TCP at q̈ = 0 [m/s²; rad/s²], world axes.

        Args:
            q: joint positions (n,) [rad].
            dq: joint velocities (n,) [rad/s].
            frame: frame name; default the TCP.
        """
        q = self._q(q)
        dq = self._q(dq, "dq")
        fid = self._frame_id(frame)
        pin.forwardKinematics(self._model, self._data, q, dq, self._zeros)
        pin.updateFramePlacement(self._model, self._data, fid)
        acc = pin.getFrameClassicalAcceleration(self._model, self._data, fid, _LWA)
        return np.array(acc.vector)

    def analytic_terms(self, q: Any, dq: Any) -> tuple[np.ndarray, np.ndarray]:
        """J_a (50) and J̇_a q̇ for the Euler-angle output y = [p; φ_e].

        With ω = J_g,rot q̇, φ̇_e = T⁻¹ ω and ω̇ = T φ̈_e + Ṫ φ̇_e:
        J̇_a q̇ = [J̇_g q̇ (linear); T⁻¹ (J̇_g q̇ (angular) − Ṫ(φ_e, φ̇_e) φ̇_e)].

        Returns:
            ``(J_a (6, n), Jdot_a_qdot (6,))``.

        Raises:
            SingularityError: at |cos ϑ| ≈ 0.
        """
        q = self._q(q)
        dq = self._q(dq, "dq")
        m, d = self._model, self._data
        pin.forwardKinematics(m, d, q, dq, self._zeros)
        H = pin.updateFramePlacement(m, d, self._tcp_id).homogeneous
        acc = pin.getFrameClassicalAcceleration(m, d, self._tcp_id, _LWA)
        jdq = np.array(acc.vector)
        pin.computeJointJacobians(m, d, q)
        J = pin.getFrameJacobian(m, d, self._tcp_id, _LWA)
        eul = euler_zyx_from_matrix(H[:3, :3])
        Tinv = euler_rate_matrix_zyx_inv(eul)
        deul = Tinv @ (J[3:] @ dq)
        jdq[3:] = Tinv @ (jdq[3:] - euler_rate_matrix_zyx_dot(eul, deul) @ deul)
        J[3:] = Tinv @ J[3:]
        return J, jdq

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: Any) -> np.ndarray:
        """Joint-space mass matrix D(q) (14), symmetric (n, n) [kg m²] (CRBA)."""
        pin.crba(self._model, self._data, self._q(q))
        return symmetric_from_upper(self._Mt_view)

    def gravity(self, q: Any) -> np.ndarray:
        """Gravity torques g(q) (n,) [Nm] (the model's gravity, default 9.81 m/s² along −z)."""
        return pin.computeGeneralizedGravity(self._model, self._data, self._q(q))

    def coriolis(self, q: Any, dq: Any) -> np.ndarray:
        """Coriolis and centrifugal torques C(q, q̇) q̇ (n,) [Nm] (no gravity, no friction)."""
        q = self._q(q)
        dq = self._q(dq, "dq")
        nle = pin.nonLinearEffects(self._model, self._data, q, dq)
        return nle - pin.computeGeneralizedGravity(self._model, self._data, q)

    def coriolis_matrix(self, q: Any, dq: Any) -> np.ndarray:
        """Coriolis matrix C(q, q̇) (n, n) with Ḋ − 2C skew-symmetric (Pinocchio's choice)."""
        q = self._q(q)
        dq = self._q(dq, "dq")
        return np.array(pin.computeCoriolisMatrix(self._model, self._data, q, dq))

    def nonlinear_effects(self, q: Any, dq: Any, *, friction: bool = True) -> np.ndarray:
        """n(q, q̇) = C(q, q̇) q̇ + g(q) [+ τ_f(q̇)] (14), (n,) [Nm].

        Args:
            q: joint positions (n,) [rad].
            dq: joint velocities (n,) [rad/s].
            friction: include the joint friction τ_f (the paper's n does); False omits it.
        """
        q = self._q(q)
        dq = self._q(dq, "dq")
        n = pin.nonLinearEffects(self._model, self._data, q, dq)
        if friction:
            add_friction(n, dq, self._rec, 1.0)
        return n

    def inverse_dynamics(self, q: Any, dq: Any, ddq: Any, *, friction: bool = True) -> np.ndarray:
        """τ = D(q) q̈ + n(q, q̇) (14), (n,) [Nm] (RNEA; friction included unless False)."""
        q = self._q(q)
        dq = self._q(dq, "dq")
        ddq = self._q(ddq, "ddq")
        tau = pin.rnea(self._model, self._data, q, dq, ddq)
        if friction:
            add_friction(tau, dq, self._rec, 1.0)
        return tau

    def forward_dynamics(self, q: Any, dq: Any, tau: Any, *, friction: bool = True) -> np.ndarray:
        """q̈ = D⁻¹ (τ − n(q, q̇)) (n,) [rad/s²] (ABA): the exact plant of the model.

        Args:
            q: joint positions (n,) [rad]; dq: velocities (n,) [rad/s].
            tau: joint torques (n,) [Nm].
            friction: subtract the (smoothed) joint friction; False: frictionless plant.
        """
        q = self._q(q)
        dq = self._q(dq, "dq")
        tau = self._q(tau, "tau")
        if friction:
            tau = add_friction(tau.copy(), dq, self._rec, -1.0)
        return pin.aba(self._model, self._data, q, dq, tau)

    def compute(self, q: Any, dq: Any) -> RobotState:
        """All terms of one control step in one pass (the hot path).

        One ``pin.computeAllTerms`` (kinematics, joint Jacobians, CRBA, RNEA at q̈ = 0; the
        latter leaves the zero-acceleration spatial accelerations in ``data.a``), then one
        compiled kernel that reads Pinocchio's buffers in place: TCP placement, frame Jacobian
        and classical acceleration (Pinocchio's formulas), the symmetrized D, n with friction
        and the Euler angles.

        Args:
            q: joint positions (n,) [rad].
            dq: joint velocities (n,) [rad/s].

        Returns:
            :class:`RobotState` ``(p, R, euler_zyx, J, Jdot_qdot, D, n)``, fresh arrays (views
            of one new buffer per call).
        """
        self._pass_into(q, dq, self._out, True)
        f = self._out_flat.copy()  # fresh arrays: views of one new buffer per call
        p, R, e, J, jdq, D, n = self._slices
        return RobotState(
            f[p],
            f[R].reshape(3, 3),
            f[e],
            f[J].reshape(self._J_shape),
            f[jdq],
            f[D].reshape(self._D_shape),
            f[n],
        )

    def compute_kinematics(self, q: Any) -> RobotKinematics:
        """TCP pose and geometric Jacobian only (what the kinematic laws (29)/(43) need).

        Forward kinematics and joint Jacobians in one compiled kernel (:func:`_chain_fk`, the
        formulas of Pinocchio's ``computeJointJacobians``; for joints other than plain
        revolute/prismatic ones that call itself), then the same kernel as :meth:`compute`:
        the values are those of :meth:`compute` to round-off (~1e-15).

        Args:
            q: joint positions (n,) [rad].

        Returns:
            :class:`RobotKinematics` ``(p, R, euler_zyx, J)``, fresh arrays.
        """
        self._pass_into(q, self._zeros, self._out, False)
        f = self._out_flat.copy()
        p, R, e, J = self._slices[:4]
        return RobotKinematics(f[p], f[R].reshape(3, 3), f[e], f[J].reshape(self._J_shape))

    def _hot_kit(self, full: bool) -> tuple[Any, Any, Any, tuple[np.ndarray, ...]] | None:
        """What a controller needs to make :meth:`_pass_into` itself inside one kernel.

        Returns:
            ``full``: ``(computeAllTerms, model, data, (Ri, ti, Jw, Mt, nle, v6, a6,
            model_record))``: call ``computeAllTerms(model, data, q, dq)``, then
            :func:`vfix.robot.kinematics_kernels.state_into` with these persistent views of
            this robot's Pinocchio ``Data`` (valid for its lifetime) and its model record
            (:func:`vfix.robot.records.robot_model_dtype`, (1,)). Otherwise ``(None, None,
            None, (model_record,))`` for
            :func:`~vfix.robot.kinematics_kernels.chain_kinematics_into` (no Pinocchio call),
            or None if the joints are not all plain revolute/prismatic joints.
        """
        m, d, Ri, ti, Jw, Mt, nle, v6, a6, rec = self._fast
        if full:
            return pin.computeAllTerms, m, d, (Ri, ti, Jw, Mt, nle, v6, a6, rec)
        if self._chain is None:
            return None
        return None, None, None, (self._chain,)

    @property
    def state_dtype(self) -> np.dtype:
        """The record of one robot pass for this robot's n joints
        (:func:`vfix.robot.records.robot_state_dtype`)."""
        return self._state_dtype

    def _pass_into(self, q: Any, dq: Any, out: np.ndarray, full: bool) -> np.ndarray:
        """One robot pass into ``out``, a (1,) array of :attr:`state_dtype`.

        ``full``: ``computeAllTerms`` and every field (:func:`~vfix.robot.kinematics_kernels.
        state_into`); otherwise only p, R, euler_zyx, J, y_dot and bad (the compiled chain, or
        ``computeJointJacobians`` and :func:`~vfix.robot.kinematics_kernels.kinematics_into`;
        the other fields keep their old contents). Internal hot-path entry: the controllers
        call it with a persistent buffer. Returns ``dq`` as a validated float64 array.

        Raises:
            ConfigurationError: q or dq not (n,) or not finite.
        """
        shape = self._shape
        if not (
            q.__class__ is np.ndarray
            and dq.__class__ is np.ndarray
            and q.dtype is _F64
            and dq.dtype is _F64
            and q.shape == shape
            and dq.shape == shape
        ):
            q = as_vector(q, "q", self.nq)
            dq = as_vector(dq, "dq", self.nq)
        m, d, Ri, ti, Jw, Mt, nle, v6, a6, rec = self._fast
        # the compiled entries skip numba's typing of the arguments (~1 µs for the records):
        # only for exactly the types they were compiled for (C-contiguous float64 q, q̇ and an
        # output record of this robot's dtype); anything else goes through the dispatcher
        entry = (
            q.strides == _STRIDE1
            and dq.strides == _STRIDE1
            and out.__class__ is np.ndarray
            and out.dtype is self._state_dtype
            and out.shape == _ONE
        )
        if full:
            pin.computeAllTerms(m, d, q, dq)
            kernel = self._entry("full") if entry else pass_full
            bad = kernel(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, rec, out)
        elif self._chain is not None:
            kernel = self._entry("chain") if entry else pass_chain
            bad = kernel(self._chain, q, dq, out)
        else:
            pin.computeJointJacobians(m, d, q)
            kernel = self._entry("pinocchio") if entry else pass_kinematics
            bad = kernel(Ri, ti, Jw, q, dq, rec, out)
        if bad:
            as_vector(q, "q", self.nq)  # raises with the offending value
            as_vector(dq, "dq", self.nq)
        return dq

    def _entry(self, kind: str) -> Any:
        """The compiled entry (:func:`vfix._jit.compiled_entry`) of the pass ``kind``
        (``"full"``, ``"chain"``, ``"pinocchio"``), built on first use."""
        hit = self._entries.get(kind)
        if hit is not None:
            return hit
        _m, _d, Ri, ti, Jw, Mt, nle, v6, a6, rec = self._fast
        vec, out = np.zeros(self.nq), np.zeros(1, dtype=self._state_dtype)
        if kind == "full":
            hit = compiled_entry(pass_full, (Ri, ti, Jw, Mt, nle, v6, a6, vec, vec, rec, out))
        elif kind == "chain":
            hit = compiled_entry(pass_chain, (rec, vec, vec, out))
        else:
            hit = compiled_entry(pass_kinematics, (Ri, ti, Jw, vec, vec, rec, out))
        self._entries[kind] = hit
        return hit

    # ------------------------------------------------------------------ wrenches
    def _no_sensor_error(self) -> ConfigurationError:
        return ConfigurationError(
            f"{self.description_path}: this Robot has no sensor_frame; pass "
            "sensor_frame=... when loading it to transform sensor wrenches",
            name="sensor_frame",
            value=None,
        )

    def _wrench_args(self, q: Any, w: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Validated (q, w) and ``forwardKinematics(q)`` for :func:`wrench_fk`."""
        q = self._q(q)
        if not (w.__class__ is np.ndarray and w.dtype is _F64 and w.shape == _WRENCH):
            w_in = w
            w = np.asarray(w_in, dtype=np.float64)
            if w.shape != _WRENCH:
                w = as_vector(w_in, name, TASK_ROWS)
        if self._wrench_fast is None:
            raise self._no_sensor_error()
        pin.forwardKinematics(self._model, self._data, q)
        return q, w

    def sensor_to_tcp(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The constant pose of the sensor frame in TCP coordinates, if there is one.

        Returns:
            ``(R_ts (3, 3), p_ts (3,) [m])`` (read-only): the sensor axes and origin in TCP
            axes, H_ts = H_tcp⁻¹ H_sensor, so that R_s = R_tcp R_ts and p_s − p_tcp =
            R_tcp p_ts at every q. None if the two frames hang on different joints (their
            relative pose then depends on q; use :meth:`wrench_sensor_to_world_tcp`).

        Raises:
            ConfigurationError: if the robot has no sensor frame.
        """
        if self._sensor_id is None:
            raise self._no_sensor_error()
        return self._sensor_tcp

    def wrench_sensor_to_world_tcp(self, q: Any, w_sensor: Any) -> np.ndarray:
        """Map a sensor wrench to world axes about the TCP point.

        f = R_s f_s, m = R_s m_s + (p_s − p_tcp) × f, so that J_sensorᵀ [f; R_s m_s] =
        J_tcpᵀ [f; m] (virtual work). One ``forwardKinematics`` and one compiled kernel.

        Args:
            q: joint positions (n,) [rad].
            w_sensor: [f_s; m_s] (6,) [N; Nm] in sensor axes, moment about the sensor origin.

        Returns:
            [f; m] (6,) [N; Nm], world axes, moment about the TCP point. A non-finite reading
            (a faulty sensor) is passed through as NaN/inf so that a supervisor downstream can
            detect it; it is not an error here.

        Raises:
            ConfigurationError: if the robot has no sensor frame or on a bad shape.
        """
        q, w = self._wrench_args(q, w_sensor, "w_sensor")
        _m, _d, Rs, ts, Rt, tt, pl = self._wrench_fast
        return wrench_fk(Rs, ts, Rt, tt, pl, w, True)

    def wrench_world_tcp_to_sensor(self, q: Any, w_world_tcp: Any) -> np.ndarray:
        """Inverse of :meth:`wrench_sensor_to_world_tcp`: what the sensor reads, (6,) [N; Nm].

        Args:
            q: joint positions (n,) [rad].
            w_world_tcp: [f; m] (6,) in world axes, moment about the TCP point.
        """
        w = w_world_tcp
        if not (w.__class__ is np.ndarray and w.shape == _WRENCH and w.dtype is _F64) or not (
            math.isfinite(w @ w)
        ):
            w = as_vector(w, "w_world_tcp", TASK_ROWS)
        q, w = self._wrench_args(q, w, "w_world_tcp")
        _m, _d, Rs, ts, Rt, tt, pl = self._wrench_fast
        return wrench_fk(Rs, ts, Rt, tt, pl, w, False)

    # ------------------------------------------------------------------ variants
    def with_payload(
        self,
        mass: float,
        com: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
        inertia: Any = None,
    ) -> Robot:
        """A copy with an extra rigid payload fixed to the TCP's link (model-mismatch studies).

        The description file is unchanged (``description_path`` still names it); only this
        copy's Pinocchio model carries the payload.

        Args:
            mass: payload mass >= 0 [kg].
            com: payload centre of mass in TCP-frame coordinates (3,) [m].
            inertia: payload inertia about its CoM in TCP axes (3, 3) [kg m²], symmetric positive
                semidefinite; default zero (point mass).

        Returns:
            A new :class:`Robot`; ``payload_mass`` accumulates.
        """
        mass = as_nonnegative(mass, "mass")
        com_arr = as_vector(com, "com", 3)
        if inertia is None:
            I = np.zeros((3, 3))
        else:
            I = as_array(inertia, "inertia", (3, 3))
            if not np.allclose(I, I.T, rtol=0.0, atol=1e-12) or np.linalg.eigvalsh(I)[0] < -1e-12:
                raise ConfigurationError(
                    f"inertia must be symmetric positive semidefinite, got {I.tolist()}",
                    name="inertia",
                    value=I,
                )
        model = pin.Model(self._model)
        frame = model.frames[self._tcp_id]
        joint = frame.parentJoint
        extra = frame.placement.act(pin.Inertia(mass, com_arr, I))
        model.inertias[joint] = model.inertias[joint] + extra
        new = Robot(
            model,
            description_path=self.description_path,
            tcp_frame=self.tcp_frame,
            sensor_frame=self.sensor_frame,
            friction=self.friction,
            q_home=self.q_home,
        )
        new.payload_mass = self.payload_mass + mass
        new.description = self.description
        return new

    def inverse_kinematics(
        self, p: Any, euler_zyx: Any, q0: Any = None, **kwargs: Any
    ) -> np.ndarray:
        """Joint positions reaching TCP position ``p`` and orientation ``euler_zyx``.

        See :func:`vfix.robot.ik.inverse_kinematics` for the keyword arguments.

        Raises:
            IKError: if no solution inside the joint limits is found.
        """
        from vfix.robot.ik import inverse_kinematics

        return inverse_kinematics(self, p, euler_zyx, q0=q0, **kwargs)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # Rebuild on unpickling/deepcopy: the numpy views of Data must point into the new Data.
        return (
            _rebuild_robot,
            (
                self._model,
                str(self.description_path),
                self.tcp_frame,
                self.sensor_frame,
                self.friction,
                self.q_home.tolist(),
                self.payload_mass,
                self.description,
            ),
        )

    def __repr__(self) -> str:
        payload = f", payload_mass={self.payload_mass:g}" if self.payload_mass else ""
        return (
            f"Robot({self.description_path.name!r}, tcp_frame={self.tcp_frame!r}, "
            f"sensor_frame={self.sensor_frame!r}{payload})"
        )


def _rebuild_robot(
    model: pin.Model,
    description_path: str,
    tcp_frame: str,
    sensor_frame: str | None,
    friction: JointFriction,
    q_home: list[float],
    payload_mass: float,
    description: Any = None,
) -> Robot:
    robot = Robot(
        model,
        description_path=description_path,
        tcp_frame=tcp_frame,
        sensor_frame=sensor_frame,
        friction=friction,
        q_home=q_home,
    )
    robot.payload_mass = payload_mass
    robot.description = description
    return robot
