"""Closed-loop properties of the SFC/PFC laws and the admittance controller.

Plants: for the dynamic laws the exact model (``robot.forward_dynamics``, Pinocchio ABA, the
same model as the controller, friction off in both) integrated by RK4 at dt/10 with the torque
held over dt; for the kinematic laws q̇ = q̇_ref integrated exactly (held over dt). The operator
wrench f acts as τ_ext = J_gᵀ f.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from vfix.control import (
    AdmittanceController,
    DynamicGains,
    DynamicPFC,
    DynamicSFC,
    Impedance,
    ImpedanceFilter,
    ImpedanceParams,
    KinematicGains,
    KinematicPFC,
    KinematicSFC,
    SinusoidalDeviation,
    identify_impedance,
)
from vfix.errors import ConfigurationError, SingularityError
from vfix.geometry import Circle, Paraboloid, Plane
from vfix.geometry.orientation import FunctionOrientation
from vfix.geometry.rotations import matrix_from_euler_zyx
from vfix.robot import Robot
from vfix.robot.friction import JointFriction

DT = 1e-3
SIG = np.array([0.0, math.pi / 4, math.pi - 0.1])
ZERO6 = np.zeros(6)

Wrench = Callable[[float, dict], np.ndarray]


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin(friction=JointFriction(np.zeros(6), np.zeros(6)))


def _circle(orientation=SIG) -> Circle:  # type: ignore[no-untyped-def]
    return Circle([0.83, 0.0, 0.9], 0.15, orientation=orientation)


def _plane() -> Plane:
    return Plane([0.83, 0.0, 0.8], [0.0, 0.0, 1.0], orientation=SIG)


def _no_force(t: float, tel: dict) -> np.ndarray:
    return ZERO6


def _log(tel: dict, log: dict[str, list]) -> None:
    for key in ("eta", "eta_ref", "eta_dot", "eta_dot_ref", "xi", "xi_ref", "xi_dot", "xi_dot_ref"):
        log.setdefault(key, []).append(tel[key])
    for key in ("tau_manifold", "mu", "phi_ed", "phi_pd", "frame", "command"):
        log.setdefault(key, []).append(tel[key])


def _stack(log: dict[str, list]) -> dict[str, np.ndarray]:
    return {k: np.array(v) for k, v in log.items()}


def run_kinematic(
    ctl, q: np.ndarray, T: float, wrench: Wrench = _no_force, t0: float = 0.0
) -> tuple[dict[str, np.ndarray], np.ndarray]:  # type: ignore[no-untyped-def]
    """q̇ = q̇_ref held over dt (exact); returns the telemetry log and the final q."""
    dq = np.zeros(6)
    ctl.reset(q, dq, t0)
    log: dict[str, list] = {}
    tel = ctl.telemetry()
    for k in range(round(T / DT)):
        t = t0 + k * DT
        w = wrench(t, tel)
        u = ctl.step(q, dq, w, t)
        tel = ctl.telemetry()
        _log(tel, log)
        q = q + DT * u
        dq = u
    return _stack(log), q


def run_dynamic(
    robot: Robot, ctl, q: np.ndarray, T: float, wrench: Wrench = _no_force, substeps: int = 10
) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """Exact rigid-body plant (ABA) by RK4 at dt/substeps with τ_d + J_gᵀ f held over dt."""
    dq = np.zeros(6)
    ctl.reset(q, dq, 0.0)
    log: dict[str, list] = {}
    tel = ctl.telemetry()
    h = DT / substeps

    def f(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return np.concatenate([x[6:], robot.forward_dynamics(x[:6], x[6:], tau, friction=False)])

    x = np.concatenate([q, dq])
    for k in range(round(T / DT)):
        t = k * DT
        w = wrench(t, tel)
        tau = ctl.step(x[:6], x[6:], w, t)
        tel = ctl.telemetry()
        _log(tel, log)
        tau_tot = tau + robot.jacobian(x[:6]).T @ w
        for _ in range(substeps):
            k1 = f(x, tau_tot)
            k2 = f(x + h / 2 * k1, tau_tot)
            k3 = f(x + h / 2 * k2, tau_tot)
            k4 = f(x + h * k3, tau_tot)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return _stack(log), x[:6], x[6:]


def designed_sampled_response(
    gains: tuple[float, float, float], e0: float, n: int, dt: float = DT
) -> np.ndarray:
    """The designed linear loop ë = v, v = −a2 ė − a1 e − a0 z, ż = e (explicit Euler z), with v
    held over each sample (the sampled-data version of (20) plus the integral term)."""
    a0, a1, a2 = gains
    e, ed, z = e0, 0.0, 0.0
    out = np.empty(n)
    for k in range(n):
        out[k] = e
        v = -a2 * ed - a1 * e - a0 * z
        z += dt * e
        e += dt * ed + 0.5 * dt * dt * v
        ed += dt * v
    return out


def designed_continuous_response(gains: tuple[float, float, float], e0: float, t: np.ndarray):  # type: ignore[no-untyped-def]
    """Continuous-time e(t) of z''' + a2 z'' + a1 z' + a0 z = 0, e = z', z(0) = 0, e(0) = e0."""
    from scipy.linalg import expm

    a0, a1, a2 = gains
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-a0, -a1, -a2]])
    return np.array([(expm(A * ti) @ np.array([0.0, e0, 0.0]))[1] for ti in t])


def _start(robot: Robot, p: np.ndarray, euler: np.ndarray = SIG) -> np.ndarray:
    return robot.inverse_kinematics(p, euler, min_limit_margin=0.1)


def _circle_point(theta: float, radial: float = 0.0, down: float = 0.0) -> np.ndarray:
    c = np.array([0.83, 0.0, 0.9])
    u = np.array([math.cos(theta), math.sin(theta), 0.0])
    return c + (0.15 + radial) * u + np.array([0.0, 0.0, -down])


# ============================================================ (i) transversal error decay
def test_kinematic_pfc_xi_error_decays_like_exp_minus_a_xi_t_within_1_percent(robot) -> None:
    ctl = KinematicPFC(robot, _circle())
    q = _start(robot, _circle_point(0.4, radial=0.006, down=0.008))
    log, _ = run_kinematic(ctl, q, 0.3)
    xi = log["xi"]
    t = np.arange(len(xi)) * DT
    a = KinematicGains.paper_table6().a_xi
    for j in range(2):
        assert np.max(np.abs(xi[:, j] - xi[0, j] * np.exp(-a * t))) < 0.01 * abs(xi[0, j])
    # η untouched by the transversal transient
    assert np.max(np.abs(log["eta"][:, 0] - log["eta"][0, 0])) < 1e-6


def test_kinematic_sfc_xi_error_decays_like_exp_minus_a_xi_t_within_1_percent(robot) -> None:
    gains = KinematicGains.paper_table7()
    ctl = KinematicSFC(robot, Paraboloid.paper(), gains=gains)
    q = _start(robot, np.array([0.86, 0.03, 0.64]))
    log, _ = run_kinematic(ctl, q, 0.6)
    xi = log["xi"][:, 0]
    t = np.arange(len(xi)) * DT
    assert abs(xi[0]) > 5e-3
    assert np.max(np.abs(xi - xi[0] * np.exp(-gains.a_xi * t))) < 0.01 * abs(xi[0])


def test_dynamic_pfc_xi_follows_the_designed_third_order_response(robot) -> None:
    gains = DynamicGains.paper()
    ctl = DynamicPFC(robot, _circle(), transversal="hard", orientation="hard")
    q = _start(robot, _circle_point(1.0, radial=-0.005, down=0.007))
    log, _, _ = run_dynamic(robot, ctl, q, 0.4)
    xi = log["xi"]
    n = len(xi)
    t = np.arange(n) * DT
    for j in range(2):
        e0 = xi[0, j]
        sampled = designed_sampled_response(gains.a_xi, e0, n)
        assert np.max(np.abs(xi[:, j] - sampled)) < 0.01 * abs(e0)
        continuous = designed_continuous_response(gains.a_xi, e0, t[::20])
        assert np.max(np.abs(xi[::20, j] - continuous)) < 0.05 * abs(e0)


def test_dynamic_sfc_xi_follows_the_designed_third_order_response(robot) -> None:
    gains = DynamicGains.paper()
    ctl = DynamicSFC(robot, Paraboloid.paper(), transversal="hard", orientation="hard")
    q = _start(robot, np.array([0.87, -0.02, 0.64]))
    log, _, _ = run_dynamic(robot, ctl, q, 0.4)
    xi = log["xi"][:, 0]
    sampled = designed_sampled_response(gains.a_xi, xi[0], len(xi))
    assert abs(xi[0]) > 5e-3
    assert np.max(np.abs(xi - sampled)) < 0.01 * abs(xi[0])


# ====================================================================== (ii) decoupling
def _tangential_force(magnitude: float) -> Wrench:
    """F along the first tangent column of the manifold frame at the last θ*."""

    def wrench(t: float, tel: dict) -> np.ndarray:
        w = np.zeros(6)
        if "frame" in tel:
            w[:3] = magnitude * tel["frame"][:, 0]
        return w

    return wrench


def _check_eta_follows_tangential_impedance(log: dict[str, np.ndarray], k: int) -> None:
    imp = ImpedanceFilter(Impedance.paper().tangential, DT, n=k)
    imp.reset(log["eta"][0])
    pred = np.array([imp.step(tau[:k], x_d=log["eta"][0]).x for tau in log["tau_manifold"]])
    moved = np.max(np.abs(log["eta"][-1] - log["eta"][0]))
    assert moved > 0.02
    assert np.max(np.abs(log["eta"] - pred)) < 0.01 * moved


def test_kinematic_pfc_tangential_push_keeps_xi_below_1um_and_moves_eta_per_impedance(
    robot,
) -> None:
    ctl = KinematicPFC(robot, _circle())
    q = _start(robot, _circle_point(-0.3))
    log, _ = run_kinematic(ctl, q, 1.0, _tangential_force(3.0))
    assert np.max(np.abs(log["xi"])) < 1e-6
    # tangential up to the one-sample lag of the frame the force is aligned with
    assert np.max(np.abs(log["tau_manifold"][:, 1:])) < 1e-3
    _check_eta_follows_tangential_impedance(log, 1)


def test_dynamic_pfc_tangential_push_keeps_xi_below_1um_and_moves_eta_per_impedance(
    robot,
) -> None:
    ctl = DynamicPFC(robot, _circle(), transversal="hard", orientation="hard")
    q = _start(robot, _circle_point(0.2))
    log, _, _ = run_dynamic(robot, ctl, q, 1.0, _tangential_force(3.0))
    assert np.max(np.abs(log["xi"])) < 1e-6
    _check_eta_follows_tangential_impedance(log, 1)


def test_kinematic_sfc_tangential_push_keeps_xi_below_1um_and_moves_eta_per_impedance(
    robot,
) -> None:
    ctl = KinematicSFC(robot, Paraboloid.paper())
    q = _start(robot, Paraboloid.paper().point_at(np.array([0.02, -0.03])))
    log, _ = run_kinematic(ctl, q, 1.0, _tangential_force(3.0))
    assert np.max(np.abs(log["xi"])) < 1e-6
    _check_eta_follows_tangential_impedance(log, 2)


def test_dynamic_sfc_tangential_push_keeps_xi_below_1um_and_moves_eta_per_impedance(
    robot,
) -> None:
    ctl = DynamicSFC(robot, Paraboloid.paper(), transversal="hard", orientation="hard")
    q = _start(robot, Paraboloid.paper().point_at(np.array([-0.02, 0.01])))
    log, _, _ = run_dynamic(robot, ctl, q, 1.0, _tangential_force(3.0))
    assert np.max(np.abs(log["xi"])) < 1e-6
    _check_eta_follows_tangential_impedance(log, 2)


# ================================================================ (iii) soft normal impedance
def _normal_force_profile(column: int) -> Wrench:
    """A step plus two sines along frame column ``column`` (the normal e_⊥)."""

    def wrench(t: float, tel: dict) -> np.ndarray:
        w = np.zeros(6)
        F = 15.0 + 20.0 * math.sin(2 * math.pi * 1.3 * t) + 10.0 * math.sin(2 * math.pi * 4.1 * t)
        if "frame" in tel:
            w[:3] = F * tel["frame"][:, column]
        return w

    return wrench


def _identify_normal(log: dict[str, np.ndarray], row: int, col: int) -> tuple[float, float, float]:
    xi = log["xi"][:, row]
    xid = log["xi_dot"][:, row]
    acc = np.diff(xid) / DT  # forward difference: the Euler reference's own acceleration
    tau = log["tau_manifold"][:, col]
    return identify_impedance(xi[:-1], xid[:-1], acc, tau[:-1])


def test_dynamic_sfc_soft_normal_impedance_identified_within_2_percent(robot) -> None:
    ctl = DynamicSFC(robot, Paraboloid.paper(), transversal="soft", orientation="hard")
    q = _start(robot, Paraboloid.paper().point_at(np.array([0.01, 0.02])))
    log, _, _ = run_dynamic(robot, ctl, q, 2.0, _normal_force_profile(2))
    p = Impedance.paper().normal
    m, d, k = _identify_normal(log, 0, 2)
    assert (m, d, k) == pytest.approx((p.m, p.d, p.k), rel=0.02)
    assert np.max(np.abs(log["xi"])) > 5e-3  # a real deflection (static part 3 mm)


def test_dynamic_pfc_soft_normal_impedance_identified_within_2_percent(robot) -> None:
    ctl = DynamicPFC(robot, _circle(), transversal="soft", orientation="hard")
    q = _start(robot, _circle_point(0.5))
    log, _, _ = run_dynamic(robot, ctl, q, 2.0, _normal_force_profile(1))
    p = Impedance.paper().normal
    m, d, k = _identify_normal(log, 0, 1)
    assert (m, d, k) == pytest.approx((p.m, p.d, p.k), rel=0.02)
    assert np.max(np.abs(log["xi"][:, 1])) < 1e-4  # ξ3 not excited by a force along e_⊥


def test_kinematic_pfc_soft_normal_impedance_identified_within_2_percent(robot) -> None:
    ctl = KinematicPFC(robot, _circle(), transversal="soft", gains=KinematicGains(10, 60, 12))
    q = _start(robot, _circle_point(0.5))
    log, _ = run_kinematic(ctl, q, 2.0, _normal_force_profile(1))
    p = Impedance.paper().normal
    ref = log["xi_ref"][:, 0]
    assert np.max(np.abs(log["xi"][:, 0] - ref)) < 0.1 * np.max(np.abs(ref))
    m, d, k = _identify_normal({**log, "xi": log["xi_ref"], "xi_dot": log["xi_dot_ref"]}, 0, 1)
    assert (m, d, k) == pytest.approx((p.m, p.d, p.k), rel=1e-6)


def test_nonlinear_normal_spring_static_deflection_solves_k_of_xi_times_xi_equals_force(
    robot,
) -> None:
    k0, e0, F = 2000.0, 0.005, 40.0
    normal = ImpedanceParams(m=3.0, d=150.0, k=lambda e: k0 * (1.0 + (e / e0) ** 2))
    imp = Impedance(Impedance.paper().tangential, normal, Impedance.paper().rotational)
    ctl = KinematicPFC(robot, _circle(), transversal="soft", impedance=imp)
    q = _start(robot, _circle_point(0.5))

    def push(t: float, tel: dict) -> np.ndarray:
        w = np.zeros(6)
        if "frame" in tel:
            w[:3] = F * tel["frame"][:, 1]
        return w

    log, _ = run_kinematic(ctl, q, 1.5, push)
    xi = log["xi"][-1, 0]
    assert k0 * (1.0 + (xi / e0) ** 2) * xi == pytest.approx(F, rel=2e-3)
    assert xi < 0.8 * F / k0  # the stiffening spring deflects much less than the linear one


# ===================================================== (iv) rotational impedance, ±90° pitch
def _torque_in_desired_frame(R_d: np.ndarray, axis: int, M: float, t_on: float = 0.05) -> Wrench:
    def wrench(t: float, tel: dict) -> np.ndarray:
        w = np.zeros(6)
        if t >= t_on:
            w[3:] = R_d[:, axis] * M
        return w

    return wrench


def test_dynamic_pfc_compliant_orientation_yields_the_rotational_impedance(robot) -> None:
    ctl = DynamicPFC(robot, _circle(), transversal="hard", orientation="soft")
    q = _start(robot, _circle_point(0.0))
    R_d = matrix_from_euler_zyx(SIG)
    M = 2.0
    log, _, _ = run_dynamic(robot, ctl, q, 3.0, _torque_in_desired_frame(R_d, 2, M))
    p = Impedance.paper().rotational
    phi = log["phi_ed"][:, 0]  # yaw about the desired z axis: μ_φ = M exactly
    assert phi[-1] == pytest.approx(M / p.k * (1 - math.exp(-1.42 * 2.95)), rel=0.03)
    i0 = 60
    rate = np.diff(phi) / DT
    acc = np.diff(rate) / DT
    _, d, k = identify_impedance(
        phi[i0:-2], rate[i0:-1], acc[i0:], log["mu"][i0:-2, 0], fit_mass=False, mass=p.m
    )
    assert (d, k) == pytest.approx((p.d, p.k), rel=0.02)
    assert np.max(np.abs(log["phi_ed"][:, 1:])) < 1e-4


def test_compliant_orientation_stays_regular_when_absolute_pitch_passes_90deg(robot) -> None:
    sig = np.array([0.0, math.pi / 2 - 0.05, math.pi])
    circle = _circle(orientation=sig)
    ctl = DynamicPFC(robot, circle, transversal="hard", orientation="soft")
    q = _start(robot, _circle_point(0.0), sig)
    R_d = matrix_from_euler_zyx(sig)
    k_r = Impedance.paper().rotational.k
    M = -0.1 * k_r  # pitch the tool by −0.1 rad relative to R_d: absolute ϑ → π/2 + 0.05
    log, _, _ = run_dynamic(robot, ctl, q, 3.0, _torque_in_desired_frame(R_d, 1, M))
    assert np.all(np.isfinite(log["command"]))
    rel_pitch = log["phi_ed"][:, 1]
    R_path = [matrix_from_euler_zyx(sig) @ matrix_from_euler_zyx([0, th, 0]) for th in rel_pitch]
    cos_abs = np.array([math.hypot(R[0, 0], R[1, 0]) for R in R_path])
    assert cos_abs.min() < 1e-3  # the tool's x axis went through the vertical
    assert rel_pitch[-1] == pytest.approx(-0.1 * (1 - math.exp(-1.42 * 2.95)), rel=0.03)
    assert np.max(np.abs(log["phi_ed"][:, 1] - log["phi_pd"][:, 1])) < 2e-3
    assert np.max(np.abs(log["xi"])) < 1e-5
    # whereas the Euler-angle variant (J_a) is singular there
    q_pole = _start(robot, _circle_point(0.0), np.array([0.0, math.pi / 2, math.pi]))
    with pytest.raises(SingularityError, match="analytic Jacobian"):
        KinematicPFC(robot, circle, orientation_jacobian="analytic").reset(q_pole, ZERO6)


# ============================================================== dynamic fixtures, variants
def test_kinematic_pfc_tracks_example3_radial_deviation(robot) -> None:
    dev = SinusoidalDeviation([0.02, 0.0], 0.5)
    ctl = KinematicPFC(robot, _circle(), deviation=dev)
    q = _start(robot, _circle_point(0.0))
    log, _ = run_kinematic(ctl, q, 2.0, _tangential_force(2.0))
    t = np.arange(len(log["xi"])) * DT
    err = log["xi"][:, 0] - 0.02 * np.sin(math.pi * t)
    assert np.max(np.abs(err[300:])) < 1e-4  # 0.5 % of the 20 mm amplitude after the transient
    assert np.max(np.abs(log["xi"][:, 1])) < 1e-5


def test_analytic_jacobian_variant_euler_error_decays_like_exp_minus_a_r_t(robot) -> None:
    gains = KinematicGains.paper_table6()
    ctl = KinematicPFC(robot, _circle(), orientation_jacobian="analytic")
    q = _start(robot, _circle_point(0.7), SIG + np.array([0.03, -0.02, 0.025]))
    log, _ = run_kinematic(ctl, q, 0.3)
    e = log["phi_ed"]
    t = np.arange(len(e)) * DT
    for j in range(3):
        assert np.max(np.abs(e[:, j] - e[0, j] * np.exp(-gains.a_r * t))) < 0.01 * abs(e[0, j])


@pytest.mark.parametrize("law", [KinematicPFC, DynamicPFC])
def test_non_constant_sigma_r_rates_are_fed_forward(robot, law) -> None:  # type: ignore[no-untyped-def]
    """σ_r(θ) = [0.3 sin θ, π/4, π − 0.1]: the yaw varies along the circle; with the ω_d (and ω̇_d)
    feed-forward the orientation error stays tiny while the tool moves along it."""

    def fn(theta: np.ndarray):  # type: ignore[no-untyped-def]
        th = float(theta[0])
        return (
            np.array([0.3 * math.sin(th), SIG[1], SIG[2]]),
            np.array([[0.3 * math.cos(th)], [0.0], [0.0]]),
            np.array([[[-0.3 * math.sin(th)]], [[0.0]], [[0.0]]]),
        )

    orient = FunctionOrientation(fn, 1)
    ctl = law(robot, _circle(orientation=orient), transversal="hard", orientation="hard")
    theta0 = 0.8
    q = _start(robot, _circle_point(theta0), fn(np.array([theta0]))[0])
    if law is KinematicPFC:
        log, _ = run_kinematic(ctl, q, 1.0, _tangential_force(5.0))
    else:
        log, _, _ = run_dynamic(robot, ctl, q, 1.0, _tangential_force(5.0))
    speed = np.max(np.abs(log["eta_dot"]))
    # yaw rate up to 0.3·speed/r ≈ 0.1 rad/s: without feed-forward the lag would be ≈ 1e-2 rad
    assert speed > 0.05
    assert np.max(np.abs(log["phi_ed"])) < 1e-4


# ==================================================================== admittance controller
def test_admittance_translation_follows_the_cartesian_impedance(robot) -> None:
    ctl = AdmittanceController(robot)
    q = _start(robot, np.array([1.0, 0.02, 1.0]))
    f = np.array([4.0, -3.0, 2.0, 0.0, 0.0, 0.0])
    dq = np.zeros(6)
    ctl.reset(q, dq)
    p0 = robot.fk(q)[0]
    ref = ImpedanceFilter(Impedance.paper().tangential, DT, n=3)
    ref.reset(p0)
    worst = 0.0
    for k in range(1000):
        u = ctl.step(q, dq, f, k * DT)
        pred = ref.step(f[:3], x_d=p0).x
        worst = max(worst, np.max(np.abs(ctl.telemetry()["p_ref"] - pred)))
        q, dq = q + DT * u, u
    assert worst < 1e-12
    p = robot.fk(q)[0]
    assert np.linalg.norm(p - pred) < 0.01 * np.linalg.norm(pred - p0)
    assert np.linalg.norm(p - p0) > 0.03


def test_admittance_orientation_yields_rotational_impedance(robot) -> None:
    ctl = AdmittanceController(robot, orientation_reference=SIG)
    q = _start(robot, np.array([1.0, 0.02, 1.0]))
    R_d = matrix_from_euler_zyx(SIG)
    w = np.zeros(6)
    w[3:] = R_d[:, 2] * 1.5
    dq = np.zeros(6)
    ctl.reset(q, dq)
    for k in range(2000):
        u = ctl.step(q, dq, w, k * DT)
        q, dq = q + DT * u, u
    tel = ctl.telemetry()
    k_r = Impedance.paper().rotational.k
    assert tel["phi_pd"][0] == pytest.approx(1.5 / k_r * (1 - math.exp(-1.42 * 2.0)), rel=0.03)
    assert np.max(np.abs(tel["phi_ed"] - tel["phi_pd"])) < 1e-3


# ====================================================================== protocol, handover
def test_reset_starts_eta_dot_ref_at_the_measured_tangential_velocity(robot) -> None:
    ctl = KinematicPFC(robot, _circle())
    q = _start(robot, _circle_point(0.3))
    log, q1 = run_kinematic(ctl, q, 0.5, _tangential_force(5.0))
    dq1 = log["command"][-1]
    new = KinematicPFC(robot, _circle())
    new.reset(q1, dq1, 0.5)
    # before the first step the state holds the handed-over values
    assert new.state.eta_dot_ref[0] == pytest.approx(log["eta_dot"][-1][0], rel=0.05)
    u = new.step(q1, dq1, np.zeros(6), 0.5)
    np.testing.assert_allclose(u, dq1, rtol=0.05, atol=1e-4)  # no velocity jump
    new.reset(q1, dq1, 0.5, eta_dot=[0.0])
    assert new.state.eta_dot_ref[0] == 0.0


def test_controllers_satisfy_the_protocol_and_reject_misuse(robot) -> None:
    from vfix.control import Controller

    ctl = KinematicPFC(robot, _circle())
    assert isinstance(ctl, Controller) and ctl.command_mode == "velocity"
    assert DynamicPFC(robot, _circle()).command_mode == "torque"
    assert isinstance(AdmittanceController(robot), Controller)
    with pytest.raises(ConfigurationError, match=r"before reset"):
        ctl.step(robot.q_home, ZERO6, ZERO6, 0.0)
    with pytest.raises(ConfigurationError, match=r"transversal must be one of"):
        KinematicPFC(robot, _circle(), transversal="medium")
    with pytest.raises(ConfigurationError, match=r"PFC needs a curve"):
        KinematicPFC(robot, _plane())
    with pytest.raises(ConfigurationError, match=r"deviation has dim 1"):
        KinematicPFC(robot, _circle(), deviation=SinusoidalDeviation(0.01, 1.0))
    q = _start(robot, _circle_point(0.3))
    ctl.reset(q, ZERO6)
    with pytest.raises(ConfigurationError, match=r"wrench must have shape \(6,\)"):
        ctl.step(q, ZERO6, np.zeros(3), 0.0)
    with pytest.raises(ConfigurationError, match=r"wrench must be finite, got \[nan"):
        ctl.step(q, ZERO6, np.array([np.nan, 0, 0, 0, 0, 0]), 0.0)
