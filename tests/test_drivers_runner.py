"""The robot-interface contract (vfix.drivers.contract) and the real-time runner.

There is no robot on this machine: the runner is tested with a fake RobotInterface that counts
calls and injects missed periods, and with the MuJoCo plant behind the contract. No timing
assertions: counts and logic only.
"""

from __future__ import annotations

import gc

import numpy as np
import pytest

from drivers_fake import FakeRobot, Spring
from vfix.drivers.contract import CommandKind, JointLimits, RobotInterface, RobotReading
from vfix.drivers.runner import RealtimeConfig, default_missed_limit, run_realtime, timing_stats
from vfix.errors import ConfigurationError, ConnectionLost, DriverError, VfixError


# ----------------------------------------------------------------------------- the contract
def test_command_kind_maps_the_controllers_command_mode():
    assert CommandKind.of("torque") is CommandKind.TORQUE
    assert CommandKind.of("velocity") is CommandKind.VELOCITY
    assert CommandKind.of(CommandKind.TORQUE) is CommandKind.TORQUE
    with pytest.raises(ConfigurationError, match="'position'"):
        CommandKind.of("position")


def test_reading_is_preallocated_with_the_documented_shapes():
    r = RobotReading.zeros(7)
    assert r.q.shape == r.dq.shape == r.tau.shape == (7,)
    assert r.wrench.shape == r.wrench_sensor.shape == (6,)
    assert np.isnan(r.wrench_sensor).all() and np.isnan(r.tau).all()
    assert r.q.flags.c_contiguous and r.q.dtype == np.float64
    with pytest.raises(ConfigurationError, match="wrench"):
        RobotReading(q=np.zeros(6), dq=np.zeros(6), wrench=np.zeros(3))


def test_joint_limits_fill_unknown_rates_with_inf_and_refuse_bad_ranges():
    lim = JointLimits(q_min=[-1.0] * 6, q_max=[1.0] * 6, dq_max=2.0)
    assert lim.n == 6 and np.all(lim.dq_max == 2.0) and np.all(np.isinf(lim.dtau_max))
    assert lim.to_dict()["tau_max"] == [None] * 6
    with pytest.raises(ConfigurationError, match="q_min < q_max"):
        JointLimits(q_min=[1.0] * 6, q_max=[-1.0] * 6, dq_max=2.0)
    with pytest.raises(ConfigurationError, match="dq_max"):
        JointLimits(q_min=[-1.0] * 6, q_max=[1.0] * 6, dq_max=0.0)


def test_the_contract_is_abstract_and_driver_errors_are_vfix_errors():
    with pytest.raises(TypeError):
        RobotInterface()  # type: ignore[abstract]
    assert issubclass(DriverError, VfixError)


# ----------------------------------------------------------------------------- the runner


def _run(robot, duration=0.05, dry_run=False, mode="velocity", **cfg):
    config = RealtimeConfig(clock=robot.clock, **cfg)
    return run_realtime(robot, Spring(mode), duration, robot=None, config=config, dry_run=dry_run)


def test_stats_of_a_known_sequence():
    period = 0.001
    wake = np.array([0.0, 1.0, 2.0, 4.0, 5.0, 9.0]) * 1e-3
    loop = np.array([0.1, 0.2, 0.3, 0.4, 1.5, 0.2]) * 1e-3
    missed = np.array([0, 0, 0, 1, 0, 3])
    s = timing_stats(period, wake, wake + loop, missed)
    assert s["samples"] == 6 and s["missed_periods"] == 4 and s["overruns"] == 1
    assert s["missed_max_in_a_row"] == 3
    per = np.diff(wake) * 1e6
    assert s["period_us"]["p50"] == pytest.approx(np.percentile(per, 50))
    assert s["period_us"]["max"] == pytest.approx(4000.0)
    assert s["loop_us"]["p99_9"] == pytest.approx(np.percentile(loop * 1e6, 99.9))
    assert s["loop_us"]["max"] == pytest.approx(1500.0)
    # consecutive readings that each saw misses add up; a clean reading ends the streak
    s = timing_stats(period, wake, wake, np.array([2, 3, 0, 1, 1, 1]))
    assert s["missed_max_in_a_row"] == 5


def test_the_default_streak_limit_is_20_ms_of_periods():
    assert default_missed_limit(0.001) == 20  # libfranka
    assert default_missed_limit(0.002) == 10  # UR's 500 Hz
    assert default_missed_limit(0.1) == 1


def test_the_runner_counts_exactly_the_injected_missed_periods():
    gaps = {3: 2, 10: 4, 11: 2, 30: 3}  # 1 + 3 + 1 + 2 missed periods
    robot = FakeRobot(gaps=gaps)
    res = _run(robot, 0.05)
    assert res.status == "ok" and res.faults == []
    assert res.realtime["missed_periods"] == 7
    assert res.realtime["missed_max_in_a_row"] == 4  # readings 10 and 11: 3 + 1
    per_sample = res.log.telemetry["rt_missed"]
    assert {int(i): int(per_sample[i]) for i in np.flatnonzero(per_sample)} == {
        3: 1,
        10: 3,
        11: 1,
        30: 2,
    }
    assert len(res.log) == 50 and robot.count("write") == 50


@pytest.mark.parametrize("limit", [1, 5, 20])
def test_n_missed_in_a_row_stop_the_robot_before_the_next_command(limit):
    start = 10
    gaps = {k: 2 for k in range(start, start + 100)}  # one missed period per reading from 10 on
    robot = FakeRobot(gaps=gaps)
    res = _run(robot, 0.2, max_missed_in_a_row=limit)
    k_fault = start + limit - 1  # the reading at which the streak reaches the limit
    assert res.status == "stopped" and res.faults[0]["kind"] == "DeadlineMissed"
    assert res.faults[0]["sample"] == k_fault
    # safe_stop in the very period of the fault: right after its reading, no command between
    i = robot.calls.index(("read", k_fault))
    assert robot.calls[i + 1] == ("safe_stop", k_fault)
    assert robot.count("write") == k_fault and robot.count("read") == k_fault + 1
    assert len(res.log) == k_fault + 1 and np.isnan(res.log.command[-1]).all()


def test_one_long_stall_stops_at_once_and_isolated_misses_do_not_add_up():
    robot = FakeRobot(gaps={5: 30})
    res = _run(robot, 0.05)
    assert res.faults[0]["sample"] == 5 and robot.count("write") == 5
    robot = FakeRobot(gaps={k: 2 for k in range(0, 40, 2)})  # every other reading late
    res = _run(robot, 0.05, max_missed_in_a_row=2)
    assert res.status == "ok" and res.realtime["missed_periods"] == 20


def test_a_dropped_connection_stops_in_its_period_and_keeps_the_log():
    robot = FakeRobot(raise_at={7: ConnectionLost("link down")})
    res = _run(robot, 0.05)
    assert res.status == "stopped" and res.faults[0]["kind"] == "ConnectionLost"
    i = robot.calls.index(("read", 7))
    assert robot.calls[i + 1] == ("safe_stop", 7)
    assert robot.count("write") == 7 and len(res.log) == 7


def test_an_interrupt_stops_the_robot_and_carries_the_log():
    robot = FakeRobot(raise_at={4: KeyboardInterrupt()})
    with pytest.raises(KeyboardInterrupt) as info:
        _run(robot, 0.05)
    assert robot.count("safe_stop") == 1 and len(info.value.log) == 4
    assert info.value.realtime["faults"][-1]["kind"] == "KeyboardInterrupt"


def test_the_commands_written_are_the_controllers_and_the_log_holds_them():
    robot = FakeRobot(q0=np.full(6, 0.5), wrench=[2.0, 0, 0, 0, 0, 0])
    res = _run(robot, 0.01)
    assert robot.count("write") == 10
    np.testing.assert_array_equal(np.array(robot.written), np.full((10, 6), 1.5))
    np.testing.assert_array_equal(res.log.command, np.full((10, 6), 1.5))
    np.testing.assert_array_equal(res.log.wrench_meas[:, 0], 2.0)
    assert res.log.meta["driver"] == "fake" and res.log.meta["dry_run"] is False


def test_a_dry_run_reads_and_computes_but_never_starts_nor_commands():
    robot = FakeRobot()
    robot.started = True  # the fake's script runs its readings; the runner must not start
    seen = []
    res = run_realtime(robot, Spring(), 0.02, robot=None, config=RealtimeConfig(clock=robot.clock),
                       dry_run=True, on_sample=lambda k, r, c: seen.append(k), every=5)  # fmt: skip
    assert robot.count("start") == 0 and robot.count("write") == 0
    assert robot.count("safe_stop") == 0 and len(res.log) == 20
    assert np.isfinite(res.log.command).all() and seen == [0, 5, 10, 15]
    assert res.log.meta["dry_run"] is True


def test_the_gc_is_off_in_the_loop_and_restored_after():
    assert gc.isenabled()
    robot = FakeRobot()
    _run(robot, 0.01)
    assert robot.gc_enabled_in_loop == [False] * 10 and gc.isenabled()
    robot = FakeRobot()
    _run(robot, 0.01, freeze_gc=False)
    assert robot.gc_enabled_in_loop == [True] * 10


def test_pinning_and_fifo_refused_by_the_os_are_noted_not_fatal(monkeypatch):
    import os

    def refuse(*args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setaffinity", refuse)
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    robot = FakeRobot()
    res = _run(robot, 0.01, cpu=0, fifo_priority=10)
    assert res.status == "ok" and len(res.log) == 10
    assert "not permitted" in res.realtime["os"]["cpu_pinning"]
    assert "not permitted" in res.realtime["os"]["sched_fifo"]


def test_the_runner_refuses_a_command_kind_the_robot_does_not_take():
    robot = FakeRobot()
    robot.command_kinds = (CommandKind.TORQUE,)
    with pytest.raises(ConfigurationError, match="velocity"):
        _run(robot, 0.01)
    assert robot.count("start") == 0


# ----------------------------------------------------------------------------- the sim robot
SIM_SCENARIO = "table1-static-hard-surface-dynamic"


def _built():
    from vfix.scenarios import load_scenario

    return load_scenario(SIM_SCENARIO).build()


def test_the_unpaced_sim_robot_reproduces_vfix_runs_log_and_the_report_reads_it(tmp_path):
    from vfix.drivers.sim import SimRobot
    from vfix.report.summary import summarize
    from vfix.sim.log import SimLog

    b, ref = _built(), _built()
    sim = SimRobot(b.plant, b.robot, b.operator, realtime=False)
    sim.connect()
    res = run_realtime(sim, b.loop_controller, 0.3, robot=b.robot)
    ref.duration = 0.3
    expected = ref.simulate()
    assert res.status == "ok" and len(res.log) == len(expected) == 300
    for key in ("t", "q", "dq", "command", "tau", "p_tcp", "wrench_meas", "wrench_sensor",
                "wrench_true", "mode"):  # fmt: skip
        np.testing.assert_array_equal(getattr(res.log, key), getattr(expected, key), key)
    for key, values in expected.telemetry.items():
        np.testing.assert_array_equal(res.log.telemetry[key], values, key)
    path = res.log.save(tmp_path)
    back = SimLog.load(path)
    np.testing.assert_array_equal(back.q, expected.q)
    assert back.meta["driver"] == "sim" and "rt_loop" in back.telemetry
    b.duration = 0.3
    assert summarize(b, back)["samples"] == 300


class _FakeClock:
    """A clock that advances 10 µs per reading of it and by the slept time plus 50 µs."""

    def __init__(self):
        self.now = 100.0
        self.sleeps = []

    def __call__(self):
        self.now += 1e-5
        return self.now

    def sleep(self, d):
        self.sleeps.append(d)
        self.now += d + 5e-5


def test_the_sim_robot_sleeps_then_spins_to_each_deadline_and_runs_missed_periods():
    from vfix.drivers.sim import SimRobot

    b = _built()
    clock = _FakeClock()
    sim = SimRobot(b.plant, b.robot, b.operator, spin=3e-4, clock=clock, sleep=clock.sleep)
    sim.connect()
    r = RobotReading.zeros(sim.n_joints)
    sim.start(CommandKind.TORQUE)
    t0 = sim._t0
    hold = np.zeros(sim.n_joints)
    for k in range(5):
        sim.wait_and_read(r)
        assert clock.now >= t0 + k * sim.period  # never before the deadline
        assert r.period_index == k and r.t == pytest.approx(k * sim.period)
        sim.write(hold)
    # each wait slept to the spin window before its deadline (then spun)
    assert all(d <= sim.period - 3e-4 + 1e-9 for d in clock.sleeps) and len(clock.sleeps) >= 4
    clock.now += 3.5 * sim.period  # the loop comes back at 7.5 periods, deadline 5 was due
    sim.wait_and_read(r)
    assert r.period_index == 7 and sim.catch_up_steps == 2  # periods 5, 6 ran, held
    assert r.t == pytest.approx(7 * sim.period)
    sim.safe_stop()
    with pytest.raises(DriverError, match="after safe_stop"):
        sim.write(hold)


def test_the_runner_counts_the_sim_robots_missed_periods():
    from vfix.drivers.sim import SimRobot

    b = _built()
    clock = _FakeClock()
    sim = SimRobot(b.plant, b.robot, b.operator, clock=clock, sleep=clock.sleep)
    sim.connect()
    ctl = b.loop_controller
    step = ctl.step_sensor
    calls = [0]

    def slow_step(q, dq, w, t):
        calls[0] += 1
        if calls[0] == 25 + 40 + 1:  # period 40 (after 25 warm-up samples) takes 2.5 periods
            clock.now += 2.5 * sim.period
        return step(q, dq, w, t)

    ctl.step_sensor = slow_step
    res = run_realtime(sim, ctl, 0.1, robot=b.robot, config=RealtimeConfig(clock=clock))
    assert res.status == "ok"
    # its (late) command ran period 40; period 41 ran with it held: one missed, one overrun
    assert res.realtime["missed_periods"] == 1 and int(res.log.telemetry["rt_missed"][41]) == 1
    assert res.realtime["overruns"] == 1
    assert len(res.log) == 100 and res.log.t[-1] == pytest.approx(0.100)
