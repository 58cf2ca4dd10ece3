"""The compiled control laws, one kernel per equation of the paper.

Read top to bottom, one sample of a manifold law (:func:`nb_law_step`) is:

* (22) the operator's force in manifold coordinates, τ = E⁻ᵀ f;
* per translational row, the reference impedance (23)/(42) (:func:`nb_impedance_accel`) and
  the position law — dynamic (19)/(41), kinematic (31)/(45) — (:func:`nb_row`), with the
  domain-boundary law and pull-in where configured (:func:`nb_ends_rows`);
* the orientation law: geometric (26) (:func:`t_dynamic_orientation`) or (32)
  (:func:`t_kinematic_orientation`), or the Euler rows of (19)/(31) with J_a (50)
  (:func:`nb_analytic_terms`);
* the feedback transformation: torque (17)/(39) (:func:`nb_feedback_torque`) or velocity
  (29)/(43) (:func:`nb_feedback_velocity`);
* for the dynamic laws, friction compensation on the torque (:func:`nb_torque_stage`).

:func:`nb_law_step` reads everything by name: the law's record ``law`` (parameters ``P``,
reference state ``S``, telemetry ``tel``, boundary law ``end``; :mod:`vfix.control.workspace`),
the robot's record ``robot`` (J_g, D, n, φ_e, R_e: ``J``, ``D``, ``nle``, ``euler_zyx``,
``R`` of :func:`vfix.robot.records.robot_state_dtype`), the coordinates' terms ``coords``
(Ĵ, J̇̂q̇, η, ξ, ŷ̇, E: :class:`CoordinateTerms`), the orientation reference ``ori``
(σ_r, S_r, c_r) and the wrench; all of them views of the controller's workspace, which
:func:`vfix.control.sample_kernels.nb_law_sample` hands over. Every kernel returns a
:class:`~vfix.control.workspace.LawStatus` int instead of raising: the controller turns it into
a :mod:`vfix.errors` exception.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from vfix.control.redundancy import (
    TASK_DOF,
    nb_null_admittance,
    nb_posture_torque,
    nb_posture_velocity,
    nb_resolve_factored,
    nb_resolve_velocity,
    nb_task_factor_of,
)
from vfix.control.workspace import (
    END_RELEASE,
    END_SPRING,
    END_STOP,
    FF_MEASURED,
    FF_REFERENCE,
    STATUS_BAD_WRENCH,
    STATUS_E_SINGULAR,
    STATUS_JHAT_SINGULAR,
    STATUS_NONFINITE_COMMAND,
    STATUS_OK,
    STATUS_RELATIVE_EULER_SINGULAR,
)
from vfix.geometry.primitives import (
    nb_solve,
    nb_wrap,
    t_add,
    t_cross,
    t_euler,
    t_mat,
    t_mm,
    t_mtm,
    t_mtv,
    t_mv,
    t_rot,
    t_scale,
    t_solve3t,
    t_sub,
    t_T,
    t_T_dot,
    t_T_inv,
    t_vec,
)


@njit(cache=True)
def nb_analytic_terms(
    J_g: np.ndarray,
    jdq_g: np.ndarray,
    dq: np.ndarray,
    euler: np.ndarray,
    J_a: np.ndarray,
    jdq_a: np.ndarray,
) -> bool:
    """J_a = blockdiag(I, T⁻¹) J_g (50) and J̇_a q̇ = A J̇_g q̇ − [0; T⁻¹ Ṫ φ̇_e].

    Writes into ``J_a`` (6, n) and ``jdq_a`` (6,); returns False at |cos ϑ| < 1e-6.
    """
    e = t_vec(euler)
    ok, Ti = t_T_inv(e)
    if not ok:
        return False
    n = J_g.shape[1]
    w0 = 0.0
    w1 = 0.0
    w2 = 0.0
    for j in range(n):
        w0 += J_g[3, j] * dq[j]
        w1 += J_g[4, j] * dq[j]
        w2 += J_g[5, j] * dq[j]
        for i in range(3):
            J_a[i, j] = J_g[i, j]
            J_a[3 + i, j] = (
                Ti[3 * i] * J_g[3, j] + Ti[3 * i + 1] * J_g[4, j] + Ti[3 * i + 2] * J_g[5, j]
            )
    ed = t_mv(Ti, (w0, w1, w2))
    corr = t_mv(Ti, t_mv(t_T_dot(e, ed), ed))
    rot = t_mv(Ti, t_vec(jdq_g, 3))
    for i in range(3):
        jdq_a[i] = jdq_g[i]
        jdq_a[3 + i] = rot[i] - corr[i]
    return True


@njit(cache=True)
def nb_analytic_terms_ydot(
    J_g: np.ndarray,
    jdq_g: np.ndarray,
    dq: np.ndarray,
    euler: np.ndarray,
    J_a: np.ndarray,
    jdq_a: np.ndarray,
    ydot_a: np.ndarray,
) -> bool:
    """:func:`nb_analytic_terms` plus ẏ = J_a q̇ into ``ydot_a`` (6,); False if singular."""
    if not nb_analytic_terms(J_g, jdq_g, dq, euler, J_a, jdq_a):
        return False
    n = J_a.shape[1]
    for i in range(6):
        s = 0.0
        for j in range(n):
            s += J_a[i, j] * dq[j]
        ydot_a[i] = s
    return True


#: ``how`` of :func:`nb_row`: the row's own reference (hard: x^p = x^d, soft: the impedance).
ROW_OWN = 0
#: ``how`` of :func:`nb_row`: a soft row whose ẍ^p is given (end stops, released rows).
ROW_GIVEN = 1
#: ``how`` of :func:`nb_row`: a hard row offset from its external reference (pull-in).
ROW_OFFSET = 2


@njit(cache=True)
def nb_impedance_accel(i: int, tau: float, P: np.ndarray, S: np.ndarray) -> float:
    """ẍ^p of a soft row from the impedance (23)/(42): ẍ^d + (τ − d ė^pd − k e^pd)/m.

    Rows 3..5 are the ZYX-angle rows of (19)/(31): their error e^pd is wrapped to (−π, π].
    """
    epd = S.x_p[i] - S.x_d[i]
    if i >= 3:
        epd = nb_wrap(epd)
    return S.a_d[i] + (tau - P.d[i] * (S.v_p[i] - S.v_d[i]) - P.k[i] * epd) / P.m[i]


@njit(cache=True)
def nb_row(
    i: int,
    yi: float,
    ydi: float,
    tau: float,
    dynamic: bool,
    P: np.ndarray,
    S: np.ndarray,
    dt: float,
    v: np.ndarray,
    tel: np.ndarray,
    how: int,
    a_in: float,
    x_off: float,
    v_off: float,
) -> None:
    """One row of the reference + position law: impedance (23)/(42), then (19)/(41) or (31)/(45).

    ``how`` :data:`ROW_OWN` (0): the row's own reference (hard: x^p = x^d, soft: the
    impedance; ``a_in``, ``x_off``, ``v_off`` unused); :data:`ROW_GIVEN` (1): a soft row whose
    ẍ^p = ``a_in`` is given (end stops, released rows); :data:`ROW_OFFSET` (2): a hard row
    offset from its external reference by (``x_off``, ``v_off``, ``a_in``) (rate-limited
    pull-in). Rows 3..5 are the ZYX-angle rows of (19)/(31): their errors are wrapped to
    (−π, π] (rows 0..2, the translational/manifold rows, are not).

    Every argument is passed at every call (no defaults) and ``how`` as ``np.int64``: numba
    compiles a separate specialization for an omitted argument or a literal int/bool, and this
    kernel must compile once per run.
    """
    wrap = i >= 3
    if how == ROW_GIVEN:
        hard = False
    elif how == ROW_OFFSET:
        hard = True
    else:
        hard = P.hard[i] > 0.5
    if hard:
        if how == ROW_OFFSET:
            S.x_p[i] = S.x_d[i] + x_off
            S.v_p[i] = S.v_d[i] + v_off
            a_p = S.a_d[i] + a_in
        else:
            S.x_p[i] = S.x_d[i]
            S.v_p[i] = S.v_d[i]
            a_p = S.a_d[i]
    elif how == ROW_GIVEN:
        a_p = a_in
    else:
        a_p = nb_impedance_accel(i, tau, P, S)
    e = yi - S.x_p[i]
    if wrap:
        e = nb_wrap(e)
    ed = ydi - S.v_p[i]
    if dynamic:
        v[i] = a_p - P.a2[i] * ed - P.a1[i] * e - P.a0[i] * S.z[i]
        S.z[i] += dt * e
    else:
        v[i] = S.v_p[i] - P.a1[i] * e
    tel.x_p[i] = S.x_p[i]
    tel.v_p[i] = S.v_p[i]
    tel.a_p[i] = a_p
    tel.x_d[i] = S.x_d[i]
    tel.v_d[i] = S.v_d[i]
    tel.e[i] = e
    if not hard:
        S.x_p[i] += dt * S.v_p[i]
        S.v_p[i] += dt * a_p


@njit(cache=True, inline="always")
def nb_end_speed(d: float, rate: float, a_max: float, v_max: float) -> float:
    """Largest speed [m/s] of the reference toward an end at distance ``d`` [m] (stop mode).

    ``b(d) = (a/λ)(√(1 + 2λ²d/a) − 1)`` for d ≥ 0: ≈ λd near the end (an exponential
    approach at rate λ, so the end is never crossed), ≈ √(2ad) far from it, and the
    deceleration along it, b b' = a(1 − 1/√(1 + 2λ²d/a)), never exceeds ``a_max``. Beyond the
    end (d < 0) the reference returns at λ|d|, at most ``v_max``.
    """
    if d >= 0.0:
        return (a_max / rate) * (math.sqrt(1.0 + 2.0 * rate * rate * d / a_max) - 1.0)
    return max(rate * d, -v_max)


@njit(cache=True)
def nb_ends_rows(
    k: int,
    eta: np.ndarray,
    xi: np.ndarray,
    ydh: np.ndarray,
    tau_t: tuple,
    dynamic: bool,
    P: np.ndarray,
    S: np.ndarray,
    dt: float,
    v: np.ndarray,
    tel: np.ndarray,
    end: np.ndarray,
) -> None:
    """The translational rows of :func:`nb_law_step` with the domain-boundary law and pull-in.

    Tangential rows (k): the impedance (23a)/(42a) gives ẍ^p; then, with w = D (x^p − η) the
    reference's position relative to the TCP in edge coordinates (``end.dmap`` D; 1 for a path)
    and the TCP's distances ``lo``, ``hi`` to the ends:

    * stop: the reference velocity in edge coordinates is limited to
      −b(lo + w) ≤ D ẋ^p ≤ b(hi − w) (:func:`nb_end_speed`) at the next sample, i.e. ẍ^p is
      lowered just enough. x^p then never passes the end and the position law (19)/(41),
      (31)/(45) pulls the TCP to x^p with its own linear error dynamics: the stop is stable by
      construction. The limit is continuous in x^p, so ẋ^p is continuous (no velocity jolt).
    * spring: beyond an end the reference feels −k_e p − d_e ṗ (p the compression in edge
      coordinates), mapped by Dᵀ into the impedance (a soft end).
    * release: once the TCP is beyond an end the transversal rows become free (soft, k = 0,
      the tangential m and d), with ξ^p, ξ̇^p taken over from the measurement (bumpless);
      they are re-captured, through the pull-in, when the TCP is ``end.hyst`` inside again.

    Hard transversal rows with a pull-in offset o = x^p − x^d (``end.off``, set when a hard
    fixture starts off its manifold): ȯ follows −λ_p o limited to ``end.pull_v`` in norm, with
    |ö| ≤ ``end.pull_a``, until o = 0 (then x^p = x^d exactly as without pull-in).
    """
    mode = int(end.mode)
    dm = end.dmap
    at = np.zeros(2)
    for i in range(k):
        at[i] = nb_impedance_accel(i, tau_t[i], P, S)
    released = end.state == 2.0
    active = False
    if mode == END_STOP or mode == END_SPRING:
        w = np.zeros(2)
        u = np.zeros(2)
        stop = mode == END_STOP
        for j in range(k):
            for i in range(k):
                if stop:
                    w[j] += dm[2 * j + i] * (S.x_p[i] + dt * S.v_p[i] - eta[i])
                    u[j] += dm[2 * j + i] * (S.v_p[i] + dt * at[i])
                else:
                    w[j] += dm[2 * j + i] * (S.x_p[i] - eta[i])
                    u[j] += dm[2 * j + i] * S.v_p[i]
        if stop:
            changed = False
            for j in range(k):
                lo = end.lo[j]
                hi = end.hi[j]
                if math.isfinite(hi):
                    ub = nb_end_speed(hi - w[j], end.rate, end.a_max, end.v_max)
                    if u[j] > ub:
                        u[j] = ub
                        changed = True
                if math.isfinite(lo):
                    lb = -nb_end_speed(lo + w[j], end.rate, end.a_max, end.v_max)
                    if u[j] < lb:
                        u[j] = lb
                        changed = True
            if changed:
                active = True
                # D is unit upper triangular: back-substitution gives ẋ^p = D⁻¹ u
                vn1 = u[1] if k == 2 else 0.0
                vn0 = u[0] - dm[1] * vn1 if k == 2 else u[0]
                at[0] = (vn0 - S.v_p[0]) / dt
                if k == 2:
                    at[1] = (vn1 - S.v_p[1]) / dt
        else:
            f = np.zeros(2)
            for j in range(k):
                pen = w[j] - end.hi[j]
                if pen > 0.0:
                    f[j] = -end.k * pen - end.d * u[j]
                    active = True
                pen = -(end.lo[j] + w[j])
                if pen > 0.0:
                    f[j] = end.k * pen - end.d * u[j]
                    active = True
            if active:
                for i in range(k):
                    fi = 0.0
                    for j in range(k):
                        fi += dm[2 * j + i] * f[j]
                    at[i] += fi / P.m[i]
    elif mode == END_RELEASE:
        beyond = False
        inside = True
        for j in range(k):
            m = min(end.lo[j], end.hi[j])
            if m < 0.0:
                beyond = True
            if not m > end.hyst:
                inside = False
        if not released and beyond:
            released = True
            for i in range(k, 3):
                S.x_p[i] = xi[i - k]
                S.v_p[i] = ydh[i]
                end.off[i] = 0.0
                end.offd[i] = 0.0
        elif released and inside:
            released = False
            for i in range(k, 3):
                if P.hard[i] > 0.5 and end.pull_v > 0.0:
                    end.off[i] = S.x_p[i] - S.x_d[i]
                    end.offd[i] = S.v_p[i] - S.v_d[i]
                    end.pull_on = 1.0
    end.state = 2.0 if released else (1.0 if active else 0.0)
    end.released = 1.0 if released else 0.0
    own = np.int64(ROW_OWN)
    given = np.int64(ROW_GIVEN)
    for i in range(k):
        nb_row(i, eta[i], ydh[i], tau_t[i], dynamic, P, S, dt, v, tel, given, at[i], 0.0, 0.0)
    if released:
        for i in range(k, 3):
            a_free = (tau_t[i] - P.d[0] * S.v_p[i]) / P.m[0]
            nb_row(
                i, xi[i - k], ydh[i], tau_t[i], dynamic, P, S, dt, v, tel, given, a_free, 0.0, 0.0
            )
        return
    if end.pull_on != 0.0:
        # rate-limited pull-in of the hard rows: ȯ -> sat(−λ_p o), |ö| <= a_p
        rate = end.pull_rate
        target = np.zeros(3)
        nt = 0.0
        for i in range(k, 3):
            target[i] = -rate * end.off[i]
            nt += target[i] * target[i]
        nt = math.sqrt(nt)
        if nt > end.pull_v:
            for i in range(k, 3):
                target[i] *= end.pull_v / nt
        step = np.zeros(3)
        ns = 0.0
        for i in range(k, 3):
            step[i] = target[i] - end.offd[i]
            ns += step[i] * step[i]
        ns = math.sqrt(ns)
        amax = end.pull_a * dt
        if ns > amax:
            for i in range(k, 3):
                step[i] *= amax / ns
        done = True
        for i in range(k, 3):
            o = end.off[i]
            od = end.offd[i]
            if P.hard[i] > 0.5:
                nb_row(
                    i, xi[i - k], ydh[i], tau_t[i], dynamic, P, S, dt, v, tel,
                    np.int64(ROW_OFFSET), step[i] / dt, o, od,
                )  # fmt: skip
            else:
                nb_row(
                    i, xi[i - k], ydh[i], tau_t[i], dynamic, P, S, dt, v, tel, own, 0.0, 0.0, 0.0
                )
            end.off[i] = o + dt * od
            end.offd[i] = od + step[i]
            if abs(end.off[i]) > 1e-9 or abs(end.offd[i]) > 1e-7:
                done = False
        if done:
            end.pull_on = 0.0
            for i in range(k, 3):
                end.off[i] = 0.0
                end.offd[i] = 0.0
        return
    for i in range(k, 3):
        nb_row(i, xi[i - k], ydh[i], tau_t[i], dynamic, P, S, dt, v, tel, own, 0.0, 0.0, 0.0)


@njit(cache=True)
def t_dynamic_orientation(
    R_d: tuple,
    omega_d: tuple,
    omegadot_d: tuple,
    R_e: tuple,
    omega_e: tuple,
    phi_pd: tuple,
    dphi_pd: tuple,
    ddphi_pd: tuple,
    a_o1: float,
    a_o2: float,
) -> tuple:
    """Orientation law (26). Returns ``(ok, φ_ed, v_o)``; ok False if T(φ_ed) is singular."""
    phi_ed = t_euler(t_mtm(R_d, R_e))
    ok, Ti = t_T_inv(phi_ed)
    if not ok:
        return (False, phi_ed, (0.0, 0.0, 0.0))
    dw = t_sub(omega_e, omega_d)
    dphi_ed = t_mv(Ti, t_mtv(R_d, dw))
    bdot = t_add(t_cross(omega_d, dw), t_mv(R_d, t_mv(t_T_dot(phi_ed, dphi_ed), dphi_ed)))
    inner = t_add(
        ddphi_pd,
        t_add(t_scale(a_o2, t_sub(dphi_pd, dphi_ed)), t_scale(a_o1, t_sub(phi_pd, phi_ed))),
    )
    v_o = t_add(t_add(omegadot_d, bdot), t_mv(R_d, t_mv(t_T(phi_ed), inner)))
    return (True, phi_ed, v_o)


@njit(cache=True)
def t_kinematic_orientation(
    R_d: tuple, omega_d: tuple, R_e: tuple, phi_pd: tuple, dphi_pd: tuple, a_r: float
) -> tuple:
    """Orientation law (32) with R_p = R_d R(φ_pd), ω_p = ω_d + R_d T(φ_pd) φ̇_pd.

    Returns ``(φ_ep, v_o)``.
    """
    R_p = t_mm(R_d, t_rot(phi_pd))
    omega_p = t_add(omega_d, t_mv(R_d, t_mv(t_T(phi_pd), dphi_pd)))
    phi_ep = t_euler(t_mtm(R_p, R_e))
    v_o = t_sub(omega_p, t_mv(R_p, t_mv(t_T(phi_ep), t_scale(a_r, phi_ep))))
    return (phi_ep, v_o)


@njit(cache=True)
def nb_dynamic_orientation_input(
    R_d: np.ndarray,
    omega_d: np.ndarray,
    omegadot_d: np.ndarray,
    R_e: np.ndarray,
    omega_e: np.ndarray,
    phi_pd: np.ndarray,
    dphi_pd: np.ndarray,
    ddphi_pd: np.ndarray,
    a_o1: float,
    a_o2: float,
    phi_ed_out: np.ndarray,
    v_o: np.ndarray,
) -> bool:
    """Array interface of (26); writes φ_ed and v_o; False if T(φ_ed) is singular."""
    ok, phi_ed, out = t_dynamic_orientation(
        t_mat(R_d),
        t_vec(omega_d),
        t_vec(omegadot_d),
        t_mat(R_e),
        t_vec(omega_e),
        t_vec(phi_pd),
        t_vec(dphi_pd),
        t_vec(ddphi_pd),
        a_o1,
        a_o2,
    )
    for i in range(3):
        phi_ed_out[i] = phi_ed[i]
        v_o[i] = out[i]
    return ok


@njit(cache=True)
def nb_kinematic_orientation_input(
    R_d: np.ndarray,
    omega_d: np.ndarray,
    R_e: np.ndarray,
    phi_pd: np.ndarray,
    dphi_pd: np.ndarray,
    a_r: float,
    phi_ep_out: np.ndarray,
    v_o: np.ndarray,
) -> None:
    """Array interface of (32); writes φ_ep and v_o."""
    phi_ep, out = t_kinematic_orientation(
        t_mat(R_d), t_vec(omega_d), t_mat(R_e), t_vec(phi_pd), t_vec(dphi_pd), a_r
    )
    for i in range(3):
        phi_ep_out[i] = phi_ep[i]
        v_o[i] = out[i]


class CoordinateTerms(NamedTuple):
    """What the law reads of the manifold coordinates (views of the coordinates block)."""

    J_hat: np.ndarray  # Ĵ = L J (6, n) (13)/(38)
    Jdot_hat_qdot: np.ndarray  # J̇̂ q̇ (6,) (dynamic laws)
    eta: np.ndarray  # η (k,) [m], tangential coordinates
    xi: np.ndarray  # ξ (3 − k,) [m], transversal coordinates
    y_hat_dot: np.ndarray  # ŷ̇ = Ĵ q̇ (6,) [η̇; ξ̇; ω or φ̇_e]
    E: np.ndarray  # E (3, 3), the translational rows' map: L = blockdiag(E, I)


@njit(cache=True)
def nb_law_step(law: Any, robot: Any, coords: CoordinateTerms, ori: Any, wrench: np.ndarray) -> int:
    """One sample of a manifold law (see the module docstring). Returns a LawStatus int.

    Args:
        law: the law's record (:func:`vfix.control.workspace.law_dtype`): parameters ``P``,
            reference state ``S`` (updated for the next sample), telemetry ``tel`` (the command
            in ``tel.cmd``), the domain-boundary law ``end`` (:func:`nb_ends_rows`; mode 0 and
            no pull-in: none), the sample time ``dt`` [s] and the kind: ``dynamic`` (torque
            (17)/(39)) or not (velocity (29)/(43)), ``analytic`` (Euler rows with J_a) or not.
        robot: the robot's record of the sample
            (:func:`vfix.robot.records.robot_state_dtype`): J_g ``J`` (6, n), ``D`` (n, n),
            n(q, q̇) ``nle`` (n,), φ_e ``euler_zyx`` (3,), R_e ``R`` (3, 3), read by name.
        coords: Ĵ, J̇̂ q̇, η, ξ, ŷ̇, E by name (:class:`CoordinateTerms`); k = len(η).
        ori: the orientation reference record
            (:data:`vfix.control.workspace.ORIENTATION_REFERENCE`): σ_r, S_r, c_r.
        wrench: the operator wrench f_op = [f; m] (6,) [N; N m], world axes about the TCP.
    """
    P = law.P
    S = law.S
    tel = law.tel
    end = law.end
    dt = law.dt
    dynamic = law.dynamic != 0.0
    eta = coords.eta
    xi = coords.xi
    ydh = coords.y_hat_dot
    k = eta.shape[0]
    for i in range(6):
        if not math.isfinite(wrench[i]):
            return STATUS_BAD_WRENCH
    f = t_vec(wrench)
    m_op = t_vec(wrench, 3)
    # (22): translational rows of Ĵ⁻ᵀ τ_ext = L⁻ᵀ f_op, i.e. τ = E⁻ᵀ f.
    ok, tau_t = t_solve3t(t_mat(coords.E), f)
    if not ok:
        return STATUS_E_SINGULAR
    v = np.zeros(6)
    own = np.int64(ROW_OWN)
    if end.mode != 0.0 or end.pull_on != 0.0:
        nb_ends_rows(k, eta, xi, ydh, tau_t, dynamic, P, S, dt, v, tel, end)
        for i in range(3):
            tel.force[i] = tau_t[i]
    else:
        # per row: the impedance (23)/(42), then (19)/(41) or (31)/(45) into v[i]
        for i in range(3):
            yi = eta[i] if i < k else xi[i - k]
            nb_row(i, yi, ydh[i], tau_t[i], dynamic, P, S, dt, v, tel, own, 0.0, 0.0, 0.0)
            tel.force[i] = tau_t[i]
    # σ_r rates: σ̇_r = S_r η̇ (measured η̇ in the dynamic law, commanded v_η in the kinematic
    # law), σ̈_r = S_r v_η + c_r (dynamic law only).
    sig = t_vec(ori.sigma_r)
    S_r = ori.S_r
    sd = [0.0, 0.0, 0.0]
    sdd = [0.0, 0.0, 0.0]
    for i in range(3):
        a = 0.0
        b = 0.0
        for j in range(k):
            a += S_r[i, j] * (ydh[j] if dynamic else v[j])
            b += S_r[i, j] * v[j]
        sd[i] = a
        sdd[i] = b + ori.c_r[i] if dynamic else 0.0
    sdot = (sd[0], sd[1], sd[2])
    sddot = (sdd[0], sdd[1], sdd[2])
    T_s = t_T(sig)
    omega_d = t_mv(T_s, sdot)  # ω_d = T(σ_r) σ̇_r
    for i in range(3):
        tel.omega_d[i] = omega_d[i]
    if law.analytic != 0.0:
        # Rows 3..5 of (19)/(31) in ZYX angles; τ_r = Tᵀ(φ_e) m_op (rows of Ĵ_a⁻ᵀ τ_ext).
        euler_e = robot.euler_zyx
        tau_r = t_mtv(t_T(t_vec(euler_e)), m_op)
        for i in range(3):
            S.x_d[3 + i] = sig[i]
            S.v_d[3 + i] = sdot[i]
            S.a_d[3 + i] = sddot[i]
            tel.phi_ed[i] = nb_wrap(euler_e[i] - sig[i])
            tel.phi_ep[i] = 0.0
            nb_row(
                3 + i, euler_e[i], ydh[3 + i], tau_r[i], dynamic, P, S, dt, v, tel,
                own, 0.0, 0.0, 0.0,
            )  # fmt: skip
            tel.force[3 + i] = tau_r[i]
    else:
        R_d = t_rot(sig)
        R_e = t_mat(robot.R)
        hard = P.hard[3] > 0.5
        if hard:
            phi_pd = (0.0, 0.0, 0.0)
            dphi_pd = (0.0, 0.0, 0.0)
        else:
            phi_pd = t_vec(S.x_p, 3)
            dphi_pd = t_vec(S.v_p, 3)
        # (25): μ^d = Tᵀ(φ_pd) R_dᵀ m_op
        mu = t_mtv(t_T(phi_pd), t_mtv(R_d, m_op))
        if hard:
            ddphi_pd = (0.0, 0.0, 0.0)
        else:
            ddphi_pd = (
                (mu[0] - P.d[3] * dphi_pd[0] - P.k[3] * phi_pd[0]) / P.m[3],
                (mu[1] - P.d[4] * dphi_pd[1] - P.k[4] * phi_pd[1]) / P.m[4],
                (mu[2] - P.d[5] * dphi_pd[2] - P.k[5] * phi_pd[2]) / P.m[5],
            )
        omega_e = t_vec(ydh, 3)
        if dynamic:
            # ω̇_d = T(σ_r) σ̈_r + Ṫ(σ_r, σ̇_r) σ̇_r, then (26)
            omegadot_d = t_add(t_mv(T_s, sddot), t_mv(t_T_dot(sig, sdot), sdot))
            ok, phi_ed, v_o = t_dynamic_orientation(
                R_d,
                omega_d,
                omegadot_d,
                R_e,
                omega_e,
                phi_pd,
                dphi_pd,
                ddphi_pd,
                P.a1[3],
                P.a2[3],
            )
            for i in range(3):
                tel.phi_ed[i] = phi_ed[i]
            if not ok:
                return STATUS_RELATIVE_EULER_SINGULAR
            phi_ep = (0.0, 0.0, 0.0)
        else:
            # (32) on the compliant frame R_p = R_d R(φ_pd)
            phi_ed = t_euler(t_mtm(R_d, R_e))
            phi_ep, v_o = t_kinematic_orientation(R_d, omega_d, R_e, phi_pd, dphi_pd, P.a1[3])
        for i in range(3):
            j = 3 + i
            v[j] = v_o[i]
            tel.x_p[j] = phi_pd[i]
            tel.v_p[j] = dphi_pd[i]
            tel.a_p[j] = ddphi_pd[i]
            tel.x_d[j] = sig[i]
            tel.v_d[j] = sdot[i]
            tel.force[j] = mu[i]
            tel.e[j] = phi_ed[i] - phi_pd[i]
            tel.phi_ed[i] = phi_ed[i]
            tel.phi_ep[i] = phi_ep[i]
            if hard:
                S.x_p[j] = 0.0
                S.v_p[j] = 0.0
            else:
                S.x_p[j] = phi_pd[i] + dt * dphi_pd[i]
                S.v_p[j] = dphi_pd[i] + dt * ddphi_pd[i]
    for i in range(6):
        tel.v[i] = v[i]
    # Feedback transformation: τ_d of (17)/(39), or q̇_ref = Ĵ⁻¹ v of (29)/(43); for n > 6
    # with the null-space behaviour law.ns (vfix.control.redundancy).
    if dynamic:
        return nb_feedback_torque(
            coords.J_hat,
            v,
            coords.Jdot_hat_qdot,
            robot.J,
            robot.D,
            robot.nle,
            wrench,
            tel.cmd,
            law.ns,
            robot.q[:],
            robot.dq[:],
            law.tau_adm[:],
        )
    return nb_feedback_velocity(coords.J_hat, v, tel.cmd, law.ns, robot.q[:])


@njit(cache=True)
def nb_command_status(cmd: np.ndarray) -> int:
    """STATUS_OK, or STATUS_NONFINITE_COMMAND if any entry of ``cmd`` is not finite."""
    for i in range(cmd.shape[0]):
        if not math.isfinite(cmd[i]):
            return STATUS_NONFINITE_COMMAND
    return STATUS_OK


@njit(cache=True)
def nb_feedback_torque(
    J_hat: np.ndarray,
    v: np.ndarray,
    jdhq: np.ndarray,
    J_g: np.ndarray,
    D: np.ndarray,
    nle: np.ndarray,
    wrench: np.ndarray,
    cmd: np.ndarray,
    ns: Any,
    q: np.ndarray,
    dq: np.ndarray,
    tau_adm: np.ndarray,
) -> int:
    """Dynamic feedback transformation (17)/(39): τ_d = n − J_gᵀ f_op + D Ĵ⁻¹ (v − J̇̂ q̇).

    ``v`` (6,) the new input of the linearized system (overwritten with v − J̇̂ q̇), ``cmd``
    (n,) receives τ_d [N m]. Returns STATUS_JHAT_SINGULAR if Ĵ is singular,
    STATUS_NONFINITE_COMMAND if τ_d is not finite, else STATUS_OK.

    For n > 6 joints Ĵ⁻¹ is the dynamically consistent resolution
    (:func:`vfix.control.redundancy.nb_resolve_metric` with W = D, g = τ0, which also returns
    D q̈ for the command; on the sample's one factorization of Ĵ,
    :func:`~vfix.control.redundancy.nb_task_factor_of`): q̈ = D⁻¹τ0 + D⁻¹Ĵᵀ Λ (v − J̇̂ q̇
    − Ĵ D⁻¹ τ0), so D q̈ = Ĵᵀ Λ (v − J̇̂ q̇) + N̄ᵀ τ0 with the posture torque τ0 of the
    null-space record ``ns`` at q, q̇ (n,) (:func:`~vfix.control.redundancy.nb_posture_torque`)
    plus the null-space admittance's τ_adm (n,) [N m] = K_n (q_r − q_rest), the posture
    reference's displacement (:func:`~vfix.control.redundancy.nb_null_admittance`, driven by
    :func:`nb_torque_stage`; n = 6 does not read it); Ĵ q̈ = v − J̇̂ q̇ exactly, as for n = 6.
    """
    for i in range(v.shape[0]):
        v[i] -= jdhq[i]
    n = J_g.shape[1]
    x = np.empty(n)
    if n == TASK_DOF:
        if not nb_solve(J_hat, v, x):
            return STATUS_JHAT_SINGULAR
        for i in range(n):
            s = nle[i]
            for j in range(6):
                s -= J_g[j, i] * wrench[j]
            for j in range(n):
                s += D[i, j] * x[j]
            cmd[i] = s
        return nb_command_status(cmd)
    # n > 6: q̈ and D q̈ from one resolution with g = W x0 = τ0 (no solve for D⁻¹ τ0)
    tau0 = np.empty(n)
    nb_posture_torque(ns, q, dq, tau0)
    for i in range(n):
        tau0[i] += tau_adm[i]
        ns.x0[i] = tau0[i]
    Dx = np.empty(n)
    if not nb_task_factor_of(ns, J_hat):  # Ĵ factored once for the sample's resolutions
        return STATUS_JHAT_SINGULAR
    lu, perm, z = ns.task_lu[:], ns.task_perm[:], ns.task_z[:]
    if not nb_resolve_factored(lu, perm, z, D.reshape((n, n)), v, tau0, x, Dx):
        return STATUS_JHAT_SINGULAR
    for i in range(n):
        s = nle[i]
        for j in range(6):
            s -= J_g[j, i] * wrench[j]
        cmd[i] = s + Dx[i]
    return nb_command_status(cmd)


@njit(cache=True)
def nb_feedback_velocity(
    J_hat: np.ndarray, v: np.ndarray, cmd: np.ndarray, ns: Any, q: np.ndarray
) -> int:
    """Kinematic feedback transformation (29)/(43): q̇_ref = Ĵ⁻¹ v.

    ``v`` (6,) the new input of the linearized system, ``cmd`` (n,) receives q̇_ref [rad/s].
    Returns STATUS_JHAT_SINGULAR if Ĵ is singular, STATUS_NONFINITE_COMMAND if q̇_ref is not
    finite, else STATUS_OK.

    For n > 6 joints the projected secondary task
    (:func:`vfix.control.redundancy.nb_resolve_velocity`, W = B_n, = I for a scalar damping):
    q̇_ref = Ĵ⁺ v + (I − Ĵ⁺Ĵ) q̇0 with the posture velocity q̇0 of the null-space record ``ns``
    at q (n,) (:func:`~vfix.control.redundancy.nb_posture_velocity`); Ĵ q̇_ref = v exactly,
    as for n = 6.
    """
    n = J_hat.shape[1]
    if n == TASK_DOF:
        if not nb_solve(J_hat, v, cmd[:]):  # [:]: a plain array even for a record field, so
            return STATUS_JHAT_SINGULAR  # the solve compiles once for every caller
        return nb_command_status(cmd)
    dq0 = np.empty(n)
    nb_posture_velocity(ns, q, dq0)
    if not nb_resolve_velocity(ns, J_hat, v, dq0, cmd[:]):
        return STATUS_JHAT_SINGULAR
    return nb_command_status(cmd)


@njit(cache=True)
def nb_torque_stage(
    law: Any,
    fc: Any,
    robot: Any,
    coords: CoordinateTerms,
    wrench: np.ndarray,
    dq: np.ndarray,
) -> int:
    """Friction handling of the dynamic laws on the torque ``tel.cmd`` of (17)/(39).

    ``law`` is the law's record (its telemetry ``tel``, ``dt``, ``analytic``), ``fc`` the
    friction record (:func:`vfix.control.workspace.friction_dtype`), ``robot`` and ``coords``
    the law's inputs (:func:`nb_law_step`), ``wrench`` (6,) f_op, ``dq`` (n,) q̇ [rad/s].
    Returns STATUS_OK, or STATUS_NONFINITE_COMMAND.

    With τ_f(q̇) the model's friction inside n (``nle``), n_rb = n − τ_f(q̇) and the command
    of :func:`nb_law_step` τ = n − J_gᵀ f + D x, the new command is
    ``τ_d = τ − τ_f(q̇) + τ_ff + b̂ + ĉ ⊙ s`` (docs/equations.md, "Friction"): τ_ff the
    feedforward (``fc.mode``: the model's friction at q̇_r = Ĵ⁻¹ ŷ̇^p (n > 6: the solution of
    Ĵ q̇_r = ŷ̇^p nearest to q̇ in the metric B_n, i.e. the measured self-motion velocity in the
    null space), at q̇, or none), s = tanh(q̇_r / v_ff) and (b̂, ĉ) the disturbance estimate.
    Over the period [t_{k−1}, t_k] the plant obeys ∫ D q̈ = ∫ (τ_d + J_gᵀ f − n_rb − τ_f,plant);
    with D̄ = (D_{k−1} + D_k)/2 the momentum balance gives the unexplained torque
    ``d_k = u_{k−1} − (n_rb,k−1 + n_rb,k)/2 − D̄ (q̇_k − q̇_{k−1})/dt``,
    u = sat(τ_d) + J_gᵀ f − τ_ff (the measured operator torque is part of the model), and with
    r = d_k − b̂ − ĉ ⊙ s_{k−1}: ``b̂ += α r``, ``ĉ += α_c s_{k−1} r`` (α = 1 − exp(−K_O dt),
    α_c = 1 − exp(−K_C dt)), |b̂_i| <= limit_i, −τ_c,i <= ĉ_i <= limit_i. Writes the new
    command, the state and ``fc.ff`` (τ_ff + ĉ ⊙ s), ``fc.dhat`` (b̂), ``fc.qdr``.

    For n > 6 with the observer on, the external torque it estimates,
    τ̂_ext = τ̂_f(q̇) − (τ_ff + b̂ + ĉ ⊙ s), drives the null-space admittance
    (:func:`vfix.control.redundancy.nb_null_admittance`, the state ``law.tau_adm`` the next
    sample's posture torque adds): the compensation still rejects friction and model errors in
    every joint direction, and the posture reference yields to a push on the arm's
    self-motion (docs/redundancy.md, "Disturbances").
    """
    tel = law.tel
    dt = law.dt
    J_hat = coords.J_hat
    J_g = robot.J
    D = robot.D
    nle = robot.nle
    inv_vs = fc.inv_vs_model
    mode = int(fc.mode)
    n = J_g.shape[1]
    nrb = np.empty(n)
    for i in range(n):
        f_m = 0.0
        if inv_vs > 0.0:
            f_m = fc.visc[i] * dq[i] + fc.coul[i] * math.tanh(dq[i] * inv_vs)
        nrb[i] = nle[i] - f_m
        fc.ff[i] = f_m if mode == FF_MEASURED else 0.0
        fc.qdr[i] = 0.0
    if mode == FF_REFERENCE and inv_vs > 0.0:
        # ŷ̇^p: translational rows and (Euler mode) the Euler-rate rows as used by the law;
        # geometric orientation: ω_p = ω_d + R_d T(φ_pd) φ̇_pd
        yr = np.empty(6)
        for i in range(6):
            yr[i] = tel.v_p[i]
        if law.analytic == 0.0:
            R_d = t_rot(t_vec(tel.x_d, 3))
            w_pd = t_mv(R_d, t_mv(t_T(t_vec(tel.x_p, 3)), t_vec(tel.v_p, 3)))
            for i in range(3):
                yr[3 + i] = tel.omega_d[i] + w_pd[i]
        qr = np.empty(n)
        if n == TASK_DOF:
            solved = nb_solve(J_hat, yr, qr)
        else:  # B_n-weighted, nearest to q̇: the measured self-motion velocity in the null space
            x0 = np.empty(n)  # a plain array whatever dq is: one compiled resolution
            for i in range(n):
                x0[i] = dq[i]
            solved = nb_resolve_velocity(law.ns, J_hat, yr, x0, qr)
        if solved:
            inv_ff = fc.inv_vs_ff
            for i in range(n):
                fc.qdr[i] = qr[i]
                fc.ff[i] = fc.visc[i] * qr[i] + fc.coul[i] * math.tanh(qr[i] * inv_ff)
    alpha = fc.alpha
    alpha_c = fc.alpha_c
    if alpha > 0.0:
        inv_ff = fc.inv_vs_ff
        if fc.primed > 0.5:
            inv_dt = 1.0 / dt
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += (fc.D_prev[i, j] + D[i, j]) * (dq[j] - fc.dq_prev[j])
                d = fc.u_prev[i] - 0.5 * (fc.n_prev[i] + nrb[i]) - 0.5 * acc * inv_dt
                # d ≈ b + c s: b (fc.dhat) the direction-free part, c (fc.chat) the error of
                # the Coulomb level along the regressor s of the previous sample
                sp = fc.s_prev[i]
                r = d - fc.dhat[i] - fc.chat[i] * sp
                lim = fc.limit[i]
                dh = fc.dhat[i] + alpha * r
                fc.dhat[i] = min(max(dh, -lim), lim)
                if alpha_c > 0.0:
                    ch = fc.chat[i] + alpha_c * sp * r
                    fc.chat[i] = min(max(ch, -fc.coul[i]), lim)
        for i in range(n):
            s_i = math.tanh(fc.qdr[i] * inv_ff) if alpha_c > 0.0 else 0.0
            fc.s_prev[i] = s_i
            fc.dq_prev[i] = dq[i]
            fc.n_prev[i] = nrb[i]
            for j in range(n):
                fc.D_prev[i, j] = D[i, j]
        fc.primed = 1.0
    for i in range(n):
        jtw = 0.0
        for j in range(6):
            jtw += J_g[j, i] * wrench[j]
        f_m = nle[i] - nrb[i]
        ff_model = fc.ff[i]
        ff = ff_model + fc.chat[i] * fc.s_prev[i] if alpha > 0.0 else ff_model
        tau = tel.cmd[i] - f_m + ff + fc.dhat[i]
        tel.cmd[i] = tau
        tm = fc.tau_max[i]
        fc.u_prev[i] = min(max(tau, -tm), tm) + jtw - ff_model
        fc.ff[i] = ff  # telemetry: the whole feedforward (model + adapted level)
    if n > TASK_DOF and alpha > 0.0:
        # the external torque the observer estimates, τ_ext ≈ τ̂_f(q̇) − (τ_ff + b̂ + ĉ ⊙ s),
        # and the part of the plant's friction the model cannot tell (where a joint may stick)
        ext = np.empty(n)
        width = np.empty(n)
        for i in range(n):
            ext[i] = nle[i] - nrb[i] - fc.ff[i] - fc.dhat[i]
            stick = 1.0 - abs(math.tanh(dq[i] * inv_vs)) if inv_vs > 0.0 else 1.0
            width[i] = fc.coul[i] * stick
        nb_null_admittance(law.ns, J_hat, ext, width, dt, law.tau_adm[:])
    return nb_command_status(tel.cmd)
