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

import math
from pathlib import Path
from typing import NamedTuple

__all__ = [
    "BUILTIN_JOINT_NAMES",
    "BUILTIN_Q_HOME",
    "BUILTIN_SENSOR_FRAME",
    "BUILTIN_TCP_FRAME",
    "DHTable",
    "builtin_description_path",
    "builtin_dh_table",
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


class DHTable(NamedTuple):
    """Standard (distal) Denavit–Hartenberg parameters of a serial arm of revolute joints.

    A_i = Rot_z(θ_i) Trans_z(d_i) Trans_x(a_i) Rot_x(α_i) with θ_i = q_i + offset_i; frame 0 is
    the world (robot base) frame, frame n the flange; the TCP is flange · Trans(tcp_offset)
    (flange axes, no rotation).

    Attributes:
        offset: θ offsets (n,) [rad].
        d: link offsets along z_{i-1} (n,) [m].
        a: link lengths along x_i (n,) [m].
        alpha: link twists about x_i (n,) [rad].
        tcp_offset: TCP position in flange axes (3,) [m].
    """

    offset: tuple[float, ...]
    d: tuple[float, ...]
    a: tuple[float, ...]
    alpha: tuple[float, ...]
    tcp_offset: tuple[float, float, float]


def builtin_dh_table() -> DHTable:
    """The DH table of the built-in arm (``docs/robot.md``), TCP 0.145 m along the flange z
    axis (0.045 m sensor + 0.10 m handle). Tested against the URDF to 1e-12."""
    h = math.pi / 2
    return DHTable(
        offset=(0.0, -h, 0.0, 0.0, 0.0, 0.0),
        d=(0.75, 0.0, 0.0, 0.68, 0.0, 0.10),
        a=(0.15, 0.80, 0.15, 0.0, 0.0, 0.0),
        alpha=(-h, 0.0, -h, h, -h, 0.0),
        tcp_offset=(0.0, 0.0, 0.145),
    )
