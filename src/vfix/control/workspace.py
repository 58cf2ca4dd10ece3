"""The compiled state of a manifold controller: one structured workspace with named fields.

Every manifold law keeps its whole per-sample state in one numpy structured array of one
element (the kernels of :mod:`vfix.control.law_kernels` and :mod:`vfix.control.sample_kernels`
read and write it in place, so a sample allocates nothing). Its record types are built per
joint count ``n`` by the factories below; the kernels read them by name::

    law = ws[0].law
    law.P.m[i], law.P.a1[i]          # impedance and gains of row i        (Table III/IV/VI)
    law.S.x_p[i], law.S.v_p[i]       # the reference state x^p, ẋ^p         (ReferenceState)
    law.tel.v[i], law.tel.cmd[j]     # the sample's signals, the command    (telemetry)
    law.end.mode, law.end.lo[j]      # domain-boundary law and pull-in      (vfix.control.ends)
    law.ns.q_rest[j], law.ns.k[j]    # null-space posture of n > 6 joints   (control.redundancy)
    ws[0].fc.dhat[j]                 # friction compensation of the dynamic laws

Rows ``i`` are the 6 task-space rows of every law (0..k−1 tangential η, k..2 transversal ξ,
3..5 rotational); ``j`` runs over the n joints.

The orientation reference of the sample (σ_r, S_r, c_r) is the record ``ws[0].ori``
(:data:`ORIENTATION_REFERENCE`). The manifold coordinates of the sample are the record
``ws[0].coords`` that the coordinates' kernel writes: ``path_sample_dtype(n)`` of
:mod:`vfix.geometry._curve_kernels` for a path ((37)–(38)), ``surface_sample_dtype(n)`` of
:mod:`vfix.geometry._surface_kernels` for a surface ((7)–(13)), with the same names for the
common fields (``c.J_hat``, ``c.eta``, ``c.xi``, ``c.E``, ``c.margin``, …); so the workspace's
dtype depends on the manifold (:func:`manifold_workspace_dtype`). The robot block
``ws[0].robot`` is the robot pass's record (:func:`vfix.robot.records.robot_state_dtype`:
``robot.J``, ``robot.D``, ``robot.nle``, …), which the robot's kernels fill;
:func:`vfix.control.sample_kernels.nb_law_sample` hands the law the robot record itself and
the coordinates' terms by name (:class:`~vfix.control.law_kernels.CoordinateTerms`).

The results of the kernels are :class:`LawStatus` (the law itself) and :class:`SampleFlag`
(the stages before it, and the coordinates' feasibility); the kernels return plain ints made
of the module-level constants below, which are generated from the two enums.
"""

from __future__ import annotations

import enum
import functools

import numpy as np

from vfix.control.redundancy import null_space_dtype
from vfix.robot.records import robot_state_dtype

ROWS = 6  # task-space rows of every law: 3 translational (k tangential, 3 − k transversal) + 3
_F8 = np.float64


def _rows(*names: str) -> list[tuple[str, type, tuple[int, ...]]]:
    return [(name, _F8, (ROWS,)) for name in names]


# --- the law's records --------------------------------------------------------------------
LAW_PARAMS = np.dtype(
    _rows(
        "m",  # impedance mass [kg] / inertia [kg m²] per row, (23)/(25)/(42)
        "d",  # impedance damping
        "k",  # impedance stiffness (nonlinear rows: updated per sample)
        "a0",  # integral gain of the dynamic position law (19)/(41) (Table III a_0)
        "a1",  # proportional gain ((19)/(41) a_1; kinematic (31)/(45) a)
        "a2",  # derivative gain of the dynamic law (a_2)
        "hard",  # 1.0: the row tracks its external reference directly (x^p = x^d)
    )
)
"""Law parameters per row (:class:`ManifoldController`'s impedance and gains)."""

REFERENCE_STATE = np.dtype(
    _rows(
        "x_p",  # x^p: the reference the position law tracks (η^p, ξ^p, φ_pd or y_r^p)
        "v_p",  # ẋ^p
        "x_d",  # x^d: the external reference (η^d, Δσ(t), σ_r)
        "v_d",  # ẋ^d
        "a_d",  # ẍ^d
        "z",  # ∫e of the dynamic position law [m s]
    )
)
"""The reference state for the *next* sample (:class:`ReferenceState` views it as (6, 6))."""

ENDS = np.dtype(
    [
        ("mode", _F8),  # END_* code
        ("rate", _F8),  # λ_e [1/s]: stop: approach the end at most at λ_e·(distance)
        ("a_max", _F8),  # a_e [m/s²]: stop: the largest deceleration of the reference
        ("v_max", _F8),  # v_e [m/s]: stop: the largest speed back into the domain
        ("k", _F8),  # spring: end stiffness [N/m]
        ("d", _F8),  # spring: end damping [N s/m]
        ("lo", _F8, (2,)),  # distances of the TCP to the lower ends/edges [m] (< 0 beyond)
        ("hi", _F8, (2,)),  # distances to the upper ends/edges [m]
        ("dmap", _F8, (4,)),  # (2, 2) row-major: η increments -> edge coordinates
        ("state", _F8),  # 0 inside, 1 the end law acts, 2 released
        ("hyst", _F8),  # release: re-capture when the TCP is this far inside again [m]
        ("pull_v", _F8),  # pull-in speed limit [m/s] (0: no pull-in)
        ("pull_rate", _F8),  # λ_p [1/s]
        ("pull_a", _F8),  # pull-in acceleration limit [m/s²]
        ("pull_on", _F8),  # 1.0 while a pull-in offset is non-zero
        ("off", _F8, (3,)),  # pull-in offset o = x^p − x^d of the translational rows [m]
        ("offd", _F8, (3,)),  # its rate ȯ [m/s]
        ("released", _F8),  # 1.0 while released (the ``mode`` telemetry)
    ]
)
"""Behaviour at the domain boundary and rate-limited pull-in (:func:`nb_ends_rows`)."""

END_NONE, END_STOP, END_RELEASE, END_SPRING = 0, 1, 2, 3
END_MODES = {"none": END_NONE, "stop": END_STOP, "release": END_RELEASE, "spring": END_SPRING}
FF_REFERENCE, FF_MEASURED, FF_NONE = 0, 1, 2


@functools.cache
def law_telemetry_dtype(n: int) -> np.dtype:
    """The signals of one law sample (the values :meth:`telemetry` reports), n joints."""
    return np.dtype(
        [
            *_rows(
                "x_p",  # reference positions used: [η^p, ξ^p, φ_pd or y_r^p]
                "v_p",  # reference velocities used
                "a_p",  # reference accelerations used
                "x_d",  # external references used: [η^d, ξ^d, σ_r]
                "v_d",
                "force",  # projected operator wrench: [τ_∥, τ_⊥ (τ_⋔), μ^d or τ_r] (22)
                "v",  # the new input v of the linearized system
                "e",  # position errors e^p (rotational: φ_ed − φ_pd or wrapped Euler)
            ),
            ("phi_ed", _F8, (3,)),  # φ_ed = ZYX(R_dᵀ R_e) (Euler mode: wrap(φ_e − σ_r))
            ("phi_ep", _F8, (3,)),  # φ_ep = ZYX(R_pᵀ R_e) (kinematic geometric law)
            ("omega_d", _F8, (3,)),  # ω_d [rad/s]
            ("cmd", _F8, (n,)),  # the command τ_d [N m] or q̇_ref [rad/s]
        ]
    )


ORIENTATION_REFERENCE = np.dtype(
    [
        ("sigma_r", _F8, (3,)),  # σ_r: ZYX angles of R_d = R(σ_r) [rad]
        ("S_r", _F8, (3, 3)),  # S_r = ∂σ_r/∂η (columns ≥ k zero): σ̇_r = S_r η̇, ω_d = T(σ_r) σ̇_r
        ("c_r", _F8, (3,)),  # c_r: σ̈_r = S_r η̈ + c_r [rad/s²] (the dynamic law's ω̇_d)
    ]
)
"""The orientation reference of one sample (:class:`vfix.control.references.OrientationReference`
fills it; the orientation laws (26)/(32) and the Euler rows read it)."""


@functools.cache
def law_dtype(n: int) -> np.dtype:
    """One law's parameters, reference state, telemetry, boundary law, sample time, kind and
    null-space behaviour (``ns``, :func:`vfix.control.redundancy.null_space_dtype`; read for
    n > 6 only)."""
    return np.dtype(
        [
            ("P", LAW_PARAMS),
            ("S", REFERENCE_STATE),
            ("tel", law_telemetry_dtype(n)),
            ("end", ENDS),
            ("dt", _F8),  # sample time T_s [s]
            ("dynamic", _F8),  # 1.0: dynamic law, τ_d of (17)/(39); 0.0: kinematic, q̇_ref (29)/(43)
            ("analytic", _F8),  # 1.0: Euler rows of (19)/(31) with J_a (50); 0.0: (26)/(32)
            ("ns", null_space_dtype(n)),  # null-space behaviour, n > 6 (vfix.control.redundancy)
            # n > 6 torque laws: K_n (q_r − q_rest) [N m], the null-space admittance's posture
            # reference (vfix.control.redundancy.nb_null_admittance; state, zero at reset)
            ("tau_adm", _F8, (n,)),
        ]
    )


@functools.cache
def friction_dtype(n: int) -> np.dtype:
    """Friction compensation of the dynamic laws (:func:`nb_torque_stage`): parameters, state."""
    vec = (n,)
    return np.dtype(
        [
            ("alpha", _F8),  # observer step 1 − exp(−K_O dt) (0: no observer)
            ("mode", _F8),  # feedforward: FF_REFERENCE, FF_MEASURED or FF_NONE
            ("inv_vs_model", _F8),  # 1 / v_s of the model's friction inside n (0: none)
            ("inv_vs_ff", _F8),  # 1 / v_s of the reference feedforward
            ("primed", _F8),  # 1.0 once the observer has a previous sample
            ("alpha_c", _F8),  # Coulomb-level adaptation step 1 − exp(−K_C dt) (0: none)
            ("visc", _F8, vec),  # model viscous coefficients [N m s/rad]
            ("coul", _F8, vec),  # model Coulomb torques [N m]
            ("tau_max", _F8, vec),  # drive torque limits [N m] (inf: none)
            ("limit", _F8, vec),  # bound on |d̂| [N m]
            ("dq_prev", _F8, vec),  # q̇ of the previous sample
            ("n_prev", _F8, vec),  # n_rb of the previous sample
            ("u_prev", _F8, vec),  # sat(τ_d) + J_gᵀ f_op − τ_ff of the previous sample
            ("D_prev", _F8, (n, n)),  # D of the previous sample
            ("dhat", _F8, vec),  # disturbance estimate d̂ [N m]
            ("ff", _F8, vec),  # friction feedforward τ_ff [N m]
            ("qdr", _F8, vec),  # reference joint velocity q̇_r [rad/s]
            ("chat", _F8, vec),  # adapted Coulomb level offset ĉ [N m] (τ_c + ĉ >= 0)
            ("s_prev", _F8, vec),  # regressor s = tanh(q̇_r / v_s) of the previous sample
        ]
    )


@functools.cache
def manifold_workspace_dtype(n: int, coords: np.dtype) -> np.dtype:
    """The whole workspace of a manifold controller with n joints.

    Args:
        n: number of joints (columns of J).
        coords: the coordinates' sample record for n joints (``path_sample_dtype(n)`` or
            ``surface_sample_dtype(n)`` of the geometry kernels; all fields float64).
    """
    return np.dtype(
        [
            ("law", law_dtype(n)),
            ("ori", ORIENTATION_REFERENCE),  # σ_r, S_r, c_r of the sample
            ("fc", friction_dtype(n)),
            ("J_a", _F8, (ROWS, n)),  # J_a = blockdiag(I, T⁻¹) J_g (50), analytic laws
            ("Jdot_a_qdot", _F8, (ROWS,)),  # J̇_a q̇
            ("y_dot_a", _F8, (ROWS,)),  # J_a q̇
            ("robot", robot_state_dtype(n)),  # the robot pass (p, R, J_g, D, n, ...)
            ("coords", coords),  # the manifold coordinates of the sample, by field name
            ("wrench", _F8, (6,)),  # the wrench [f; m] (world, about the TCP) last used
            ("sensor_pose", _F8, (12,)),  # sensor in TCP coordinates: R_ts (9, row-major), p_ts
            ("zero", _F8),  # constant 0.0 (telemetry gather)
            ("one", _F8),  # constant 1.0 (telemetry gather)
        ]
    )


def new_workspace(dtype: np.dtype) -> tuple[np.ndarray, np.ndarray]:
    """A zeroed workspace of ``dtype`` (shape (1,), the kernels' argument) and its flat float64
    view (the same memory; the telemetry gather indexes it)."""
    ws = np.zeros(1, dtype=dtype)
    ws["one"] = 1.0
    return ws, ws.view(np.float64)


def field_offset(dtype: np.dtype, *path: str) -> int:
    """The float64 index of the (nested) field ``path`` in the flat view of ``dtype``."""
    off = 0
    dt = dtype
    for name in path:
        sub, o = dt.fields[name][:2]
        off += o
        dt = sub
    return off // 8


class LawStatus(enum.IntEnum):
    """Result of one law sample (:func:`vfix.control.law_kernels.nb_law_step`)."""

    OK = 0
    JHAT_SINGULAR = 1  # Ĵ = L J singular: robot singularity or outside the neighbourhood (6)
    E_SINGULAR = 2  # E (manifold coordinate map) singular
    RELATIVE_EULER_SINGULAR = 3  # T(φ_ed) singular: relative rotation at ZYX θ = ±π/2
    BAD_WRENCH = 4  # the wrench is not finite
    NONFINITE_COMMAND = 5  # the command came out non-finite (a numerical failure)


class SampleFlag(enum.IntFlag):
    """Flags a whole-sample kernel (``sample_kernels.nb_sample``) adds to the :class:`LawStatus`.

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


class RecordViews(dict):  # type: ignore[type-arg]
    """The fields of one record as numpy views by name, fast to index from Python.

    ``numpy.void`` field access builds a new array on every lookup (microseconds); these views
    are built once. Sub-array fields are views of their shape, scalar fields 0-d views, nested
    records nested :class:`RecordViews`. Assigning a field (``views["mode"] = 3.0``) writes into
    the record.

    Args:
        flat: the float64 memory the record lives in (a workspace's flat view, or a copy).
        dtype: the record's dtype (all fields float64).
        offset: the record's float64 index in ``flat``.
    """

    def __init__(self, flat: np.ndarray, dtype: np.dtype, offset: int = 0) -> None:
        super().__init__()
        for name, start, stop, shape, sub in _field_layout(dtype):
            if sub is not None:
                view: object = RecordViews(flat, sub, offset + start)
            elif len(shape) == 1:
                view = flat[offset + start : offset + stop]
            else:
                view = flat[offset + start : offset + stop].reshape(shape)
            dict.__setitem__(self, name, view)

    def __setitem__(self, name: str, value: object) -> None:
        self[name][...] = value


_LAYOUTS: dict[int, tuple[np.dtype, tuple]] = {}  # id(dtype) -> (dtype, layout)


def _field_layout(
    dtype: np.dtype,
) -> tuple[tuple[str, int, int, tuple[int, ...], np.dtype | None], ...]:
    """(name, start, stop, shape, nested dtype or None) of each field, in float64 units.

    Cached by the dtype object's identity (hashing a structured dtype walks its fields)."""
    hit = _LAYOUTS.get(id(dtype))
    if hit is not None and hit[0] is dtype:
        return hit[1]
    out = []
    for name in dtype.names or ():
        sub, o = dtype.fields[name][:2]
        start = o // 8
        nested = sub if sub.names is not None else None
        out.append((name, start, start + sub.itemsize // 8, sub.shape, nested))
    layout = tuple(out)
    _LAYOUTS[id(dtype)] = (dtype, layout)
    return layout


def record_view(dtype: np.dtype, parts: tuple[tuple[str, str, int, int | None], ...]) -> np.dtype:
    """A dtype over the memory of a record of ``dtype`` that names parts of its 1-D fields.

    Per ``(name, field, lo, hi)`` the field ``name`` of the view is entries ``lo:hi`` of
    ``field`` (hi None: to the field's end); the parts may overlap. The telemetry keys of a law
    (``eta_ref`` = rows 0..k−1 of ``x_p``, ``phi_pd`` = rows 3..5, …) as a dtype of its
    telemetry record: the names users see come from this dtype.
    """
    names: list[str] = []
    formats: list[tuple[type, tuple[int, ...]]] = []
    offsets: list[int] = []
    for name, field, lo, hi in parts:
        sub, off = dtype.fields[field][:2]
        stop = sub.shape[0] if hi is None else hi
        names.append(name)
        formats.append((_F8, (stop - lo,)))
        offsets.append(off + 8 * lo)
    return np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": dtype.itemsize}
    )


#: The telemetry keys every law shares (:func:`record_view` rows): the orientation rows 3..5
#: (μ^d, φ_pd, φ̇_pd, φ_ed, φ_ep, ω_d) and the input v of the linearized system.
SHARED_TELEMETRY_KEYS = (
    ("mu", "force", 3, 6),
    ("phi_pd", "x_p", 3, 6),
    ("phi_pd_dot", "v_p", 3, 6),
    ("phi_ed", "phi_ed", 0, None),
    ("phi_ep", "phi_ep", 0, None),
    ("omega_d", "omega_d", 0, None),
    ("v", "v", 0, None),
)


def field_slices(dtype: np.dtype) -> tuple[tuple[str, slice], ...]:
    """``(name, slice)`` per field of ``dtype`` (float64 fields, e.g. a :func:`record_view`):
    the field's entries as a slice of the record's flat float64 memory."""
    return tuple(
        (name, slice(start, stop)) for name, start, stop, _shape, _sub in _field_layout(dtype)
    )
