"""The hardware safety layer (vfix.drivers.safety) and `vfix drive`, with the fake robot of
tests/drivers_fake.py (there is no robot on this machine): every fault stops the robot in the
period it is detected, before another command; hardware never moves without the flag.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from drivers_fake import FakeRobot, Spring
from vfix.drivers.contract import CommandKind, JointLimits, RobotReading
from vfix.drivers.runner import RealtimeConfig, run_realtime
from vfix.drivers.safety import (
    SafetyLayer,
    SafetyLimits,
    merge_limits,
    require_motion,
    startup_checks,
)
from vfix.errors import ConfigurationError, MotionNotEnabled, StartupCheckFailed


class BoxArm:
    """A model whose TCP is q[:3] [m] (forward kinematics of the workspace check)."""

    def fk(self, q):
        return np.asarray(q[:3], dtype=float), np.eye(3)


def _drive(robot, limits=None, duration=0.05, kind=CommandKind.VELOCITY, model=None):
    layer = SafetyLayer(limits or SafetyLimits(), robot.joint_limits(), kind, robot.period, model)
    res = run_realtime(robot, Spring(kind.value), duration, robot=None, safety=layer,
                       config=RealtimeConfig(clock=robot.clock))  # fmt: skip
    return res, layer


def _stopped_in_period(robot, res, k, kind):
    assert res.status == "stopped" and res.faults[0]["kind"] == kind
    assert res.faults[0]["sample"] == k
    i = robot.calls.index(("read", k))
    assert robot.calls[i + 1] == ("safe_stop", k)  # before any further command
    assert robot.count("write") == k and robot.count("safe_stop") == 1


def test_a_stale_wrench_stops_the_robot_in_its_period():
    robot = FakeRobot(wrench_age={12: 0.05})
    res, _ = _drive(robot, SafetyLimits(wrench_max_age=0.02))
    _stopped_in_period(robot, res, 12, "StaleWrench")
    assert "50.0 ms old" in res.reason


def test_a_joint_approaching_its_limit_stops_the_robot_in_its_period():
    q = np.zeros(6)
    q[3] = 2.99  # limit 3.0, margin 0.02
    robot = FakeRobot(q_at={8: q})
    res, _ = _drive(robot, SafetyLimits(q_margin=0.02))
    _stopped_in_period(robot, res, 8, "SafetyLimit")
    assert "joint 4" in res.reason


def test_leaving_the_workspace_box_stops_the_robot_in_its_period():
    q = np.zeros(6)
    q[2] = 1.5
    robot = FakeRobot(q_at={5: q})
    box = SafetyLimits(workspace=((-1, -1, -1), (1, 1, 1)))
    res, _ = _drive(robot, box, model=BoxArm())
    _stopped_in_period(robot, res, 5, "SafetyLimit")
    assert "workspace" in res.reason


def test_velocity_commands_are_clipped_and_their_acceleration_limited():
    lim = JointLimits(q_min=[-3] * 2, q_max=[3] * 2, dq_max=[2.0, 1.0], ddq_max=[100.0, 10.0])
    layer = SafetyLayer(SafetyLimits(dq_ratio=0.5), lim, CommandKind.VELOCITY, 0.01)
    layer.reset(RobotReading.zeros(2))
    out = [layer.limit(np.array([5.0, -5.0])).copy() for _ in range(10)]
    # |Δq̇| <= q̈_max dt per period (1.0 and 0.1 rad/s), and |q̇| <= 0.5 q̇_max (1.0, 0.5)
    np.testing.assert_allclose(out[0], [1.0, -0.1])
    np.testing.assert_allclose(out[4], [1.0, -0.5])
    assert np.all(np.abs(np.diff(np.array(out), axis=0)) <= [1.0 + 1e-12, 0.1 + 1e-12])
    assert layer.clipped["velocity"] == 10 and layer.clipped["acceleration"] == 4


def test_the_limited_command_leaves_the_controllers_buffer_untouched():
    lim = JointLimits(q_min=[-3] * 2, q_max=[3] * 2, dq_max=[2.0, 1.0])
    layer = SafetyLayer(SafetyLimits(dq_ratio=0.5), lim, CommandKind.VELOCITY, 0.01)
    layer.reset(RobotReading.zeros(2))
    cmd = np.array([5.0, -5.0])  # the controller's telemetry buffer
    out = layer.limit(cmd)
    np.testing.assert_allclose(out, [1.0, -0.5])
    np.testing.assert_array_equal(cmd, [5.0, -5.0])  # what the controller computed, logged
    assert not np.shares_memory(out, cmd)


def test_torque_commands_are_clipped_and_their_rate_limited():
    lim = JointLimits(q_min=[-3], q_max=[3], dq_max=1.0, tau_max=[40.0], dtau_max=[1000.0])
    layer = SafetyLayer(SafetyLimits(), lim, CommandKind.TORQUE, 0.001)
    layer.reset(RobotReading.zeros(1))
    first = layer.limit(np.array([10.0]))[0]
    steps = [layer.limit(np.array([100.0]))[0] for _ in range(40)]
    assert first == 10.0  # the rate counts from the first command
    np.testing.assert_allclose(steps[:5], [11.0, 12.0, 13.0, 14.0, 15.0])  # 1 N m per ms
    assert max(steps) == 40.0  # and never above τ_max
    assert layer.clipped["torque"] == 40


def test_hardware_never_moves_without_the_explicit_flag():
    robot = FakeRobot()
    with pytest.raises(MotionNotEnabled, match="--enable-motion"):
        require_motion(robot, enable_motion=False, dry_run=False)
    require_motion(robot, enable_motion=False, dry_run=True)  # a dry run never commands
    require_motion(robot, enable_motion=True, dry_run=False)
    robot.hardware = False  # the simulated plant needs no flag
    require_motion(robot, enable_motion=False, dry_run=False)


def _reading(robot):
    r = RobotReading.zeros(robot.n_joints)
    robot.wait_and_read(r)
    return r


def test_startup_checks_read_and_merge_the_limits_and_check_the_pose_and_bias():
    robot = FakeRobot(q0=np.full(6, 0.1))
    model = JointLimits(q_min=[-2.5] * 6, q_max=[3.5] * 6, dq_max=3.0)
    merged, checks = startup_checks(robot, _reading(robot), q_start=np.full(6, 0.12),
                                    model_limits=model, limits=SafetyLimits())  # fmt: skip
    np.testing.assert_array_equal(merged.q_min, -2.5)  # the tighter of robot and model
    np.testing.assert_array_equal(merged.q_max, 3.0)
    np.testing.assert_array_equal(merged.dq_max, 2.0)
    assert [c["check"] for c in checks] == ["limits", "ft_bias", "start_pose"]
    with pytest.raises(StartupCheckFailed, match=r"joint 1 at 0\.1000 rad"):
        startup_checks(robot, _reading(robot), q_start=np.full(6, 0.5), model_limits=model,
                       limits=SafetyLimits())  # fmt: skip
    biased = FakeRobot(wrench=[9.0, 0, 0, 0, 0, 0])
    with pytest.raises(StartupCheckFailed, match="zero the sensor's bias"):
        startup_checks(biased, _reading(biased), q_start=None, model_limits=model,
                       limits=SafetyLimits())  # fmt: skip
    biased.zero_wrench_bias = lambda: True  # a robot that zeroes it itself: read again
    n_reads = biased.count("read_before_start")
    _, checks = startup_checks(biased, _reading(biased), q_start=None, model_limits=model,
                               limits=SafetyLimits())  # fmt: skip
    assert biased.count("read_before_start") == n_reads + 2
    assert "zeroed" in checks[1]["message"]


def test_startup_refuses_a_start_at_a_joint_limit_and_mismatched_joint_counts():
    q = np.zeros(6)
    q[5] = -2.995
    robot = FakeRobot(q0=q)
    model = JointLimits(q_min=[-3] * 6, q_max=[3] * 6, dq_max=3.0)
    with pytest.raises(StartupCheckFailed, match="joint 6"):
        startup_checks(robot, _reading(robot), q_start=None, model_limits=model,
                       limits=SafetyLimits())  # fmt: skip
    with pytest.raises(StartupCheckFailed, match="7 joints"):
        merge_limits(JointLimits(q_min=[-1] * 7, q_max=[1] * 7, dq_max=1.0), model)


def test_bad_safety_settings_are_refused_naming_the_value():
    with pytest.raises(ConfigurationError, match="dq_ratio"):
        SafetyLimits(dq_ratio=1.5)
    with pytest.raises(ConfigurationError, match="workspace"):
        SafetyLimits(workspace=((0, 0, 0), (1, -1, 1)))


# ----------------------------------------------------------------------------- vfix drive
def test_drive_refuses_bad_robots_and_hardware_without_the_flag(capsys):
    from vfix.cli.drive import parse_robot
    from vfix.cli.main import main

    assert parse_robot("sim") == ("sim", None)
    assert parse_robot("ur:192.168.1.10") == ("ur", "192.168.1.10")
    with pytest.raises(ConfigurationError, match="'kuka:1'"):
        parse_robot("kuka:1")
    assert main(["drive", "paper-ex4", "--robot", "franka:", "--no-warm-up"]) == 2
    assert "--robot must be" in capsys.readouterr().err


def test_drive_names_the_extra_when_an_adapter_is_missing(monkeypatch, tmp_path):
    from vfix.cli import drive
    from vfix.errors import MissingDependency

    monkeypatch.setitem(drive.ROBOTS, "ur", ("vfix.drivers.no_such_adapter", "X", "ur"))
    with pytest.raises(MissingDependency, match=r"pip install 'vfix\[ur\]'"):
        drive.drive("table1-static-hard-path-kinematic", "ur:10.0.0.1", out=tmp_path / "o",
                    warm_up=False, printer=lambda *a: None)  # fmt: skip


def test_drive_dry_run_on_the_sim_reads_never_moves_and_writes_its_outputs(tmp_path):
    from vfix.cli.drive import drive

    lines = []
    res, out = drive("table1-static-hard-path-kinematic", "sim", dry_run=True, duration=0.6,
                     out=tmp_path / "dry", warm_up=False, max_missed=10**6,
                     printer=lines.append)  # fmt: skip
    log = res.log
    assert len(log) == 600 and log.meta["dry_run"] is True
    assert np.all(log.q == log.q[0]) and np.all(log.t == 0.0)  # never commanded: never moved
    assert np.isfinite(log.command).all()  # but computed
    assert sum("would command velocity" in s for s in lines) == 2  # every 0.5 s
    rt = json.loads((out / "realtime.json").read_text())
    assert {"period_us", "loop_us", "missed_periods", "os", "startup_checks", "safety"} <= set(rt)
    assert [c["check"] for c in rt["startup_checks"]] == ["limits", "ft_bias", "start_pose"]
    assert json.loads((out / "metrics.json").read_text())["dry_run"] is True
    assert (out / "log.npz").is_file()


def test_without_reported_rate_limits_the_commands_within_bounds_pass_unchanged():
    lim = JointLimits(q_min=[-3] * 3, q_max=[3] * 3, dq_max=2.0, tau_max=100.0)
    for kind, cap in ((CommandKind.TORQUE, 100.0), (CommandKind.VELOCITY, 1.8)):
        layer = SafetyLayer(SafetyLimits(), lim, kind, 0.001)
        layer.reset(RobotReading.zeros(3))
        rng = np.random.default_rng(0)
        for _ in range(50):  # jumps far beyond any rate limit, within the magnitude caps
            cmd = rng.uniform(-cap, cap, 3)
            np.testing.assert_array_equal(layer.limit(cmd.copy()), cmd)
        assert sum(layer.clipped.values()) == 0
