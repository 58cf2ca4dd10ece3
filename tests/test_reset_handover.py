"""ManifoldController.reset(dq_ref=...): the hand-over of a reference velocity in one reset."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.control import DynamicPFC, KinematicSFC
from vfix.geometry import Circle, Paraboloid
from vfix.robot import Robot

SIG = np.array([0.0, math.pi / 4, math.pi - 0.1])
DT = 1e-3


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


def _law_and_start(robot: Robot, name: str):  # type: ignore[no-untyped-def]
    if name == "kinematic_sfc":
        surface = Paraboloid.paper()
        law = KinematicSFC(robot, surface, transversal="soft", orientation="soft")
        q = robot.inverse_kinematics(surface.point_at(np.array([0.02, -0.01])), SIG)
    else:
        circle = Circle([0.83, 0.0, 0.9], 0.15, orientation=SIG)
        law = DynamicPFC(robot, circle, transversal="soft", orientation="soft")
        q = robot.inverse_kinematics(circle.point_at(0.4), SIG)
    return law, q


@pytest.mark.parametrize("name", ["kinematic_sfc", "dynamic_pfc"])
def test_reset_with_dq_ref_equals_the_two_reset_handover(robot: Robot, name: str) -> None:
    """One reset(q, q̇, t, dq_ref=q̇_ref) gives the references of a reset at q̇_ref and keeps
    the reset sample marked by the measured q̇, like reset at q̇_ref, then reset at q̇ with the
    references restored (the hand-over written out before the keyword existed)."""
    one, q = _law_and_start(robot, name)
    two, _ = _law_and_start(robot, name)
    dq = np.array([0.02, -0.01, 0.015, 0.0, 0.01, -0.02])
    dq_ref = np.array([0.05, 0.03, -0.02, 0.01, -0.03, 0.02])
    t = 0.25
    one.reset(q, dq, t, dq_ref=dq_ref)
    two.reset(q, dq_ref, t)
    theta = np.array(two.telemetry()["theta"], dtype=float)
    saved = two.state.copy()
    two.reset(q, dq, t, theta0=theta)
    two.restore(saved)
    np.testing.assert_allclose(one.state.buffer, two.state.buffer, rtol=1e-12, atol=1e-12)
    assert np.abs(one.state.buffer - _law_and_start(robot, name)[0].state.buffer).max() > 0
    w = np.array([2.0, -1.0, 3.0, 0.05, -0.1, 0.02])
    u1 = one.step(q, dq, w, t)  # the reset's own sample: η is not integrated twice
    u2 = two.step(q, dq, w, t)
    np.testing.assert_allclose(u1, u2, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(one.state.buffer, two.state.buffer, rtol=1e-12, atol=1e-12)


def test_reset_dq_ref_differs_from_reset_at_measured_dq(robot: Robot) -> None:
    """The reference velocities follow dq_ref, not the measured q̇."""
    a, q = _law_and_start(robot, "kinematic_sfc")
    b, _ = _law_and_start(robot, "kinematic_sfc")
    dq = np.zeros(6)
    dq_ref = np.array([0.05, 0.03, -0.02, 0.01, -0.03, 0.02])
    a.reset(q, dq, 0.0, dq_ref=dq_ref)
    b.reset(q, dq, 0.0)
    assert np.abs(b.state.eta_dot_ref).max() == 0.0
    assert np.abs(a.state.eta_dot_ref).max() > 1e-4
    np.testing.assert_array_equal(a.state.eta_ref, b.state.eta_ref)


def test_reset_dq_ref_of_the_wrong_shape_is_refused_naming_it(robot: Robot) -> None:
    law, q = _law_and_start(robot, "kinematic_sfc")
    with pytest.raises(Exception, match="dq_ref"):
        law.reset(q, np.zeros(6), 0.0, dq_ref=np.zeros(5))
