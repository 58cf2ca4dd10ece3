"""Robot on an n-joint arm (n = 7 here): every method against Pinocchio and finite differences,
the refusals of models the robot passes do not cover, and the controllers' refusal of n != 6."""

from __future__ import annotations

import copy
import pickle
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from vfix.errors import ConfigurationError, InvalidRobotModel
from vfix.robot import Robot

N = 7
# (axis, origin xyz, origin rpy) of each joint: tilted placements and mixed axes
JOINTS = (
    ("0 0 1", "0 0 0.30", "0 0 0"),
    ("0 1 0", "0 0 0.10", "0.2 0 0"),
    ("0 0 1", "0 0.02 0.35", "0 0 0.3"),
    ("0 -1 0", "0.05 0 0.05", "0 0 0"),
    ("0 0.6 0.8", "0 0 0.30", "0 0.1 0"),
    ("1 0 0", "-0.04 0 0.06", "0 0 0"),
    ("0 0 1", "0 0 0.08", "0.1 0 -0.2"),
)


def _link(name: str, mass: float) -> str:
    i = 0.01 * mass
    return (
        f'<link name="{name}"><inertial><origin xyz="0 0 0.05"/><mass value="{mass}"/>'
        f'<inertia ixx="{i}" iyy="{1.2 * i}" izz="{0.8 * i}" ixy="0" ixz="0" iyz="0"/>'
        "</inertial></link>"
    )


def arm_urdf(n: int = N, joint_type: str = "revolute") -> str:
    """A synthetic n-joint arm (n <= 7): primitive inertias, no meshes, a TCP and a sensor."""
    parts = ['<?xml version="1.0"?>', f'<robot name="arm{n}">', _link("base", 5.0)]
    for i in range(n):
        axis, xyz, rpy = JOINTS[i]
        parts.append(_link(f"l{i + 1}", 3.0 - 0.3 * i))
        limit = (
            ""
            if joint_type == "continuous"
            else '<limit lower="-2.8" upper="2.8" effort="80" velocity="2.5"/>'
        )
        parts.append(
            f'<joint name="j{i + 1}" type="{joint_type}">'
            f'<parent link="{"base" if i == 0 else f"l{i}"}"/><child link="l{i + 1}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{limit}'
            '<dynamics damping="0.3" friction="0.2"/></joint>'
        )
    parts += [
        _link("ft", 0.1),
        _link("tcp", 0.05),
        f'<joint name="ft_mount" type="fixed"><parent link="l{n}"/><child link="ft"/>'
        '<origin xyz="0 0 0.05" rpy="0 0 0.4"/></joint>',
        '<joint name="tcp_mount" type="fixed"><parent link="ft"/><child link="tcp"/>'
        '<origin xyz="0.01 0 0.12" rpy="0.1 0 0"/></joint>',
        "</robot>",
    ]
    return "\n".join(parts)


@pytest.fixture(scope="module")
def urdf(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("arm7") / "arm7.urdf"
    path.write_text(arm_urdf())
    return path


@pytest.fixture(scope="module")
def robot(urdf: Path) -> Robot:
    return Robot.from_urdf(urdf, tcp_frame="tcp", sensor_frame="ft")


def _samples(robot: Robot, seed: int, k: int = 15):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        yield rng.uniform(-2.5, 2.5, robot.nq), rng.uniform(-1.5, 1.5, robot.nq)


def _pin(urdf: Path) -> tuple[pin.Model, pin.Data, int]:
    m = pin.buildModelFromUrdf(str(urdf))
    return m, m.createData(), m.getFrameId("tcp")


def test_seven_joint_arm_loads_with_n_sized_limits_and_friction(robot: Robot) -> None:
    assert robot.nq == N and len(robot.joint_names) == N
    for v in (robot.q_min, robot.q_max, robot.dq_max, robot.tau_max, robot.q_home):
        assert v.shape == (N,)
    np.testing.assert_array_equal(robot.q_max, np.full(N, 2.8))
    np.testing.assert_array_equal(robot.friction.viscous, np.full(N, 0.3))
    assert robot._chain is not None  # the compiled forward kinematics covers it


def test_fk_jacobian_dynamics_match_pinocchio_directly(robot: Robot, urdf: Path) -> None:
    m, d, fid = _pin(urdf)
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    f = robot.friction
    for q, dq in _samples(robot, 1):
        pin.forwardKinematics(m, d, q, dq, np.zeros(N))
        H = pin.updateFramePlacement(m, d, fid)
        p, R = robot.fk(q)
        np.testing.assert_allclose(p, H.translation, rtol=0, atol=1e-14)
        np.testing.assert_allclose(R, H.rotation, rtol=0, atol=1e-14)
        acc = pin.getFrameClassicalAcceleration(m, d, fid, LWA).vector
        np.testing.assert_allclose(robot.jdot_qdot(q, dq), acc, rtol=0, atol=1e-12)
        J = pin.computeFrameJacobian(m, d, q, fid, LWA)
        assert robot.jacobian(q).shape == (6, N)
        np.testing.assert_allclose(robot.jacobian(q), J, rtol=0, atol=1e-14)
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        D = robot.mass_matrix(q)
        assert D.shape == (N, N) and np.array_equal(D, D.T)
        np.testing.assert_allclose(D, M, rtol=0, atol=1e-13)
        tau_f = f.viscous * dq + f.coulomb * np.tanh(dq / f.v_smooth)
        nle = pin.nonLinearEffects(m, d, q, dq) + tau_f
        np.testing.assert_allclose(robot.nonlinear_effects(q, dq), nle, rtol=0, atol=1e-11)
        s = robot.compute(q, dq)  # the compiled pass after computeAllTerms
        for a, b in ((s.p, p), (s.R, R), (s.J, J), (s.D, M), (s.n, nle), (s.Jdot_qdot, acc)):
            assert a.shape == np.shape(b)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-11)
        kin = robot.compute_kinematics(q)  # the compiled forward kinematics
        for a, b in zip(kin, s[:4], strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)


def test_jacobian_matches_central_differences_of_fk(robot: Robot) -> None:
    h = 1e-6
    for q, _ in _samples(robot, 2, 8):
        J = robot.jacobian(q)
        _p, R0 = robot.fk(q)
        J_fd = np.empty((6, N))
        for i in range(N):
            e = np.zeros(N)
            e[i] = h
            (pp, Rp), (pm, Rm) = robot.fk(q + e), robot.fk(q - e)
            J_fd[:3, i] = (pp - pm) / (2 * h)
            W = (Rp - Rm) / (2 * h) @ R0.T  # [ω]× = Ṙ Rᵀ
            J_fd[3:, i] = (W[2, 1], W[0, 2], W[1, 0])
        np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-8)


def test_pinocchio_kinematic_pass_equals_the_compiled_chain(robot: Robot) -> None:
    slow = copy.deepcopy(robot)
    slow._chain = None  # the computeJointJacobians + kinematics_into path
    for q, _ in _samples(robot, 3, 5):
        for a, b in zip(slow.compute_kinematics(q), robot.compute_kinematics(q), strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)


def test_wrench_transforms_invert_and_conserve_power(robot: Robot) -> None:
    rng = np.random.default_rng(4)
    for q, _dq in _samples(robot, 5, 5):
        w_s = 10.0 * rng.standard_normal(6)
        w = robot.wrench_sensor_to_world_tcp(q, w_s)
        np.testing.assert_allclose(robot.wrench_world_tcp_to_sensor(q, w), w_s, atol=1e-12)
        # the same joint torques through either frame: J_tcpᵀ w = J_sᵀ [R_s f_s; R_s m_s]
        _ps, R_s = robot.fk(q, frame="ft")
        w_sw = np.concatenate((R_s @ w_s[:3], R_s @ w_s[3:]))
        tau_t = robot.jacobian(q).T @ w
        tau_s = robot.jacobian(q, frame="ft").T @ w_sw
        np.testing.assert_allclose(tau_t, tau_s, rtol=0, atol=1e-11)
        assert tau_t.shape == (N,)


def test_payload_pickling_and_deepcopy_keep_n_joints(robot: Robot) -> None:
    heavy = robot.with_payload(2.0, com=(0.0, 0.0, 0.05))
    q, dq = next(_samples(robot, 6, 1))
    assert heavy.nq == N and heavy.payload_mass == 2.0
    # a point mass m at the TCP's link adds m J_cᵀ J_c (positive semidefinite) to D
    assert np.linalg.eigvalsh(heavy.mass_matrix(q) - robot.mass_matrix(q))[0] > -1e-12
    assert not np.allclose(heavy.gravity(q), robot.gravity(q))
    for other in (pickle.loads(pickle.dumps(heavy)), copy.deepcopy(heavy)):
        assert other.nq == N
        for a, b in zip(other.compute(q, dq), heavy.compute(q, dq), strict=True):
            np.testing.assert_array_equal(a, b)


def test_joint_vectors_of_the_wrong_length_name_n(robot: Robot) -> None:
    with pytest.raises(ConfigurationError, match=r"q must have shape \(7"):
        robot.fk(np.zeros(6))
    with pytest.raises(ConfigurationError, match=r"dq must have shape \(7"):
        robot.compute(np.zeros(N), np.zeros(6))
    bad = np.zeros(N)
    bad[3] = np.nan
    with pytest.raises(ConfigurationError, match="q must be finite"):
        robot.compute_kinematics(bad)


# ------------------------------------------------------------------------------ refusals
def test_fewer_than_six_joints_are_refused_naming_the_count(tmp_path: Path) -> None:
    path = tmp_path / "arm5.urdf"
    path.write_text(arm_urdf(5))
    with pytest.raises(InvalidRobotModel, match=r"arm5\.urdf.*at least 6 degrees.*nq = 5"):
        Robot.from_urdf(path, tcp_frame="tcp")


def test_continuous_joint_is_refused_with_what_to_do(tmp_path: Path) -> None:
    path = tmp_path / "cont.urdf"
    path.write_text(arm_urdf(N, "continuous"))
    with pytest.raises(InvalidRobotModel, match=r"'j1'.*continuous.*'revolute' with <limit"):
        Robot.from_urdf(path, tcp_frame="tcp")


def test_floating_base_is_refused(urdf: Path) -> None:
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    with pytest.raises(InvalidRobotModel, match=r"FreeFlyer.*floating base.*fix the base"):
        Robot(model, description_path=urdf, tcp_frame="tcp")


def test_floating_base_mjcf_is_refused(tmp_path: Path) -> None:
    body = "".join(
        f'<body name="b{i}" pos="0 0 0.2"><joint name="j{i}" type="hinge" axis="0 1 0" '
        f'range="-2 2"/><geom type="capsule" size="0.03" fromto="0 0 0 0 0 0.2" mass="1"/>'
        for i in range(6)
    )
    xml = (
        '<mujoco><worldbody><body name="base"><freejoint/>'
        '<geom type="box" size="0.1 0.1 0.1" mass="5"/>'
        f'{body}<body name="tcp" pos="0 0 0.2"/>{"</body>" * 6}</body></worldbody></mujoco>'
    )
    path = tmp_path / "free.xml"
    path.write_text(xml)
    with pytest.raises(InvalidRobotModel, match=r"free\.xml.*floating base.*freejoint"):
        Robot.from_mjcf(path, tcp_frame="tcp")


def test_multi_dof_joint_is_refused() -> None:
    m = pin.Model()
    parent = 0
    for i in range(5):
        jm = pin.JointModelSpherical() if i == 2 else pin.JointModelRY()
        parent = m.addJoint(parent, jm, pin.SE3(np.eye(3), np.array([0, 0, 0.2])), f"j{i}")
        m.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    m.addFrame(pin.Frame("tcp", parent, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(InvalidRobotModel, match=r"'j2'.*nv = 3.*3 degrees of freedom.*one-axis"):
        Robot(m, description_path="sph.urdf", tcp_frame="tcp")


def test_the_controllers_take_a_seven_joint_robot_and_the_baselines_refuse_it(
    robot: Robot,
) -> None:
    from vfix.baselines import ProximitySpringFixture
    from vfix.control.admittance import AdmittanceController
    from vfix.control.pfc import DynamicPFC, KinematicPFC
    from vfix.control.setpoint import SetpointController
    from vfix.control.sfc import DynamicSFC, KinematicSFC
    from vfix.fixtures import ForbiddenRegionController
    from vfix.fixtures.region import ForbiddenRegion, Patch
    from vfix.geometry import Line, Paraboloid, Plane

    line = Line(np.array([0.4, 0.0, 0.5]), np.array([0.6, 0.0, 0.5]))
    # the controllers take n > 6 (vfix.control.redundancy, tests/test_redundancy.py and
    # tests/test_redundancy_controllers.py)
    for law in (KinematicSFC, DynamicSFC):
        assert law(robot, Paraboloid.paper()).nq == N
    for law in (KinematicPFC, DynamicPFC):
        assert law(robot, line).nq == N
    region = ForbiddenRegion([Patch(Plane([0.9, 0.0, 0.8], [0.0, 0.0, 1.0]), +1, "floor")])
    for ctl in (
        AdmittanceController(robot),
        SetpointController(robot),
        ForbiddenRegionController(robot, region),
    ):
        assert ctl.nq == N
    # the baselines (the paper's comparison methods) stay 6-joint, and say so
    pattern = (
        r"the baselines need a 6-joint arm, got a robot with nq = 7 joints: they are the "
        r"paper's comparison methods.*Robot\.builtin\(\)\); for a redundant arm use vfix's own"
    )
    with pytest.raises(ConfigurationError, match=pattern) as err:
        ProximitySpringFixture(robot, Paraboloid.paper())
    assert err.value.value == N
