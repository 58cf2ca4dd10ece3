"""Properties of the MuJoCo plant and the F/T sensor model (vfix.sim.plant, vfix.sim.sensors)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError, InvalidRobotModel, SimulationError
from vfix.robot import Robot
from vfix.sim.plant import MujocoPlant, PlantConfig
from vfix.sim.sensors import (
    ForceTorqueSensor,
    sensor_wrench_from_world,
    world_wrench_from_sensor,
)

Q_TEST = np.array([0.2, 0.4, 0.3, 0.5, 0.9, -0.4])


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


def random_q(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    lo = np.maximum(robot.q_min, -3.0)
    hi = np.minimum(robot.q_max, 3.0)
    return lo + (hi - lo) * (0.1 + 0.8 * rng.random(6))


def hold(plant: MujocoPlant, command: np.ndarray, steps: int, wrench=None) -> None:
    w = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
    for _ in range(steps):
        plant.step(command, w)


# ----------------------------------------------------------------------------- kinematics


def test_plant_tcp_pose_equals_robot_fk_to_1e9_at_random_configurations(robot):
    plant = MujocoPlant.from_robot(robot)
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = random_q(robot, rng)
        plant.reset(q)
        p, R = plant.tcp_pose()
        p_ref, R_ref = robot.fk(q)
        assert np.max(np.abs(p - p_ref)) < 1e-9
        assert np.max(np.abs(R - R_ref)) < 1e-9


def test_plant_tcp_velocity_equals_geometric_jacobian_times_dq(robot):
    plant = MujocoPlant.from_robot(robot)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = random_q(robot, rng)
        dq = rng.normal(0.0, 0.5, 6)
        plant.reset(q, dq)
        v, om = plant.tcp_velocity()
        twist = robot.jacobian(q) @ dq
        assert np.max(np.abs(v - twist[:3])) < 1e-9
        assert np.max(np.abs(om - twist[3:])) < 1e-9


def test_plant_mass_matrix_equals_robot_mass_matrix(robot):
    plant = MujocoPlant.from_robot(robot)
    plant.reset(Q_TEST)
    assert np.max(np.abs(plant.mass_matrix() - robot.mass_matrix(Q_TEST))) < 1e-9


# ----------------------------------------------------------------------------- torque mode


def test_gravity_torque_from_robot_holds_the_arm_still_without_friction(robot):
    # friction off: only the gravity torque can hold the arm (no stiction help)
    plant = MujocoPlant.from_robot(robot, PlantConfig(friction=False))
    plant.reset(Q_TEST)
    g = robot.gravity(Q_TEST)
    assert np.max(np.abs(g)) > 10.0  # a real load
    hold(plant, g, 1000)
    assert np.max(np.abs(plant.q - Q_TEST)) < 1e-8
    assert np.max(np.abs(plant.dq)) < 1e-8
    # and without it, the arm falls
    plant.reset(Q_TEST)
    hold(plant, np.zeros(6), 100)
    assert np.max(np.abs(plant.q - Q_TEST)) > 1e-3


def _rk4_reference(robot, q0, tau, T, h):
    def f(x):
        q, dq = x[:6], x[6:]
        return np.concatenate((dq, robot.forward_dynamics(q, dq, tau, friction=False)))

    x = np.concatenate((q0, np.zeros(6)))
    for _ in range(round(T / h)):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[:6], x[6:]


def test_constant_torque_matches_pinocchio_forward_dynamics_with_first_order_error(robot):
    """Semi-implicit Euler at h: global error O(h) -> error(h) ≈ 2 error(h/2), bounded.

    For a constant acceleration a, semi-implicit Euler gives q_n = a T²/2 + a h T/2: the stated
    tolerance is |Δq| <= 1.1 · h T max|q̈| / 2 (10 % for the slowly varying q̈), against an RK4
    solution of Pinocchio's forward dynamics at 0.1 ms.
    """
    tau = robot.gravity(Q_TEST) + np.array([0.0, 25.0, 0.0, 0.0, 0.0, 0.0])
    T = 0.2
    q_ref, _ = _rk4_reference(robot, Q_TEST, tau, T, 1e-4)
    assert np.max(np.abs(q_ref - Q_TEST)) > 0.01  # it really moves
    qdd_max = np.max(np.abs(robot.forward_dynamics(Q_TEST, np.zeros(6), tau, friction=False)))
    errors = []
    for substeps in (2, 4):
        plant = MujocoPlant.from_robot(robot, PlantConfig(friction=False, substeps=substeps))
        plant.reset(Q_TEST)
        hold(plant, tau, round(T / plant.dt))
        errors.append(np.max(np.abs(plant.q - q_ref)))
        assert errors[-1] < 1.1 * 0.5 * plant.timestep * T * qdd_max
    assert 1.8 < errors[0] / errors[1] < 2.2  # first order in h


def test_torque_command_is_clipped_to_the_torque_limits(robot):
    plant = MujocoPlant.from_robot(robot, PlantConfig(friction=False))
    plant.reset(Q_TEST)
    cmd = 10.0 * robot.tau_max * np.array([1, -1, 1, -1, 1, -1])
    plant.step(cmd, np.zeros(6))
    assert np.allclose(plant.joint_torque(), np.sign(cmd) * robot.tau_max, rtol=0, atol=1e-12)


def test_operator_force_acts_at_the_tcp_point_as_jacobian_transpose(robot):
    """From rest, without gravity/friction: Δq̇ over one period ≈ dt D⁻¹ J_gᵀ w."""
    plant = MujocoPlant.from_robot(robot, PlantConfig(friction=False, gravity=(0, 0, 0)))
    plant.reset(Q_TEST)
    w = np.array([30.0, -20.0, 10.0, 1.0, 2.0, -1.5])
    plant.step(np.zeros(6), w)
    expected = plant.dt * np.linalg.solve(robot.mass_matrix(Q_TEST), robot.jacobian(Q_TEST).T @ w)
    assert np.max(np.abs(plant.dq - expected)) < 1e-3 * np.max(np.abs(expected))


def test_payload_matches_robot_with_payload_gravity(robot):
    mass, com = 3.0, np.array([0.02, -0.01, 0.05])
    inertia = np.array([0.004, 0.005, 0.006])
    plant = MujocoPlant.from_robot(
        robot,
        PlantConfig(friction=False, payload_mass=mass, payload_com=com, payload_inertia=inertia),
    )
    heavy = robot.with_payload(mass, com, np.diag(inertia))
    plant.reset(Q_TEST)
    assert np.max(np.abs(plant.mass_matrix() - heavy.mass_matrix(Q_TEST))) < 1e-9
    hold(plant, heavy.gravity(Q_TEST), 500)
    assert np.max(np.abs(plant.q - Q_TEST)) < 1e-8


# ----------------------------------------------------------------------------- velocity mode


def _rise_time(t: np.ndarray, y: np.ndarray, final: float) -> float:
    def crossing(level: float) -> float:
        i = int(np.argmax(y >= level * final))
        return t[i - 1] + (level * final - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1])

    return crossing(0.9) - crossing(0.1)


@pytest.mark.parametrize(
    ("bandwidth_hz", "dt", "substeps"),
    [(10.0, 1e-3, 2), (30.0, 1e-3, 2), (100.0, 5e-4, 1), (100.0, 2.5e-4, 2)],
)
def test_velocity_servo_step_rise_time_matches_documented_bandwidth(
    robot, bandwidth_hz, dt, substeps
):
    """Documented: 10–90 % rise time 1.459/ω_c, overshoot e⁻² (13.5 %), for k_v = ω_c D_ii.

    Rise time within 20 %; overshoot within 25 % of e⁻²: the other joints' servos are stiff but
    not rigid (single-joint model approximate), and the discretization at ω_c h = 0.31 (100 Hz,
    h = 0.5 ms) raises it to ≈ 16 %.
    """
    cfg = PlantConfig(
        command_mode="velocity",
        friction=False,
        servo_bandwidth_hz=bandwidth_hz,
        dt=dt,
        substeps=substeps,
    )
    plant = MujocoPlant.from_robot(robot, cfg)
    plant.reset(Q_TEST)
    wc = 2.0 * math.pi * bandwidth_hz
    D = robot.mass_matrix(Q_TEST)
    assert np.allclose(plant.servo_kv, wc * np.diag(D), rtol=1e-9)
    step = 0.02  # small enough that k_v · step stays below the torque limit (linear regime)
    ref = np.array([step, 0.0, 0.0, 0.0, 0.0, 0.0])
    n = round(12.0 / wc / plant.dt) + 5
    t = np.arange(n + 1) * plant.dt
    y = np.zeros(n + 1)
    peak = 0.0
    for k in range(n):
        plant.step(ref, np.zeros(6))
        y[k + 1] = plant.dq[0]
        peak = max(peak, float(np.max(np.abs(plant.joint_torque()) / robot.tau_max)))
    assert peak < 1.0
    rise = _rise_time(t, y, step)
    assert abs(rise - 1.459 / wc) < 0.2 * 1.459 / wc
    overshoot = y.max() / step - 1.0
    assert abs(overshoot - math.exp(-2.0)) < 0.25 * math.exp(-2.0)


@pytest.mark.parametrize("bandwidth_hz", [100.0, 250.0])
def test_velocity_servo_settles_at_random_configurations_without_friction(robot, bandwidth_hz):
    """The k_v feedback is implicit: stable even on light wrist joints at high bandwidth."""
    rng = np.random.default_rng(4)
    cfg = PlantConfig(
        command_mode="velocity",
        friction=False,
        servo_bandwidth_hz=bandwidth_hz,
        velocity_limit_action="ignore",
    )
    plant = MujocoPlant.from_robot(robot, cfg)
    for _ in range(4):
        plant.reset(random_q(robot, rng))
        ref = rng.normal(0.0, 0.3, 6)
        hold(plant, ref, 100)
        hold(plant, np.zeros(6), 150)
        assert np.max(np.abs(plant.dq)) < 1e-5


def test_velocity_servo_integral_removes_steady_error_under_constant_load(robot):
    cfg = PlantConfig(command_mode="velocity", servo_feedforward=False)
    plant = MujocoPlant.from_robot(robot, cfg)
    plant.reset(Q_TEST)
    ref = np.array([0.0, 0.1, -0.1, 0.0, 0.0, 0.0])
    hold(plant, ref, 400)
    assert np.max(np.abs(plant.dq - ref)) < 1e-3


def test_velocity_mode_respects_torque_limits(robot):
    cfg = PlantConfig(command_mode="velocity", torque_limits=5.0, velocity_limit_action="ignore")
    plant = MujocoPlant.from_robot(robot, cfg)
    plant.reset(Q_TEST)
    plant.step(np.full(6, 3.0), np.zeros(6))
    assert np.max(np.abs(plant.joint_torque())) <= 5.0 + 1e-12


# ----------------------------------------------------------------------------- friction


def test_torque_below_coulomb_level_leaves_joints_still_and_above_moves_them(robot):
    plant = MujocoPlant.from_robot(robot, PlantConfig(gravity=(0.0, 0.0, 0.0)))
    plant.reset(Q_TEST)
    coulomb = np.asarray(robot.friction.coulomb)
    hold(plant, 0.8 * coulomb, 1000)
    assert np.max(np.abs(plant.q - Q_TEST)) < 1e-5
    plant.reset(Q_TEST)
    hold(plant, 1.5 * coulomb, 200)
    assert np.all(np.abs(plant.q - Q_TEST) > 1e-4)


def test_friction_defaults_come_from_the_description_file(robot):
    plant = MujocoPlant(robot.description_path)
    assert np.allclose(plant.viscous, robot.friction.viscous)
    assert np.allclose(plant.coulomb, robot.friction.coulomb)
    assert np.allclose(plant.tau_max, robot.tau_max)
    assert np.allclose(plant.dq_max, robot.dq_max)


# ----------------------------------------------------------------------------- monitoring / misuse


def test_velocity_limit_violation_raises_when_configured(robot):
    cfg = PlantConfig(velocity_limit_action="raise", friction=False, gravity=(0, 0, 0))
    plant = MujocoPlant.from_robot(robot, cfg)
    dq0 = np.zeros(6)
    dq0[5] = 1.5 * robot.dq_max[5]
    plant.reset(Q_TEST, dq0)
    with pytest.raises(SimulationError, match="velocity limit"):
        plant.step(np.zeros(6), np.zeros(6))


def test_velocity_limit_violation_is_counted_when_warning(robot):
    plant = MujocoPlant.from_robot(robot, PlantConfig(friction=False, gravity=(0, 0, 0)))
    dq0 = np.zeros(6)
    dq0[5] = 1.5 * robot.dq_max[5]
    plant.reset(Q_TEST, dq0)
    hold(plant, np.zeros(6), 3)
    assert plant.velocity_limit_violations == 3
    assert plant.max_velocity_ratio > 1.4


def test_reset_outside_joint_limits_raises(robot):
    plant = MujocoPlant.from_robot(robot)
    q = Q_TEST.copy()
    q[1] = robot.q_max[1] + 0.1
    with pytest.raises(ConfigurationError, match="q0 must lie inside the joint limits"):
        plant.reset(q)


def test_non_finite_command_raises_simulation_error(robot):
    plant = MujocoPlant.from_robot(robot)
    plant.reset(Q_TEST)
    with pytest.raises(SimulationError, match="non-finite"):
        plant.step(np.array([0, 0, np.nan, 0, 0, 0.0]), np.zeros(6))


def test_missing_tcp_frame_raises_invalid_robot_model(robot):
    with pytest.raises(InvalidRobotModel, match="no_such_frame"):
        MujocoPlant(robot.description_path, PlantConfig(tcp_frame="no_such_frame"))


def test_plant_config_rejects_bad_values():
    with pytest.raises(ConfigurationError, match="substeps"):
        PlantConfig(substeps=0)
    with pytest.raises(ConfigurationError, match="command_mode"):
        PlantConfig(command_mode="position")
    with pytest.raises(ConfigurationError, match="dt must be > 0"):
        PlantConfig(dt=0.0)
    with pytest.raises(ConfigurationError, match="viscous must be >= 0"):
        PlantConfig(viscous=-1.0)


# ----------------------------------------------------------------------------- sensor


def test_sensor_wrench_converts_back_to_applied_world_wrench_to_1e9(robot):
    plant = MujocoPlant.from_robot(robot)
    plant.reset(Q_TEST)
    w = np.array([12.0, -7.0, 25.0, 0.8, -1.1, 0.4])
    plant.step(robot.gravity(Q_TEST), w)
    meas = plant.measure()
    back = robot.wrench_sensor_to_world_tcp(meas.q, meas.wrench_sensor)
    assert np.max(np.abs(back - w)) < 1e-9
    # the sensor reading is not the world wrench (the frames differ)
    assert np.max(np.abs(meas.wrench_sensor - w)) > 1.0


def test_sensor_transform_functions_are_inverse_and_match_robot(robot):
    rng = np.random.default_rng(3)
    q = random_q(robot, rng)
    plant = MujocoPlant.from_robot(robot)
    plant.reset(q)
    p_tcp, _ = plant.tcp_pose()
    p_s, R_s = plant.sensor_pose()
    for _ in range(5):
        w = rng.normal(0.0, 10.0, 6)
        ws = sensor_wrench_from_world(w, p_tcp, p_s, R_s)
        assert np.max(np.abs(ws - robot.wrench_world_tcp_to_sensor(q, w))) < 1e-9
        assert np.max(np.abs(world_wrench_from_sensor(ws, p_tcp, p_s, R_s) - w)) < 1e-12


def test_sensor_noise_std_and_bias_match_configuration():
    bias = np.array([1.0, -2.0, 0.5, 0.05, -0.02, 0.01])
    sensor = ForceTorqueSensor(noise_std_force=0.4, noise_std_torque=0.02, bias=bias, seed=7)
    true = np.array([3.0, 4.0, -5.0, 0.3, 0.2, -0.1])
    n = 20000
    out = np.array([sensor.sample(k * 1e-3, true) for k in range(n)])
    std = np.array([0.4] * 3 + [0.02] * 3)
    # mean within 4 standard errors, std within 3 % (its standard error is ~0.5 %)
    assert np.all(np.abs(out.mean(axis=0) - (true + bias)) < 4.0 * std / math.sqrt(n))
    assert np.all(np.abs(out.std(axis=0) / std - 1.0) < 0.03)


def test_sensor_low_pass_cutoff_measured_from_step_and_sine_matches_configuration():
    fc, dt = 20.0, 1e-3
    sensor = ForceTorqueSensor(cutoff_hz=fc, dt=dt)
    sensor.sample(0.0, np.zeros(6))
    step = np.ones(6)
    y = np.array([sensor.sample(k * dt, step)[0] for k in range(1, 200)])
    # time constant from the 63.2 % crossing (interpolated) equals 1/(2π f_c) within 2 %
    level = 1.0 - math.exp(-1.0)
    i = int(np.argmax(y >= level))
    t_i = (i + 1) * dt
    t_cross = t_i - (y[i] - level) / (y[i] - y[i - 1]) * dt
    assert abs(t_cross - 1.0 / (2.0 * math.pi * fc)) < 0.02 / (2.0 * math.pi * fc)
    # a sine at the cutoff comes out with amplitude 1/√2 (within 3 %: discrete-time filter)
    sensor.reset()
    t = np.arange(4000) * dt
    out = np.array([sensor.sample(tk, np.full(6, math.sin(2 * math.pi * fc * tk)))[0] for tk in t])
    amplitude = np.max(np.abs(out[2000:]))
    assert abs(amplitude * math.sqrt(2.0) - 1.0) < 0.03


def test_sensor_stale_fault_freezes_and_dropout_zeros_the_output():
    sensor = ForceTorqueSensor()
    sensor.inject_fault("stale", 0.010, 0.005)
    sensor.inject_fault("dropout", 0.020, 0.005)
    out = {}
    for k in range(30):
        t = k * 1e-3
        out[k] = sensor.sample(t, np.full(6, float(k)))
    assert np.all(out[9] == 9.0)
    for k in range(10, 15):
        assert np.all(out[k] == 9.0)  # frozen at the last good value
    assert np.all(out[15] == 15.0)
    for k in range(20, 25):
        assert np.all(out[k] == 0.0)
    assert np.all(out[25] == 25.0)


def test_sensor_same_time_sample_does_not_advance_the_filter():
    sensor = ForceTorqueSensor(cutoff_hz=5.0, noise_std_force=1.0, seed=1)
    sensor.sample(0.0, np.zeros(6))
    a = sensor.sample(0.001, np.ones(6))
    b = sensor.sample(0.001, np.ones(6))
    assert np.array_equal(a, b)


def test_sensor_rejects_unknown_fault_kind():
    with pytest.raises(ConfigurationError, match="fault kind"):
        ForceTorqueSensor().inject_fault("melt", 0.0, 1.0)


# ----------------------------------------------------------------------------- MJCF descriptions


def _quat_matrix(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@pytest.fixture(scope="module")
def mjcf_with_tool_site(robot, tmp_path_factory):
    """The built-in arm exported to MJCF (6 significant digits) with a TCP site ``tool``."""
    import mujoco

    spec = mujoco.MjSpec.from_file(str(robot.description_path))
    spec.compiler.fusestatic = False
    offset, quat = np.array([0.01, 0.02, 0.03]), np.array([0.9238795, 0.0, 0.3826834, 0.0])
    spec.body("tcp").add_site(name="tool", pos=offset, quat=quat)
    path = tmp_path_factory.mktemp("mjcf") / "arm.xml"
    path.write_text(spec.to_xml())
    return path, offset, _quat_matrix(quat)


def test_mjcf_site_tcp_pose_is_the_tcp_body_pose_composed_with_the_site_offset(
    robot, mjcf_with_tool_site
):
    path, offset, R_site = mjcf_with_tool_site
    plant = MujocoPlant(path, PlantConfig(tcp_frame="tool"))
    plant.reset(Q_TEST)
    p, R = plant.tcp_pose()
    p_body, R_body = robot.fk(Q_TEST)
    # tolerance: the MJCF export rounds to 6 significant digits
    assert np.max(np.abs(p - (p_body + R_body @ offset))) < 1e-5
    assert np.max(np.abs(R - R_body @ R_site)) < 1e-5
    # the site twist is that of the site point
    dq = np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2])
    plant.reset(Q_TEST, dq)
    v, om = plant.tcp_velocity()
    twist = robot.jacobian(Q_TEST) @ dq
    assert np.max(np.abs(om - twist[3:])) < 1e-5
    assert np.max(np.abs(v - (twist[:3] + np.cross(twist[3:], R_body @ offset)))) < 1e-5


def test_mjcf_site_payload_matches_the_same_payload_on_the_urdf_body(robot, mjcf_with_tool_site):
    path, offset, R_site = mjcf_with_tool_site
    mass, com, inertia = 2.0, np.array([0.0, 0.0, 0.04]), (0.003, 0.003, 0.003)
    site_plant = MujocoPlant(
        path,
        PlantConfig(tcp_frame="tool", payload_mass=mass, payload_com=com, payload_inertia=inertia),
    )
    body_plant = MujocoPlant.from_robot(
        robot,
        PlantConfig(payload_mass=mass, payload_com=offset + R_site @ com, payload_inertia=inertia),
    )
    site_plant.reset(Q_TEST)
    body_plant.reset(Q_TEST)
    D1, D2 = site_plant.mass_matrix(), body_plant.mass_matrix()
    assert np.max(np.abs(D1 - D2)) < 1e-5 * np.max(np.abs(D2))
