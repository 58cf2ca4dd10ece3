"""The compiled state of a manifold controller: one float64 workspace and its layouts.

Every manifold law keeps its whole per-sample state in one flat float64 array (the kernels of
:mod:`vfix.control.law_kernels` and :mod:`vfix.control.sample_kernels` read and write it in
place, so a sample allocates nothing): the law parameters ``P`` (rows ``P_*``), the reference
state ``S`` (rows ``S_*``, :class:`vfix.control.controller.ReferenceState`), the telemetry
block (``TEL_*``, the command at ``TEL_CMD``), the robot block (:mod:`vfix.robot.robot`'s
``OUT_*`` layout), the coordinates block (their ``PC_*``/``C_*`` layout), the domain-boundary
block (``E_*``) and the friction-compensation block (``FC_*``).

The results of the kernels are :class:`LawStatus` (the law itself) and :class:`SampleFlag`
(the stages before it, and the coordinates' feasibility); the kernels return plain ints made
of the module-level constants below, which are generated from the two enums.
"""

from __future__ import annotations

import enum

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


class LawStatus(enum.IntEnum):
    """Result of one law sample (:func:`vfix.control.law_kernels.nb_law_step`)."""

    OK = 0
    JHAT_SINGULAR = 1  # Ĵ = L J singular: robot singularity or outside the neighbourhood (6)
    E_SINGULAR = 2  # E (manifold coordinate map) singular
    RELATIVE_EULER_SINGULAR = 3  # T(φ_ed) singular: relative rotation at ZYX θ = ±π/2
    BAD_WRENCH = 4  # the wrench is not finite
    NONFINITE_COMMAND = 5  # the command came out non-finite (a numerical failure)


class SampleFlag(enum.IntFlag):
    """Flags a whole-sample kernel (``nb_sample_*``) adds to the :class:`LawStatus`.

    ``INFEASIBLE`` marks a sample whose coordinates are outside the feasible neighbourhood
    (the law ran); the others stop the sample before the law (Python then raises or recovers).
    """

    INFEASIBLE = 8  # the coordinates are outside the feasible neighbourhood (ms.feasible False)
    BAD_INPUT = 16  # q or q̇ not finite
    ANALYTIC_SINGULAR = 32  # J_a singular (|cos ϑ| < 1e-6)
    COORDS_FAILED = 64  # the coordinates kernel failed (bad input, no warm projection)


LAW_STATUS_MASK = 7  # the LawStatus bits of a whole-sample code


def law_status(code: int) -> LawStatus:
    """The :class:`LawStatus` part of a whole-sample kernel's code."""
    return LawStatus(code & LAW_STATUS_MASK)


# module-level ints for the kernels (numba folds them as constants)
STATUS_OK = int(LawStatus.OK)
STATUS_JHAT_SINGULAR = int(LawStatus.JHAT_SINGULAR)
STATUS_E_SINGULAR = int(LawStatus.E_SINGULAR)
STATUS_RELATIVE_EULER_SINGULAR = int(LawStatus.RELATIVE_EULER_SINGULAR)
STATUS_BAD_WRENCH = int(LawStatus.BAD_WRENCH)
STATUS_NONFINITE_COMMAND = int(LawStatus.NONFINITE_COMMAND)
F_INFEASIBLE = int(SampleFlag.INFEASIBLE)
F_BAD_INPUT = int(SampleFlag.BAD_INPUT)
F_ANALYTIC = int(SampleFlag.ANALYTIC_SINGULAR)
F_COORDS = int(SampleFlag.COORDS_FAILED)
