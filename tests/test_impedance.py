"""Impedance references (23)/(42), gains, deviations Δσ(t): closed forms and identification."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from vfix.control.gains import (
    AdmittanceGains,
    DynamicGains,
    Impedance,
    ImpedanceParams,
    KinematicGains,
    triple_pole_gains,
)
from vfix.control.impedance import ImpedanceFilter, identify_impedance
from vfix.control.references import (
    ConstantDeviation,
    FunctionDeviation,
    SinusoidalDeviation,
    ZeroDeviation,
    as_deviation,
)
from vfix.errors import ConfigurationError

DT = 1e-3


def _exact_step_response(p: ImpedanceParams, force: float, t: np.ndarray) -> np.ndarray:
    """x(t) of m ẍ + d ẋ + k x = F, x(0) = ẋ(0) = 0 (matrix exponential of the companion form)."""
    A = np.array([[0.0, 1.0], [-p.k / p.m, -p.d / p.m]])
    xs = np.array([force / p.k, 0.0])  # equilibrium
    out = np.empty_like(t)
    for i, ti in enumerate(t):
        out[i] = (expm(A * ti) @ (-xs))[0] + xs[0]
    return out


def _run_filter(p: ImpedanceParams, force: float, dt: float, t_end: float) -> np.ndarray:
    f = ImpedanceFilter(p, dt, n=1)
    n = round(t_end / dt)
    xs = np.empty(n + 1)
    for i in range(n + 1):
        xs[i] = f.step([force]).x[0]
    return xs


# ------------------------------------------------------------------------------------ gains
def test_table3_gains_are_triple_poles_at_17_and_26_per_second() -> None:
    g = DynamicGains.paper()
    assert g.a_eta == pytest.approx(triple_pole_gains(17.0))
    assert g.a_xi == pytest.approx(triple_pole_gains(26.0))
    assert g.a_o == (2700.0, 90.0)
    assert g.without_integral().a_xi == (0.0, 2028.0, 78.0)


def test_kinematic_tables_6_and_7_values() -> None:
    assert KinematicGains.paper_table6() == KinematicGains(10.0, 15.0, 12.0)
    assert KinematicGains.paper_table7() == KinematicGains(5.0, 5.0, 12.0)
    assert AdmittanceGains.paper() == AdmittanceGains(5.0, 12.0)


def test_table4_impedance_values() -> None:
    imp = Impedance.paper()
    assert (imp.tangential.m, imp.tangential.d, imp.tangential.k) == (3.0, 90.0, 1.5)
    assert (imp.normal.m, imp.normal.d, imp.normal.k) == (3.0, 150.0, 5000.0)
    assert (imp.rotational.m, imp.rotational.d, imp.rotational.k) == (0.2, 24.6, 34.4)


def test_non_hurwitz_third_order_gains_are_rejected_with_the_value() -> None:
    with pytest.raises(ConfigurationError, match=r"not Hurwitz.*a1·a2 = 100"):
        DynamicGains(a_eta=(1000.0, 10.0, 10.0), a_xi=(0.0, 1.0, 1.0), a_o=(1.0, 1.0))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"m": 0.0, "d": 1.0}, r"m must be > 0, got 0\.0"),
        ({"m": 1.0, "d": -2.0}, r"d must be > 0, got -2\.0"),
        ({"m": 1.0, "d": 1.0, "k": -1.0}, r"k must be >= 0, got -1\.0"),
        ({"m": float("nan"), "d": 1.0}, r"m must be finite"),
    ],
)
def test_impedance_params_reject_bad_values_naming_them(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        ImpedanceParams(**kwargs)


def test_gain_sequences_of_wrong_length_are_rejected() -> None:
    with pytest.raises(ConfigurationError, match=r"a_o must have 2 entries"):
        DynamicGains(a_eta=(0.0, 1.0, 1.0), a_xi=(0.0, 1.0, 1.0), a_o=(1.0,))
    with pytest.raises(ConfigurationError, match=r"a_xi must be > 0, got 0"):
        KinematicGains(a_eta=1.0, a_xi=0, a_r=1.0)


def test_nonlinear_stiffness_returning_negative_value_is_rejected() -> None:
    p = ImpedanceParams(m=1.0, d=1.0, k=lambda e: -1.0)
    with pytest.raises(ConfigurationError, match=r"k\(0\.5\) = -1\.0"):
        p.stiffness(0.5)


# --------------------------------------------------------------------------------- filter
def test_normal_impedance_step_response_matches_closed_form_within_2_percent() -> None:
    p = Impedance.paper().normal
    F = 20.0
    t = np.arange(0, 0.4 + DT / 2, DT)
    xs = _run_filter(p, F, DT, 0.4)
    exact = _exact_step_response(p, F, t)
    # explicit Euler at 1 ms with poles −25 ± 32i s⁻¹: about 1.3 % of the static deflection
    assert np.max(np.abs(xs - exact)) < 0.02 * F / p.k


def test_explicit_euler_error_is_first_order_in_dt() -> None:
    p = Impedance.paper().normal
    F = 10.0
    errs = []
    for dt in (2e-3, 1e-3, 5e-4):
        xs = _run_filter(p, F, dt, 0.2)
        t = np.arange(len(xs)) * dt
        errs.append(np.max(np.abs(xs - _exact_step_response(p, F, t))))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(1.7 < r < 2.3 for r in ratios), ratios


def test_filter_steady_state_is_force_over_stiffness_exactly() -> None:
    p = ImpedanceParams(m=3.0, d=150.0, k=5000.0)
    xs = _run_filter(p, 25.0, DT, 3.0)
    assert xs[-1] == pytest.approx(25.0 / 5000.0, rel=1e-9)


def test_step_returns_the_sample_used_and_advances_by_explicit_euler() -> None:
    p = ImpedanceParams(m=2.0, d=4.0, k=8.0)
    f = ImpedanceFilter(p, 0.01, n=1)
    f.reset([0.1], [0.2])
    s = f.step([1.0])
    assert s.x[0] == 0.1 and s.v[0] == 0.2
    assert s.a[0] == pytest.approx((1.0 - 4.0 * 0.2 - 8.0 * 0.1) / 2.0)
    assert f.x[0] == pytest.approx(0.1 + 0.01 * 0.2)
    assert f.v[0] == pytest.approx(0.2 + 0.01 * s.a[0])


def test_nonlinear_spring_static_deflection_solves_k_of_e_times_e_equals_force() -> None:
    k0, e0, F = 1000.0, 0.01, 30.0
    p = ImpedanceParams(m=3.0, d=150.0, k=lambda e: k0 * (1.0 + (e / e0) ** 2))
    x = _run_filter(p, F, DT, 3.0)[-1]
    assert k0 * (1.0 + (x / e0) ** 2) * x == pytest.approx(F, rel=1e-6)
    assert x < F / k0  # stiffening spring deflects less than the linear one


def test_filter_follows_moving_desired_reference_without_force() -> None:
    p = Impedance.paper().normal
    f = ImpedanceFilter(p, DT, n=1)
    w, a = 2.0 * math.pi * 0.5, 0.02
    f.reset([0.0], [a * w])
    worst = 0.0
    for i in range(2000):
        t = i * DT
        s = f.step(
            [0.0], [a * math.sin(w * t)], [a * w * math.cos(w * t)], [-a * w * w * math.sin(w * t)]
        )
        worst = max(worst, abs(s.x[0] - a * math.sin(w * t)))
    assert worst < 1e-3 * a


@settings(max_examples=25, deadline=None)
@given(
    m=st.floats(0.1, 10.0),
    d=st.floats(1.0, 200.0),
    k=st.floats(0.0, 5000.0),
    f1=st.floats(-50.0, 50.0),
    f2=st.floats(-50.0, 50.0),
)
def test_filter_is_linear_in_the_force(m: float, d: float, k: float, f1: float, f2: float) -> None:
    p = ImpedanceParams(m=m, d=d, k=k)
    filt = [ImpedanceFilter(p, DT, n=1) for _ in range(3)]
    for _ in range(50):
        x1 = filt[0].step([f1]).x[0]
        x2 = filt[1].step([f2]).x[0]
        x3 = filt[2].step([f1 + f2]).x[0]
        assert x3 == pytest.approx(x1 + x2, rel=1e-9, abs=1e-12)


def test_vector_filter_rows_use_their_own_parameters() -> None:
    imp = Impedance.paper()
    f = ImpedanceFilter([imp.tangential, imp.normal], DT)
    for _ in range(5000):
        f.step([3.0, 3.0])
    # tangential: still creeping (d/k = 60 s); normal: settled at F/k
    t = np.array([5000 * DT])
    assert f.x[0] == pytest.approx(_exact_step_response(imp.tangential, 3.0, t)[0], rel=1e-3)
    assert f.x[1] == pytest.approx(3.0 / 5000.0, rel=1e-6)


def test_identify_impedance_recovers_m_d_k_from_logged_filter_states() -> None:
    rng = np.random.default_rng(3)
    p = Impedance.paper().normal
    f = ImpedanceFilter(p, DT, n=1)
    freqs = rng.uniform(0.5, 15.0, 5)
    phases = rng.uniform(0, 2 * math.pi, 5)
    xs, vs, accs, fs = [], [], [], []
    for i in range(3000):
        F = 10.0 * np.sum(np.sin(2 * math.pi * freqs * i * DT + phases))
        s = f.step([F])
        xs.append(s.x[0])
        vs.append(s.v[0])
        accs.append(s.a[0])
        fs.append(F)
    m, d, k = identify_impedance(xs, vs, accs, fs)
    assert (m, d, k) == pytest.approx((p.m, p.d, p.k), rel=1e-9)
    _m2, d2, k2 = identify_impedance(xs, vs, accs, fs, fit_mass=False, mass=3.0)
    assert (d2, k2) == pytest.approx((p.d, p.k), rel=1e-9)


# ------------------------------------------------------------------------------ deviations
def test_sinusoidal_deviation_derivatives_match_finite_differences() -> None:
    dev = SinusoidalDeviation([0.02, -0.01], 0.5, phase=0.3, offset=[0.001, 0.0])
    h = 1e-5
    for t in (0.0, 0.37, 1.9):
        s = dev(t)
        sp, sm = dev(t + h), dev(t - h)
        np.testing.assert_allclose(s.rate, (sp.value - sm.value) / (2 * h), rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose(s.accel, (sp.rate - sm.rate) / (2 * h), rtol=1e-6, atol=1e-10)
    assert dev(0.0).value == pytest.approx([0.001 + 0.02 * math.sin(0.3), -0.01 * math.sin(0.3)])


def test_paper_example3_deviation_has_20mm_amplitude_at_half_hertz() -> None:
    dev = SinusoidalDeviation([0.02, 0.0], 0.5)
    assert dev(0.5).value == pytest.approx([0.02, 0.0])  # quarter period of 2 s
    assert dev(2.0).value == pytest.approx([0.0, 0.0], abs=1e-15)


def test_deviation_dimension_must_match_the_manifold() -> None:
    assert as_deviation(None, 2).dim == 2
    assert as_deviation(0.003, 1).dim == 1
    with pytest.raises(ConfigurationError, match=r"deviation has dim 1.*2 transversal"):
        as_deviation(SinusoidalDeviation(0.01, 1.0), 2)
    with pytest.raises(ConfigurationError, match=r"frequency must be > 0 Hz, got -1"):
        SinusoidalDeviation(0.01, -1)


def test_zero_constant_and_function_deviations() -> None:
    assert np.all(ZeroDeviation(2)(5.0).value == 0.0)
    c = ConstantDeviation([0.01])
    assert c(1.0).value[0] == 0.01 and c(1.0).rate[0] == 0.0
    fd = FunctionDeviation(lambda t: (t, 1.0, 0.0), 1)
    s = fd(0.25)
    assert (s.value[0], s.rate[0], s.accel[0]) == (0.25, 1.0, 0.0)
