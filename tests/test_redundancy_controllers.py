"""The controllers around the manifold laws on the 7-joint arm ``vfix7`` (n > 6 joints): the
admittance, the set point, the forbidden region, the safety supervisor, the momentum observer's
wrench estimate and the sensorless fixture (docs/redundancy.md). Plant quantities are measured
on the MuJoCo plant's TCP; the task-space behaviour is the 6-joint one, the extra joint follows
the null-space posture (:mod:`vfix.control.redundancy`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.control import Impedance
from vfix.control.admittance import AdmittanceController
from vfix.control.impedance import identify_impedance
from vfix.control.redundancy import NullSpace
from vfix.control.setpoint import SetpointController
from vfix.errors import ConfigurationError
from vfix.fixtures.forbidden_region import ForbiddenRegionController
from vfix.fixtures.observer import MomentumObserver
from vfix.fixtures.region import ForbiddenRegion
from vfix.fixtures.supervisor import SafetySupervisor, SupervisorConfig
from vfix.robot import Robot
from vfix.sim.operator import CompositeOperator, HandOperator, ScriptedPush
from vfix.sim.operators.base import Operator
from vfix.sim.plant import MujocoPlant, PlantConfig
from vfix.sim.runner import run
from vfix.sim.sensors import ForceTorqueSensor
from vfix.sim.trajectory import WaypointTrajectory

N = 7
DT = 1e-3
SIG7 = np.array([0.0, 0.0, math.pi])  # tool pointing down: well inside vfix7's workspace
# a stiff industrial drive, as tests/test_forbidden_region_plant.py (geared-arm rotor inertia)
STIFF_DRIVE = {
    "servo_bandwidth_hz": 100.0,
    "armature": (2.0, 2.0, 2.0, 1.5, 0.3, 0.3, 0.2),
}


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin(name="vfix7")


def q_at(robot: Robot, p) -> np.ndarray:
    return robot.inverse_kinematics(np.asarray(p, dtype=float), SIG7)


def velocity_plant(robot: Robot, q0: np.ndarray, noise: bool = True, **config) -> MujocoPlant:
    cfg = PlantConfig(command_mode="velocity", **(STIFF_DRIVE | config))
    sensor = (
        ForceTorqueSensor(noise_std_force=0.3, noise_std_torque=0.02, seed=0)
        if noise
        else ForceTorqueSensor(noise_std_force=0.0, noise_std_torque=0.0, seed=0)
    )
    plant = MujocoPlant.from_robot(robot, cfg, sensor=sensor)
    plant.reset(q0)
    return plant


class SineForce(Operator):
    """f(t) = amplitude · sin(2π f t) · direction (N), no moment."""

    def __init__(self, direction, amplitude: float, hz: float) -> None:
        self.u = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        self.amplitude = amplitude
        self.omega = 2.0 * math.pi * hz

    def add_wrench(self, t, p, R, v, omega, acc) -> None:
        acc[:3] += self.amplitude * math.sin(self.omega * t) * self.u


# ===================================================================== admittance controller
def test_admittance_on_vfix7_has_the_designed_apparent_mass_damping_stiffness(robot):
    """A 2 Hz, 15 N sinusoidal push along a diagonal, on the plant. The reference x^p is the
    design's impedance filter driven by the law's force (to round-off, as the 6-joint test);
    the plant's TCP tracks it within 0.5 % of the motion; fitted to the plant's TCP along the
    push, m ẍ + d ẋ + k x = f gives the design's m, d (Table IV tangential) within 1 % for the
    force the law measured and within 4 % for the operator's true force (the sensor's sample
    of delay), k within 10 %; the motion across the push stays below 1 % of the motion along
    it."""
    from vfix.control import ImpedanceFilter

    ctl = AdmittanceController(robot)
    assert ctl.null_space == NullSpace()
    p0 = np.array([0.45, 0.0, 0.45])
    q0 = q_at(robot, p0)
    u = np.array([1.0, -1.0, 1.0]) / math.sqrt(3.0)
    plant = velocity_plant(robot, q0, noise=False)
    log = run(plant, ctl, SineForce(u, 15.0, 2.0), 1.5, robot=robot)
    tel = log.telemetry
    design = Impedance.paper().tangential
    ref = ImpedanceFilter(design, DT, n=3)
    ref.reset(log.p_tcp[0])
    worst = 0.0
    for i in range(len(log)):
        pred = ref.step(tel["force"][i][:3], x_d=log.p_tcp[0]).x
        worst = max(worst, float(np.abs(tel["p_ref"][i] - pred).max()))
    assert worst < 1e-12
    x = (log.p_tcp - log.p_tcp[0]) @ u
    assert np.abs(log.p_tcp - tel["p_ref"]).max() <= 0.005 * np.abs(x).max()
    v = np.gradient(x, DT)
    a = np.gradient(v, DT)
    w = log.t > 0.3  # past the start transient
    for force, tol in ((tel["force"][:, :3], 0.01), (log.wrench_true[:, :3], 0.04)):
        m, d, k = identify_impedance(x[w], v[w], a[w], (force @ u)[w])
        assert m == pytest.approx(design.m, rel=tol)
        assert d == pytest.approx(design.d, rel=tol)
        assert k == pytest.approx(design.k, rel=0.1)
    across = (log.p_tcp - log.p_tcp[0]) - np.outer(x, u)
    assert np.abs(across).max() <= 0.01 * np.abs(x).max()


def test_admittance_null_space_parameters_are_checked(robot):
    with pytest.raises(ConfigurationError, match="null_space"):
        AdmittanceController(robot, null_space="stiff")
    with pytest.raises(ConfigurationError, match="rest_posture"):
        AdmittanceController(robot, null_space=NullSpace(rest_posture=np.zeros(6)))
    six = Robot.builtin()
    with pytest.raises(ConfigurationError, match=r"6-joint robot.*no null space"):
        AdmittanceController(six, null_space=NullSpace())


# ====================================================================== set-point controller
def test_setpoint_on_vfix7_converges_like_the_6_joint_law_and_returns_the_posture(robot):
    """(32) on the plant: the TCP reaches the set point with ė = −a_ξ e (the decay rate of the
    position error fitted over 0.2–0.8 s is a_ξ within 1 %; the servo's lag only delays it);
    a posture pushed off the rest posture in the null space returns toward it while the TCP
    stays at the point."""
    p0 = np.array([0.45, 0.0, 0.45])
    q0 = q_at(robot, p0)
    target = p0 + np.array([0.02, -0.01, 0.01])
    ctl = SetpointController(robot, target, null_space=NullSpace(rest_posture=q0))
    plant = velocity_plant(robot, q0, noise=False)
    log = run(plant, ctl, None, 1.0, robot=robot)
    e = np.linalg.norm(log.p_tcp - target, axis=1)
    w = (log.t >= 0.2) & (log.t <= 0.8)
    rate = -np.polyfit(log.t[w], np.log(e[w]), 1)[0]
    assert rate == pytest.approx(ctl.gains.a_xi, rel=0.01)
    # a self-motion: start off the rest posture with the same TCP pose
    J = robot.jacobian(q0)
    null = np.linalg.svd(J)[2][-1]
    q1 = q0 + 0.2 * null
    q1 = robot.inverse_kinematics(robot.fk(q0)[0], SIG7, q0=q1)
    ctl2 = SetpointController(robot, p0, null_space=NullSpace(rest_posture=q0))
    plant.reset(q1)
    log = run(plant, ctl2, None, 2.0, robot=robot)
    posture = np.linalg.norm(log.q - q0, axis=1)
    assert posture[-1] < 0.2 * posture[0]
    assert np.linalg.norm(log.p_tcp - p0, axis=1).max() < 2e-3


# ====================================================================== forbidden region
CORNER7 = np.array([0.5, -0.05, 0.4])


def _corner_operator() -> CompositeOperator:
    """As the 6-joint box-corner test, scaled to vfix7's drives: the hand drags the tool onto
    face x, down to the edge x|z and along it into the vertex (<= 15 N), then scripted 15 N
    pushes into the face, the edge and the vertex (<= 30 N in total). The 6-joint test's
    100 N is beyond a Panda-class arm: its wrist drives (τ_max = 12 N m, 0.25 m from the TCP
    here) saturate at about 38 N at the TCP, and the arm is then pushed through any fixture."""
    c = CORNER7
    hand = HandOperator(
        250.0,
        15.0,
        WaypointTrajectory(
            c + np.array([[0.06, 0.06, 0.06], [-0.03, 0.06, 0.06], [-0.03, 0.06, -0.03],
                          [-0.03, -0.03, -0.03]]),
            durations=0.8,
        ),
        max_force=15.0,
        force_noise_std=0.5,
        noise_cutoff_hz=10.0,
        seed=3,
    )  # fmt: skip
    s3 = 1.0 / math.sqrt(3.0)
    return CompositeOperator(
        [
            hand,
            ScriptedPush(0.9, 0.5, [-1.0, 0.0, 0.0], 15.0, ramp=0.1),
            ScriptedPush(1.7, 0.5, [-1.0, 0.0, -1.0], 15.0, ramp=0.1),
            ScriptedPush(2.5, 0.6, [-s3, -s3, -s3], 15.0, ramp=0.1),
        ]
    )


def test_forbidden_region_on_vfix7_keeps_its_penetration_bound_at_a_box_corner(robot):
    """The 6-joint box-corner test on vfix7: pushes of up to 30 N (the arm's drive limit is
    ~38 N here, :func:`_corner_operator`) into a face, an edge and the vertex penetrate at most
    0.1 mm (plant TCP), the states are visited in order, every law holds
    the same rest posture and the joints stay inside their limits."""
    region = ForbiddenRegion.box_corner(CORNER7)
    ctrl = ForbiddenRegionController(robot, region, orientation_reference=SIG7)
    assert ctrl.null_space == NullSpace()
    q0 = q_at(robot, CORNER7 + np.array([0.06, 0.06, 0.06]))
    log = run(velocity_plant(robot, q0), ctrl, _corner_operator(), 3.2, robot=robot)
    assert np.linalg.norm(log.wrench_true[:, :3], axis=1).max() <= 30.0 + 1e-9
    pen = -region.signed_distances(log.p_tcp).min()
    assert pen <= 1e-4
    names = ctrl.mode_names
    at = {t: names[log.mode[round(t / log.dt)]] for t in (1.2, 2.0, 2.9)}
    assert at == {1.2: "SURFACE:x", 2.0: "EDGE:x|z", 2.9: "VERTEX:x|y|z"}
    # every law got the same rest posture: the controller's q at reset
    for law in ctrl._hand._laws.values():
        np.testing.assert_array_equal(law.null_space.rest_posture, q0)
    lo, hi = robot.q_min, robot.q_max
    assert np.all(log.q > lo) and np.all(log.q < hi)


def test_forbidden_region_refuses_a_null_space_for_six_joints():
    region = ForbiddenRegion.box_corner(CORNER7)
    with pytest.raises(ConfigurationError, match=r"6-joint robot.*no null space"):
        ForbiddenRegionController(Robot.builtin(), region, null_space=NullSpace())


# ====================================================================== supervisor
def test_supervisor_sigma_min_on_vfix7_is_numpys_smallest_singular_value(robot):
    """The supervisor's singularity measure on the 6×7 Jacobian is σ_min of numpy's SVD, at
    every sample of a run on the plant (the law's J_g)."""
    p0 = np.array([0.45, 0.0, 0.45])
    q0 = q_at(robot, p0)
    law = SetpointController(robot, p0 + np.array([0.03, 0.0, 0.0]))
    sup = SafetySupervisor(law, robot, SupervisorConfig(sigma_min=0.01, stale_samples=None))
    log = run(velocity_plant(robot, q0), sup, None, 0.3, robot=robot)
    sigma = log.telemetry["sigma_min"]
    for i in range(0, len(log), 37):
        ref = np.linalg.svd(robot.jacobian(log.q[i]), compute_uv=False)[-1]
        assert sigma[i] == pytest.approx(ref, rel=1e-9)
    assert not sup.latched


# ====================================================================== momentum observer
def _observer_at_rest(robot: Robot, q: np.ndarray, tau_ext: np.ndarray) -> MomentumObserver:
    """The observer at rest at q with a constant external torque τ_ext: the drives hold the
    arm, τ_d = g(q) − τ_ext, for 2 s (K_O = 50 s⁻¹: converged to e^{−100})."""
    obs = MomentumObserver(robot, gain=50.0, dt=DT)
    z = np.zeros(N)
    obs.reset(q, z)
    tau = robot.gravity(q) - tau_ext
    for _ in range(2000):
        obs.update(q, z, tau)
    return obs


def test_wrench_estimate_on_vfix7_recovers_a_tcp_wrench_and_ignores_null_space_torques(robot):
    """τ_ext = J_gᵀ f (an operator at the TCP): the estimate is f to round-off. A torque in the
    dynamically consistent null space, N̄ᵀ z (J_g D⁻¹ N̄ᵀ z = 0: it does not accelerate the TCP,
    e.g. a push on the elbow's self-motion), is not attributed to the TCP: the estimate of
    J_gᵀ f + N̄ᵀ z is still f. A push on the elbow link (J_elbowᵀ f_e) is attributed by the part
    of it that accelerates the TCP: (J D⁻¹ Jᵀ)⁻¹ J D⁻¹ τ."""
    q = q_at(robot, [0.45, 0.0, 0.45])
    J = robot.jacobian(q)
    D = robot.mass_matrix(q)
    f = np.array([12.0, -7.0, 4.0, 0.8, -0.5, 0.3])
    obs = _observer_at_rest(robot, q, J.T @ f)
    np.testing.assert_allclose(obs.wrench_estimate(q), f, rtol=0, atol=1e-9 * np.abs(f).max())
    Di = np.linalg.inv(D)
    Lam = np.linalg.inv(J @ Di @ J.T)
    Nbar_T = np.eye(N) - J.T @ Lam @ J @ Di
    z = np.array([3.0, -2.0, 1.5, 4.0, -1.0, 0.5, 2.0])
    tau_null = Nbar_T @ z
    assert np.linalg.norm(tau_null) > 1.0  # a real null-space torque
    obs = _observer_at_rest(robot, q, J.T @ f + tau_null)
    np.testing.assert_allclose(obs.wrench_estimate(q), f, rtol=0, atol=1e-8 * np.abs(f).max())
    # a push on the elbow (the 4th joint's origin): the dynamically consistent part only
    J_e = _point_jacobian(robot, q, 4)
    f_e = np.array([0.0, 20.0, 0.0])
    tau_e = J_e.T @ f_e
    obs = _observer_at_rest(robot, q, tau_e)
    est = obs.wrench_estimate(q)
    np.testing.assert_allclose(est, Lam @ J @ Di @ tau_e, rtol=1e-9, atol=1e-9)
    # ... which is not the least-squares wrench (J Jᵀ)⁻¹ J τ a kinematic inverse would give
    lsq = np.linalg.lstsq(J.T, tau_e, rcond=None)[0]
    assert np.linalg.norm(est - lsq) > 0.05 * np.linalg.norm(lsq)


def _point_jacobian(robot: Robot, q: np.ndarray, joint: int) -> np.ndarray:
    """The translational Jacobian (3, n) of the origin of joint ``joint`` (1-based) by finite
    differences of its world position (Pinocchio's forward kinematics)."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()

    def origin(qq: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(model, data, qq)
        return data.oMi[joint].translation.copy()

    h = 1e-7
    cols = [(origin(q + h * e) - origin(q - h * e)) / (2 * h) for e in np.eye(N)]
    return np.array(cols).T


# ====================================================================== sensorless variant
def test_sensorless_fixture_on_vfix7_estimates_the_push_within_6_percent(robot):
    """Table II with a momentum observer on vfix7 (friction scaled to 10 %, as the 6-joint
    test): a soft dynamic SFC-less path fixture (PFC) pushed by 30 N normal to a circle; the
    law's impedance sees the estimate, so ξ1 = ŵ_⊥/k_⊥ within 2 %, and the estimate is within
    6 % of the push."""
    from vfix.fixtures.guidance import GuidanceFixture
    from vfix.geometry import Circle

    base = Robot.builtin(name="vfix7")
    robot7 = Robot.builtin(name="vfix7", friction=base.friction.scaled(0.1))
    circle = Circle([0.45, 0.0, 0.45], 0.08, orientation=SIG7)
    fx = GuidanceFixture(circle, level="soft", sensor=False, observer=30.0)
    ctrl = fx.controller(robot7, supervisor=False)
    assert isinstance(ctrl.observer, MomentumObserver)
    q0 = robot7.inverse_kinematics(circle.point_at(0.0), SIG7)
    plant = MujocoPlant.from_robot(
        robot7, PlantConfig(command_mode="torque"), sensor=ForceTorqueSensor(seed=1)
    )
    plant.reset(q0)
    op = ScriptedPush(0.1, 1.6, "normal", -30.0, frame="manifold", manifold=circle, ramp=0.3)
    log = run(plant, ctrl, op, 1.7, robot=robot7)
    w = (log.t >= 0.8) & (log.t < 1.4)
    est = log.telemetry["wrench_estimate"][w, :3]
    frames = [circle.closest_point(p) for p in log.p_tcp[w]]
    normal = np.array([c.frame[:, 1] for c in frames])
    est_perp = np.einsum("ij,ij->i", est, normal)
    xi = np.array([c.xi[0] for c in frames])
    k = fx.impedance.normal.k
    assert xi.mean() == pytest.approx(est_perp.mean() / k, rel=0.02)
    assert est_perp.mean() == pytest.approx(-30.0, rel=0.06)


def test_setpoint_null_space_parameters_are_checked(robot):
    with pytest.raises(ConfigurationError, match="null_space must be"):
        SetpointController(robot, null_space={"stiffness": 1.0})
    with pytest.raises(ConfigurationError, match=r"6-joint robot.*no null space"):
        SetpointController(Robot.builtin(), null_space=NullSpace())
    assert SetpointController(Robot.builtin()).null_space is None
    assert SetpointController(robot).null_space == NullSpace()
