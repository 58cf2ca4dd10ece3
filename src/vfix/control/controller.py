"""Shared base of the manifold-stabilizing control laws (dynamic/kinematic SFC and PFC).

One sample of every law is (Sec. II, App. A)::

    robot.compute(q, q̇)                      p, R, φ_e, J_g, J̇_g q̇, D, n
    coordinates.update(p, J q̇, J, J̇ q̇)      η, ξ, Ĵ = L J, J̇̂ q̇, E          (12)–(14), (37)–(38)
    references                                 impedance (23)/(25)/(42), Δσ(t) (34)/(35), σ_r(θ*)
    position law                               (19)/(41) dynamic, (31)/(45) kinematic
    orientation law                            (26) dynamic, (32) kinematic (geometric J)
                                               or Euler rows of (19)/(31) (analytic J_a)
    feedback transformation                    (17)/(39): τ_d, or (29)/(43): q̇_ref

Uniform row formulation. Both a surface (k = 2) and a path (k = 1) have three translational
manifold coordinates ``y_t^ = [η (k); ξ (3 − k)]``; row ``i`` of the inner loop has its own
impedance ``(m_i, d_i, k_i)``, gains and a *hard* flag. A hard row tracks its external reference
directly (``x^p = x^d``, e.g. ``ξ^p = Δσ(t)``); a soft row filters it through the impedance
``m ë^pd + d ė^pd + k e^pd = τ_i`` with ``e^pd = x^p − x^d`` and ``τ_i`` row ``i`` of
``Ĵ⁻ᵀ τ_ext = L⁻ᵀ f_op`` (22). Tangential rows are always soft (their desired position η^d is
anchored at the measured η on :meth:`ManifoldController.reset`).

Reference integration (explicit Euler, the paper's choice). At sample ``k`` the stored reference
``(x_k, ẋ_k)`` is used; ``ẍ_k`` is computed from it and the force measured at sample ``k``;
then ``x_{k+1} = x_k + dt ẋ_k`` and ``ẋ_{k+1} = ẋ_k + dt ẍ_k``. The integral of the position
error (Table III's ``a_0``) is ``z_{k+1} = z_k + dt e_k`` with ``z_0 = 0``. The state therefore
always holds the reference for the *next* sample; telemetry reports the values that were used.

Orientation (geometric Jacobian, Sec. II-A.6 and II-B): R_d = R(σ_r(θ*)); the compliant frame
R_p = R_d R(φ_pd) follows the impedance (25) driven by ``μ^d = Tᵀ(φ_pd) R_dᵀ m_op``; ``hard``
means φ_pd ≡ 0. Only the *relative* rotations φ_ed = ZYX(R_dᵀ R_e) and φ_ep = ZYX(R_pᵀ R_e) are
inverted, so the laws stay regular when the tool's absolute ZYX angle ϑ passes ±90°.

For a non-constant σ_r the rates use θ̇* = Υ⁻¹ η̇ (exact by (7)) and, in the dynamic law,
θ̈* = Υ⁻¹(v_η − Υ̇ θ̇*) with the tangential input v_η (exact because η̈ = v_η after (17)); the
kinematic law uses η̇ = v_η (exact after (29)). See :mod:`vfix.control.references`.

Hot path. With a :class:`vfix.robot.Robot`, the built-in ``PathCoordinates``/
``SurfaceCoordinates`` on compiled manifolds and a constant σ_r, one sample after the first is
one numba call (``nb_sample_*``): the robot kernel (kinematic laws: the robot's compiled forward
kinematics, no Pinocchio call; dynamic laws: after one ``computeAllTerms``), J_a for the
analytic-Jacobian laws, the wrench (``step_sensor``: converted from sensor axes with the TCP
rotation and the constant sensor pose on the TCP's link), the coordinates' kernel and
:func:`nb_law_step_ws`, all on one persistent workspace per controller (``W_*`` layout: robot
and coordinates blocks, parameters, reference state, telemetry, wrench). Where that does not
apply (σ_r(θ*), Python manifolds, ``strict`` path coordinates, other joints) the same stages run
as separate kernels on the same workspace (the split path, :meth:`ManifoldController._fast_path`);
other robots or coordinates (proxies, wrappers) go through ``robot.compute`` and
``coordinates.update``. The values are the same, except that on the hot path of a kinematic law
the coordinates get J̇q̇ = 0 (only their J̇̂q̇ changes, which (29)/(43) do not use) and the
compiled kinematics agree with Pinocchio to round-off. ``telemetry_into`` gathers the
:meth:`~ManifoldController.telemetry` values from the workspace with one precomputed index table.
"""

from __future__ import annotations

import logging
import math
from typing import Any, ClassVar, Literal

import numpy as np
from numba import njit

from vfix._validate import as_positive, as_vector
from vfix.control.contract import ControllerBase
from vfix.control.gains import (
    DynamicGains,
    FrictionCompensation,
    Impedance,
    ImpedanceParams,
    KinematicGains,
)
from vfix.control.manifold_state import ManifoldState
from vfix.control.references import Deviation, OrientationReference, ZeroDeviation, as_deviation
from vfix.errors import ConfigurationError, SingularityError
from vfix.geometry import _curve_kernels as ck
from vfix.geometry import _surface_kernels as skern
from vfix.geometry.primitives import MIN_COS as _MIN_COS
from vfix.geometry.primitives import (  # noqa: F401 - re-exported for the law modules
    nb_euler_from_matrix,
    nb_matrix_from_euler,
    nb_sensor_wrench,
    nb_solve,
    nb_T,
    nb_T_inv,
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
from vfix.geometry.rotations import (
    euler_rate_matrix_zyx,
    euler_zyx_from_matrix,
    matrix_from_euler_zyx,
)
from vfix.robot.robot import (
    OUT_EULER,
    OUT_J,
    OUT_JDQ,
    OUT_R,
    OUT_SIZE,
    _chain_kinematics_into,
    _state_into,
)

__all__ = [
    "Controller",
    "DynamicManifoldController",
    "KinematicManifoldController",
    "ManifoldController",
    "OrientationJacobian",
    "OrientationMode",
    "ReferenceState",
    "TransversalMode",
]

logger = logging.getLogger(__name__)

TransversalMode = Literal["hard", "soft"]
OrientationMode = Literal["hard", "soft"]
OrientationJacobian = Literal["geometric", "analytic"]


# --- parameter / state / telemetry layouts (shared with the kernels) --------------------------
P_M, P_D, P_K, P_A0, P_A1, P_A2, P_HARD = range(7)
S_XP, S_VP, S_XD, S_VD, S_AD, S_Z = range(6)
TEL_XP = 0  # (6) reference positions used: [η^p, ξ^p, φ_pd or y_r^p]
TEL_VP = 6  # (6) reference velocities used
TEL_AP = 12  # (6) reference accelerations used
TEL_XD = 18  # (6) external references used: [η^d, ξ^d, σ_r]
TEL_VD = 24  # (6)
TEL_FORCE = 30  # (6) projected operator wrench: [τ_∥, τ_⊥ (τ_⋔), μ^d or τ_r]
TEL_V = 36  # (6) new input v of the linearized system
TEL_E = 42  # (6) position errors e^p = y − y^p (rotational: φ_ed − φ_pd or wrapped Euler)
TEL_PHI_ED = 48  # (3) φ_ed = ZYX(R_dᵀ R_e) (Euler mode: wrap(φ_e − σ_r))
TEL_PHI_EP = 51  # (3) φ_ep = ZYX(R_pᵀ R_e) (kinematic geometric law)
TEL_OMEGA_D = 54  # (3) ω_d [rad/s]
TEL_CMD = 57  # (6) the command τ_d [N m] or q̇_ref [rad/s]
TEL_SIZE = 63

_F64 = np.dtype(np.float64)
_SHAPE6 = (6,)
_new_tuple = tuple.__new__

# One float64 workspace per manifold controller (the law kernel reads everything from it):
W_P = 0  # (7, 6) law parameters (P_* rows)
W_TEL = W_P + 42  # (TEL_SIZE) telemetry, the command at TEL_CMD
W_DT = W_TEL + TEL_SIZE  # sample time [s]
W_JA = W_DT + 1  # (6, 6) J_a (analytic-Jacobian laws)
W_JDQA = W_JA + 36  # (6) J̇_a q̇
W_YDOTA = W_JDQA + 6  # (6) J_a q̇
W_ROBOT = W_YDOTA + 6  # robot buffer, vfix.robot.robot.OUT_* layout (OUT_SIZE)
W_ROBOT_SIZE = 106  # >= OUT_SIZE (checked in _fast_path)
W_COORDS = W_ROBOT + W_ROBOT_SIZE  # coordinates buffer (path ck.PC_* or surface kern.C_*)
W_COORDS_SIZE = 49 + 36  # >= both layouts for n = 6 (checked in _fast_path)
W_S = W_COORDS + W_COORDS_SIZE  # (6, 6) the reference state (ReferenceState.buffer)
W_WRENCH = W_S + 36  # (6) the wrench [f; m] (world axes, about the TCP) the last sample used
W_SENSOR = W_WRENCH + 6  # (12) sensor pose in TCP coordinates: R_ts (9, row-major), p_ts (3)
W_ZERO = W_SENSOR + 12  # constant 0.0 (telemetry gather)
W_ONE = W_ZERO + 1  # constant 1.0 (telemetry gather)
W_END = W_ONE + 1  # (E_SIZE) ends of the domain and pull-in (E_* layout)

# The E_* block: behaviour at the domain boundary (ends of an open path, edges of a bounded
# surface) and the rate-limited pull-in of hard transversal rows (nb_ends_rows).
END_NONE, END_STOP, END_RELEASE, END_SPRING = 0, 1, 2, 3
END_MODES = {"none": END_NONE, "stop": END_STOP, "release": END_RELEASE, "spring": END_SPRING}
E_MODE = 0  # END_* code
E_RATE = 1  # λ_e [1/s]: stop: the reference approaches the end at most at λ_e·(distance)
E_AMAX = 2  # a_e [m/s²]: stop: the largest deceleration of the reference
E_VMAX = 3  # v_e [m/s]: stop: the largest speed of the reference back into the domain
E_K = 4  # spring: end stiffness [N/m]
E_D = 5  # spring: end damping [N s/m]
E_LO = 6  # (2) distances of the TCP to the lower ends/edges [m] (< 0 beyond), per η row
E_HI = 8  # (2) distances to the upper ends/edges [m]
E_DMAP = 10  # (2, 2) row-major: η increments -> edge coordinates (1 for a path)
E_STATE = 14  # 0 inside, 1 the end law acts (stop limits / spring compressed), 2 released
E_HYST = 15  # release: re-capture when the TCP is this far inside again [m]
E_PULL_V = 16  # pull-in speed limit [m/s] (0: no pull-in)
E_PULL_RATE = 17  # λ_p [1/s]: pull-in x^p − x^d decays at λ_p below the speed limit
E_PULL_A = 18  # pull-in acceleration limit [m/s²]
E_PULL_ON = 19  # 1.0 while a pull-in offset is non-zero
E_OFF = 20  # (3) pull-in offset o = x^p − x^d of the translational rows [m] (transversal)
E_OFFD = 23  # (3) its rate ȯ [m/s]
E_RELEASED = 26  # 1.0 while released (the ``mode`` telemetry of a release fixture)
E_SIZE = 27
W_FC = W_END + E_SIZE  # (FC_SIZE = 114) friction compensation of the dynamic laws (FC_*)
W_SIZE = W_FC + 114
# int64 layout vector of nb_law_step_ws: flags and absolute offsets into the workspace,
# followed by the coordinates' IO_* offsets (lay[L_SIZE:], the ``io`` of their kernels)
L_DYNAMIC, L_EULER, L_K = 0, 1, 2
L_JHAT, L_JDHQ, L_ETA, L_XI, L_YHD, L_E = 3, 4, 5, 6, 7, 8  # coordinates fields
L_J, L_D, L_N, L_EUL, L_R = 9, 10, 11, 12, 13  # robot fields
L_MARGIN, L_DMAP = 14, 15  # coordinates' edge margins and map (-1: none / constant)
L_SIZE = 16

# Friction compensation block (dynamic laws; nb_torque_stage): parameters, then state.
FC_ALPHA = 0  # observer step 1 − exp(−K_O dt) (0: no observer)
FC_MODE = 1  # feedforward: FF_REFERENCE, FF_MEASURED or FF_NONE
FC_INV_VS_MODEL = 2  # 1 / v_s of the model's friction inside n (0: the model has none)
FC_INV_VS_FF = 3  # 1 / v_s of the reference feedforward
FC_PRIMED = 4  # 1.0 once the observer has a previous sample
FC_VISC = 5  # (6) model viscous coefficients [N m s/rad]
FC_COUL = 11  # (6) model Coulomb torques [N m]
FC_TAU_MAX = 17  # (6) drive torque limits [N m] (inf: none)
FC_LIMIT = 23  # (6) bound on |d̂| [N m]
FC_DQ_PREV = 29  # (6) q̇ of the previous sample
FC_N_PREV = 35  # (6) n_rb of the previous sample
FC_U_PREV = 41  # (6) sat(τ_d) + J_gᵀ f_op − τ_ff of the previous sample
FC_D_PREV = 47  # (36) D of the previous sample (row-major)
FC_DHAT = 83  # (6) disturbance estimate d̂ [N m]
FC_FF = 89  # (6) friction feedforward τ_ff [N m]
FC_QDR = 95  # (6) reference joint velocity q̇_r [rad/s]
FC_ALPHA_C = 101  # Coulomb-level adaptation step 1 − exp(−K_C dt) (0: none)
FC_CHAT = 102  # (6) adapted Coulomb level offset ĉ [N m] (τ_c + ĉ >= 0)
FC_S_PREV = 108  # (6) regressor s = tanh(q̇_r / v_s) of the previous sample
FC_SIZE = 114
FF_REFERENCE, FF_MEASURED, FF_NONE = 0, 1, 2

STATUS_OK = 0
STATUS_JHAT_SINGULAR = 1
STATUS_E_SINGULAR = 2
STATUS_RELATIVE_EULER_SINGULAR = 3
STATUS_BAD_WRENCH = 4
# return codes of the fused sample kernels (nb_sample_*): law status + F_INFEASIBLE, or a
# failure of an earlier stage (>= F_BAD_INPUT; Python then raises or recovers)
F_INFEASIBLE = 8  # the coordinates are outside the feasible neighbourhood (ms.feasible False)
F_BAD_INPUT = 16  # q or q̇ not finite
F_ANALYTIC = 32  # J_a singular (|cos ϑ| < 1e-6)
F_COORDS = 64  # the coordinates kernel failed (bad input, no warm projection): redo in Python


# ============================================================================ numba kernels ===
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


@njit(cache=True, inline="always")
def nb_impedance_accel(i: int, tau: float, wrap: bool, P: np.ndarray, S: np.ndarray) -> float:
    """ẍ^p of a soft row from the impedance (23)/(42): ẍ^d + (τ − d ė^pd − k e^pd)/m."""
    epd = S[S_XP, i] - S[S_XD, i]
    if wrap:
        epd = nb_wrap(epd)
    return S[S_AD, i] + (tau - P[P_D, i] * (S[S_VP, i] - S[S_VD, i]) - P[P_K, i] * epd) / P[P_M, i]


@njit(cache=True, inline="always")
def nb_row(
    i: int,
    yi: float,
    ydi: float,
    tau: float,
    dynamic: bool,
    wrap: bool,
    P: np.ndarray,
    S: np.ndarray,
    dt: float,
    v: np.ndarray,
    tel: np.ndarray,
    how: int = 0,
    a_in: float = 0.0,
    x_off: float = 0.0,
    v_off: float = 0.0,
) -> None:
    """One row of the reference + position law: impedance (23)/(42), then (19)/(41) or (31)/(45).

    ``how`` 0: the row's own reference (hard: x^p = x^d, soft: the impedance); 1: a soft row
    whose ẍ^p = ``a_in`` is given (end stops, released rows); 2: a hard row offset from its
    external reference by (``x_off``, ``v_off``, ``a_in``) (rate-limited pull-in).
    """
    if how == 1:
        hard = False
    elif how == 2:
        hard = True
    else:
        hard = P[P_HARD, i] > 0.5
    if hard:
        if how == 2:
            S[S_XP, i] = S[S_XD, i] + x_off
            S[S_VP, i] = S[S_VD, i] + v_off
            a_p = S[S_AD, i] + a_in
        else:
            S[S_XP, i] = S[S_XD, i]
            S[S_VP, i] = S[S_VD, i]
            a_p = S[S_AD, i]
    elif how == 1:
        a_p = a_in
    else:
        a_p = nb_impedance_accel(i, tau, wrap, P, S)
    e = yi - S[S_XP, i]
    if wrap:
        e = nb_wrap(e)
    ed = ydi - S[S_VP, i]
    if dynamic:
        v[i] = a_p - P[P_A2, i] * ed - P[P_A1, i] * e - P[P_A0, i] * S[S_Z, i]
        S[S_Z, i] += dt * e
    else:
        v[i] = S[S_VP, i] - P[P_A1, i] * e
    tel[TEL_XP + i] = S[S_XP, i]
    tel[TEL_VP + i] = S[S_VP, i]
    tel[TEL_AP + i] = a_p
    tel[TEL_XD + i] = S[S_XD, i]
    tel[TEL_VD + i] = S[S_VD, i]
    tel[TEL_E + i] = e
    if not hard:
        S[S_XP, i] += dt * S[S_VP, i]
        S[S_VP, i] += dt * a_p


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
    reference's position relative to the TCP in edge coordinates (``E_DMAP`` D; 1 for a path)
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
      they are re-captured, through the pull-in, when the TCP is ``E_HYST`` inside again.

    Hard transversal rows with a pull-in offset o = x^p − x^d (``E_OFF``, set when a hard
    fixture starts off its manifold): ȯ follows −λ_p o limited to ``E_PULL_V`` in norm, with
    |ö| ≤ ``E_PULL_A``, until o = 0 (then x^p = x^d exactly as without pull-in).
    """
    mode = int(end[E_MODE])
    dm = end[E_DMAP : E_DMAP + 4]
    at = np.zeros(2)
    for i in range(k):
        at[i] = nb_impedance_accel(i, tau_t[i], False, P, S)
    released = end[E_STATE] == 2.0
    active = False
    if mode == END_STOP or mode == END_SPRING:
        w = np.zeros(2)
        u = np.zeros(2)
        stop = mode == END_STOP
        for j in range(k):
            for i in range(k):
                if stop:
                    w[j] += dm[2 * j + i] * (S[S_XP, i] + dt * S[S_VP, i] - eta[i])
                    u[j] += dm[2 * j + i] * (S[S_VP, i] + dt * at[i])
                else:
                    w[j] += dm[2 * j + i] * (S[S_XP, i] - eta[i])
                    u[j] += dm[2 * j + i] * S[S_VP, i]
        if stop:
            changed = False
            for j in range(k):
                lo = end[E_LO + j]
                hi = end[E_HI + j]
                if math.isfinite(hi):
                    ub = nb_end_speed(hi - w[j], end[E_RATE], end[E_AMAX], end[E_VMAX])
                    if u[j] > ub:
                        u[j] = ub
                        changed = True
                if math.isfinite(lo):
                    lb = -nb_end_speed(lo + w[j], end[E_RATE], end[E_AMAX], end[E_VMAX])
                    if u[j] < lb:
                        u[j] = lb
                        changed = True
            if changed:
                active = True
                # D is unit upper triangular: back-substitution gives ẋ^p = D⁻¹ u
                vn1 = u[1] if k == 2 else 0.0
                vn0 = u[0] - dm[1] * vn1 if k == 2 else u[0]
                at[0] = (vn0 - S[S_VP, 0]) / dt
                if k == 2:
                    at[1] = (vn1 - S[S_VP, 1]) / dt
        else:
            f = np.zeros(2)
            for j in range(k):
                pen = w[j] - end[E_HI + j]
                if pen > 0.0:
                    f[j] = -end[E_K] * pen - end[E_D] * u[j]
                    active = True
                pen = -(end[E_LO + j] + w[j])
                if pen > 0.0:
                    f[j] = end[E_K] * pen - end[E_D] * u[j]
                    active = True
            if active:
                for i in range(k):
                    fi = 0.0
                    for j in range(k):
                        fi += dm[2 * j + i] * f[j]
                    at[i] += fi / P[P_M, i]
    elif mode == END_RELEASE:
        beyond = False
        inside = True
        for j in range(k):
            m = min(end[E_LO + j], end[E_HI + j])
            if m < 0.0:
                beyond = True
            if not m > end[E_HYST]:
                inside = False
        if not released and beyond:
            released = True
            for i in range(k, 3):
                S[S_XP, i] = xi[i - k]
                S[S_VP, i] = ydh[i]
                end[E_OFF + i] = 0.0
                end[E_OFFD + i] = 0.0
        elif released and inside:
            released = False
            for i in range(k, 3):
                if P[P_HARD, i] > 0.5 and end[E_PULL_V] > 0.0:
                    end[E_OFF + i] = S[S_XP, i] - S[S_XD, i]
                    end[E_OFFD + i] = S[S_VP, i] - S[S_VD, i]
                    end[E_PULL_ON] = 1.0
    end[E_STATE] = 2.0 if released else (1.0 if active else 0.0)
    end[E_RELEASED] = 1.0 if released else 0.0
    for i in range(k):
        nb_row(i, eta[i], ydh[i], tau_t[i], dynamic, False, P, S, dt, v, tel, 1, at[i])
    if released:
        for i in range(k, 3):
            a_free = (tau_t[i] - P[P_D, 0] * S[S_VP, i]) / P[P_M, 0]
            nb_row(i, xi[i - k], ydh[i], tau_t[i], dynamic, False, P, S, dt, v, tel, 1, a_free)
        return
    if end[E_PULL_ON] != 0.0:
        # rate-limited pull-in of the hard rows: ȯ -> sat(−λ_p o), |ö| <= a_p
        rate = end[E_PULL_RATE]
        target = np.zeros(3)
        nt = 0.0
        for i in range(k, 3):
            target[i] = -rate * end[E_OFF + i]
            nt += target[i] * target[i]
        nt = math.sqrt(nt)
        if nt > end[E_PULL_V]:
            for i in range(k, 3):
                target[i] *= end[E_PULL_V] / nt
        step = np.zeros(3)
        ns = 0.0
        for i in range(k, 3):
            step[i] = target[i] - end[E_OFFD + i]
            ns += step[i] * step[i]
        ns = math.sqrt(ns)
        amax = end[E_PULL_A] * dt
        if ns > amax:
            for i in range(k, 3):
                step[i] *= amax / ns
        done = True
        for i in range(k, 3):
            o = end[E_OFF + i]
            od = end[E_OFFD + i]
            if P[P_HARD, i] > 0.5:
                nb_row(
                    i, xi[i - k], ydh[i], tau_t[i], dynamic, False, P, S, dt, v, tel, 2,
                    step[i] / dt, o, od,
                )  # fmt: skip
            else:
                nb_row(i, xi[i - k], ydh[i], tau_t[i], dynamic, False, P, S, dt, v, tel)
            end[E_OFF + i] = o + dt * od
            end[E_OFFD + i] = od + step[i]
            if abs(end[E_OFF + i]) > 1e-9 or abs(end[E_OFFD + i]) > 1e-7:
                done = False
        if done:
            end[E_PULL_ON] = 0.0
            for i in range(k, 3):
                end[E_OFF + i] = 0.0
                end[E_OFFD + i] = 0.0
        return
    for i in range(k, 3):
        nb_row(i, xi[i - k], ydh[i], tau_t[i], dynamic, False, P, S, dt, v, tel)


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


@njit(cache=True)
def nb_law_step(
    dynamic: bool,
    euler_mode: bool,
    J_hat: np.ndarray,
    jdhq: np.ndarray,
    J_g: np.ndarray,
    D: np.ndarray,
    nle: np.ndarray,
    eta: np.ndarray,
    xi: np.ndarray,
    euler_e: np.ndarray,
    ydh: np.ndarray,
    E: np.ndarray,
    R_e: np.ndarray,
    ori: np.ndarray,
    wrench: np.ndarray,
    P: np.ndarray,
    S: np.ndarray,
    dt: float,
    tel: np.ndarray,
    end: np.ndarray | None = None,
) -> int:
    """One sample of a manifold law (see the module docstring). Returns a STATUS_* code.

    ``ori`` (5, 3) packs the orientation reference: row 0 σ_r, rows 1..3 S_r, row 4 c_r.
    The command is written to ``tel[TEL_CMD:TEL_CMD + 6]``. ``end`` (E_SIZE,): the
    domain-boundary law and pull-in (:func:`nb_ends_rows`), None or all off: none.
    """
    k = eta.shape[0]
    for i in range(6):
        if not math.isfinite(wrench[i]):
            return STATUS_BAD_WRENCH
    f = t_vec(wrench)
    m_op = t_vec(wrench, 3)
    # (22): translational rows of Ĵ⁻ᵀ τ_ext = L⁻ᵀ f_op, i.e. E⁻ᵀ f.
    ok, tau_t = t_solve3t(t_mat(E), f)
    if not ok:
        return STATUS_E_SINGULAR
    v = np.zeros(6)
    if end is not None and (end[E_MODE] != 0.0 or end[E_PULL_ON] != 0.0):
        nb_ends_rows(k, eta, xi, ydh, tau_t, dynamic, P, S, dt, v, tel, end)
        for i in range(3):
            tel[TEL_FORCE + i] = tau_t[i]
    else:
        for i in range(3):
            yi = eta[i] if i < k else xi[i - k]
            nb_row(i, yi, ydh[i], tau_t[i], dynamic, False, P, S, dt, v, tel)
            tel[TEL_FORCE + i] = tau_t[i]
    # σ_r rates: σ̇_r = S_r η̇ (measured η̇ in the dynamic law, commanded v_η in the kinematic
    # law), σ̈_r = S_r v_η + c_r (dynamic law only).
    sig = t_vec(ori[0])
    sd = [0.0, 0.0, 0.0]
    sdd = [0.0, 0.0, 0.0]
    for i in range(3):
        a = 0.0
        b = 0.0
        for j in range(k):
            a += ori[1 + i, j] * (ydh[j] if dynamic else v[j])
            b += ori[1 + i, j] * v[j]
        sd[i] = a
        sdd[i] = b + ori[4, i] if dynamic else 0.0
    sdot = (sd[0], sd[1], sd[2])
    sddot = (sdd[0], sdd[1], sdd[2])
    T_s = t_T(sig)
    omega_d = t_mv(T_s, sdot)
    for i in range(3):
        tel[TEL_OMEGA_D + i] = omega_d[i]
    if euler_mode:
        # Rows 3..5 of (19)/(31) in ZYX angles; τ_r = Tᵀ(φ_e) m_op (rows of Ĵ_a⁻ᵀ τ_ext).
        tau_r = t_mtv(t_T(t_vec(euler_e)), m_op)
        for i in range(3):
            S[S_XD, 3 + i] = sig[i]
            S[S_VD, 3 + i] = sdot[i]
            S[S_AD, 3 + i] = sddot[i]
            tel[TEL_PHI_ED + i] = nb_wrap(euler_e[i] - sig[i])
            tel[TEL_PHI_EP + i] = 0.0
            nb_row(3 + i, euler_e[i], ydh[3 + i], tau_r[i], dynamic, True, P, S, dt, v, tel)
            tel[TEL_FORCE + 3 + i] = tau_r[i]
    else:
        R_d = t_rot(sig)
        Re = t_mat(R_e)
        hard = P[P_HARD, 3] > 0.5
        if hard:
            phi_pd = (0.0, 0.0, 0.0)
            dphi_pd = (0.0, 0.0, 0.0)
        else:
            phi_pd = t_vec(S[S_XP], 3)
            dphi_pd = t_vec(S[S_VP], 3)
        # (25): μ^d = Tᵀ(φ_pd) R_dᵀ m_op
        mu = t_mtv(t_T(phi_pd), t_mtv(R_d, m_op))
        if hard:
            ddphi_pd = (0.0, 0.0, 0.0)
        else:
            ddphi_pd = (
                (mu[0] - P[P_D, 3] * dphi_pd[0] - P[P_K, 3] * phi_pd[0]) / P[P_M, 3],
                (mu[1] - P[P_D, 4] * dphi_pd[1] - P[P_K, 4] * phi_pd[1]) / P[P_M, 4],
                (mu[2] - P[P_D, 5] * dphi_pd[2] - P[P_K, 5] * phi_pd[2]) / P[P_M, 5],
            )
        omega_e = t_vec(ydh, 3)
        if dynamic:
            omegadot_d = t_add(t_mv(T_s, sddot), t_mv(t_T_dot(sig, sdot), sdot))
            ok, phi_ed, v_o = t_dynamic_orientation(
                R_d,
                omega_d,
                omegadot_d,
                Re,
                omega_e,
                phi_pd,
                dphi_pd,
                ddphi_pd,
                P[P_A1, 3],
                P[P_A2, 3],
            )
            for i in range(3):
                tel[TEL_PHI_ED + i] = phi_ed[i]
            if not ok:
                return STATUS_RELATIVE_EULER_SINGULAR
            phi_ep = (0.0, 0.0, 0.0)
        else:
            phi_ed = t_euler(t_mtm(R_d, Re))
            phi_ep, v_o = t_kinematic_orientation(R_d, omega_d, Re, phi_pd, dphi_pd, P[P_A1, 3])
        for i in range(3):
            j = 3 + i
            v[j] = v_o[i]
            tel[TEL_XP + j] = phi_pd[i]
            tel[TEL_VP + j] = dphi_pd[i]
            tel[TEL_AP + j] = ddphi_pd[i]
            tel[TEL_XD + j] = sig[i]
            tel[TEL_VD + j] = sdot[i]
            tel[TEL_FORCE + j] = mu[i]
            tel[TEL_E + j] = phi_ed[i] - phi_pd[i]
            tel[TEL_PHI_ED + i] = phi_ed[i]
            tel[TEL_PHI_EP + i] = phi_ep[i]
            if hard:
                S[S_XP, j] = 0.0
                S[S_VP, j] = 0.0
            else:
                S[S_XP, j] = phi_pd[i] + dt * dphi_pd[i]
                S[S_VP, j] = dphi_pd[i] + dt * ddphi_pd[i]
    for i in range(6):
        tel[TEL_V + i] = v[i]
    # Feedback transformation: (17)/(39) or (29)/(43).
    x = np.empty(6)
    if dynamic:
        for i in range(6):
            v[i] -= jdhq[i]
    if not nb_solve(J_hat, v, x):
        return STATUS_JHAT_SINGULAR
    n = J_g.shape[1]
    if dynamic:
        for i in range(n):
            s = nle[i]
            for j in range(6):
                s -= J_g[j, i] * wrench[j]
            for j in range(n):
                s += D[i, j] * x[j]
            tel[TEL_CMD + i] = s
    else:
        for i in range(n):
            tel[TEL_CMD + i] = x[i]
    return STATUS_OK


@njit(cache=True)
def nb_law_step_ws(
    ws: np.ndarray, lay: np.ndarray, ori: np.ndarray, wrench: np.ndarray, S: np.ndarray
) -> int:
    """:func:`nb_law_step` on views of one workspace (``W_*`` layout, offsets in ``lay``).

    Five arguments instead of nineteen: the dispatch cost of a numba call grows with the
    number of arguments, and this is the hot path of every manifold controller.
    """
    k = lay[L_K]
    o = lay[L_JHAT]
    J_hat = ws[o : o + 36].reshape((6, 6))
    jdhq = ws[lay[L_JDHQ] : lay[L_JDHQ] + 6]
    eta = ws[lay[L_ETA] : lay[L_ETA] + k]
    xi = ws[lay[L_XI] : lay[L_XI] + 3 - k]
    ydh = ws[lay[L_YHD] : lay[L_YHD] + 6]
    o = lay[L_E]
    E = ws[o : o + 9].reshape((3, 3))
    o = lay[L_J]
    J_g = ws[o : o + 36].reshape((6, 6))
    o = lay[L_D]
    D = ws[o : o + 36].reshape((6, 6))
    nle = ws[lay[L_N] : lay[L_N] + 6]
    eul = ws[lay[L_EUL] : lay[L_EUL] + 3]
    o = lay[L_R]
    R_e = ws[o : o + 9].reshape((3, 3))
    P = ws[W_P : W_P + 42].reshape((7, 6))
    tel = ws[W_TEL : W_TEL + TEL_SIZE]
    end = ws[W_END : W_END + E_SIZE]
    o = lay[L_MARGIN]
    if o >= 0:  # the coordinates' distances to the ends: [lo (k), hi (k)]
        for j in range(k):
            end[E_LO + j] = ws[o + j]
            end[E_HI + j] = ws[o + k + j]
        o = lay[L_DMAP]
        if o >= 0:
            for j in range(4):
                end[E_DMAP + j] = ws[o + j]
    return nb_law_step(
        lay[L_DYNAMIC] != 0,
        lay[L_EULER] != 0,
        J_hat,
        jdhq,
        J_g,
        D,
        nle,
        eta,
        xi,
        eul,
        ydh,
        E,
        R_e,
        ori,
        wrench,
        P,
        S,
        ws[W_DT],
        tel,
        end,
    )


@njit(cache=True)
def nb_torque_stage(
    J_hat: np.ndarray,
    J_g: np.ndarray,
    D: np.ndarray,
    nle: np.ndarray,
    wrench: np.ndarray,
    dq: np.ndarray,
    euler_mode: bool,
    fc: np.ndarray,
    dt: float,
    tel: np.ndarray,
) -> None:
    """Friction handling of the dynamic laws on the torque ``tel[TEL_CMD:]`` of (17)/(39).

    With τ_f(q̇) the model's friction inside n (``nle``), n_rb = n − τ_f(q̇) and the command
    of :func:`nb_law_step` τ = n − J_gᵀ f + D x, the new command is
    ``τ_d = τ − τ_f(q̇) + τ_ff + b̂ + ĉ ⊙ s`` (docs/equations.md, "Friction"): τ_ff the
    feedforward (``FC_MODE``: the model's friction at q̇_r = Ĵ⁻¹ ŷ̇^p, at q̇, or none),
    s = tanh(q̇_r / v_ff) and (b̂, ĉ) the disturbance estimate. Over the period [t_{k−1}, t_k]
    the plant obeys ∫ D q̈ = ∫ (τ_d + J_gᵀ f − n_rb − τ_f,plant); with D̄ = (D_{k−1} + D_k)/2 the
    momentum balance gives the unexplained torque
    ``d_k = u_{k−1} − (n_rb,k−1 + n_rb,k)/2 − D̄ (q̇_k − q̇_{k−1})/dt``,
    u = sat(τ_d) + J_gᵀ f − τ_ff (the measured operator torque is part of the model), and with
    r = d_k − b̂ − ĉ ⊙ s_{k−1}: ``b̂ += α r``, ``ĉ += α_c s_{k−1} r`` (α = 1 − exp(−K_O dt),
    α_c = 1 − exp(−K_C dt)), |b̂_i| <= limit_i, −τ_c,i <= ĉ_i <= limit_i. Writes the new
    command, the state and ``fc[FC_FF]`` (τ_ff + ĉ ⊙ s), ``fc[FC_DHAT]`` (b̂), ``fc[FC_QDR]``.
    """
    inv_vs = fc[FC_INV_VS_MODEL]
    mode = int(fc[FC_MODE])
    nrb = np.empty(6)
    for i in range(6):
        f_m = 0.0
        if inv_vs > 0.0:
            f_m = fc[FC_VISC + i] * dq[i] + fc[FC_COUL + i] * math.tanh(dq[i] * inv_vs)
        nrb[i] = nle[i] - f_m
        fc[FC_FF + i] = f_m if mode == FF_MEASURED else 0.0
        fc[FC_QDR + i] = 0.0
    if mode == FF_REFERENCE and inv_vs > 0.0:
        # ŷ̇^p: translational rows and (Euler mode) the Euler-rate rows as used by the law;
        # geometric orientation: ω_p = ω_d + R_d T(φ_pd) φ̇_pd
        yr = np.empty(6)
        for i in range(6):
            yr[i] = tel[TEL_VP + i]
        if not euler_mode:
            R_d = t_rot(t_vec(tel, TEL_XD + 3))
            w_pd = t_mv(R_d, t_mv(t_T(t_vec(tel, TEL_XP + 3)), t_vec(tel, TEL_VP + 3)))
            for i in range(3):
                yr[3 + i] = tel[TEL_OMEGA_D + i] + w_pd[i]
        qr = np.empty(6)
        if nb_solve(J_hat, yr, qr):
            inv_ff = fc[FC_INV_VS_FF]
            for i in range(6):
                fc[FC_QDR + i] = qr[i]
                fc[FC_FF + i] = fc[FC_VISC + i] * qr[i] + fc[FC_COUL + i] * math.tanh(
                    qr[i] * inv_ff
                )
    alpha = fc[FC_ALPHA]
    alpha_c = fc[FC_ALPHA_C]
    if alpha > 0.0:
        inv_ff = fc[FC_INV_VS_FF]
        if fc[FC_PRIMED] > 0.5:
            inv_dt = 1.0 / dt
            for i in range(6):
                acc = 0.0
                for j in range(6):
                    acc += (fc[FC_D_PREV + 6 * i + j] + D[i, j]) * (dq[j] - fc[FC_DQ_PREV + j])
                d = fc[FC_U_PREV + i] - 0.5 * (fc[FC_N_PREV + i] + nrb[i]) - 0.5 * acc * inv_dt
                # d ≈ b + c s: b (FC_DHAT) the direction-free part, c (FC_CHAT) the error of
                # the Coulomb level along the regressor s of the previous sample
                sp = fc[FC_S_PREV + i]
                r = d - fc[FC_DHAT + i] - fc[FC_CHAT + i] * sp
                lim = fc[FC_LIMIT + i]
                dh = fc[FC_DHAT + i] + alpha * r
                fc[FC_DHAT + i] = min(max(dh, -lim), lim)
                if alpha_c > 0.0:
                    ch = fc[FC_CHAT + i] + alpha_c * sp * r
                    fc[FC_CHAT + i] = min(max(ch, -fc[FC_COUL + i]), lim)
        for i in range(6):
            s_i = math.tanh(fc[FC_QDR + i] * inv_ff) if alpha_c > 0.0 else 0.0
            fc[FC_S_PREV + i] = s_i
            fc[FC_DQ_PREV + i] = dq[i]
            fc[FC_N_PREV + i] = nrb[i]
            for j in range(6):
                fc[FC_D_PREV + 6 * i + j] = D[i, j]
        fc[FC_PRIMED] = 1.0
    n = J_g.shape[1]
    for i in range(n):
        jtw = 0.0
        for j in range(6):
            jtw += J_g[j, i] * wrench[j]
        f_m = nle[i] - nrb[i]
        ff_model = fc[FC_FF + i]
        ff = ff_model + fc[FC_CHAT + i] * fc[FC_S_PREV + i] if alpha > 0.0 else ff_model
        tau = tel[TEL_CMD + i] - f_m + ff + fc[FC_DHAT + i]
        tel[TEL_CMD + i] = tau
        tm = fc[FC_TAU_MAX + i]
        fc[FC_U_PREV + i] = min(max(tau, -tm), tm) + jtw - ff_model
        fc[FC_FF + i] = ff  # telemetry: the whole feedforward (model + adapted level)


@njit(cache=True)
def nb_torque_stage_ws(ws: np.ndarray, lay: np.ndarray, dq: np.ndarray) -> None:
    """:func:`nb_torque_stage` on the workspace (``W_*`` layout, offsets in ``lay``)."""
    o = lay[L_JHAT]
    J_hat = ws[o : o + 36].reshape((6, 6))
    o = lay[L_J]
    J_g = ws[o : o + 36].reshape((6, 6))
    o = lay[L_D]
    D = ws[o : o + 36].reshape((6, 6))
    nb_torque_stage(
        J_hat,
        J_g,
        D,
        ws[lay[L_N] : lay[L_N] + 6],
        ws[W_WRENCH : W_WRENCH + 6],
        dq,
        lay[L_EULER] != 0,
        ws[W_FC : W_FC + FC_SIZE],
        ws[W_DT],
        ws[W_TEL : W_TEL + TEL_SIZE],
    )


@njit(cache=True)
def nb_wrench_ws(w: np.ndarray, sensor: bool, ws: np.ndarray) -> None:
    """The sample's wrench into ``ws[W_WRENCH:+6]``: ``w`` itself, or (``sensor``) ``w`` in
    sensor axes converted with the TCP rotation of the workspace's robot block."""
    out = ws[W_WRENCH : W_WRENCH + 6]
    if sensor:
        R_t = ws[W_ROBOT + OUT_R : W_ROBOT + OUT_R + 9].reshape((3, 3))
        nb_sensor_wrench(R_t, ws[W_SENSOR : W_SENSOR + 12], w, out)
    else:
        for i in range(6):
            out[i] = w[i]


@njit(cache=True)
def nb_law_ws(ws: np.ndarray, lay: np.ndarray, ori: np.ndarray, w: np.ndarray, sensor: bool) -> int:
    """:func:`nb_wrench_ws`, then :func:`nb_law_step_ws` with the workspace's wrench and state."""
    nb_wrench_ws(w, sensor, ws)
    return nb_law_step_ws(
        ws, lay, ori, ws[W_WRENCH : W_WRENCH + 6], ws[W_S : W_S + 36].reshape((6, 6))
    )


@njit(cache=True)
def _after_robot(dq: np.ndarray, ws: np.ndarray, lay: np.ndarray) -> int:
    """J_a, J̇_a q̇, J_a q̇ (analytic-Jacobian laws) from the workspace's robot block."""
    if lay[L_EULER] == 0:
        return 0
    o = W_ROBOT
    ok = nb_analytic_terms_ydot(
        ws[o + OUT_J : o + OUT_J + 36].reshape((6, 6)),
        ws[o + OUT_JDQ : o + OUT_JDQ + 6],
        dq,
        ws[o + OUT_EULER : o + OUT_EULER + 3],
        ws[W_JA : W_JA + 36].reshape((6, 6)),
        ws[W_JDQA : W_JDQA + 6],
        ws[W_YDOTA : W_YDOTA + 6],
    )
    return 0 if ok else F_ANALYTIC


@njit(cache=True)
def _path_and_law(
    w: np.ndarray,
    sensor: bool,
    meta: np.ndarray,
    data: np.ndarray,
    st: np.ndarray,
    ori: np.ndarray,
    ws: np.ndarray,
    lay: np.ndarray,
) -> int:
    nb_wrench_ws(w, sensor, ws)
    err = ck.k_path_step_ws(meta, data, st, ws, lay[L_SIZE:])
    flag = 0
    if err != ck.ERR_NONE:
        if err != ck.ERR_INFEASIBLE:
            return F_COORDS
        flag = F_INFEASIBLE
    S = ws[W_S : W_S + 36].reshape((6, 6))
    return nb_law_step_ws(ws, lay, ori, ws[W_WRENCH : W_WRENCH + 6], S) + flag


@njit(cache=True)
def _surface_and_law(
    w: np.ndarray,
    sensor: bool,
    prm: np.ndarray,
    kind: int,
    state: np.ndarray,
    cdt: float,
    ori: np.ndarray,
    ws: np.ndarray,
    lay: np.ndarray,
) -> int:
    nb_wrench_ws(w, sensor, ws)
    code = skern.coords_step_ws(prm, kind, state, cdt, ws, lay[L_SIZE:])
    if code == skern.NOT_CONVERGED or code == skern.NONFINITE:
        return F_COORDS
    flag = 0 if code == skern.OK else F_INFEASIBLE
    S = ws[W_S : W_S + 36].reshape((6, 6))
    return nb_law_step_ws(ws, lay, ori, ws[W_WRENCH : W_WRENCH + 6], S) + flag


# One whole sample in one call: robot kernel (kinematic laws: the compiled forward kinematics
# of Robot._chain; dynamic laws: after computeAllTerms), analytic terms, wrench, coordinates
# and law. Four variants (kinematic/dynamic × path/surface) so that each takes only the arrays
# it reads.


@njit(cache=True)
def nb_sample_path_kin(q, dq, w, sensor, chain, params, meta, data, st, ori, ws, lay):  # type: ignore[no-untyped-def]
    """Kinematic law on a path (compiled forward kinematics). Returns an F_* code."""
    if _chain_kinematics_into(chain, q, dq, params, ws[W_ROBOT : W_ROBOT + OUT_SIZE]):
        return F_BAD_INPUT
    code = _after_robot(dq, ws, lay)
    if code != 0:
        return code
    return _path_and_law(w, sensor, meta, data, st, ori, ws, lay)


@njit(cache=True)
def nb_sample_path_dyn(  # type: ignore[no-untyped-def]
    q, dq, w, sensor, Ri, ti, Jw, Mt, nle, v6, a6, params, meta, data, st, ori, ws, lay
):
    """Dynamic law on a path, after ``computeAllTerms``. Returns an F_* code."""
    rb = ws[W_ROBOT : W_ROBOT + OUT_SIZE]
    if _state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, params, rb):
        return F_BAD_INPUT
    code = _after_robot(dq, ws, lay)
    if code != 0:
        return code
    code = _path_and_law(w, sensor, meta, data, st, ori, ws, lay)
    if code & 7 == STATUS_OK and code < F_BAD_INPUT:
        nb_torque_stage_ws(ws, lay, dq)
    return code


@njit(cache=True)
def nb_sample_surface_kin(  # type: ignore[no-untyped-def]
    q, dq, w, sensor, chain, params, prm, kind, state, cdt, ori, ws, lay
):
    """Kinematic law on a surface (compiled forward kinematics). Returns an F_* code."""
    if _chain_kinematics_into(chain, q, dq, params, ws[W_ROBOT : W_ROBOT + OUT_SIZE]):
        return F_BAD_INPUT
    code = _after_robot(dq, ws, lay)
    if code != 0:
        return code
    return _surface_and_law(w, sensor, prm, kind, state, cdt, ori, ws, lay)


@njit(cache=True)
def nb_sample_surface_dyn(  # type: ignore[no-untyped-def]
    q, dq, w, sensor, Ri, ti, Jw, Mt, nle, v6, a6, params, prm, kind, state, cdt, ori, ws, lay
):
    """Dynamic law on a surface, after ``computeAllTerms``. Returns an F_* code."""
    rb = ws[W_ROBOT : W_ROBOT + OUT_SIZE]
    if _state_into(Ri, ti, Jw, Mt, nle, v6, a6, q, dq, params, rb):
        return F_BAD_INPUT
    code = _after_robot(dq, ws, lay)
    if code != 0:
        return code
    code = _surface_and_law(w, sensor, prm, kind, state, cdt, ori, ws, lay)
    if code & 7 == STATUS_OK and code < F_BAD_INPUT:
        nb_torque_stage_ws(ws, lay, dq)
    return code


@njit(cache=True)
def nb_gather(src: np.ndarray, idx: np.ndarray, out: np.ndarray) -> bool:
    """``out[i] = src[idx[i]]`` (telemetry rows); False (nothing written) if the sizes differ."""
    n = idx.shape[0]
    if out.shape[0] != n:
        return False
    for i in range(n):
        out[i] = src[idx[i]]
    return True


def ws_index(ws: np.ndarray, view: np.ndarray) -> np.ndarray:
    """Flat indices (C order) into ``ws`` (1-D float64) of the elements of ``view`` of it."""
    if not np.shares_memory(ws, view):
        raise ValueError("view is not a view of the workspace")
    off = view.__array_interface__["data"][0] - ws.__array_interface__["data"][0]
    base = np.arange(ws.size, dtype=np.int64)
    idx = np.lib.stride_tricks.as_strided(base[off // 8 :], shape=view.shape, strides=view.strides)
    return np.ascontiguousarray(idx).ravel()


# ======================================================================== Python classes ===


Controller = ControllerBase
"""The controller contract, :class:`vfix.control.contract.ControllerBase` (kept importable
under its old name)."""


class ReferenceState:
    """The persistent reference state of a manifold controller (explicit, inspectable, settable).

    All attributes are *views* into one (6, 6) buffer the kernel updates in place; rows 0..k−1
    are tangential (η), rows k..2 transversal (ξ), rows 3..5 rotational (geometric laws:
    φ_pd of (25); analytic-Jacobian laws: the Euler reference y_r^p). Values are the references
    for the *next* sample (see the module docstring for the Euler ordering).

    Args:
        k: number of tangential coordinates.
        buffer: the (6, 6) float64 array to use as :attr:`buffer` (a controller passes a view
            of its workspace; it is zeroed), or None for a new one.

    Attributes:
        buffer: (6, 6) rows ``x^p, ẋ^p, x^d, ẋ^d, ẍ^d, ∫e``.
        k: number of tangential coordinates (2 surface, 1 path).
    """

    def __init__(self, k: int, buffer: np.ndarray | None = None) -> None:
        self.k = int(k)
        if buffer is None:
            buffer = np.zeros((6, 6))
        elif buffer.shape != (6, 6) or buffer.dtype != np.float64:
            raise ConfigurationError(
                f"buffer must be a (6, 6) float64 array, got {buffer.dtype} {buffer.shape}",
                name="buffer",
            )
        else:
            buffer[:] = 0.0
        self.buffer = buffer

    # tangential
    @property
    def eta_ref(self) -> np.ndarray:
        """η^p, (k,) [m]."""
        return self.buffer[S_XP, : self.k]

    @property
    def eta_dot_ref(self) -> np.ndarray:
        """η̇^p, (k,) [m/s]."""
        return self.buffer[S_VP, : self.k]

    @property
    def eta_desired(self) -> np.ndarray:
        """η^d, (k,) [m] (the tangential spring's anchor)."""
        return self.buffer[S_XD, : self.k]

    # transversal
    @property
    def xi_ref(self) -> np.ndarray:
        """ξ^p, (3 − k,) [m]."""
        return self.buffer[S_XP, self.k : 3]

    @property
    def xi_dot_ref(self) -> np.ndarray:
        """ξ̇^p, (3 − k,) [m/s]."""
        return self.buffer[S_VP, self.k : 3]

    @property
    def xi_desired(self) -> np.ndarray:
        """ξ^d (soft) or the hard reference Δσ(t), (3 − k,) [m]."""
        return self.buffer[S_XD, self.k : 3]

    # rotational
    @property
    def phi_pd(self) -> np.ndarray:
        """φ_pd of (25) [rad] (analytic-Jacobian laws: y_r^p)."""
        return self.buffer[S_XP, 3:]

    @property
    def phi_pd_dot(self) -> np.ndarray:
        """φ̇_pd [rad/s]."""
        return self.buffer[S_VP, 3:]

    @property
    def error_integral(self) -> np.ndarray:
        """∫e of the dynamic position law, (6,) [m s]."""
        return self.buffer[S_Z]

    def copy(self) -> ReferenceState:
        """A detached copy (for logging or a later :meth:`ManifoldController.restore`)."""
        out = ReferenceState(self.k)
        out.buffer[:] = self.buffer
        return out

    def __repr__(self) -> str:
        return (
            f"ReferenceState(eta_ref={self.eta_ref.tolist()}, "
            f"eta_dot_ref={self.eta_dot_ref.tolist()}, xi_ref={self.xi_ref.tolist()}, "
            f"phi_pd={self.phi_pd.tolist()})"
        )


def _choice(value: Any, name: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ConfigurationError(
            f"{name} must be one of {allowed}, got {value!r}", name=name, value=value
        )
    return str(value)


class ManifoldController(ControllerBase):
    """Base of the four manifold laws; subclasses fix ``dynamic`` and the coordinates class.

    Args:
        robot: a :class:`vfix.robot.Robot` (``compute(q, dq) -> RobotState``), 6 DOF.
        manifold: the surface (k = 2) or curve (k = 1).
        coordinates: its manifold coordinates (``SurfaceCoordinates``/``PathCoordinates``).
        dt: sample time T_s > 0 [s] (reference integration).
        impedance: reference impedances (Table IV).
        transversal: ``"hard"`` (ξ^p = Δσ(t), (34)/(35)) or ``"soft"`` (ξ^d = Δσ(t) filtered
            by the normal impedance).
        orientation: ``"hard"`` (follow σ_r(θ*)) or ``"soft"`` (compliant, impedance (25) or
            (23c)).
        orientation_jacobian: ``"geometric"`` (laws (26)/(32), no representation singularity)
            or ``"analytic"`` (Euler rows of (19)/(31) with J_a, singular at cos ϑ_e = 0).
        deviation: Δσ(t) for the transversal coordinates (default 0): a
            :class:`~vfix.control.references.Deviation`, a constant, or None.
        orientation_reference: σ_r override: an ``Orientation``, a constant (3,) ZYX triple
            [rad], or None (use ``manifold.orientation``; if that is None too, hold the
            orientation measured at :meth:`reset`).
        ends: behaviour at the ends of an open path / edges of a bounded surface
            (:class:`vfix.control.ends.Ends`, a mode ``"stop"``, ``"release"``,
            ``"spring"``, ``"none"``, or a mapping of Ends fields); None: ``"none"``. Needs
            vfix's ``PathCoordinates`` / ``SurfaceCoordinates`` (a path's coordinates are
            switched to ``extend=True``).
        pull_in: :class:`vfix.control.ends.PullIn` (or True for its defaults, or a mapping):
            hard transversal rows that start off the manifold pull in at a bounded speed;
            None: the position loop corrects any offset directly.
    """

    command_mode: ClassVar[str] = ""
    dynamic: ClassVar[bool] = False
    name: ClassVar[str] = "manifold"

    def __init__(
        self,
        robot: Any,
        manifold: Any,
        coordinates: Any,
        *,
        dt: float,
        impedance: Impedance | None,
        transversal: TransversalMode,
        orientation: OrientationMode,
        orientation_jacobian: OrientationJacobian,
        deviation: Deviation | float | np.ndarray | None,
        orientation_reference: Any,
        ends: Any = None,
        pull_in: Any = None,
    ) -> None:
        self._ws = np.zeros(W_SIZE)  # see W_*; the law kernel reads it
        self.robot = robot
        self.manifold = manifold
        self.coordinates = coordinates
        self.dt = dt
        k = int(getattr(manifold, "k", 0))
        if k not in (1, 2):
            raise ConfigurationError(
                f"manifold must have k = 1 (curve) or 2 (surface), got k = {k!r}",
                name="manifold",
                value=manifold,
            )
        self.k = k
        nq = int(getattr(robot, "nq", 6))
        if nq != 6:
            raise ConfigurationError(
                f"the manifold laws need a 6-DOF robot (square J), got nq = {nq}",
                name="robot",
                value=nq,
            )
        self.impedance = Impedance.paper() if impedance is None else impedance
        if not isinstance(self.impedance, Impedance):
            raise ConfigurationError(
                f"impedance must be an Impedance, got {impedance!r}", name="impedance"
            )
        self.transversal = _choice(transversal, "transversal", ("hard", "soft"))
        self.orientation = _choice(orientation, "orientation", ("hard", "soft"))
        self.orientation_jacobian = _choice(
            orientation_jacobian, "orientation_jacobian", ("geometric", "analytic")
        )
        self.euler_mode = self.orientation_jacobian == "analytic"
        n_tr = 3 - k
        self.deviation = ZeroDeviation(n_tr) if deviation is None else as_deviation(deviation, n_tr)
        self._static_deviation = isinstance(self.deviation, ZeroDeviation)
        self.orientation_ref = OrientationReference(orientation_reference, manifold)
        self._constant_orientation = self.orientation_ref.constant

        self.mode_names: tuple[str, ...] = (self.name,)
        self.state = ReferenceState(k, self._ws[W_S : W_S + 36].reshape(6, 6))
        self._ws[W_ONE] = 1.0
        self._P = self._ws[W_P : W_P + 42].reshape(7, 6)
        self._nonlinear_rows: list[tuple[int, ImpedanceParams]] = []
        self._fill_impedance()
        self._fill_gains()
        self._end = self._ws[W_END : W_END + E_SIZE]
        self._configure_ends(ends, pull_in)

        self._tel = self._ws[W_TEL : W_TEL + TEL_SIZE]
        self._cmd = self._tel[TEL_CMD : TEL_CMD + 6]
        self._J_a = self._ws[W_JA : W_JA + 36].reshape(6, 6)
        self._jdq_a = self._ws[W_JDQA : W_JDQA + 6]
        self._ydot_a = self._ws[W_YDOTA : W_YDOTA + 6]
        self._wbuf = self._ws[W_WRENCH : W_WRENCH + 6]
        self._fc = self._ws[W_FC : W_FC + FC_SIZE]
        self._wbuf_ro = self._wbuf.view()
        self._wbuf_ro.flags.writeable = False
        self._ms: Any = None
        self._rs: Any = None
        self._primed: tuple[float, np.ndarray, np.ndarray] | None = None
        self._is_reset = False
        self._running = False  # reset done and its primed sample consumed
        self._plain = False  # no Python-side references per sample (set by reset)
        self._sensor_local = self._load_sensor_pose()
        self._fast = self._fast_path()
        self._hot = None  # self._fast once running (the split hot path of step)
        self._fused: tuple[Any, ...] | None = None  # the one-kernel sample (set by reset)
        self._hot_fused: tuple[Any, ...] | None = None  # self._fused once running
        # marks a sample measured into the workspace (its law kernel: nb_law_step_ws)
        self._fast_rs = None if self._fast is None else self._fast[5]
        self._tel_spec: tuple[tuple[str, tuple[int, ...], str], ...] | None = None
        self._tel_tables: tuple[Any, ...] | None = None

    # ------------------------------------------------------------------ configuration
    @property
    def dt(self) -> float:
        """Sample time T_s > 0 [s] (reference integration)."""
        return self._dt

    @dt.setter
    def dt(self, value: float) -> None:
        self._dt = as_positive(value, "dt")
        self._ws[W_DT] = self._dt

    def _fill_impedance(self) -> None:
        P, k = self._P, self.k
        self._nonlinear_rows = []
        rows: list[ImpedanceParams] = [self.impedance.tangential] * k + [self.impedance.normal] * (
            3 - k
        )
        rows += [self.impedance.rotational] * 3
        for i, par in enumerate(rows):
            P[P_M, i] = par.m
            P[P_D, i] = par.d
            if par.nonlinear:
                self._nonlinear_rows.append((i, par))
                P[P_K, i] = 0.0
            else:
                P[P_K, i] = par.stiffness(0.0)
        P[P_HARD, :] = 0.0
        if self.transversal == "hard":
            P[P_HARD, k:3] = 1.0
        if self.orientation == "hard":
            P[P_HARD, 3:] = 1.0

    def _fill_gains(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _configure_ends(self, ends: Any, pull_in: Any) -> None:
        """The E_* block from :class:`~vfix.control.ends.Ends` and :class:`PullIn`."""
        from vfix.control.ends import as_ends, as_pull_in
        from vfix.control.path_coordinates import PathCoordinates

        self.ends = as_ends(ends)
        self.pull_in = as_pull_in(pull_in)
        e = self._end
        e[:] = 0.0
        e[E_LO : E_LO + 2] = math.inf
        e[E_HI : E_HI + 2] = math.inf
        e[E_DMAP : E_DMAP + 4] = (1.0, 0.0, 0.0, 1.0)
        mode = "none" if self.ends is None else self.ends.mode
        if self.ends is not None and mode != "none":
            tan = self.impedance.tangential
            self.ends.check(self.dt, tan.m, tan.d, 0.0 if tan.nonlinear else tan.stiffness(0.0))
            e[E_MODE] = END_MODES[mode]
            e[E_RATE] = self.ends.rate
            e[E_AMAX] = self.ends.max_deceleration
            e[E_VMAX] = self.ends.return_speed
            e[E_K] = self.ends.stiffness
            e[E_D] = self.ends.damping
            e[E_HYST] = self.ends.hysteresis
            if isinstance(self.coordinates, PathCoordinates):
                self.coordinates.extend = True
        if self.pull_in is not None:
            e[E_PULL_V] = self.pull_in.speed
            e[E_PULL_RATE] = self.pull_in.rate
            e[E_PULL_A] = self.pull_in.acceleration
        self._ends_mode = mode
        if mode == "release":
            self.mode_names = (self.name, "released")
        self._released = False

    def _general_margins(self) -> None:
        """Distances to the ends for the general path (coordinates with ``margins``)."""
        m = getattr(self.coordinates, "margins", None)
        if m is None:
            return
        m = np.asarray(m, dtype=np.float64).ravel()
        k = self.k
        if m.shape == (2 * k,):
            self._end[E_LO : E_LO + k] = m[:k]
            self._end[E_HI : E_HI + k] = m[k:]

    def _watch_ends(self, t: float) -> None:
        """Log the mode changes of a release fixture (called after each sample)."""
        released = self._end[E_RELEASED] != 0.0
        if released != self._released:
            self._released = released
            k = self.k
            lo = self._end[E_LO : E_LO + k].tolist()
            hi = self._end[E_HI : E_HI + k].tolist()
            if released:
                logger.warning(
                    "%s: mode change at t=%.3f s: released (the TCP left the %s through its "
                    "boundary: distances to the ends %s / %s m); motion beyond is free",
                    self.name, t, "path" if k == 1 else "surface", lo, hi,
                )  # fmt: skip
            else:
                logger.warning(
                    "%s: mode change at t=%.3f s: re-captured (%s m / %s m inside); pulling "
                    "in to the manifold", self.name, t, lo, hi,
                )  # fmt: skip

    # ------------------------------------------------------------------ robot terms
    def _robot_terms(self, q: np.ndarray, dq: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]:
        """robot.compute plus the Jacobian passed to the coordinates (J_g or J_a)."""
        rs = self.robot.compute(q, dq)
        if not self.euler_mode:
            return rs, rs.J, rs.Jdot_qdot
        if not nb_analytic_terms(rs.J, rs.Jdot_qdot, dq, rs.euler_zyx, self._J_a, self._jdq_a):
            raise SingularityError(
                f"analytic Jacobian J_a (50) is singular at the tool's ZYX angle "
                f"theta = {float(rs.euler_zyx[1])!r} rad (|cos theta| < {_MIN_COS:g}); use "
                "orientation_jacobian='geometric'",
                value=float(rs.euler_zyx[1]),
            )
        return rs, self._J_a, self._jdq_a

    def _measure(self, q: np.ndarray, dq: np.ndarray) -> tuple[Any, Any]:
        rs, J, jdq = self._robot_terms(q, dq)
        ydot = J @ dq
        ms = self.coordinates.update(rs.p, ydot, J, jdq)
        return rs, ms

    def _fast_path(self) -> tuple[Any, ...] | None:
        """Views of the allocation-free sample, or None if robot/coordinates are not ours.

        Used when the robot is a :class:`vfix.robot.Robot` and the coordinates are a
        ``PathCoordinates``/``SurfaceCoordinates`` (exact types: wrappers and proxies take the
        general path through ``robot.compute`` and ``coordinates.update``). One sample then is
        ``Robot._pass_into`` into the workspace's robot block (kinematic laws: joint Jacobians
        only, no D, n, J̇q̇ — the coordinates get J̇q̇ = 0, their J̇̂q̇ is not used by
        (29)/(43)), ``coordinates._update_ws`` from that block into the coordinates block and
        :func:`nb_law_step_ws` on the workspace: the same arithmetic as the general path.

        Returns:
            ``(robot, coordinates, robot._pass_into, robot block, full pass?, RobotState of
            views, coordinates._update_ws, its offsets, its arrays (p, ẏ, J, J̇q̇, out),
            ManifoldState of views with feasible=True, the same with False, law layout)``.
        """
        from vfix.control import path_coordinates as pcm
        from vfix.control import surface_coordinates as scm
        from vfix.robot import robot as rob

        robot, coords = self.robot, self.coordinates
        if type(robot) is not rob.Robot or rob.OUT_SIZE > W_ROBOT_SIZE:
            return None
        ws = self._ws
        cbuf = ws[W_COORDS : W_COORDS + W_COORDS_SIZE]
        if type(coords) is pcm.PathCoordinates:
            km = pcm.ck
            size = km.PC_SIZE0 + 36
            views = pcm._views(cbuf[:size], 6)
            offs = (km.PC_JHAT, km.PC_JDHQ, km.PC_ETA, km.PC_XI, km.PC_YHD, km.PC_E)
            margin, dmap = W_COORDS + km.PC_MARGIN, -1
        elif type(coords) is scm.SurfaceCoordinates:
            km = scm.kern
            size = km.C_JHAT + 36
            views = scm._views(cbuf[:size], 6)
            offs = (km.C_JHAT, km.C_JDHQ, km.C_ETA, km.C_XI, km.C_YHD, km.C_E)
            margin, dmap = W_COORDS + km.C_MARGIN, W_COORDS + km.C_DMAP
        else:
            return None
        if size > W_COORDS_SIZE:
            return None
        rbuf = ws[W_ROBOT : W_ROBOT + rob.OUT_SIZE]
        rs = rob.RobotState(
            rbuf[rob.OUT_P : rob.OUT_P + 3],
            rbuf[rob.OUT_R : rob.OUT_R + 9].reshape(3, 3),
            rbuf[rob.OUT_EULER : rob.OUT_EULER + 3],
            rbuf[rob.OUT_J : rob.OUT_J + 36].reshape(6, 6),
            rbuf[rob.OUT_JDQ : rob.OUT_JDQ + 6],
            rbuf[rob.OUT_D : rob.OUT_D + 36].reshape(6, 6),
            rbuf[rob.OUT_N : rob.OUT_N + 6],
        )
        if self.euler_mode:
            ydot, J, jdq = self._ydot_a, self._J_a, self._jdq_a
        else:
            ydot, J, jdq = rbuf[rob.OUT_YDOT : rob.OUT_YDOT + 6], rs.J, rs.Jdot_qdot
        lay = np.zeros(L_SIZE + km.IO_SIZE, dtype=np.int64)
        lay[L_DYNAMIC] = int(self.dynamic)
        lay[L_EULER] = int(self.euler_mode)
        lay[L_K] = self.k
        lay[L_JHAT : L_E + 1] = [W_COORDS + o for o in offs]
        lay[L_J : L_R + 1] = [
            W_ROBOT + o for o in (rob.OUT_J, rob.OUT_D, rob.OUT_N, rob.OUT_EULER, rob.OUT_R)
        ]
        lay[L_MARGIN] = margin if self._end[E_MODE] != 0.0 else -1
        lay[L_DMAP] = dmap if self._end[E_MODE] != 0.0 else -1
        io = lay[L_SIZE:]  # offsets of the coordinates' inputs/output (their IO_* layout)
        io[km.IO_P] = W_ROBOT + rob.OUT_P
        if self.euler_mode:
            io[km.IO_YDOT], io[km.IO_JDQ], io[km.IO_J] = W_YDOTA, W_JDQA, W_JA
        else:
            io[km.IO_YDOT] = W_ROBOT + rob.OUT_YDOT
            io[km.IO_JDQ] = W_ROBOT + rob.OUT_JDQ
            io[km.IO_J] = W_ROBOT + rob.OUT_J
        io[km.IO_N] = 6
        io[km.IO_OUT] = W_COORDS
        return (
            robot,
            coords,
            robot._pass_into,
            rbuf,
            self.dynamic,
            rs,
            coords._update_ws,
            io,
            (rs.p, ydot, J, jdq, cbuf[:size]),
            _new_tuple(ManifoldState, (*views, True)),
            _new_tuple(ManifoldState, (*views, False)),
            lay,
        )

    def _measure_fast(self, fast: tuple[Any, ...], q: Any, dq: Any) -> tuple[Any, Any]:
        """:meth:`_measure` into the workspace (see :meth:`_fast_path`); same values."""
        _r, _c, pass_into, rbuf, full, rs, update_ws, io, arrays, ms_ok, ms_bad, _l = fast
        dq = pass_into(q, dq, rbuf, full)
        if self.euler_mode:
            self._analytic_terms_fast(rs, dq, arrays)
        return rs, (ms_ok if update_ws(self._ws, io, arrays) else ms_bad)

    def _analytic_terms_fast(self, rs: Any, dq: np.ndarray, arrays: tuple[np.ndarray, ...]) -> None:
        """J_a, J̇_a q̇ and J_a q̇ into the workspace (``arrays`` = (p, ẏ_a, J_a, J̇_a q̇, out))."""
        _p, ydot_a, J_a, jdq_a, _out = arrays
        if not nb_analytic_terms_ydot(rs.J, rs.Jdot_qdot, dq, rs.euler_zyx, J_a, jdq_a, ydot_a):
            raise SingularityError(
                f"analytic Jacobian J_a (50) is singular at the tool's ZYX angle "
                f"theta = {float(rs.euler_zyx[1])!r} rad (|cos theta| < {_MIN_COS:g}); use "
                "orientation_jacobian='geometric'",
                value=float(rs.euler_zyx[1]),
            )

    def _load_sensor_pose(self) -> bool:
        """R_ts, p_ts into the workspace if the sensor frame is fixed to the TCP's link."""
        robot = self.robot
        if getattr(robot, "sensor_frame", None) is None or not hasattr(robot, "sensor_to_tcp"):
            return False
        pose = robot.sensor_to_tcp()
        if pose is None:
            return False
        R_ts, p_ts = pose
        self._ws[W_SENSOR : W_SENSOR + 9] = np.asarray(R_ts, dtype=np.float64).ravel()
        self._ws[W_SENSOR + 9 : W_SENSOR + 12] = np.asarray(p_ts, dtype=np.float64)
        return True

    def _fused_path(self) -> tuple[Any, ...] | None:
        """The one-kernel sample (``nb_sample_*``), or None where the split path must run.

        Needs :meth:`_fast_path`, a constant σ_r (no Python between the coordinates and the
        law), for the kinematic laws the robot's compiled forward kinematics, and compiled
        coordinates: a ``PathCoordinates`` on a compiled curve (not
        ``strict``: that raises between the coordinates and the law) or a
        ``SurfaceCoordinates`` on a compiled surface (per sample it also needs a warm
        projection; a lost one is redone in Python). The kernel then does
        ``Robot._pass_into``'s kernel, the analytic terms, the wrench, the coordinates'
        ``_update_ws`` kernel and :func:`nb_law_step_ws` on the workspace: the same
        arithmetic as the split path. Built at :meth:`reset` (it snapshots the coordinates'
        arrays and the surface coordinates' dt).

        Returns:
            ``(robot, coordinates, kernel, pinocchio pass (dynamic laws), model, data, full?, the
            kernel's arguments after (q, q̇, w, sensor), ManifoldState of views with
            feasible=True, the same with False, the path coordinates' output block (None for
            a surface), RobotState of views)``.
        """
        from vfix.control import path_coordinates as pcm

        fast = self._fast
        if fast is None or not self._constant_orientation:
            return None
        robot, coords = self.robot, self.coordinates
        kit = robot._hot_kit(self.dynamic)
        if kit is None:  # joints the compiled forward kinematics does not cover
            return None
        pin_pass, m, d, views = kit
        ori, ws, lay = self.orientation_ref.packed, self._ws, fast[11]
        cbuf = None
        if type(coords) is pcm.PathCoordinates:
            if not coords._fused or coords.strict:
                return None
            c = coords.curve
            kernel = nb_sample_path_dyn if self.dynamic else nb_sample_path_kin
            cargs: tuple[Any, ...] = (c._meta, c._data, coords._st)
            cbuf = fast[8][4]
        else:  # SurfaceCoordinates (checked by _fast_path)
            if not coords._kernel:
                return None
            srf = coords.surface
            kernel = nb_sample_surface_dyn if self.dynamic else nb_sample_surface_kin
            cargs = (srf._prm, int(srf._kind), coords._state, float(coords.dt))
        static = (*views, *cargs, ori, ws, lay)
        return (
            robot,
            coords,
            kernel,
            pin_pass,
            m,
            d,
            self.dynamic,
            static,
            fast[9],
            fast[10],
            cbuf,
            fast[5],
        )

    # ------------------------------------------------------------------ reset / handover
    def reset(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        t: float = 0.0,
        *,
        theta0: Any = None,
        eta0: Any = None,
        eta_dot: Any = None,
    ) -> None:
        """Initialise all references from the measured state (Sec. V-D hand-over rule).

        θ* is cold-started (global search) unless ``theta0`` is given. η^p = η (``eta0``
        re-bases the tangential coordinate), η̇^p = the tangential rows of Ĵ q̇ (or ``eta_dot``
        [m/s], e.g. the velocity handed over by a supervisor), η^d = η (tangential spring
        anchor). Soft transversal: ξ^p = ξ, ξ̇^p = ξ̇; hard: ξ^p = Δσ(t). Soft orientation:
        φ_pd = ZYX(R_dᵀ R_e) and φ̇_pd from the measured ω (no jump); hard: φ_pd = 0. The
        error integrals are zeroed.

        Args:
            q: joint positions (6,) [rad].
            dq: joint velocities (6,) [rad/s].
            t: time [s] of this sample.
            theta0: warm start for the closest-point search, or None for a cold start.
            eta0: tangential coordinate value to start from, (k,) [m], or None.
            eta_dot: tangential reference velocity to start from, (k,) [m/s], or None.
        """
        q = as_vector(q, "q", 6)
        dq = as_vector(dq, "dq", 6)
        t = float(t)
        if self.k == 1:  # PathCoordinates take scalars
            theta0 = None if theta0 is None else float(np.reshape(theta0, -1)[0])
            eta0 = None if eta0 is None else float(np.reshape(eta0, -1)[0])
        else:
            theta0 = None if theta0 is None else as_vector(theta0, "theta0", 2)
            eta0 = None if eta0 is None else as_vector(eta0, "eta0", 2)
        self.coordinates.reset(theta0=theta0, eta0=eta0)
        rs, ms = self._measure(q, dq)
        self._rs, self._ms = rs, ms
        k = self.k
        S = self.state.buffer
        S[:] = 0.0
        S[S_XP, :k] = ms.eta
        S[S_VP, :k] = ms.y_hat_dot[:k] if eta_dot is None else as_vector(eta_dot, "eta_dot", k)
        S[S_XD, :k] = ms.eta
        dev = self.deviation(t)
        S[S_XD, k:3] = dev.value
        S[S_VD, k:3] = dev.rate
        S[S_AD, k:3] = dev.accel
        if self.transversal == "soft":
            S[S_XP, k:3] = ms.xi
            S[S_VP, k:3] = ms.y_hat_dot[k:3]
        else:
            S[S_XP, k:3] = dev.value
            S[S_VP, k:3] = dev.rate
        self._reset_ends(ms, dev, t)
        self.orientation_ref.reset(rs.R)
        sigma, S_r, _ = self.orientation_ref.terms(ms.theta, ms.y_hat_dot[:k])
        if self.orientation == "soft":
            self._init_soft_orientation(rs, ms, sigma, S_r[:, :k] @ ms.y_hat_dot[:k])
        self._tel[:] = 0.0
        self._wbuf[:] = 0.0
        self._fc[FC_PRIMED] = 0.0
        self._fc[FC_DQ_PREV:FC_ALPHA_C] = 0.0  # observer state (FC_ALPHA_C is a parameter)
        self._fc[FC_CHAT:] = 0.0
        self._primed = (t, q.copy(), dq.copy())
        self._is_reset = True
        self._running = False
        self._hot = None
        self._hot_fused = None
        self._fused = self._fused_path()
        self._tel_spec = None
        self._tel_tables = None
        self._plain = (
            self._static_deviation and not self._nonlinear_rows and self._constant_orientation
        )
        logger.debug("%s reset at t=%g: eta=%s xi=%s", self.name, t, ms.eta, ms.xi)

    def _reset_ends(self, ms: Any, dev: Any, t: float) -> None:
        """End state and pull-in offsets at :meth:`reset` (see :mod:`vfix.control.ends`)."""
        e, k = self._end, self.k
        e[E_STATE] = 0.0
        e[E_RELEASED] = 0.0
        e[E_PULL_ON] = 0.0
        e[E_OFF : E_OFF + 3] = 0.0
        e[E_OFFD : E_OFFD + 3] = 0.0
        self._released = False
        if self._ends_mode != "none" and self._fast is None:
            self._general_margins()
        pin = self.pull_in
        if pin is None or self.transversal != "hard":
            return
        off = np.asarray(ms.xi, dtype=np.float64) - np.asarray(dev.value, dtype=np.float64)
        dist = float(np.linalg.norm(off))
        if dist <= pin.tolerance:
            return
        e[E_OFF + k : E_OFF + 3] = off
        e[E_OFFD + k : E_OFFD + 3] = np.asarray(ms.y_hat_dot[k:3]) - np.asarray(dev.rate)
        e[E_PULL_ON] = 1.0
        log = logger.warning if dist > pin.warn else logger.info
        log(
            "%s: hard fixture started %.2f mm off its %s at t=%.3f s (xi = %s mm): pulling in "
            "at <= %.3g m/s",
            self.name, 1e3 * dist, "path" if k == 1 else "surface", t,
            np.round(1e3 * off, 3).tolist(), pin.speed,
        )  # fmt: skip

    def _init_soft_orientation(
        self, rs: Any, ms: Any, sigma: np.ndarray, sigma_dot: np.ndarray
    ) -> None:
        S = self.state.buffer
        if self.euler_mode:
            S[S_XP, 3:] = rs.euler_zyx
            S[S_VP, 3:] = ms.y_hat_dot[3:]
            return
        R_d = matrix_from_euler_zyx(sigma)
        phi = euler_zyx_from_matrix(R_d.T @ rs.R)
        Ti = np.empty((3, 3))
        if not nb_T_inv(phi, Ti):
            raise SingularityError(
                "relative orientation of the tool to sigma_r has ZYX theta = "
                f"{float(phi[1])!r} rad; the compliant-orientation impedance (25) needs "
                "|theta_pd| < pi/2",
                value=float(phi[1]),
            )
        omega_d = euler_rate_matrix_zyx(sigma) @ sigma_dot
        S[S_XP, 3:] = phi
        S[S_VP, 3:] = Ti @ (R_d.T @ (ms.y_hat_dot[3:] - omega_d))

    def set_reference_state(
        self,
        *,
        eta_ref: Any = None,
        eta_dot_ref: Any = None,
        eta_desired: Any = None,
        xi_ref: Any = None,
        xi_dot_ref: Any = None,
        phi_pd: Any = None,
        phi_pd_dot: Any = None,
    ) -> None:
        """Overwrite parts of the reference state (hand-over between laws); None = keep."""
        k = self.k
        S = self.state.buffer
        if eta_ref is not None:
            S[S_XP, :k] = as_vector(eta_ref, "eta_ref", k)
        if eta_dot_ref is not None:
            S[S_VP, :k] = as_vector(eta_dot_ref, "eta_dot_ref", k)
        if eta_desired is not None:
            S[S_XD, :k] = as_vector(eta_desired, "eta_desired", k)
        if xi_ref is not None:
            S[S_XP, k:3] = as_vector(xi_ref, "xi_ref", 3 - k)
        if xi_dot_ref is not None:
            S[S_VP, k:3] = as_vector(xi_dot_ref, "xi_dot_ref", 3 - k)
        if phi_pd is not None:
            S[S_XP, 3:] = as_vector(phi_pd, "phi_pd", 3)
        if phi_pd_dot is not None:
            S[S_VP, 3:] = as_vector(phi_pd_dot, "phi_pd_dot", 3)

    def set_deviation(self, deviation: Any = None) -> None:
        """Replace the transversal reference Δσ(t) (34)/(35) of a running law, e.g. a landing
        reference for a hand-over and, once it has settled, the static Δσ ≡ 0 again (None):
        the static one keeps the sample free of Python-side references. The next sample
        evaluates the new Δσ(t); a hard row then tracks it from that sample on.

        Args:
            deviation: a :class:`~vfix.control.references.Deviation`, a callable or constant
                accepted by :func:`~vfix.control.references.as_deviation` ((3 − k,) [m]), or
                None for Δσ ≡ 0.
        """
        n_tr = 3 - self.k
        self.deviation = ZeroDeviation(n_tr) if deviation is None else as_deviation(deviation, n_tr)
        self._static_deviation = isinstance(self.deviation, ZeroDeviation)
        if self._static_deviation:
            S = self.state.buffer
            S[S_XD, self.k : 3] = 0.0
            S[S_VD, self.k : 3] = 0.0
            S[S_AD, self.k : 3] = 0.0
        if self._is_reset:
            self._plain = (
                self._static_deviation and not self._nonlinear_rows and self._constant_orientation
            )

    def set_eta_desired(self, eta_desired: Any) -> None:
        """Set the tangential spring anchor η^d, (k,) [m]."""
        self.set_reference_state(eta_desired=eta_desired)

    def restore(self, state: ReferenceState) -> None:
        """Load a state saved with ``controller.state.copy()``."""
        if state.k != self.k:
            raise ConfigurationError(
                f"state has k = {state.k}, this controller k = {self.k}", name="state"
            )
        self.state.buffer[:] = state.buffer

    # ------------------------------------------------------------------ one sample
    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One control sample. Returns the command (6,): τ_d [N m] or q̇_ref [rad/s].

        Args:
            q: joint positions (6,) [rad].
            dq: joint velocities (6,) [rad/s].
            wrench: measured operator wrench f_op = [f (3,) N; m (3,) N m] in world axes about
                the TCP.
            t: time [s] (for Δσ(t)).

        Raises:
            ConfigurationError: before :meth:`reset`; q, q̇ or the wrench not finite or not (6,).
            SingularityError: Ĵ, E or the relative orientation is singular.
        """
        cmd = self._sample(q, dq, wrench, t, False)
        if self._ends_mode == "release":
            self._watch_ends(t)
        return cmd

    def step_sensor(
        self, q: np.ndarray, dq: np.ndarray, wrench_sensor: np.ndarray, t: float
    ) -> np.ndarray:
        """:meth:`step` with the wrench as the force/torque sensor reads it.

        The same as ``step(q, dq, robot.wrench_sensor_to_world_tcp(q, wrench_sensor), t)``
        (f = R_s f_s, m = R_s m_s + (p_s − p_tcp) × f), but the conversion uses the TCP pose
        the sample computes anyway and the constant sensor pose on the TCP's link
        (:meth:`vfix.robot.Robot.sensor_to_tcp`); if the two frames are on different joints,
        it is the general conversion. A non-finite reading fails as in :meth:`step`.

        Args:
            q: joint positions (6,) [rad].
            dq: joint velocities (6,) [rad/s].
            wrench_sensor: [f_s (3,) N; m_s (3,) N m] in sensor axes, about the sensor origin.
            t: time [s].

        Returns:
            The command (6,): τ_d [N m] or q̇_ref [rad/s]. :attr:`last_wrench` holds the
            converted wrench.

        Raises:
            ConfigurationError: as :meth:`step`; the robot has no sensor frame.
            SingularityError: as :meth:`step`.
        """
        if self._sensor_local:
            cmd = self._sample(q, dq, wrench_sensor, t, True)
        else:
            cmd = self._sample(
                q, dq, self.robot.wrench_sensor_to_world_tcp(q, wrench_sensor), t, False
            )
        if self._ends_mode == "release":
            self._watch_ends(t)
        return cmd

    @property
    def last_wrench(self) -> np.ndarray:
        """The wrench [f; m] (6,) [N; N m], world axes about the TCP, that the last sample used.

        A read-only view, updated in place by every sample (copy it to keep it); zeros after
        :meth:`reset`.
        """
        return self._wbuf_ro

    def _sample(self, q: Any, dq: Any, w: Any, t: float, sensor: bool) -> np.ndarray:
        """One sample; ``w`` in world axes about the TCP, or in sensor axes (``sensor``)."""
        fz = self._hot_fused
        if fz is not None and fz[0] is self.robot and fz[1] is self.coordinates:
            _r, coords, kernel, pin_pass, m, d, full, static, ms_ok, ms_bad, cbuf, rs = fz
            if cbuf is not None or coords._warm:  # path, or a warm surface projection
                # the whole sample in one kernel (dynamic laws: after computeAllTerms); q, dq
                # and w are float64 (6,) arrays: the controller contract checked them
                if not self._plain:
                    self._update_references(self.state.buffer, None, t)
                if full:
                    pin_pass(m, d, q, dq)
                code = kernel(q, dq, w, sensor, *static)
                if cbuf is not None:  # PathCoordinates._update_ws bookkeeping
                    coords._last = cbuf
                    coords._state = None
                self._rs = rs
                if code == 0:
                    self._ms = ms_ok
                    return self._cmd.copy()
                if code >= F_BAD_INPUT:
                    code = self._fused_recover(code, q, dq)
                ms = ms_bad if code & F_INFEASIBLE else ms_ok
                self._ms = ms
                status = code & 7
                if status != STATUS_OK:
                    self._raise_status(status, ms)
                return self._cmd.copy()
        hot = self._hot
        if hot is not None and hot[0] is self.robot and hot[1] is self.coordinates:
            # the split hot path (see _fast_path): _measure_fast inlined
            _r, _c, pass_into, rbuf, full, rs, update_ws, io, arrays, ms_ok, ms_bad, lay = hot
            dq = pass_into(q, dq, rbuf, full)
            if self.euler_mode:
                self._analytic_terms_fast(rs, dq, arrays)
            ms = ms_ok if update_ws(self._ws, io, arrays) else ms_bad
            self._rs, self._ms = rs, ms
            S = self.state.buffer
            if not self._plain:
                self._update_references(S, ms, t)
            if w.__class__ is not np.ndarray or w.dtype is not _F64 or w.shape != _SHAPE6:
                w = self._as_wrench(w, "wrench_sensor" if sensor else "wrench")
            status = nb_law_ws(self._ws, lay, self.orientation_ref.packed, w, sensor)
            if self.dynamic and status == STATUS_OK:
                nb_torque_stage_ws(self._ws, lay, dq)
        else:
            rs, ms = self._measure_general(q, dq, t)
            S = self.state.buffer
            self._update_references(S, ms, t)
            w = self._as_wrench(w, "wrench_sensor" if sensor else "wrench")
            if rs is self._fast_rs:  # measured into the workspace
                lay = self._fast[11]
                status = nb_law_ws(self._ws, lay, self.orientation_ref.packed, w, sensor)
                if self.dynamic and status == STATUS_OK:
                    nb_torque_stage_ws(self._ws, lay, as_vector(dq, "dq", 6))
            else:
                if sensor:
                    w = self.robot.wrench_sensor_to_world_tcp(q, w)
                wb = self._wbuf
                wb[:] = w
                if self._ends_mode != "none":
                    self._general_margins()
                status = nb_law_step(
                    self.dynamic,
                    self.euler_mode,
                    ms.J_hat,
                    ms.Jdot_hat_qdot,
                    rs.J,
                    rs.D,
                    rs.n,
                    ms.eta,
                    ms.xi,
                    rs.euler_zyx,
                    ms.y_hat_dot,
                    ms.E,
                    rs.R,
                    self.orientation_ref.packed,
                    wb,
                    self._P,
                    S,
                    self.dt,
                    self._tel,
                    self._end,
                )
                if self.dynamic and status == STATUS_OK:
                    nb_torque_stage(
                        ms.J_hat,
                        rs.J,
                        rs.D,
                        rs.n,
                        wb,
                        as_vector(dq, "dq", 6),
                        self.euler_mode,
                        self._fc,
                        self.dt,
                        self._tel,
                    )
        if status != STATUS_OK:
            self._raise_status(status, ms)
        return self._cmd.copy()

    def _fused_recover(self, code: int, q: np.ndarray, dq: np.ndarray) -> int:
        """Finish a fused sample whose kernel stopped at ``code`` >= F_BAD_INPUT: raise the
        error of the split path or, for F_COORDS, redo the coordinates in Python (cold start
        of a lost warm projection, or its error) and run the law. Returns the law's F_* code.
        """
        if code == F_BAD_INPUT:
            as_vector(q, "q", 6)  # raises with the offending value
            as_vector(dq, "dq", 6)
            raise ConfigurationError(f"q and dq must be finite, got {q!r}, {dq!r}", name="q")
        fast = self._fast
        if code == F_ANALYTIC:
            self._analytic_terms_fast(fast[5], dq, fast[8])  # raises SingularityError
        # F_COORDS: robot block, J_a and the wrench are in the workspace
        ok = fast[6](self._ws, fast[7], fast[8])
        S = self.state.buffer
        status = nb_law_step_ws(self._ws, fast[11], self.orientation_ref.packed, self._wbuf, S)
        if self.dynamic and status == STATUS_OK:
            nb_torque_stage_ws(self._ws, fast[11], dq)
        return status + (0 if ok else F_INFEASIBLE)

    def _update_references(self, S: np.ndarray, ms: Any, t: float) -> None:
        """The Python-side references of one sample: Δσ(t), nonlinear stiffnesses, σ_r(θ*)."""
        if not self._static_deviation:
            k = self.k
            dev = self.deviation(t)
            S[S_XD, k:3] = dev.value
            S[S_VD, k:3] = dev.rate
            S[S_AD, k:3] = dev.accel
        for i, par in self._nonlinear_rows:
            self._P[P_K, i] = par.stiffness(float(S[S_XP, i] - S[S_XD, i]))
        if not self._constant_orientation:
            self.orientation_ref.terms(ms.theta, ms.y_hat_dot[: self.k])

    @staticmethod
    def _as_wrench(wrench: Any, name: str = "wrench") -> np.ndarray:
        if wrench.__class__ is not np.ndarray or wrench.dtype is not _F64:
            wrench = np.asarray(wrench, dtype=np.float64)
        if wrench.shape != _SHAPE6:
            raise ConfigurationError(
                f"{name} must have shape (6,) [f; m], got shape {wrench.shape}",
                name=name,
                value=wrench,
            )
        return wrench

    def _measure_general(self, q: Any, dq: Any, t: float) -> tuple[Any, Any]:
        """Robot terms and coordinates of the first sample after :meth:`reset` (which may be
        the reset's own sample) or through ``robot.compute``/``coordinates.update``."""
        primed = self._primed
        if primed is None:
            if not self._is_reset:
                raise ConfigurationError(
                    f"{type(self).__name__}.step called before reset(q, dq, t)", name="reset"
                )
            fast = self._fast
            if fast is not None and fast[0] is self.robot and fast[1] is self.coordinates:
                rs, ms = self._measure_fast(fast, q, dq)
            elif self.euler_mode:
                rs, J, jdq = self._robot_terms(q, dq)
                ms = self.coordinates.update(rs.p, J @ dq, J, jdq)
            else:
                rs = self.robot.compute(q, dq)
                J, jdq = rs.J, rs.Jdot_qdot
                ms = self.coordinates.update(rs.p, J @ dq, J, jdq)
            self._rs, self._ms = rs, ms
        elif primed[0] == t and np.array_equal(primed[1], q) and np.array_equal(primed[2], dq):
            rs, ms = self._rs, self._ms  # same sample as reset: do not integrate η twice
            self._primed = None
        else:
            rs, ms = self._measure(q, dq)
            self._rs, self._ms = rs, ms
            self._primed = None
        self._running = self._primed is None
        self._hot = self._fast if self._running else None
        self._hot_fused = self._fused if self._running else None
        return rs, ms

    def _raise_status(self, status: int, ms: Any) -> None:
        if status == STATUS_BAD_WRENCH:
            w = self._wbuf.copy()
            raise ConfigurationError(
                f"wrench must be finite, got {w.tolist()}", name="wrench", value=w
            )
        if status == STATUS_JHAT_SINGULAR:
            raise SingularityError(
                f"{self.name}: the manifold Jacobian Ĵ = L J is singular (feasible="
                f"{ms.feasible}, beta={np.asarray(ms.beta).tolist()}): robot singularity or "
                "outside the feasible neighbourhood (6)",
                value=np.asarray(ms.beta).tolist(),
            )
        if status == STATUS_E_SINGULAR:
            raise SingularityError(
                f"{self.name}: E (manifold coordinate map) is singular, beta="
                f"{np.asarray(ms.beta).tolist()}: outside the feasible neighbourhood (6)",
                value=np.asarray(ms.beta).tolist(),
            )
        raise SingularityError(
            f"{self.name}: the tool's orientation relative to sigma_r reached ZYX "
            f"theta_ed = ±pi/2 (phi_ed = {self._tel[TEL_PHI_ED : TEL_PHI_ED + 3].tolist()}); "
            "the relative rotation must stay below 90 deg",
            value=self._tel[TEL_PHI_ED : TEL_PHI_ED + 3].tolist(),
        )

    # ------------------------------------------------------------------ telemetry
    def telemetry(self) -> dict[str, Any]:
        """Signals of the last sample (copies). Keys and shapes (k tangential, 3 − k transversal):

        ``mode`` int (0), ``theta`` (k,), ``eta``/``eta_ref``/``eta_desired`` (k,) [m],
        ``eta_dot``/``eta_dot_ref``/``eta_ddot_ref`` (k,), ``xi``/``xi_ref``/``xi_desired``
        (3 − k,) [m], ``xi_dot``/``xi_dot_ref`` (3 − k,), ``tau_manifold`` (3,) projected operator
        forces [τ_∥; τ_⊥ (τ_⋔)] (22) [N], ``mu`` (3,) projected torques (μ^d of (25) or τ_r)
        [N m], ``phi_ed``/``phi_pd``/``phi_pd_dot``/``phi_ep`` (3,) [rad], ``omega_d`` (3,),
        ``v`` (6,) the linearized system's input, ``error`` (6,), ``command`` (6,), ``beta``,
        ``feasible`` bool, ``point`` (3,) σ_t(θ*), ``frame`` (3, 3) the manifold frame at θ*
        (columns: surface (t1, t2, e_⊥), path (e_∥, e_⊥, e_⋔)).
        """
        return dict(self._telemetry_items(self._tel.copy(), self._ms, True))

    def _telemetry_items(self, tel: np.ndarray, ms: Any, copy: bool) -> list[tuple[str, Any]]:
        """(key, value) pairs of :meth:`telemetry` in order; ``tel`` the telemetry block (a
        copy, or the workspace's for the index tables); ``copy``: copy the state's arrays."""
        k = self.k
        items: list[tuple[str, Any]] = [
            ("mode", 0),
            ("eta_ref", tel[TEL_XP : TEL_XP + k]),
            ("eta_dot_ref", tel[TEL_VP : TEL_VP + k]),
            ("eta_ddot_ref", tel[TEL_AP : TEL_AP + k]),
            ("eta_desired", tel[TEL_XD : TEL_XD + k]),
            ("xi_ref", tel[TEL_XP + k : TEL_XP + 3]),
            ("xi_dot_ref", tel[TEL_VP + k : TEL_VP + 3]),
            ("xi_ddot_ref", tel[TEL_AP + k : TEL_AP + 3]),
            ("xi_desired", tel[TEL_XD + k : TEL_XD + 3]),
            ("tau_manifold", tel[TEL_FORCE : TEL_FORCE + 3]),
            ("mu", tel[TEL_FORCE + 3 : TEL_FORCE + 6]),
            ("phi_pd", tel[TEL_XP + 3 : TEL_XP + 6]),
            ("phi_pd_dot", tel[TEL_VP + 3 : TEL_VP + 6]),
            ("phi_ed", tel[TEL_PHI_ED : TEL_PHI_ED + 3]),
            ("phi_ep", tel[TEL_PHI_EP : TEL_PHI_EP + 3]),
            ("omega_d", tel[TEL_OMEGA_D : TEL_OMEGA_D + 3]),
            ("v", tel[TEL_V : TEL_V + 6]),
            ("error", tel[TEL_E : TEL_E + 6]),
            ("command", tel[TEL_CMD : TEL_CMD + 6]),
        ]
        if self._ends_mode == "release":
            rel = self._ws[W_END + E_RELEASED : W_END + E_RELEASED + 1].reshape(())
            items[0] = ("mode", int(rel) if copy else rel)
        if self._ends_mode != "none" or self.pull_in is not None:
            e = self._ws[W_END : W_END + E_SIZE]
            items += [
                (
                    "end_state",
                    e[E_STATE : E_STATE + 1].copy() if copy else e[E_STATE : E_STATE + 1],
                ),
                ("end_margin_lo", e[E_LO : E_LO + k].copy() if copy else e[E_LO : E_LO + k]),
                ("end_margin_hi", e[E_HI : E_HI + k].copy() if copy else e[E_HI : E_HI + k]),
            ]
        if self.dynamic:  # the friction feedforward τ_ff and the disturbance estimate d̂
            ff, dh = self._fc[FC_FF : FC_FF + 6], self._fc[FC_DHAT : FC_DHAT + 6]
            items += [
                ("tau_friction", ff.copy() if copy else ff),
                ("tau_disturbance", dh.copy() if copy else dh),
            ]
        if ms is None:
            return items
        if not copy:
            ydh = ms.y_hat_dot
            items += [
                ("theta", ms.theta),
                ("eta", ms.eta),
                ("eta_dot", ydh[:k]),
                ("xi", ms.xi),
                ("xi_dot", ydh[k:3]),
                ("beta", ms.beta),
                ("feasible", bool(ms.feasible)),
                ("point", ms.point),
                ("frame", ms.frame),
            ]
            return items
        ydh = np.array(ms.y_hat_dot, dtype=float)
        items += [
            ("theta", np.array(ms.theta, dtype=float, ndmin=1)),
            ("eta", np.array(ms.eta, dtype=float)),
            ("eta_dot", ydh[:k]),
            ("xi", np.array(ms.xi, dtype=float)),
            ("xi_dot", ydh[k:3]),
            ("beta", np.array(ms.beta, dtype=float)),
            ("feasible", bool(ms.feasible)),
            ("point", np.array(ms.point, dtype=float)),
            ("frame", np.array(ms.frame, dtype=float)),
        ]
        return items

    def telemetry_spec(self) -> tuple[tuple[str, tuple[int, ...], str], ...]:
        """The layout of :meth:`telemetry_into`: ``(key, shape, kind)`` per :meth:`telemetry`
        key, in order; kind ``'f'`` float, ``'i'`` int (``mode``), ``'b'`` bool
        (``feasible``). Fixed from :meth:`reset` to the next reset.

        Raises:
            ConfigurationError: before :meth:`reset`.
        """
        spec = self._tel_spec
        if spec is None:
            spec = self._build_telemetry_spec()
        return spec

    def _build_telemetry_spec(self) -> tuple[tuple[str, tuple[int, ...], str], ...]:
        if not self._is_reset:
            raise ConfigurationError(
                f"{type(self).__name__}.telemetry_spec called before reset(q, dq, t)",
                name="reset",
            )
        spec = telemetry_spec_of(self.telemetry())
        self._tel_spec = spec
        self._tel_tables = self._telemetry_tables(spec)
        return spec

    def _telemetry_tables(self, spec: tuple[tuple[str, tuple[int, ...], str], ...]) -> tuple:
        """``(ms_ok, idx_ok, ms_bad, idx_bad)``: gather indices into the workspace for the
        samples measured into it (feasible or not); ``(None,) * 4`` without a fast path."""
        fast = self._fast
        if fast is None:
            return (None, None, None, None)
        out: list[Any] = []
        for ms in (fast[9], fast[10]):
            items = self._telemetry_items(self._tel, ms, False)
            idx = workspace_index_table(self._ws, items, spec)
            out += [ms, idx]
        return tuple(out)

    def telemetry_into(self, out: np.ndarray) -> None:
        """Write the last sample's :meth:`telemetry` values into ``out``, flattened (C order)
        in :meth:`telemetry_spec` order (ints and bools as 0/1 floats).

        On the hot path one compiled gather from the workspace (about a microsecond);
        otherwise (the first sample after :meth:`reset`, other robots or coordinates) it is
        filled from :meth:`telemetry`.

        Args:
            out: float64 (N,) with N = Σ prod(shape) over the spec (e.g. one row of a log).

        Raises:
            ConfigurationError: before :meth:`reset`, or ``out`` not a float64 (N,) array.
        """
        tables = self._tel_tables
        if tables is None:
            self.telemetry_spec()
            tables = self._tel_tables
        ms = self._ms
        if ms is tables[0]:
            idx = tables[1]
        elif ms is tables[2]:
            idx = tables[3]
        else:
            idx = None
        if idx is not None and out.__class__ is np.ndarray and out.dtype is _F64:
            if out.ndim == 1 and nb_gather(self._ws, idx, out):
                return
        fill_telemetry_row(self.telemetry(), self.telemetry_spec(), out)


def telemetry_spec_of(tel: dict[str, Any]) -> tuple[tuple[str, tuple[int, ...], str], ...]:
    """``(key, shape, kind)`` of a telemetry dict (kind 'b' bool, 'i' int, 'f' float)."""
    spec = []
    for key, val in tel.items():
        if isinstance(val, bool | np.bool_):
            kind = "b"
        elif isinstance(val, int | np.integer):
            kind = "i"
        else:
            arr = np.asarray(val)
            kind = "b" if arr.dtype == bool else "i" if arr.dtype.kind in "iu" else "f"
        spec.append((key, tuple(int(n) for n in np.shape(val)), kind))
    return tuple(spec)


def telemetry_size(spec: tuple[tuple[str, tuple[int, ...], str], ...]) -> int:
    """N = Σ prod(shape): the length of a telemetry row of ``spec``."""
    return sum(math.prod(shape) for _key, shape, _kind in spec)


def telemetry_offsets(
    spec: tuple[tuple[str, tuple[int, ...], str], ...],
) -> dict[str, tuple[int, int]]:
    """``{key: (offset, size)}`` of each key's values in a telemetry row of ``spec``."""
    offs: dict[str, tuple[int, int]] = {}
    i = 0
    for key, shape, _kind in spec:
        n = math.prod(shape)
        offs[key] = (i, n)
        i += n
    return offs


def fill_telemetry_row(
    tel: dict[str, Any], spec: tuple[tuple[str, tuple[int, ...], str], ...], out: Any
) -> None:
    """The general ``telemetry_into``: ``tel`` (a telemetry dict of ``spec``) into ``out``."""
    n = telemetry_size(spec)
    if not (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.shape == (n,)):
        raise ConfigurationError(
            f"out must be a float64 array of shape ({n},), got "
            f"{getattr(out, 'dtype', type(out).__name__)} {np.shape(out)}",
            name="out",
        )
    i = 0
    for key, shape, _kind in spec:
        size = math.prod(shape)
        val = np.asarray(tel[key], dtype=np.float64)
        if val.shape != shape:
            raise ConfigurationError(
                f"telemetry key {key!r} has shape {val.shape}, the spec {shape} (the spec "
                "is fixed from reset to reset)",
                name=key,
            )
        out[i : i + size] = val.ravel()
        i += size


def workspace_index_table(
    ws: np.ndarray,
    items: list[tuple[str, Any]],
    spec: tuple[tuple[str, tuple[int, ...], str], ...],
    zero: int = W_ZERO,
    one: int = W_ONE,
) -> np.ndarray:
    """Gather indices into ``ws`` for telemetry ``items`` (views of ``ws``; ints/bools 0 or 1
    map to the slots ``zero``/``one`` holding those constants), checked against ``spec``."""
    if [key for key, _v in items] != [key for key, _s, _k in spec]:
        raise RuntimeError("telemetry items and spec disagree (keys)")  # a bug, not misuse
    parts = []
    for (key, val), (_k, shape, _kind) in zip(items, spec, strict=True):
        if isinstance(val, np.ndarray):
            if val.shape != shape:
                raise RuntimeError(f"telemetry item {key!r}: shape {val.shape} != {shape}")
            parts.append(ws_index(ws, val))
        else:
            if val not in (0, 1) or shape != ():
                raise RuntimeError(f"telemetry item {key!r}: no constant slot for {val!r}")
            parts.append(np.array([one if val else zero], dtype=np.int64))
    return np.concatenate(parts)


class DynamicManifoldController(ManifoldController):
    """Dynamic SFC/PFC: torque command τ_d of (17)/(39) with position control (19)/(41).

    Args (beyond :class:`ManifoldController`):
        gains: :class:`DynamicGains` (default Table III).
    """

    command_mode: ClassVar[str] = "torque"
    dynamic: ClassVar[bool] = True

    def __init__(
        self,
        *args: Any,
        gains: DynamicGains | None = None,
        friction_compensation: FrictionCompensation | None = None,
        **kwargs: Any,
    ) -> None:
        self.gains = DynamicGains.paper() if gains is None else gains
        if not isinstance(self.gains, DynamicGains):
            raise ConfigurationError(
                f"gains must be a DynamicGains, got {gains!r}", name="gains", value=gains
            )
        fcomp = FrictionCompensation() if friction_compensation is None else friction_compensation
        if not isinstance(fcomp, FrictionCompensation):
            raise ConfigurationError(
                f"friction_compensation must be a FrictionCompensation, got {fcomp!r}",
                name="friction_compensation",
                value=fcomp,
            )
        self.friction_compensation = fcomp
        super().__init__(*args, **kwargs)
        self._fill_friction()

    def set_friction_compensation(self, friction_compensation: FrictionCompensation) -> None:
        """Replace :attr:`friction_compensation`; the observer restarts from d̂ = 0.

        Raises:
            ConfigurationError: not a :class:`FrictionCompensation`.
        """
        if not isinstance(friction_compensation, FrictionCompensation):
            raise ConfigurationError(
                "friction_compensation must be a FrictionCompensation, got "
                f"{friction_compensation!r}",
                name="friction_compensation",
                value=friction_compensation,
            )
        self.friction_compensation = friction_compensation
        self._fill_friction()

    def _fill_friction(self) -> None:
        """The FC_* parameters from :attr:`friction_compensation` and the robot model."""
        fc, fcomp = self._fc, self.friction_compensation
        fc[:] = 0.0
        fc[FC_ALPHA] = -math.expm1(-fcomp.observer_gain * self.dt)
        fc[FC_MODE] = {"reference": FF_REFERENCE, "measured": FF_MEASURED, "none": FF_NONE}[
            fcomp.feedforward
        ]
        fr = getattr(self.robot, "friction", None)
        if fr is not None:
            fc[FC_VISC : FC_VISC + 6] = fr.viscous
            fc[FC_COUL : FC_COUL + 6] = fr.coulomb
            fc[FC_INV_VS_MODEL] = 1.0 / fr.v_smooth
        fc[FC_INV_VS_FF] = 1.0 / fcomp.v_smooth
        fc[FC_ALPHA_C] = -math.expm1(-fcomp.coulomb_gain * self.dt)
        tau_max = np.asarray(getattr(self.robot, "tau_max", np.full(6, np.inf)), dtype=float)
        fc[FC_TAU_MAX : FC_TAU_MAX + 6] = tau_max
        lim = fcomp.limit * tau_max
        fc[FC_LIMIT : FC_LIMIT + 6] = np.where(np.isfinite(lim), lim, 1e300)

    def _fill_gains(self) -> None:
        P, k, g = self._P, self.k, self.gains
        for i in range(3):
            a0, a1, a2 = g.a_eta if i < k else g.a_xi
            P[P_A0, i], P[P_A1, i], P[P_A2, i] = a0, a1, a2
        P[P_A0, 3:] = 0.0
        P[P_A1, 3:] = g.a_o[0]
        P[P_A2, 3:] = g.a_o[1]


class KinematicManifoldController(ManifoldController):
    """Kinematic SFC/PFC: velocity command q̇_ref of (29)/(43) with position control (31)/(45).

    Args (beyond :class:`ManifoldController`):
        gains: :class:`KinematicGains` (default Table VI).
    """

    command_mode: ClassVar[str] = "velocity"
    dynamic: ClassVar[bool] = False

    def __init__(self, *args: Any, gains: KinematicGains | None = None, **kwargs: Any) -> None:
        self.gains = KinematicGains.paper_table6() if gains is None else gains
        if not isinstance(self.gains, KinematicGains):
            raise ConfigurationError(
                f"gains must be a KinematicGains, got {gains!r}", name="gains", value=gains
            )
        super().__init__(*args, **kwargs)

    def _fill_gains(self) -> None:
        P, k, g = self._P, self.k, self.gains
        P[P_A0, :] = 0.0
        P[P_A2, :] = 0.0
        for i in range(3):
            P[P_A1, i] = g.a_eta if i < k else g.a_xi
        P[P_A1, 3:] = g.a_r
