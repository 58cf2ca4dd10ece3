"""Properties of vfix.robot.Robot on the built-in arm: derivatives vs finite differences,
dynamics identities, wrench transforms, the documented DH table, inertial plausibility and
input validation."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from vfix.errors import ConfigurationError, InvalidRobotModel, SingularityError
from vfix.geometry.rotations import euler_zyx_from_matrix, matrix_from_euler_zyx
from vfix.robot import JointFriction, Robot, RobotState, builtin_description_path
from vfix.robot.kinematics_kernels import pass_kinematics
from vfix.robot.records import robot_model_dtype, robot_state_dtype

N_SAMPLES = 25


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


def random_q(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    lo = np.maximum(robot.q_min, -math.pi)
    hi = np.minimum(robot.q_max, math.pi)
    return rng.uniform(0.9 * lo, 0.9 * hi)


def samples(robot: Robot, seed: int, n: int = N_SAMPLES):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield random_q(robot, rng), rng.uniform(-1.5, 1.5, 6)


# --------------------------------------------------------------------------- kinematics


def test_geometric_jacobian_matches_central_differences_of_tcp_pose(robot: Robot) -> None:
    h = 1e-6
    for q, _ in samples(robot, 1):
        J = robot.jacobian(q)
        J_fd = np.empty((6, 6))
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            p_p, R_p = robot.fk(q + dq)
            p_m, R_m = robot.fk(q - dq)
            J_fd[:3, i] = (p_p - p_m) / (2 * h)
            J_fd[3:, i] = pin.log3(R_p @ R_m.T) / (2 * h)
        assert np.max(np.abs(J - J_fd)) <= 1e-6


def test_analytic_jacobian_matches_central_differences_of_output(robot: Robot) -> None:
    h = 1e-6
    checked = 0
    for q, _ in samples(robot, 2, 40):
        y = robot.output(q)
        if abs(math.cos(y[4])) < 0.2:
            continue
        J_a = robot.jacobian_analytic(q)
        J_fd = np.empty((6, 6))
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            diff = robot.output(q + dq) - robot.output(q - dq)
            diff[3:] = np.remainder(diff[3:] + math.pi, 2 * math.pi) - math.pi  # unwrap angles
            J_fd[:, i] = diff / (2 * h)
        assert np.max(np.abs(J_a - J_fd)) <= 1e-6
        checked += 1
    assert checked >= 20


def test_jdot_qdot_equals_directional_derivative_of_jacobian(robot: Robot) -> None:
    h = 1e-6
    for q, dq in samples(robot, 3):
        fd = (robot.jacobian(q + h * dq) - robot.jacobian(q - h * dq)) / (2 * h) @ dq
        assert np.max(np.abs(robot.jdot_qdot(q, dq) - fd)) <= 1e-6


def test_analytic_terms_match_directional_derivative_of_analytic_jacobian(robot: Robot) -> None:
    h = 1e-6
    checked = 0
    for q, dq in samples(robot, 4, 40):
        if abs(math.cos(robot.output(q)[4])) < 0.2:
            continue
        J_a, jdq_a = robot.analytic_terms(q, dq)
        fd = (robot.jacobian_analytic(q + h * dq) - robot.jacobian_analytic(q - h * dq)) / (2 * h)
        assert np.max(np.abs(J_a - robot.jacobian_analytic(q))) <= 1e-12
        assert np.max(np.abs(jdq_a - fd @ dq)) <= 1e-5
        checked += 1
    assert checked >= 20


def test_analytic_jacobian_raises_at_euler_singularity(robot: Robot) -> None:
    # q with the tool x axis vertical: theta = -pi/2 (cos theta = 0).
    q = robot.inverse_kinematics([0.9, 0.0, 0.9], [0.0, -math.pi / 2, 0.0])
    with pytest.raises(SingularityError, match="singular"):
        robot.jacobian_analytic(q)


def test_output_is_position_and_zyx_angles_of_fk(robot: Robot) -> None:
    for q, _ in samples(robot, 5, 10):
        p, R = robot.fk(q)
        y = robot.output(q)
        assert np.array_equal(y[:3], p)
        assert np.allclose(matrix_from_euler_zyx(y[3:]), R, atol=1e-14)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-14)


# --------------------------------------------------------------------------- compute (hot path)


def test_compute_equals_individual_methods_over_repeated_calls(robot: Robot) -> None:
    previous: RobotState | None = None
    for q, dq in samples(robot, 6):
        s = robot.compute(q, dq)
        p, R = robot.fk(q)
        assert np.allclose(s.p, p, atol=1e-14) and np.allclose(s.R, R, atol=1e-14)
        assert np.array_equal(s.euler_zyx, euler_zyx_from_matrix(s.R))
        assert np.allclose(s.J, robot.jacobian(q), atol=1e-13)
        assert np.allclose(s.Jdot_qdot, robot.jdot_qdot(q, dq), atol=1e-12)
        assert np.allclose(s.D, robot.mass_matrix(q), atol=1e-12)
        assert np.allclose(s.n, robot.nonlinear_effects(q, dq), atol=1e-11)
        assert np.array_equal(s.D, s.D.T)
        if previous is not None:  # fresh arrays: an earlier state is not overwritten
            assert not np.shares_memory(previous.D, s.D)
            assert not np.allclose(previous.D, s.D)
        previous = s


def test_compute_euler_kernel_equals_rotations_module_at_gimbal_lock() -> None:
    model = np.zeros(1, robot_model_dtype(6))  # TCP at its joint's origin: R_tcp = R_joint
    model["params"]["R_pl"][0] = np.eye(3)
    out = np.zeros(1, robot_state_dtype(6))
    z6 = np.zeros(6)
    for theta in (math.pi / 2, -math.pi / 2, 0.3):
        R = matrix_from_euler_zyx(np.array([0.4, theta, -0.7]))
        J_w = np.zeros((6, 6), order="F")
        assert not pass_kinematics(np.asfortranarray(R), np.zeros(3), J_w, z6, z6, model, out)
        e = out["euler_zyx"][0]
        assert np.array_equal(out["R"][0], R)
        assert np.array_equal(e, euler_zyx_from_matrix(R))
        assert np.allclose(matrix_from_euler_zyx(e), R, atol=1e-12)


def test_compute_rejects_non_finite_and_wrong_shapes(robot: Robot) -> None:
    q = np.array(robot.q_home)
    bad = q.copy()
    bad[2] = np.nan
    with pytest.raises(ConfigurationError, match="q must be finite"):
        robot.compute(bad, np.zeros(6))
    with pytest.raises(ConfigurationError, match=r"dq must have shape \(6\)"):
        robot.compute(q, np.zeros(5))
    s = robot.compute(list(q), [0.0] * 6)  # sequences are accepted
    assert np.allclose(s.D, robot.mass_matrix(q))


# --------------------------------------------------------------------------- dynamics


def test_mass_matrix_is_symmetric_positive_definite_and_matches_rnea_columns(
    robot: Robot,
) -> None:
    for q, _ in samples(robot, 7, 10):
        D = robot.mass_matrix(q)
        assert np.array_equal(D, D.T)
        assert np.linalg.eigvalsh(D)[0] > 1e-4
        g = robot.gravity(q)
        for i in range(6):
            e = np.zeros(6)
            e[i] = 1.0
            col = robot.inverse_dynamics(q, np.zeros(6), e, friction=False) - g
            assert np.allclose(D[:, i], col, atol=1e-12)


def test_nonlinear_effects_equal_inverse_dynamics_at_zero_acceleration(robot: Robot) -> None:
    for q, dq in samples(robot, 8):
        for friction in (True, False):
            n = robot.nonlinear_effects(q, dq, friction=friction)
            tau = robot.inverse_dynamics(q, dq, np.zeros(6), friction=friction)
            assert np.allclose(n, tau, atol=1e-11)
        n_total = robot.nonlinear_effects(q, dq)
        n_rigid = robot.coriolis(q, dq) + robot.gravity(q)
        assert np.allclose(n_total - n_rigid, robot.friction.torque(dq), atol=1e-11)


def test_forward_dynamics_inverts_inverse_dynamics(robot: Robot) -> None:
    rng = np.random.default_rng(9)
    for q, dq in samples(robot, 9):
        ddq = rng.uniform(-3, 3, 6)
        for friction in (True, False):
            tau = robot.inverse_dynamics(q, dq, ddq, friction=friction)
            assert np.allclose(robot.forward_dynamics(q, dq, tau, friction=friction), ddq)


def test_coriolis_matrix_reproduces_coriolis_and_ddot_minus_2c_is_skew(robot: Robot) -> None:
    h = 1e-6
    for q, dq in samples(robot, 10, 10):
        C = robot.coriolis_matrix(q, dq)
        assert np.allclose(C @ dq, robot.coriolis(q, dq), atol=1e-11)
        D_dot = (robot.mass_matrix(q + h * dq) - robot.mass_matrix(q - h * dq)) / (2 * h)
        N = D_dot - 2 * C
        assert np.max(np.abs(N + N.T)) <= 1e-6


def test_gravity_equals_gradient_of_potential_energy(robot: Robot) -> None:
    model = robot.model
    data = model.createData()
    h = 1e-6
    for q, _ in samples(robot, 11, 8):
        grad = np.empty(6)
        for i in range(6):
            e = np.zeros(6)
            e[i] = h
            grad[i] = (
                pin.computePotentialEnergy(model, data, q + e)
                - pin.computePotentialEnergy(model, data, q - e)
            ) / (2 * h)
        assert np.allclose(robot.gravity(q), grad, atol=1e-6)


def test_friction_is_viscous_plus_tanh_coulomb_and_odd() -> None:
    f = JointFriction([1.0, 2.0], [3.0, 0.5], v_smooth=0.02)
    dq = np.array([0.01, -0.3])
    expected = np.array([1.0 * 0.01 + 3.0 * math.tanh(0.5), -0.6 - 0.5 * math.tanh(15.0)])
    assert np.allclose(f.torque(dq), expected, rtol=0, atol=1e-15)
    assert np.allclose(f.torque(-dq), -f.torque(dq))
    assert np.allclose(f.torque_list(dq.tolist()), f.torque(dq))
    assert abs(f.torque([0.0, 0.0])).max() == 0.0
    with pytest.raises(ConfigurationError, match="coulomb friction coefficients must be >= 0"):
        JointFriction([1.0], [-1.0])
    with pytest.raises(ConfigurationError, match="v_smooth must be > 0"):
        JointFriction([1.0], [1.0], v_smooth=0.0)


def test_friction_and_limits_are_read_from_the_urdf(robot: Robot) -> None:
    root = ET.parse(builtin_description_path()).getroot()
    joints = {j.get("name"): j for j in root.iter("joint") if j.get("type") == "revolute"}
    for i, name in enumerate(robot.joint_names):
        j = joints[name]
        lim, dyn = j.find("limit"), j.find("dynamics")
        assert robot.q_min[i] == float(lim.get("lower"))
        assert robot.q_max[i] == float(lim.get("upper"))
        assert robot.dq_max[i] == float(lim.get("velocity"))
        assert robot.tau_max[i] == float(lim.get("effort"))
        assert robot.friction.viscous[i] == float(dyn.get("damping"))
        assert robot.friction.coulomb[i] == float(dyn.get("friction"))


# --------------------------------------------------------------------------- wrenches, payload


def test_wrench_transform_preserves_virtual_work(robot: Robot) -> None:
    rng = np.random.default_rng(12)
    for q, _ in samples(robot, 12, 10):
        w_s = rng.normal(size=6) * [20, 20, 20, 2, 2, 2]
        w_tcp = robot.wrench_sensor_to_world_tcp(q, w_s)
        R_s = robot.fk(q, frame=robot.sensor_frame)[1]
        w_sensor_world = np.concatenate((R_s @ w_s[:3], R_s @ w_s[3:]))
        J_s = robot.jacobian(q, frame=robot.sensor_frame)
        assert np.allclose(J_s.T @ w_sensor_world, robot.jacobian(q).T @ w_tcp, atol=1e-11)
        assert np.allclose(robot.wrench_world_tcp_to_sensor(q, w_tcp), w_s, atol=1e-12)


def test_pure_force_at_tcp_reads_as_force_plus_lever_moment_at_sensor(robot: Robot) -> None:
    q = np.array(robot.q_home)
    f = np.array([0.0, 0.0, -10.0])
    w_s = robot.wrench_world_tcp_to_sensor(q, np.concatenate((f, np.zeros(3))))
    R_s = robot.fk(q, frame="ft_sensor")[1]
    lever = np.array([0.0, 0.0, 0.10])  # tcp is 0.10 m along the sensor z axis
    assert np.allclose(w_s[:3], R_s.T @ f)
    assert np.allclose(w_s[3:], np.cross(lever, R_s.T @ f))


def test_point_payload_at_tcp_adds_jacobian_transpose_gravity_and_mass(robot: Robot) -> None:
    heavy = robot.with_payload(7.0)
    g0 = np.array([0.0, 0.0, -9.81])
    for q, _ in samples(robot, 13, 8):
        J_lin = robot.jacobian(q)[:3]
        assert np.allclose(heavy.gravity(q) - robot.gravity(q), -J_lin.T @ (7.0 * g0), atol=1e-10)
        assert np.allclose(
            heavy.mass_matrix(q) - robot.mass_matrix(q), 7.0 * J_lin.T @ J_lin, atol=1e-10
        )
    assert heavy.payload_mass == 7.0 and robot.payload_mass == 0.0
    assert robot.model.inertias[6].mass == pytest.approx(1.3)  # the original is unchanged
    with pytest.raises(ConfigurationError, match="mass must be >= 0"):
        robot.with_payload(-1.0)
    with pytest.raises(ConfigurationError, match="positive semidefinite"):
        robot.with_payload(1.0, inertia=-np.eye(3))


def test_gravity_with_rated_payload_stays_below_effort_limits(robot: Robot) -> None:
    heavy = robot.with_payload(7.0, com=(0.0, 0.0, 0.05))
    q_stretched = np.array([0.0, math.pi / 2, -math.pi / 2, 0.0, 0.0, 0.0])
    for q in [q_stretched, *(q for q, _ in samples(robot, 14, 20))]:
        assert np.all(np.abs(heavy.gravity(q)) < 0.75 * robot.tau_max)


# --------------------------------------------------------------------------- the built-in arm

# Standard (distal) Denavit-Hartenberg table of docs/robot.md: theta_i = q_i + offset_i.
DH = [  # (offset [rad], d [m], a [m], alpha [rad])
    (0.0, 0.75, 0.15, -math.pi / 2),
    (-math.pi / 2, 0.0, 0.80, 0.0),
    (0.0, 0.0, 0.15, -math.pi / 2),
    (0.0, 0.68, 0.0, math.pi / 2),
    (0.0, 0.0, 0.0, -math.pi / 2),
    (0.0, 0.10, 0.0, 0.0),
]


def dh_flange(q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    for qi, (off, d, a, alpha) in zip(q, DH, strict=True):
        th = qi + off
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(alpha), math.sin(alpha)
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0, sa, ca, d],
                [0, 0, 0, 1],
            ]
        )
    return T


def test_documented_dh_table_reproduces_flange_sensor_and_tcp_poses(robot: Robot) -> None:
    for q, _ in samples(robot, 15):
        T = dh_flange(q)
        for frame, offset in (("link6", 0.0), ("ft_sensor", 0.045), ("tcp", 0.145)):
            p, R = robot.fk(q, frame=frame)
            assert np.allclose(R, T[:3, :3], atol=1e-12)
            assert np.allclose(p, T[:3, 3] + offset * T[:3, 2], atol=1e-12)


def test_builtin_dh_table_record_is_the_documented_table() -> None:
    from vfix.robot import builtin_dh_table

    dh = builtin_dh_table()
    assert list(zip(dh.offset, dh.d, dh.a, dh.alpha, strict=True)) == DH
    assert dh.tcp_offset == (0.0, 0.0, 0.145)


def test_builtin_names_and_tool_mass_are_stable(robot: Robot) -> None:
    assert robot.joint_names == tuple(f"joint{i}" for i in range(1, 7))
    assert robot.tcp_frame == "tcp" and robot.sensor_frame == "ft_sensor"
    root = ET.parse(builtin_description_path()).getroot()
    masses = {
        ln.get("name"): float(ln.find("inertial/mass").get("value")) for ln in root.iter("link")
    }
    assert masses["ft_sensor"] + masses["tcp"] == pytest.approx(1.0)
    assert root.find("mujoco/compiler").get("balanceinertia") == "false"
    assert root.find("mujoco/compiler").get("fusestatic") == "false"


def test_link_inertias_are_physically_plausible() -> None:
    root = ET.parse(builtin_description_path()).getroot()
    for link in root.iter("link"):
        i = link.find("inertial/inertia")
        Ixx, Iyy, Izz = (float(i.get(k)) for k in ("ixx", "iyy", "izz"))
        Ixy, Ixz, Iyz = (float(i.get(k)) for k in ("ixy", "ixz", "iyz"))
        I = np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        principal = np.linalg.eigvalsh(I)
        assert float(link.find("inertial/mass").get("value")) > 0
        assert principal[0] > 0, link.get("name")
        a, b, c = principal
        assert a + b >= c and a + c >= b and b + c >= a, link.get("name")


# --------------------------------------------------------------------------- validation


INERTIAL = (
    '<inertial><mass value="1"/>'
    '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'
)
LIMIT = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
TWO_LINK_URDF = f"""<?xml version="1.0"?>
<robot name="two">
  <link name="base">{INERTIAL}</link>
  <link name="l1">{INERTIAL}</link>
  <link name="tcp">{INERTIAL}</link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/>{LIMIT}</joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="tcp"/>
    <origin xyz="1 0 0"/><axis xyz="0 1 0"/>{LIMIT}</joint>
</robot>
"""


def test_non_six_dof_file_is_rejected_naming_file_and_dof(tmp_path) -> None:
    path = tmp_path / "two.urdf"
    path.write_text(TWO_LINK_URDF)
    with pytest.raises(InvalidRobotModel, match=r"two\.urdf.*6 degrees of freedom.*nq = 2"):
        Robot.from_urdf(path, tcp_frame="tcp")


def test_missing_frame_and_missing_file_are_rejected(tmp_path) -> None:
    with pytest.raises(InvalidRobotModel, match="tcp_frame 'tool0' is not a frame"):
        Robot.from_urdf(builtin_description_path(), tcp_frame="tool0")
    with pytest.raises(InvalidRobotModel, match="sensor_frame 'ft' is not a frame"):
        Robot.from_urdf(builtin_description_path(), sensor_frame="ft")
    with pytest.raises(InvalidRobotModel, match="does not exist"):
        Robot.from_urdf(tmp_path / "nope.urdf")
    with pytest.raises(InvalidRobotModel, match="does not exist"):
        Robot.from_mjcf(tmp_path / "nope.xml", tcp_frame="tcp")


def test_bad_arguments_raise_configuration_errors(robot: Robot) -> None:
    with pytest.raises(ConfigurationError, match=r"q must have shape \(6\)"):
        robot.fk(np.zeros(7))
    with pytest.raises(ConfigurationError, match=r"q must have shape \(6\)"):
        robot.jacobian(np.zeros((6, 1)))
    with pytest.raises(ConfigurationError, match="frame 'nowhere' is not a frame"):
        robot.fk(np.zeros(6), frame="nowhere")
    with pytest.raises(ConfigurationError, match="w_sensor must have shape"):
        robot.wrench_sensor_to_world_tcp(np.zeros(6), np.zeros(3))
    no_sensor = Robot.from_urdf(builtin_description_path())
    with pytest.raises(ConfigurationError, match="no sensor_frame"):
        no_sensor.wrench_sensor_to_world_tcp(np.zeros(6), np.zeros(6))
    with pytest.raises(ConfigurationError, match="q_home must lie inside the joint limits"):
        Robot.builtin(q_home=[0, 0, 0, 0, 3.0, 0])


def test_limit_arrays_are_read_only(robot: Robot) -> None:
    for arr in (robot.q_min, robot.q_max, robot.dq_max, robot.tau_max, robot.q_home):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0.0


def test_deepcopy_and_pickle_give_an_independent_consistent_robot(robot: Robot) -> None:
    import copy
    import pickle

    heavy = robot.with_payload(2.0)
    q, dq = np.array(robot.q_home) + 0.2, np.full(6, 0.3)
    for clone in (copy.deepcopy(heavy), pickle.loads(pickle.dumps(heavy))):
        assert clone.payload_mass == 2.0
        clone.compute(q + 0.5, dq)
        s, ref = clone.compute(q, dq), heavy.compute(q, dq)
        for a, b in zip(s, ref, strict=True):
            assert np.array_equal(a, b)


def test_sensor_wrench_conversion_passes_a_faulty_nan_reading_through(robot: Robot) -> None:
    """A NaN sensor sample must reach the controller/supervisor as NaN, not abort the loop."""
    w = np.array([1.0, np.nan, 0.0, 0.0, 0.0, 0.0])
    out = robot.wrench_sensor_to_world_tcp(np.array(robot.q_home), w)
    assert out.shape == (6,)
    assert not np.all(np.isfinite(out))
    with pytest.raises(ConfigurationError, match="w_sensor"):
        robot.wrench_sensor_to_world_tcp(np.array(robot.q_home), np.zeros(5))


def test_compute_kinematics_equals_the_kinematic_part_of_compute(robot: Robot) -> None:
    rng = np.random.default_rng(11)
    for _ in range(50):
        q = rng.uniform(robot.q_min, robot.q_max)
        full = robot.compute(q, rng.normal(size=6))
        kin = robot.compute_kinematics(q)
        assert np.allclose(kin.p, full.p, atol=1e-14)
        assert np.allclose(kin.R, full.R, atol=1e-14)
        assert np.allclose(kin.euler_zyx, full.euler_zyx, atol=1e-14)
        assert np.allclose(kin.J, full.J, atol=1e-14)
        assert np.allclose(kin.J, robot.jacobian(q), atol=1e-12)
