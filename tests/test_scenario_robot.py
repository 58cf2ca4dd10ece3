"""The robot of a run: ``[robot] name``, ``base_position``/``base_rpy``, ``--robot NAME``,
``[for_robot.NAME]`` and the start configuration on an arm the scene was not written for."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vfix.errors import ScenarioError
from vfix.robot import Robot
from vfix.scenarios import load_scenario
from vfix.scenarios.factories import build_robot, start_configuration
from vfix.scenarios.reader import Table
from vfix.scenarios.robots import select_robot

SIGMA_R = [0.0, np.pi / 4, np.pi - 0.1]


def _robot(**keys):
    t = Table({"model": "builtin", **keys}, "x.toml", "robot")
    return build_robot(t, Path("x.toml"))


def test_builtin_without_a_name_is_the_six_joint_arm_and_name_picks_the_seven_joint_one():
    six, _ = _robot(start_position=[0.83, 0.0, 0.9], start_orientation=SIGMA_R)
    seven, _ = _robot(name="vfix7", q0=list(Robot.builtin(name="vfix7").q_home))
    assert six.nq == 6 and six.description_path == Robot.builtin().description_path
    assert seven.nq == 7 and seven.joint_names[-1] == "joint7"
    q = np.linspace(-0.3, 0.4, 7)
    ref = Robot.builtin(name="vfix7")
    assert np.allclose(seven.fk(q)[0], ref.fk(q)[0], atol=1e-14)


def test_an_unknown_name_is_refused_with_the_known_ones():
    with pytest.raises(ScenarioError, match=r"vfix6.*vfix7"):
        _robot(name="vfix8", q0=[0.0] * 6)
    with pytest.raises(ScenarioError, match=r"unknown robot 'panda'.*vfix6, vfix7"):
        load_scenario("paper-ex1").build(robot="panda")


def test_the_mount_moves_and_turns_the_arm_in_pinocchio_and_in_the_plant():
    from vfix.sim import MujocoPlant

    base, yaw = np.array([1.4, 0.1, 0.5]), np.pi
    mounted, _ = _robot(
        name="vfix7", base_position=base.tolist(), base_rpy=[0.0, 0.0, yaw], q0=[0.0] * 7
    )
    plain = Robot.builtin(name="vfix7")
    Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    plant = MujocoPlant.from_robot(mounted)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(mounted.q_min, mounted.q_max)
        p, R = mounted.fk(q)
        p0, R0 = plain.fk(q)
        assert np.allclose(p, base + Rz @ p0, atol=1e-12)
        assert np.allclose(R, Rz @ R0, atol=1e-12)
        plant.reset(q)
        pp, RR = plant.tcp_pose()
        assert np.allclose(pp, p, atol=1e-9) and np.allclose(RR, R, atol=1e-9)


def test_select_robot_drops_the_other_arms_description_and_merges_the_per_robot_table():
    data = {
        "robot": {"model": "urdf", "path": "a.urdf", "tcp_frame": "tool0", "q0": [0.0] * 6},
        "plant": {"dt": 0.001, "armature": [1.0] * 6},
        "for_robot": {
            "vfix7": {"plant": {"armature": [0.5] * 7}, "robot": {"base_rpy": [0, 0, 1]}}
        },
    }
    out = select_robot(data, "vfix7", "x.toml")
    assert out["robot"] == {
        "model": "builtin",
        "name": "vfix7",
        "q0": [0.0] * 6,
        "base_rpy": [0, 0, 1],
    }
    assert out["plant"] == {"dt": 0.001, "armature": [0.5] * 7}
    assert out["_file_robot"]["path"] == "a.urdf" and "for_robot" not in out
    assert data["plant"]["armature"] == [1.0] * 6  # the document itself is not changed
    # the file's own arm: the per-robot table of another arm is ignored
    assert select_robot(data, None, "x.toml")["plant"]["armature"] == [1.0] * 6
    with pytest.raises(ScenarioError, match="unknown robot 'vfix9'"):
        select_robot({"for_robot": {"vfix9": {}}}, None, "x.toml")


def test_a_six_joint_q0_becomes_the_tcp_pose_solved_on_the_seven_joint_arm():
    q6 = np.array([0.1, 0.5, 0.4, 0.0, 1.2, 0.1])
    file_robot = {"model": "builtin", "q0": q6.tolist()}
    seven, start = _robot(
        name="vfix7", base_position=[1.4, 0, 0.5], base_rpy=[0, 0, np.pi], q0=q6.tolist()
    )
    q0 = start_configuration(seven, start, Table({}, "x.toml"), file_robot)
    six = Robot.builtin()
    assert q0.shape == (7,)
    assert np.allclose(seven.fk(q0)[0], six.fk(q6)[0], atol=1e-9)
    assert np.allclose(seven.fk(q0)[1], six.fk(q6)[1], atol=1e-9)
    assert np.all(seven.limit_margin(q0) > 0)
    # the same q0 without the file's arm to interpret it: refused, naming both lengths
    with pytest.raises(ScenarioError, match=r"has 6 joints, the robot has 7"):
        start_configuration(seven, start, Table({}, "x.toml"))


def test_an_unreachable_start_names_the_pose_and_the_arm():
    seven, start = _robot(
        name="vfix7", start_position=[1.094, 0.02, 1.077], start_orientation=SIGMA_R
    )
    with pytest.raises(
        ScenarioError, match=r"\[1.094, 0.02, 1.077\].*not reachable by the robot 'vfix7'"
    ):
        start_configuration(seven, start, Table({}, "x.toml"))


def test_vfix_run_robot_refuses_an_unknown_name_before_simulating(tmp_path, capsys):
    from vfix.cli import main as cli

    code = cli.main(["run", "paper-ex1", "--robot", "ur5", "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "unknown robot 'ur5'" in err and "vfix6, vfix7" in err
    assert not (tmp_path / "o").exists()


def test_a_redundant_arms_start_is_solved_from_its_rest_posture():
    rest = np.array([0.6, -0.3, -0.5, -2.0, 0.4, 1.9, 0.7])
    arm = Robot.builtin(name="vfix7")
    p, euler = arm.fk(rest)[0], arm.output(rest)[3:]
    seven, start = _robot(
        name="vfix7",
        rest_posture=rest.tolist(),
        start_position=p.tolist(),
        start_orientation=euler.tolist(),
    )
    q0 = start_configuration(seven, start, Table({}, "x.toml"))
    assert np.allclose(q0, rest, atol=1e-8)  # the posture the null space will hold
    # without a rest posture: the solution from the ready posture, another point of the
    # self-motion of the same TCP pose
    _, plain = _robot(name="vfix7", start_position=p.tolist(), start_orientation=euler.tolist())
    q_ready = start_configuration(seven, plain, Table({}, "x.toml"))
    assert np.allclose(seven.fk(q_ready)[0], p, atol=1e-9)
    assert np.linalg.norm(q_ready - rest) > 1e-3
