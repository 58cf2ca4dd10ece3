"""The UR e-Series adapter (vfix.drivers.ur) against STAND-INS of ur_rtde, not a robot.

There is no UR on this machine: every test here runs URAdapter on tests/standins/fake_rtde.py,
which implements the ur_rtde calls the adapter makes (same names and signatures, checked in
tests/test_drivers_faults.py) on a 6-joint integrator. What is checked: the wrench's units,
frames, sign and reference point; the pacing and the speedJ call; the bias; the refusal of
torque laws; start/stop/close calls.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from standins.fake_rtde import FakeUR, modules, rotvec
from vfix.drivers.contract import CommandKind, RobotReading
from vfix.drivers.ur import URAdapter, rotation_from_rotvec
from vfix.errors import ConfigurationError, ConnectionLost, DriverError
from vfix.geometry.rotations import rot_x, rot_y, rot_z

W_UR = np.array([4.0, -2.0, 7.5, 0.3, -0.1, 0.2])  # N, N m: base axes, about UR's TCP


def adapter(arm: FakeUR, **kw) -> URAdapter:
    a = URAdapter("192.0.2.10", backend=modules(arm), clock=arm.now, **kw)
    a.connect()
    return a


def read(a: URAdapter) -> RobotReading:
    r = RobotReading.zeros(6)
    a.wait_and_read(r)
    return r


def test_standin_ur_wrench_in_base_axes_about_the_tcp_arrives_unchanged():
    arm = FakeUR()
    arm.wrench_base[:] = W_UR
    r = read(adapter(arm))
    # UR: the force applied to the tool, base axes, about the TCP = vfix's convention
    np.testing.assert_array_equal(r.wrench, W_UR)
    assert np.all(np.isnan(r.wrench_sensor))  # no separate sensor


def test_standin_ur_push_along_x_reads_as_operator_force_along_x():
    arm = FakeUR()
    arm.wrench_base[:] = [15.0, 0, 0, 0, 0, 0]  # the hand pushes the tool along +x_base
    r = read(adapter(arm))
    assert r.wrench[0] == pytest.approx(15.0) and np.allclose(r.wrench[1:], 0.0)


def test_standin_ur_base_pose_rotates_force_and_moment():
    arm = FakeUR()
    arm.wrench_base[:] = W_UR
    R = rot_z(math.pi) @ rot_x(0.3)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [1.0, 2.0, 0.5]  # the translation does not change a wrench about the TCP
    r = read(adapter(arm, base_pose=T))
    np.testing.assert_allclose(r.wrench[:3], R @ W_UR[:3], atol=1e-12)
    np.testing.assert_allclose(r.wrench[3:], R @ W_UR[3:], atol=1e-12)


@pytest.mark.parametrize("R_tcp", [np.eye(3), rot_x(math.pi / 2), rot_y(0.7) @ rot_z(-1.1)])
def test_standin_ur_tcp_offset_moves_the_moment_to_vfix_tcp(R_tcp):
    arm = FakeUR()
    arm.tcp_pose = [0.4, 0.1, 0.3, *rotvec(R_tcp)]
    f = np.array([10.0, -3.0, 2.0])
    m = np.array([0.2, 0.0, -0.4])
    arm.wrench_base[:] = [*f, *m]
    r_tcp = np.array([0.02, -0.01, 0.1])  # vfix's TCP in UR TCP's axes
    r = read(adapter(arm, tcp_offset=r_tcp))
    p_ur = np.array(arm.tcp_pose[:3])
    p_vfix = p_ur + R_tcp @ r_tcp
    np.testing.assert_allclose(r.wrench[:3], f, atol=1e-12)
    # moment of the same force system about the other point
    np.testing.assert_allclose(r.wrench[3:], m + np.cross(p_ur - p_vfix, f), atol=1e-12)
    # virtual work: a small rigid twist (v at p_vfix, ω) does the same work in both forms
    v, w = np.array([0.1, 0.2, -0.3]), np.array([0.5, -0.2, 0.1])
    v_ur = v + np.cross(w, p_ur - p_vfix)
    assert f @ v_ur + m @ w == pytest.approx(r.wrench[:3] @ v + r.wrench[3:] @ w, abs=1e-12)


def test_rotation_from_rotvec_matches_elementary_rotations():
    for R in (rot_x(0.4), rot_y(-1.3), rot_z(2.9), rot_x(0.2) @ rot_y(0.5) @ rot_z(-0.8)):
        np.testing.assert_allclose(rotation_from_rotvec(*rotvec(R)), R, atol=1e-12)
    np.testing.assert_array_equal(rotation_from_rotvec(0.0, 0.0, 0.0), np.eye(3))


def test_standin_ur_speedj_paced_by_init_and_wait_period():
    arm = FakeUR()
    a = adapter(arm, acceleration=8.0)
    a.start(CommandKind.VELOCITY)
    r = RobotReading.zeros(6)
    q0 = arm.q.copy()
    cmd = np.array([0.1, -0.05, 0.0, 0.0, 0.2, 0.0])
    idx = []
    for _ in range(50):
        a.wait_and_read(r)
        idx.append(r.period_index)
        a.write(cmd)
    # one RTDE sample per period: the counter advances by exactly one
    assert np.all(np.diff(idx) == 1)
    assert all(c == (cmd.tolist(), 8.0, pytest.approx(0.002)) for c in arm.speedj)
    assert len(arm.speedj) == 50
    assert ("setWatchdog", 50.0) in arm.calls and arm.kicks == 50  # kicked every period
    # the stand-in's joints followed the command (sign and direction)
    dq_dir = np.sign(arm.q - q0)
    np.testing.assert_array_equal(dq_dir, np.sign(cmd))
    np.testing.assert_array_equal(r.q, arm.q)  # the period's reading: no period ended since


def test_standin_ur_torque_law_refused_with_what_to_use():
    a = adapter(FakeUR())
    with pytest.raises(ConfigurationError, match=r"kinematic laws only.*franka.*sim"):
        a.start(CommandKind.TORQUE)
    with pytest.raises(ConfigurationError, match="before start"):
        a.write(np.zeros(6))


def test_standin_ur_bias_zeroed_by_zero_ft_sensor():
    arm = FakeUR()
    arm.wrench_base[:] = [3.0, 1.0, -9.0, 0.1, 0.0, 0.0]  # tool weight / offset
    a = adapter(arm)
    assert np.any(read(a).wrench != 0.0)
    assert a.zero_wrench_bias() is True
    assert ("zeroFtSensor",) in arm.calls
    arm.wrench_base[:] += [5.0, 0, 0, 0, 0, 0]  # then the hand pushes
    np.testing.assert_allclose(read(a).wrench, [5.0, 0, 0, 0, 0, 0], atol=1e-12)


def test_standin_ur_external_ft_sensor_goes_raw_to_step_sensor():
    raw = np.array([1.0, -2.0, 8.0, 0.05, 0.02, -0.01])
    stamp = [0.0]

    def ft(out: np.ndarray) -> float:
        out[:] = raw
        stamp[0] += 0.002
        return stamp[0]

    arm = FakeUR()
    arm.wrench_base[:] = 99.0  # ignored: the external sensor replaces getActualTCPForce
    a = adapter(arm, ft_sensor=ft)
    # the contract: the controller's step_sensor converts in its compiled sample
    assert a.sensor_wrench is True and URAdapter("x").sensor_wrench is False
    assert a.zero_wrench_bias()
    raw += [0.0, 0.0, 4.0, 0.0, 0.0, 0.0]  # the hand pushes along the sensor's z
    r = RobotReading.zeros(6)
    for _ in range(3):  # periods pass: a live sensor stays fresh
        a.wait_and_read(r)
    np.testing.assert_allclose(r.wrench_sensor, [0, 0, 4.0, 0, 0, 0], atol=1e-12)
    np.testing.assert_array_equal(r.wrench, np.zeros(6))  # not this adapter's job then
    assert r.wrench_age == 0.0 and a.info()["wrench_source"] == "ft_sensor"
    with pytest.raises(ConfigurationError, match="ft_sensor"):
        URAdapter("x", ft_sensor=3.0)


def test_standin_ur_stale_stamp_and_zero_wrench_age():
    arm = FakeUR()
    arm.wrench_base[:] = W_UR
    a = adapter(arm)
    r = RobotReading.zeros(6)
    a.wait_and_read(r)
    a.wait_and_read(r)
    assert r.wrench_age == 0.0
    arm.freeze_stamp = True  # no new RTDE package
    ages = []
    for _ in range(3):
        a.wait_and_read(r)
        ages.append(r.wrench_age)
    assert ages[0] > 0.0 and np.all(np.diff(ages) > 0.0)
    arm.freeze_stamp = False
    a.wait_and_read(r)
    assert r.wrench_age == 0.0
    arm.wrench_base[:] = 0.0  # a dead stream of exact zeros
    a.wait_and_read(r)
    a.wait_and_read(r)
    assert r.wrench_age > 0.0


def test_standin_ur_protective_stop_and_refused_speedj():
    arm = FakeUR()
    a = adapter(arm)
    a.start(CommandKind.VELOCITY)
    r = RobotReading.zeros(6)
    a.wait_and_read(r)
    arm.safety_bits = 0b101  # normal + protective stopped
    with pytest.raises(DriverError, match="protective stopped"):
        a.wait_and_read(r)
    with pytest.raises(ConnectionLost, match="refused speedJ"):
        a.write(np.zeros(6))


def test_standin_ur_connect_refused_and_dropped_link_are_connection_lost():
    arm = FakeUR()
    arm.refuse_connect = True
    with pytest.raises(ConnectionLost, match=r"192\.0\.2\.10.*remote control"):
        adapter(arm)
    arm = FakeUR()
    a = adapter(arm)
    arm.connected = False
    with pytest.raises(ConnectionLost, match="down"):
        read(a)


def test_standin_ur_safe_stop_and_close():
    arm = FakeUR()
    a = adapter(arm, deceleration=6.0)
    a.start(CommandKind.VELOCITY)
    a.safe_stop()
    assert ("speedStop", 6.0) in arm.calls
    with pytest.raises(ConfigurationError, match="before start"):
        a.write(np.zeros(6))  # no speedJ after a safe stop until start() again
    assert arm.speedj == []
    a.close()
    a.close()  # idempotent
    names = [c[0] for c in arm.calls]
    assert "stopScript" in names and "control.disconnect" in names
    assert "receive.disconnect" in names and not arm.script_running
    a.safe_stop()  # after close: nothing, no error


def test_ur_limits_and_arguments():
    a = URAdapter("x", acceleration=6.0)
    lim = a.joint_limits()
    assert lim.n == 6 and lim.source == "datasheet"
    np.testing.assert_allclose(lim.ddq_max, 6.0)
    assert a.period == pytest.approx(0.002) and a.n_joints == 6
    with pytest.raises(ConfigurationError, match="frequency"):
        URAdapter("x", frequency=0.0)
    with pytest.raises(ConfigurationError, match="base_pose"):
        URAdapter("x", base_pose=np.ones((3, 3)))
    with pytest.raises(ConfigurationError, match="tcp_offset"):
        URAdapter("x", tcp_offset=(0.0, 1.0))
