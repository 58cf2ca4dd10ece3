"""Pinocchio (vfix.robot) and MuJoCo loading the SAME description file agree on kinematics and
rigid-body dynamics; a MuJoCo-exported MJCF loads through Robot.from_mjcf."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.robot import Robot, builtin_description_path

mujoco = pytest.importorskip("mujoco", reason="MuJoCo comparison needs the mujoco package")

N_Q = 50


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


@pytest.fixture(scope="module")
def mj():
    model = mujoco.MjModel.from_xml_path(str(builtin_description_path()))
    # Compare rigid-body terms only: no passive joint forces, no rotor inertia.
    model.dof_damping[:] = 0.0
    model.dof_armature[:] = 0.0
    model.dof_frictionloss[:] = 0.0
    model.opt.gravity[:] = [0.0, 0.0, -9.81]
    return model, mujoco.MjData(model)


def configurations(robot: Robot, seed: int):
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.q_min, -math.pi)
    hi = np.minimum(robot.q_max, math.pi)
    for _ in range(N_Q):
        yield rng.uniform(lo, hi), rng.uniform(-2.0, 2.0, 6)


def mj_forward(mj, q: np.ndarray, dq: np.ndarray) -> None:
    model, data = mj
    data.qpos[:] = q
    data.qvel[:] = dq
    mujoco.mj_forward(model, data)


def test_same_file_gives_same_joint_order_limits_and_gravity(robot: Robot, mj) -> None:
    model, _ = mj
    names = tuple(model.joint(i).name for i in range(model.njnt))
    assert names == robot.joint_names
    assert np.allclose(model.jnt_range[:, 0], robot.q_min)
    assert np.allclose(model.jnt_range[:, 1], robot.q_max)
    assert np.allclose(robot.model.gravity.linear, model.opt.gravity)


def test_mass_matrix_and_gravity_agree_with_mujoco_to_1e_8(robot: Robot, mj) -> None:
    model, data = mj
    M = np.zeros((6, 6))
    for q, _ in configurations(robot, 1):
        mj_forward(mj, q, np.zeros(6))
        mujoco.mj_fullM(model, data, M)
        assert np.max(np.abs(robot.mass_matrix(q) - M)) <= 1e-8
        assert np.max(np.abs(robot.gravity(q) - data.qfrc_bias)) <= 1e-8


def test_coriolis_plus_gravity_agree_with_mujoco_bias_force(robot: Robot, mj) -> None:
    _, data = mj
    for q, dq in configurations(robot, 2):
        mj_forward(mj, q, dq)
        n_rigid = robot.nonlinear_effects(q, dq, friction=False)
        assert np.max(np.abs(n_rigid - data.qfrc_bias)) <= 1e-8


def test_tcp_and_sensor_bodies_have_the_pinocchio_frame_poses(robot: Robot, mj) -> None:
    model, data = mj
    for q, _ in configurations(robot, 3):
        mj_forward(mj, q, np.zeros(6))
        for name in ("tcp", "ft_sensor"):
            body = model.body(name).id
            p, R = robot.fk(q, frame=name)
            assert np.allclose(data.xpos[body], p, atol=1e-12)
            assert np.allclose(data.xmat[body].reshape(3, 3), R, atol=1e-12)


def test_mujoco_keeps_file_friction_as_damping_and_frictionloss(robot: Robot) -> None:
    model = mujoco.MjModel.from_xml_path(str(builtin_description_path()))
    assert np.allclose(model.dof_damping, robot.friction.viscous)
    assert np.allclose(model.dof_frictionloss, robot.friction.coulomb)


def test_mujoco_exported_mjcf_loads_with_the_same_model(robot: Robot, tmp_path) -> None:
    model = mujoco.MjModel.from_xml_path(str(builtin_description_path()))
    path = tmp_path / "vfix6.xml"
    mujoco.mj_saveLastXML(str(path), model)
    from_mjcf = Robot.from_mjcf(path, tcp_frame="tcp", sensor_frame="ft_sensor")
    assert from_mjcf.joint_names == robot.joint_names
    assert np.allclose(from_mjcf.friction.viscous, robot.friction.viscous)
    # MuJoCo writes about 6 significant digits, so agreement is to that precision.
    for q, dq in configurations(robot, 4):
        a, b = from_mjcf.compute(q, dq), robot.compute(q, dq)
        assert np.allclose(a.p, b.p, atol=1e-5)
        assert np.allclose(a.J, b.J, atol=1e-5)
        assert np.allclose(a.D, b.D, atol=1e-4)
        assert np.allclose(a.n, b.n, atol=1e-3)
