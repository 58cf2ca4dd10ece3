"""Factories turning scenario tables into library objects (used by :mod:`vfix.scenarios.scenario`).

Every table's keys are the keyword arguments of the class it builds (see docs/scenarios.md);
:func:`vfix.scenarios.construct.construct` validates them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError, IKError, ScenarioError
from vfix.scenarios.construct import construct, parameters_of
from vfix.scenarios.reader import Table
from vfix.sim.trajectory import Trajectory

__all__ = [
    "GEOMETRY_TYPES",
    "OPERATOR_TYPES",
    "TRAJECTORY_TYPES",
    "build_forbidden_region",
    "build_guidance",
    "build_manifold",
    "build_operators",
    "build_plant",
    "build_robot",
    "build_supervisor",
    "start_configuration",
]

# upper bounds of resolution keys of the geometry constructors (cost grows with them)
_KEY_LIMITS = {"subdivisions": 1000}
# keys of a [[manifold]] table that belong to the region, not to the geometry constructor
_PATCH_KEYS = ("type", "name", "feasible_side", "motion")


def _geometry_types() -> dict[str, Any]:
    from vfix import geometry as g

    types = {
        "line": g.Line,
        "circle": g.Circle,
        "helix": g.Helix,
        "spline": g.CubicSplineCurve,
        "plane": g.Plane,
        "sphere": g.Sphere,
        "cylinder": g.Cylinder,
        "paraboloid": g.Paraboloid,
        "revolution": g.RevolutionSurface,
        "bspline": g.BSplineSurface,
        "piecewise_cubic": g.PiecewiseCubicCurve,
    }
    # the paper's (36): Paraboloid.paper() is the compiled parametrization (fastest projection)
    types["paper_paraboloid"] = g.Paraboloid.paper
    return types


GEOMETRY_TYPES = (
    "line", "circle", "helix", "spline", "plane", "sphere", "cylinder", "paraboloid",
    "revolution", "bspline", "paper_paraboloid", "piecewise_cubic", "fit",
)  # fmt: skip
TRAJECTORY_TYPES = ("waypoints", "circle", "constant", "manifold_waypoints")
OPERATOR_TYPES = ("hand", "push", "constant", "link_push")


def build_manifold(t: Table) -> Any:
    """A curve or surface from a ``[[manifold]]`` table (``type`` + constructor keys, or
    ``type = "fit"``: fitted to a data file, :mod:`vfix.scenarios.fit`)."""
    types = _geometry_types()
    kind = t.str("type", choices=sorted([*types, "fit"]))
    if kind == "fit":
        from vfix.scenarios.fit import build_fit

        return build_fit(t, build_manifold)
    for key in _PATCH_KEYS[1:]:
        if key in t:
            t.raw(key)
    for key, limit in _KEY_LIMITS.items():
        v = t.data.get(key)
        if isinstance(v, int | float) and not isinstance(v, bool) and v > limit:
            raise t.error(key, f"= {v!r} is more than {limit} (building it would take too long)", v)
    return construct(types[kind], t, skip=_PATCH_KEYS)


def _description_keys(t: Table, scenario_file: Path) -> tuple[Path, dict[str, Any]]:
    """``path`` (or ``file``), ``package_dirs``, ``locked_joints`` of ``[robot]`` (paths relative
    to the scenario file) → (description file, keyword arguments of ``Robot.from_urdf``)."""

    def here(value: str) -> Path:
        p = Path(value).expanduser()
        return p if p.is_absolute() else (scenario_file.parent / p).resolve()

    if "path" in t and "file" in t:
        raise t.error("file", "and 'path' are both given: keep 'path' (file is its old name)")
    file = here(t.str("path" if "path" in t else "file"))
    dirs = t.raw("package_dirs", [])
    if isinstance(dirs, str):
        dirs = [dirs]
    if not isinstance(dirs, list) or not all(isinstance(d, str) for d in dirs):
        raise t.error("package_dirs", f"must be a list of directory names, got {dirs!r}", dirs)
    locked = t.raw("locked_joints", None)
    if locked is not None:
        names_ok = isinstance(locked, list) and all(isinstance(n, str) for n in locked)
        table_ok = isinstance(locked, dict) and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in locked.values()
        )
        if not (names_ok or table_ok):
            raise t.error(
                "locked_joints",
                "must be a list of joint names or a table {joint = position [rad or m]}, got "
                f"{locked!r}",
                locked,
            )
    return file, {"package_dirs": [here(d) for d in dirs], "locked_joints": locked}


def _builtin_robot(t: Table, tcp: str, sensor: str | None, friction_scale: float) -> Any:
    """``model = "builtin"``: the arm ``name`` (default vfix6), mounted at ``base_position``,
    ``base_rpy`` (:mod:`vfix.scenarios.robots`), with the frames and friction scale of
    ``[robot]``."""
    from vfix.robot import Robot
    from vfix.robot.builtin import BUILTIN_ARMS, builtin_arm
    from vfix.scenarios.robots import DEFAULT_ROBOT, mounted_description

    name = t.str("name", DEFAULT_ROBOT, choices=BUILTIN_ARMS)
    base = t.vector("base_position", 3, None)
    rpy = t.vector("base_rpy", 3, None)
    arm = builtin_arm(name)
    mounted = base is not None or rpy is not None
    path = (
        mounted_description(
            name, np.zeros(3) if base is None else base, np.zeros(3) if rpy is None else rpy
        )
        if mounted
        else arm.description_path
    )
    kw: dict[str, Any] = {
        "tcp_frame": tcp if "tcp_frame" in t else arm.tcp_frame,
        "sensor_frame": sensor or arm.sensor_frame,
        "q_home": arm.q_home,
    }
    robot = Robot.from_urdf(path, **kw)
    if friction_scale != 1.0:
        robot = Robot.from_urdf(path, friction=robot.friction.scaled(friction_scale), **kw)
    return robot


def build_robot(t: Table, scenario_file: Path) -> tuple[Any, dict[str, Any]]:
    """The controller's robot model and the start specification from ``[robot]``."""
    from vfix.robot import Robot

    model = t.str("model", "builtin", choices=("builtin", "urdf", "mjcf"))
    tcp = t.str("tcp_frame", "tcp")
    sensor = t.str("sensor_frame", None)
    friction_scale = t.float("friction_scale", 1.0, min=0.0)
    try:
        if model == "builtin":
            robot = _builtin_robot(t, tcp, sensor, friction_scale)
        else:
            file, description = _description_keys(t, scenario_file)
            # documented default: without a sensor frame the F/T sensor sits at the TCP
            description["sensor_frame"] = sensor if sensor is not None else tcp
            load = Robot.from_urdf if model == "urdf" else Robot.from_mjcf
            robot = load(file, tcp_frame=tcp, **description)
            if friction_scale != 1.0:
                robot = load(
                    file,
                    tcp_frame=tcp,
                    friction=robot.friction.scaled(friction_scale),
                    **description,
                )
        payload = t.float("model_payload_mass", 0.0, min=0.0)
        if payload > 0.0:
            robot = robot.with_payload(payload, com=t.vector("model_payload_com", 3, np.zeros(3)))
    except ConfigurationError as exc:
        raise ScenarioError(str(exc), file=t.file, key=t.key("model"), value=exc.value) from exc
    start = {
        "q0": t.vector("q0", None, None),
        "position": t.vector("start_position", 3, None),
        "orientation": t.vector("start_orientation", 3, None),
        # the null-space rest posture of a redundant arm (build_null_space)
        "rest_posture": t.vector("rest_posture", None, None),
    }
    t.finish()
    if start["q0"] is None and start["position"] is None:
        raise t.error(None, "give either q0 or start_position (+ start_orientation)")
    pose_given = start["position"] is not None or start["orientation"] is not None
    if start["q0"] is not None and pose_given:
        raise t.error(
            "q0",
            "and start_position/start_orientation are both given: keep one of them (q0 is the "
            "joint configuration, start_position/start_orientation the TCP pose it is solved from)",
        )
    return robot, start


def start_configuration(
    robot: Any, start: dict[str, Any], top: Table, file_robot: dict[str, Any] | None = None
) -> np.ndarray:
    """q0 from the file, or the IK solution of the start pose.

    ``file_robot``: the file's own ``[robot]`` table when the run is on another arm
    (``--robot``, :func:`vfix.scenarios.robots.select_robot`); a ``q0`` of that arm's length
    is then turned into its TCP pose, solved on ``robot``. A redundant arm's start is the IK
    solution from its ``rest_posture`` (else ``q_home``), then the default search.
    """
    q0 = start["q0"]
    position, orientation = start["position"], start["orientation"]
    if q0 is not None:
        if q0.shape[0] == robot.nq:
            return q0
        if file_robot is None:
            raise top.error(
                "robot.q0",
                f"has {q0.shape[0]} joints, the robot has {robot.nq} "
                f"({', '.join(robot.joint_names)}): "
                "give q0 with one value per joint, or the start as a TCP pose "
                "(start_position + start_orientation)",
                q0.tolist(),
            )
        position, orientation = _file_robot_pose(file_robot, q0, top.file)
    if orientation is None:
        raise top.error("robot.start_orientation", "is required with start_position")
    name = Path(str(robot.description_path)).stem
    try:
        return _solve_start(robot, position, orientation, start.get("rest_posture"))
    except IKError as exc:
        raise ScenarioError(
            f"start pose p = {np.round(position, 4).tolist()} m, euler_zyx = "
            f"{np.round(orientation, 4).tolist()} rad is not reachable by the robot {name!r} "
            f"({robot.nq} joints; check it with `vfix reach`, or move the start or the robot's "
            f"base_position): {exc}",
            file=top.file,
            key="robot.start_position",
        ) from exc


def _file_robot_pose(file_robot: dict[str, Any], q0: np.ndarray, file: str) -> tuple:
    """The TCP pose ``(p (3,) [m], euler_zyx (3,) [rad])`` of the file's own arm at ``q0``."""
    table = {
        k: v for k, v in file_robot.items() if k not in ("start_position", "start_orientation")
    }
    table["q0"] = [float(x) for x in q0]
    own, _ = build_robot(Table(table, file, "robot"), Path(file))
    if own.nq != q0.shape[0]:
        raise ScenarioError(
            f"has {q0.shape[0]} joints, the file's own arm {own.nq}",
            file=file,
            key="robot.q0",
            value=q0.tolist(),
        )
    return own.fk(q0)[0], own.output(q0)[3:]


def _solve_start(robot: Any, position: Any, orientation: Any, rest: Any = None) -> np.ndarray:
    """IK of the start pose; a redundant arm first from its rest posture (``[robot]
    rest_posture``, else its ready posture ``q_home``: the solution the null space keeps), then
    the default search (nearest to q_home)."""
    if robot.nq > 6:
        seed = robot.q_home if rest is None or len(rest) != robot.nq else rest
        try:
            return np.asarray(robot.inverse_kinematics(position, orientation, q0=seed), float)
        except IKError:
            pass
    return np.asarray(robot.inverse_kinematics(position, orientation), float)


def _sensor_faults(t: Table) -> list[Any]:
    """``[[plant.sensor.faults]]``: tables ``{kind, start, duration}`` → SensorFault list."""
    from vfix.sim.sensors import SensorFault

    faults = []
    for ft in t.tables("faults"):
        kind = ft.str("kind", choices=("stale", "dropout", "nan"))
        start = ft.float("start", min=0.0)
        duration = ft.float("duration", min=0.0, strict_min=True)
        ft.finish()
        faults.append(SensorFault(kind, start, start + duration))
    return faults


def build_plant(t: Table, robot: Any, command_mode: str, seed: int) -> Any:
    """The MuJoCo plant from ``[plant]`` (PlantConfig keys) and ``[plant.sensor]``."""
    from vfix.sim import ForceTorqueSensor, MujocoPlant, PlantConfig

    sensor_table = t.table("sensor", None) if "sensor" in t else Table({}, t.file, t.key("sensor"))
    extra_sensor: dict[str, Any] = {"seed": seed} if "seed" not in sensor_table else {}
    if "fault_hook" in sensor_table:
        raise sensor_table.error("fault_hook", "is a Python callable: set it through the API")
    if "faults" in sensor_table:
        extra_sensor["faults"] = _sensor_faults(sensor_table)
    sensor = construct(ForceTorqueSensor, sensor_table, skip=("faults",), extra=extra_sensor)
    if "command_mode" in t:
        raise t.error("command_mode", "is set by the controller, remove it")
    for key, have in (("tcp_frame", robot.tcp_frame), ("sensor_frame", robot.sensor_frame)):
        if key in t and t.data[key] != have:
            raise t.error(
                key,
                f"= {t.data[key]!r} differs from the robot model's {have!r}: set it in [robot] "
                "(plant and controller must use the same frame)",
                t.data[key],
            )
    extra = {"command_mode": command_mode, "tcp_frame": robot.tcp_frame}
    if getattr(robot, "sensor_frame", None):
        extra["sensor_frame"] = robot.sensor_frame
    self_collision = t.bool("self_collision", False)
    config = construct(PlantConfig, t, skip=("sensor", "self_collision"), extra=extra)
    # from_robot: limits and friction not set in [plant] come from the robot model's file
    # (and its friction_scale), so plant and controller model agree on them by default
    return MujocoPlant.from_robot(robot, config, sensor=sensor, self_collision=self_collision)


class ManifoldWaypoints(Trajectory):
    """A hand target that moves through waypoints given in manifold parameters θ.

    The target is σ_t(θ(t)) + offset · e_n(θ(t)), with θ(t) rest-to-rest between the waypoints
    (a :class:`vfix.sim.WaypointTrajectory` in parameter space) and e_n the surface normal or
    the curve's e_⊥; a non-zero ``normal_offset`` [m] makes the hand press along the normal.
    The velocity is σ_θ θ̇(t) (plus the offset's rate, by a central difference).

    On the built-in (compiled) curves and surfaces without offset the target is compiled
    (``compiled``, :func:`vfix.sim.trajectory.compiled_manifold_target`): the hand model
    evaluates it inside its kernel, :meth:`evaluate_flat` in one compiled call, and
    :meth:`evaluate` returns the same values as arrays.

    Args:
        manifold: a vfix.geometry curve or surface.
        theta: waypoints (N, k) in the manifold's parameters.
        durations: segment durations [s], scalar or (N-1,).
        profile: ``"minimum_jerk"`` or ``"linear"``.
        start_time: [s].
        normal_offset: [m] along e_⊥ (signed).
        normalized: if True, θ is given as fractions in [0, 1] of the manifold's domain
            (convenient for splines parametrized by chord length).
    """

    def __init__(
        self,
        manifold: Any,
        theta: Any,
        durations: Any,
        profile: str = "minimum_jerk",
        start_time: float = 0.0,
        normal_offset: float = 0.0,
        normalized: bool = False,
    ) -> None:
        from vfix import sim
        from vfix.sim.trajectory import compiled_manifold_target

        th = np.atleast_2d(np.asarray(theta, dtype=float))
        k = int(manifold.k)
        if k == 1 and th.shape[0] == 1:
            th = th.T
        if th.ndim != 2 or th.shape[1] != k or th.shape[0] < 2:
            raise ConfigurationError(
                f"theta must have shape (N >= 2, {k}), got {np.shape(theta)}",
                name="theta",
                value=theta,
            )
        if normalized:
            dom = np.asarray(manifold.domain, dtype=float)
            if not np.all(np.isfinite(dom)):
                raise ConfigurationError(
                    f"normalized theta needs a bounded domain, got {dom.tolist()}",
                    name="normalized",
                    value=normalized,
                )
            th = dom[:, 0] + th * (dom[:, 1] - dom[:, 0])
        pts = np.zeros((th.shape[0], 3))
        pts[:, :k] = th
        self._param = sim.WaypointTrajectory(
            pts, durations=durations, profile=profile, start_time=start_time
        )
        self.manifold = manifold
        self.k = k
        self.offset = float(normal_offset)
        self.duration = self._param.duration
        overridden = any(
            getattr(type(self), name) is not getattr(ManifoldWaypoints, name)
            for name in ("evaluate", "evaluate_flat")
        )
        self.compiled = (
            None if self.offset or overridden else compiled_manifold_target(manifold, self._param)
        )
        self._fast = None if self.compiled is None else self.compiled.flat()

    def _point(self, t: float) -> np.ndarray:
        return self.evaluate(t)[0]

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(p, v)`` at time t [s]: σ(θ(t)) (+ offset) (3,) [m] and its rate (3,) [m/s]."""
        if self._fast is not None:
            f = self._fast(t)
            return np.array(f[:3]), np.array(f[3:])
        return self._evaluate_py(t)

    def evaluate_flat(self, t: float) -> tuple[float, float, float, float, float, float]:
        """``(p_x, p_y, p_z, v_x, v_y, v_z)`` at time t [s] (see :meth:`evaluate`)."""
        if self._fast is not None:
            return self._fast(t)
        p, v = self._evaluate_py(t)
        return (*p.tolist(), *v.tolist())

    def _evaluate_py(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Generic path through ``manifold.derivatives`` (any geometry, with the offset)."""
        pth, vth = self._param.evaluate(t)
        if self.k == 1:
            th = float(pth[0])
            d = self.manifold.derivatives(th)
            p, v = d[0], d[1] * float(vth[0])
        else:
            jet = self.manifold.derivatives(pth[:2])
            p, v = jet.p, vth[:2] @ jet.d1
        if self.offset:
            # the offset's own rate (normal turning) by a central difference: rarely used
            h = 1e-5

            def normal(s: float) -> np.ndarray:
                th_s = self._param.evaluate(s)[0][: self.k]
                if self.k == 1:
                    return self.manifold.frame_jet(float(th_s[0]))[0][:, 1]
                return self.manifold.normal_at(th_s)

            p = p + self.offset * normal(t)
            v = v + self.offset * (normal(t + h) - normal(t - h)) / (2 * h)
        return np.array(p, dtype=float), np.array(v, dtype=float)

    def position(self, t: float) -> np.ndarray:
        """Target position (3,) [m] at time t [s]."""
        return self._point(t)


def _trajectory(t: Table, manifolds: list[Any]) -> Any:
    from vfix import sim

    kind = t.str("type", choices=TRAJECTORY_TYPES)
    if kind == "manifold_waypoints":
        which = t.int("manifold", 0, min=0)
        if which >= len(manifolds):
            raise t.error("manifold", f"index {which} out of range ({len(manifolds)} manifolds)")
        return construct(
            ManifoldWaypoints, t, skip=("type", "manifold"), extra={"manifold": manifolds[which]}
        )
    cls = {
        "waypoints": sim.WaypointTrajectory,
        "circle": sim.CircleTrajectory,
        "constant": sim.ConstantTarget,
    }[kind]
    return construct(cls, t)


def _link_push(t: Table, plant: Any, pushed: set[str]) -> Any:
    """``type = "link_push"``: :class:`vfix.sim.operators.link_push.LinkPush` on the plant's
    body ``link`` (a URDF link name, e.g. ``"link4"``, vfix7's elbow): ``force`` (3,) [N] and
    ``torque`` (3,) [N m] (default none), world axes, at the link's centre of mass, over
    ``start`` [s] + ``duration`` [s] with cosine ramps ``ramp`` [s] (default 0.1 s)."""
    from vfix.sim.operators.link_push import LinkPush

    link = t.str("link")
    if link in pushed:
        raise t.error(
            "link",
            f"{link!r} is pushed by another link_push operator already: give one per link (sum "
            "the forces)",
            link,
        )
    kwargs = {
        "force": t.vector("force", 3),
        "torque": t.vector("torque", 3, None),
        "start": t.float("start"),
        "duration": t.float("duration", min=0.0, strict_min=True),
        "ramp": t.float("ramp", 0.1, min=0.0),
    }
    t.finish()
    try:
        op = LinkPush(plant, link, **kwargs)
    except ConfigurationError as exc:
        key = "link" if exc.name == "body" else exc.name
        raise t.error(key, str(exc), exc.value) from exc
    pushed.add(link)
    return op


def build_operators(
    tables: list[Table],
    manifolds: list[Any],
    region: Any,
    seed: int,
    dt: float,
    plant: Any = None,
) -> Any:
    """The operator (sum of ``[[operator]]`` entries), or None when there is none. ``plant``:
    the MuJoCo plant a ``link_push`` operator pushes (required for one)."""
    from vfix import sim

    ops = []
    pushed: set[str] = set()
    for i, t in enumerate(tables):
        kind = t.str("type", choices=OPERATOR_TYPES)
        if kind == "link_push":
            if plant is None:
                raise t.error("type", "link_push needs the plant (build_operators(plant=...))")
            ops.append(_link_push(t, plant, pushed))
        elif kind == "hand":
            target = t.raw("target")
            if isinstance(target, dict):
                target = _trajectory(Table(target, t.file, t.key("target")), manifolds)
            else:
                target = t.vector("target", 3)
            extra = {"target": target, "noise_dt": dt}
            if "seed" not in t:
                extra["seed"] = seed + 1000 * (i + 1)
            ops.append(construct(sim.HandOperator, t, skip=("type", "target"), extra=extra))
        elif kind == "push":
            extra = {}
            if t.data.get("frame") == "manifold":
                which = t.int("manifold", 0, min=0)
                if which >= len(manifolds):
                    raise t.error("manifold", f"index {which} out of range ({len(manifolds)})")
                extra["manifold"] = manifolds[which]
            ops.append(construct(sim.ScriptedPush, t, skip=("type", "manifold"), extra=extra))
        else:
            ops.append(construct(sim.ConstantWrench, t))
    if not ops:
        return None
    return ops[0] if len(ops) == 1 else sim.CompositeOperator(ops)


# ------------------------------------------------------------------------ control objects
def _gains(t: Table, law: str) -> Any:
    from vfix.control.gains import DynamicGains, KinematicGains

    cls = DynamicGains if law == "dynamic" else KinematicGains
    preset = t.str("preset", None)
    if preset is not None:
        presets = {
            "dynamic": {"paper": DynamicGains.paper},
            "kinematic": {
                "table6": KinematicGains.paper_table6,
                "table7": KinematicGains.paper_table7,
            },
        }[law]
        if preset not in presets:
            raise t.error("preset", f"must be one of {sorted(presets)} for the {law} law", preset)
        t.finish()
        return presets[preset]()
    return construct(
        cls,
        t,
        skip=("preset",),
        convert={k: tuple for k in ("a_eta", "a_xi", "a_o")} if law == "dynamic" else None,
    )


def _impedance(t: Table) -> Any:
    from vfix.control.gains import Impedance, ImpedanceParams

    base = Impedance.paper()
    parts = {}
    for name in ("tangential", "normal", "rotational"):
        if name in t:
            sub = t.table(name)
            default = getattr(base, name)
            parts[name] = construct(
                ImpedanceParams,
                sub,
                skip=(),
                extra={k: getattr(default, k) for k in ("m", "d", "k") if k not in sub},
            )
        else:
            parts[name] = getattr(base, name)
    t.finish()
    return Impedance(**parts)


def _friction_compensation(t: Table) -> Any:
    from vfix.control.gains import FrictionCompensation

    preset = t.str("preset", None)
    if preset is not None:
        if preset != "paper":
            raise t.error("preset", "must be 'paper' (the printed law, no observer)", preset)
        t.finish()
        return FrictionCompensation.paper()
    return construct(FrictionCompensation, t, skip=("preset",))


def _deviation(t: Table, dim: int) -> Any:
    from vfix.control import references as ref

    kind = t.str("type", choices=("sinusoid", "constant"))
    if kind == "sinusoid":
        return construct(ref.SinusoidalDeviation, t)
    return construct(ref.ConstantDeviation, t)


NULL_SPACE_KEYS = ("stiffness", "damping", "limit_margin", "limit_stiffness")
"""The keys of a scenario's ``[null_space]`` table (:class:`vfix.control.NullSpace` fields)."""


def build_null_space(
    t: Table | None, rest_posture: np.ndarray | None, robot: Any, *, switched: bool = False
) -> Any:
    """The :class:`vfix.control.redundancy.NullSpace` of a redundant arm (n > 6 joints) from
    ``[null_space]`` (stiffness [N m/rad], damping [N m s/rad], each a number or one per
    joint, limit_margin [rad], limit_stiffness [N m/rad]) and ``[robot] rest_posture`` (n,)
    [rad]; None for a 6-joint arm.

    ``switched``: the run is on another arm than the file's (``--robot``): on a 6-joint arm
    the file's null-space keys are then dropped, not refused.

    Raises:
        ScenarioError: a key given for a 6-joint robot (naming it), an unknown key, or a value
            the NullSpace refuses (naming the key).
    """
    from vfix.control.redundancy import NullSpace, null_space_record

    n = int(robot.nq)
    if n <= 6:
        if switched:
            return None
        if rest_posture is not None:
            raise ScenarioError(
                f"robot.rest_posture is given, but the robot has {n} joints: a null-space rest "
                'posture needs a redundant arm (n > 6, e.g. [robot] name = "vfix7"); remove '
                "the key",
                file=None if t is None else t.file,
                key="robot.rest_posture",
                value=rest_posture.tolist(),
            )
        if t is not None:
            raise t.error(
                None,
                f"is given, but the robot has {n} joints: the null-space behaviour needs a "
                'redundant arm (n > 6, e.g. [robot] name = "vfix7"); remove the table',
            )
        return None
    kw: dict[str, Any] = {}
    if t is not None:
        for key in NULL_SPACE_KEYS:
            if key in t:
                kw[key] = t.raw(key)
        t.finish()
    if rest_posture is not None:
        kw["rest_posture"] = rest_posture
    try:
        ns = NullSpace(**kw)
        # the checks against the robot (lengths, limits) now, with the key in the message
        null_space_record(ns, n, robot.q_min, robot.q_max, robot.q_home)
        return ns
    except ConfigurationError as exc:
        name = exc.name or "null_space"
        key = "robot.rest_posture" if name == "rest_posture" else f"null_space.{name}"
        raise ScenarioError(
            str(exc), file=None if t is None else t.file, key=key, value=exc.value
        ) from exc


def build_guidance(
    t: Table, manifold: Any, robot: Any, plant_table: Table, null_space: Any = None
) -> tuple[Any, Any]:
    """A :class:`vfix.fixtures.GuidanceFixture` and its controller from ``[fixture]``
    (``null_space``: the law's :class:`~vfix.control.redundancy.NullSpace`, n > 6 joints)."""
    from vfix.fixtures import GuidanceFixture

    law = t.str("law", "dynamic", choices=("dynamic", "kinematic"))
    extra: dict[str, Any] = {"manifold": manifold}
    if null_space is not None:
        extra["null_space"] = null_space
    if "gains" in t:
        extra["gains"] = _gains(t.table("gains"), law)
    if "impedance" in t:
        extra["impedance"] = _impedance(t.table("impedance"))
    if "deviation" in t:
        extra["deviation"] = _deviation(t.table("deviation"), 3 - int(manifold.k))
    if "friction_compensation" in t:
        extra["friction_compensation"] = _friction_compensation(t.table("friction_compensation"))
    fixture = construct(
        GuidanceFixture,
        t,
        skip=("gains", "impedance", "deviation", "friction_compensation"),
        extra=extra,
    )
    dt = plant_table.float("dt", 1e-3, min=0.0, strict_min=True)
    # the bare law: [supervisor] wraps it (build_supervisor)
    return fixture, fixture.controller(robot, dt=dt, supervisor=False)


def build_forbidden_region(
    t: Table, manifold_tables: list[Table], manifolds: list[Any], robot: Any, plant_table: Table
) -> tuple[Any, Any]:
    """A :class:`vfix.fixtures.ForbiddenRegion` and its controller from ``[region]``."""
    from vfix.fixtures import ForbiddenRegion, ForbiddenRegionController, Patch

    patches = []
    for mt, surface in zip(manifold_tables, manifolds, strict=True):
        kw: dict[str, Any] = {}
        if "feasible_side" in mt.data:
            side = mt.data["feasible_side"]
            if isinstance(side, bool) or side not in (1, -1) or not isinstance(side, int):
                raise mt.error("feasible_side", f"must be 1 or -1, got {side!r}", side)
            kw["feasible_side"] = side
        if "name" in mt.data:
            kw["name"] = mt.str("name")
        try:
            patches.append(Patch(surface, **kw))
        except ConfigurationError as exc:
            raise ScenarioError(str(exc), file=mt.file, key=mt.path, value=exc.value) from exc
    region_keys = set(parameters_of(ForbiddenRegion)) - {"patches"}
    ctrl_keys = set(parameters_of(ForbiddenRegionController)) - {"robot", "region"}
    region_t = Table({k: v for k, v in t.data.items() if k in region_keys}, t.file, t.path)
    ctrl_data = {k: v for k, v in t.data.items() if k not in region_keys}
    ctrl_t = Table(ctrl_data, t.file, t.path)
    region = construct(ForbiddenRegion, region_t, skip=(), extra={"patches": patches})
    extra: dict[str, Any] = {"robot": robot, "region": region}
    if "dt" in ctrl_keys:
        extra["dt"] = plant_table.float("dt", 1e-3, min=0.0, strict_min=True)
    if "gains" in ctrl_data:
        extra["gains"] = _gains(ctrl_t.table("gains"), "kinematic")
    if "impedance" in ctrl_data:
        extra["impedance"] = _impedance(ctrl_t.table("impedance"))
    controller = construct(
        ForbiddenRegionController, ctrl_t, skip=("gains", "impedance"), extra=extra
    )
    return region, controller


def build_supervisor(
    t: Table | None, file: str, controller: Any, robot: Any, plant: Any = None
) -> Any:
    """The safety supervisor of ``[supervisor]`` (on by default) around ``controller``.

    Keys: ``enabled`` (bool, default true) and every field of
    :class:`vfix.fixtures.supervisor.SupervisorConfig`; unset fields take the values of
    :meth:`SupervisorConfig.safe`; with a noise-free simulated F/T sensor (which repeats its
    reading exactly) the stale-sensor check is off unless ``stale_samples`` is set. Returns
    None if ``enabled = false``.
    """
    from vfix.fixtures.supervisor import SupervisorConfig, supervise

    if t is None:
        t = Table({}, file, "supervisor")
    if not t.bool("enabled", True):
        for key in t.data:
            if key != "enabled":
                raise t.error(key, "is set but the supervisor is disabled (enabled = false)")
        return None
    defaults = {k: v for k, v in _safe_defaults().items() if k not in t.data}
    sensor = getattr(plant, "sensor", None)
    noisy = sensor is None or getattr(sensor, "noise_std_force", 1.0) > 0.0
    noisy = noisy or getattr(sensor, "noise_std_torque", 1.0) > 0.0
    if not noisy and "stale_samples" in defaults:
        defaults["stale_samples"] = None
    config = construct(SupervisorConfig, t, skip=("enabled",), extra=defaults)
    # the model residual compares the drives' torque with the model and the F/T reading
    # (and the drives' rotor inertias, which the robot model lacks)
    source = getattr(plant, "joint_torque", None)
    arm = getattr(getattr(plant, "config", None), "armature", None)
    arm = 0.0 if arm is None else arm
    return supervise(controller, robot, config, torque_source=source, armature=arm)


def _safe_defaults() -> dict[str, Any]:
    import dataclasses

    from vfix.fixtures.supervisor import SupervisorConfig

    safe = SupervisorConfig.safe()
    return {f.name: getattr(safe, f.name) for f in dataclasses.fields(safe)}
