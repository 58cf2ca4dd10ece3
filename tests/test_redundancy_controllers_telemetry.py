"""Posture telemetry of the admittance and set-point controllers on the 7-joint arm ``vfix7``
(as the manifold laws emit it, docs/redundancy.md): ``posture_error`` (1,) ‖q_r − q‖ [rad] and
``null_task`` (n,) the posture velocity q̇0 = B_n⁻¹ (K_n (q_r − q) + τ_lim) before projection
[rad/s]; checked against a direct computation, and the command's null-space part against
(I − J_g⁺ J_g) q̇0. A 6-joint arm has neither field.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.control.admittance import AdmittanceController
from vfix.control.redundancy import NullSpace
from vfix.control.setpoint import SetpointController
from vfix.robot import Robot

SIG7 = np.array([0.0, 0.0, math.pi])  # tool pointing down, inside vfix7's workspace
K_N = np.array([10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0])  # [N m/rad]
B_N = 4.0  # [N m s/rad]: a scalar damping (the projection I − J⁺J is then unweighted)


@pytest.fixture(scope="module")
def seven() -> Robot:
    return Robot.builtin(name="vfix7")


@pytest.fixture(scope="module")
def postures(seven):
    """The rest posture q_r, and q off it (a self-motion plus a small TCP offset)."""
    q_r = seven.inverse_kinematics(np.array([0.45, 0.0, 0.45]), SIG7)
    null = np.linalg.svd(seven.jacobian(q_r))[2][-1]
    q = q_r + 0.15 * null + 0.01 * np.array([1.0, -1.0, 0.5, 0.3, -0.2, 0.4, -0.6])
    return q_r, q


def _null_space(q_r) -> NullSpace:
    # no joint-limit spring (τ_lim = 0): q̇0 is the posture spring alone
    return NullSpace(rest_posture=q_r, stiffness=K_N, damping=B_N, limit_margin=0.0)


def _check(robot, tel, q_r, q) -> None:
    assert tel["posture_error"].shape == (1,)
    assert tel["null_task"].shape == (7,)
    assert tel["posture_error"][0] == pytest.approx(np.linalg.norm(q_r - q), rel=1e-12)
    dq0 = K_N * (q_r - q) / B_N
    np.testing.assert_allclose(tel["null_task"], dq0, rtol=1e-12, atol=1e-15)
    # the command's null-space part is the projected posture velocity
    J = robot.jacobian(q)
    P = np.eye(7) - np.linalg.pinv(J) @ J
    np.testing.assert_allclose(P @ tel["command"], P @ dq0, atol=1e-9)
    assert np.linalg.norm(P @ dq0) > 0.05  # q is well off the rest posture in the null space


def test_admittance_on_vfix7_emits_the_posture_telemetry(seven, postures) -> None:
    q_r, q = postures
    ctl = AdmittanceController(seven, null_space=_null_space(q_r))
    ctl.reset(q_r, np.zeros(7))
    ctl.step(q, np.zeros(7), np.array([2.0, -1.0, 0.5, 0.0, 0.1, 0.0]), 1e-3)
    tel = ctl.telemetry()
    _check(seven, tel, q_r, q)
    # the fixed layout (the runner's path: one gather from the workspace) carries the same
    spec = ctl.telemetry_spec()
    keys = [key for key, _s, _k in spec]
    assert keys[-2:] == ["posture_error", "null_task"]
    row = np.empty(sum(math.prod(shape) for _k, shape, _kind in spec))
    ctl.telemetry_into(row)
    np.testing.assert_array_equal(row[-8:-7], tel["posture_error"])
    np.testing.assert_array_equal(row[-7:], tel["null_task"])


def test_setpoint_on_vfix7_emits_the_posture_telemetry(seven, postures) -> None:
    q_r, q = postures
    target = seven.fk(q_r)[0] + np.array([0.01, 0.0, -0.01])
    ctl = SetpointController(seven, target, null_space=_null_space(q_r))
    ctl.reset(q_r, np.zeros(7))
    ctl.step(q, np.zeros(7), np.zeros(6), 1e-3)
    _check(seven, ctl.telemetry(), q_r, q)


def test_six_joint_controllers_have_no_posture_telemetry() -> None:
    six = Robot.builtin()
    q = np.array([0.0, 0.5, 0.5, 0.0, 1.2, 0.0])
    adm = AdmittanceController(six)
    adm.reset(q, np.zeros(6))
    adm.step(q, np.zeros(6), np.zeros(6), 1e-3)
    sp = SetpointController(six, six.fk(q)[0])
    sp.reset(q, np.zeros(6))
    sp.step(q, np.zeros(6), np.zeros(6), 1e-3)
    for tel in (adm.telemetry(), sp.telemetry()):
        assert "posture_error" not in tel and "null_task" not in tel
    assert "posture_error" not in [key for key, _s, _k in adm.telemetry_spec()]
