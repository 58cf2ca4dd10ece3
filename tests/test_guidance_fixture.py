"""GuidanceFixture: law selection, validation, deviations (34), the sensorless wrapper, and
nonlinear normal springs in closed loop on the MuJoCo plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from vfix.control import (
    DynamicGains,
    DynamicPFC,
    DynamicSFC,
    FunctionDeviation,
    Impedance,
    KinematicGains,
    KinematicPFC,
    KinematicSFC,
    SinusoidalDeviation,
)
from vfix.control.path_coordinates import PathCoordinates
from vfix.errors import ConfigurationError
from vfix.fixtures import GuidanceFixture, MomentumObserver
from vfix.fixtures.guidance import (
    SENSORLESS_TANGENTIAL,
    SENSORLESS_TRANSVERSAL_HARD,
    SENSORLESS_TRANSVERSAL_SOFT,
    SensorlessController,
    WorldPathDeviation,
    sensorless_gains,
)
from vfix.geometry import Circle, Paraboloid
from vfix.robot import Robot
from vfix.sim import ForceTorqueSensor, MujocoPlant, PlantConfig, ScriptedPush, run

SIGMA_R = [0.0, math.pi / 4.0, math.pi - 0.1]


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


@pytest.fixture(scope="module")
def circle() -> Circle:
    return Circle([0.83, 0.0, 0.9], 0.15, orientation=SIGMA_R)


@pytest.fixture(scope="module")
def paraboloid() -> Paraboloid:
    return Paraboloid.paper()


# ----------------------------------------------------------------------------- law selection
@pytest.mark.parametrize(
    ("kind", "law", "cls", "mode"),
    [
        ("path", "dynamic", DynamicPFC, "torque"),
        ("path", "kinematic", KinematicPFC, "velocity"),
        ("surface", "dynamic", DynamicSFC, "torque"),
        ("surface", "kinematic", KinematicSFC, "velocity"),
    ],
)
def test_controller_is_pfc_for_curves_and_sfc_for_surfaces_per_law(
    robot, circle, paraboloid, kind, law, cls, mode
):
    manifold = circle if kind == "path" else paraboloid
    for level in ("hard", "soft"):
        fx = GuidanceFixture(manifold, level=level, law=law)
        ctrl = fx.controller(robot, dt=1e-3, supervisor=False)  # the bare law
        assert type(ctrl) is cls
        assert ctrl.command_mode == mode == fx.command_mode
        assert ctrl.transversal == level
        assert fx.row.manifold == kind and fx.row.law == law and fx.row.table == "I"


def test_sensorless_fixture_wraps_a_dynamic_law_with_small_default_gains(robot, circle):
    fx = GuidanceFixture(circle, level="soft", sensor=False, orientation="soft")
    ctrl = fx.controller(robot, supervisor=False)  # the bare law
    assert isinstance(ctrl, SensorlessController) and isinstance(ctrl.inner, DynamicPFC)
    assert ctrl.command_mode == "torque"
    # no force estimate: the small-gain position loop is the fixture (ξ^p = Δσ, y_r^p = σ_r)
    assert ctrl.inner.transversal == "hard" and ctrl.inner.orientation == "hard"
    g = ctrl.inner.gains
    assert g.a_eta == SENSORLESS_TANGENTIAL and g.a_xi == SENSORLESS_TRANSVERSAL_SOFT
    assert fx.row.table == "II" and fx.row.scenario == "table2-static-soft-path-dynamic"
    assert sensorless_gains("hard").a_xi == SENSORLESS_TRANSVERSAL_HARD
    # small tangential and soft transversal gains, integral action only for hard
    assert g.a_eta[1] < 0.01 * DynamicGains.paper().a_eta[1]
    assert g.a_xi[0] == 0.0 and sensorless_gains("hard").a_xi[0] > 0.0
    assert g.a_xi[1] < sensorless_gains("hard").a_xi[1]


def test_kinematic_law_without_force_sensor_raises_and_names_the_alternative(circle):
    with pytest.raises(ConfigurationError, match="cannot be used") as info:
        GuidanceFixture(circle, law="kinematic", sensor=False)
    assert "law='dynamic'" in str(info.value) and info.value.name == "law"


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"level": "medium"}, "level"),
        ({"law": "admittance"}, "law"),
        ({"orientation": "stiff"}, "orientation"),
        ({"orientation_jacobian": "euler"}, "orientation_jacobian"),
        ({"sensor": "yes"}, "sensor"),
        ({"law": "kinematic", "gains": DynamicGains.paper()}, "gains"),
        ({"law": "dynamic", "gains": KinematicGains.paper_table6()}, "gains"),
        ({"level": "hard", "normal_stiffness": 1000.0}, "normal_stiffness"),
        ({"level": "soft", "sensor": False, "normal_stiffness": 1000.0}, "normal_stiffness"),
        ({"level": "soft", "normal_stiffness": -1.0}, "k"),
        ({"observer": 20.0}, "observer"),
        ({"sensor": False, "observer": -5.0}, "observer"),
        ({"impedance": "table4"}, "impedance"),
        ({"deviation": [0.01, 0.0, 0.0]}, "deviation"),
    ],
)
def test_invalid_configuration_raises_naming_the_parameter(circle, kwargs, name):
    with pytest.raises(ConfigurationError) as info:
        GuidanceFixture(circle, **kwargs)
    assert info.value.name == name, info.value


def test_manifold_must_be_a_curve_or_a_surface():
    with pytest.raises(ConfigurationError, match="Curve"):
        GuidanceFixture(object())


def test_equations_of_the_paper_examples(circle, paraboloid):
    ex1 = GuidanceFixture(circle, level="soft", law="dynamic", orientation="soft")
    assert ex1.row.scenario == "table1-static-soft-path-dynamic"
    assert ex1.equations == ("(39)", "(41)", "(42)", "(24)", "(25)", "(26)", "(27)")
    ex2 = GuidanceFixture(circle, level="hard", law="kinematic", orientation_jacobian="analytic")
    assert ex2.equations == ("(43)", "(45)", "(42a)", "(50)")
    ex3 = GuidanceFixture(
        circle, level="hard", law="kinematic", deviation=SinusoidalDeviation([0.02, 0.0], 0.5)
    )
    assert ex3.row.scenario == "table1-dynamic-hard-path-kinematic"
    assert ex3.equations == ("(43)", "(45)", "(42a)", "(34)", "(32)", "(33)")
    sec4 = GuidanceFixture(paraboloid, level="soft", orientation="soft")
    assert sec4.equations[:3] == ("(17)", "(19)", "(23)")


def test_normal_stiffness_replaces_k_perp_and_keeps_the_rest_of_the_impedance(circle):
    fx = GuidanceFixture(circle, level="soft", normal_stiffness=1234.0)
    paper = Impedance.paper()
    assert fx.impedance.normal.k == 1234.0
    assert fx.impedance.normal.m == paper.normal.m and fx.impedance.normal.d == paper.normal.d
    assert fx.impedance.tangential == paper.tangential
    spring = GuidanceFixture(circle, level="soft", normal_stiffness=lambda e: 100.0 + e * e)
    assert spring.impedance.normal.nonlinear


# ----------------------------------------------------------------------------- deviations
def test_callable_deviation_of_time_is_a_function_deviation_with_its_values(circle):
    w = 2.0 * math.pi

    def dev(t):
        return ([0.01 * math.sin(w * t), 0.0], [0.01 * w * math.cos(w * t), 0.0], [0.0, 0.0])

    fx = GuidanceFixture(circle, deviation=dev)
    assert fx.dynamic_manifold and isinstance(fx._deviation, FunctionDeviation)
    s = fx._deviation(0.125)
    assert s.value[0] == pytest.approx(0.01 * math.sin(w * 0.125))
    assert fx.row.scenario == "table1-dynamic-hard-path-dynamic"
    static = GuidanceFixture(circle)
    assert not static.dynamic_manifold


def _drive_coordinates(circle, theta_of_t, theta_dot, t):
    """Path coordinates updated at the point σ(θ(t)) + small offset, moving with θ̇."""
    coords = PathCoordinates(circle, 1e-3)
    th = theta_of_t(t)
    d = np.asarray(circle.derivatives(th))
    p = d[0] + 0.003 * np.asarray(circle.frame(th))[:, 1]  # 3 mm off the path, outwards
    v = d[1] * theta_dot * (1.0 + 0.003 / circle.radius)
    coords.update(p, np.concatenate([v, np.zeros(3)]), np.eye(6), np.zeros(6))
    return coords


def test_world_frame_deviation_of_example_3_projects_to_a_radial_sinusoid(circle):
    a, f = 0.02, 0.5
    w = 2.0 * math.pi * f

    def dsig(t, theta):  # Example 3: Δσ_t = a sin(2πft) [cos θ, sin θ, 0]
        c, s = math.cos(theta), math.sin(theta)
        sn, cs = math.sin(w * t), math.cos(w * t)
        return (
            a * sn * np.array([c, s, 0.0]),
            a * w * cs * np.array([c, s, 0.0]),
            -a * w * w * sn * np.array([c, s, 0.0]),
        )

    fx = GuidanceFixture(circle, level="hard", law="kinematic", deviation=dsig)
    assert fx.dynamic_manifold
    dev = WorldPathDeviation(dsig, circle)
    for t in np.linspace(0.0, 2.0, 9):
        dev.bind(_drive_coordinates(circle, lambda t: 0.4 * t, 0.4, t))
        s = dev(t)
        assert s.value == pytest.approx([a * math.sin(w * t), 0.0], abs=1e-12)
        assert s.rate == pytest.approx([a * w * math.cos(w * t), 0.0], abs=1e-7)
        assert s.accel == pytest.approx([-a * w * w * math.sin(w * t), 0.0], abs=1e-5)


def test_world_frame_deviation_rates_are_the_time_derivatives_along_a_uniform_motion(circle):
    w = 3.0

    def dsig(t, theta):  # depends on θ: the chain rule through θ*(t) matters
        base = np.array([math.cos(2 * theta), math.sin(theta), 0.3 * math.cos(theta)])
        return (
            0.01 * math.sin(w * t) * base,
            0.01 * w * math.cos(w * t) * base,
            (-0.01 * w * w * math.sin(w * t) * base),
        )

    theta_dot = 0.7
    dev = WorldPathDeviation(dsig, circle)

    def sample(t):
        dev.bind(_drive_coordinates(circle, lambda t: 0.2 + theta_dot * t, theta_dot, t))
        return dev(t)

    h = 1e-4
    for t in (0.1, 0.55, 1.3):
        s0, sp, sm = sample(t), sample(t + h), sample(t - h)
        assert s0.rate == pytest.approx((sp.value - sm.value) / (2 * h), abs=2e-7)
        assert s0.accel == pytest.approx((sp.rate - sm.rate) / (2 * h), abs=5e-5)
        assert np.abs(s0.rate).max() > 1e-3  # not trivially zero


def test_world_frame_deviation_is_rejected_for_a_surface_and_needs_binding(circle, paraboloid):
    def dsig(t, theta):
        return np.zeros(3), np.zeros(3), np.zeros(3)

    with pytest.raises(ConfigurationError, match="surface"):
        GuidanceFixture(paraboloid, deviation=dsig)
    with pytest.raises(ConfigurationError, match="bind"):
        WorldPathDeviation(dsig, circle)(0.0)


# ----------------------------------------------------------------------------- sensorless
class _RecordingLaw:
    command_mode = "torque"
    mode_names = ("rec",)

    def __init__(self):
        self.wrenches = []

    def reset(self, q, dq, t=0.0):
        self.wrenches.clear()

    def step(self, q, dq, wrench, t):
        self.wrenches.append(np.array(wrench, copy=True))
        return np.full(6, 1e4)  # beyond every torque limit: the observer must see it clipped

    def telemetry(self):
        return {"mode": 0}


def test_sensorless_controller_passes_a_zero_wrench_whatever_the_sensor_reads(robot):
    law = _RecordingLaw()
    ctrl = SensorlessController(law, robot)
    q = np.array(robot.q_home, dtype=float)
    ctrl.reset(q, np.zeros(6), 0.0)
    for k, w in enumerate([np.full(6, 50.0), np.full(6, np.nan), np.ones(6)]):
        ctrl.step(q, np.zeros(6), w, 1e-3 * k)
    assert all(np.array_equal(w, np.zeros(6)) for w in law.wrenches)
    assert ctrl.telemetry() == {"mode": 0}


def test_sensorless_controller_with_observer_feeds_its_wrench_estimate(robot):
    law = _RecordingLaw()
    obs = MomentumObserver(robot, 30.0, 1e-3)
    ctrl = SensorlessController(law, robot, obs)
    q = np.array(robot.q_home, dtype=float)
    dq = np.array([0.0, 0.1, -0.1, 0.0, 0.2, 0.0])
    ctrl.reset(q, np.zeros(6), 0.0)
    ctrl.step(q, np.zeros(6), np.full(6, np.nan), 0.0)  # same sample as reset: no update
    assert np.array_equal(law.wrenches[0], np.zeros(6))
    ctrl.step(q, dq, np.full(6, np.nan), 1e-3)
    ref = MomentumObserver(robot, 30.0, 1e-3)
    ref.reset(q, np.zeros(6))
    ref.update(q, dq, np.clip(np.full(6, 1e4), -robot.tau_max, robot.tau_max))
    assert law.wrenches[1] == pytest.approx(ref.wrench_estimate(q), rel=1e-12, abs=1e-9)
    tel = ctrl.telemetry()
    assert tel["tau_ext_estimate"] == pytest.approx(ref.estimate)


def test_sensorless_controller_needs_a_torque_law(robot):
    class VelocityLaw(_RecordingLaw):
        command_mode = "velocity"

    with pytest.raises(ConfigurationError, match="dynamic"):
        SensorlessController(VelocityLaw(), robot)


# ----------------------------------------------------------------------------- closed loop
def _plant_xi(circle, P):
    out, th = [], None
    for p in P:
        pr = circle.closest_point(p, th)
        th = pr.theta
        out.append(pr.xi)
    return np.array(out)


def test_nonlinear_normal_spring_settles_where_k_of_xi_times_xi_equals_F_for_two_forces(
    robot, circle
):
    """k_⊥(ξ) = 2 kN/m (1 + (ξ/10 mm)²): a 20 N push gives 6.82 mm (linear: 10 mm), 60 N
    gives 12.13 mm (linear: 30 mm). Kinematic soft PFC, plant with friction and noise; the
    steady state is averaged over 0.6 s and 1.1 s windows; bound 2 %."""

    def k_perp(e):
        return 2000.0 * (1.0 + (e / 0.01) ** 2)

    fx = GuidanceFixture(circle, level="soft", law="kinematic", normal_stiffness=k_perp)
    ctrl = fx.controller(robot)
    q0 = robot.inverse_kinematics(circle.point_at(0.0), SIGMA_R)
    sensor = ForceTorqueSensor(noise_std_force=0.5, noise_std_torque=0.02, seed=3)
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode="velocity"), sensor=sensor)
    plant.reset(q0)
    kw = {"frame": "manifold", "manifold": circle, "ramp": 0.2}
    op = ScriptedPush(0.1, 3.1, "normal", -20.0, **kw) + ScriptedPush(
        1.3, 1.9, "normal", -40.0, **kw
    )
    log = run(plant, ctrl, op, 3.2, robot=robot)
    xi = _plant_xi(circle, log.p_tcp)
    for (t0, t1), force in (((0.7, 1.3), 20.0), ((1.9, 3.0), 60.0)):
        w = (log.t >= t0) & (log.t < t1)
        expected = brentq(lambda e, f=force: k_perp(e) * e - f, 0.0, 0.05)
        assert -xi[w, 0].mean() == pytest.approx(expected, rel=0.02)
        assert -xi[w, 0].mean() < 0.75 * force / 2000.0  # clearly stiffer than the linear k0


def test_sensorless_soft_fixture_with_observer_deflects_by_estimate_over_k_perp():
    """Table II with a momentum observer (K_O = 30 s⁻¹) on a back-drivable arm (friction 10 %):
    the law's impedance sees J_g⁻ᵀ r, so ξ1 = ŵ_⊥/k_⊥ within 2 %, and the estimate is within
    6 % of the 30 N push (the stiction of the joints holds the rest)."""
    base = Robot.builtin()
    robot = Robot.builtin(friction=base.friction.scaled(0.1))
    circle = Circle([0.83, 0.0, 0.9], 0.15, orientation=SIGMA_R)
    fx = GuidanceFixture(circle, level="soft", sensor=False, observer=30.0)
    ctrl = fx.controller(robot, supervisor=False)  # the bare law and its observer
    assert isinstance(ctrl.observer, MomentumObserver) and ctrl.inner.transversal == "soft"
    q0 = robot.inverse_kinematics(circle.point_at(0.0), SIGMA_R)
    plant = MujocoPlant.from_robot(
        robot, PlantConfig(command_mode="torque"), sensor=ForceTorqueSensor(seed=1)
    )
    plant.reset(q0)
    op = ScriptedPush(0.1, 1.6, "normal", -30.0, frame="manifold", manifold=circle, ramp=0.3)
    log = run(plant, ctrl, op, 1.7, robot=robot)
    xi = _plant_xi(circle, log.p_tcp)
    w = (log.t >= 0.8) & (log.t < 1.4)
    est = log.telemetry["wrench_estimate"][w, :3]
    normal = np.array([circle.closest_point(p).frame[:, 1] for p in log.p_tcp[w]])
    est_perp = np.einsum("ij,ij->i", est, normal)
    k = fx.impedance.normal.k
    assert xi[w, 0].mean() == pytest.approx(est_perp.mean() / k, rel=0.02)
    assert est_perp.mean() == pytest.approx(-30.0, rel=0.06)
