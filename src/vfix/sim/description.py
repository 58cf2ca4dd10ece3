"""The MuJoCo model of a :class:`vfix.robot.Robot`: the plant that always matches the robot.

:func:`build_spec` turns the robot's description (:class:`vfix.robot.description.Description`:
the file, its package directories, the locked joints) into a ``mujoco.MjSpec`` for
:meth:`vfix.sim.MujocoPlant.from_robot`:

* URDF: through MuJoCo's own URDF compiler, with the ``<mujoco><compiler .../></mujoco>``
  options vfix needs added here (the user's own ``<mujoco>`` element is replaced):
  ``strippath="false"`` with every collision mesh path resolved to an absolute file
  (``package://``, relative), ``discardvisual="true"`` and the ``<visual>`` elements removed
  (the plant does not render; their formats, e.g. COLLADA, need not be readable),
  ``fusestatic="false"`` (fixed links such as the TCP and sensor stay bodies),
  ``inertiafromgeom="false"``, ``balanceinertia="false"``, ``boundmass="0"``,
  ``boundinertia="0"`` (MuJoCo takes the file's inertias as Pinocchio does). Collision meshes in
  a format MuJoCo cannot read (anything but binary STL, OBJ, MSH; e.g. COLLADA or ASCII STL)
  are dropped with a note in the report (they matter only with ``self_collision=True``).
* MJCF: the file as it is, ``fusestatic`` off.
* If MuJoCo refuses an inertia (``A + B >= C``: the triangle inequality of the principal
  moments, which a vendor's rounded numbers can break), the model is compiled again with
  ``balanceinertia`` and the resulting difference to the robot's model, max |D_mj(q) −
  D_pin(q)| over a few q, is in the warning and in :attr:`BuildReport.mass_matrix_difference`.
* Locked joints are removed at the robot's lock positions: the child body is turned (or
  shifted) by the joint's motion and welded to its parent.
* The TCP and sensor frames are added as sites at the robot's frame placements (read from the
  Pinocchio model, so any frame type works). Without a sensor frame on the robot the plant's
  sensor site is the TCP (documented default: the sensor at the TCP).
* Self-collision: off by default (every geom gets ``contype = conaffinity = 0``; the plant
  holds only the robot, so nothing is left to collide); ``self_collision=True`` keeps the
  file's collision geoms (MuJoCo then filters parent–child pairs except with the world body).

:func:`agreement` measures the result against the robot: forward kinematics of the TCP and
sensor (max error over a few q; required below 1e-9 m / rad) and D(q).
"""

from __future__ import annotations

import logging
import math
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from vfix.errors import InvalidRobotModel

__all__ = [
    "FK_TOLERANCE",
    "MASS_MATRIX_TOLERANCE",
    "BuildReport",
    "ModelDifferenceWarning",
    "SelfCollisionWarning",
    "agreement",
    "build_spec",
    "contact_report",
    "sample_configurations",
]

_log = logging.getLogger(__name__)

FK_TOLERANCE = 1e-9
"""Largest TCP/sensor pose difference [m, and rad as the largest entry of R_mj − R_pin]
between plant and robot accepted by :meth:`vfix.sim.MujocoPlant.from_robot`."""

MASS_MATRIX_TOLERANCE = 1e-8
"""Largest |D_mj(q) − D_pin(q)| [kg m²] reported as agreement; above it (only after
``balanceinertia`` or with a description MuJoCo reads differently) a
:class:`ModelDifferenceWarning` names the number."""

_MESH_FORMATS = (".stl", ".obj", ".msh")
_COMPILER = {
    "angle": "radian",
    "strippath": "false",
    "discardvisual": "true",
    "fusestatic": "false",
    "inertiafromgeom": "false",
    "balanceinertia": "false",
    "boundmass": "0",
    "boundinertia": "0",
}


class ModelDifferenceWarning(UserWarning):
    """The plant's model differs from the robot's (e.g. after MuJoCo's ``balanceinertia``)."""


class SelfCollisionWarning(UserWarning):
    """A plant with ``self_collision=True`` starts in a posture where links touch."""


def contact_report(model: mujoco.MjModel, data: mujoco.MjData) -> list[str]:
    """The active contacts of ``data`` by body pair, ``"body1 - body2: k contacts, max
    penetration x mm"``, in the order MuJoCo found them."""
    pairs: dict[tuple[str, str], list[float]] = {}
    for i in range(int(data.ncon)):
        c = data.contact[i]
        b1 = model.body(int(model.geom_bodyid[c.geom1])).name
        b2 = model.body(int(model.geom_bodyid[c.geom2])).name
        pairs.setdefault((b1, b2), []).append(max(0.0, -float(c.dist)))
    return [
        f"{b1} - {b2}: {len(d)} contact{'s' if len(d) > 1 else ''}, max penetration "
        f"{max(d) * 1e3:.2f} mm"
        for (b1, b2), d in pairs.items()
    ]


def warn_start_contacts(contacts: list[str], q0: np.ndarray, where: str) -> None:
    """Warn (:class:`SelfCollisionWarning`, and log) that the start posture is in collision."""
    message = (
        f"{where}: the start posture q0 = {np.round(q0, 4).tolist()} rad is in self-collision, "
        f"{contacts}; the contacts hold the touching links (joints "
        "stop, a fixture sags). Choose another q0, or build the plant with "
        "self_collision=False (the default)"
    )
    _log.warning("%s", message)
    warnings.warn(message, SelfCollisionWarning, stacklevel=3)


@dataclass
class BuildReport:
    """What :func:`build_spec` changed or measured.

    Attributes:
        balanced_inertia: MuJoCo refused an inertia and ``balanceinertia`` was switched on.
        refused: MuJoCo's message for the refused inertia ('' if none).
        mass_matrix_difference: max |D_mj(q) − D_pin(q)| [kg m²] over :func:`sample_configurations`.
        fk_difference: max TCP/sensor pose difference over the same q [m; rotation-matrix entry].
        dropped_meshes: collision meshes MuJoCo cannot read (binary STL, OBJ, MSH only), dropped.
        locked: locked joints removed, ``{name: position}``.
        tcp_site, sensor_site: site names of the TCP and sensor in the MuJoCo model.
        self_collision: collision geoms kept.
    """

    balanced_inertia: bool = False
    refused: str = ""
    mass_matrix_difference: float = 0.0
    fk_difference: float = 0.0
    dropped_meshes: list[str] = field(default_factory=list)
    locked: dict[str, float] = field(default_factory=dict)
    tcp_site: str = ""
    sensor_site: str = ""
    self_collision: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly copy (a difference not compared, NaN, is None)."""
        out = dict(self.__dict__)
        for key in ("mass_matrix_difference", "fk_difference"):
            if not math.isfinite(out[key]):
                out[key] = None
        return out


def _description(robot: Any) -> Any:
    from vfix.robot.description import Description

    desc = getattr(robot, "description", None)
    if desc is not None:
        return desc
    path = Path(robot.description_path).resolve()
    kind = "mjcf" if path.suffix.lower() == ".xml" else "urdf"
    return Description(path=path, kind=kind, joint_names=tuple(robot.joint_names))


def _mujoco_reads(path: Path) -> bool:
    """MuJoCo can read this mesh file: STL (binary only), OBJ or MSH."""
    suffix = path.suffix.lower()
    if suffix not in _MESH_FORMATS:
        return False
    if suffix != ".stl":
        return True
    size = path.stat().st_size
    with path.open("rb") as f:
        head = f.read(84)
    # binary STL: an 80-byte header, a face count, 50 bytes per face (ASCII STL: "solid ...")
    return len(head) == 84 and size == 84 + 50 * int.from_bytes(head[80:84], "little")


def _urdf_xml(desc: Any, report: BuildReport) -> str:
    """The URDF text MuJoCo compiles: meshes resolved, visuals removed, compiler options set."""
    root = ET.parse(desc.path).getroot()
    meshes = desc.mesh_paths()  # raises with the fix for a missing mesh
    for parent in list(root.iter()):
        for child in list(parent):
            if child.tag == "visual" or (parent is root and child.tag == "mujoco"):
                parent.remove(child)
    for link in root.findall("link"):
        for col in list(link.findall("collision")):
            for mesh in col.iter("mesh"):
                path = meshes[mesh.get("filename", "")]
                if not _mujoco_reads(path):
                    if mesh.get("filename") not in report.dropped_meshes:
                        report.dropped_meshes.append(str(mesh.get("filename")))
                    link.remove(col)
                    break
                mesh.set("filename", str(path))
    element = ET.SubElement(root, "mujoco")
    ET.SubElement(element, "compiler", _COMPILER)
    return ET.tostring(root, encoding="unicode")


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    return out


def _lock_joints(spec: Any, locked: dict[str, float], where: str) -> None:
    """Weld each locked joint's body to its parent at the lock position (joint removed, and
    with it a joint equality that names it, e.g. the URDF ``<mimic>`` of a second finger)."""
    for eq in list(spec.equalities):
        if eq.type == mujoco.mjtEq.mjEQ_JOINT and (eq.name1 in locked or eq.name2 in locked):
            spec.delete(eq)
    for name, value in locked.items():
        joint = spec.joint(name)
        if joint is None:
            raise InvalidRobotModel(
                f"{where}: locked joint {name!r} of the robot is not a joint of the MuJoCo model",
                name="locked_joints",
                value=name,
            )
        body = joint.parent
        if body.alt.type != mujoco.mjtOrientation.mjORIENTATION_QUAT:
            spec.resolve_orientation(body)  # pragma: no cover - URDF bodies carry quaternions
        quat = np.asarray(body.quat, dtype=np.float64)
        quat = quat / np.linalg.norm(quat)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, quat)
        R = R.reshape(3, 3)
        axis = np.asarray(joint.axis, dtype=np.float64)
        axis = axis / np.linalg.norm(axis)
        p = np.asarray(joint.pos, dtype=np.float64)
        value = value - float(joint.ref)
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            qj = np.zeros(4)
            mujoco.mju_axisAngle2Quat(qj, axis, value)
            Rj = np.zeros(9)
            mujoco.mju_quat2Mat(Rj, qj)
            body.pos = np.asarray(body.pos, dtype=np.float64) + R @ (p - Rj.reshape(3, 3) @ p)
            body.quat = _quat_mul(quat, qj)
        elif joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
            body.pos = np.asarray(body.pos, dtype=np.float64) + R @ (axis * value)
        else:
            raise InvalidRobotModel(
                f"{where}: locked joint {name!r} is not a hinge or slide joint in MuJoCo",
                name="locked_joints",
                value=name,
            )
        spec.delete(joint)


def _compile(spec: Any, where: str, report: BuildReport) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        message = str(exc)
        if "A + B >= C" in message and not spec.compiler.balanceinertia:
            report.balanced_inertia = True
            report.refused = " ".join(message.split()).split(" The visual elements")[0]
            spec.compiler.balanceinertia = True
            return _compile(spec, where, report)
        hint = ""
        if "mass and inertia of moving bodies" in message:
            hint = (
                "; give every moving link an <inertial> with mass > 0 (a link of a gripper you "
                "do not simulate: lock its joint with locked_joints=[...])"
            )
        raise InvalidRobotModel(
            f"MuJoCo cannot compile {where}: {' '.join(message.split())}{hint}",
            name="description",
            value=where,
        ) from exc


def sample_configurations(robot: Any, count: int = 5, seed: int = 0) -> np.ndarray:
    """``q_home`` and ``count − 1`` random postures inside the limits (±π where unlimited),
    (count, n) [rad]: the postures at which plant and robot are compared."""
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -math.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, math.pi)
    rng = np.random.default_rng(seed)
    qs = [np.asarray(robot.q_home, dtype=np.float64)]
    qs += [lo + (hi - lo) * rng.uniform(0.05, 0.95, lo.size) for _ in range(count - 1)]
    return np.array(qs)


def _qpos_index(model: mujoco.MjModel, robot: Any) -> np.ndarray:
    idx = []
    for name in robot.joint_names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise InvalidRobotModel(
                f"{robot.description_path}: joint {name!r} of the robot is not a joint of the "
                f"MuJoCo model (joints: {[model.joint(i).name for i in range(model.njnt)]})",
                name="joint_names",
                value=name,
            )
        idx.append(int(model.jnt_qposadr[jid]))
    return np.array(idx)


def _frame_body(model: mujoco.MjModel, robot: Any, frame: str) -> int:
    """MuJoCo body that carries the robot frame ``frame`` (the body of its parent joint)."""
    pm = robot.model
    joint = int(pm.frames[pm.getFrameId(frame)].parentJoint)
    if joint == 0:
        return 0
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, pm.names[joint])
    return int(model.jnt_bodyid[jid])


def _add_sites(spec: Any, model: mujoco.MjModel, robot: Any, report: BuildReport) -> None:
    """The TCP (and sensor) frames as sites, placed from the robot's frame poses at q_home."""
    data = mujoco.MjData(model)
    q = np.asarray(robot.q_home, dtype=np.float64)
    data.qpos[_qpos_index(model, robot)] = q
    mujoco.mj_kinematics(model, data)
    taken = {s.name for s in spec.sites}
    frames = [("tcp", robot.tcp_frame)]
    if robot.sensor_frame is not None:
        frames.append(("sensor", robot.sensor_frame))
    for role, frame in frames:
        b = _frame_body(model, robot, frame)
        p_f, R_f = robot.fk(q, frame)
        R_b = data.xmat[b].reshape(3, 3)
        pos = R_b.T @ (p_f - data.xpos[b])
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (R_b.T @ R_f).ravel())
        name = frame if frame not in taken else f"vfix_{frame}"
        taken.add(name)
        body = spec.worldbody if b == 0 else spec.body(model.body(b).name)
        body.add_site(name=name, pos=pos, quat=quat)
        setattr(report, f"{role}_site", name)
    if robot.sensor_frame is None:
        report.sensor_site = report.tcp_site


def build_spec(robot: Any, *, self_collision: bool = False) -> tuple[Any, BuildReport]:
    """A ``mujoco.MjSpec`` of the robot's arm (module docstring) and what was done to it.

    Args:
        robot: a :class:`vfix.robot.Robot` (its ``description``, ``joint_names``, frames).
        self_collision: keep the collision geoms (default off: ``contype = conaffinity = 0``).

    Returns:
        ``(spec, report)``; the spec compiles (inertias balanced if MuJoCo required it) and has
        sites ``report.tcp_site`` and ``report.sensor_site``; ``report`` carries the measured
        :func:`agreement` (TCP/sensor pose and D(q) differences).

    Raises:
        InvalidRobotModel: a mesh that cannot be found (with the fix), a file MuJoCo cannot
            compile, joints that differ from the robot's, TCP/sensor poses that differ by more
            than :data:`FK_TOLERANCE`.
    """
    desc = _description(robot)
    where = str(desc.path)
    report = BuildReport(locked=desc.locked_positions(), self_collision=bool(self_collision))
    text = _urdf_xml(desc, report) if desc.kind == "urdf" else ""
    try:
        if desc.kind == "urdf":
            spec = mujoco.MjSpec.from_string(text)
        else:
            spec = mujoco.MjSpec.from_file(where)
            spec.compiler.fusestatic = False
    except ValueError as exc:
        raise InvalidRobotModel(
            f"MuJoCo cannot load {where}: {' '.join(str(exc).split())}",
            name="description",
            value=where,
        ) from exc
    # the URDF's visuals are gone already; keep the collision geoms whose contacts are off
    spec.compiler.discardvisual = False
    _lock_joints(spec, report.locked, where)
    if not self_collision:
        for geom in spec.geoms:
            geom.contype = 0
            geom.conaffinity = 0
    model = _compile(spec, where, report)
    names = [model.joint(i).name for i in range(model.njnt)]
    if names != list(robot.joint_names):
        raise InvalidRobotModel(
            f"{where}: the MuJoCo model's joints {names} differ from the robot's "
            f"{list(robot.joint_names)} (locked: {sorted(report.locked)})",
            name="joint_names",
            value=names,
        )
    _add_sites(spec, model, robot, report)
    fk_err, _ = agreement(_compile(spec, where, report), robot, report)
    if fk_err > FK_TOLERANCE:
        raise InvalidRobotModel(
            f"{where}: the MuJoCo model's TCP/sensor poses differ from the robot's by "
            f"{fk_err:.3g} (> {FK_TOLERANCE:g}) at the postures of sample_configurations(); "
            "Pinocchio and MuJoCo read the file differently (joint ref/pos offsets?)",
            name="description",
            value=where,
        )
    if report.dropped_meshes:
        _log.info("%s: collision meshes MuJoCo cannot read, dropped: %s", where,
                  report.dropped_meshes)  # fmt: skip
    return spec, report


def agreement(
    model: mujoco.MjModel, robot: Any, report: BuildReport, qs: np.ndarray | None = None
) -> tuple[float, float]:
    """Max TCP/sensor pose error and max |D_mj − D_pin| of a compiled plant model vs the robot.

    Args:
        model: the compiled MuJoCo model (with the sites of ``report``).
        robot: the :class:`vfix.robot.Robot`.
        report: :func:`build_spec`'s report (site names); its ``fk_difference`` and
            ``mass_matrix_difference`` are set.
        qs: postures (k, n) [rad]; default :func:`sample_configurations`.

    Returns:
        ``(fk_difference [m or rotation entry], mass_matrix_difference [kg m²])``; the latter
        is NaN for a robot with a payload from ``Robot.with_payload`` (not in the file). The
        plant's own armature and payload options are not part of the robot and must be zero
        for the D(q) comparison to mean anything.
    """
    qs = sample_configurations(robot) if qs is None else np.asarray(qs, dtype=np.float64)
    data = mujoco.MjData(model)
    idx = _qpos_index(model, robot)
    dof = np.array([int(model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)])
                    for n in robot.joint_names])  # fmt: skip
    fk_err = 0.0
    d_err = 0.0
    sites = [(report.tcp_site, robot.tcp_frame)]
    if robot.sensor_frame is not None:
        sites.append((report.sensor_site, robot.sensor_frame))
    D = np.zeros((model.nv, model.nv))
    # a payload added with Robot.with_payload is in the robot's model only (model mismatch on
    # purpose): D(q) is not compared then (NaN)
    compare_d = not getattr(robot, "payload_mass", 0.0)
    if not compare_d:
        d_err = math.nan
    for q in qs:
        data.qpos[idx] = q
        mujoco.mj_forward(model, data)
        for site, frame in sites:
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
            p, R = robot.fk(q, frame)
            fk_err = max(
                fk_err,
                float(np.max(np.abs(data.site_xpos[sid] - p))),
                float(np.max(np.abs(data.site_xmat[sid].reshape(3, 3) - R))),
            )
        if compare_d:
            mujoco.mj_fullM(model, data, D)
            D_mj = D[np.ix_(dof, dof)]
            d_err = max(d_err, float(np.max(np.abs(D_mj - robot.mass_matrix(q)))))
    report.fk_difference = fk_err
    report.mass_matrix_difference = d_err
    return fk_err, d_err


def warn_difference(report: BuildReport, where: str) -> None:
    """Warn (:class:`ModelDifferenceWarning`, and log) when D(q) of plant and robot differ."""
    small = not report.mass_matrix_difference > MASS_MATRIX_TOLERANCE  # NaN: not compared
    if small and not report.balanced_inertia:
        return
    why = (
        f"MuJoCo refused an inertia ({report.refused!r}) and balanceinertia was switched on"
        if report.balanced_inertia
        else "MuJoCo reads the description differently"
    )
    message = (
        f"{where}: {why}: the plant's D(q) differs from the robot's by up to "
        f"{report.mass_matrix_difference:.3g} kg m² (max |D_mj(q) - D_pin(q)| over "
        "5 postures, q_home and 4 random); the controller's "
        "model is then not exact. Fix the link inertias in the file (principal moments must "
        "satisfy A + B >= C) to remove the difference"
    )
    _log.warning("%s", message)
    warnings.warn(message, ModelDifferenceWarning, stacklevel=3)
