"""Description files as vendors ship them (issue 13 item 3): Robot.from_urdf, from_robot.

Small description files are written into tmp_path: a 6-joint arm whose collision meshes (binary
STL boxes) are referenced through ``package://mypkg/meshes/...`` and through relative paths, the
same arm with two finger joints, with an inertia MuJoCo refuses (xArm-like), without a sensor
frame and with a start posture in self-collision. Each failure asserts its message (the value
and the fix); each success asserts that robot and plant agree (TCP and sensor poses to 1e-9,
D(q) to 1e-8) and that the plant steps as the robot's model predicts. The vendor files of
pybullet_data (optional extra ``robots``: xArm6, Franka Panda with locked fingers, KUKA iiwa) run if
pybullet is installed.
"""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

from vfix.errors import InvalidRobotModel, ScenarioError
from vfix.robot import Robot
from vfix.robot.description import find_package, resolve_mesh
from vfix.scenarios.factories import build_plant, build_robot
from vfix.scenarios.reader import Table
from vfix.sim import MujocoPlant, PlantConfig
from vfix.sim.description import (
    ModelDifferenceWarning,
    SelfCollisionWarning,
    sample_configurations,
)

FK_TOL = 1e-9
D_TOL = 1e-8

# joint axes and origins of a UR-like arm (shoulder, elbow, three wrist joints) [m]
_JOINTS = [
    ("0 0 1", "0 0 0.15"),
    ("0 1 0", "0 0.12 0.05"),
    ("0 1 0", "0 -0.1 0.4"),
    ("0 1 0", "0 0 0.38"),
    ("0 0 1", "0 0.09 0.02"),
    ("0 1 0", "0 0 0.09"),
]
_GOOD_INERTIA = "0.011 0.013 0.009"
_BAD_INERTIA = "0.001 0.001 0.01"  # A + B < C: MuJoCo refuses it


def write_box_stl(path: Path, half: tuple[float, float, float], centre=(0.0, 0.0, 0.0)) -> None:
    """A closed box as a binary STL (12 triangles, outward normals) [m]."""
    c = np.asarray(centre, dtype=float)
    h = np.asarray(half, dtype=float)
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * h + c
    faces = [
        (0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
        (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3),
    ]  # fmt: skip
    out = bytearray(b"vfix test box".ljust(80, b" "))
    out += struct.pack("<I", len(faces))
    for a, b, d in faces:
        n = np.cross(v[b] - v[a], v[d] - v[a])
        n /= np.linalg.norm(n)
        if np.dot(n, (v[a] + v[b] + v[d]) / 3 - c) < 0:
            b, d = d, b
            n = -n
        out += struct.pack("<12fH", *n, *v[a], *v[b], *v[d], 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(bytes(out))


def _link(name: str, mesh: str | None, inertia: str = _GOOD_INERTIA, mass: float = 2.0) -> str:
    ixx, iyy, izz = inertia.split()
    ixy = 0.05 * min(float(ixx), float(iyy))  # small: the principal moments stay valid
    collision = (
        f'<collision><origin xyz="0 0 0.05"/><geometry><mesh filename="{mesh}"/></geometry>'
        "</collision>"
        if mesh
        else ""
    )
    visual = (
        '<visual><geometry><mesh filename="package://mypkg/meshes/visual/fancy.dae"/>'
        "</geometry></visual>"
    )
    return (
        f'<link name="{name}"><inertial><origin xyz="0.01 0.0 0.05" rpy="0.1 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="{ixy:.3g}" '
        f'ixz="0" iyz="0"/></inertial>{visual}{collision}</link>'
    )


def arm_urdf(
    *,
    fingers: bool = False,
    sensor: bool = True,
    bad_inertia: bool = False,
    base_mesh: str = "package://mypkg/meshes/base.stl",
) -> str:
    """A 6-joint URDF: base_link, link1..link6, ft_sensor and tcp fixed links, optional fingers.

    Link meshes alternate between ``package://mypkg/meshes/link.stl`` and the relative path
    ``../meshes/link.stl`` (the file lives in ``mypkg/urdf/``).
    """
    parts = ['<robot name="testarm">', '<link name="world"/>']
    parts.append(
        '<joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/>'
        '<origin xyz="0 0 0"/></joint>'
    )
    parts.append(_link("base_link", base_mesh, mass=4.0))
    parent = "base_link"
    for i, (axis, xyz) in enumerate(_JOINTS, start=1):
        mesh = "package://mypkg/meshes/link.stl" if i % 2 else "../meshes/link.stl"
        inertia = _BAD_INERTIA if bad_inertia and i == 2 else _GOOD_INERTIA
        parts.append(_link(f"link{i}", mesh, inertia, mass=3.0 - 0.4 * i))
        parts.append(
            f'<joint name="joint{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link{i}"/><origin xyz="{xyz}" rpy="0 0 {0.1 * i}"/>'
            f'<axis xyz="{axis}"/><limit lower="-3" upper="3" effort="100" velocity="3"/>'
            "</joint>"
        )
        parent = f"link{i}"
    if sensor:
        parts.append(_link("ft_sensor", None, "0.0003 0.0003 0.0004", mass=0.3))
        parts.append(
            '<joint name="sensor_joint" type="fixed"><parent link="link6"/>'
            '<child link="ft_sensor"/><origin xyz="0 0 0.04" rpy="0 0 0.3"/></joint>'
        )
    tool_parent = "ft_sensor" if sensor else "link6"
    parts.append(_link("tcp", None, "0.0006 0.0006 0.0003", mass=0.5))
    parts.append(
        f'<joint name="tcp_joint" type="fixed"><parent link="{tool_parent}"/>'
        '<child link="tcp"/><origin xyz="0.01 0 0.12" rpy="0.2 0 0"/></joint>'
    )
    if fingers:
        for side, y in (("left", 1), ("right", -1)):
            parts.append(_link(f"finger_{side}", None, "0.0002 0.0002 0.0001", mass=0.2))
            parts.append(
                f'<joint name="finger_{side}_joint" type="prismatic"><parent link="link6"/>'
                f'<child link="finger_{side}"/><origin xyz="0 {0.02 * y} 0.06"/>'
                f'<axis xyz="0 {y} 0"/><limit lower="0" upper="0.04" effort="20" '
                'velocity="0.2"/></joint>'
            )
    parts.append("</robot>")
    return "\n".join(parts)


@pytest.fixture
def pkg(tmp_path: Path) -> Path:
    """``tmp/ws/mypkg`` with ``meshes/link.stl``, ``meshes/base.stl``; URDFs go in ``urdf/``."""
    root = tmp_path / "ws" / "mypkg"
    write_box_stl(root / "meshes" / "link.stl", (0.03, 0.03, 0.05))
    write_box_stl(root / "meshes" / "base.stl", (0.08, 0.08, 0.05))
    (root / "urdf").mkdir(parents=True)
    return root


def _write(pkg: Path, name: str, text: str) -> Path:
    path = pkg / "urdf" / name
    path.write_text(text)
    return path


def assert_agree(robot: Robot, plant: MujocoPlant) -> None:
    """TCP and sensor poses to 1e-9, D(q) to 1e-8, at five postures; joint order equal."""
    assert plant.joint_names == list(robot.joint_names)
    for q in sample_configurations(robot, 5, seed=3):
        plant.reset(q)
        p, R = plant.tcp_pose()
        p_r, R_r = robot.fk(q)
        assert np.max(np.abs(p - p_r)) < FK_TOL
        assert np.max(np.abs(R - R_r)) < FK_TOL
        ps, Rs = plant.sensor_pose()
        ps_r, Rs_r = robot.fk(q, robot.sensor_frame or robot.tcp_frame)
        assert np.max(np.abs(ps - ps_r)) < FK_TOL
        assert np.max(np.abs(Rs - Rs_r)) < FK_TOL
        assert np.max(np.abs(plant.mass_matrix() - robot.mass_matrix(q))) < D_TOL


def assert_steps_as_modelled(robot: Robot, plant: MujocoPlant) -> None:
    """Under τ = g(q) of the robot's model the plant holds still; under τ = 0 it falls."""
    q0 = np.asarray(robot.q_home) + 0.3
    plant.reset(q0)
    for _ in range(50):
        plant.step(robot.gravity(plant.q), np.zeros(6))
    assert np.max(np.abs(plant.q - q0)) < 1e-6
    plant.reset(q0)
    for _ in range(50):
        plant.step(np.zeros(robot.nq), np.zeros(6))
    assert np.max(np.abs(plant.q - q0)) > 1e-4


# ---------------------------------------------------------------------------- mesh paths
def test_package_and_relative_mesh_paths_are_resolved(pkg):
    path = _write(pkg, "arm.urdf", arm_urdf())
    robot = Robot.from_urdf(path, tcp_frame="tcp", sensor_frame="ft_sensor")
    meshes = robot.description.mesh_paths()
    assert meshes["package://mypkg/meshes/link.stl"] == (pkg / "meshes" / "link.stl").resolve()
    assert meshes["../meshes/link.stl"] == (pkg / "meshes" / "link.stl").resolve()
    assert find_package("mypkg", path) == pkg.resolve()
    # the COLLADA visual is not needed: visuals are dropped for the plant
    assert "package://mypkg/meshes/visual/fancy.dae" not in meshes
    plant = MujocoPlant.from_robot(robot, PlantConfig())
    assert plant.build_report.tcp_site == "tcp"
    assert plant.model.nmesh == 2  # base.stl and link.stl
    assert plant.build_report.mass_matrix_difference < D_TOL
    assert plant.build_report.fk_difference < FK_TOL
    assert_agree(robot, plant)
    assert_steps_as_modelled(robot, plant)
    # a payload in the controller's model only (Robot.with_payload) is no plant difference
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        heavy = MujocoPlant.from_robot(robot.with_payload(1.0))
    assert np.isnan(heavy.build_report.mass_matrix_difference)
    info = heavy.info()["build"]  # what a run's log records
    assert info["mass_matrix_difference"] is None and info["tcp_site"] == "tcp"


def test_package_dirs_find_a_package_elsewhere(tmp_path, pkg):
    other = tmp_path / "vendor" / "share" / "otherpkg"
    write_box_stl(other / "meshes" / "base.stl", (0.08, 0.08, 0.05))
    text = arm_urdf(base_mesh="package://otherpkg/meshes/base.stl")
    path = _write(pkg, "arm_other.urdf", text)
    robot = Robot.from_urdf(path, tcp_frame="tcp", sensor_frame="ft_sensor")
    # without package_dirs: the plant names the package, where it looked and the fix
    with pytest.raises(InvalidRobotModel, match=r"package 'otherpkg' not found.*package_dirs="):
        MujocoPlant.from_robot(robot)
    robot = Robot.from_urdf(
        path, tcp_frame="tcp", sensor_frame="ft_sensor", package_dirs=[tmp_path / "vendor/share"]
    )
    assert (
        resolve_mesh("package://otherpkg/meshes/base.stl", path, robot.description.package_dirs)
        == (other / "meshes" / "base.stl").resolve()
    )
    assert_agree(robot, MujocoPlant.from_robot(robot))


def test_collision_meshes_mujoco_cannot_read_are_dropped_and_listed(pkg):
    ascii_stl = pkg / "meshes" / "ascii.stl"
    ascii_stl.write_text(
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
        "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n"
    )
    (pkg / "meshes" / "base.dae").write_text("<COLLADA/>")
    text = arm_urdf(base_mesh="../meshes/base.dae").replace(
        "package://mypkg/meshes/link.stl", "package://mypkg/meshes/ascii.stl"
    )
    robot = Robot.from_urdf(_write(pkg, "arm_formats.urdf", text), tcp_frame="tcp")
    plant = MujocoPlant.from_robot(robot, self_collision=True)
    assert plant.build_report.dropped_meshes == [
        "../meshes/base.dae",
        "package://mypkg/meshes/ascii.stl",
    ]
    assert_agree(robot, plant)  # the dynamics come from <inertial>, not from the geoms


def test_a_missing_mesh_file_names_the_file_and_the_fix(pkg):
    path = _write(pkg, "arm_nomesh.urdf", arm_urdf(base_mesh="package://mypkg/meshes/gone.stl"))
    robot = Robot.from_urdf(path, tcp_frame="tcp")  # the Pinocchio model needs no meshes
    with pytest.raises(InvalidRobotModel, match=r"gone\.stl.*not a file.*package_dirs"):
        MujocoPlant.from_robot(robot)


# ---------------------------------------------------------------------------- joints, frames
def test_finger_joints_are_locked_in_robot_and_plant(pkg):
    path = _write(pkg, "arm_fingers.urdf", arm_urdf(fingers=True))
    robot = Robot.from_urdf(path, tcp_frame="tcp", sensor_frame="ft_sensor")
    assert robot.joint_names == tuple(f"joint{i}" for i in range(1, 7))
    assert robot.description.locked_positions() == {
        "finger_left_joint": 0.0,
        "finger_right_joint": 0.0,
    }
    plant = MujocoPlant.from_robot(robot)
    assert plant.nq == 6
    assert_agree(robot, plant)
    # open fingers (a lock position): the finger masses move, D(q) of both moves with them
    opened = Robot.from_urdf(
        path,
        tcp_frame="tcp",
        sensor_frame="ft_sensor",
        locked_joints={"finger_left_joint": 0.03, "finger_right_joint": 0.03},
    )
    q = sample_configurations(robot, 2)[1]
    assert np.max(np.abs(opened.mass_matrix(q) - robot.mass_matrix(q))) > 1e-6
    plant = MujocoPlant.from_robot(opened)
    assert plant.build_report.locked == {"finger_left_joint": 0.03, "finger_right_joint": 0.03}
    assert_agree(opened, plant)
    assert_steps_as_modelled(opened, plant)


def test_bad_locked_joints_are_refused_with_the_joint_names(pkg):
    path = _write(pkg, "arm_fingers2.urdf", arm_urdf(fingers=True))
    with pytest.raises(InvalidRobotModel, match=r"'finger_joint'.*not a joint.*finger_left_joint"):
        Robot.from_urdf(path, tcp_frame="tcp", locked_joints=["finger_joint"])
    with pytest.raises(InvalidRobotModel, match=r"= 0\.5 is outside the joint's limits \[0"):
        Robot.from_urdf(path, tcp_frame="tcp", locked_joints={"finger_left_joint": 0.5})
    with pytest.raises(InvalidRobotModel, match=r"'joint6', the joint that carries the TCP"):
        Robot.from_urdf(path, tcp_frame="tcp", locked_joints=["joint6"])


def test_tcp_frame_candidates(pkg):
    path = _write(pkg, "arm.urdf", arm_urdf())
    assert Robot.from_urdf(path, tcp_frame=None).tcp_frame == "tcp"  # the only chain end
    path = _write(pkg, "arm_fingers3.urdf", arm_urdf(fingers=True))
    with pytest.raises(
        InvalidRobotModel, match=r"3 candidate TCP frames.*'finger_left', 'finger_right', 'tcp'"
    ):
        Robot.from_urdf(path, tcp_frame=None)
    with pytest.raises(InvalidRobotModel, match=r"tcp_frame 'tool0' is not a frame.*candidate"):
        Robot.from_urdf(path, tcp_frame="tool0")


def test_missing_sensor_frame_is_an_error_at_load_with_the_fix(pkg):
    path = _write(pkg, "arm_nosensor.urdf", arm_urdf(sensor=False))
    with pytest.raises(
        InvalidRobotModel,
        match=r"sensor_frame 'ft_sensor' is not a frame.*frames on the tool link.*"
        r"sensor_frame='tcp' \(the TCP\)",
    ):
        Robot.from_urdf(path, tcp_frame="tcp", sensor_frame="ft_sensor")
    # the documented default: the sensor at the TCP
    robot = Robot.from_urdf(path, tcp_frame="tcp", sensor_frame="tcp")
    plant = MujocoPlant.from_robot(robot)
    assert_agree(robot, plant)
    # a robot without a sensor frame: the plant's sensor is at the TCP too
    plant = MujocoPlant.from_robot(Robot.from_urdf(path, tcp_frame="tcp"))
    assert plant.build_report.sensor_site == plant.build_report.tcp_site == "tcp"


# ---------------------------------------------------------------------------- MuJoCo checks
def test_refused_inertia_is_balanced_and_the_difference_reported(pkg):
    path = _write(pkg, "arm_xarmlike.urdf", arm_urdf(bad_inertia=True))
    robot = Robot.from_urdf(path, tcp_frame="tcp", sensor_frame="ft_sensor")
    with pytest.warns(ModelDifferenceWarning) as record:
        plant = MujocoPlant.from_robot(robot)
    message = str(record[0].message)
    assert "A + B >= C" in message and "link2" in message and "balanceinertia" in message
    report = plant.build_report
    assert report.balanced_inertia
    assert f"{report.mass_matrix_difference:.3g} kg m²" in message
    # balancing changes D(q) by more than the agreement tolerance; kinematics are untouched
    assert report.mass_matrix_difference > 1e-4
    assert report.fk_difference < FK_TOL
    q = robot.q_home
    plant.reset(q)
    assert np.max(np.abs(plant.mass_matrix() - robot.mass_matrix(q))) <= (
        report.mass_matrix_difference + 1e-12
    )
    p, _ = plant.tcp_pose()
    assert np.max(np.abs(p - robot.fk(q)[0])) < FK_TOL


def test_self_collision_is_off_by_default_and_a_colliding_start_is_reported(pkg):
    # the base box reaches up into link1's box at every posture (as xArm6's meshes do)
    write_box_stl(pkg / "meshes" / "tall_base.stl", (0.08, 0.08, 0.16))
    path = _write(pkg, "arm_collide.urdf", arm_urdf(base_mesh="../meshes/tall_base.stl"))
    robot = Robot.from_urdf(path, tcp_frame="tcp", sensor_frame="ft_sensor")
    plant = MujocoPlant.from_robot(robot)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plant.reset(robot.q_home)
    assert plant.data.ncon == 0 and plant.start_contacts == []
    assert_steps_as_modelled(robot, plant)
    colliding = MujocoPlant.from_robot(robot, self_collision=True)
    with pytest.warns(SelfCollisionWarning, match=r"self-collision.*base_link - link1.*"
                      r"self_collision=False"):  # fmt: skip
        colliding.reset(robot.q_home)
    assert colliding.data.ncon > 0
    assert colliding.start_contacts[0].startswith("base_link - link1")


def _arm_mjcf() -> str:
    """A 6-hinge MJCF with sensor and TCP bodies and a slide finger (off the TCP chain)."""
    body = close = ""
    for i, (axis, _xyz) in enumerate(_JOINTS, start=1):
        body += (
            f'<body name="link{i}" pos="0 0.05 0.2" euler="0 0 0.2"><joint name="joint{i}" '
            f'type="hinge" axis="{axis}" range="-3 3"/><inertial pos="0.01 0 0.05" '
            f'mass="{2 - 0.2 * i}" diaginertia="0.01 0.012 0.009"/>'
            '<geom type="capsule" fromto="0 0 0 0 0 0.15" size="0.03"/>'
        )
        close += "</body>"
    tip = (
        '<body name="ft_sensor" pos="0 0 0.05"><inertial pos="0 0 0" mass="0.3" '
        'diaginertia="0.001 0.001 0.001"/><body name="tcp" pos="0 0 0.1" euler="0.2 0 0">'
        '<inertial pos="0 0 0" mass="0.3" diaginertia="0.001 0.001 0.001"/></body></body>'
        '<body name="finger" pos="0 0.02 0.05"><joint name="finger_joint" type="slide" '
        'axis="0 1 0" range="0 0.04"/><inertial pos="0 0 0" mass="0.2" '
        'diaginertia="0.0002 0.0002 0.0001"/></body>'
    )
    return (
        '<mujoco model="arm"><compiler angle="radian"/>'
        f"<worldbody>{body}{tip}{close}</worldbody></mujoco>"
    )


def test_mjcf_with_a_locked_slide_joint(tmp_path):
    path = tmp_path / "arm.xml"
    path.write_text(_arm_mjcf())
    robot = Robot.from_mjcf(
        path, tcp_frame="tcp", sensor_frame="ft_sensor", locked_joints={"finger_joint": 0.03}
    )
    assert robot.description.locked == (("finger_joint", 0.03),)
    plant = MujocoPlant.from_robot(robot)
    assert plant.build_report.locked == {"finger_joint": 0.03}
    assert_agree(robot, plant)
    assert_steps_as_modelled(robot, plant)


def test_builtin_robot_plant_is_unchanged():
    robot = Robot.builtin()
    plant = MujocoPlant.from_robot(robot)
    assert plant.build_report is None  # the built-in file loads directly, as before
    assert_agree(robot, plant)


# ---------------------------------------------------------------------------- scenario keys
def _robot_table(data: dict, file: Path) -> Table:
    return Table(data, str(file), "robot")


def test_scenario_robot_keys(pkg):
    _write(pkg, "arm_fingers.urdf", arm_urdf(fingers=True))
    scenario = pkg.parent / "scenario.toml"
    data = {
        "model": "urdf",
        "path": "mypkg/urdf/arm_fingers.urdf",
        "tcp_frame": "tcp",
        "package_dirs": ["."],
        "locked_joints": {"finger_left_joint": 0.01},
        "q0": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
    }
    robot, _start = build_robot(_robot_table(data, scenario), scenario)
    assert robot.sensor_frame == "tcp"  # documented default: the sensor at the TCP
    assert robot.description.package_dirs == (pkg.parent.resolve(),)
    assert robot.description.locked_positions() == {
        "finger_left_joint": 0.01,
        "finger_right_joint": 0.0,
    }
    plant = build_plant(Table({"self_collision": False}, str(scenario), "plant"), robot,
                        "torque", 0)  # fmt: skip
    assert_agree(robot, plant)
    with pytest.raises(ScenarioError, match=r"robot\.pakage_dirs.*unknown key"):
        build_robot(_robot_table({**data, "pakage_dirs": ["."]}, scenario), scenario)
    with pytest.raises(ScenarioError, match=r"robot\.locked_joints.*list of joint names"):
        build_robot(_robot_table({**data, "locked_joints": 3}, scenario), scenario)
    with pytest.raises(ScenarioError, match=r"'finger' , which|finger.*not a joint"):
        build_robot(_robot_table({**data, "locked_joints": ["finger"]}, scenario), scenario)


# ---------------------------------------------------------------------------- vendor files
def _pybullet_file(name: str) -> Path:
    pybullet_data = pytest.importorskip("pybullet_data")
    return Path(pybullet_data.getDataPath()) / name


def test_vendor_xarm6_loads_into_robot_and_plant():
    path = _pybullet_file("xarm/xarm6_robot.urdf")
    robot = Robot.from_urdf(path, tcp_frame=None)  # package://xarm_description next to it
    assert robot.tcp_frame == "link6" and robot.nq == 6
    with pytest.warns(ModelDifferenceWarning, match="A \\+ B >= C"):
        plant = MujocoPlant.from_robot(robot)
    # xArm6's link inertias break the triangle inequality: balanced, D(q) differs ~1e-2
    assert 1e-3 < plant.build_report.mass_matrix_difference < 0.1
    for q in sample_configurations(robot, 4, seed=5):
        plant.reset(q)
        p, R = plant.tcp_pose()
        assert np.max(np.abs(p - robot.fk(q)[0])) < FK_TOL
        assert np.max(np.abs(R - robot.fk(q)[1])) < FK_TOL
    plant.reset(robot.q_home)
    for _ in range(20):
        plant.step(robot.gravity(plant.q), np.zeros(6))
    assert np.all(np.isfinite(plant.q)) and np.max(np.abs(plant.q - robot.q_home)) < 1e-3


_OPEN = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}


@pytest.mark.parametrize(
    ("name", "tcp", "locked", "n_locked"),
    [
        ("franka_panda/panda.urdf", "panda_grasptarget", None, 2),
        ("franka_panda/panda.urdf", "panda_grasptarget", _OPEN, 2),  # docs/robot.md's example
        ("kuka_iiwa/model.urdf", None, None, 0),
    ],
)
def test_vendor_seven_joint_arms(name, tcp, locked, n_locked):
    path = _pybullet_file(name)
    robot = Robot.from_urdf(path, tcp_frame=tcp, sensor_frame=tcp, locked_joints=locked)
    assert robot.nq == 7 and len(robot.description.locked) == n_locked
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no balanced inertia, no other difference
        plant = MujocoPlant.from_robot(robot)
    assert plant.nq == 7
    # Franka: the fingers (one a URDF <mimic> of the other) locked in both models, D agrees
    assert plant.build_report.mass_matrix_difference < D_TOL
    for q in sample_configurations(robot, 4, seed=5):
        plant.reset(q)
        p, R = plant.tcp_pose()
        assert np.max(np.abs(p - robot.fk(q)[0])) < FK_TOL
        assert np.max(np.abs(R - robot.fk(q)[1])) < FK_TOL
    plant.step(robot.gravity(plant.q), np.zeros(6))
    assert np.all(np.isfinite(plant.q))


@pytest.mark.parametrize("level", ["hard", "soft"])
def test_vendor_xarm6_runs_a_guidance_fixture_on_its_plant(level):
    """The issue's 'done when' for a UR-class file as shipped: a few lines, no editing."""
    import math

    from vfix.fixtures import GuidanceFixture
    from vfix.geometry import Circle
    from vfix.sim import ScriptedPush, run

    path = _pybullet_file("xarm/xarm6_robot.urdf")
    robot = Robot.from_urdf(path, tcp_frame="link6", sensor_frame="link6")
    sigma_r = [0.0, math.pi, 0.0]
    circle = Circle([0.35, 0.0, 0.25], 0.08, orientation=sigma_r)
    fixture = GuidanceFixture(circle, level=level, law="dynamic", orientation="soft")
    controller = fixture.controller(robot, dt=1e-3)
    with pytest.warns(ModelDifferenceWarning):
        plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode="torque"))
    plant.reset(robot.inverse_kinematics(circle.point_at(0.0), sigma_r))
    force = 20.0
    push = ScriptedPush(0.2, 0.8, [0.0, 0.0, -1.0], force, ramp=0.1)
    log = run(plant, controller, push, 1.2, robot=robot)
    xi = np.array([circle.closest_point(p).xi for p in log.p_tcp])
    pushed = (log.t > 0.7) & (log.t < 0.95)
    assert not controller.fault_names
    if level == "hard":
        assert np.max(np.abs(xi[pushed])) < 0.05e-3  # [m]
    else:
        expected = force / fixture.impedance.normal.k  # the static deflection F / k_perp
        assert abs(np.mean(xi[pushed, 1]) - expected) < 0.05 * expected
        assert np.max(np.abs(xi[-1])) < 0.1 * expected  # springs back


def test_vendor_xarm6_scenario_file(tmp_path):
    """``[robot] model = "urdf"`` with a vendor file: the scenario builds robot and plant from
    it (sensor at the TCP by default) and runs a soft fixture under a push."""
    from vfix.scenarios.scenario import load_scenario

    path = _pybullet_file("xarm/xarm6_robot.urdf")
    scenario = tmp_path / "xarm.toml"
    scenario.write_text(
        f"""
name = "xarm-soft"
kind = "guidance"
duration = 1.0
seed = 0

[robot]
model = "urdf"
path = {str(path)!r}
tcp_frame = "link6"
start_position = [0.43, 0.0, 0.25]
start_orientation = [0.0, 3.141592653589793, 0.0]

[plant]
dt = 0.001

[[manifold]]
type = "circle"
center = [0.35, 0.0, 0.25]
radius = 0.08
normal = [0.0, 0.0, 1.0]
orientation = [0.0, 3.141592653589793, 0.0]

[fixture]
level = "soft"
law = "dynamic"
sensor = true
orientation = "soft"

[[operator]]
type = "push"
start = 0.2
duration = 0.6
direction = [0.0, 0.0, -1.0]
magnitude = 20.0
ramp = 0.1
"""
    )
    with pytest.warns(ModelDifferenceWarning):
        built = load_scenario(scenario).build()
    assert built.robot.sensor_frame == "link6"
    assert built.plant.build_report.tcp_site == "link6"
    log = built.simulate()
    circle = built.manifolds[0]
    xi = np.array([circle.closest_point(p).xi for p in log.p_tcp])
    pushed = (log.t > 0.6) & (log.t < 0.8)
    assert 2e-3 < np.mean(np.abs(xi[pushed, 1])) < 6e-3  # 20 N on a soft fixture: mm, not cm
