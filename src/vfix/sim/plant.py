"""The simulated robot (plant) on MuJoCo: the ground truth that the controllers act on.

:class:`MujocoPlant` loads the description of an arm of n revolute joints (URDF or MJCF),
advances it one control period ``dt`` per :meth:`MujocoPlant.step` and offers what the
controller may see (:meth:`MujocoPlant.measure`: joint positions, velocities and the
force/torque sensor reading) and ground truth for logs and simulated operators (TCP pose and twist,
applied joint torques).

Modelling choices (see also ``PlantConfig``):

* Integrator ``implicitfast`` at h = dt / substeps (default 1 ms / 2 = 0.5 ms): joint damping
  (viscous friction and the velocity servo's k_v feedback) is integrated implicitly, so the
  time step is not limited by it, at a cost close to explicit Euler (Coriolis derivatives are
  dropped; ``implicit`` keeps them at a higher cost). The remaining explicit dynamics (servo
  integral, ω_c/2 ≈ 314 rad/s at the default 100 Hz: ω h ≈ 0.16; constraint time constants
  2 h; the controllers' loops, <= ~100 rad/s) are well resolved at h = 0.5 ms. Two substeps
  (not 4–5) keep the period cheap (~25 µs, MuJoCo's own cost); ``substeps`` is configurable.
* One period runs in compiled code (:mod:`vfix.sim._mjc`): the servo arithmetic and MuJoCo's
  ``mj_applyFT`` / ``mj_step1`` / ``mj_step2`` / ``mj_objectVelocity`` called from one numba
  kernel instead of ~10 binding calls, bit-identical to the Python-driven period.
* Command ``"torque"``: τ_d (n,) [Nm] held constant over the period (zero-order hold), clipped
  to ±τ_max and applied as generalized forces. Command ``"velocity"``: q̇_ref (n,) [rad/s]
  tracked by a PI joint-velocity servo evaluated at every substep (like a drive's inner loop):
  τ = g_ff + k_v (q̇_ref − q̇) + k_i ∫(q̇_ref − q̇) dt, clipped to ±τ_max with conditional
  integration (anti-windup). The −k_v q̇ term is applied as extra joint damping (implicit,
  unconditionally stable even where the link inertia is tiny); ``g_ff`` (optional) is the
  plant's own bias force qfrc_bias (gravity + Coriolis/centrifugal, payload included). With the
  default gains k_v = ω_c D_ii(q0), k_i = k_v ω_c / 4 (ω_c = 2π · 100 Hz) each joint loop is,
  for the inertia D_ii alone, T(s) = ω_c (s + ω_c/4) / (s + ω_c/2)²: open-loop crossover
  1.03 ω_c, phase margin 76°, closed-loop −3 dB bandwidth 1.24 ω_c, step response
  1 − e^{−ω_c t/2}(1 − ω_c t/2) (10–90 % rise time 1.459/ω_c = 2.3 ms at 100 Hz, overshoot
  e⁻² = 13.5 %, ≈ 16 % after the discretization at h = 0.5 ms). The position-level
  stiffness k_i = D_ii ω_c²/4 is what holds a kinematic (velocity-commanded) fixture against
  the operator and the joint friction; 100 Hz is a typical industrial velocity-loop bandwidth.
* Joint friction (default on): MuJoCo's native per-dof ``dof_damping`` (viscous, τ = −d q̇,
  implicit) and ``dof_frictionloss`` (Coulomb, solved by the constraint solver as a
  velocity-level constraint with force bounded by the friction level: real stiction, a
  torque below it leaves the joint still). The soft-constraint leak of MuJoCo's friction loss
  is removed by the noslip post-solver (``friction_noslip_iterations``). Default values come
  from the description file (URDF ``<dynamics damping friction>``). Note: the controller-side
  model (:class:`vfix.robot.Robot`) uses a smooth friction model, so friction is a realistic
  model mismatch.
* Operator wrench: applied at the TCP point in world axes through ``mj_applyFT`` into
  generalized forces (J_g(q)ᵀ w, with J_g of the TCP point, not the CoM), computed at the
  start of the period and held over its substeps.
* Optional payload: an extra rigid body at the TCP (mass, CoM offset in TCP axes, inertia),
  unknown to the controller's model (model-mismatch tests).
* Joint velocity limits are monitored (``velocity_limit_action``); joint position limits are
  hard stops (MuJoCo limit constraints).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple

import mujoco
import numpy as np

from vfix._jit import compiled_entry
from vfix._validate import as_finite_float, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError, InvalidRobotModel, SimulationError
from vfix.geometry.primitives import nb_wrench_world_to_sensor
from vfix.sim import _mjc
from vfix.sim.sensors import ForceTorqueSensor

__all__ = ["CommandMode", "Measurement", "MujocoPlant", "PlantConfig"]

_log = logging.getLogger(__name__)

CommandMode = Literal["torque", "velocity"]
_INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
}
_VEL_ACTIONS = ("warn", "raise", "ignore")


def _opt_vec(
    value: Any, name: str, n: int | None = None, positive: bool = False
) -> float | tuple[float, ...] | None:
    """None, a scalar (kept as a float: broadcast to the arm's n joints by the plant) or a
    vector as a tuple (of length n if given; a joint vector's length is checked against the
    model by :class:`MujocoPlant`)."""
    if value is None:
        return None
    if np.ndim(value) == 0:
        x = as_finite_float(value, name)
        if n is not None:
            arr = np.full(n, x)
        else:
            arr = np.array([x])
    elif n is not None:
        arr = as_vector(value, name, n)
    else:
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
            raise ConfigurationError(
                f"{name} must be a scalar or a vector of finite numbers, got {value!r}",
                name=name,
                value=value,
            )
    bad = arr <= 0.0 if positive else arr < 0.0
    if np.any(bad):
        allowed = "> 0" if positive else ">= 0"
        raise ConfigurationError(f"{name} must be {allowed}, got {value!r}", name=name, value=value)
    if n is None and np.ndim(value) == 0:
        return float(arr[0])
    return tuple(float(x) for x in arr)


def _joint_vec(value: float | tuple[float, ...], name: str, nj: int) -> np.ndarray:
    """A validated config joint vector (scalar or tuple) as (nj,) for an nj-joint model."""
    if isinstance(value, float):
        return np.full(nj, value)
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (nj,):
        raise ConfigurationError(
            f"{name} must have one entry per joint ({nj}), got {len(value)}: {value!r}",
            name=name,
            value=value,
        )
    return arr


@dataclass(frozen=True)
class PlantConfig:
    """Configuration of :class:`MujocoPlant` (validated; arrays are stored as tuples).

    Attributes:
        dt: control period [s] (> 0), one :meth:`MujocoPlant.step`.
        substeps: MuJoCo steps per control period (>= 1); timestep h = dt / substeps.
        integrator: ``"implicitfast"`` (default), ``"implicit"`` or ``"euler"``.
        gravity: (3,) [m/s²], world frame.
        command_mode: ``"torque"`` (τ_d [Nm]) or ``"velocity"`` (q̇_ref [rad/s]).
        friction: joint friction on (viscous + Coulomb) or off (both zero).
        viscous: per-joint viscous coefficient (n,) or scalar [Nms/rad]; None: description file.
        coulomb: per-joint Coulomb level (n,) or scalar [Nm]; None: description file.
        friction_noslip_iterations: noslip post-solver iterations that remove the soft creep
            of MuJoCo's friction loss (0: off).
        armature: reflected rotor inertia per joint (n,) or scalar [kg m²] added to D(q)
            (default 0, a model mismatch if > 0).
        torque_limits: τ_max (n,) or scalar [Nm]; None: description (URDF ``effort``).
        velocity_limits: q̇_max (n,) or scalar [rad/s]; None: description (URDF ``velocity``)
            or unlimited.
        velocity_limit_action: on |q̇_i| > q̇_max,i: ``"warn"`` (log once per run),
            ``"raise"`` (:class:`~vfix.errors.SimulationError`) or ``"ignore"``; the count is in
            :attr:`MujocoPlant.velocity_limit_violations` either way.
        servo_bandwidth_hz: velocity servo crossover f_c [Hz], ω_c = 2π f_c (gains not given).
        servo_integral_ratio: PI zero over crossover, k_i = k_v · ratio · ω_c (default 1/4).
        servo_kv: explicit k_v (n,) [Nms/rad]; None: k_v = ω_c D_ii(q0) at reset.
        servo_ki: explicit k_i (n,) [Nm/rad]; None: k_v · ratio · ω_c.
        servo_feedforward: add the plant's bias force (gravity + Coriolis) to the servo output.
        payload_mass: extra mass [kg] rigidly attached at the TCP (0: none).
        payload_com: payload centre of mass (3,) [m] in TCP axes relative to the TCP.
        payload_inertia: payload principal inertia (3,) [kg m²] about its CoM, aligned with the
            TCP axes; None: a solid sphere of radius 5 cm.
        tcp_frame: name of the TCP site or body.
        sensor_frame: name of the F/T sensor site or body; if absent from the model, the body
            of the last joint (flange) is used.
    """

    dt: float = 1e-3
    substeps: int = 2
    integrator: Literal["implicitfast", "implicit", "euler"] = "implicitfast"
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    command_mode: CommandMode = "torque"
    friction: bool = True
    viscous: Any = None
    coulomb: Any = None
    friction_noslip_iterations: int = 5
    armature: Any = 0.0
    torque_limits: Any = None
    velocity_limits: Any = None
    velocity_limit_action: Literal["warn", "raise", "ignore"] = "warn"
    servo_bandwidth_hz: float = 100.0
    servo_integral_ratio: float = 0.25
    servo_kv: Any = None
    servo_ki: Any = None
    servo_feedforward: bool = True
    payload_mass: float = 0.0
    payload_com: Any = (0.0, 0.0, 0.0)
    payload_inertia: Any = None
    tcp_frame: str = "tcp"
    sensor_frame: str = "ft_sensor"

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("dt", as_positive(self.dt, "dt"))
        if not isinstance(self.substeps, int | np.integer) or int(self.substeps) < 1:
            raise ConfigurationError(
                f"substeps must be an integer >= 1, got {self.substeps!r}",
                name="substeps",
                value=self.substeps,
            )
        put("substeps", int(self.substeps))
        if self.integrator not in _INTEGRATORS:
            raise ConfigurationError(
                f"integrator must be one of {sorted(_INTEGRATORS)}, got {self.integrator!r}",
                name="integrator",
                value=self.integrator,
            )
        put("gravity", tuple(float(x) for x in as_vector(self.gravity, "gravity", 3)))
        if self.command_mode not in ("torque", "velocity"):
            raise ConfigurationError(
                f"command_mode must be 'torque' or 'velocity', got {self.command_mode!r}",
                name="command_mode",
                value=self.command_mode,
            )
        put("friction", bool(self.friction))
        put("viscous", _opt_vec(self.viscous, "viscous"))
        put("coulomb", _opt_vec(self.coulomb, "coulomb"))
        nsi = self.friction_noslip_iterations
        if not isinstance(nsi, int | np.integer) or int(nsi) < 0:
            raise ConfigurationError(
                f"friction_noslip_iterations must be an integer >= 0, got {nsi!r}",
                name="friction_noslip_iterations",
                value=nsi,
            )
        put("friction_noslip_iterations", int(nsi))
        put("armature", _opt_vec(self.armature, "armature"))
        put("torque_limits", _opt_vec(self.torque_limits, "torque_limits", positive=True))
        put("velocity_limits", _opt_vec(self.velocity_limits, "velocity_limits", positive=True))
        if self.velocity_limit_action not in _VEL_ACTIONS:
            raise ConfigurationError(
                f"velocity_limit_action must be one of {list(_VEL_ACTIONS)}, "
                f"got {self.velocity_limit_action!r}",
                name="velocity_limit_action",
                value=self.velocity_limit_action,
            )
        put("servo_bandwidth_hz", as_positive(self.servo_bandwidth_hz, "servo_bandwidth_hz"))
        put(
            "servo_integral_ratio",
            as_nonnegative(self.servo_integral_ratio, "servo_integral_ratio"),
        )
        put("servo_kv", _opt_vec(self.servo_kv, "servo_kv"))
        put("servo_ki", _opt_vec(self.servo_ki, "servo_ki"))
        put("servo_feedforward", bool(self.servo_feedforward))
        put("payload_mass", as_nonnegative(self.payload_mass, "payload_mass"))
        put("payload_com", tuple(float(x) for x in as_vector(self.payload_com, "payload_com", 3)))
        put("payload_inertia", _opt_vec(self.payload_inertia, "payload_inertia", 3))
        for name in ("tcp_frame", "sensor_frame"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise ConfigurationError(
                    f"{name} must be a non-empty string, got {value!r}", name=name, value=value
                )

    @property
    def timestep(self) -> float:
        """MuJoCo timestep h = dt / substeps [s]."""
        return self.dt / self.substeps

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (JSON-serializable) of all fields."""
        return dataclasses.asdict(self)


class Measurement(NamedTuple):
    """What the controller may see at one sample.

    Attributes:
        t: time [s].
        q: joint positions (n,) [rad].
        dq: joint velocities (n,) [rad/s].
        wrench_sensor: F/T sensor reading (6,) [N, Nm], sensor axes about the sensor origin;
            convert with :meth:`vfix.robot.Robot.wrench_sensor_to_world_tcp`.
    """

    t: float
    q: np.ndarray
    dq: np.ndarray
    wrench_sensor: np.ndarray


def _urdf_velocity_limits(path: Path, joint_names: list[str]) -> np.ndarray | None:
    """``<limit velocity=...>`` of the named joints of a URDF (inf where missing); None if MJCF."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InvalidRobotModel(
            f"description is not valid XML: {path} ({exc})", name="description", value=str(path)
        ) from exc
    if root.tag != "robot":
        return None
    out = np.full(len(joint_names), np.inf)
    index = {n: i for i, n in enumerate(joint_names)}
    for joint in root.iter("joint"):
        i = index.get(joint.get("name", ""))
        lim = joint.find("limit")
        if i is not None and lim is not None and lim.get("velocity") is not None:
            v = float(lim.get("velocity"))
            if v > 0.0:
                out[i] = v
    return out


class _Frame:
    """A named site or body of the MuJoCo model: views of its world position / orientation."""

    def __init__(self, model: mujoco.MjModel, name: str) -> None:
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid >= 0:
            self.objtype = mujoco.mjtObj.mjOBJ_SITE
            self.vel_objtype = mujoco.mjtObj.mjOBJ_SITE
            self.id = sid
            self.body = int(model.site_bodyid[sid])
        else:
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
            if bid < 0:
                raise KeyError(name)
            self.objtype = mujoco.mjtObj.mjOBJ_BODY
            # mjOBJ_BODY velocities refer to the CoM frame; XBODY to the body frame origin
            self.vel_objtype = mujoco.mjtObj.mjOBJ_XBODY
            self.id = bid
            self.body = bid
        self.name = name

    def bind(self, data: mujoco.MjData) -> None:
        if self.objtype == mujoco.mjtObj.mjOBJ_SITE:
            self.pos = data.site_xpos[self.id]
            self.mat = data.site_xmat[self.id]
        else:
            self.pos = data.xpos[self.id]
            self.mat = data.xmat[self.id]


def _vector_property(field: str, doc: str) -> property:
    """A (n,) attribute of MujocoPlant stored in its workspace record's field ``field``."""

    def get(self: MujocoPlant) -> np.ndarray:
        return self._ws[0][field]

    def set_(self: MujocoPlant, value: Any) -> None:
        name = doc.split(" ", 1)[0]
        try:
            v = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(
                f"{name} must be {self.nq} numbers, got {value!r}", name=name, value=value
            ) from exc
        if v.shape != (self.nq,) or np.any(np.isnan(v)) or np.any(v < 0.0):
            raise ConfigurationError(
                f"{name} must be {self.nq} non-negative numbers (inf: no limit), got {value!r}",
                name=name,
                value=value,
            )
        self._ws[0][field] = v

    return property(get, set_, doc=doc)


class MujocoPlant:
    """A fixed-base arm of n revolute joints simulated by MuJoCo, stepped at the control period.

    Joint-space arrays (q, q̇, τ, limits, gains) have n entries, n read from the model
    (``nq``); wrenches and twists are task-space 6-vectors.

    Args:
        description: URDF or MJCF file of a serial arm with n >= 1 hinge joints (URDF: add
            ``<mujoco><compiler balanceinertia="false" boundmass="0" boundinertia="0"
            fusestatic="false"/></mujoco>``; fusestatic is forced off here anyway so fixed
            frames survive).
        config: :class:`PlantConfig` (default: all defaults).
        sensor: the F/T sensor model (default: ideal, no noise/bias/filter); its ``dt`` is set
            to ``config.dt``.

    Raises:
        InvalidRobotModel: not all DOFs hinges (nq = nv = njnt), or the TCP frame is missing.
        ConfigurationError: a joint vector of ``config`` does not have n entries.

    Attributes:
        compiled: run each period in compiled code (:mod:`vfix.sim._mjc`, default True where
            libmujoco is found next to the bindings); False drives the same period from Python
            through the bindings (bit-identical results, ~2x slower; for checks).
        nq: the number of joints n.
        tau_max, dq_max, servo_kv, servo_ki: (n,) limits and servo gains (assignable; in-place
            edits take effect at the next period).
        build_report: for a plant from :meth:`from_robot` of a loaded description, the
            :class:`vfix.sim.description.BuildReport` (locked joints, sites, balanced inertia,
            measured TCP-pose and D(q) differences to the robot); None otherwise.
        self_collision: collisions between links are simulated.
        start_contacts: the contacts found at the last :meth:`reset` of a :meth:`from_robot`
            plant with ``self_collision=True`` (``"body1 - body2 (penetration x mm)"``).

    Example::

        plant = MujocoPlant.builtin(PlantConfig(command_mode="torque"))
        plant.reset(q0)
        plant.step(tau, np.zeros(6))  # tau (n,), operator wrench (6,)
        meas = plant.measure()
    """

    def __init__(
        self,
        description: str | Path,
        config: PlantConfig | None = None,
        *,
        sensor: ForceTorqueSensor | None = None,
        _spec: Any = None,
    ) -> None:
        self.config = config if config is not None else PlantConfig()
        if not isinstance(self.config, PlantConfig):
            raise ConfigurationError(
                f"config must be a PlantConfig, got {type(config).__name__}",
                name="config",
                value=config,
            )
        cfg = self.config
        self.compiled = _mjc.available()
        path = Path(description)
        if not path.is_file():
            raise InvalidRobotModel(
                f"description file not found: {path}", name="description", value=str(path)
            )
        self.description_path = path.resolve()
        self.model = self._compile(path, cfg, _spec)
        # from_robot: self-collision off by default, the contacts of a start posture in
        # collision (reset) and what was built (vfix.sim.description.BuildReport)
        self.self_collision = True
        self.start_contacts: list[str] = []
        self.build_report: Any = None
        m = self.model
        if m.njnt < 1 or m.nv != m.njnt or m.nq != m.njnt:
            raise InvalidRobotModel(
                f"the plant needs n >= 1 hinge joints (nq = nv = njnt), got nq={m.nq}, nv={m.nv}, "
                f"njnt={m.njnt} in {path}",
                name="description",
                value=str(path),
            )
        if any(int(t) != int(mujoco.mjtJoint.mjJNT_HINGE) for t in m.jnt_type):
            raise InvalidRobotModel(
                f"all joints must be revolute (hinge), got types {list(m.jnt_type)} in {path}",
                name="description",
                value=str(path),
            )
        nj = int(m.njnt)
        self.nq = nj
        self._ws = _mjc.new_workspace(nj)  # see _bind; tau_max etc. are views of it
        self.joint_names = [m.joint(i).name for i in range(nj)]
        try:
            self._tcp = _Frame(m, cfg.tcp_frame)
        except KeyError:
            raise InvalidRobotModel(
                f"TCP frame {cfg.tcp_frame!r} is neither a site nor a body of {path}; for a "
                "Robot loaded from this file use MujocoPlant.from_robot(robot), which adds the "
                "robot's TCP and sensor frames as sites",
                name="tcp_frame",
                value=cfg.tcp_frame,
            ) from None
        try:
            self._sensor_frame = _Frame(m, cfg.sensor_frame)
        except KeyError:
            flange = m.body(int(m.jnt_bodyid[m.njnt - 1])).name
            _log.info(
                "sensor frame %r not in %s: using the flange body %r",
                cfg.sensor_frame,
                path.name,
                flange,
            )
            self._sensor_frame = _Frame(m, flange)

        # limits and friction
        self.q_min = m.jnt_range[:, 0].copy()
        self.q_max = m.jnt_range[:, 1].copy()
        limited = m.jnt_limited.astype(bool)
        self.q_min[~limited] = -np.inf
        self.q_max[~limited] = np.inf
        if cfg.torque_limits is not None:
            self.tau_max = _joint_vec(cfg.torque_limits, "torque_limits", nj)
        else:
            tau = np.where(
                m.jnt_actfrclimited.astype(bool),
                np.maximum(np.abs(m.jnt_actfrcrange[:, 0]), np.abs(m.jnt_actfrcrange[:, 1])),
                np.inf,
            )
            self.tau_max = tau.astype(np.float64)
        if cfg.velocity_limits is not None:
            self.dq_max = _joint_vec(cfg.velocity_limits, "velocity_limits", nj)
        else:
            vl = _urdf_velocity_limits(path, self.joint_names)
            self.dq_max = np.full(nj, np.inf) if vl is None else vl
        self.viscous = (
            _joint_vec(cfg.viscous, "viscous", nj)
            if cfg.viscous is not None
            else m.dof_damping.copy()
        )
        self.coulomb = (
            _joint_vec(cfg.coulomb, "coulomb", nj)
            if cfg.coulomb is not None
            else m.dof_frictionloss.copy()
        )
        if cfg.friction:
            m.dof_damping[:] = self.viscous
            m.dof_frictionloss[:] = self.coulomb
        else:
            m.dof_damping[:] = 0.0
            m.dof_frictionloss[:] = 0.0
        h = cfg.timestep
        # stiff, nearly hard friction-loss constraint; noslip removes the remaining leak
        m.dof_solref[:] = (2.0 * h, 1.0)
        m.dof_solimp[:] = (0.9999, 0.9999, 0.001, 0.5, 2.0)
        m.opt.noslip_iterations = cfg.friction_noslip_iterations
        m.dof_armature[:] = _joint_vec(cfg.armature, "armature", nj)
        for field in ("servo_kv", "servo_ki"):  # fail at construction, not at reset
            if getattr(cfg, field) is not None:
                _joint_vec(getattr(cfg, field), field, nj)

        self.data = mujoco.MjData(m)
        self.sensor = sensor if sensor is not None else ForceTorqueSensor()
        self.sensor.set_dt(cfg.dt)
        self.command_mode: CommandMode = cfg.command_mode
        self.dt = cfg.dt
        self.substeps = cfg.substeps
        self.timestep = h
        self.velocity_limit_violations = 0
        self.max_velocity_ratio = 0.0
        self._bind()
        self._reset_done = False
        self._k = 0

    # ------------------------------------------------------------------ construction
    @staticmethod
    def _compile(path: Path, cfg: PlantConfig, spec: Any = None) -> mujoco.MjModel:
        if spec is None:
            try:
                spec = mujoco.MjSpec.from_file(str(path))
            except Exception as exc:  # mujoco raises ValueError with the parser's message
                raise InvalidRobotModel(
                    f"MuJoCo cannot load {path}: {exc}", name="description", value=str(path)
                ) from exc
        spec.compiler.fusestatic = False
        spec.option.timestep = cfg.timestep
        spec.option.integrator = _INTEGRATORS[cfg.integrator]
        spec.option.gravity = list(cfg.gravity)
        if cfg.payload_mass > 0.0:
            MujocoPlant._add_payload(spec, path, cfg)
        try:
            return spec.compile()
        except Exception as exc:
            raise InvalidRobotModel(
                f"MuJoCo cannot compile {path}: {exc}", name="description", value=str(path)
            ) from exc

    @staticmethod
    def _add_payload(spec: Any, path: Path, cfg: PlantConfig) -> None:
        mass = cfg.payload_mass
        inertia = (
            np.array(cfg.payload_inertia)
            if cfg.payload_inertia is not None
            else np.full(3, 0.4 * mass * 0.05**2)
        )
        com = np.array(cfg.payload_com)
        site = None
        for s in spec.sites:
            if s.name == cfg.tcp_frame:
                site = s
        if site is not None:
            parent = site.parent
            Rs = np.zeros(9)
            mujoco.mju_quat2Mat(Rs, np.asarray(site.quat, dtype=np.float64))
            pos = np.asarray(site.pos, dtype=np.float64) + Rs.reshape(3, 3) @ com
            quat = np.asarray(site.quat, dtype=np.float64)
        else:
            parent = spec.body(cfg.tcp_frame)
            if parent is None:
                raise InvalidRobotModel(
                    f"TCP frame {cfg.tcp_frame!r} is neither a site nor a body of {path}",
                    name="tcp_frame",
                    value=cfg.tcp_frame,
                )
            pos = com
            quat = np.array([1.0, 0.0, 0.0, 0.0])
        body = parent.add_body(name="vfix_payload", pos=pos, quat=quat)
        body.mass = mass
        body.inertia = inertia
        body.ipos = np.zeros(3)
        body.explicitinertial = True

    @classmethod
    def builtin(
        cls,
        config: PlantConfig | None = None,
        *,
        sensor: ForceTorqueSensor | None = None,
        name: str = "vfix6",
    ) -> MujocoPlant:
        """A built-in arm, ``vfix6`` or ``vfix7`` (:func:`vfix.robot.builtin_description_path`)."""
        from vfix.robot import builtin_description_path

        return cls(builtin_description_path(name), config, sensor=sensor)

    @classmethod
    def from_robot(
        cls,
        robot: Any,
        config: PlantConfig | None = None,
        *,
        sensor: ForceTorqueSensor | None = None,
        self_collision: bool = False,
    ) -> MujocoPlant:
        """The plant of a :class:`vfix.robot.Robot`: the same arm, joints, frames and limits.

        A robot loaded from a file (``Robot.from_urdf`` / ``from_mjcf``, other than the
        built-in arm) is rebuilt by :func:`vfix.sim.description.build_spec`: resolved mesh
        paths, vfix's compiler options, the robot's locked joints removed at the same
        positions, the TCP and sensor frames as sites (no sensor frame on the robot: the
        plant's sensor is at the TCP), self-collision off unless ``self_collision``; then the
        TCP and sensor poses of plant and robot are compared at five postures and must agree
        to :data:`vfix.sim.description.FK_TOLERANCE` (1e-9), and D(q) is compared
        (:attr:`build_report`; a :class:`~vfix.sim.description.ModelDifferenceWarning` names
        the difference if MuJoCo had to balance an inertia). The built-in arms (and a robot
        built from a bare Pinocchio model) loads its file directly, as before.

        Limits and friction not set in ``config`` are taken from the robot model
        (``tau_max``, ``dq_max``, ``friction.viscous``, ``friction.coulomb``) so plant and
        controller model agree on them; the TCP frame is ``robot.tcp_frame``.

        Args:
            robot: the :class:`vfix.robot.Robot`.
            config: :class:`PlantConfig` (its ``tcp_frame`` / ``sensor_frame`` are replaced
                by the robot's).
            sensor: the F/T sensor model.
            self_collision: keep collisions between the links (default off). With it on,
                :meth:`reset` reports a start posture in collision (the contacts, as a
                warning and in :attr:`start_contacts`).

        Raises:
            InvalidRobotModel: a mesh not found (the message names the fix), a file MuJoCo
                cannot compile, joint order or kinematics that differ from the robot's.
        """
        from vfix.robot.builtin import BUILTIN_ARMS, builtin_description_path

        cfg = config if config is not None else PlantConfig()
        updates: dict[str, Any] = {"tcp_frame": getattr(robot, "tcp_frame", cfg.tcp_frame)}
        if getattr(robot, "sensor_frame", None):
            updates["sensor_frame"] = robot.sensor_frame
        for field, attr in (("torque_limits", "tau_max"), ("velocity_limits", "dq_max")):
            value = getattr(robot, attr, None)
            # unlimited (inf) entries: leave the field to the description file
            if getattr(cfg, field) is None and value is not None and np.all(np.isfinite(value)):
                updates[field] = np.asarray(value, dtype=np.float64)
        fr = getattr(robot, "friction", None)
        if fr is not None:
            if cfg.viscous is None:
                updates["viscous"] = np.asarray(fr.viscous, dtype=np.float64)
            if cfg.coulomb is None:
                updates["coulomb"] = np.asarray(fr.coulomb, dtype=np.float64)
        path = Path(robot.description_path)
        builtin = {builtin_description_path(name) for name in BUILTIN_ARMS}
        rebuild = getattr(robot, "description", None) is not None and (
            path.resolve() not in builtin or bool(robot.description.locked)
        )
        if rebuild:
            from vfix.sim import description as build

            spec, report = build.build_spec(robot, self_collision=self_collision)
            updates["tcp_frame"] = report.tcp_site
            updates["sensor_frame"] = report.sensor_site
            plant = cls(path, dataclasses.replace(cfg, **updates), sensor=sensor, _spec=spec)
            plant.self_collision = bool(self_collision)
            plant.build_report = report
            build.warn_difference(report, str(path))
        else:
            plant = cls(path, dataclasses.replace(cfg, **updates), sensor=sensor)
        names = getattr(robot, "joint_names", None)
        if names is not None and list(names) != plant.joint_names:
            raise InvalidRobotModel(
                f"joint order differs between Pinocchio {list(names)} and MuJoCo "
                f"{plant.joint_names} for {robot.description_path}",
                name="joint_names",
                value=plant.joint_names,
            )
        return plant

    def _bind(self) -> None:
        d = self.data
        self._qpos = d.qpos
        self._qvel = d.qvel
        self._qfrc_applied = d.qfrc_applied
        self._qfrc_bias = d.qfrc_bias
        self._tcp.bind(d)
        self._sensor_frame.bind(d)
        # the per-period state lives in one workspace that the compiled period (vfix.sim._mjc)
        # reads and writes (a record, vfix.sim._mjc.plant_workspace_dtype); the attributes below
        # are views of its fields
        self._ws_py = _mjc.records(self._ws)  # the Python-driven period's view
        r = self._ws_py[0]
        self._tau_op, self._w_op = r.tau_op, r.w_op
        self._tau, self._tau_sum = r.tau, r.tau_sum
        self._qvel_ref, self._integ = r.qvel_ref, r.integ
        self._held, self._saturated = r.held, r.sat
        self._twist = r.twist
        self._truth_p, self._truth_R = r.p, r.R
        self._truth_v, self._truth_omega = r.v, r.omega
        self._truth = _mjc.truth_view(self._ws)
        self._w_sensor = r.w_sensor
        self._dof_damping = self.model.dof_damping
        self._viscous_active = r.viscous
        self._viscous_active[:] = self.model.dof_damping
        self._warn_badqacc = d.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)]
        self._fn = _mjc.function_table()
        self._period_entry = None  # see step
        r.velocity = int(self.command_mode == "velocity")
        r.substeps = self.substeps
        r.feedforward = int(bool(self.config.servo_feedforward))
        r.body = self._tcp.body
        r.objtype = int(self._tcp.vel_objtype)
        r.objid = self._tcp.id
        r.fresh = 1  # step() requires reset(), which leaves mj_step1 done

    tau_max = _vector_property("tau_max", "tau_max (n,) [Nm]: joint torque limits.")
    dq_max = _vector_property("dq_max", "dq_max (n,) [rad/s]: joint velocity limits (inf: none).")
    servo_kv = _vector_property("kv", "servo_kv (n,) [Nm s/rad]: velocity-servo P gains.")
    servo_ki = _vector_property("ki", "servo_ki (n,) [Nm/rad]: velocity-servo I gains.")

    # ------------------------------------------------------------------ run-time API
    @property
    def t(self) -> float:
        """Simulated time [s] (k · dt after k steps since reset)."""
        return self._k * self.dt

    @property
    def q(self) -> np.ndarray:
        """Joint positions (n,) [rad] (copy)."""
        return self._qpos.copy()

    @property
    def dq(self) -> np.ndarray:
        """Joint velocities (n,) [rad/s] (copy)."""
        return self._qvel.copy()

    def reset(self, q0: Any, dq0: Any = None) -> None:
        """Set the state, time 0, zero integrators/forces, and reset the sensor.

        With auto servo gains (``servo_kv`` None) the gains are computed from D(q0) here.

        Args:
            q0: joint positions (n,) [rad], inside the joint limits.
            dq0: joint velocities (n,) [rad/s] (default zeros).

        Raises:
            ConfigurationError: bad shape, non-finite, or q0 outside the joint limits.
        """
        q = as_vector(q0, "q0", self.nq)
        dq = np.zeros(self.nq) if dq0 is None else as_vector(dq0, "dq0", self.nq)
        tol = 1e-9
        if np.any(q < self.q_min - tol) or np.any(q > self.q_max + tol):
            raise ConfigurationError(
                f"q0 must lie inside the joint limits [{self.q_min.tolist()}, "
                f"{self.q_max.tolist()}], got {q.tolist()}",
                name="q0",
                value=q0,
            )
        m, d = self.model, self.data
        m.dof_damping[:] = self._viscous_active  # the velocity servo adds k_v per substep
        mujoco.mj_resetData(m, d)
        d.qpos[:] = q
        d.qvel[:] = dq
        mujoco.mj_forward(m, d)
        if self.build_report is not None and self.self_collision:
            from vfix.sim.description import contact_report, warn_start_contacts

            self.start_contacts = contact_report(m, d)
            if self.start_contacts:
                warn_start_contacts(self.start_contacts, q, str(self.description_path))
        self._k = 0
        self._maddr, self._daddr = m._address, d._address
        self._tau[:] = 0.0
        self._tau_op[:] = 0.0
        self._w_op[:] = 0.0
        self._qvel_ref[:] = 0.0
        self._integ[:] = 0.0
        self._badqacc_count = int(self._warn_badqacc.number)
        self.velocity_limit_violations = 0
        self.max_velocity_ratio = 0.0
        self._vel_warned = False
        self.sensor.reset()
        self._compute_servo_gains()
        self._truth_update()
        self._reset_done = True

    def _compute_servo_gains(self) -> None:
        cfg = self.config
        wc = 2.0 * math.pi * cfg.servo_bandwidth_hz
        if cfg.servo_kv is not None:
            kv = _joint_vec(cfg.servo_kv, "servo_kv", self.nq)
        else:
            D = np.zeros((self.nq, self.nq))
            mujoco.mj_fullM(self.model, self.data, D)
            kv = wc * np.diag(D).copy()
        ki = (
            _joint_vec(cfg.servo_ki, "servo_ki", self.nq)
            if cfg.servo_ki is not None
            else kv * (cfg.servo_integral_ratio * wc)
        )
        self.servo_kv = kv
        self.servo_ki = ki

    def mass_matrix(self) -> np.ndarray:
        """Plant (true) joint-space inertia D(q) (n, n) [kg m²] at the current state."""
        D = np.zeros((self.nq, self.nq))
        mujoco.mj_fullM(self.model, self.data, D)
        return D

    def step(self, command: Any, wrench_op_world: Any) -> None:
        """Advance one control period dt.

        Args:
            command: τ_d (n,) [Nm] (``"torque"``) or q̇_ref (n,) [rad/s] (``"velocity"``).
            wrench_op_world: operator wrench [f; m] (6,) [N, Nm], world axes, about the TCP
                point, held over the period.

        Raises:
            SimulationError: not reset, a non-finite input, a diverged state (NaN/inf or
                MuJoCo's bad-acceleration reset), or a velocity limit exceeded with
                ``velocity_limit_action="raise"``.
        """
        if not self._reset_done:
            raise SimulationError("MujocoPlant.step called before reset(q0)")
        cmd = np.asarray(command, dtype=np.float64)
        w = np.asarray(wrench_op_world, dtype=np.float64)
        if cmd.shape != (self.nq,) or w.shape != (_mjc.WRENCH,):
            raise SimulationError(
                f"command must have shape ({self.nq},) and wrench_op_world ({_mjc.WRENCH},), "
                f"got {cmd.shape} and {w.shape}"
            )
        if self._fn is not None and self.compiled:
            if not (cmd.flags.c_contiguous and w.flags.c_contiguous):
                cmd, w = np.ascontiguousarray(cmd), np.ascontiguousarray(w)
            args = (self._fn, self._maddr, self._daddr, *self._period_args(cmd, w, self._ws))
            entry = self._period_entry
            if entry is None:  # the kernel's machine code for this plant's argument types: the
                # dispatcher would type 16 arguments per period, the workspace record slowly
                entry = self._period_entry = compiled_entry(_mjc.period, args)
            ratio = entry(*args)
        else:
            ratio = _mjc.period_py(*_mjc.PYTHON_CALLS, (self.model, self.data),
                                   *self._period_args(cmd, w, self._ws_py))  # fmt: skip
        if ratio == -2.0:
            self._raise_bad_input(cmd, w)
        self._k += 1
        self._check(ratio)

    def _period_args(self, cmd: np.ndarray, w: np.ndarray, ws: np.ndarray) -> tuple:
        """The arguments of :func:`vfix.sim._mjc.period_with` after the MuJoCo context (``ws``:
        the workspace, or its record-array view for the Python-driven period)."""
        return (
            self.timestep,
            cmd,
            w,
            ws,
            self._qpos,
            self._qvel,
            self._qfrc_applied,
            self._qfrc_bias,
            self._dof_damping,
            self._tcp.pos,
            self._tcp.mat,
            self._sensor_frame.pos,
            self._sensor_frame.mat,
        )

    def _raise_bad_input(self, cmd: np.ndarray, w: np.ndarray) -> None:
        raise SimulationError(
            f"non-finite plant input at t={self.t:.6f} s: command={cmd.tolist()}, "
            f"wrench_op_world={w.tolist()}"
        )

    def _truth_update(self) -> None:
        """TCP truth of the current state into the workspace (:func:`vfix.sim._mjc.truth_with`,
        what the period does at its end)."""
        tcp, sf = self._tcp, self._sensor_frame
        args = (tcp.pos, tcp.mat, sf.pos, sf.mat)
        if self._fn is not None and self.compiled:
            _mjc.truth(self._fn, self._maddr, self._daddr, self._ws, *args)
        else:
            _mjc.truth_py(_mjc.PYTHON_CALLS[3], (self.model, self.data), self._ws_py, *args)

    def _check(self, ratio: float) -> None:
        """Act on the state check of a period (−1: diverged; else max |q̇|/q̇_max)."""
        if ratio < 0.0:
            raise SimulationError(
                f"plant state diverged at t={self.t:.6f} s: q={self._qpos.tolist()}, "
                f"dq={self._qvel.tolist()}"
            )
        nbad = int(self._warn_badqacc.number)
        if nbad != self._badqacc_count:
            self._badqacc_count = nbad
            raise SimulationError(
                f"MuJoCo reported a bad acceleration (mjWARN_BADQACC) at t={self.t:.6f} s: "
                "the state diverged and was reset by MuJoCo"
            )
        if ratio > self.max_velocity_ratio:
            self.max_velocity_ratio = ratio
        if ratio > 1.0:
            self.velocity_limit_violations += 1
            action = self.config.velocity_limit_action
            if action == "raise":
                raise SimulationError(
                    f"joint velocity limit exceeded at t={self.t:.6f} s: dq={self._qvel.tolist()}"
                    f", dq_max={self.dq_max.tolist()}"
                )
            if action == "warn" and not self._vel_warned:
                self._vel_warned = True
                _log.warning(
                    "joint velocity limit exceeded at t=%.4f s (max |dq|/dq_max = %.3f)",
                    self.t,
                    ratio,
                )

    def measure(self) -> Measurement:
        """What the controller may see: ``Measurement(t, q, dq, wrench_sensor)``.

        The F/T reading is the last applied operator wrench transmitted to the sensor
        (:func:`vfix.sim.sensors.sensor_wrench_from_world` at the current pose), passed through
        the sensor model.
        """
        t = self._k * self.dt  # == self.t
        # the transmitted wrench at the current pose was computed by the last period (or reset)
        return Measurement(
            t, self._qpos.copy(), self._qvel.copy(), self.sensor.sample(t, self._w_sensor)
        )

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """True TCP pose: position p (3,) [m] and orientation R (3, 3), world frame (copies)."""
        return self._tcp.pos.copy(), self._tcp.mat.reshape(3, 3).copy()

    def sensor_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """True F/T-sensor frame pose: origin (3,) [m] and orientation (3, 3), world frame."""
        sf = self._sensor_frame
        return sf.pos.copy(), sf.mat.reshape(3, 3).copy()

    def tcp_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """True TCP twist: linear v (3,) [m/s] of the TCP point and ω (3,) [rad/s], world axes."""
        mujoco.mj_objectVelocity(
            self.model, self.data, self._tcp.vel_objtype, self._tcp.id, self._twist, 0
        )
        return self._twist[3:].copy(), self._twist[:3].copy()

    def truth_into(
        self, p_out: np.ndarray, R_out: np.ndarray, v_out: np.ndarray, omega_out: np.ndarray
    ) -> None:
        """Write the true TCP pose and twist into given arrays ((3,), (3, 3), (3,), (3,)).

        Same values as :meth:`tcp_pose` and :meth:`tcp_velocity` without allocating (the
        runner writes them straight into its log rows).
        """
        p_out[:] = self._truth_p
        R_out[:] = self._truth_R
        v_out[:] = self._truth_v
        omega_out[:] = self._truth_omega

    def truth_vector(self) -> np.ndarray:
        """The TCP truth of the current state as one read-only view (18,).

        Layout: p (3,) [m], R (9,) row-major, v (3,) [m/s], ω (3,) [rad/s] (world axes), the
        values of :meth:`truth_into`; valid until the next :meth:`step` or :meth:`reset`.
        """
        v = self._truth.view()
        v.flags.writeable = False
        return v

    def joint_torque(self) -> np.ndarray:
        """Applied actuator torque (n,) [Nm] of the last period (mean over its substeps)."""
        return self._tau.copy()

    def operator_wrench(self) -> np.ndarray:
        """Operator wrench (6,) applied during the last period (world axes, about the TCP)."""
        return self._w_op.copy()

    def true_sensor_wrench(self) -> np.ndarray:
        """Noise-free transmitted wrench (6,) at the sensor (sensor axes), current pose."""
        sf = self._sensor_frame
        out = np.zeros(_mjc.WRENCH)
        nb_wrench_world_to_sensor(sf.mat, sf.pos, self._tcp.pos, self._w_op, out)
        return out

    def info(self) -> dict[str, Any]:
        """JSON-friendly description: file, config, limits, friction, servo gains, and for a
        :meth:`from_robot` plant of a description file its :attr:`build_report`."""
        return {
            "description": str(self.description_path),
            "config": self.config.to_dict(),
            "joint_names": list(self.joint_names),
            "tau_max": self.tau_max.tolist(),
            "dq_max": [float(x) for x in self.dq_max],
            "viscous": self.viscous.tolist(),
            "coulomb": self.coulomb.tolist(),
            "servo_kv": self.servo_kv.tolist(),
            "servo_ki": self.servo_ki.tolist(),
            "timestep": self.timestep,
            # from_robot of a description file: what was built and how it matches the robot
            "build": None if self.build_report is None else self.build_report.to_dict(),
        }
