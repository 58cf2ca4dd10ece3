"""The robot of a run: ``[robot] name`` / ``vfix run --robot NAME``, its mount and per-robot keys.

A scenario names its arm in ``[robot]`` (``model = "builtin"`` and ``name``, one of
:data:`vfix.robot.builtin.BUILTIN_ARMS`; default ``"vfix6"``, the arm the paper's scenes were
designed for). ``vfix run SCENARIO --robot NAME`` (:func:`vfix.scenarios.run.run_scenario`'s
``robot=``) runs the same scene on another built-in arm:

* :func:`select_robot` rewrites the document's ``[robot]`` table for that arm (the description
  keys of another arm, ``path``, ``tcp_frame``, ... are dropped; the start, the payload and the
  posture keys stay) and merges the scenario's per-robot table ``[for_robot.NAME]`` over the
  document (its sub-tables ``robot``, ``plant``, ``fixture``, ... replace the keys they give:
  a mount that brings the scene into a smaller arm's reach, the plant's armature per joint);
* a start given as a joint vector of another length than the arm's (``q0`` of the 6-joint
  arm) becomes the TCP pose of that vector on the file's own arm, solved by inverse kinematics
  on the chosen one (``vfix.scenarios.factories.start_configuration``); a start the arm
  cannot reach is an error that names the pose and the arm.

``[robot] base_position = [x, y, z]`` [m] and ``base_rpy = [roll, pitch, yaw]`` [rad] mount a
built-in arm with its base frame at that pose in the world: :func:`mounted_description` writes
the arm's URDF with one fixed joint from a root link ``vfix_mount`` to ``base_link`` (a file in
the temporary directory, named by its content), which Pinocchio and MuJoCo load alike; the
scene (manifolds, operators, starts)
stays where it is in the world.
"""

from __future__ import annotations

import copy
import hashlib
import os
import re
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError, ScenarioError

__all__ = [
    "DEFAULT_ROBOT",
    "DESCRIPTION_KEYS",
    "PER_ROBOT_TABLE",
    "check_robot_name",
    "mounted_description",
    "robot_name_of",
    "select_robot",
]

DEFAULT_ROBOT = "vfix6"
"""The built-in arm of ``model = "builtin"`` without ``name`` (the paper scenes' arm)."""

PER_ROBOT_TABLE = "for_robot"
"""Top-level table of per-robot keys: ``[for_robot.NAME.robot]``, ``[for_robot.NAME.plant]``, ..."""

DESCRIPTION_KEYS = (
    "path",
    "file",
    "tcp_frame",
    "sensor_frame",
    "package_dirs",
    "locked_joints",
    "rest_posture",  # one angle per joint of that arm (the null space's, n > 6)
)
"""``[robot]`` keys that describe one particular arm (dropped when ``--robot`` picks another)."""

_MOUNT_LINK = "vfix_mount"


def check_robot_name(name: Any, *, key: str = "--robot", file: str | None = None) -> str:
    """``name`` if it is a built-in arm, else a :class:`ScenarioError` listing the known ones."""
    from vfix.robot.builtin import BUILTIN_ARMS

    if not isinstance(name, str) or name not in BUILTIN_ARMS:
        import difflib

        hint = difflib.get_close_matches(str(name), list(BUILTIN_ARMS), n=1)
        more = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise ScenarioError(
            f"unknown robot {name!r}{more}; the built-in robots are {', '.join(BUILTIN_ARMS)}",
            file=file,
            key=key,
            value=name,
        )
    return name


def robot_name_of(data: dict[str, Any]) -> str | None:
    """The built-in arm a scenario document runs on (None for a ``urdf``/``mjcf`` model)."""
    robot = data.get("robot")
    if not isinstance(robot, dict):
        return None
    if robot.get("model", "builtin") != "builtin":
        return None
    name = robot.get("name", DEFAULT_ROBOT)
    return name if isinstance(name, str) else None


def _merge(into: dict[str, Any], over: dict[str, Any]) -> None:
    """Deep merge: tables merge key by key, every other value replaces."""
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = copy.deepcopy(value)


def select_robot(data: dict[str, Any], robot: str | None, file: str) -> dict[str, Any]:
    """The document of a run on ``robot`` (a built-in name, or None: the file's own arm).

    Args:
        data: the parsed scenario document (not modified).
        robot: built-in arm name (``vfix run --robot``) or None.
        file: the scenario file (for messages).

    Returns:
        A new document: ``[robot]`` set to ``model = "builtin"``, ``name = robot`` (the
        description keys of the file's arm dropped; a ``q0`` of another length kept, and
        resolved at build time), then ``[for_robot.<name>]``
        merged over it (for the file's own built-in arm too). The original ``[robot]`` table
        is kept under the private key ``_file_robot`` when the arm changes.

    Raises:
        ScenarioError: unknown robot name, or a ``[for_robot]`` table that is not a table of
            tables of known arms.
    """
    out = copy.deepcopy(data)
    per_robot = out.pop(PER_ROBOT_TABLE, {})
    if not isinstance(per_robot, dict) or not all(isinstance(v, dict) for v in per_robot.values()):
        raise ScenarioError(
            f"must be a table of per-robot tables ([{PER_ROBOT_TABLE}.vfix7.plant], ...), got "
            f"{per_robot!r}",
            file=file,
            key=PER_ROBOT_TABLE,
        )
    for name in per_robot:
        check_robot_name(name, key=f"{PER_ROBOT_TABLE}.{name}", file=file)
    if robot is not None:
        check_robot_name(robot, file=file)
        table = out.get("robot")
        table = dict(table) if isinstance(table, dict) else {}
        if robot_name_of(out) != robot:
            out["_file_robot"] = copy.deepcopy(table)
        for key in DESCRIPTION_KEYS:
            table.pop(key, None)
        table["model"] = "builtin"
        table["name"] = robot
        out["robot"] = table
    name = robot_name_of(out)
    if name is not None and name in per_robot:
        _merge(out, per_robot[name])
    return out


def mounted_description(name: str, base_position: Any, base_rpy: Any = (0.0, 0.0, 0.0)) -> Path:
    """The URDF of built-in arm ``name`` with its base frame at ``base_position`` [m] (3,),
    turned by ``base_rpy`` [rad] (3,: URDF roll-pitch-yaw, R = Rz(y) Ry(p) Rx(r)).

    The arm's file with one root link ``vfix_mount`` (the world) and a fixed joint to
    ``base_link`` at that pose; Pinocchio folds it into joint 1's
    placement, MuJoCo into the base body's position. Written once into the temporary
    directory under a name derived from the content (identical mounts share the file).

    Raises:
        ConfigurationError: unknown arm or a position that is not 3 finite numbers.
    """
    from vfix.robot.builtin import builtin_arm

    arm = builtin_arm(name)
    pos = np.asarray(base_position, dtype=float)
    rpy = np.asarray(base_rpy, dtype=float)
    for key, value, arr in (("base_position", base_position, pos), ("base_rpy", base_rpy, rpy)):
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise ConfigurationError(
                f"{key} must be 3 finite numbers, got {value!r}", name=key, value=value
            )
    text = arm.description_path.read_text(encoding="utf-8")
    head = re.search(r"<robot\b[^>]*>", text)
    if head is None:  # pragma: no cover - the built-in files have one
        raise ConfigurationError(f"{arm.description_path}: no <robot> element", name="name")
    xyz = " ".join(repr(float(v)) for v in pos)
    angles = " ".join(repr(float(v)) for v in rpy)
    mount = (
        f'\n  <link name="{_MOUNT_LINK}"/>\n'
        f'  <joint name="{_MOUNT_LINK}_joint" type="fixed">\n'
        f'    <parent link="{_MOUNT_LINK}"/><child link="base_link"/>\n'
        f'    <origin xyz="{xyz}" rpy="{angles}"/>\n'
        "  </joint>\n"
    )
    text = text[: head.end()] + mount + text[head.end() :]
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
    folder = (
        Path(tempfile.gettempdir()) / f"vfix-mounted-{os.getuid() if hasattr(os, 'getuid') else 0}"
    )
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}-{digest}.urdf"
    if not path.is_file():
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".urdf.tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    return path
