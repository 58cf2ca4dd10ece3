"""Redundancy resolution (vfix.control.redundancy): the one algorithm, the posture kernels and
the NullSpace parameters.

nb_resolve against the closed form and numpy's least squares on random full-rank Ĵ (6, 7) and
SPD D; the task equation holds for any secondary task; the dynamically consistent projection
produces no task acceleration (Ĵ D⁻¹ N̄ᵀ τ0 = 0); the posture kernels are the gradient of the
posture energy (finite differences) with the right signs.
"""

from __future__ import annotations

import numpy as np
import pytest

from test_control_laws import designed_sampled_response
from vfix.control.redundancy import (
    NullSpace,
    nb_posture_torque,
    nb_posture_velocity,
    nb_resolve,
    nb_resolve_factored,
    nb_resolve_metric,
    nb_resolve_velocity,
    nb_task_factor,
    nb_task_factor_of,
    null_space_dtype,
    null_space_record,
)
from vfix.errors import ConfigurationError

N = 7


def _random_problem(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(6, N))
    A = rng.normal(size=(N, N))
    D = A @ A.T + 0.3 * np.eye(N)
    a = rng.normal(size=6)
    x0 = rng.normal(size=N)
    return J, D, a, x0


def _resolve(J: np.ndarray, W: np.ndarray, a: np.ndarray, x0: np.ndarray) -> np.ndarray:
    x = np.empty(J.shape[1])
    assert nb_resolve(J, W, a, x0, x)
    return x


@pytest.mark.parametrize("seed", range(5))
def test_resolve_matches_closed_form(seed: int) -> None:
    J, D, a, x0 = _random_problem(seed)
    x = _resolve(J, D, a, x0)
    Di = np.linalg.inv(D)
    ref = x0 + Di @ J.T @ np.linalg.solve(J @ Di @ J.T, a - J @ x0)
    np.testing.assert_allclose(x, ref, rtol=1e-10, atol=1e-10)
    # the task equation for any secondary task
    np.testing.assert_allclose(J @ x, a, atol=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_resolve_identity_weight_is_projected_least_squares(seed: int) -> None:
    J, _D, a, x0 = _random_problem(seed)
    x = _resolve(J, np.eye(N), a, x0)
    # minimum-norm solution of J x = a (lstsq) plus the null-space projection of x0
    x_mn = np.linalg.lstsq(J, a, rcond=None)[0]
    P = np.eye(N) - np.linalg.pinv(J) @ J
    np.testing.assert_allclose(x, x_mn + P @ x0, rtol=1e-10, atol=1e-10)
    # with x0 = 0 it is the least-norm solution itself
    np.testing.assert_allclose(_resolve(J, np.eye(N), a, np.zeros(N)), x_mn, atol=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_dynamically_consistent_null_torque_makes_no_task_acceleration(seed: int) -> None:
    J, D, a, _x0 = _random_problem(seed)
    tau0 = np.random.default_rng(100 + seed).normal(size=N) * 10.0
    x_with = _resolve(J, D, a, np.linalg.solve(D, tau0))
    x_without = _resolve(J, D, a, np.zeros(N))
    # D q̈ = Ĵᵀ Λ a + N̄ᵀ τ0: the difference is N̄ᵀ τ0, and Ĵ D⁻¹ N̄ᵀ τ0 = 0
    null_torque = D @ (x_with - x_without)
    assert np.linalg.norm(null_torque) > 1e-3 * np.linalg.norm(tau0)
    np.testing.assert_allclose(J @ np.linalg.solve(D, null_torque), 0.0, atol=1e-9)
    Lam = np.linalg.inv(J @ np.linalg.solve(D, J.T))
    Nbar_T = np.eye(N) - J.T @ Lam @ J @ np.linalg.inv(D)
    np.testing.assert_allclose(null_torque, Nbar_T @ tau0, rtol=1e-8, atol=1e-8)


def test_resolve_square_is_the_inverse() -> None:
    rng = np.random.default_rng(3)
    J = rng.normal(size=(6, 6))
    a = rng.normal(size=6)
    x = np.empty(6)
    assert nb_resolve(J, np.eye(6), a, rng.normal(size=6), x)
    np.testing.assert_allclose(x, np.linalg.solve(J, a), rtol=1e-9, atol=1e-10)


def test_resolve_reports_rank_loss() -> None:
    J, D, a, x0 = _random_problem(0)
    J[5] = J[4]  # rank 5
    x = np.empty(N)
    assert not nb_resolve(J, D, a, x0, x)
    W = -np.eye(N)  # not positive definite
    J2, _D, _a, _x0 = _random_problem(1)
    assert not nb_resolve(J2, W, a, x0, x)


def _record(ns: NullSpace, q_reset: np.ndarray) -> np.ndarray:
    lo = -2.0 * np.ones(N)
    hi = 2.0 * np.ones(N)
    return null_space_record(ns, N, lo, hi, q_reset)


def test_posture_torque_is_minus_energy_gradient_plus_damping() -> None:
    rng = np.random.default_rng(7)
    ns = NullSpace(
        rest_posture=rng.uniform(-1, 1, N),
        stiffness=np.linspace(5, 20, N),
        damping=3.0,
        limit_margin=0.3,
        limit_stiffness=40.0,
        velocity_limit=1e3,  # the unlimited q̇0 (the limit has its own test)
    )
    rec = _record(ns, np.zeros(N))[0]
    qr, k = rec["q_rest"], rec["k"]

    def energy(q: np.ndarray) -> float:
        pen = np.maximum(0.0, (-2.0 + 0.3) - q) + np.maximum(0.0, q - (2.0 - 0.3))
        return 0.5 * np.sum(k * (qr - q) ** 2) + 0.5 * 40.0 * np.sum(pen**2)

    for q in (rng.uniform(-1.5, 1.5, N), np.array([1.9, -1.85, 0.0, 1.0, -1.0, 1.75, -1.95])):
        tau = np.empty(N)
        nb_posture_torque(rec, q, np.zeros(N), tau)
        h = 1e-6
        grad = np.array([(energy(q + h * e) - energy(q - h * e)) / (2 * h) for e in np.eye(N)])
        np.testing.assert_allclose(tau, -grad, rtol=1e-6, atol=1e-6)
        assert rec["e_norm"] == pytest.approx(np.linalg.norm(qr - q))
        # damping opposes the joint velocity
        dq = rng.normal(size=N)
        tau_d = np.empty(N)
        nb_posture_torque(rec, q, dq, tau_d)
        np.testing.assert_allclose(tau_d - tau, -3.0 * dq, rtol=1e-12, atol=1e-12)
        # the velocity law: the same spring over the same damping
        dq0 = np.empty(N)
        nb_posture_velocity(rec, q, dq0)
        np.testing.assert_allclose(dq0, tau / 3.0, rtol=1e-12, atol=1e-12)


def test_limit_spring_pushes_away_from_the_limits() -> None:
    ns = NullSpace(stiffness=0.0, limit_margin=0.2, limit_stiffness=50.0)
    rec = _record(ns, np.zeros(N))[0]
    q = np.array([-1.95, 1.95, 0.0, -1.85, 1.85, -1.7, 1.7])
    tau = np.empty(N)
    nb_posture_torque(rec, q, np.zeros(N), tau)
    assert tau[0] > 0 and tau[3] > 0  # near the lower limit: pushed up
    assert tau[1] < 0 and tau[4] < 0  # near the upper limit: pushed down
    np.testing.assert_array_equal(tau[[2, 5, 6]], 0.0)  # outside the margin: nothing
    assert tau[0] == pytest.approx(50.0 * 0.15)


def test_rest_posture_defaults_to_the_reset_configuration() -> None:
    q_reset = np.linspace(-0.5, 0.5, N)
    rec = _record(NullSpace(), q_reset)
    np.testing.assert_array_equal(rec["q_rest"][0], q_reset)
    assert rec["active"][0] == 1.0
    np.testing.assert_array_equal(rec["w_vel"][0], 6.0 * np.eye(N))  # diag(B_n)
    assert null_space_record(NullSpace(), 6, -np.ones(6), np.ones(6), np.zeros(6))["active"] == 0
    assert null_space_dtype(N) is null_space_dtype(N)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"stiffness": -1.0}, "stiffness"),
        ({"damping": 0.0}, "damping"),
        ({"damping": [1.0, float("nan")]}, "damping"),
        ({"limit_margin": -0.1}, "limit_margin"),
        ({"limit_stiffness": [1.0, 2.0]}, "limit_stiffness"),
        ({"rest_posture": [[0.0]]}, "rest_posture"),
        ({"rest_posture": "elbow up"}, "rest_posture"),
        ({"velocity_limit": 0.0}, "velocity_limit"),
        ({"velocity_limit": -1.0}, "velocity_limit"),
        ({"velocity_limit": float("inf")}, "velocity_limit"),
        ({"velocity_limit": [1.0, float("nan")]}, "velocity_limit"),
    ],
)
def test_bad_parameters_are_refused_by_name(kwargs: dict, name: str) -> None:
    with pytest.raises(ConfigurationError, match=name) as info:
        NullSpace(**kwargs)
    assert info.value.name == name


@pytest.mark.parametrize("seed", range(5))
def test_resolve_metric_is_resolve_with_g_and_returns_w_x(seed: int) -> None:
    """nb_resolve_metric(g = W x0) is nb_resolve(x0) and writes W x, for a full W (D) and a
    diagonal one (the velocity laws' B_n)."""
    J, D, a, x0 = _random_problem(seed)
    x, wx = np.empty(N), np.empty(N)
    assert nb_resolve_metric(J, D, a, D @ x0, x, wx)
    np.testing.assert_allclose(x, _resolve(J, D, a, x0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(wx, D @ x, rtol=1e-12, atol=1e-12)
    W = np.diag(np.random.default_rng(seed).uniform(0.5, 20.0, N))
    xd = np.empty(N)
    assert nb_resolve_metric(J, W, a, W @ x0, xd, wx)
    np.testing.assert_allclose(xd, _resolve(J, W, a, x0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(wx, W @ xd, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n", [7, 9])
def test_task_factor_spans_the_null_space_and_is_kept_per_jacobian(n: int) -> None:
    """nb_task_factor: P Ĵᵀ = L U (checked by multiplying out) and Z (n, n − 6) of full column
    rank with Ĵ Z = 0; nb_task_factor_of factors a Ĵ once into the record and refactors for any
    other Ĵ (one changed entry): the resolutions on the record's factorization equal
    nb_resolve_metric's for both Ĵ."""
    rng = np.random.default_rng(n)
    J = rng.normal(size=(6, n))
    lu, perm, z = np.empty((n, 6)), np.empty(n), np.empty((n, n - 6))
    assert nb_task_factor(J, lu, perm, z)
    L = np.tril(lu, -1) + np.eye(n, 6)
    U = np.triu(lu[:6])
    np.testing.assert_allclose(L @ U, J.T[perm.astype(int)], atol=1e-12)
    np.testing.assert_allclose(J @ z, 0.0, atol=1e-12)
    assert np.linalg.matrix_rank(z) == n - 6
    rec = null_space_record(NullSpace(), n, np.full(n, -3.0), np.full(n, 3.0), np.zeros(n))[0]
    assert rec["task_ok"] == 0.0
    A = rng.normal(size=(n, n))
    W = A @ A.T + 0.3 * np.eye(n)
    a, g = rng.normal(size=6), rng.normal(size=n)
    for J_k in (J, J + np.eye(6, n, 2) * 1e-3):
        assert nb_task_factor_of(rec, J_k)
        assert rec["task_ok"] == 1.0 and np.array_equal(rec["task_J"], J_k)
        lu_k = rec["task_lu"].copy()
        assert nb_task_factor_of(rec, J_k)  # kept: the same factorization
        assert np.array_equal(rec["task_lu"], lu_k)
        x, wx, x_ref, wx_ref = (np.empty(n) for _ in range(4))
        assert nb_resolve_factored(rec["task_lu"], rec["task_perm"], rec["task_z"], W, a, g, x, wx)
        assert nb_resolve_metric(J_k, W, a, g, x_ref, wx_ref)
        assert np.array_equal(x, x_ref) and np.array_equal(wx, wx_ref)
        np.testing.assert_allclose(J_k @ x, a, atol=1e-10)
    J_bad = J.copy()
    J_bad[5] = J_bad[4]  # rank 5: refused, and the record no longer claims a factorization
    assert not nb_task_factor_of(rec, J_bad)
    assert rec["task_ok"] == 0.0


def test_resolve_when_the_first_six_columns_are_singular() -> None:
    """Ĵ of full row rank whose first six columns are singular (a 7-joint arm's joints 1-6 at
    a singularity that joint 7 removes): the pivoting of Ĵᵀ picks the regular columns."""
    J, D, a, x0 = _random_problem(4)
    J[:, 3] = J[:, 0]  # columns 0..5 of rank 5, all seven of rank 6
    x = _resolve(J, D, a, x0)
    np.testing.assert_allclose(J @ x, a, atol=1e-10)
    Di = np.linalg.inv(D)
    ref = x0 + Di @ J.T @ np.linalg.solve(J @ Di @ J.T, a - J @ x0)
    np.testing.assert_allclose(x, ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("limit", [0.4, [0.2, 0.5, 1.0, 0.3, 2.0, 0.25, 0.6]])
def test_posture_velocity_is_limited_keeping_its_direction(limit: float | list) -> None:
    """|q̇0_i| <= velocity_limit_i for a far-off rest posture and the joint-limit spring, q̇0 a
    positive multiple of the unlimited one (the descent direction kept), the unlimited value
    bit for bit inside the limit; the resolved velocity keeps its task part (Ĵ q̇ = v)."""
    rng = np.random.default_rng(11)
    lim = np.broadcast_to(np.asarray(limit, dtype=float), (N,))
    kw = {"stiffness": 15.0, "damping": 6.0, "limit_margin": 0.3, "limit_stiffness": 50.0}
    q_rest = rng.uniform(-1.5, 1.5, N)
    far = _record(NullSpace(rest_posture=q_rest, velocity_limit=limit, **kw), np.zeros(N))[0]
    free = _record(NullSpace(rest_posture=q_rest, velocity_limit=1e6, **kw), np.zeros(N))[0]
    J = rng.normal(size=(6, N))
    v = rng.normal(size=6)
    limited = 0
    for q in [rng.uniform(-1.9, 1.9, N) for _ in range(20)] + [np.full(N, 1.95)]:
        dq0, ref = np.empty(N), np.empty(N)
        nb_posture_velocity(far, q, dq0)
        nb_posture_velocity(free, q, ref)
        assert np.all(np.abs(dq0) <= lim * (1.0 + 1e-15))
        np.testing.assert_array_equal(far["x0"], dq0)  # telemetry: the limited q̇0
        if np.all(np.abs(ref) <= lim):
            np.testing.assert_array_equal(dq0, ref)
        else:
            limited += 1
            s = (dq0 @ ref) / (ref @ ref)
            assert 0.0 < s < 1.0
            np.testing.assert_allclose(dq0, s * ref, rtol=1e-14, atol=1e-15)
            assert np.max(np.abs(dq0) / lim) == pytest.approx(1.0, rel=1e-14)
        x = _resolve(J, far["w_vel"], v, dq0)
        np.testing.assert_allclose(J @ x, v, rtol=1e-12, atol=1e-12)
        xk = np.zeros(N)  # the velocity laws' entry: W = diag(B_n)
        assert nb_resolve_velocity(far, J, v, dq0, xk)
        np.testing.assert_allclose(xk, x, rtol=1e-12, atol=1e-12)
    assert limited > 0  # the far-off rest posture did saturate


def test_record_checks_against_the_robot() -> None:
    lo, hi = -2.0 * np.ones(N), 2.0 * np.ones(N)
    with pytest.raises(ConfigurationError, match="n = 7"):
        null_space_record(NullSpace(stiffness=[1.0] * 6), N, lo, hi, np.zeros(N))
    with pytest.raises(ConfigurationError, match="rest_posture"):
        null_space_record(NullSpace(rest_posture=np.zeros(6)), N, lo, hi, np.zeros(N))
    with pytest.raises(ConfigurationError, match=r"rest_posture\[2\]"):
        null_space_record(NullSpace(rest_posture=[0, 0, 2.5, 0, 0, 0, 0]), N, lo, hi, np.zeros(N))
    with pytest.raises(ConfigurationError, match="limit_margin"):
        null_space_record(NullSpace(limit_margin=2.0), N, lo, hi, np.zeros(N))


# ============================================================ the laws on the 7-joint arm
SIG7 = np.array([0.0, 0.0, np.pi])  # tool pointing down
CENTRE7 = np.array([0.45, 0.0, 0.4])
RADIUS7 = 0.1
DT = 1e-3


@pytest.fixture(scope="module")
def robot7():  # type: ignore[no-untyped-def]
    from vfix.robot import Robot
    from vfix.robot.friction import JointFriction

    return Robot.builtin(name="vfix7", friction=JointFriction(np.zeros(N), np.zeros(N)))


@pytest.fixture(scope="module")
def robot6():  # type: ignore[no-untyped-def]
    from vfix.robot import Robot
    from vfix.robot.friction import JointFriction

    return Robot.builtin(friction=JointFriction(np.zeros(6), np.zeros(6)))


def _circle7():  # type: ignore[no-untyped-def]
    from vfix.geometry import Circle

    return Circle(CENTRE7, RADIUS7, orientation=SIG7)


def _start7(robot7, theta: float, radial: float, up: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    u = np.array([np.cos(theta), np.sin(theta), 0.0])
    p = CENTRE7 + (RADIUS7 + radial) * u + np.array([0.0, 0.0, up])
    return robot7.inverse_kinematics(p, SIG7, q0=robot7.q_home, min_limit_margin=0.1)


def _self_motion(robot7, q: np.ndarray, angle: float, steps: int = 30) -> np.ndarray:  # type: ignore[no-untyped-def]
    """A configuration with the same TCP pose as ``q``, ``angle`` [rad] along the arm's
    self-motion (the null space of J_g), polished by Gauss-Newton on the pose."""
    from scipy.spatial.transform import Rotation

    p0, R0 = robot7.fk(q)
    q = q.copy()
    prev = None
    for _ in range(steps):
        n_vec = np.linalg.svd(robot7.jacobian(q))[2][-1]
        if (prev is None and n_vec[0] < 0) or (prev is not None and n_vec @ prev < 0):
            n_vec = -n_vec
        prev = n_vec
        q = q + (angle / steps) * n_vec
        for _ in range(3):
            p, R = robot7.fk(q)
            w = Rotation.from_matrix(R0 @ R.T).as_rotvec()
            q = q + np.linalg.pinv(robot7.jacobian(q)) @ np.concatenate([p0 - p, w])
    return q


def test_seven_joint_commands_solve_the_task_equations_exactly(robot7) -> None:  # type: ignore[no-untyped-def]
    from vfix.control import DynamicPFC, KinematicPFC

    q = _start7(robot7, 0.3, 0.004, 0.003)
    rng = np.random.default_rng(5)
    dq = 0.05 * rng.normal(size=N)
    rest = q + np.array([0.2, 0.0, -0.2, 0.0, 0.0, 0.0, 0.1])
    wrench = np.array([3.0, -2.0, 1.0, 0.1, 0.2, -0.1])
    kin = KinematicPFC(robot7, _circle7(), null_space=NullSpace(rest_posture=rest))
    kin.reset(q, dq, 0.0)
    cmd = kin.step(q, dq, wrench, 0.0)
    tel = kin.telemetry()
    # q̇_ref = Ĵ⁺ v + (I − Ĵ⁺Ĵ) q̇0: the task rows are v exactly, the rest the posture velocity
    J_hat = np.asarray(kin._ms.J_hat)
    np.testing.assert_allclose(J_hat @ cmd, tel["v"], atol=1e-10)
    P = np.eye(N) - np.linalg.pinv(J_hat) @ J_hat
    np.testing.assert_allclose(P @ cmd, P @ tel["null_task"], atol=1e-10)
    assert np.linalg.norm(P @ tel["null_task"]) > 1e-3
    assert tel["posture_error"][0] == pytest.approx(np.linalg.norm(rest - q))

    dyn = DynamicPFC(robot7, _circle7(), null_space=NullSpace(rest_posture=rest))
    dyn.reset(q, dq, 0.0)
    tau = dyn.step(q, dq, wrench, 0.0)
    tel = dyn.telemetry()
    rs, ms = robot7.compute(q, dq), dyn._ms
    J_hat = np.asarray(ms.J_hat)
    # the resulting acceleration q̈ = D⁻¹(τ − n + J_gᵀ f) meets Ĵ q̈ = v − J̇̂ q̇ exactly ...
    fric = tel["tau_friction"] + tel["tau_disturbance"]  # the friction stage's additions
    qdd = np.linalg.solve(rs.D, tau - fric - rs.n + rs.J.T @ wrench)
    np.testing.assert_allclose(J_hat @ qdd, tel["v"] - np.asarray(ms.Jdot_hat_qdot), atol=1e-8)
    # ... and the posture torque enters through N̄ᵀ only
    Lam = np.linalg.inv(J_hat @ np.linalg.solve(rs.D, J_hat.T))
    Nbar_T = np.eye(N) - J_hat.T @ Lam @ J_hat @ np.linalg.inv(rs.D)
    task = J_hat.T @ Lam @ (tel["v"] - np.asarray(ms.Jdot_hat_qdot))
    np.testing.assert_allclose(
        tau - fric, rs.n - rs.J.T @ wrench + task + Nbar_T @ tel["null_task"], atol=1e-8
    )


def test_six_joint_command_is_the_square_law(robot6) -> None:  # type: ignore[no-untyped-def]
    from vfix.control import KinematicPFC
    from vfix.geometry import Circle

    sig = np.array([0.0, np.pi / 4, np.pi - 0.1])
    ctl = KinematicPFC(robot6, Circle([0.83, 0.0, 0.9], 0.15, orientation=sig))
    q = robot6.inverse_kinematics(np.array([0.985, 0.01, 0.9]), sig)
    dq = np.full(6, 0.01)
    ctl.reset(q, dq, 0.0)
    cmd = ctl.step(q, dq, np.zeros(6), 0.0)
    square = np.linalg.solve(ctl._ms.J_hat, ctl.telemetry()["v"])
    np.testing.assert_allclose(cmd, square, rtol=1e-12)
    assert ctl.null_space is None and ctl.rest_posture is None
    assert "posture_error" not in ctl.telemetry()
    with pytest.raises(ConfigurationError, match=r"6-joint robot.*null_space") as info:
        KinematicPFC(robot6, Circle([0.83, 0.0, 0.9], 0.15), null_space=NullSpace())
    assert info.value.name == "null_space"


def test_seven_joint_law_checks_its_null_space(robot7) -> None:  # type: ignore[no-untyped-def]
    from vfix.control import DynamicSFC, KinematicPFC
    from vfix.geometry import Plane

    with pytest.raises(ConfigurationError, match="null_space must be"):
        KinematicPFC(robot7, _circle7(), null_space={"stiffness": 3.0})
    with pytest.raises(ConfigurationError, match="n = 7"):
        DynamicSFC(robot7, Plane(CENTRE7, [0, 0, 1.0]), null_space=NullSpace(damping=[1.0] * 6))
    ctl = KinematicPFC(robot7, _circle7())
    assert ctl.null_space == NullSpace()
    q = _start7(robot7, 0.0, 0.0, 0.0)
    ctl.reset(q, np.zeros(N), 0.0)
    np.testing.assert_array_equal(ctl.rest_posture, q)  # the posture at reset


DEFAULT_K = NullSpace().stiffness


def test_dynamic_pfc_on_the_plant_seven_joints_task_error_as_designed_posture_returns(
    robot7,
) -> None:  # type: ignore[no-untyped-def]
    """MuJoCo plant of vfix7 (torque mode, no friction): ξ follows the designed third-order
    response within 1 % while the null space, started 0.3 rad along the self-motion from its
    rest posture, returns: the posture energy ½ e_qᵀ K e_q decreases monotonically."""
    from vfix.control import DynamicGains, DynamicPFC
    from vfix.sim.plant import MujocoPlant, PlantConfig

    q0 = _start7(robot7, 0.4, 0.006, 0.008)
    rest = _self_motion(robot7, q0, 0.3)
    np.testing.assert_allclose(robot7.output(rest), robot7.output(q0), atol=1e-9)
    ctl = DynamicPFC(
        robot7,
        _circle7(),
        transversal="hard",
        orientation="hard",
        null_space=NullSpace(rest_posture=rest),
    )
    plant = MujocoPlant.builtin(PlantConfig(command_mode="torque", friction=False), name="vfix7")
    plant.reset(q0)
    m = plant.measure()
    ctl.reset(m.q, m.dq, m.t)
    xi, energy = [], []
    for _ in range(500):
        m = plant.measure()
        tau = ctl.step(m.q, m.dq, np.zeros(6), m.t)
        xi.append(ctl.telemetry()["xi"])
        e_q = rest - m.q
        energy.append(0.5 * DEFAULT_K * e_q @ e_q)
        plant.step(tau, np.zeros(6))
    xi = np.array(xi)
    gains = DynamicGains.paper().a_xi
    for j in range(2):
        assert abs(xi[0, j]) > 5e-3
        designed = designed_sampled_response(gains, xi[0, j], len(xi))
        assert np.max(np.abs(xi[:, j] - designed)) < 0.01 * abs(xi[0, j])
    energy = np.array(energy)
    assert energy[0] > 0.5 * DEFAULT_K * 0.29**2
    assert np.all(np.diff(energy) <= 1e-12)
    assert energy[-1] < 0.2 * energy[0]


def test_kinematic_pfc_seven_joints_task_error_decays_like_exp_posture_returns(robot7) -> None:  # type: ignore[no-untyped-def]
    """q̇ = q̇_ref held over dt (exact, as the 6-joint tests): ξ decays like e^(−a_ξ t) within
    1 % while the posture error, 0.3 rad along the self-motion, decays at K_n / B_n."""
    from vfix.control import KinematicGains, KinematicPFC

    q = q_start = _start7(robot7, 0.4, 0.006, 0.008)
    rest = _self_motion(robot7, q, 0.3)
    ns = NullSpace(rest_posture=rest)
    ctl = KinematicPFC(robot7, _circle7(), null_space=ns)
    dq = np.zeros(N)
    ctl.reset(q, dq, 0.0)
    xi, pe = [], []
    for k in range(1000):
        u = ctl.step(q, dq, np.zeros(6), k * DT)
        tel = ctl.telemetry()
        xi.append(tel["xi"])
        pe.append(tel["posture_error"][0])
        q = q + DT * u
        dq = u
    xi = np.array(xi)
    t = np.arange(len(xi)) * DT
    a = KinematicGains.paper_table6().a_xi
    for j in range(2):
        assert np.max(np.abs(xi[:, j] - xi[0, j] * np.exp(-a * t))) < 0.01 * abs(xi[0, j])
    pe = np.array(pe)
    assert pe[0] == pytest.approx(np.linalg.norm(rest - q_start))
    assert np.all(np.diff(pe[50:]) < 0.0)
    # a self-motion error decays at about K_n / B_n (the massless spring-damper; slower by
    # the curvature of the self-motion manifold: the chord q_r − q is not all in the null
    # space of Ĵ): e^(−2.5) ≈ 0.08 after 1 s, less than 0.25 here
    assert pe[-1] < 0.25 * pe[0]
    # a rest posture the task does not allow (here: the start posture itself while the task
    # moves) only pulls within the null space: the same ξ
    ctl0 = KinematicPFC(robot7, _circle7(), null_space=NullSpace(rest_posture=q_start))
    q, dq = q_start.copy(), np.zeros(N)
    ctl0.reset(q, dq, 0.0)
    xi0 = []
    for k in range(300):
        u = ctl0.step(q, dq, np.zeros(6), k * DT)
        xi0.append(ctl0.telemetry()["xi"])
        q, dq = q + DT * u, u
    np.testing.assert_allclose(np.array(xi0), xi[:300], atol=1e-4 * np.abs(xi[0]).max())


@pytest.mark.parametrize("seed", range(5))
def test_velocity_weight_keeps_the_posture_gradient_a_descent_direction(seed: int) -> None:
    """With per-joint dampings B_n the velocity laws project q̇0 = −B_n⁻¹ ∇V in the metric
    W = B_n (the record's ``w_vel``): ∇Vᵀ x ≤ 0 for the null-space part x of the command."""
    rng = np.random.default_rng(200 + seed)
    J = rng.normal(size=(6, N))
    b = rng.uniform(0.5, 20.0, N)
    rec = null_space_record(NullSpace(damping=b), N, -np.ones(N), np.ones(N), np.zeros(N))[0]
    W = rec["w_vel"]
    np.testing.assert_array_equal(W, np.diag(b))
    for _ in range(20):
        dq0 = rng.normal(size=N)
        grad = -b * dq0  # ∇V = −B_n q̇0
        x = _resolve(J, W, np.zeros(6), dq0)
        np.testing.assert_allclose(J @ x, 0.0, atol=1e-10)
        assert grad @ x <= 1e-12 * np.linalg.norm(grad) * np.linalg.norm(x)


def test_surface_laws_seven_joints_transversal_error_as_designed(robot7) -> None:  # type: ignore[no-untyped-def]
    """The SFC pair on a plane: dynamic SFC on the MuJoCo vfix7 plant (designed third-order
    response within 1 %), kinematic SFC with q̇ = q̇_ref (e^(−a_ξ t) within 1 %), both with a
    0.3 rad self-motion posture error at the start that decreases."""
    from vfix.control import DynamicGains, DynamicSFC, KinematicGains, KinematicSFC
    from vfix.geometry import Plane
    from vfix.sim.plant import MujocoPlant, PlantConfig

    plane = Plane([0.45, 0.0, 0.35], [0.0, 0.0, 1.0], orientation=SIG7)
    q0 = robot7.inverse_kinematics(
        np.array([0.47, 0.03, 0.356]), SIG7, q0=robot7.q_home, min_limit_margin=0.1
    )
    rest = _self_motion(robot7, q0, 0.3)
    ns = NullSpace(rest_posture=rest)

    dyn = DynamicSFC(robot7, plane, transversal="hard", orientation="hard", null_space=ns)
    plant = MujocoPlant.builtin(PlantConfig(command_mode="torque", friction=False), name="vfix7")
    plant.reset(q0)
    m = plant.measure()
    dyn.reset(m.q, m.dq, m.t)
    xi, pe = [], []
    for _ in range(400):
        m = plant.measure()
        tau = dyn.step(m.q, m.dq, np.zeros(6), m.t)
        tel = dyn.telemetry()
        xi.append(tel["xi"][0])
        pe.append(tel["posture_error"][0])
        plant.step(tau, np.zeros(6))
    xi = np.array(xi)
    assert abs(xi[0]) > 5e-3
    designed = designed_sampled_response(DynamicGains.paper().a_xi, xi[0], len(xi))
    assert np.max(np.abs(xi - designed)) < 0.01 * abs(xi[0])
    assert pe[-1] < 0.7 * pe[0]

    kin = KinematicSFC(robot7, plane, null_space=ns)
    q, dq = q0.copy(), np.zeros(N)
    kin.reset(q, dq, 0.0)
    xi, pe = [], []
    for k in range(400):
        u = kin.step(q, dq, np.zeros(6), k * DT)
        tel = kin.telemetry()
        xi.append(tel["xi"][0])
        pe.append(tel["posture_error"][0])
        q, dq = q + DT * u, u
    xi = np.array(xi)
    t = np.arange(len(xi)) * DT
    a = KinematicGains.paper_table6().a_xi
    assert np.max(np.abs(xi - xi[0] * np.exp(-a * t))) < 0.01 * abs(xi[0])
    assert pe[-1] < 0.7 * pe[0]
