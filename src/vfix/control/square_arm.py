"""The joint counts the controllers accept: n >= 6 for the manifold laws, n = 6 for the others.

The four manifold laws (:class:`vfix.control.controller.ManifoldController`) take any n >= 6:
for n > 6 they resolve the redundancy with :mod:`vfix.control.redundancy` and call
:func:`require_arm`. The text below is about the controllers that still call
:func:`require_square_arm` (admittance, set point, forbidden region, baselines).

Every law ends in a feedback transformation through the square Jacobian — q̇_ref = Ĵ⁻¹ v (29),
(43), τ_d through J_g⁻¹ in the dynamic laws (20), the admittance's and set point's (32) J_g⁻¹ —
so a controller needs exactly as many joints as task coordinates. The robot model itself
(:class:`vfix.robot.Robot`) works for any n >= 6; a redundant arm (n > 6) needs in addition a
behaviour for its n − 6 null-space motions, which is not in this release. The controllers call
:func:`require_square_arm` in their constructors, so that a 7-joint robot is refused when the
controller is built, not at its first sample.
"""

from __future__ import annotations

from typing import Any

from vfix.errors import ConfigurationError

__all__ = ["TASK_DOF", "require_arm", "require_square_arm"]

TASK_DOF = 6  # task coordinates of the TCP: position (3) and orientation (3)


def require_square_arm(robot: Any, who: str) -> int:
    """The robot's joint count n, if it is :data:`TASK_DOF` (= 6).

    Args:
        robot: the robot model (its ``nq``; a model without ``nq`` is taken as 6-joint).
        who: the controller, for the message (e.g. ``"KinematicSFC"``).

    Raises:
        ConfigurationError: n != 6, naming n and what to do.
    """
    n = int(getattr(robot, "nq", TASK_DOF))
    if n == TASK_DOF:
        return n
    if n > TASK_DOF:
        why = (
            f"a redundant arm (n = {n} > 6) needs a null-space behaviour for its {n - 6} extra "
            "degree(s) of freedom, which is not in this release yet; the robot model itself "
            "(fk, J (6, n), D (n, n)) works for it"
        )
    else:
        why = "fewer joints than the TCP's 6 task coordinates cannot follow a full pose"
    raise ConfigurationError(
        f"{who} needs a 6-joint arm (square J_g (6, 6) for its feedback transformation), got a "
        f"robot with nq = {n} joints: {why}. Use a 6-joint arm (e.g. Robot.builtin())",
        name="robot",
        value=n,
    )


def require_arm(robot: Any, who: str) -> int:
    """The robot's joint count n, if n >= :data:`TASK_DOF` (= 6): the manifold laws, which
    resolve the redundancy of n > 6 joints (:mod:`vfix.control.redundancy`).

    Args:
        robot: the robot model (its ``nq``; a model without ``nq`` is taken as 6-joint).
        who: the controller, for the message (e.g. ``"DynamicPFC"``).

    Raises:
        ConfigurationError: n < 6, naming n.
    """
    n = int(getattr(robot, "nq", TASK_DOF))
    if n >= TASK_DOF:
        return n
    raise ConfigurationError(
        f"{who} needs an arm with at least 6 joints (J_g (6, n) of full row rank for its "
        f"feedback transformation), got a robot with nq = {n} joints: fewer joints than the "
        "TCP's 6 task coordinates cannot follow a full pose",
        name="robot",
        value=n,
    )
