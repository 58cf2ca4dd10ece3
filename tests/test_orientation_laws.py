"""Orientation laws (24)–(27), (32)–(33): error dynamics on integrated rotation kinematics,
finite-difference checks of the rotation kernels, and regularity at absolute ϑ = ±90°."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.linalg import expm

from vfix.control.controller import (
    nb_analytic_terms,
    nb_euler_from_matrix,
    nb_matrix_from_euler,
    nb_solve,
    nb_T,
    nb_T_inv,
)
from vfix.control.gains import DynamicGains, Impedance, KinematicGains
from vfix.control.impedance import ImpedanceFilter
from vfix.control.orientation import (
    CompliantOrientation,
    compliance_torque,
    compliant_frame,
    dynamic_orientation_input,
    euler_difference,
    kinematic_orientation_input,
    orientation_error,
    relative_euler_rates,
)
from vfix.errors import SingularityError
from vfix.geometry.rotations import (
    euler_rate_matrix_zyx,
    euler_rate_matrix_zyx_dot,
    euler_rate_matrix_zyx_inv,
    euler_zyx_from_matrix,
    matrix_from_euler_zyx,
    rot_x,
    rot_y,
    skew,
)

RNG_SEED = 11
A_O1, A_O2 = DynamicGains.paper().a_o
A_R = KinematicGains.paper_table6().a_r


def _random_euler(rng: np.random.Generator) -> np.ndarray:
    return np.array([rng.uniform(-3, 3), rng.uniform(-1.4, 1.4), rng.uniform(-3, 3)])


def _vee(W: np.ndarray) -> np.ndarray:
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2.0


class DesiredMotion:
    """R_d(t) = Ry(α(t)) R0 with α = amp sin(w t): ω_d = α̇ e_y, ω̇_d = α̈ e_y (world)."""

    def __init__(self, R0: np.ndarray, amp: float, w: float) -> None:
        self.R0, self.amp, self.w = R0, amp, w

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = self.amp * math.sin(self.w * t)
        ad = self.amp * self.w * math.cos(self.w * t)
        add = -self.amp * self.w**2 * math.sin(self.w * t)
        ey = np.array([0.0, 1.0, 0.0])
        return rot_y(a) @ self.R0, ad * ey, add * ey


PHI_PD_AMPLITUDE = np.array([0.05, -0.04, 0.03])


def _phi_pd(t: float, b: np.ndarray = PHI_PD_AMPLITUDE) -> tuple[np.ndarray, ...]:
    """A smooth compliant-frame trajectory φ_pd(t) with its rates (amplitudes ``b`` [rad])."""
    w = np.array([3.0, 5.0, 7.0])
    c = np.array([0.1, 0.7, -0.4])
    return b * np.sin(w * t + c), b * w * np.cos(w * t + c), -b * w**2 * np.sin(w * t + c)


def _rk4(f: Callable, y: np.ndarray, t: float, h: float) -> np.ndarray:
    k1 = f(t, y)
    k2 = f(t + h / 2, y + h / 2 * k1)
    k3 = f(t + h / 2, y + h / 2 * k2)
    k4 = f(t + h, y + h * k3)
    return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _second_order_response(e0: np.ndarray, ed0: np.ndarray, t: float) -> np.ndarray:
    A = np.array([[0.0, 1.0], [-A_O1, -A_O2]])
    M = expm(A * t)
    return M[0, 0] * e0 + M[0, 1] * ed0


# ------------------------------------------------------------------ kernels vs reference
def test_kernel_rotations_equal_the_reference_rotation_module() -> None:
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(50):
        e = _random_euler(rng)
        R = matrix_from_euler_zyx(e)
        np.testing.assert_allclose(nb_matrix_from_euler(e), R, atol=1e-15)
        np.testing.assert_allclose(nb_euler_from_matrix(R), euler_zyx_from_matrix(R), atol=1e-14)
        np.testing.assert_allclose(nb_T(e), euler_rate_matrix_zyx(e), atol=1e-15)
        Ti = np.empty((3, 3))
        assert nb_T_inv(e, Ti)
        np.testing.assert_allclose(Ti, euler_rate_matrix_zyx_inv(e), rtol=1e-12, atol=1e-12)


def test_T_maps_euler_rates_to_finite_difference_angular_velocity() -> None:
    rng = np.random.default_rng(RNG_SEED + 1)
    h = 1e-6
    for _ in range(20):
        e, ed = _random_euler(rng), rng.normal(size=3)
        Rp, Rm = nb_matrix_from_euler(e + h * ed), nb_matrix_from_euler(e - h * ed)
        omega_fd = _vee((Rp - Rm) / (2 * h) @ nb_matrix_from_euler(e).T)
        np.testing.assert_allclose(nb_T(e) @ ed, omega_fd, atol=1e-8)


def test_kernel_T_inv_reports_the_representation_singularity() -> None:
    assert not nb_T_inv(np.array([0.2, math.pi / 2, 0.1]), np.empty((3, 3)))


def test_small_lu_solver_matches_numpy_and_detects_singular_matrices() -> None:
    rng = np.random.default_rng(RNG_SEED + 2)
    A, b, x = rng.normal(size=(6, 6)), rng.normal(size=6), np.empty(6)
    assert nb_solve(A, b, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-10)
    A[:, 3] = A[:, 1]
    assert not nb_solve(A, b, x)


def test_analytic_terms_equal_blockdiag_Tinv_Jg_and_its_rate() -> None:
    rng = np.random.default_rng(RNG_SEED + 3)
    J_g, jdq_g, dq = rng.normal(size=(6, 6)), rng.normal(size=6), rng.normal(size=6)
    e = _random_euler(rng)
    J_a, jdq_a = np.empty((6, 6)), np.empty(6)
    assert nb_analytic_terms(J_g, jdq_g, dq, e, J_a, jdq_a)
    Ti = euler_rate_matrix_zyx_inv(e)
    np.testing.assert_allclose(J_a[3:], Ti @ J_g[3:], rtol=1e-12)
    np.testing.assert_allclose(J_a[:3], J_g[:3])
    # d/dt(T⁻¹ ω) = T⁻¹ ω̇ − T⁻¹ Ṫ T⁻¹ ω
    ed = Ti @ (J_g[3:] @ dq)
    expect = Ti @ jdq_g[3:] - Ti @ euler_rate_matrix_zyx_dot(e, ed) @ ed
    np.testing.assert_allclose(jdq_a[3:], expect, rtol=1e-12)


# ------------------------------------------------------------------------ identities
def test_compliance_torque_is_power_conjugate_to_the_euler_rates() -> None:
    rng = np.random.default_rng(RNG_SEED + 4)
    for _ in range(20):
        R_d = matrix_from_euler_zyx(_random_euler(rng))
        phi, phid, m = rng.normal(scale=0.3, size=3), rng.normal(size=3), rng.normal(size=3)
        mu = compliance_torque(R_d, phi, m)
        omega_pd_world = R_d @ euler_rate_matrix_zyx(phi) @ phid
        assert mu @ phid == pytest.approx(m @ omega_pd_world, rel=1e-12, abs=1e-12)


def test_compliant_frame_angular_velocity_matches_finite_differences() -> None:
    motion = DesiredMotion(matrix_from_euler_zyx([0.3, 0.4, -1.0]), 0.5, 2.0)
    h = 1e-6

    def R_p(t: float) -> np.ndarray:
        return compliant_frame(motion(t)[0], motion(t)[1], _phi_pd(t)[0], _phi_pd(t)[1])[0]

    for t in (0.0, 0.3, 1.1):
        R_d, w_d, _ = motion(t)
        phi, phid, _ = _phi_pd(t)
        Rp, wp = compliant_frame(R_d, w_d, phi, phid)
        np.testing.assert_allclose(Rp, R_d @ matrix_from_euler_zyx(phi), atol=1e-15)
        w_fd = _vee((R_p(t + h) - R_p(t - h)) / (2 * h) @ Rp.T)
        np.testing.assert_allclose(wp, w_fd, atol=1e-8)


def test_euler_difference_wraps_across_pi() -> None:
    d = euler_difference(
        [math.pi - 0.05, 0.1, -math.pi + 0.05], [-math.pi + 0.05, 0.0, math.pi - 0.05]
    )
    np.testing.assert_allclose(d, [-0.1, 0.1, 0.1], atol=1e-12)


def test_relative_rates_raise_singularity_error_at_relative_90_degrees() -> None:
    with pytest.raises(SingularityError, match=r"theta = 1\.57"):
        relative_euler_rates(np.eye(3), [0.0, math.pi / 2, 0.0], np.zeros(3), np.zeros(3))
    R_d = np.eye(3)
    R_e = rot_y(math.pi / 2)
    with pytest.raises(SingularityError, match=r"R_d\^T R_e"):
        z = np.zeros(3)
        dynamic_orientation_input(R_d, z, z, R_e, z, z, z, z, A_O1, A_O2)


def test_compliant_orientation_yaw_torque_gives_the_linear_rotational_impedance() -> None:
    imp = Impedance.paper().rotational
    R_d = matrix_from_euler_zyx([0.0, math.pi / 4, math.pi - 0.1])
    co = CompliantOrientation(imp, 1e-3)
    ref = ImpedanceFilter(imp, 1e-3, n=1)
    m_world = R_d @ np.array([0.0, 0.0, 2.0])  # 2 Nm about the desired frame's z axis
    for _ in range(1500):
        phi, _, _ = co.step(R_d, m_world)
        x = ref.step([2.0]).x[0]
        assert phi[0] == pytest.approx(x, rel=1e-12, abs=1e-15)
        assert abs(phi[1]) < 1e-15 and abs(phi[2]) < 1e-15


# ----------------------------------------------------- error dynamics on rotation kinematics
def _simulate_dynamic(
    motion: DesiredMotion,
    R_e0: np.ndarray,
    omega_e0: np.ndarray,
    t_end: float,
    h: float,
    b: np.ndarray,
) -> tuple[np.ndarray, list[np.ndarray], list[float]]:
    """Integrate Ṙ_e = [ω_e]× R_e, ω̇_e = v_o(26) with RK4; return times, e(t) and cos ϑ_e."""

    def f(t: float, y: np.ndarray) -> np.ndarray:
        R = y[:9].reshape(3, 3)
        w = y[9:]
        R_d, w_d, wd_d = motion(t)
        phi, phid, phidd = _phi_pd(t, b)
        v = dynamic_orientation_input(R_d, w_d, wd_d, R, w, phi, phid, phidd, A_O1, A_O2)
        return np.concatenate([(skew(w) @ R).ravel(), v])

    y = np.concatenate([R_e0.ravel(), omega_e0])
    ts = np.arange(0.0, t_end + h / 2, h)
    errs, cos_theta = [], []
    for t in ts:
        R = y[:9].reshape(3, 3)
        errs.append(orientation_error(motion(t)[0], R) - _phi_pd(t, b)[0])
        cos_theta.append(math.hypot(R[0, 0], R[1, 0]))
        y = _rk4(f, y, t, h)
    return ts, errs, cos_theta


# Pitch-crossing cases: R_d = Ry(α(t)) Ry(β) Rx(ψ0) moves its x axis through the vertical
# (absolute ZYX ϑ = ±90°); φ_pd only rotates about the tool x axis so that the tool, once the
# initial error has decayed, passes (numerically) through the pole as well.
CASES = [
    pytest.param(0.7, PHI_PD_AMPLITUDE, 1.0, id="generic"),
    pytest.param(math.pi / 2 - 0.15, np.array([0.0, 0.0, 0.05]), 1.0, id="through_90deg"),
]
# the kinematic error decays slower (a_r = 12 s⁻¹): start closer so the tool reaches the pole
KIN_CASES = [CASES[0], pytest.param(*CASES[1].values[:2], 0.03, id="through_90deg")]


@pytest.mark.parametrize(("pitch0", "b", "scale"), CASES)
def test_dynamic_orientation_law_26_yields_error_dynamics_27(
    pitch0: float, b: np.ndarray, scale: float
) -> None:
    motion = DesiredMotion(rot_y(pitch0) @ rot_x(0.4), 0.3, 4.0)
    R_d0, w_d0, _ = motion(0.0)
    R_e0 = R_d0 @ matrix_from_euler_zyx(scale * np.array([0.2, -0.25, 0.15]))
    omega_e0 = w_d0 + np.array([0.5, -0.3, 0.8])
    ts, errs, cos_theta = _simulate_dynamic(motion, R_e0, omega_e0, 0.25, 2e-4, b)
    phi_ed0 = orientation_error(R_d0, R_e0)
    ed0 = relative_euler_rates(R_d0, phi_ed0, omega_e0, w_d0) - _phi_pd(0.0, b)[1]
    e0 = phi_ed0 - _phi_pd(0.0, b)[0]
    worst = max(
        np.max(np.abs(e - _second_order_response(e0, ed0, t)))
        for t, e in zip(ts, errs, strict=True)
    )
    assert worst < 1e-6 * np.max(np.abs(e0))
    if pitch0 > 1.0:  # the tool's absolute ZYX angle ϑ passed ±90° on the way
        assert min(cos_theta) < 2e-3


@pytest.mark.parametrize(("pitch0", "b", "scale"), KIN_CASES)
def test_kinematic_orientation_law_32_yields_exponential_decay_33(
    pitch0: float, b: np.ndarray, scale: float
) -> None:
    motion = DesiredMotion(rot_y(pitch0) @ rot_x(-0.6), 0.3, 2.0)
    R_d0 = motion(0.0)[0]
    R_p0 = R_d0 @ matrix_from_euler_zyx(_phi_pd(0.0, b)[0])
    R = R_p0 @ matrix_from_euler_zyx(scale * np.array([0.3, 0.2, -0.25]))
    phi_ep0 = orientation_error(R_p0, R)

    def f(t: float, y: np.ndarray) -> np.ndarray:
        Rm = y.reshape(3, 3)
        R_d, w_d, _ = motion(t)
        phi, phid, _ = _phi_pd(t, b)
        v = kinematic_orientation_input(R_d, w_d, Rm, phi, phid, A_R)
        return (skew(v) @ Rm).ravel()

    h, y = 2e-4, R.ravel()
    worst, min_cos = 0.0, 1.0
    for t in np.arange(0.0, 0.6, h):
        Rm = y.reshape(3, 3)
        phi, phid, _ = _phi_pd(t, b)
        R_p = compliant_frame(motion(t)[0], motion(t)[1], phi, phid)[0]
        worst = max(
            worst, np.max(np.abs(orientation_error(R_p, Rm) - phi_ep0 * math.exp(-A_R * t)))
        )
        min_cos = min(min_cos, math.hypot(Rm[0, 0], Rm[1, 0]))
        y = _rk4(f, y, t, h)
    assert worst < 1e-7 * np.max(np.abs(phi_ep0))
    if pitch0 > 1.0:
        assert min_cos < 2e-3


# ------------------------------------------------------------ σ_r(θ*) rate terms (references)
def test_upsilon_derivatives_match_finite_differences_on_the_paper_paraboloid() -> None:
    from vfix.control.references import upsilon_surface
    from vfix.geometry import Paraboloid

    surf = Paraboloid.paper()
    h = 1e-6
    for theta in (np.array([0.0, 0.0]), np.array([0.05, -0.03]), np.array([-0.1, 0.08])):
        jet = surf.derivatives(theta)
        U, dU = upsilon_surface(np.asarray(jet.d1), np.asarray(jet.d2))
        # Υ expresses Σ in the orthonormal tangent basis: ΣᵀΣ = ΥᵀΥ
        S = np.asarray(jet.d1).T
        np.testing.assert_allclose(U.T @ U, S.T @ S, rtol=1e-12, atol=1e-14)
        for j in range(2):
            dth = np.zeros(2)
            dth[j] = h
            jp, jm = surf.derivatives(theta + dth), surf.derivatives(theta - dth)
            Up = upsilon_surface(np.asarray(jp.d1), np.asarray(jp.d2))[0]
            Um = upsilon_surface(np.asarray(jm.d1), np.asarray(jm.d2))[0]
            np.testing.assert_allclose(dU[:, :, j], (Up - Um) / (2 * h), atol=1e-7)


def test_orientation_reference_rate_terms_reproduce_sigma_r_derivatives() -> None:
    """Along θ(t) on a surface: σ̇_r = S_r η̇ and σ̈_r = S_r η̈ + c_r with η̇ = Υ θ̇."""
    from vfix.control.references import OrientationReference, upsilon_surface
    from vfix.geometry import Paraboloid
    from vfix.geometry.orientation import FunctionOrientation

    def fn(th: np.ndarray):  # type: ignore[no-untyped-def]
        a, b = float(th[0]), float(th[1])
        e = np.array([0.4 * math.sin(3 * a) + b, math.pi / 4 + a * b, math.pi - 0.1 + b * b])
        d1 = np.array([[1.2 * math.cos(3 * a), 1.0], [b, a], [0.0, 2 * b]])
        d2 = np.zeros((3, 2, 2))
        d2[0, 0, 0] = -3.6 * math.sin(3 * a)
        d2[1, 0, 1] = d2[1, 1, 0] = 1.0
        d2[2, 1, 1] = 2.0
        return e, d1, d2

    surf = Paraboloid.paper()
    ref = OrientationReference(FunctionOrientation(fn, 2), surf)

    def theta(t: float) -> np.ndarray:
        return np.array([0.05 * math.sin(2 * t), 0.04 * math.cos(3 * t) - 0.02])

    def eta_dot(t: float) -> np.ndarray:
        h = 1e-6
        jet = surf.derivatives(theta(t))
        U = upsilon_surface(np.asarray(jet.d1), np.asarray(jet.d2))[0]
        return U @ ((theta(t + h) - theta(t - h)) / (2 * h))

    h = 1e-5
    for t in (0.1, 0.7, 1.3):
        sig, S_r, c_r = (a.copy() for a in ref.terms(theta(t), eta_dot(t)))
        ed, edd = eta_dot(t), (eta_dot(t + h) - eta_dot(t - h)) / (2 * h)
        s_fd = (fn(theta(t + h))[0] - fn(theta(t - h))[0]) / (2 * h)
        sdd_fd = (fn(theta(t + h))[0] - 2 * fn(theta(t))[0] + fn(theta(t - h))[0]) / h**2
        np.testing.assert_allclose(sig, fn(theta(t))[0], atol=1e-15)
        np.testing.assert_allclose(S_r[:, :2] @ ed, s_fd, atol=1e-8)
        np.testing.assert_allclose(S_r[:, :2] @ edd + c_r, sdd_fd, atol=2e-4)
