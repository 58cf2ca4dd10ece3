"""The Franka adapter (vfix.drivers.franka) against a STAND-IN of pylibfranka, not a robot.

There is no Franka on this machine: every test here runs FrankaAdapter on
tests/standins/fake_franka.py, which implements the pylibfranka calls the adapter makes (same
names and signatures, checked in tests/test_drivers_faults.py) on a 7-joint integrator. What
is checked: the gravity handling (the torque sent is τ_d − g(q) of the vfix model, exactly),
the gravity start-up check, the wrench's sign, frame and reference point, the collision
behaviour, deadline accounting, error recovery, and safe stop.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from standins.fake_franka import FakeFranka, frame, gravity_fr3_like, module
from vfix.drivers.contract import CommandKind, RobotReading
from vfix.drivers.franka import DEFAULT_COLLISION_FORCE, DEFAULT_COLLISION_TORQUE, FrankaAdapter
from vfix.errors import (
    ConfigurationError,
    ConnectionLost,
    DeadlineMissed,
    DriverError,
    StartupCheckFailed,
)
from vfix.geometry.rotations import rot_x, rot_y, rot_z

W_FRANKA = np.array([4.0, -2.0, 7.5, 0.3, -0.1, 0.2])  # O_F_ext_hat_K: robot on environment


def adapter(arm: FakeFranka, **kw) -> FrankaAdapter:
    kw.setdefault("gravity", gravity_fr3_like)
    a = FrankaAdapter("192.0.2.20", backend=module(arm), clock=lambda: arm.time, **kw)
    a.connect()
    return a


def test_standin_franka_torque_sent_is_tau_d_minus_vfix_gravity_exactly():
    from vfix.robot import Robot

    robot = Robot.builtin("vfix7")
    arm = FakeFranka()
    a = adapter(arm, gravity=None, model=robot, gravity_tolerance=None)
    a.start(CommandKind.TORQUE)
    r = RobotReading.zeros(7)
    rng = np.random.default_rng(3)
    for _ in range(20):
        a.wait_and_read(r)
        tau_d = rng.normal(scale=3.0, size=7)
        a.write(tau_d)
        np.testing.assert_array_equal(arm.torques[-1], (tau_d - robot.gravity(r.q)).tolist())
    assert arm.double_writes == 0


def test_standin_franka_gravity_check_refuses_a_different_model():
    arm = FakeFranka()
    a = adapter(arm)  # the stand-in's own g: within tolerance
    a.start(CommandKind.TORQUE)
    a.safe_stop()

    def wrong(q):
        return gravity_fr3_like(q) + np.array([0, 0, 0, 3.5, 0, 0, 0])  # a wrong load

    b = adapter(FakeFranka(), gravity=wrong, gravity_tolerance=2.0)
    with pytest.raises(StartupCheckFailed, match=r"\+3\.50 N m at joint 4"):
        b.start(CommandKind.TORQUE)
    with pytest.raises(ConfigurationError, match="gravity"):
        adapter(FakeFranka(), gravity=None).start(CommandKind.TORQUE)


def test_standin_franka_wrench_sign_is_the_operator_force():
    arm = FakeFranka()
    arm.wrench_O[:] = W_FRANKA
    r = RobotReading.zeros(7)
    adapter(arm).wait_and_read(r)
    # libfranka: positive = the robot's force on the environment; vfix: the operator's on it
    np.testing.assert_array_equal(r.wrench, -W_FRANKA)
    np.testing.assert_array_equal(r.tau, arm.tau_meas)


@pytest.mark.parametrize(
    "R_ee, R_ek", [(np.eye(3), np.eye(3)), (rot_x(math.pi), rot_z(0.4)), (rot_y(0.6), rot_x(-1))]
)
def test_standin_franka_tcp_offset_and_base_pose(R_ee, R_ek):
    arm = FakeFranka()
    p_ee = np.array([0.3, 0.1, 0.5])
    p_ek = np.array([0.0, 0.0, 0.05])
    arm.O_T_EE = frame(R_ee, p_ee)
    arm.EE_T_K = frame(R_ek, p_ek)
    arm.wrench_O[:] = W_FRANKA
    r_k = np.array([0.01, 0.02, 0.1])  # vfix's TCP in K's axes
    R_wb = rot_z(0.5)
    r = RobotReading.zeros(7)
    adapter(arm, tcp_offset=r_k, base_pose=R_wb).wait_and_read(r)
    R_k = R_ee @ R_ek
    p_k = p_ee + R_ee @ p_ek
    p_tcp = p_k + R_k @ r_k
    f = -W_FRANKA[:3]
    m_about_tcp = -W_FRANKA[3:] + np.cross(p_k - p_tcp, f)  # base axes
    np.testing.assert_allclose(r.wrench[:3], R_wb @ f, atol=1e-12)
    np.testing.assert_allclose(r.wrench[3:], R_wb @ m_about_tcp, atol=1e-12)


def test_standin_franka_zero_wrench_near_singularity_is_stale():
    arm = FakeFranka()
    arm.wrench_O[:] = W_FRANKA
    a = adapter(arm)
    a.start(CommandKind.TORQUE)
    r = RobotReading.zeros(7)
    a.wait_and_read(r)
    a.write(np.zeros(7))
    assert r.wrench_age == 0.0
    arm.wrench_O[:] = 0.0  # libfranka: exactly zero near / in a singularity
    ages = []
    for _ in range(3):
        a.wait_and_read(r)
        a.write(np.zeros(7))
        ages.append(r.wrench_age)
    assert ages[0] > 0.0 and np.all(np.diff(ages) > 0.0)


def test_standin_franka_collision_behavior_and_realtime_config():
    arm = FakeFranka()
    adapter(arm)
    assert arm.collision == (*DEFAULT_COLLISION_TORQUE, *DEFAULT_COLLISION_FORCE)
    assert arm.realtime_config == 0  # RealtimeConfig.kEnforce
    arm2 = FakeFranka()
    adapter(arm2, realtime=False, collision_torque=([5.0] * 7, [9.0] * 7))
    assert arm2.realtime_config == 1 and arm2.collision[:2] == ([5.0] * 7, [9.0] * 7)
    with pytest.raises(ConfigurationError, match="collision torque"):
        FrankaAdapter("x", collision_torque=([5.0] * 6, [9.0] * 7))


def test_standin_franka_late_read_counts_missed_cycles_and_abort_is_deadline_missed():
    arm = FakeFranka()
    a = adapter(arm)
    a.start(CommandKind.TORQUE)
    r = RobotReading.zeros(7)
    a.wait_and_read(r)
    a.write(np.zeros(7))
    k0 = r.period_index
    arm.late = 3  # this readOnce comes 3 ms after the previous one: 2 cycles missed
    a.wait_and_read(r)
    a.write(np.zeros(7))
    assert r.period_index - k0 == 3
    a.wait_and_read(r)
    assert r.period_index - k0 == 4
    a.write(np.zeros(7))
    arm.late = 25  # beyond libfranka's tolerance: it aborts the motion
    with pytest.raises(DeadlineMissed, match="communication_constraints_violation"):
        a.wait_and_read(r)
    with pytest.raises(ConfigurationError, match="before start"):
        a.write(np.zeros(7))


def test_standin_franka_reflex_recovery_only_when_allowed_and_counted():
    arm = FakeFranka()
    a = adapter(arm)  # max_recoveries = 0
    a.start(CommandKind.TORQUE)
    arm.reflex = True
    with pytest.raises(DriverError, match="cartesian_reflex"):
        a.wait_and_read(RobotReading.zeros(7))
    assert a.recover() is False and arm.recoveries == 0

    arm = FakeFranka()
    a = adapter(arm, max_recoveries=1)
    a.start(CommandKind.TORQUE)
    arm.reflex = True
    r = RobotReading.zeros(7)
    with pytest.raises(DriverError):
        a.wait_and_read(r)
    assert a.recover() is True and arm.recoveries == 1 and a.recoveries == 1
    a.start(CommandKind.TORQUE)  # the runner restarts
    a.wait_and_read(r)
    a.write(np.zeros(7))
    arm.reflex = True
    with pytest.raises(DriverError, match="1 of 1"):
        a.wait_and_read(r)
    assert a.recover() is False and arm.recoveries == 1
    assert a.info()["recoveries"] == 1


def test_standin_franka_safe_stop_zero_torque_motion_finished():
    arm = FakeFranka()
    a = adapter(arm)
    a.start(CommandKind.TORQUE)
    r = RobotReading.zeros(7)
    a.wait_and_read(r)
    a.write(np.ones(7))
    a.safe_stop()  # after a write: reads once more, then the stop command
    assert arm.torques[-1] == [0.0] * 7 and arm.finished and arm.stops == 1
    assert arm.double_writes == 0
    a.safe_stop()
    a.close()
    a.close()
    # a dropped link: safe_stop does not raise
    arm = FakeFranka()
    a = adapter(arm)
    a.start(CommandKind.TORQUE)
    arm.drop = True
    with pytest.raises(ConnectionLost, match="dropped"):
        a.wait_and_read(r)
    a.safe_stop()


def test_standin_franka_connect_refused_and_velocity_refused():
    arm = FakeFranka()
    arm.refuse_connect = True
    with pytest.raises(ConnectionLost, match=r"192\.0\.2\.20.*FCI"):
        adapter(arm)
    a = adapter(FakeFranka())
    with pytest.raises(ConfigurationError, match=r"dynamic laws only.*ur:ADDRESS"):
        a.start(CommandKind.VELOCITY)
    lim = a.joint_limits()
    assert lim.n == 7 and np.all(lim.dtau_max == 1000.0) and a.period == 0.001


def test_standin_franka_without_realtime_kernel_refused_clearly():
    arm = FakeFranka()
    arm.realtime_kernel = False
    with pytest.raises(DriverError, match="real-time kernel"):
        adapter(arm).start(CommandKind.TORQUE)
    arm = FakeFranka()
    arm.realtime_kernel = False
    a = adapter(arm, realtime=False)  # kIgnore: a rehearsal
    a.start(CommandKind.TORQUE)
    assert a.command_kind is CommandKind.TORQUE


def test_standin_franka_external_ft_sensor_and_bias():
    raw = np.array([0.5, 0.0, -3.0, 0.0, 0.01, 0.0])
    stamp = [0.0]

    def ft(out: np.ndarray) -> float:
        out[:] = raw
        stamp[0] += 0.001
        return stamp[0]

    arm = FakeFranka()
    arm.wrench_O[:] = W_FRANKA  # ignored with an external sensor
    a = adapter(arm, ft_sensor=ft)
    assert a.sensor_wrench is True
    assert adapter(FakeFranka()).zero_wrench_bias() is False  # the estimate has no bias
    assert a.zero_wrench_bias() is True
    raw += [2.0, 0, 0, 0, 0, 0]
    r = RobotReading.zeros(7)
    a.wait_and_read(r)
    np.testing.assert_allclose(r.wrench_sensor, [2.0, 0, 0, 0, 0, 0], atol=1e-12)
    assert r.wrench_age == 0.0
