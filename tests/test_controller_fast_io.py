"""Fast controller I/O: telemetry rows, sensor-frame wrenches, and the one-kernel sample.

Properties: ``telemetry_into`` writes exactly the values of ``telemetry()`` in
``telemetry_spec()`` order at every sample of a closed loop (kinematic laws: q̇ = q̇_ref
integrated; dynamic laws: the exact rigid-body model by semi-implicit Euler); ``step_sensor``
equals ``step`` after ``Robot.wrench_sensor_to_world_tcp`` to 1e-12; the sensor pose on the
TCP's link reproduces the sensor frame; the fused sample equals the split one bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from vfix.control import (
    AdmittanceController,
    DynamicPFC,
    DynamicSFC,
    KinematicPFC,
    KinematicSFC,
    SinusoidalDeviation,
)
from vfix.control import controller as ctlmod
from vfix.control import sample_kernels as sk
from vfix.errors import ConfigurationError
from vfix.fixtures.forbidden_region import ForbiddenRegionController
from vfix.fixtures.region import ForbiddenRegion
from vfix.geometry import Circle, CubicSplineCurve, Paraboloid
from vfix.geometry.orientation import FunctionOrientation
from vfix.robot import Robot
from vfix.robot.builtin import builtin_description_path
from vfix.robot.friction import JointFriction
from vfix.robot.kinematics_kernels import chain_kinematics_into
from vfix.robot.wrench import wrench_transform

DT = 1e-3
SIG = np.array([0.0, math.pi / 4, math.pi - 0.1])
CENTRE = np.array([0.83, 0.0, 0.9])


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin(friction=JointFriction(np.zeros(6), np.zeros(6)))


class ProxyRobot:
    """A robot that is not a vfix Robot: the controllers take their general path."""

    def __init__(self, inner: Robot) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def _circle(orientation: Any = SIG) -> Circle:
    return Circle(CENTRE, 0.15, orientation=orientation)


def _spline() -> CubicSplineCurve:
    pts = [[0.95, -0.15, 0.95], [1.0, -0.05, 1.0], [1.05, 0.05, 0.98], [1.1, 0.15, 0.93]]
    return CubicSplineCurve(np.array(pts), orientation=SIG)


def _yaw_orientation() -> FunctionOrientation:
    def fn(theta: np.ndarray):  # type: ignore[no-untyped-def]
        th = float(theta[0])
        return (
            np.array([0.3 * math.sin(th), SIG[1], SIG[2]]),
            np.array([[0.3 * math.cos(th)], [0.0], [0.0]]),
            np.array([[[-0.3 * math.sin(th)]], [[0.0]], [[0.0]]]),
        )

    return FunctionOrientation(fn, 1)


def _q_start(robot: Robot, ctl: Any) -> np.ndarray:
    manifold = getattr(ctl, "manifold", None)
    if manifold is None:
        p = CENTRE + np.array([0.15, 0.0, 0.0])
    elif manifold.k == 2:
        p = manifold.point_at(np.array([0.02, -0.01])) + np.array([0.0, 0.0, 0.002])
    else:
        lo, hi = manifold.domain[0]
        p = manifold.point_at(lo + 0.35 * (hi - lo)) + np.array([0.0, 0.001, -0.002])
    sigma = SIG
    ref = getattr(ctl, "orientation_ref", None)
    if ref is not None and not ref.constant:
        sigma = ref.terms(np.array([0.35 * 2 * math.pi]), np.zeros(1))[0].copy()
    return robot.inverse_kinematics(p, sigma, min_limit_margin=0.1)


def _push(t: float) -> np.ndarray:
    """A smooth operator wrench (world axes, about the TCP) [N; N m]."""
    s = math.sin(2 * math.pi * 2.0 * t)
    return np.array([4.0 * s, -3.0 + 2.0 * s, 5.0 * s, 0.1 * s, -0.2, 0.05 * s])


def _closed_loop(
    robot: Robot,
    ctl: Any,
    n: int,
    on_sample: Callable[[int], None],
    wrench: Callable[[float, np.ndarray], np.ndarray] | None = None,
    trace: list[tuple[np.ndarray, np.ndarray]] | None = None,
) -> None:
    """Reset at the start pose and run n samples; ``on_sample(k)`` after each step, the
    (q, q̇) of every sample appended to ``trace``."""
    q = _q_start(robot, ctl)
    dq = np.zeros(6)
    ctl.reset(q, dq, 0.0)
    wrench = wrench or (lambda t, q: _push(t))
    for k in range(n):
        t = k * DT
        if trace is not None:
            trace.append((q.copy(), dq.copy()))
        u = ctl.step(q, dq, wrench(t, q), t)
        on_sample(k)
        if ctl.command_mode == "velocity":
            q, dq = q + DT * u, u
        else:
            tau = u + robot.jacobian(q).T @ _push(t)
            dq = dq + DT * robot.forward_dynamics(q, dq, tau, friction=False)
            q = q + DT * dq


def _unflatten(row: np.ndarray, spec: tuple) -> dict[str, np.ndarray]:
    out, i = {}, 0
    for key, shape, _kind in spec:
        size = math.prod(shape)
        out[key] = row[i : i + size].reshape(shape)
        i += size
    assert i == row.size
    return out


CONTROLLERS: dict[str, Callable[[Any], Any]] = {
    "kinematic PFC, spline, analytic J_a (Example 2)": lambda r: KinematicPFC(
        r, _spline(), orientation_jacobian="analytic"
    ),
    "kinematic PFC, circle, radial deviation (Example 3)": lambda r: KinematicPFC(
        r, _circle(), deviation=SinusoidalDeviation([0.02, 0.0], 0.5)
    ),
    "dynamic PFC soft/soft": lambda r: DynamicPFC(r, _circle()),
    "kinematic SFC": lambda r: KinematicSFC(r, Paraboloid.paper()),
    "dynamic SFC soft/soft": lambda r: DynamicSFC(r, Paraboloid.paper()),
    "kinematic PFC, sigma_r(theta) (split path)": lambda r: KinematicPFC(
        r, _circle(_yaw_orientation())
    ),
    "kinematic PFC, proxy robot (general path)": lambda r: KinematicPFC(ProxyRobot(r), _circle()),
    "admittance": lambda r: AdmittanceController(r),
    "admittance, proxy robot": lambda r: AdmittanceController(ProxyRobot(r)),
}


# ============================================================================ telemetry rows
@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_telemetry_into_equals_telemetry_for_every_key_at_every_sample(robot, name) -> None:
    ctl = CONTROLLERS[name](robot)
    checked = []

    def check(k: int) -> None:
        spec = ctl.telemetry_spec()
        row = np.full(sum(math.prod(s) for _k, s, _c in spec), np.nan)
        ctl.telemetry_into(row)
        tel = ctl.telemetry()
        assert [key for key, _s, _c in spec] == list(tel)
        got = _unflatten(row, spec)
        for key, shape, kind in spec:
            want = np.asarray(tel[key], dtype=float)
            assert want.shape == shape, key
            np.testing.assert_array_equal(got[key], want, err_msg=f"{key} at sample {k}")
            if kind in "ib":
                assert isinstance(tel[key], bool | int | np.ndarray), key
        checked.append(spec)

    _closed_loop(robot, ctl, 150, check)
    assert all(spec is checked[0] for spec in checked)  # fixed from reset to reset
    kinds = {key: kind for key, _s, kind in checked[0]}
    assert kinds["mode"] == "i" and kinds["feasible"] == "b" and kinds["command"] == "f"


def test_telemetry_spec_is_rebuilt_at_reset_and_before_the_first_step_fills_from_the_dict(
    robot,
) -> None:
    ctl = KinematicPFC(robot, _circle())
    with pytest.raises(ConfigurationError, match="before reset"):
        ctl.telemetry_spec()
    q = _q_start(robot, ctl)
    ctl.reset(q, np.zeros(6))
    spec = ctl.telemetry_spec()
    row = np.empty(sum(math.prod(s) for _k, s, _c in spec))
    ctl.telemetry_into(row)  # after reset, before any step
    got = _unflatten(row, spec)
    for key, value in ctl.telemetry().items():
        np.testing.assert_array_equal(got[key], np.asarray(value, dtype=float))
    ctl.reset(q, np.zeros(6))
    assert ctl.telemetry_spec() == spec and ctl.telemetry_spec() is not spec
    with pytest.raises(ConfigurationError, match=r"out must be a float64 array of shape"):
        ctl.telemetry_into(np.empty(row.size + 1))


def test_forbidden_region_telemetry_into_equals_telemetry(robot) -> None:
    region = ForbiddenRegion.box_corner(np.array([0.95, -0.05, 0.85]))
    ctl = ForbiddenRegionController(robot, region, orientation_reference=SIG)
    q = robot.inverse_kinematics(np.array([0.95, -0.05, 0.85]) + 0.01, SIG)
    dq = np.zeros(6)
    ctl.reset(q, dq)
    spec = ctl.telemetry_spec()
    row = np.empty(sum(math.prod(s) for _k, s, _c in spec))
    for k in range(40):
        u = ctl.step(q, dq, np.array([-5.0, 0.0, -5.0, 0.0, 0.0, 0.0]), k * DT)
        q, dq = q + DT * u, u
        ctl.telemetry_into(row)
        got = _unflatten(row, spec)
        for key, value in ctl.telemetry().items():
            np.testing.assert_array_equal(got[key], np.asarray(value, dtype=float), err_msg=key)
    assert ctl.telemetry_spec() is spec


# ================================================================ compiled forward kinematics
def _chain_model(joints: list[Any]) -> pin.Model:
    """A 6-joint serial arm with tilted joint placements and the given joint models."""
    m = pin.Model()
    parent = 0
    rng = np.random.default_rng(5)
    for i, jm in enumerate(joints):
        pl = pin.SE3(pin.exp3(0.3 * rng.standard_normal(3)), np.array([0.0, 0.05, 0.25]))
        parent = m.addJoint(parent, jm, pl, f"j{i}")
        inertia = pin.Inertia(2.0, np.array([0.0, 0.0, 0.1]), 0.05 * np.eye(3))
        m.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    tcp = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1]))
    m.addFrame(pin.Frame("tcp", parent, 0, tcp, pin.FrameType.OP_FRAME))
    m.lowerPositionLimit[:] = -3.0
    m.upperPositionLimit[:] = 3.0
    return m


@pytest.mark.parametrize(
    "joints",
    [
        "builtin",
        [
            pin.JointModelRZ(),
            pin.JointModelRevoluteUnaligned(np.array([0.0, 0.6, 0.8])),
            pin.JointModelPrismaticUnaligned(np.array([0.6, 0.0, 0.8])),
            pin.JointModelRX(),
            pin.JointModelPY(),
            pin.JointModelRZ(),
        ],
    ],
    ids=["builtin", "unaligned revolute and prismatic joints"],
)
def test_compiled_forward_kinematics_matches_pinocchio_to_1e14(robot, joints) -> None:
    r = (
        robot
        if joints == "builtin"
        else Robot(_chain_model(joints), description_path="m.urdf", tcp_frame="tcp")
    )
    assert r._chain is not None
    rng = np.random.default_rng(6)
    for _ in range(50):
        q, dq = rng.uniform(-2.5, 2.5, 6), rng.standard_normal(6)
        full, kin = r.compute(q, dq), r.compute_kinematics(q)  # Pinocchio vs compiled
        for a, b in zip(full[:4], kin, strict=True):
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-14)


def test_kinematic_laws_without_compiled_kinematics_take_the_split_path(robot) -> None:
    import copy

    slow = copy.deepcopy(robot)
    slow._chain = None  # as for joints the compiled kinematics does not cover
    a, b = KinematicPFC(robot, _spline()), KinematicPFC(slow, _spline())
    trace: list[tuple[np.ndarray, np.ndarray]] = []
    cmds: list[np.ndarray] = []
    _closed_loop(robot, a, 60, lambda k: cmds.append(a._cmd.copy()), None, trace)
    b.reset(*trace[0], 0.0)
    for k, (q, dq) in enumerate(trace):
        u = b.step(q, dq, _push(k * DT), k * DT)
        np.testing.assert_allclose(u, cmds[k], rtol=0, atol=1e-11)
    assert b._fused is None and b._hot is not None


# ==================================================================== sensor-frame wrenches
def test_sensor_pose_on_the_tcp_link_reproduces_the_sensor_frame(robot) -> None:
    R_ts, p_ts = robot.sensor_to_tcp()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = robot.q_home + 0.4 * rng.standard_normal(6)
        p_t, R_t = robot.fk(q)
        p_s, R_s = robot.fk(q, frame=robot.sensor_frame)
        np.testing.assert_allclose(R_t @ R_ts, R_s, rtol=0, atol=1e-14)
        np.testing.assert_allclose(p_t + R_t @ p_ts, p_s, rtol=0, atol=1e-14)


def test_wrench_conversion_matches_the_frame_placement_formula_and_inverts(robot) -> None:
    m, d = robot.model, robot.model.createData()
    sid, tid = m.getFrameId(robot.sensor_frame), m.getFrameId(robot.tcp_frame)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = robot.q_home + 0.4 * rng.standard_normal(6)
        w = 10.0 * rng.standard_normal(6)
        pin.forwardKinematics(m, d, q)
        Hs = pin.updateFramePlacement(m, d, sid).homogeneous.copy()
        Ht = pin.updateFramePlacement(m, d, tid).homogeneous.copy()
        w_tcp = robot.wrench_sensor_to_world_tcp(q, w)
        np.testing.assert_allclose(w_tcp, wrench_transform(Hs, Ht, w, True), atol=1e-12)
        np.testing.assert_allclose(robot.wrench_world_tcp_to_sensor(q, w_tcp), w, atol=1e-12)


def _sensor_reading(robot: Robot) -> Callable[[float, np.ndarray], np.ndarray]:
    def read(t: float, q: np.ndarray) -> np.ndarray:
        return robot.wrench_world_tcp_to_sensor(q, _push(t))

    return read


SENSOR_CASES = [
    "kinematic PFC, spline, analytic J_a (Example 2)",
    "dynamic SFC soft/soft",
    "kinematic PFC, sigma_r(theta) (split path)",
    "kinematic PFC, proxy robot (general path)",
    "admittance",
    "admittance, proxy robot",
]


@pytest.mark.parametrize("name", SENSOR_CASES)
def test_step_sensor_equals_step_on_the_converted_wrench_to_1e12(robot, name) -> None:
    ref, ctl = CONTROLLERS[name](robot), CONTROLLERS[name](robot)
    read = _sensor_reading(robot)
    trace: list[tuple[np.ndarray, np.ndarray]] = []
    cmds: list[np.ndarray] = []
    used: list[np.ndarray] = []

    def record(k: int) -> None:
        cmds.append(ref._cmd.copy())
        used.append(ref.last_wrench.copy())

    def converted(t: float, q: np.ndarray) -> np.ndarray:
        return robot.wrench_sensor_to_world_tcp(q, read(t, q))

    _closed_loop(robot, ref, 200, record, converted, trace)
    ctl.reset(*trace[0], 0.0)  # replay the same samples through step_sensor
    for k, (q, dq) in enumerate(trace):
        u = ctl.step_sensor(q, dq, read(k * DT, q), k * DT)
        scale = max(1.0, float(np.max(np.abs(cmds[k]))))
        np.testing.assert_allclose(u, cmds[k], rtol=0, atol=1e-12 * scale, err_msg=f"k={k}")
        np.testing.assert_allclose(ctl.last_wrench, used[k], rtol=0, atol=1e-12)
    with pytest.raises(ValueError):
        ctl.last_wrench[0] = 1.0  # a read-only view


@pytest.mark.parametrize("name", ["kinematic PFC, spline, analytic J_a (Example 2)", "admittance"])
def test_a_non_finite_sensor_reading_fails_as_in_step(robot, name) -> None:
    ref, ctl = CONTROLLERS[name](robot), CONTROLLERS[name](robot)
    for c in (ref, ctl):
        _closed_loop(robot, c, 5, lambda k: None)
    q, dq = _q_start(robot, ref), np.zeros(6)
    bad = np.array([np.nan, 0.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ConfigurationError, match=r"wrench must be finite, got \[nan") as e1:
        ref.step(q, dq, robot.wrench_sensor_to_world_tcp(q, bad), 0.005)
    with pytest.raises(ConfigurationError, match=r"wrench must be finite, got \[nan") as e2:
        ctl.step_sensor(q, dq, bad, 0.005)
    assert str(e1.value) == str(e2.value)
    np.testing.assert_array_equal(ctl.state.buffer, ref.state.buffer)  # same (partial) update
    with pytest.raises(ConfigurationError, match=r"wrench_sensor must have shape \(6,\)"):
        ctl.step_sensor(q, dq, np.zeros(3), 0.006)


def test_step_sensor_falls_back_to_the_general_conversion_for_a_sensor_on_another_joint() -> None:
    robot = Robot.from_urdf(builtin_description_path(), tcp_frame="tcp", sensor_frame="link5")
    assert robot.sensor_to_tcp() is None
    assert Robot.from_urdf(builtin_description_path(), tcp_frame="tcp").sensor_frame is None
    with pytest.raises(ConfigurationError, match="no sensor_frame"):
        Robot.from_urdf(builtin_description_path(), tcp_frame="tcp").sensor_to_tcp()
    ref, ctl = KinematicPFC(robot, _circle()), KinematicPFC(robot, _circle())
    q = _q_start(robot, ref)
    dq = np.zeros(6)
    ref.reset(q, dq)
    ctl.reset(q, dq)
    for k in range(30):
        w_s = robot.wrench_world_tcp_to_sensor(q, _push(k * DT))
        u = ref.step(q, dq, robot.wrench_sensor_to_world_tcp(q, w_s), k * DT)
        np.testing.assert_array_equal(ctl.step_sensor(q, dq, w_s, k * DT), u)
        q, dq = q + DT * u, u


# ==================================================================== the one-kernel sample
@pytest.mark.parametrize(
    "name",
    [
        "kinematic PFC, spline, analytic J_a (Example 2)",
        "kinematic PFC, circle, radial deviation (Example 3)",
        "dynamic PFC soft/soft",
        "kinematic SFC",
        "dynamic SFC soft/soft",
    ],
)
def test_fused_sample_equals_the_split_sample_bit_for_bit(robot, name) -> None:
    fused, split = CONTROLLERS[name](robot), CONTROLLERS[name](robot)
    trace: list[tuple[np.ndarray, np.ndarray]] = []
    cmds: list[np.ndarray] = []
    _closed_loop(robot, fused, 120, lambda k: cmds.append(fused._cmd.copy()), None, trace)
    assert fused._hot_fused is not None  # the fused kernel ran
    split.reset(*trace[0], 0.0)
    split._fused = None  # force the split path (robot, coordinates and law kernels apart)
    for k, (q, dq) in enumerate(trace):
        np.testing.assert_array_equal(split.step(q, dq, _push(k * DT), k * DT), cmds[k])
        assert split._hot_fused is None
    np.testing.assert_array_equal(split.state.buffer, fused.state.buffer)


@pytest.mark.parametrize(
    ("name", "robot_inputs", "coordinate_inputs"),
    [
        ("kinematic PFC, circle, radial deviation (Example 3)", sk.KinematicInputs, sk.PathInputs),
        ("dynamic PFC soft/soft", sk.DynamicInputs, sk.PathInputs),
        ("kinematic SFC", sk.KinematicInputs, sk.SurfaceInputs),
        ("dynamic SFC soft/soft", sk.DynamicInputs, sk.SurfaceInputs),
    ],
)
def test_fused_sample_is_the_one_kernel_on_the_named_inputs_of_its_law(
    robot, name, robot_inputs, coordinate_inputs
) -> None:
    """Every law's fused sample is nb_sample with the robot's and the coordinates' own arrays
    bound as the named inputs of its kind (the law: kinematic or dynamic robot stage; the
    manifold: path or surface coordinates), and two controllers of one kind share one compiled
    specialisation."""
    a, b = CONTROLLERS[name](robot), CONTROLLERS[name](robot)
    for c in (a, b):
        _closed_loop(robot, c, 3, lambda k: None)
        assert c._hot_fused is not None  # the fused kernel ran
    fa, fb = a._fused, b._fused
    rin, cin = fa.robot_inputs, fa.coordinate_inputs
    assert type(rin) is robot_inputs and type(cin) is coordinate_inputs
    entry = fa.sample.func
    assert entry.kernel is sk.nb_sample and fa.sample_any.func is sk.nb_sample
    bound = fa.sample.args
    assert bound[0] is rin and bound[1] is cin and bound[2] is a._wsr
    assert rin.model is robot._hot_kit(a.dynamic)[3][-1]  # the robot's own model record
    assert cin.state is a.coordinates._st  # the coordinates' own state record
    assert fb.sample.func.signature == entry.signature


def test_fused_sample_recovers_a_failed_coordinates_stage_in_python(robot) -> None:
    """F_COORDS (a lost warm projection): the robot stage is in the workspace, the
    coordinates and the law are redone in Python; the result is the sample's."""
    a, b = KinematicSFC(robot, Paraboloid.paper()), KinematicSFC(robot, Paraboloid.paper())
    q = _q_start(robot, a)
    dq = np.zeros(6)
    for c in (a, b):
        c.reset(q, dq)
        for k in range(3):
            c.step(q, dq, _push(k * DT), k * DT)
    w = _push(3 * DT)
    u = a.step(q, dq, w, 3 * DT)
    # b: only the robot stage of the fused kernel, then the recovery
    _none, _m, _d, (model,) = robot._hot_kit(False)
    assert not chain_kinematics_into(model, q, dq, b._wsr[0]["robot"])
    ctlmod.nb_wrench_ws(w, False, b._wsr)
    code = b._fused_recover(ctlmod.F_COORDS, q, dq)
    assert code == ctlmod.STATUS_OK
    np.testing.assert_array_equal(b._cmd, u)
    np.testing.assert_array_equal(b.state.buffer, a.state.buffer)


def test_fused_sample_rejects_non_finite_joint_values_naming_them(robot) -> None:
    ctl = KinematicPFC(robot, _spline(), orientation_jacobian="analytic")
    _closed_loop(robot, ctl, 3, lambda k: None)
    q = _q_start(robot, ctl)
    with pytest.raises(ConfigurationError, match=r"^q "):
        ctl.step(np.full(6, np.nan), np.zeros(6), np.zeros(6), 0.003)
    with pytest.raises(ConfigurationError, match=r"^dq "):
        ctl.step(q, np.full(6, np.inf), np.zeros(6), 0.004)
