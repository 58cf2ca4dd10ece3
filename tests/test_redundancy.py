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

from vfix.control.redundancy import (
    NullSpace,
    nb_posture_torque,
    nb_posture_velocity,
    nb_resolve,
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
    np.testing.assert_array_equal(rec["eye"][0], np.eye(N))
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
    ],
)
def test_bad_parameters_are_refused_by_name(kwargs: dict, name: str) -> None:
    with pytest.raises(ConfigurationError, match=name) as info:
        NullSpace(**kwargs)
    assert info.value.name == name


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
