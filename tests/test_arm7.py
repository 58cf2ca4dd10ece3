"""The built-in seven-axis arm ``vfix7`` (a Franka Emika Panda class arm, docs/robot.md).

One URDF is loaded by Pinocchio and by MuJoCo: kinematics, mass matrix and bias forces agree to
1e-9; the file carries the published parameters (Franka's DH table and limits, Gaz et al.'s
identified masses); MuJoCo accepts its inertias unchanged; the plant holds the ready posture
under gravity compensation. Pinocchio and MuJoCo are used directly here (the laws do not take
n = 7 yet).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from vfix.errors import ConfigurationError
from vfix.robot.builtin import (
    BUILTIN_ARMS,
    VFIX7_Q_HOME,
    builtin_arm,
    builtin_description_path,
)
from vfix.sim.plant import MujocoPlant, PlantConfig

NJ = 7
PATH = builtin_description_path("vfix7")
H = math.pi / 2

# Franka "Robot and interface specifications": DH parameters (Craig / modified convention) ...
DH_A = (0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088)  # a_{i-1} [m]
DH_D = (0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0)  # d_i [m]
DH_ALPHA = (0.0, -H, H, H, -H, H, H)  # alpha_{i-1} [rad]
FLANGE_D = 0.107  # flange along z_7 [m]
# ... and the "Limits for Panda" table
Q_MAX = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
Q_MIN = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
DQ_MAX = (2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100)
TAU_MAX = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
# Gaz et al., IEEE RA-L 2019, supplementary Table VIII: identified link masses [kg]
GAZ_MASSES = (4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522)
GAZ_PHI1 = (0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489)  # friction φ1 [Nm]
TOOL_MASS = 1.0  # vfix's F/T sensor (0.35 kg) + handle (0.65 kg), as on vfix6


@pytest.fixture(scope="module")
def pin_model() -> pin.Model:
    return pin.buildModelFromUrdf(str(PATH))


@pytest.fixture(scope="module")
def mj_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(PATH))


def _random_q(model: pin.Model, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, size=(n, model.nq))


def _mj_at(m: mujoco.MjModel, q: np.ndarray, dq: np.ndarray | None = None) -> mujoco.MjData:
    d = mujoco.MjData(m)
    d.qpos[:] = q
    d.qvel[:] = 0.0 if dq is None else dq
    mujoco.mj_forward(m, d)
    return d


def _mdh(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    """Craig's A_i = Rot_x(α_{i-1}) Trans_x(a_{i-1}) Rot_z(θ_i) Trans_z(d_i), (4, 4)."""
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -d * sa],
            [st * sa, ct * sa, ca, d * ca],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def test_the_names_and_the_loader_are_those_of_vfix6():
    arm = builtin_arm("vfix7")
    assert "vfix7" in BUILTIN_ARMS and arm.description_path == PATH and PATH.is_file()
    assert arm.joint_names == tuple(f"joint{i}" for i in range(1, 8))
    assert (arm.tcp_frame, arm.sensor_frame) == ("tcp", "ft_sensor")
    assert builtin_description_path() == builtin_description_path("vfix6")
    assert builtin_description_path().name == "vfix6.urdf"
    with pytest.raises(ConfigurationError, match="'vfix8'"):
        builtin_description_path("vfix8")
    with pytest.raises(ConfigurationError, match="vfix6, vfix7"):
        builtin_arm("panda")


def test_pinocchio_and_mujoco_see_the_same_joints_bodies_and_frames(pin_model, mj_model):
    assert pin_model.nq == pin_model.nv == NJ
    assert list(pin_model.names)[1:] == [f"joint{i}" for i in range(1, 8)]
    assert mj_model.nq == mj_model.nv == NJ
    assert [mj_model.joint(i).name for i in range(NJ)] == list(pin_model.names)[1:]
    for frame in ("tcp", "ft_sensor", "flange", "base_link"):
        assert pin_model.existFrame(frame)
        assert mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, frame) >= 0
    # no meshes: the file loads without any asset next to it
    assert mj_model.nmesh == 0


def test_franka_dh_table_reproduces_every_link_frame_and_the_flange(pin_model):
    data = pin_model.createData()
    for q in _random_q(pin_model, 20, seed=3):
        pin.forwardKinematics(pin_model, data, q)
        pin.updateFramePlacements(pin_model, data)
        T = np.eye(4)
        for i in range(NJ):
            T = T @ _mdh(DH_ALPHA[i], DH_A[i], q[i], DH_D[i])
            np.testing.assert_allclose(data.oMi[i + 1].homogeneous, T, atol=1e-12)
        flange = T @ _mdh(0.0, 0.0, 0.0, FLANGE_D)
        fid = pin_model.getFrameId("flange")
        np.testing.assert_allclose(data.oMf[fid].homogeneous, flange, atol=1e-12)
        tcp = flange.copy()
        tcp[:3, 3] += flange[:3, 2] * 0.145  # sensor face 0.045 m + handle 0.10 m, flange axes
        np.testing.assert_allclose(
            data.oMf[pin_model.getFrameId("tcp")].homogeneous, tcp, atol=1e-12
        )


def test_fk_of_tcp_and_sensor_agree_between_pinocchio_and_mujoco(pin_model, mj_model):
    data = pin_model.createData()
    for q in _random_q(pin_model, 30, seed=1):
        pin.framesForwardKinematics(pin_model, data, q)
        d = _mj_at(mj_model, q)
        for frame in ("tcp", "ft_sensor"):
            bid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, frame)
            oMf = data.oMf[pin_model.getFrameId(frame)]
            np.testing.assert_allclose(d.xpos[bid], oMf.translation, atol=1e-9)
            np.testing.assert_allclose(d.xmat[bid].reshape(3, 3), oMf.rotation, atol=1e-9)


def test_mass_matrix_and_bias_forces_agree_to_1e9_relative(pin_model, mj_model):
    data = pin_model.createData()
    pin_model.gravity.linear[:] = mj_model.opt.gravity
    rng = np.random.default_rng(2)
    worst_D = worst_g = worst_c = 0.0
    for q in _random_q(pin_model, 30, seed=2):
        dq = rng.uniform(-1.0, 1.0, NJ)
        D_pin = pin.crba(pin_model, data, q)
        D_pin = np.triu(D_pin) + np.triu(D_pin, 1).T
        g_pin = pin.computeGeneralizedGravity(pin_model, data, q)
        d = _mj_at(mj_model, q)
        D_mj = np.zeros((NJ, NJ))
        mujoco.mj_fullM(mj_model, d, D_mj)
        worst_D = max(worst_D, np.abs(D_mj - D_pin).max() / np.abs(D_pin).max())
        worst_g = max(worst_g, np.abs(d.qfrc_bias - g_pin).max() / np.abs(g_pin).max())
        # with velocity: qfrc_bias = C(q, dq) dq + g(q) = RNEA(q, dq, 0)
        dv = _mj_at(mj_model, q, dq)
        n_pin = pin.rnea(pin_model, data, q, dq, np.zeros(NJ))
        worst_c = max(worst_c, np.abs(dv.qfrc_bias - n_pin).max() / np.abs(n_pin).max())
    assert worst_D < 1e-9 and worst_g < 1e-9 and worst_c < 1e-9, (worst_D, worst_g, worst_c)


def test_tcp_jacobian_matches_finite_differences(pin_model):
    data = pin_model.createData()
    fid = pin_model.getFrameId("tcp")
    h = 1e-6
    for q in _random_q(pin_model, 10, seed=4):
        J = pin.computeFrameJacobian(pin_model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        assert J.shape == (6, NJ)
        pin.framesForwardKinematics(pin_model, data, q)
        M0 = data.oMf[fid].copy()
        J_fd = np.zeros((6, NJ))
        for k in range(NJ):
            cols = []
            for s in (1.0, -1.0):
                qk = q.copy()
                qk[k] += s * h
                pin.framesForwardKinematics(pin_model, data, qk)
                Mk = data.oMf[fid]
                cols.append(np.r_[Mk.translation, pin.log3(Mk.rotation @ M0.rotation.T)])
            J_fd[:, k] = (cols[0] - cols[1]) / (2 * h)
        np.testing.assert_allclose(J, J_fd, atol=1e-8)


def test_the_file_carries_frankas_limits_and_gaz_friction(pin_model, mj_model):
    np.testing.assert_array_equal(pin_model.lowerPositionLimit, Q_MIN)
    np.testing.assert_array_equal(pin_model.upperPositionLimit, Q_MAX)
    np.testing.assert_array_equal(pin_model.velocityLimit, DQ_MAX)
    np.testing.assert_array_equal(pin_model.effortLimit, TAU_MAX)
    np.testing.assert_array_equal(mj_model.jnt_range, np.column_stack((Q_MIN, Q_MAX)))
    assert mj_model.jnt_limited.all()
    # Coulomb level of Gaz's sigmoid friction (φ1 / 2); the model has no viscous term
    np.testing.assert_allclose(pin_model.friction, np.array(GAZ_PHI1) / 2, atol=5e-7)
    np.testing.assert_allclose(mj_model.dof_frictionloss, np.array(GAZ_PHI1) / 2, atol=5e-7)
    np.testing.assert_array_equal(pin_model.damping, np.zeros(NJ))
    # the ready posture lies inside the limits
    q_home = np.array(VFIX7_Q_HOME)
    assert np.all(q_home > pin_model.lowerPositionLimit + 0.7)
    assert np.all(q_home < pin_model.upperPositionLimit - 0.7)


def test_the_plant_reads_the_same_limits_from_the_file():
    plant = MujocoPlant(PATH, PlantConfig(command_mode="torque"))
    assert plant.nq == NJ and plant.joint_names == [f"joint{i}" for i in range(1, 8)]
    np.testing.assert_array_equal(plant.tau_max, TAU_MAX)
    np.testing.assert_array_equal(plant.dq_max, DQ_MAX)
    np.testing.assert_array_equal(plant.q_min, Q_MIN)
    np.testing.assert_array_equal(plant.q_max, Q_MAX)


def test_masses_are_gaz_values_and_sum_to_the_published_total(pin_model, mj_model):
    links = [mj_model.body(f"link{i}").mass[0] for i in range(1, 8)]
    np.testing.assert_array_equal(links, GAZ_MASSES)
    # Gaz et al.: total weight about 18 kg, the identification bounded the links' total mass to
    # 16-20 kg; the identified links sum to 16.06 kg
    assert 16.0 <= sum(links) <= 20.0
    tool = mj_model.body("ft_sensor").mass[0] + mj_model.body("tcp").mass[0]
    assert tool == pytest.approx(TOOL_MASS, abs=1e-12)
    moving = sum(inertia.mass for inertia in pin_model.inertias[1:])
    assert moving == pytest.approx(sum(GAZ_MASSES) + TOOL_MASS, abs=1e-12)


def test_mujoco_takes_the_inertias_unchanged(pin_model, mj_model):
    """Every body's inertia is positive definite and satisfies the triangle inequality (Gaz et
    al.'s feasibility), so MuJoCo needs no balanceinertia: its principal moments are the file's."""
    model = pin.buildModelFromUrdf(str(PATH))
    for i in range(1, 8):
        # the file's link i alone: Pinocchio merges the fixed tool links into link7's inertia
        body = mj_model.body(f"link{i}")
        eig = np.sort(np.linalg.eigvalsh(_file_inertia(f"link{i}")))
        assert eig[0] > 0 and eig[0] + eig[1] >= eig[2]
        np.testing.assert_allclose(np.sort(body.inertia), eig, rtol=1e-9)
    assert model.nq == NJ


def _file_inertia(link: str) -> np.ndarray:
    """Inertia tensor (3, 3) [kg m²] about the CoM of ``link`` as written in the URDF."""
    import xml.etree.ElementTree as ET

    node = ET.parse(PATH).getroot().find(f"./link[@name='{link}']/inertial/inertia")
    assert node is not None
    v = {k: float(node.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    return np.array(
        [
            [v["ixx"], v["ixy"], v["ixz"]],
            [v["ixy"], v["iyy"], v["iyz"]],
            [v["ixz"], v["iyz"], v["izz"]],
        ]
    )


def test_the_plant_holds_the_ready_posture_under_gravity_compensation(pin_model):
    """τ = g(q) from the Pinocchio model of the same file holds the arm in the MuJoCo plant
    (friction off, so nothing but the model match holds it); without it the arm falls."""
    data = pin_model.createData()
    cfg = PlantConfig(command_mode="torque", friction=False, velocity_limit_action="ignore")
    plant = MujocoPlant(PATH, cfg)
    pin_model.gravity.linear[:] = cfg.gravity
    q0 = np.array(VFIX7_Q_HOME)
    plant.reset(q0)
    p0, _ = plant.tcp_pose()
    for _ in range(2000):  # 2 s
        plant.step(pin.computeGeneralizedGravity(pin_model, data, plant.q), np.zeros(6))
    drift = float(np.linalg.norm(plant.tcp_pose()[0] - p0))
    assert drift < 1e-9, drift
    assert np.abs(plant.q - q0).max() < 1e-9
    plant.reset(q0)
    for _ in range(200):  # 0.2 s without compensation
        plant.step(np.zeros(NJ), np.zeros(6))
    assert np.linalg.norm(plant.tcp_pose()[0] - p0) > 0.01


def test_plant_builtin_takes_the_arm_name():
    plant = MujocoPlant.builtin(PlantConfig(command_mode="torque"), name="vfix7")
    assert plant.nq == NJ
    assert MujocoPlant.builtin().nq == 6
    with pytest.raises(ConfigurationError, match="'vfix9'"):
        MujocoPlant.builtin(name="vfix9")


# ----------------------------------------------------------------------------- the vfix Robot
@pytest.fixture(scope="module")
def robot7():
    from vfix.robot import Robot

    return Robot.builtin(name="vfix7")


def test_robot_builtin_loads_the_seven_axis_arm(robot7, pin_model):
    assert robot7.nq == NJ and list(robot7.joint_names) == [f"joint{i}" for i in range(1, 8)]
    assert (robot7.tcp_frame, robot7.sensor_frame) == ("tcp", "ft_sensor")
    np.testing.assert_array_equal(robot7.q_home, VFIX7_Q_HOME)
    np.testing.assert_array_equal(robot7.tau_max, TAU_MAX)
    np.testing.assert_allclose(robot7.friction.coulomb, np.array(GAZ_PHI1) / 2, atol=5e-7)
    data = pin_model.createData()
    pin_model.gravity.linear[:] = (0.0, 0.0, -9.81)
    fid = pin_model.getFrameId("tcp")
    for q in _random_q(pin_model, 10, seed=5):
        s = robot7.compute(q, np.zeros(NJ))
        assert s.J.shape == (6, NJ) and s.D.shape == (NJ, NJ) and s.n.shape == (NJ,)
        pin.framesForwardKinematics(pin_model, data, q)
        np.testing.assert_allclose(s.p, data.oMf[fid].translation, atol=1e-12)
        J = pin.computeFrameJacobian(pin_model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(s.J, J, atol=1e-12)
        D = pin.crba(pin_model, data, q)
        np.testing.assert_allclose(s.D, np.triu(D) + np.triu(D, 1).T, atol=1e-12)
        np.testing.assert_allclose(
            robot7.gravity(q), pin.computeGeneralizedGravity(pin_model, data, q), atol=1e-12
        )


def test_plant_from_the_robot_matches_its_mass_matrix(robot7):
    plant = MujocoPlant.from_robot(robot7, PlantConfig(command_mode="torque"))
    q = np.array(VFIX7_Q_HOME) + 0.1
    plant.reset(q)
    D = robot7.mass_matrix(q)
    assert np.abs(plant.mass_matrix() - D).max() < 1e-9 * np.abs(D).max()
    np.testing.assert_array_equal(plant.tau_max, TAU_MAX)


def test_reachability_of_the_seven_axis_arm(robot7):
    from vfix.robot.reachability import REACHED, SampleGroup, reach_samples

    p0 = robot7.fk(robot7.q_home)[0]
    e0 = robot7.output(robot7.q_home)[3:]
    pts = p0 + np.column_stack((np.linspace(-0.15, 0.15, 31), np.zeros(31), np.zeros(31)))
    report = reach_samples(robot7, [SampleGroup("line", pts, e0)], progress=False)
    assert np.all(report.status == REACHED)
    row = report.groups[0]
    assert row.min_sigma > 0.05 and row.min_limit_margin > 0.1 and row.max_residual < 1e-8
    for q, p in zip(report.q, pts, strict=True):
        assert np.linalg.norm(robot7.fk(q)[0] - p) < 1e-8
    # the Panda's 0.855 m class reach: the reach estimate, the rigorous bound above it
    assert 0.9 < report.reach_radius < report.reach_bound < 1.2


def test_vfix_reach_says_the_paper_scene_is_beyond_the_unmounted_seven_axis_arm(tmp_path, capsys):
    from vfix.cli.main import main
    from vfix.scenarios.scenario import load_scenario

    # paper-ex1 without its [for_robot.vfix7.robot] mount (``vfix reach --robot vfix7`` applies
    # it, tests/test_reach_robot.py): the paper's circle is ~1.1 m from the Panda's shoulder at
    # the world origin, out of its reach, no IK needed
    text = load_scenario("paper-ex1").file.read_text()
    head, sep, _mount = text.partition("[for_robot.vfix7.robot]")
    assert sep, "paper-ex1 no longer mounts vfix7: update this test"
    unmounted = tmp_path / "paper-ex1-unmounted.toml"
    unmounted.write_text(head)
    assert main(["reach", str(unmounted), "--robot", "vfix7", "--quiet"]) == 1
    out = capsys.readouterr()
    assert "manifold 1 (circle)" in out.out and "73 sample(s) unreachable" in out.err
