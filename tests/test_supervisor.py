"""SafetySupervisor: every injected fault triggers the documented fallback, the command stays
finite and inside the limits, and the latch releases as documented.

Closed-loop cases run on the MuJoCo plant (1 ms, friction on); the wrapped controllers are
the library's fixtures or small stand-ins defined here (the supervisor wraps ANY controller).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError, SingularityError
from vfix.fixtures import GuidanceFixture, SafetySupervisor, SupervisorConfig
from vfix.fixtures.supervisor import FAULT_BITS, decode_faults
from vfix.geometry import Circle
from vfix.robot import Robot
from vfix.sim import ForceTorqueSensor, MujocoPlant, PlantConfig, ScriptedPush, SensorFault, run

SIGMA_R = [0.0, math.pi / 4.0, math.pi - 0.1]
Q_HOME = np.array([0.0, 0.5, 0.5, 0.0, 1.2, 0.0])


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


@pytest.fixture(scope="module")
def circle() -> Circle:
    return Circle([0.83, 0.0, 0.9], 0.15, orientation=SIGMA_R)


class _NanTolerantRobot:
    """The robot as the runner sees it, but the sensor-to-TCP conversion passes a non-finite
    reading through as NaN (``Robot.wrench_sensor_to_world_tcp`` rejects it, so a NaN sensor
    fault would stop the runner before the controller sees it)."""

    def __init__(self, robot: Robot) -> None:
        self._robot = robot

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def wrench_sensor_to_world_tcp(self, q, w):
        w = np.asarray(w, dtype=float)
        if not np.all(np.isfinite(w)):
            return np.full(6, np.nan)
        return self._robot.wrench_sensor_to_world_tcp(q, w)


class JointRamp:
    """Stand-in controller: gravity compensation + joint PD tracking a ramp of one joint."""

    command_mode = "torque"
    mode_names = ("ramp",)

    def __init__(self, robot: Robot, joint: int, speed: float, stop: float) -> None:
        self.robot, self.joint, self.speed, self.stop = robot, joint, speed, stop
        d = np.diag(robot.mass_matrix(Q_HOME))
        self.kp, self.kd = 400.0 * d, 40.0 * d

    def reset(self, q, dq, t=0.0):
        self.q0 = np.array(q, copy=True)
        self.t0 = t
        self.resets = getattr(self, "resets", 0) + 1

    def step(self, q, dq, wrench, t):
        qd = self.q0.copy()
        dqd = np.zeros(6)
        target = self.q0[self.joint] + self.speed * (t - self.t0)
        if (self.speed > 0 and target < self.stop) or (self.speed < 0 and target > self.stop):
            dqd[self.joint] = self.speed
            qd[self.joint] = target
        elif self.speed != 0.0:
            qd[self.joint] = self.stop
        return self.robot.gravity(q) + self.kp * (qd - q) + self.kd * (dqd - dq)

    def telemetry(self):
        return {"mode": 0}


class BigTorque(JointRamp):
    """Stand-in: holds, then from ``t_on`` commands 1.5·τ_max on joint 2."""

    def __init__(self, robot: Robot, t_on: float) -> None:
        super().__init__(robot, 1, 0.0, 0.0)
        self.t_on = t_on

    def step(self, q, dq, wrench, t):
        tau = super().step(q, dq, wrench, t)
        if t >= self.t_on:
            tau[1] = 1.5 * self.robot.tau_max[1]
        return tau


def _run(robot, controller, q0, duration, *, operator=None, sensor=None, mode="torque"):
    sensor = sensor or ForceTorqueSensor(noise_std_force=0.5, noise_std_torque=0.02, seed=7)
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode=mode), sensor=sensor)
    plant.reset(q0)
    return run(plant, controller, operator, duration, robot=_NanTolerantRobot(robot))


def _assert_command_finite_and_within_limits(log, robot, mode):
    assert np.all(np.isfinite(log.command))
    lim = robot.tau_max if mode == "torque" else robot.dq_max
    assert np.all(np.abs(log.command) <= lim * (1.0 + 1e-12))


def _first(mask):
    idx = np.flatnonzero(mask)
    assert idx.size, "the condition never occurred"
    return int(idx[0])


def _plant_xi(circle, P):
    return np.array([circle.closest_point(p).xi for p in P])


# ----------------------------------------------------------------------------- sensor faults
def test_nan_wrench_latches_sensor_fault_holds_velocity_and_recovers_after_dwell(robot, circle):
    fx = GuidanceFixture(circle, level="hard", law="kinematic")
    sup = SafetySupervisor(fx.controller(robot), robot, SupervisorConfig(dwell_time=0.3))
    q0 = robot.inverse_kinematics(circle.point_at(0.0), SIGMA_R)
    sensor = ForceTorqueSensor(
        noise_std_force=0.5, noise_std_torque=0.02, seed=3, faults=[SensorFault("nan", 0.3, 0.4)]
    )
    op = ScriptedPush(0.05, 1.1, "tangent", 15.0, frame="manifold", manifold=circle, ramp=0.1)
    log = _run(robot, sup, q0, 1.2, operator=op, sensor=sensor, mode="velocity")
    code = log.telemetry["supervisor"]
    k = _first(code != 0)
    assert log.t[k] == pytest.approx(0.3, abs=1.5e-3)
    assert code[k] & FAULT_BITS["sensor_nonfinite"]
    latched = code != 0
    assert np.all(log.command[latched] == 0.0)  # velocity fallback: q̇_ref = 0
    assert log.mode[k] == sup.mode_names.index("fallback")
    # the NaN window ends at 0.4 s; after 0.3 s clear the inner law runs again
    back = _first((log.t > 0.4) & (code == 0))
    assert log.t[back] == pytest.approx(0.4 + 0.3, abs=2e-3)
    assert np.all(code[back:] == 0) and np.all(log.mode[back:] == 0)
    assert np.abs(log.dq[back + 200 :]).max() > 1e-3  # guided motion resumed
    assert np.abs(_plant_xi(circle, log.p_tcp)).max() < 0.5e-3  # still a hard fixture
    _assert_command_finite_and_within_limits(log, robot, "velocity")


def test_stale_sensor_latches_after_stale_samples_and_holds_with_damping(robot, circle):
    fx = GuidanceFixture(circle, level="soft", law="dynamic")
    cfg = SupervisorConfig(stale_samples=40, dwell_time=None)
    sup = SafetySupervisor(fx.controller(robot), robot, cfg)
    q0 = robot.inverse_kinematics(circle.point_at(0.0), SIGMA_R)
    sensor = ForceTorqueSensor(
        noise_std_force=0.5, noise_std_torque=0.02, seed=4, faults=[SensorFault("stale", 0.3, 0.6)]
    )
    log = _run(robot, sup, q0, 0.8, sensor=sensor)
    code = log.telemetry["supervisor"]
    k = _first(code != 0)
    # frozen from 0.3 s: the 40th unchanged sample is at 0.3 + 0.039 s
    assert log.t[k] == pytest.approx(0.339, abs=1.5e-3)
    assert decode_faults(code[k]) == ("sensor_stale",)
    # latched without dwell: stays in the fallback after the sensor recovered (0.6 s)
    assert np.all(code[k:] != 0)
    # fallback τ = g(q) − K_d q̇ with K_d = damping · diag(D(q_fault))
    K_d = cfg.damping * np.diag(robot.mass_matrix(log.q[k]))
    for i in range(k, len(log.t), 50):
        expected = robot.gravity(log.q[i]) - K_d * log.dq[i]
        assert log.command[i] == pytest.approx(expected, abs=1e-9)
    _assert_command_finite_and_within_limits(log, robot, "torque")


# ----------------------------------------------------------------------------- feasibility
def test_pulling_the_tool_towards_the_circle_axis_trips_infeasible_at_the_beta_margin(
    robot, circle
):
    """A soft fixture (k_⊥ = 400 N/m) and a 70 N pull towards the circle's centre: the
    feasibility ratio ρ/r (= 1/β) falls; the supervisor trips where it reaches the 0.2 margin
    (ρ = 30 mm), long before the projection degenerates on the axis."""
    fx = GuidanceFixture(circle, level="soft", law="dynamic", normal_stiffness=400.0)
    sup = SafetySupervisor(fx.controller(robot), robot, SupervisorConfig(dwell_time=None))
    q0 = robot.inverse_kinematics(circle.point_at(0.0), SIGMA_R)
    op = ScriptedPush(0.05, 1.5, "normal", -70.0, frame="manifold", manifold=circle, ramp=0.3)
    log = _run(robot, sup, q0, 1.5, operator=op)
    code = log.telemetry["supervisor"]
    ratio = log.telemetry["feasibility_ratio"]
    k = _first(code != 0)
    assert decode_faults(code[k]) == ("infeasible",)
    assert ratio[k] <= 0.2 < ratio[k - 1]
    rho = np.linalg.norm(log.p_tcp[k, :2] - circle.center[:2])
    assert rho / circle.radius == pytest.approx(ratio[k], abs=0.01)
    assert np.all(log.mode[k:] == sup.mode_names.index("fallback"))
    _assert_command_finite_and_within_limits(log, robot, "torque")


# ----------------------------------------------------------------------------- joint space
def test_joint_limit_approach_trips_at_the_margin_and_the_damped_hold_stays_inside(robot):
    q0 = Q_HOME.copy()
    q0[0] = 2.6
    q_max = robot.q_max[0]
    ctrl = JointRamp(robot, 0, 0.4, q_max + 0.3)  # the stand-in would drive through the limit
    cfg = SupervisorConfig(q_margin=0.05, stale_samples=None)
    sup = SafetySupervisor(ctrl, robot, cfg)
    log = _run(robot, sup, q0, 1.3)
    code = log.telemetry["supervisor"]
    k = _first(code != 0)
    assert code[k] & FAULT_BITS["joint_position"]
    assert log.q[k, 0] >= q_max - 0.05 > log.q[k - 1, 0]
    assert log.q[:, 0].max() < q_max  # braked inside the hard limit
    assert np.abs(log.dq[-1, 0]) < 0.01
    _assert_command_finite_and_within_limits(log, robot, "torque")


def test_stretched_elbow_trips_the_singularity_check_before_the_singularity(robot):
    q0 = Q_HOME.copy()
    q0[2] = -0.9
    ctrl = JointRamp(robot, 2, -0.5, -1.6)  # towards the stretched elbow at q3 ≈ −1.35 rad
    sup = SafetySupervisor(ctrl, robot, SupervisorConfig(sigma_min=0.05, stale_samples=None))
    log = _run(robot, sup, q0, 1.2)
    code = log.telemetry["supervisor"]
    sigma = log.telemetry["sigma_min"]
    k = _first(code != 0)
    assert decode_faults(code[k]) == ("singular",)
    assert sigma[k] < 0.05 <= sigma[k - 1]
    assert sigma.min() > 0.02  # the damped hold stopped it well before σ_min → 0
    _assert_command_finite_and_within_limits(log, robot, "torque")


def test_torque_command_beyond_tau_max_trips_command_limit_and_is_never_applied(robot):
    sup = SafetySupervisor(BigTorque(robot, 0.2), robot, SupervisorConfig(stale_samples=None))
    log = _run(robot, sup, Q_HOME, 0.5)
    code = log.telemetry["supervisor"]
    k = _first(code != 0)
    assert log.t[k] == pytest.approx(0.2, abs=1e-9)
    assert decode_faults(code[k]) == ("command_limit",)
    assert "beyond the limit" in sup.last_fault_message
    _assert_command_finite_and_within_limits(log, robot, "torque")
    assert np.abs(log.q[-1] - Q_HOME).max() < 0.05  # held, no fling


# ----------------------------------------------------------------------------- unit level
class _Stub:
    """A controller whose behaviour is scripted per call."""

    command_mode = "torque"
    mode_names = ("a", "b")

    def __init__(self) -> None:
        self.raise_next: Exception | None = None
        self.command = np.zeros(6)
        self.resets = 0

    def reset(self, q, dq, t=0.0):
        self.resets += 1

    def step(self, q, dq, wrench, t):
        if self.raise_next is not None:
            raise self.raise_next
        return self.command.copy()

    def telemetry(self):
        return {"mode": 1, "feasible": True}


def test_manual_latch_needs_recover_which_is_refused_while_the_condition_persists(robot):
    stub = _Stub()
    sup = SafetySupervisor(stub, robot, SupervisorConfig(dwell_time=None, stale_samples=None))
    q, dq, w = Q_HOME.copy(), np.zeros(6), np.zeros(6)
    sup.reset(q, dq, 0.0)
    stub.raise_next = SingularityError("Ĵ singular")
    out = sup.step(q, dq, w, 0.0)
    assert sup.latched and sup.fault_names == ("singular",)
    assert out == pytest.approx(robot.gravity(q))  # hold: g(q) − K_d·0
    assert not sup.recover()  # the law still raises
    stub.raise_next = None
    for k in range(1, 5):
        sup.step(q, dq, w, 1e-3 * k)
    assert sup.latched  # no dwell: stays latched
    assert sup.recover() and not sup.latched
    resets = stub.resets
    sup.step(q, dq, w, 0.01)
    assert stub.resets == resets + 1  # bumpless restart of the wrapped controller
    tel = sup.telemetry()
    assert tel["supervisor"] == 0 and tel["mode"] == 1 and tel["supervisor_fallback"] is False


def test_nonfinite_state_and_command_never_reach_the_output(robot):
    stub = _Stub()
    sup = SafetySupervisor(stub, robot, SupervisorConfig(stale_samples=None))
    sup.reset(Q_HOME, np.zeros(6), 0.0)
    stub.command = np.full(6, np.nan)
    out = sup.step(Q_HOME, np.zeros(6), np.zeros(6), 0.0)
    assert "command_nonfinite" in sup.fault_names and np.all(np.isfinite(out))
    q_bad = Q_HOME.copy()
    q_bad[3] = np.nan
    out = sup.step(q_bad, np.zeros(6), np.zeros(6), 1e-3)
    assert "state_nonfinite" in sup.conditions
    assert out == pytest.approx(np.clip(robot.gravity(Q_HOME), -robot.tau_max, robot.tau_max))
    assert sup.telemetry()["mode"] == sup.mode_names.index("fallback") == 2


def test_velocity_admittance_fallback_moves_along_the_wrench_and_not_into_a_limit(robot):
    class VelStub(_Stub):
        command_mode = "velocity"

    stub = VelStub()
    cfg = SupervisorConfig(velocity_fallback="admittance", stale_samples=None, sigma_min=0.05)
    sup = SafetySupervisor(stub, robot, cfg)
    sup.reset(Q_HOME, np.zeros(6), 0.0)
    stub.raise_next = SingularityError("test")
    w = np.array([10.0, -5.0, 4.0, 0.2, 0.0, -0.1])
    out = sup.step(Q_HOME, np.zeros(6), w, 0.0)
    d_t, d_r = cfg.admittance_damping
    v = np.concatenate([w[:3] / d_t, w[3:] / d_r])
    # damped least squares: J q̇ = v up to (λ/σ)² with λ = sigma_min, σ ≥ 0.44 here
    assert np.linalg.norm(robot.jacobian(Q_HOME) @ out - v) <= 0.02 * np.linalg.norm(v)
    # joint 1 at its upper margin: a q̇_ref component towards the limit is removed
    q = Q_HOME.copy()
    q[0] = robot.q_max[0] - 0.01
    J = robot.jacobian(q)
    w_up = np.zeros(6)
    w_up[:3] = 20.0 * np.cross([0.0, 0.0, 1.0], robot.fk(q)[0])  # tangential: turns joint 1 up
    assert (np.linalg.solve(J, np.concatenate([w_up[:3] / d_t, np.zeros(3)])))[0] > 0
    out = sup.step(q, np.zeros(6), w_up, 1e-3)
    assert out[0] == 0.0 and np.all(np.isfinite(out))
    assert np.all(np.abs(out) <= robot.dq_max * cfg.dq_ratio)


def test_time_not_advancing_counts_as_stale_and_sensor_timestamps_are_checked(robot):
    stub = _Stub()
    sup = SafetySupervisor(stub, robot, SupervisorConfig(stale_samples=3, dwell_time=None))
    sup.reset(Q_HOME, np.zeros(6), 0.0)
    rng = np.random.default_rng(0)
    sup.step(Q_HOME, np.zeros(6), rng.normal(size=6), 0.0)
    sup.step(Q_HOME, np.zeros(6), rng.normal(size=6), 0.0)  # same t again
    assert sup.fault_names == ("sensor_stale",)
    sup2 = SafetySupervisor(_Stub(), robot, SupervisorConfig(stale_samples=3))
    sup2.reset(Q_HOME, np.zeros(6), 0.0)
    for k in range(3):
        sup2.step(Q_HOME, np.zeros(6), rng.normal(size=6), 1e-3 * k, sensor_time=0.5)
    assert sup2.fault_names == ("sensor_stale",)


def test_decode_faults_and_config_validation():
    assert decode_faults(0) == ()
    code = FAULT_BITS["singular"] | FAULT_BITS["sensor_stale"]
    assert decode_faults(code) == ("sensor_stale", "singular")
    assert len(set(FAULT_BITS.values())) == len(FAULT_BITS)
    for kwargs, name in [
        ({"dq_ratio": 1.5}, "dq_ratio"),
        ({"beta_margin": 1.0}, "beta_margin"),
        ({"stale_samples": 1}, "stale_samples"),
        ({"velocity_fallback": "coast"}, "velocity_fallback"),
        ({"damping": 0.0}, "damping"),
        ({"dwell_time": -1.0}, "dwell_time"),
    ]:
        with pytest.raises(ConfigurationError) as info:
            SupervisorConfig(**kwargs)
        assert info.value.name == name


def test_wrapping_an_object_that_is_not_a_controller_raises(robot):
    with pytest.raises(ConfigurationError, match="Controller protocol"):
        SafetySupervisor(object(), robot)
