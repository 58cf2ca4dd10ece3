"""The built-in arms ``vfix6`` (six axes) and ``vfix7`` (seven axes): their description files.

Each URDF under ``data/`` is mesh-free and carries a ``<mujoco><compiler .../></mujoco>`` element
so MuJoCo loads the same file without altering inertias and keeps the fixed-joint bodies
(``ft_sensor``, ``tcp``). Link, joint and frame names are stable and shared by both arms:

* revolute joints ``joint1`` ... ``jointn`` (n = 6 or 7);
* links ``base_link``, ``link1`` ... ``linkn`` (``link6`` is vfix6's flange; vfix7 has a
  massless ``flange`` link 0.107 m beyond ``link7``);
* ``ft_sensor``: fixed link/frame at the measurement face of the force/torque sensor;
* ``tcp``: fixed link/frame at the tool centre point (end of the handle), with mass.

``vfix6`` has its own parameter set; ``vfix7`` is a Franka Emika Panda class arm (Franka's DH
table and limits, the inertial parameters identified by Gaz et al., IEEE RA-L 2019). Both are
documented (tables and sources) in ``docs/robot.md``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

from vfix.errors import ConfigurationError

__all__ = [
    "BUILTIN_ARMS",
    "BUILTIN_JOINT_NAMES",
    "BUILTIN_Q_HOME",
    "BUILTIN_SENSOR_FRAME",
    "BUILTIN_TCP_FRAME",
    "VFIX7_Q_HOME",
    "BuiltinArm",
    "DHTable",
    "builtin_arm",
    "builtin_description_path",
    "builtin_dh_table",
]

BUILTIN_JOINT_NAMES: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 7))
"""Names of the six revolute joints of the built-in arm ``vfix6``, base to flange."""

BUILTIN_Q_HOME: tuple[float, ...] = (0.0, 0.5, 0.5, 0.0, 1.2, 0.0)
"""Ready posture of ``vfix6`` [rad]: elbow up, wrist not flipped (q5 > 0), tool pointing
forward-down. Inverse kinematics without a start value prefers solutions near it."""

VFIX7_Q_HOME: tuple[float, ...] = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, 0.0)
"""Ready posture of ``vfix7`` [rad]: Franka's ready pose (q7 = 0 here: vfix's tool is mounted
without the Franka hand's −45° offset), flange z axis pointing down, ≥ 0.71 rad inside
every limit (joint 4)."""

BUILTIN_TCP_FRAME: str = "tcp"
"""Frame (and MuJoCo body) name of the tool centre point of the built-in arms."""

BUILTIN_SENSOR_FRAME: str = "ft_sensor"
"""Frame (and MuJoCo body) name of the force/torque sensor of the built-in arms."""


class BuiltinArm(NamedTuple):
    """One built-in arm: what :meth:`vfix.robot.Robot.builtin` and the plant need to load it.

    Attributes:
        name: ``"vfix6"`` or ``"vfix7"``.
        description_path: absolute path of its URDF (loaded by Pinocchio and by MuJoCo).
        tcp_frame: TCP frame / MuJoCo body name.
        sensor_frame: F/T sensor frame / MuJoCo body name.
        q_home: ready posture (n,) [rad].
        joint_names: the n revolute joints, base to flange.
        arm_class: the real arm class it models (or ``"own parameter set"``).
    """

    name: str
    description_path: Path
    tcp_frame: str
    sensor_frame: str
    q_home: tuple[float, ...]
    joint_names: tuple[str, ...]
    arm_class: str


_ARMS: dict[str, tuple[tuple[float, ...], str]] = {
    "vfix6": (BUILTIN_Q_HOME, "six-axis industrial arm, own parameter set"),
    "vfix7": (VFIX7_Q_HOME, "Franka Emika Panda (FER) class, published parameters"),
}

BUILTIN_ARMS: tuple[str, ...] = tuple(_ARMS)
"""Names of the built-in arms."""


def _check_name(name: object) -> str:
    if not isinstance(name, str) or name not in _ARMS:
        raise ConfigurationError(
            f"unknown built-in arm {name!r}; the built-in arms are {', '.join(BUILTIN_ARMS)}",
            name="name",
            value=name,
        )
    return name


def builtin_description_path(name: str = "vfix6") -> Path:
    """Return the absolute path of a built-in arm's URDF.

    Args:
        name: ``"vfix6"`` (default) or ``"vfix7"``.

    Returns:
        Path to ``src/vfix/robot/data/<name>.urdf`` inside the installed package. The same file is
        loaded by Pinocchio (:meth:`vfix.robot.Robot.builtin`) and by MuJoCo (``vfix.sim``).

    Raises:
        ConfigurationError: ``name`` is not a built-in arm.
    """
    return Path(__file__).resolve().parent / "data" / f"{_check_name(name)}.urdf"


def builtin_arm(name: str = "vfix6") -> BuiltinArm:
    """The file, frame names and ready posture of a built-in arm.

    Args:
        name: ``"vfix6"`` (default) or ``"vfix7"``.

    Raises:
        ConfigurationError: ``name`` is not a built-in arm.
    """
    q_home, arm_class = _ARMS[_check_name(name)]
    return BuiltinArm(
        name=name,
        description_path=builtin_description_path(name),
        tcp_frame=BUILTIN_TCP_FRAME,
        sensor_frame=BUILTIN_SENSOR_FRAME,
        q_home=q_home,
        joint_names=tuple(f"joint{i}" for i in range(1, len(q_home) + 1)),
        arm_class=arm_class,
    )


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
