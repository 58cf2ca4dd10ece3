"""Issue 13: the null space of the built-in 7-joint arm ``vfix7`` under a hard dynamic fixture,
measured in the MuJoCo plant (joint friction on).

The fixture: a hard dynamic PFC (39), (41) on a horizontal circle (r 0.1 m) in front of the
Panda-class arm's ready posture, with the ready posture's tool orientation; the null space is
the laws' default :class:`vfix.control.NullSpace` (posture spring-damper towards the posture at
reset, joint-limit spring), projected dynamically consistently (docs/redundancy.md).

* **Elbow push.** 20 N on ``link4`` (the Panda's elbow link: the link between joint 4, the
  elbow flexion, and joint 5; the force at its centre of mass, horizontal and normal to the arm's
  plane, i.e. along the elbow's swivel) for 1 s with 0.1 s ramps
  (:class:`vfix.sim.operators.link_push.LinkPush`). The force is upstream of the F/T sensor, so
  the fixture does not see it. Measured: the TCP's distance from the circle and its displacement
  along it (plant TCP, projected here) stay ≤ 0.05 mm; the elbow yields at least half of what
  the posture spring K_n alone allows (≈ 19.2 mm) and returns after the release to within a
  tenth of its yield. The push runs on the bare law (the law is what is measured here; the
  default :class:`~vfix.fixtures.supervisor.SafetySupervisor` does not latch on it,
  ``tests/test_supervisor_arm7.py``). The dynamic laws' disturbance observer compensates the
  push like any unexplained torque, and the null-space admittance (docs/redundancy.md,
  "Disturbances") moves the posture reference by the part of that estimate in the self-motion
  directions that friction cannot explain. Measured (bare law): TCP 0.014 mm from the circle,
  0.012 mm along it; the elbow yields 12.8 mm (of 19.2) and returns to 0.23 mm. Before the
  admittance the observer cancelled the push in every direction (elbow 0.09 mm; TCP 0.0003 /
  0.041 mm); compensating only its task part yielded 12.6 mm but returned only to 5.1 mm (the
  joints' Coulomb friction holds the elbow) with the TCP 0.087 mm along the circle.
* **Joint limits.** A hand (spring-damper on a moving target) takes the TCP along a 0.7 m line
  across the workspace and back; every joint stays outside the joint-limit spring's band
  (``DEFAULT_LIMIT_MARGIN``, 0.17 rad) of its limits (measured: 0.93 rad, joint 4).
* **Payload mismatch.** The plant carries 10 % more payload than the controller's model
  (2.2 kg against 2.0 kg, the way ``tests/test_model_mismatch.py`` stages it), 30 s on the
  fixture without an operator (supervised): the elbow settles (bounded, no trend over the last
  20 s; measured 0.0033 mm at most, slope ≤ 4.3e-6 mm/s, with the null-space admittance on:
  a payload's static torque is a TCP wrench, with no null-space part).
"""

from __future__ import annotations

import numpy as np
import pytest

from vfix.fixtures import GuidanceFixture
from vfix.geometry import Circle, Line
from vfix.robot import Robot
from vfix.sim import HandOperator, MujocoPlant, PlantConfig, WaypointTrajectory, run
from vfix.sim.operators.link_push import LinkPush

ELBOW = "link4"


def _circle(p_home, sigma):
    return Circle(p_home + np.array([0.15, 0.0, 0.0]), 0.1, orientation=sigma)


def _elbow(robot, q):
    return np.array([robot.fk(qq, frame=ELBOW)[0] for qq in q])


def _on_circle(circle, p_tcp):
    """Plant TCP → (distance from the circle (N,) [m], arc length from the start (N,) [m])."""
    theta, xi, s = None, [], []
    for p in p_tcp:
        pr = circle.closest_point(p, theta)
        theta = pr.theta
        xi.append(np.hypot(*pr.xi))
        s.append(circle.arc_length(theta))
    s = np.asarray(s)
    return np.asarray(xi), s - s[0]


def _home(robot):
    q_home = np.asarray(robot.q_home)
    return robot.fk(q_home)[0], robot.output(q_home)[3:]


@pytest.fixture(scope="module")
def seven():
    return Robot.builtin(name="vfix7")


@pytest.fixture(scope="module")
def elbow_push_run(seven):
    """4 s on the hard dynamic fixture (the bare law, see the module docstring), 20 N on the
    elbow link from 0.5 s to 1.5 s."""
    robot = seven
    p_home, sigma = _home(robot)
    circle = _circle(p_home, sigma)
    ctrl = GuidanceFixture(circle, level="hard", law="dynamic").controller(robot, supervisor=False)
    plant = MujocoPlant.from_robot(
        robot, PlantConfig(command_mode=ctrl.command_mode, friction=True)
    )
    q0 = robot.inverse_kinematics(circle.point_at(np.pi), sigma, q0=robot.q_home)
    plant.reset(q0)
    push = LinkPush(plant, ELBOW, PUSH, start=0.5, duration=1.0, ramp=0.1)
    log = run(plant, ctrl, push, 4.0, robot=robot)
    return robot, circle, q0, log


PUSH = np.array([0.0, 20.0, 0.0])
"""The elbow push [N]: horizontal, normal to the arm's vertical plane (the circle's start
point lies in it): along the elbow's swivel, the self-motion of the arm."""


def test_a_20N_elbow_push_moves_the_tcp_by_at_most_0p05mm(elbow_push_run):
    _robot, circle, _q0, log = elbow_push_run
    xi, along = _on_circle(circle, log.p_tcp)
    assert np.all(np.isfinite(xi))
    assert xi.max() <= 0.05e-3, f"distance from the circle {1e3 * xi.max():.4f} mm"
    assert np.abs(along).max() <= 0.05e-3, f"along the circle {1e3 * np.abs(along).max():.4f} mm"


def _static_yield(robot, q):
    """The elbow's displacement [m] the default posture spring K_n alone would allow under the
    push: α = nᵀ τ_ext / (K_n nᵀ n) along the self-motion n (J n = 0), times the elbow's
    velocity per unit self-motion."""
    from vfix.control.redundancy import DEFAULT_STIFFNESS

    n = np.linalg.svd(robot.jacobian(q))[2][-1]
    tau = _link_jacobian(robot, q).T @ PUSH
    alpha = (n @ tau) / (DEFAULT_STIFFNESS * (n @ n))
    return abs(alpha) * np.linalg.norm(robot.jacobian(q, frame=ELBOW)[:3] @ n)


def _link_jacobian(robot, q):
    """J_p (3, n) of the elbow link's centre of mass (where LinkPush acts by default)."""
    import pinocchio as pin

    model = robot._model
    data = model.createData()
    fid = model.getFrameId(ELBOW)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    lever = data.oMf[fid].rotation @ model.inertias[model.getJointId("joint4")].lever
    return J[:3] - pin.skew(lever) @ J[3:]


def test_the_posture_yields_to_the_elbow_push_and_returns_after_it(elbow_push_run):
    robot, _circle, q0, log = elbow_push_run
    e = _elbow(robot, log.q)
    d = np.linalg.norm(e - e[0], axis=1)
    during = (log.t > 0.6) & (log.t < 1.5)
    design = _static_yield(robot, q0)
    assert d[during].max() >= 0.5 * design, (
        f"elbow yield {1e3 * d[during].max():.3f} mm, posture spring alone {1e3 * design:.2f} mm"
    )
    assert d[-1] <= 0.1 * d[during].max()


def test_joint_limits_keep_a_margin_while_the_hand_guides_the_tool_across_the_workspace(seven):
    robot = seven
    p_home, sigma = _home(robot)
    a = p_home + np.array([0.15, -0.35, -0.05])
    b = p_home + np.array([0.15, 0.35, -0.05])
    line = Line(a, b, orientation=sigma)
    ctrl = GuidanceFixture(line, level="hard", law="dynamic").controller(robot, supervisor=False)
    plant = MujocoPlant.from_robot(
        robot, PlantConfig(command_mode=ctrl.command_mode, friction=True)
    )
    plant.reset(robot.inverse_kinematics(a, sigma, q0=robot.q_home))
    target = WaypointTrajectory([a, b, a], durations=[4.0, 4.0], start_time=0.3)
    log = run(plant, ctrl, HandOperator(400.0, 25.0, target, max_force=60.0), 8.6, robot=robot)
    travel = np.linalg.norm(log.p_tcp - a, axis=1).max()
    assert travel >= 0.65, f"the hand must take the tool end to end, got {travel:.3f} m"
    margins = np.array([robot.limit_margin(q) for q in log.q])
    from vfix.control.redundancy import DEFAULT_LIMIT_MARGIN

    assert margins.min() >= DEFAULT_LIMIT_MARGIN, np.round(margins.min(axis=0), 3)


def test_the_elbow_does_not_drift_over_30s_under_a_10_percent_payload_mismatch(seven):
    model = seven.with_payload(2.0)
    p_home, sigma = _home(seven)
    circle = _circle(p_home, sigma)
    ctrl = GuidanceFixture(circle, level="hard", law="dynamic").controller(model)
    plant = MujocoPlant.from_robot(
        model, PlantConfig(command_mode=ctrl.command_mode, friction=True, payload_mass=2.2)
    )
    plant.reset(model.inverse_kinematics(circle.point_at(np.pi), sigma, q0=seven.q_home))
    log = run(plant, ctrl, None, 30.0, robot=model)
    t, q = log.t[::10], log.q[::10]
    e = _elbow(model, q)
    last = t >= 10.0
    slope = np.polyfit(t[last], e[last], 1)[0]  # (3,) [m/s]
    span = np.ptp(e[last], axis=0)
    assert np.linalg.norm(e - e[0], axis=1).max() <= 0.5e-3  # bounded
    assert np.all(np.abs(slope) * 20.0 <= 0.05e-3), slope  # no trend: < 0.05 mm per 20 s
    assert np.all(span <= 0.05e-3), span
