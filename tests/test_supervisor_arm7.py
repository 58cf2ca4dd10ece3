"""The safety supervisor's model-residual check on the 7-joint arm ``vfix7`` (issue 13), in the
MuJoCo plant (joint friction on), under the default supervisor of an API-built fixture
(:meth:`~vfix.fixtures.supervisor.SupervisorConfig.api`: 10 N, 2 N m at the TCP).

For n > 6 the check takes the residual's task-space part, w_r = J̄ᵀ r' = Λ J_g D⁻¹ r'
(:func:`vfix.fixtures.supervisor_kernels.k_residual`): a torque in the null space cannot move
the TCP off the fixture.

* The elbow push of ``tests/test_arm7_null_space.py`` (20 N on ``link4`` along the self-motion,
  hard dynamic PFC on a circle): the plant pushes the elbow, the supervisor does not latch (with
  the least-squares map (J_g J_gᵀ)⁻¹ J_g r' it latched: 5.4 N, 2.01 N m at t = 0.84 s).
* An unexplained wrench on the TCP side: the same 20 N on ``link7`` (the wrist, upstream of the
  F/T sensor, so the sensor does not explain it): the check latches while the push acts.
"""

from __future__ import annotations

import numpy as np
import pytest

from vfix.fixtures import GuidanceFixture
from vfix.geometry import Circle
from vfix.robot import Robot
from vfix.sim import MujocoPlant, PlantConfig, run
from vfix.sim.operators.link_push import LinkPush

PUSH = np.array([0.0, 20.0, 0.0])
"""20 N [N], horizontal, normal to the arm's vertical plane (the elbow's swivel direction)."""
START, DURATION, RAMP = 0.5, 1.0, 0.1


@pytest.fixture(scope="module")
def seven() -> Robot:
    return Robot.builtin(name="vfix7")


def _pushed_run(robot: Robot, body: str, t_end: float):
    """The hard dynamic PFC on a circle (r 0.1 m) in front of the ready posture, under its
    default supervisor; 20 N on ``body`` from 0.5 s to 1.5 s (0.1 s ramps)."""
    q_home = np.asarray(robot.q_home)
    p_home, sigma = robot.fk(q_home)[0], robot.output(q_home)[3:]
    circle = Circle(p_home + np.array([0.15, 0.0, 0.0]), 0.1, orientation=sigma)
    ctrl = GuidanceFixture(circle, level="hard", law="dynamic").controller(robot)
    plant = MujocoPlant.from_robot(
        robot, PlantConfig(command_mode=ctrl.command_mode, friction=True)
    )
    plant.reset(robot.inverse_kinematics(circle.point_at(np.pi), sigma, q0=robot.q_home))
    push = LinkPush(plant, body, PUSH, start=START, duration=DURATION, ramp=RAMP)
    log = run(plant, ctrl, push, t_end, robot=robot)
    return ctrl, log


def test_an_elbow_push_in_the_null_space_does_not_latch_the_supervisor(seven) -> None:
    ctrl, log = _pushed_run(seven, "link4", 2.0)
    during = (log.t > START + RAMP) & (log.t < START + DURATION - RAMP)
    # the plant was pushed: the elbow moved while the TCP stayed on the circle
    elbow = np.array([seven.fk(q, frame="link4")[0] for q in log.q])
    assert np.linalg.norm(elbow - elbow[0], axis=1)[during].max() > 1e-5
    sup = log.telemetry["supervisor"]
    assert not sup.any(), f"latched at t = {log.t[np.argmax(sup > 0)]:.3f} s ({ctrl.events})"
    assert not ctrl.latched
    moment = log.telemetry["residual_moment"]
    force = log.telemetry["residual_force"]
    ok = np.isfinite(moment)
    assert ok[during].all()
    assert np.nanmax(force) < 10.0 and np.nanmax(moment) < 2.0


def test_an_unexplained_wrench_on_the_tcp_side_still_latches(seven) -> None:
    ctrl, log = _pushed_run(seven, "link7", 1.5)
    sup = log.telemetry["supervisor"]
    assert sup.any(), (
        f"no latch: residual at most {np.nanmax(log.telemetry['residual_force']):.2f} N, "
        f"{np.nanmax(log.telemetry['residual_moment']):.2f} N m"
    )
    t_latch = log.t[np.argmax(sup > 0)]
    assert START < t_latch < START + DURATION
    assert "model_residual" in ctrl.events[0]["faults"]
