"""MomentumObserver: the estimate of τ_ext is τ_ext low-passed with time constant 1/K_O.

The plant is the exact model of the observer (``Robot.forward_dynamics`` without friction, the
observer built with ``friction=False``: the smoothed Coulomb model with v_s = 0.01 rad/s is far
too stiff an ODE for a reference integrator on the light wrist joints), integrated with RK4 at
four substeps per 1 ms sample; the torque is held over each sample (ZOH), as a drive does.
A constant external wrench F at the TCP gives τ_ext = J_gᵀ(q) F.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError
from vfix.fixtures import MomentumObserver
from vfix.robot import Robot

DT = 1e-3
SUBSTEPS = 4


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


def _simulate(robot, wrench, controller, n, gain, extra_state=False):
    """RK4 plant with an external wrench; returns times, observer estimates, true τ_ext and
    (with ``extra_state``) the exact low-pass of τ_ext integrated alongside the plant."""
    q = np.array(robot.q_home, dtype=float)
    dq = np.zeros(6)
    r_ref = np.zeros(6)
    obs = MomentumObserver(robot, gain, DT, friction=False)
    obs.reset(q, dq)
    K = obs.gain
    h = DT / SUBSTEPS

    def f(q, dq, r_ref, tau):
        tau_ext = robot.jacobian(q).T @ wrench
        return (
            dq,
            robot.forward_dynamics(q, dq, tau + tau_ext, friction=False),
            K * (tau_ext - r_ref),
        )

    est, true, ref = [], [], []
    for k in range(n):
        tau = controller(k * DT, q, dq)
        for _ in range(SUBSTEPS):
            k1 = f(q, dq, r_ref, tau)
            k2 = f(q + h / 2 * k1[0], dq + h / 2 * k1[1], r_ref + h / 2 * k1[2], tau)
            k3 = f(q + h / 2 * k2[0], dq + h / 2 * k2[1], r_ref + h / 2 * k2[2], tau)
            k4 = f(q + h * k3[0], dq + h * k3[1], r_ref + h * k3[2], tau)
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            dq = dq + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            r_ref = r_ref + h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        est.append(obs.update(q, dq, tau))
        true.append(robot.jacobian(q).T @ wrench)
        ref.append(r_ref.copy())
    t = DT * np.arange(1, n + 1)
    return t, np.array(est), np.array(true), np.array(ref), obs, q


def _stiff_hold(robot):
    """Gravity compensation and a joint PD at 30 rad/s bandwidth, critically damped."""
    q0 = np.array(robot.q_home, dtype=float)
    d = np.diag(robot.mass_matrix(q0))
    kp = 30.0**2 * d
    kd = 2.0 * 30.0 * d
    return lambda t, q, dq: robot.gravity(q) - kp * (q - q0) - kd * dq


@pytest.mark.parametrize("gain", [20.0, 50.0])
def test_estimate_converges_with_time_constant_one_over_gain_within_2_percent(robot, gain):
    wrench = np.array([40.0, -25.0, 30.0, 3.0, -4.0, 2.0])
    hold = _stiff_hold(robot)

    def cancel(t, q, dq):  # the drives cancel the known wrench: the robot stays at rest
        return hold(t, q, dq) - robot.jacobian(q).T @ wrench

    n = round(5.0 / gain / DT)
    t, est, true, _, obs, q = _simulate(robot, wrench, cancel, n, gain)
    assert np.abs(q - np.asarray(robot.q_home)).max() < 1e-9  # τ_ext constant
    # relative error ‖τ_ext − r‖/‖τ_ext‖ = e^{−t/T}; fit T at 1, 2 and 3 time constants
    err = np.linalg.norm(true - est, axis=1) / np.linalg.norm(true, axis=1)
    for m in (1, 2, 3):
        i = round(m / gain / DT) - 1
        T_fit = -t[i] / math.log(err[i])
        assert abs(T_fit * gain - 1.0) < 0.02, (m, T_fit * gain)
    # converged: the wrench estimate J_g⁻ᵀ r is the applied wrench
    assert np.allclose(obs.wrench_estimate(q), wrench, rtol=0, atol=0.01 * np.abs(wrench).max())


def test_estimate_equals_exact_low_pass_of_tau_ext_while_the_robot_moves(robot):
    wrench = np.array([15.0, 10.0, -20.0, 1.0, 0.5, -0.5])
    q0 = np.array(robot.q_home, dtype=float)
    amp = np.array([8.0, 20.0, 10.0, 1.0, 1.0, 0.5])

    d = np.diag(robot.mass_matrix(q0))

    def drive(t, q, dq):  # gravity compensation, a soft joint PD and a sinusoidal excitation
        pd = 10.0**2 * d * (q - q0) + 2.0 * 10.0 * d * dq
        return robot.gravity(q) - pd + amp * d / d[0] * math.sin(2.0 * math.pi * 1.5 * t)

    _, est, true, ref, _, q = _simulate(robot, wrench, drive, 600, 30.0)
    assert np.abs(q - q0).max() > 0.02  # the robot did move
    # r follows ṙ = K_O (τ_ext − r) along the trajectory: error below 0.5 % of |τ_ext|
    assert np.abs(est - ref).max() < 5e-3 * np.abs(true).max()


def test_gain_per_joint_and_validation(robot):
    obs = MomentumObserver(robot, [10, 20, 30, 40, 50, 60], DT)
    assert obs.gain.tolist() == [10, 20, 30, 40, 50, 60]
    with pytest.raises(ConfigurationError, match="gain"):
        MomentumObserver(robot, 0.0, DT)
    with pytest.raises(ConfigurationError, match="gain"):
        MomentumObserver(robot, [1.0, 2.0, -1.0, 1.0, 1.0, 1.0], DT)
    with pytest.raises(ConfigurationError, match="before reset"):
        MomentumObserver(robot, 10.0, DT).update(np.zeros(6), np.zeros(6), np.zeros(6))


def test_no_external_torque_gives_zero_estimate(robot):
    est = _simulate(robot, np.zeros(6), _stiff_hold(robot), 200, 30.0)[1]
    assert np.abs(est).max() < 1e-6
