"""sim.operators.link_push.LinkPush: a wrench on a named body of the plant reaches the joints as
τ = J_pᵀ F + J_ωᵀ M (Pinocchio's Jacobians against MuJoCo's generalized force), over its
window only, and not through the tool."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from vfix.errors import ConfigurationError
from vfix.robot import Robot
from vfix.sim import MujocoPlant
from vfix.sim.operators.link_push import LinkPush

Z3 = np.zeros(3)


@pytest.fixture(scope="module")
def arm7():
    robot = Robot.builtin(name="vfix7")
    return robot, MujocoPlant.from_robot(robot)


def _generalized_force(plant, push, t):
    """MuJoCo's joint force of the push: qfrc_smooth with the push minus without it."""
    m, d = plant.model, plant.data
    push.reset()
    mujoco.mj_forward(m, d)
    base = d.qfrc_smooth.copy()
    push.add_wrench(t, Z3, np.eye(3), Z3, Z3, np.zeros(6))
    mujoco.mj_forward(m, d)
    return d.qfrc_smooth.copy() - base


def _point_jacobian(robot, q, frame, point_local):
    """Pinocchio: J_p (3, n) of a point fixed in ``frame`` (local coordinates), J_ω (3, n)."""
    model = robot._model
    data = model.createData()
    fid = model.getFrameId(frame)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    oMf = data.oMf[fid]
    r = oMf.rotation @ point_local
    Jv, Jw = J[:3], J[3:]
    return Jv - pin.skew(r) @ Jw, Jw


@pytest.mark.parametrize("point", [None, np.array([0.02, -0.05, 0.03])])
def test_the_joint_force_is_the_link_jacobian_transpose_times_the_wrench(arm7, point):
    robot, plant = arm7
    rng = np.random.default_rng(7)
    F, M = np.array([20.0, -5.0, 8.0]), np.array([0.3, 0.0, -0.4])
    push = LinkPush(plant, "link4", F, M, start=0.0, duration=1.0, ramp=0.2, point=point)
    for _ in range(3):
        q = rng.uniform(robot.q_min, robot.q_max) * 0.8
        plant.reset(q)
        tau = _generalized_force(plant, push, 0.5)  # on the plateau
        if point is None:  # the body's centre of mass, in link4's frame
            point_local = robot._model.inertias[robot._model.getJointId("joint4")].lever
        else:
            point_local = point
        Jp, Jw = _point_jacobian(robot, q, "link4", np.asarray(point_local))
        expected = Jp.T @ F + Jw.T @ M
        assert np.max(np.abs(tau - expected)) < 1e-9 * max(1.0, np.max(np.abs(expected)))
        assert np.all(tau[4:] == 0.0)  # joints beyond the elbow link carry none of it
        assert np.max(np.abs(tau[:4])) > 1.0
    push.reset()


def test_the_window_ramps_in_and_out_and_reset_clears_the_body(arm7):
    robot, plant = arm7
    plant.reset(robot.q_home)
    F = np.array([0.0, 20.0, 0.0])
    push = LinkPush(plant, "link4", F, start=1.0, duration=1.0, ramp=0.25)
    acc = np.zeros(6)
    row = plant.data.xfrc_applied[push.body_id]
    seen = []
    for t in (0.5, 1.125, 1.5, 1.875, 2.5):
        push.add_wrench(t, Z3, np.eye(3), Z3, Z3, acc)
        seen.append(row[1])
    assert np.all(acc == 0.0)  # the tool wrench is untouched
    assert seen[0] == 0.0 and seen[-1] == 0.0
    assert seen[1] == pytest.approx(10.0) and seen[3] == pytest.approx(10.0)  # half-way ramps
    assert seen[2] == pytest.approx(20.0)
    push.add_wrench(1.5, Z3, np.eye(3), Z3, Z3, acc)
    assert np.allclose(push.applied[:3], F)
    push.reset()
    assert not plant.data.xfrc_applied.any() and not push.applied.any()


def test_the_push_moves_the_arm_in_the_plant_and_the_sensor_does_not_see_it(arm7):
    robot, plant = arm7
    q0 = np.asarray(robot.q_home)
    plant.reset(q0)
    push = LinkPush(plant, "link4", [0.0, 30.0, 0.0], start=0.0, duration=0.2, ramp=0.02)
    zero = np.zeros(6)
    readings = []
    for _ in range(150):
        meas = plant.measure()
        readings.append(meas.wrench_sensor)
        push.add_wrench(meas.t, Z3, np.eye(3), Z3, Z3, zero)
        plant.step(robot.gravity(meas.q), zero)  # gravity compensation only: the push moves it
    assert np.ptp(np.array(readings), axis=0).max() == 0.0  # upstream of the sensor
    q = plant.measure().q
    # the elbow body went along +y (the push's direction), the sensor read no push
    mujoco.mj_forward(plant.model, plant.data)
    y_elbow = plant.data.xipos[push.body_id][1]
    plant.reset(q0)
    mujoco.mj_forward(plant.model, plant.data)
    assert y_elbow - plant.data.xipos[push.body_id][1] > 1e-3
    assert np.linalg.norm(q - q0) > 1e-3
    push.reset()


def test_an_unknown_body_is_refused_with_the_bodies_of_the_plant(arm7):
    _, plant = arm7
    with pytest.raises(ConfigurationError, match=r"'elbow'.*link1, link2, link3, link4"):
        LinkPush(plant, "elbow", [1.0, 0.0, 0.0])
    with pytest.raises(ConfigurationError, match="world"):
        LinkPush(plant, "world", [1.0, 0.0, 0.0])
    with pytest.raises(ConfigurationError, match="ramp"):
        LinkPush(plant, "link4", [1.0, 0.0, 0.0], duration=1.0, ramp=0.6)
