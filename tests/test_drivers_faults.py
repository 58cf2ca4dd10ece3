"""Faults through the driver contract, and the real vendor packages where no robot is needed.

There is no UR and no Franka on this machine. The fault tests run the adapters on STAND-INS
(tests/standins/), not robots. The tests of the real packages import ur_rtde and pylibfranka
(skipped if not installed), check that the stand-ins have the same call names and parameters
as the real bindings, construct the value types, and check that connecting to an address
without a robot fails with vfix's ConnectionLost (in a subprocess with a time-out, so that a
hang would fail the test instead of blocking it).
"""

from __future__ import annotations

import inspect
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from standins import fake_franka, fake_rtde

# ---------------------------------------------------------------- the real packages


def _params(doc: str, name: str) -> list[str]:
    """Parameter names of a pybind11 signature line ``name(a: T, b: U = d) -> R``."""
    lines = [ln.strip() for ln in doc.splitlines()]
    line = next(
        ln.split(". ", 1)[-1] if ln[:1].isdigit() else ln
        for ln in lines
        if re.match(rf"^(\d+\. )?{re.escape(name)}\(self", ln)
    )
    inner = line[line.index("(") + 1 : line.rindex(") ->")]
    parts, depth, cur = [], 0, ""
    for ch in inner:
        depth += ch in "[("
        depth -= ch in "])"
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return [p.split(":")[0].strip() for p in parts]


def _same_call(real_cls: type, fake_cls: type, name: str) -> None:
    doc = getattr(real_cls, name).__doc__
    real = _params(doc, name)
    fake = list(inspect.signature(getattr(fake_cls, name)).parameters)
    assert len(fake) == len(real), (name, real, fake)
    for r, f in zip(real, fake, strict=True):
        assert r == f or re.fullmatch(r"arg\d+", r), (name, real, fake)


UR_RECEIVE_CALLS = (
    "__init__",
    "isConnected",
    "initPeriod",
    "waitPeriod",
    "getActualQ",
    "getActualQd",
    "getActualTCPForce",
    "getActualTCPPose",
    "getTimestamp",
    "getSafetyStatusBits",
    "disconnect",
)
UR_CONTROL_CALLS = (
    "__init__",
    "isConnected",
    "initPeriod",
    "waitPeriod",
    "speedJ",
    "speedStop",
    "setWatchdog",
    "kickWatchdog",
    "zeroFtSensor",
    "stopScript",
    "disconnect",
)


def test_real_ur_rtde_imports_and_the_standins_match_its_calls():
    rtde_control = pytest.importorskip("rtde_control")
    rtde_receive = pytest.importorskip("rtde_receive")
    ctl, rcv = fake_rtde.modules(fake_rtde.FakeUR())
    for name in UR_RECEIVE_CALLS:
        _same_call(rtde_receive.RTDEReceiveInterface, rcv.RTDEReceiveInterface, name)
    for name in UR_CONTROL_CALLS:
        _same_call(rtde_control.RTDEControlInterface, ctl.RTDEControlInterface, name)
    real_flag = int(rtde_control.RTDEControlInterface.FLAG_UPLOAD_SCRIPT)
    assert ctl.RTDEControlInterface.FLAG_UPLOAD_SCRIPT == real_flag


def test_real_pylibfranka_imports_constructs_values_and_the_standin_matches_its_calls():
    fl = pytest.importorskip("pylibfranka")
    t = fl.Torques([0.0] * 7)
    assert list(t.tau_J) == [0.0] * 7 and t.motion_finished is False
    t.motion_finished = True
    with pytest.raises(TypeError):
        fl.Torques([0.0] * 6)
    assert {fl.RealtimeConfig.kEnforce.value, fl.RealtimeConfig.kIgnore.value} == {0, 1}
    fake = fake_franka.module(fake_franka.FakeFranka())
    robot_calls = (
        "set_collision_behavior",
        "read_once",
        "load_model",
        "start_torque_control",
        "automatic_error_recovery",
        "stop",
    )
    for name in robot_calls:
        _same_call(fl.Robot, fake.Robot, name)
    _same_call(fl.Robot, fake.Robot, "__init__")
    active = fake.Robot("x").start_torque_control().__class__
    for name in ("readOnce", "writeOnce"):
        _same_call(fl.ActiveControlBase, active, name)
    _same_call(fl.Model, fake.Robot("x").load_model().__class__, "gravity")
    for field in ("q", "dq", "tau_J", "O_F_ext_hat_K", "O_T_EE", "EE_T_K", "time"):
        assert isinstance(getattr(fl.RobotState, field), property), field
    for exc in ("NetworkException", "ControlException", "CommandException", "FrankaException"):
        assert issubclass(getattr(fl, exc), Exception)
        assert issubclass(getattr(fl, exc), RuntimeError) == issubclass(
            getattr(fake, exc), RuntimeError
        )


def _run_isolated(code: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=120,  # a hang fails the test here instead of blocking the suite
    )


@pytest.mark.parametrize(
    "module, cls, extra",
    [("rtde_receive", "URAdapter", "ur"), ("pylibfranka", "FrankaAdapter", "franka")],
)
def test_real_package_without_a_robot_raises_connection_lost(module, cls, extra):
    pytest.importorskip(module)
    # 127.0.0.1: nothing listens on RTDE's 30004 nor FCI's port, the connect is refused at
    # once (an unroutable address would wait for the vendor's own TCP time-out instead)
    proc = _run_isolated(
        f"""
        from vfix.drivers.{extra} import {cls}
        from vfix.errors import ConnectionLost
        try:
            {cls}("127.0.0.1").connect()
        except ConnectionLost as exc:
            print("CONNECTION_LOST:", exc)
        """
    )
    assert "CONNECTION_LOST:" in proc.stdout, proc.stdout + proc.stderr
    assert "127.0.0.1" in proc.stdout and "docs/hardware.md" in proc.stdout


def test_missing_vendor_package_names_the_extra(monkeypatch):
    from vfix.drivers.ur import URAdapter
    from vfix.errors import MissingDependency

    monkeypatch.setitem(sys.modules, "rtde_control", None)  # import fails
    with pytest.raises(MissingDependency, match=r"vfix\[ur\]"):
        URAdapter("x").connect()
    from vfix.drivers.franka import FrankaAdapter

    monkeypatch.setitem(sys.modules, "pylibfranka", None)
    with pytest.raises(MissingDependency, match=r"vfix\[franka\]"):
        FrankaAdapter("x").connect()


def test_standin_values_are_numpy_like_the_real_state():
    # the adapter copies with reading.q[:] = state.q: lists (ur_rtde) and arrays both work
    arm = fake_franka.FakeFranka()
    s = fake_franka.State(arm)
    assert np.asarray(s.O_T_EE).shape == (16,)


# ---------------------------------------------------------------- faults through the runner


@pytest.fixture(scope="module")
def runner():
    import vfix.drivers.runner

    return vfix.drivers.runner


class Hold:
    """A duck-typed controller (the law is not what these tests are about): q̇_ref = 0 or
    τ_d = 0 + a constant, every period."""

    def __init__(self, mode: str, n: int, value: float = 0.0) -> None:
        self.command_mode = mode
        self.cmd = np.full(n, value)
        self.steps = 0

    def reset(self, q, dq, t=0.0) -> None:
        self.steps = 0

    def step(self, q, dq, wrench, t):
        self.steps += 1
        return self.cmd.copy()  # the safety layer limits the command in place

    def telemetry(self) -> dict:
        return {"mode": 0}


@pytest.fixture(scope="module")
def robots():
    from vfix.robot import Robot

    return Robot.builtin(), Robot.builtin("vfix7")


def _ur(arm, **kw):
    from vfix.drivers.ur import URAdapter

    a = URAdapter("192.0.2.10", backend=fake_rtde.modules(arm), clock=arm.now, **kw)
    a.connect()
    return a


def _franka(arm, **kw):
    from vfix.drivers.franka import FrankaAdapter

    kw.setdefault("gravity", fake_franka.gravity_fr3_like)
    a = FrankaAdapter("192.0.2.20", backend=fake_franka.module(arm), clock=lambda: arm.time, **kw)
    a.connect()
    return a


def test_standin_ur_runs_through_the_runner_and_stops_at_the_end(robots, runner):
    arm = fake_rtde.FakeUR()
    a = _ur(arm)
    ctl = Hold("velocity", 6, 0.05)
    res = runner.run_realtime(a, ctl, 0.2, robot=robots[0])
    assert res.status == "ok" and res.faults == []
    assert len(arm.speedj) == 100 == ctl.steps  # 0.2 s at 500 Hz
    assert arm.stop_clocks  # the run's end is a safe stop too
    assert res.realtime["robot"]["name"] == "ur"


def test_standin_ur_dropped_link_safe_stop_in_the_same_period(robots, runner):
    arm = fake_rtde.FakeUR()
    arm.drop_at_step = 30  # the link drops at the end of period 30
    a = _ur(arm)
    res = runner.run_realtime(a, Hold("velocity", 6, 0.05), 1.0, robot=robots[0])
    assert res.status == "stopped" and res.faults[0]["kind"] == "ConnectionLost"
    k = res.faults[0]["sample"]
    assert len(arm.speedj) == k  # no command after the fault
    # the stop was attempted at the faulty read's clock: no period passed in between
    assert arm.stop_clocks and arm.stop_clocks[0] == pytest.approx(30 * arm.dt)
    assert ("setWatchdog", 50.0) in arm.calls  # the robot stops by itself on a dead link


def test_standin_ur_missed_periods_counted_then_deadline_stop(robots, runner):
    arm = fake_rtde.FakeUR()
    a = _ur(arm)

    class Late(Hold):
        def step(self, q, dq, wrench, t):
            if self.steps == 10:
                arm.skip = 2  # 2 RTDE packages missed: counted, not fatal
            if self.steps == 40:
                arm.skip = 12  # > 10 in a row at 500 Hz (20 ms): the runner stops
            return super().step(q, dq, wrench, t)

    res = runner.run_realtime(a, Late("velocity", 6), 1.0, robot=robots[0])
    assert res.status == "stopped" and res.faults[0]["kind"] == "DeadlineMissed"
    k = res.faults[0]["sample"]
    assert len(arm.speedj) == k and arm.stop_clocks[-1] == pytest.approx(arm.clock)
    assert [11, 2] in res.realtime["missed_per_sample_nonzero"]


def test_standin_franka_late_reads_counted_and_libfranka_abort_safe_stop(robots, runner):
    arm = fake_franka.FakeFranka()
    a = _franka(arm)

    class Late(Hold):
        def step(self, q, dq, wrench, t):
            if self.steps == 5:
                arm.late = 4  # 3 cycles missed: counted
            if self.steps == 50:
                arm.late = 25  # libfranka aborts (communication_constraints_violation)
            return super().step(q, dq, wrench, t)

    res = runner.run_realtime(a, Late("torque", 7, 0.5), 1.0, robot=robots[1])
    assert res.status == "stopped" and res.faults[0]["kind"] == "DeadlineMissed"
    assert "communication_constraints_violation" in res.faults[0]["message"]
    assert [6, 3] in res.realtime["missed_per_sample_nonzero"]
    k = res.faults[0]["sample"]
    assert len(arm.torques) == k and arm.stops == 1  # nothing written after the abort
    assert arm.double_writes == 0


def test_standin_franka_reflex_safe_stop_and_torques_sent(robots, runner):
    arm = fake_franka.FakeFranka()
    a = _franka(arm)

    class Reflex(Hold):
        def step(self, q, dq, wrench, t):
            if self.steps == 20:
                arm.reflex = True
            return super().step(q, dq, wrench, t)

    res = runner.run_realtime(a, Reflex("torque", 7, 0.5), 1.0, robot=robots[1])
    assert res.status == "stopped" and res.faults[0]["kind"] == "DriverError"
    assert "cartesian_reflex" in res.faults[0]["message"]
    # every torque sent was τ_d − g(q) of the given gravity model at that period's q
    q_log = res.log.q[: len(arm.torques)]
    for tau, q in zip(arm.torques, q_log, strict=True):
        np.testing.assert_allclose(tau, 0.5 - fake_franka.gravity_fr3_like(q), atol=1e-12)
    assert arm.recoveries == 0  # max_recoveries = 0: never recovered on its own


# ---------------------------------------------------------------- start-up checks, safety layer


@pytest.fixture(scope="module")
def safety():
    import vfix.drivers.safety

    return vfix.drivers.safety


def _startup(safety, iface, q_start, robot):
    from vfix.drivers.contract import JointLimits, RobotReading

    reading = RobotReading.zeros(iface.n_joints)
    iface.wait_and_read(reading)
    return safety.startup_checks(
        iface,
        reading,
        q_start=q_start,
        model_limits=JointLimits.of_robot(robot),
        limits=safety.SafetyLimits(),
    )


def test_standin_ur_startup_zeroes_the_bias_and_refuses_a_far_pose(robots, safety):
    from vfix.errors import StartupCheckFailed

    arm = fake_rtde.FakeUR()
    arm.wrench_base[:] = [4.0, 0.0, -12.0, 0.2, 0.0, 0.0]  # the tool's weight, unzeroed
    a = _ur(arm)
    far = arm.q.copy()
    far[2] += 0.3  # the elbow 0.3 rad away from the scenario's start
    with pytest.raises(StartupCheckFailed, match=r"not at the scenario's start: joint 3"):
        _startup(safety, a, far, robots[0])
    assert ("zeroFtSensor",) in arm.calls  # the bias was zeroed first (zeroFtSensor)
    merged, checks = _startup(safety, a, arm.q.copy(), robots[0])
    assert [c["check"] for c in checks] == ["limits", "ft_bias", "start_pose"]
    assert "zeroed by the robot" in checks[1]["message"]
    # the merged limits: the tighter of UR's datasheet and the model's
    np.testing.assert_allclose(merged.q_max, np.minimum(robots[0].q_max, 2 * np.pi))
    assert arm.speedj == [] and not any(c[0] == "setWatchdog" for c in arm.calls)  # no motion


def test_standin_franka_startup_without_bias_zeroing_checks_the_rest_reading(robots, safety):
    from vfix.errors import StartupCheckFailed

    arm = fake_franka.FakeFranka()
    arm.wrench_O[:] = [0.0, 0.0, 9.0, 0.0, 0.0, 0.0]  # 9 N at rest: a wrong load in Desk
    a = _franka(arm)
    with pytest.raises(StartupCheckFailed, match=r"\|f\| = 9\.00 N"):
        _startup(safety, a, arm.q.copy(), robots[1])
    arm.wrench_O[:] = [0.3, -0.2, 0.5, 0.01, 0.0, 0.02]
    merged, checks = _startup(safety, a, arm.q.copy(), robots[1])
    assert checks[1]["check"] == "ft_bias" and checks[1]["ok"]
    assert merged.dtau_max[0] == 1000.0  # FR3's torque rate, kept by the merge
    assert arm.torques == [] and not arm.controlling  # no motion


def _layer(safety, iface, robot, kind):
    from vfix.drivers.contract import JointLimits

    merged = safety.merge_limits(iface.joint_limits(), JointLimits.of_robot(robot))
    return safety.SafetyLayer(safety.SafetyLimits(), merged, kind, iface.period, robot)


def test_standin_ur_stale_wrench_stops_within_the_period(robots, runner, safety):
    from vfix.drivers.contract import CommandKind

    arm = fake_rtde.FakeUR()
    arm.wrench_base[:] = [0.4, -0.1, 0.2, 0.01, 0.0, 0.0]  # a live reading (not exact zeros)
    a = _ur(arm)

    class Freeze(Hold):
        def step(self, q, dq, wrench, t):
            if self.steps == 25:
                arm.freeze_stamp = True  # RTDE packages stop arriving
            return super().step(q, dq, wrench, t)

    layer = _layer(safety, a, robots[0], CommandKind.VELOCITY)
    res = runner.run_realtime(a, Freeze("velocity", 6, 0.02), 1.0, robot=robots[0], safety=layer)
    assert res.status == "stopped" and res.faults[0]["kind"] == "StaleWrench"
    k = res.faults[0]["sample"]
    # 20 ms allowed: about 10 periods of 2 ms after the last fresh package, then the stop
    assert 25 + 8 <= k <= 25 + 12 and "ms old" in res.faults[0]["message"]
    assert len(arm.speedj) == k and arm.stop_clocks[-1] == pytest.approx(arm.clock)


def test_standin_franka_zero_wrench_singularity_stops_as_stale(robots, runner, safety):
    from vfix.drivers.contract import CommandKind

    arm = fake_franka.FakeFranka()
    arm.wrench_O[:] = [0.5, 0.0, 0.2, 0.0, 0.0, 0.0]
    a = _franka(arm)

    class Singular(Hold):
        def step(self, q, dq, wrench, t):
            if self.steps == 10:
                arm.wrench_O[:] = 0.0  # libfranka: exactly zero near a singularity
            return super().step(q, dq, wrench, t)

    layer = _layer(safety, a, robots[1], CommandKind.TORQUE)
    res = runner.run_realtime(a, Singular("torque", 7), 1.0, robot=robots[1], safety=layer)
    assert res.status == "stopped" and res.faults[0]["kind"] == "StaleWrench"
    k = res.faults[0]["sample"]
    # k law commands, then in the same period the stop: zero torque, motion_finished, stop()
    assert len(arm.torques) == k + 1 and arm.torques[-1] == [0.0] * 7
    assert arm.finished and arm.stops == 1 and arm.double_writes == 0


def test_standin_ur_joint_limit_approach_stops_within_the_period(robots, runner, safety):
    from vfix.drivers.contract import CommandKind

    arm = fake_rtde.FakeUR()
    arm.q[0] = 2.90  # joint 1 near the model's limit 2.967 rad
    arm.wrench_base[:] = [0.4, -0.1, 0.2, 0.01, 0.0, 0.0]  # a live reading (not exact zeros)
    a = _ur(arm)
    layer = _layer(safety, a, robots[0], CommandKind.VELOCITY)
    # +0.5 rad/s toward the limit (the layer's acceleration limit ramps it up)
    res = runner.run_realtime(a, Hold("velocity", 6, 0.5), 2.0, robot=robots[0], safety=layer)
    assert res.status == "stopped" and res.faults[0]["kind"] == "SafetyLimit"
    assert "joint 1" in res.faults[0]["message"]
    k = res.faults[0]["sample"]
    assert len(arm.speedj) == k and arm.stop_clocks[-1] == pytest.approx(arm.clock)
    q_fault = res.log.q[k]
    assert robots[0].q_max[0] - 0.02 < q_fault[0] < robots[0].q_max[0]  # stopped before it
