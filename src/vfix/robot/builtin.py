"""The built-in six-axis arm ``vfix6``: location of its description file.

The URDF ``data/vfix6.urdf`` is mesh-free and carries a ``<mujoco><compiler .../></mujoco>``
element so MuJoCo loads it without altering inertias and keeps the fixed-joint bodies
(``ft_sensor``, ``tcp``). Link, joint and frame names are stable:

* revolute joints ``joint1`` ... ``joint6``;
* links ``base_link``, ``link1`` ... ``link6`` (``link6`` is the flange);
* ``ft_sensor``: fixed link/frame at the measurement face of the force/torque sensor;
* ``tcp``: fixed link/frame at the tool centre point (end of the handle), with mass.

The DH table, inertial parameters, limits and friction are documented in ``docs/robot.md``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "BUILTIN_JOINT_NAMES",
    "BUILTIN_Q_HOME",
    "BUILTIN_SENSOR_FRAME",
    "BUILTIN_TCP_FRAME",
    "builtin_description_path",
]

BUILTIN_JOINT_NAMES: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 7))
"""Names of the six revolute joints of the built-in arm, base to flange."""

BUILTIN_Q_HOME: tuple[float, ...] = (0.0, 0.5, 0.5, 0.0, 1.2, 0.0)
"""Ready posture of the built-in arm [rad]: elbow up, wrist not flipped (q5 > 0), tool pointing
forward-down. Inverse kinematics without a start value prefers solutions near it."""

BUILTIN_TCP_FRAME: str = "tcp"
"""Frame (and MuJoCo body) name of the tool centre point of the built-in arm."""

BUILTIN_SENSOR_FRAME: str = "ft_sensor"
"""Frame (and MuJoCo body) name of the force/torque sensor of the built-in arm."""


def builtin_description_path() -> Path:
    """Return the absolute path of the built-in arm's URDF (``vfix6.urdf``).

    Returns:
        Path to ``src/vfix/robot/data/vfix6.urdf`` inside the installed package. The same file is
        loaded by Pinocchio (:meth:`vfix.robot.Robot.builtin`) and by MuJoCo (``vfix.sim``).
    """
    return Path(__file__).resolve().parent / "data" / "vfix6.urdf"
