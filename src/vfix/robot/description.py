"""Robot description files as vendors ship them (URDF, MJCF): meshes, extra joints, frames.

What :meth:`vfix.robot.Robot.from_urdf` / :meth:`~vfix.robot.Robot.from_mjcf` do on top of
Pinocchio's parsers, and what the plant (:meth:`vfix.sim.MujocoPlant.from_robot`) reads back so
that it builds exactly the same arm:

* **Mesh paths.** ``package://<pkg>/rest`` and relative ``filename`` attributes are resolved to
  files: ``<pkg>`` is looked up in ``package_dirs`` (each a directory that *contains* packages,
  or a package directory itself), then next to the description file and in each of its parent
  directories, then in ``ROS_PACKAGE_PATH``. Pinocchio's kinematic/dynamic model needs no
  meshes, so a missing mesh is reported when the plant is built (:meth:`Description.mesh_paths`),
  naming the file, the directories searched and the fix (``package_dirs=``).
* **Locked joints.** ``locked_joints`` (names, or a mapping name → position [rad or m]) are
  fixed at that position (default 0 clipped into the joint's limits) with Pinocchio's
  ``buildReducedModel``; by default every joint that does not move the TCP frame (gripper
  fingers, a second arm, ...) is locked as well (``lock_off_chain=True``). The plant removes
  the same joints at the same positions.
* **Frames.** A TCP frame that is not in the file raises :class:`~vfix.errors.InvalidRobotModel`
  listing the candidate TCP frames (the links at the end of a chain) and all frames;
  ``tcp_frame=None`` picks the only candidate, or raises listing them if there are several. A
  ``sensor_frame`` that is not in the file raises at load time, with the frames of the tool link
  and the documented default in the message: ``sensor_frame=<the tcp frame>`` puts the F/T
  sensor at the TCP.

This module knows nothing of control or simulation; it imports only Pinocchio and the standard
library.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import pinocchio as pin

from vfix.errors import InvalidRobotModel

__all__ = [
    "Description",
    "LoadedModel",
    "find_package",
    "load_model",
    "resolve_mesh",
    "tcp_candidates",
]

DescriptionKind = Literal["urdf", "mjcf"]
LockedJoints = Sequence[str] | Mapping[str, float] | None


@dataclass(frozen=True)
class Description:
    """Where a :class:`~vfix.robot.Robot` came from, precisely enough to rebuild the plant.

    Attributes:
        path: the description file (absolute).
        kind: ``"urdf"`` or ``"mjcf"``.
        package_dirs: the user's package directories (absolute), searched first.
        locked: the locked joints, ``((name, position), ...)`` in file order [rad or m].
        joint_names: the remaining (moving) joints, base to tool, as in the Robot.
    """

    path: Path
    kind: DescriptionKind
    package_dirs: tuple[Path, ...] = ()
    locked: tuple[tuple[str, float], ...] = ()
    joint_names: tuple[str, ...] = field(default=())

    def locked_positions(self) -> dict[str, float]:
        """``{joint name: position}`` of the locked joints [rad or m]."""
        return dict(self.locked)

    def mesh_paths(self, *, visual: bool = False) -> dict[str, Path]:
        """The ``<mesh filename=...>`` of a URDF's ``<collision>`` elements (and of its
        ``<visual>`` ones if ``visual``) resolved to files: ``{filename: absolute path}``;
        ``{}`` for MJCF, whose ``meshdir`` MuJoCo resolves itself.

        Raises:
            InvalidRobotModel: a mesh that cannot be found, naming it, the directories searched
                and the fix.
        """
        if self.kind != "urdf":
            return {}
        root = _parse_xml(self.path)
        out: dict[str, Path] = {}
        kinds = ("collision", "visual") if visual else ("collision",)
        for kind in kinds:
            for element in root.iter(kind):
                for mesh in element.iter("mesh"):
                    name = mesh.get("filename")
                    if name and name not in out:
                        out[name] = resolve_mesh(name, self.path, self.package_dirs)
        return out


class LoadedModel:
    """What :func:`load_model` returns: the (reduced) Pinocchio model and its provenance.

    Attributes:
        model: the Pinocchio model of the moving joints.
        description: :class:`Description` (for the plant).
        tcp_frame: the TCP frame name (the one picked when ``tcp_frame=None`` was asked).
    """

    def __init__(self, model: pin.Model, description: Description, tcp_frame: str) -> None:
        self.model = model
        self.description = description
        self.tcp_frame = tcp_frame


def _parse_xml(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InvalidRobotModel(
            f"{path}: not a readable XML file ({exc})", name="path", value=str(path)
        ) from exc


def _package_search_dirs(path: Path, package_dirs: Sequence[Path]) -> list[Path]:
    dirs = [Path(d) for d in package_dirs]
    here = path.resolve().parent
    dirs += [here, *here.parents]
    dirs += [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    return dirs


def find_package(name: str, path: Path, package_dirs: Sequence[Path] = ()) -> Path | None:
    """The directory of ROS package ``name`` for the description file ``path``.

    Searched in order: each of ``package_dirs`` (a directory named ``name``, or one containing
    ``name``), the directory of ``path`` and each of its parents (same rule), then the entries
    of ``ROS_PACKAGE_PATH``. Returns None if not found.
    """
    for d in _package_search_dirs(path, package_dirs):
        if d.name == name and d.is_dir():
            return d
        if (d / name).is_dir():
            return d / name
    return None


def resolve_mesh(filename: str, path: Path, package_dirs: Sequence[Path] = ()) -> Path:
    """A mesh ``filename`` of description file ``path`` as an absolute file path.

    ``package://pkg/rest`` → :func:`find_package` (pkg) / rest; ``file://...`` and absolute paths
    as they are; a relative path against the file's directory.

    Raises:
        InvalidRobotModel: the file does not exist (the message names the mesh, where it was
            looked for and how to fix it).
    """
    where = str(path)
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        pkg, _, sub = rest.partition("/")
        root = find_package(pkg, path, package_dirs)
        if root is None:
            given = [str(d) for d in package_dirs]
            raise InvalidRobotModel(
                f"{where}: mesh {filename!r}: package {pkg!r} not found; pass "
                f"package_dirs=['<directory containing {pkg}>'] (scenario: [robot] "
                f"package_dirs). Searched: package_dirs {given}, the file's directory and its "
                "parents, ROS_PACKAGE_PATH",
                name="package_dirs",
                value=filename,
            )
        candidate = root / sub
    elif filename.startswith("file://"):
        candidate = Path(filename[len("file://") :])
    else:
        candidate = Path(filename)
        if not candidate.is_absolute():
            candidate = path.resolve().parent / candidate
    if not candidate.is_file():
        raise InvalidRobotModel(
            f"{where}: mesh {filename!r} resolves to {str(candidate)!r}, which is not a file; "
            "fix the path in the file or pass package_dirs=[...] with the directory that "
            "contains the package",
            name="package_dirs",
            value=filename,
        )
    return candidate.resolve()


def _leaf_body_frames(model: pin.Model) -> list[str]:
    """Names of BODY frames that no other frame hangs on (the links at the end of a chain)."""
    parents = {int(f.parentFrame) for i, f in enumerate(model.frames) if i > 0}
    return [
        f.name
        for i, f in enumerate(model.frames)
        if f.type == pin.FrameType.BODY and i not in parents and f.parentJoint > 0
    ]


def tcp_candidates(model: pin.Model) -> list[str]:
    """Candidate TCP frames of a model: the links at the end of a moving chain, file order."""
    return _leaf_body_frames(model)


def _default_lock_position(model: pin.Model, jid: int) -> float:
    iq = model.joints[jid].idx_q
    lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
    return float(min(max(0.0, lo), hi))


def _frame_error(
    model: pin.Model, path: Path, what: str, name: str, hint: str
) -> InvalidRobotModel:
    frames = [f.name for f in model.frames][1:]
    return InvalidRobotModel(
        f"{path}: {what} {name!r} is not a frame of the model; {hint}; frames: {frames}",
        name=what,
        value=name,
    )


def load_model(
    path: str | Path,
    kind: DescriptionKind,
    *,
    tcp_frame: str | None,
    sensor_frame: str | None = None,
    package_dirs: Sequence[str | Path] | None = None,
    locked_joints: LockedJoints = None,
    lock_off_chain: bool = True,
) -> LoadedModel:
    """Parse a URDF or MJCF with Pinocchio, lock joints, check the TCP and sensor frames.

    Args:
        path: the description file.
        kind: ``"urdf"`` or ``"mjcf"``.
        tcp_frame: TCP frame (link, fixed joint or body name); None: the only candidate
            (:func:`tcp_candidates`).
        sensor_frame: F/T sensor frame or None; checked here (error at load, with the fix).
        package_dirs: directories searched first for ``package://`` mesh paths.
        locked_joints: joint names (locked at 0 clipped into their limits) or a mapping
            name → position [rad for revolute, m for prismatic joints].
        lock_off_chain: also lock every joint that does not move the TCP frame (at 0 clipped
            into its limits, unless given in ``locked_joints``).

    Returns:
        :class:`LoadedModel` (reduced model, :class:`Description`, TCP frame name).

    Raises:
        InvalidRobotModel: unparsable file, unknown frame or joint name, ambiguous TCP, a locked
            joint with more than one coordinate, or a lock position outside the joint limits.
    """
    path = Path(path)
    label = kind.upper()
    if not path.is_file():
        raise InvalidRobotModel(
            f"{label} file {str(path)!r} does not exist", name="path", value=str(path)
        )
    build = pin.buildModelFromUrdf if kind == "urdf" else pin.buildModelFromMJCF
    try:
        full = build(str(path))
    except (RuntimeError, ValueError) as exc:
        raise InvalidRobotModel(
            f"{path}: Pinocchio cannot parse this {label}: {exc}", name="path", value=str(path)
        ) from exc
    dirs = tuple(Path(d).expanduser().resolve() for d in (package_dirs or ()))

    # the TCP frame
    candidates = tcp_candidates(full)
    if tcp_frame is None:
        if len(candidates) != 1:
            raise InvalidRobotModel(
                f"{path}: tcp_frame not given and {len(candidates)} candidate TCP frames (links "
                f"at the end of a chain): {candidates}; pass tcp_frame='<one of them>' (or any "
                "other frame of the model)",
                name="tcp_frame",
                value=candidates,
            )
        tcp_frame = candidates[0]
    if not full.existFrame(tcp_frame):
        raise _frame_error(
            full,
            path,
            "tcp_frame",
            tcp_frame,
            f"candidate TCP frames (links at the end of a chain): {candidates}; pass "
            "tcp_frame='<one of them>'",
        )
    tcp_joint = int(full.frames[full.getFrameId(tcp_frame)].parentJoint)
    if sensor_frame is not None and not full.existFrame(sensor_frame):
        tool = [f.name for f in full.frames if int(f.parentJoint) == tcp_joint]
        raise _frame_error(
            full,
            path,
            "sensor_frame",
            sensor_frame,
            f"frames on the tool link: {tool}; pass the frame of the F/T sensor's measurement "
            f"face, or sensor_frame={tcp_frame!r} (the TCP) to measure at the TCP",
        )

    # the locked joints
    joint_names = [full.names[i] for i in range(1, full.njoints)]
    if locked_joints is None:
        requested: dict[str, float | None] = {}
    elif isinstance(locked_joints, Mapping):
        requested = {str(k): float(v) for k, v in locked_joints.items()}
    elif isinstance(locked_joints, str):
        requested = {locked_joints: None}
    else:
        requested = {str(k): None for k in locked_joints}
    for name in requested:
        if name not in joint_names:
            raise InvalidRobotModel(
                f"{path}: locked_joints names {name!r}, which is not a joint of the model; "
                f"joints: {joint_names}",
                name="locked_joints",
                value=name,
            )
    support = set(full.supports[tcp_joint]) if tcp_joint > 0 else set()
    lock: dict[int, float] = {}
    for jid in range(1, full.njoints):
        name = full.names[jid]
        if name in requested or (lock_off_chain and jid not in support):
            value = requested.get(name)
            lock[jid] = _default_lock_position(full, jid) if value is None else value
    if tcp_joint in lock:
        raise InvalidRobotModel(
            f"{path}: locked_joints contains {full.names[tcp_joint]!r}, the joint that carries "
            f"the TCP frame {tcp_frame!r}; lock only joints beyond the TCP (fingers) or choose "
            "another tcp_frame",
            name="locked_joints",
            value=full.names[tcp_joint],
        )
    model = full
    locked: list[tuple[str, float]] = []
    if lock:
        q_ref = pin.neutral(full)
        for jid, value in lock.items():
            joint = full.joints[jid]
            name = full.names[jid]
            if joint.nq != 1:
                raise InvalidRobotModel(
                    f"{path}: locked joint {name!r} is {joint.shortname()} with {joint.nq} "
                    "coordinates; only 1-coordinate joints (revolute, prismatic) can be locked "
                    "at a position",
                    name="locked_joints",
                    value=name,
                )
            iq = joint.idx_q
            lo, hi = float(full.lowerPositionLimit[iq]), float(full.upperPositionLimit[iq])
            if not (math.isfinite(value) and lo - 1e-12 <= value <= hi + 1e-12):
                raise InvalidRobotModel(
                    f"{path}: locked_joints[{name!r}] = {value!r} is outside the joint's limits "
                    f"[{lo}, {hi}]; give a position inside them",
                    name="locked_joints",
                    value=value,
                )
            q_ref[iq] = value
            locked.append((name, float(value)))
        model = pin.buildReducedModel(full, sorted(lock), np.asarray(q_ref))
    description = Description(
        path=path.resolve(),
        kind=kind,
        package_dirs=dirs,
        locked=tuple(locked),
        joint_names=tuple(model.names[i] for i in range(1, model.njoints)),
    )
    return LoadedModel(model, description, tcp_frame)
