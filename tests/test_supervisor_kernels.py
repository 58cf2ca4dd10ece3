"""The supervisor's compiled checks (vfix.fixtures.supervisor_kernels): each check trips exactly
above its threshold, the model residual's observer converges like e^(−K_O t) to a constant
external torque, and the checks work for any joint count n (no 6 hard-coded)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.fixtures import SafetySupervisor, SupervisorConfig
from vfix.fixtures import supervisor_kernels as sk
from vfix.fixtures.supervisor import FAULT_BITS, decode_faults
from vfix.robot import Robot
from vfix.robot.friction import JointFriction

Q_HOME = np.array([0.0, 0.5, 0.5, 0.0, 1.2, 0.0])


def _state(n: int, **lim: float) -> np.ndarray:
    """A cleared state record with the joint window ±1 rad, |q̇| <= 2 rad/s, |cmd| <= 10."""
    st = sk.new_state(n)
    s = st[0]
    s["lim"]["q_lo"] = -1.0
    s["lim"]["q_hi"] = 1.0
    s["lim"]["dq_lim"] = 2.0
    s["lim"]["cmd_lim"] = 10.0
    s["lim"]["clip"] = 10.0
    for key, value in lim.items():
        s["lim"][key] = value
    return st


def _measure(st: np.ndarray, q, dq, w, t: float) -> int:
    n = st.dtype["q_last"].shape[0]
    return sk.k_measure(
        st,
        np.asarray(q, dtype=float),
        np.asarray(dq, dtype=float),
        np.asarray(w, dtype=float),
        t,
        0.0,
        False,
        np.zeros(n),
    )


def test_fault_bits_are_the_enum() -> None:
    assert FAULT_BITS == {f.name.lower(): int(f) for f in sk.Fault}
    assert decode_faults(sk.Fault.SENSOR_JUMP | sk.Fault.SINGULAR) == ("singular", "sensor_jump")
    # the Pending bits lie above every fault bit
    assert min(int(p) for p in sk.Pending) > max(FAULT_BITS.values())
    assert sk.FAULT_MASK & int(sk.Pending.OBSERVER_RESET) == 0


@pytest.mark.parametrize("n", [6, 7])
def test_joint_checks_trip_exactly_above_the_limits(n: int) -> None:
    st = _state(n)
    zero = np.zeros(n)
    # at the limits: clear
    q = zero.copy()
    q[n - 1] = 1.0
    dq = zero.copy()
    dq[n - 1] = -2.0
    assert _measure(st, q, dq, np.zeros(6), 0.0) == 0
    # one ulp beyond, in the last joint: the bit
    q[n - 1] = np.nextafter(1.0, 2.0)
    assert _measure(st, q, zero, np.zeros(6), 0.001) == FAULT_BITS["joint_position"]
    dq[n - 1] = np.nextafter(-2.0, -3.0)
    assert _measure(st, zero, dq, np.zeros(6), 0.002) == FAULT_BITS["joint_velocity"]
    q[0] = math.nan
    assert _measure(st, q, zero, np.zeros(6), 0.003) == FAULT_BITS["state_nonfinite"]


def test_predictive_joint_limit_trips_where_the_braking_distance_reaches_the_margin() -> None:
    a = 10.0
    st = _state(6, decel=a)
    # q + q̇|q̇|/(2a) = 1 exactly at q = 0.8, q̇ = 2 (0.8 + 4/20)
    q = np.zeros(6)
    dq = np.zeros(6)
    q[2], dq[2] = 0.75, 2.0  # stops at 0.95
    assert _measure(st, q, dq, np.zeros(6), 0.0) == 0
    q[2] = 0.81  # stops at 1.01, beyond the margin
    assert _measure(st, q, dq, np.zeros(6), 0.001) == FAULT_BITS["joint_position"]


def test_sensor_jump_trips_above_force_jump_and_holds_while_the_bias_stays() -> None:
    st = _state(6, force_jump=25.0)
    z = np.zeros(6)
    w = np.zeros(6)
    assert _measure(st, z, z, w, 0.0) == 0
    w[0] = 25.0  # a change of exactly force_jump: no jump
    assert _measure(st, z, z, w, 0.001) == 0
    w[0] = 50.0 + 1e-9  # 25 N + 1 nN within one sample
    assert _measure(st, z, z, w, 0.002) == FAULT_BITS["sensor_jump"]
    # the bias stays: more than half of the jump is still in the reading
    assert _measure(st, z, z, w, 0.003) == FAULT_BITS["sensor_jump"]
    w[0] = 25.0  # back where it was before the jump (a jump back): the spike ended
    assert _measure(st, z, z, w, 0.004) == FAULT_BITS["sensor_jump"]
    assert _measure(st, z, z, w, 0.005) == 0
    # moments count with a fifth of the threshold [N m]
    w[3] = 5.0 + 1e-9
    assert _measure(st, z, z, w, 0.006) == FAULT_BITS["sensor_jump"]


def test_stale_reading_trips_at_exactly_stale_samples_and_a_stuck_clock_at_once() -> None:
    st = _state(6, stale_samples=3)
    z = np.zeros(6)
    w = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    assert _measure(st, z, z, w, 0.0) == 0  # 1st reading
    assert _measure(st, z, z, w, 0.001) == 0  # unchanged twice
    assert _measure(st, z, z, w, 0.002) == FAULT_BITS["sensor_stale"]  # three in a row
    # the same norms in rotated axes count as unchanged (a frozen sensor turned with the arm)
    w_rot = np.array([-2.0, 1.0, 3.0, -0.2, 0.1, 0.3])
    assert _measure(st, z, z, w_rot, 0.003) == FAULT_BITS["sensor_stale"]
    w[0] += 1e-3
    assert _measure(st, z, z, w, 0.004) == 0
    assert _measure(st, z, z, w * 2.0, 0.004) == FAULT_BITS["sensor_stale"]  # t did not advance


def test_command_limit_trips_exactly_above_the_limit_and_clips() -> None:
    st = _state(6)
    out = np.zeros(6)
    cmd = np.array([10.0, -10.0, 0.0, 1.0, 2.0, 3.0])
    assert sk.k_limit_command(st, cmd, out) == sk.CommandCheck.OK
    np.testing.assert_array_equal(out, cmd)
    cmd[1] = np.nextafter(-10.0, -11.0)
    assert sk.k_limit_command(st, cmd, out) == sk.CommandCheck.LIMIT
    assert out[1] == -10.0  # clipped to the clip
    cmd[4] = math.inf
    assert sk.k_limit_command(st, cmd, out) == sk.CommandCheck.NONFINITE


@pytest.mark.parametrize("n", [6, 7])
def test_sigma_min_is_the_smallest_singular_value(n: int) -> None:
    rng = np.random.default_rng(n)
    J = rng.standard_normal((6, n))
    st = sk.new_state(n)
    sigma = sk.k_singular(st, J)
    assert sigma == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1], rel=1e-9)
    assert st[0]["sigma"] == sigma
    J[2, 1] = math.nan
    assert math.isnan(sk.k_singular(st, J))


_NO_D = np.zeros((0, 0))  # k_residual's D (used for n > 6 only)


def test_model_residual_bit_trips_exactly_above_its_thresholds() -> None:
    st = sk.new_state(6)
    res = st[0]["res"]
    res["force_max"] = 10.0
    res["moment_max"] = 2.0
    res["gain"] = 20.0
    res["obs_dt"] = 0.01
    J = np.eye(6)  # w_r = r' exactly
    dq = np.zeros(6)
    r = np.array([6.0, 8.0, 0.0, 0.0, 0.0, 0.0])  # ‖f_r‖ = 10 N: at the threshold
    assert sk.k_residual(st, r, J, dq, _NO_D) == 0
    assert st[0]["residual_force"] == 10.0
    r[1] = np.nextafter(8.0, 9.0)
    assert sk.k_residual(st, r, J, dq, _NO_D) == FAULT_BITS["model_residual"]
    r = np.array([0.0, 0.0, 0.0, 0.0, np.nextafter(2.0, 3.0), 0.0])  # ‖m_r‖ just above 2 N m
    assert sk.k_residual(st, r, J, dq, _NO_D) == FAULT_BITS["model_residual"]
    # the friction dead band: a residual below the joints' Coulomb level at rest is trusted 0
    res = st[0]["res"]
    res["coulomb"] = 5.0
    res["u"] = 0.0
    res["band"] = 0.0
    r = np.full(6, 4.9)
    assert sk.k_residual(st, r, J, dq, _NO_D) == 0
    assert st[0]["residual_force"] == 0.0
    # a singular J_g: no verdict (the singularity check speaks)
    assert sk.k_residual(st, np.full(6, 100.0), np.zeros((6, 6)), dq, _NO_D) == 0


class _Hold:
    """Stand-in torque law: gravity compensation g(q) (the arm held still)."""

    command_mode = "torque"
    mode_names = ("hold",)

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    def reset(self, q, dq, t=0.0) -> None:
        pass

    def step(self, q, dq, wrench, t):
        return np.asarray(self.robot.gravity(q), dtype=float)

    def telemetry(self) -> dict:
        return {"mode": 0}


def test_model_residual_converges_like_exp_minus_KO_t_to_a_constant_external_torque() -> None:
    """A static arm (q̇ = 0) with a constant unexplained torque τ_ext = J_gᵀ w_ext: the drives
    apply g(q) − τ_ext, the F/T sensor reads nothing. The supervisor's residual wrench at the
    TCP follows ‖w_ext‖ (1 − e^(−K_O t)) to within 1 % (Tustin pole vs e^(−K_O dt_obs))."""
    n = 6
    robot = Robot.builtin(friction=JointFriction(np.zeros(n), np.zeros(n)))
    gain, every, dt = 20.0, 10, 1e-3
    cfg = SupervisorConfig(
        residual_force=1e9,
        residual_moment=1e9,
        residual_gain=gain,
        residual_every=every,
        stale_samples=None,  # the F/T reading is exactly zero throughout
    )
    J = np.asarray(robot.jacobian(Q_HOME))
    f_ext = np.array([12.0, -5.0, 9.0])
    m_ext = np.array([0.4, 0.3, -0.2])
    tau_ext = J.T @ np.concatenate((f_ext, m_ext))
    applied = np.asarray(robot.gravity(Q_HOME)) - tau_ext
    sup = SafetySupervisor(_Hold(robot), robot, cfg, torque_source=lambda: applied)
    zero = np.zeros(n)
    sup.reset(Q_HOME, zero, 0.0)
    worst = 0.0
    for k in range(1, 301):
        t = (k - 1) * dt
        sup.step(Q_HOME, zero, np.zeros(6), t)
        tel = sup.telemetry()
        if (k - 1) % every == 0 and k > 1:  # an observer update (started at sample 1)
            elapsed = (k - 1) * dt
            expect = 1.0 - math.exp(-gain * elapsed)
            worst = max(
                worst,
                abs(tel["residual_force"] / np.linalg.norm(f_ext) - expect),
                abs(tel["residual_moment"] / np.linalg.norm(m_ext) - expect),
            )
    assert worst < 0.01
    assert tel["residual_force"] == pytest.approx(np.linalg.norm(f_ext), rel=0.01)
    assert not sup.latched


def test_model_residual_latches_when_the_unexplained_force_exceeds_the_threshold() -> None:
    robot = Robot.builtin(friction=JointFriction(np.zeros(6), np.zeros(6)))
    cfg = SupervisorConfig(residual_force=10.0, residual_moment=2.0, stale_samples=None)
    J = np.asarray(robot.jacobian(Q_HOME))
    applied = np.asarray(robot.gravity(Q_HOME)) - J.T @ np.array([0, 0, 20.0, 0, 0, 0])
    sup = SafetySupervisor(_Hold(robot), robot, cfg, torque_source=lambda: applied)
    zero = np.zeros(6)
    sup.reset(Q_HOME, zero, 0.0)
    for k in range(400):
        sup.step(Q_HOME, zero, np.zeros(6), k * 1e-3)
        if sup.latched:
            break
    assert sup.fault_names == ("model_residual",)
    # 20 N against 10 N: detected after −ln(1 − 10/20)/K_O = 35 ms (+ one update period)
    assert 0.03 <= sup.events[0]["time"] <= 0.05


class _SevenJointRobot:
    """A stand-in 7-joint robot model: limits only (the checks that need J_g are off)."""

    nq = 7
    q_min = np.full(7, -2.0)
    q_max = np.full(7, 2.0)
    dq_max = np.full(7, 1.0)
    tau_max = np.full(7, 50.0)
    friction = None

    def gravity(self, q):
        return np.zeros(7)

    def mass_matrix(self, q):
        return np.eye(7)


class _Zero7:
    command_mode = "torque"

    def reset(self, q, dq, t=0.0) -> None:
        pass

    def step(self, q, dq, wrench, t):
        return np.zeros(7)

    def telemetry(self) -> dict:
        return {}


def test_supervisor_runs_with_n_joints() -> None:
    robot = _SevenJointRobot()
    cfg = SupervisorConfig(sigma_min=0.0, beta_margin=0.0, dq_ratio=1.0)
    sup = SafetySupervisor(_Zero7(), robot, cfg)
    z = np.zeros(7)
    sup.reset(z, z, 0.0)
    assert sup.step(z, z, np.zeros(6), 0.0).shape == (7,)
    assert not sup.latched
    dq = z.copy()
    dq[6] = 1.0 + 1e-9  # the 7th joint beyond q̇_max
    out = sup.step(z, dq, np.zeros(6), 0.001)
    assert sup.fault_names == ("joint_velocity",)
    assert out.shape == (7,) and np.all(np.isfinite(out))
    assert "dq[6]" in sup.last_fault_message


def test_last_jacobian_and_manifold_state_of_a_manifold_law_are_its_samples() -> None:
    """The contract's accessors: J_g and the coordinates the law computed (default None), and
    a forwarding wrapper passes them through."""
    from vfix.control.contract import ControllerAdapter, ForwardingController
    from vfix.fixtures import GuidanceFixture
    from vfix.geometry import Circle

    robot = Robot.builtin()
    sigma_r = [0.0, math.pi / 4.0, math.pi - 0.1]
    circle = Circle([0.83, 0.0, 0.9], 0.15, orientation=sigma_r)
    law = GuidanceFixture(circle, level="hard", law="kinematic").controller(robot, supervisor=False)
    q = robot.inverse_kinematics(circle.point_at(0.3), sigma_r)
    z = np.zeros(6)
    law.reset(q, z, 0.0)
    law.step(q, z, np.zeros(6), 0.001)
    np.testing.assert_allclose(law.last_jacobian, robot.jacobian(q), rtol=0, atol=1e-12)
    assert law.last_manifold_state.beta.shape == (1,)
    wrapped = ForwardingController(law)
    assert wrapped.last_jacobian is law.last_jacobian
    assert wrapped.last_manifold_state is law.last_manifold_state
    assert ControllerAdapter(_Hold(robot), robot).last_jacobian is None


class _SingularReport(_Hold):
    """A law that reports a rank-deficient J_g for its sample (the robot's is regular)."""

    def __init__(self, robot: Robot) -> None:
        super().__init__(robot)
        self.J = np.asarray(robot.jacobian(Q_HOME), dtype=float).copy()
        self.J[:, 5] = 0.0  # σ_min = 0


def test_the_supervisor_takes_sigma_min_from_the_laws_jacobian() -> None:
    from vfix.control.contract import ControllerBase

    class Law(_SingularReport, ControllerBase):
        @property
        def last_jacobian(self):
            return self.J

    robot = Robot.builtin()
    cfg = SupervisorConfig(stale_samples=None)
    z = np.zeros(6)
    bare = SafetySupervisor(_Hold(robot), robot, cfg)  # no J of its own: the robot model's
    bare.reset(Q_HOME, z, 0.0)
    bare.step(Q_HOME, z, np.zeros(6), 0.0)
    assert bare.telemetry()["sigma_min"] == pytest.approx(
        np.linalg.svd(robot.jacobian(Q_HOME), compute_uv=False)[-1], rel=1e-9
    )
    assert not bare.latched
    sup = SafetySupervisor(Law(robot), robot, cfg)
    sup.reset(Q_HOME, z, 0.0)
    sup.step(Q_HOME, z, np.zeros(6), 0.0)
    assert sup.fault_names == ("singular",)
    assert sup.telemetry()["sigma_min"] < 1e-12


def test_surface_ratio_is_min_beta1_over_E_and_beta2_over_EG_minus_F2() -> None:
    """The compiled feasibility ratio of a surface law uses the surface's first fundamental
    form at θ* (the same numbers as Surface.derivatives)."""
    from vfix.geometry import Paraboloid
    from vfix.geometry.kernels import SURFACE_WK_SIZE, surface_arrays

    surface = Paraboloid([0.8, 0.0, 0.5], [0.0, 0.0, 1.0], 3.0)
    prm, kind, _bounds = surface_arrays(surface)
    theta = np.array([0.07, -0.04])
    d1 = np.asarray(surface.derivatives(theta).d1)
    E, F, G = d1[0] @ d1[0], d1[0] @ d1[1], d1[1] @ d1[1]
    for beta in (np.array([0.9 * E, 0.2 * (E * G - F * F)]), np.array([0.1 * E, E * G - F * F])):
        ratio = sk.k_surface_ratio(
            prm, kind, theta, beta, np.zeros((15, 3)), np.zeros(SURFACE_WK_SIZE)
        )
        assert ratio == pytest.approx(min(beta[0] / E, beta[1] / (E * G - F * F)), rel=1e-12)


def test_model_residual_on_a_7_joint_arm_detects_an_unexplained_tcp_force() -> None:
    """n = 7 (the built-in redundant arm): J_g (6, 7), the residual wrench by least squares;
    20 N unexplained at the TCP against a 10 N threshold latches ``model_residual`` alone."""
    robot = Robot.builtin("vfix7")
    n = robot.nq
    assert n == 7
    q = 0.5 * (np.asarray(robot.q_min) + np.asarray(robot.q_max))
    J = np.asarray(robot.jacobian(q))
    applied = np.asarray(robot.gravity(q)) - J.T @ np.array([0.0, 0.0, 20.0, 0.0, 0.0, 0.0])
    cfg = SupervisorConfig(residual_force=10.0, residual_moment=2.0, stale_samples=None)
    sup = SafetySupervisor(_Hold(robot), robot, cfg, torque_source=lambda: applied)
    z = np.zeros(n)
    sup.reset(q, z, 0.0)
    for k in range(300):
        out = sup.step(q, z, np.zeros(6), k * 1e-3)
        if sup.latched:
            break
    assert sup.fault_names == ("model_residual",)
    assert out.shape == (n,) and np.all(np.isfinite(out))
    assert 0.03 <= sup.events[0]["time"] <= 0.1
    assert sup.telemetry()["residual_force"] > 10.0


def test_the_residual_of_a_redundant_arm_is_its_task_space_part() -> None:
    """n = 7: w_r = Λ J_g D⁻¹ r' (the dynamically consistent map): a joint torque J_gᵀ f of a
    TCP wrench f maps back to f, a torque in the dynamically consistent null space maps to 0
    (no verdict however large it is)."""
    rng = np.random.default_rng(7)
    J = rng.normal(size=(6, 7))
    A = rng.normal(size=(7, 7))
    D = A @ A.T + 7.0 * np.eye(7)  # symmetric positive definite
    st = sk.new_state(7)
    res = st[0]["res"]
    res["force_max"] = 10.0
    res["moment_max"] = 2.0
    res["gain"] = 20.0
    res["obs_dt"] = 0.01
    dq = np.zeros(7)
    f = np.array([3.0, -4.0, 12.0, 0.5, -1.0, 2.5])  # ‖f‖ 13 N, ‖m‖ 2.8 N m
    assert sk.k_residual(st, J.T @ f, J, dq, D) == FAULT_BITS["model_residual"]
    assert st[0]["residual_force"] == pytest.approx(13.0, rel=1e-9)
    assert st[0]["residual_moment"] == pytest.approx(np.linalg.norm(f[3:]), rel=1e-9)
    # a null-space torque (I − J_gᵀ J̄ᵀ) τ, J̄ = D⁻¹ J_gᵀ Λ: 0 at the TCP, no verdict
    Dinv = np.linalg.inv(D)
    Jbar = Dinv @ J.T @ np.linalg.inv(J @ Dinv @ J.T)
    tau = (np.eye(7) - J.T @ Jbar.T) @ rng.normal(scale=50.0, size=7)
    assert np.linalg.norm(tau) > 20.0
    assert sk.k_residual(st, tau, J, dq, D) == 0
    assert st[0]["residual_force"] == pytest.approx(0.0, abs=1e-9)
    assert st[0]["residual_moment"] == pytest.approx(0.0, abs=1e-9)
    # the least-squares map (J_g J_gᵀ)⁻¹ J_g would have attributed it to the TCP
    assert np.linalg.norm(np.linalg.solve(J @ J.T, J @ tau)[:3]) > 1.0
