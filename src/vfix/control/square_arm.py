"""The joint counts the controllers accept: n >= 6 for vfix's controllers, n = 6 for the
baselines.

The four manifold laws (:class:`vfix.control.controller.ManifoldController`), the admittance,
the set-point and the forbidden-region controllers take any n >= 6: for n > 6 they resolve the
redundancy with :mod:`vfix.control.redundancy`; they call :func:`require_arm` in their
constructors. The baselines (:mod:`vfix.baselines`, the paper's comparison methods) stay
6-joint and call :func:`require_square_arm`, so that a 7-joint robot is refused when the
baseline is built, not at its first sample, with a message that says why.
"""

from __future__ import annotations

from typing import Any

from vfix.errors import ConfigurationError

__all__ = ["TASK_DOF", "require_arm", "require_square_arm"]

TASK_DOF = 6  # task coordinates of the TCP: position (3) and orientation (3)


def require_square_arm(robot: Any, who: str) -> int:
    """The robot's joint count n, if it is :data:`TASK_DOF` (= 6): the baselines
    (:mod:`vfix.baselines`), the paper's comparison methods (Sec. VI), which end in J_g⁻¹ (or a
    QP over the 6 joint rates) with no behaviour for a redundant arm's null space.

    Args:
        robot: the robot model (its ``nq``; a model without ``nq`` is taken as 6-joint).
        who: the refusing code, for the message (e.g. ``"the baselines"``).

    Raises:
        ConfigurationError: n != 6, naming n, why, and what to use instead.
    """
    n = int(getattr(robot, "nq", TASK_DOF))
    if n == TASK_DOF:
        return n
    instead = (
        "; for a redundant arm use vfix's own controllers (the manifold laws, the admittance, "
        "set-point and forbidden-region controllers resolve its null space, docs/redundancy.md)"
        if n > TASK_DOF
        else ""
    )
    raise ConfigurationError(
        f"{who} need a 6-joint arm, got a robot with nq = {n} joints: they are the paper's "
        "comparison methods (Sec. VI), written for its 6-joint arm (square J_g (6, 6), no "
        f"null-space behaviour). Use a 6-joint arm (e.g. Robot.builtin()){instead}",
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
