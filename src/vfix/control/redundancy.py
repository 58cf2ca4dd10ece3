"""Redundancy resolution for arms with n > 6 joints: the null-space behaviour of the laws.

The manifold laws design the task-space input v of the six task rows (η, ξ, orientation) and
end in a feedback transformation through Ĵ (6, n): for n = 6 the square solves of (17)/(39)
and (29)/(43). For n > 6 the same task equations Ĵ x = a have an (n − 6)-dimensional family of
solutions, and this module picks one, with one algorithm (:func:`nb_resolve`)::

    x = x0 + W⁻¹ Ĵᵀ (Ĵ W⁻¹ Ĵᵀ)⁻¹ (a − Ĵ x0)

which is the solution of Ĵ x = a closest to the secondary-task value x0 in the metric W
(min ½ (x − x0)ᵀ W (x − x0) s.t. Ĵ x = a). It is computed by the null-space method
(:func:`nb_resolve_metric`): an LU factorization with partial pivoting of Ĵᵀ gives a solution
x_s of Ĵ x = a and a basis Z (n, n − 6) of Ĵ's null space, then x = x_s + Z t with
(Zᵀ W Z) t = Zᵀ (W x0 − W x_s): for n = 7 one extra column over the square solve of n = 6 and
a scalar t, no factorization of W (so W = D needs no solve for x0 = D⁻¹ τ0: W x0 = τ0).
The factorization of Ĵ (:func:`nb_task_factor`) is made once per sample in the law's
null-space record (:func:`nb_task_factor_of`) and shared by the sample's resolutions
(:func:`nb_resolve_factored`): the command's, the friction stage's q̇_r, the self-motion
admittance's.

* Torque laws (17)/(39): x = q̈, a = v − J̇̂ q̇, W = D(q), x0 = D⁻¹ τ0. Then
  D q̈ = Ĵᵀ Λ a + N̄ᵀ τ0 with Λ = (Ĵ D⁻¹ Ĵᵀ)⁻¹ and the dynamically consistent null-space
  projector N̄ᵀ = I − Ĵᵀ Λ Ĵ D⁻¹ (Khatib 1987); Ĵ D⁻¹ N̄ᵀ = 0, so the posture torque τ0
  produces no task acceleration and the task-space error dynamics are exactly the designed
  ones.
* Velocity laws (29)/(43): x = q̇_ref, a = v, W = B_n (the damping; W = I for a scalar one),
  x0 = q̇0: q̇_ref = Ĵ⁺ v + (I − Ĵ⁺ Ĵ) q̇0, the projected secondary task (Ĵ N = 0).

τ0 is a joint-space posture impedance K (q_r − q) − B q̇ plus a joint-limit spring
(:func:`nb_posture_torque`); q̇0 = B⁻¹ (K (q_r − q) + limit term) is the massless limit of the
same spring-damper (:func:`nb_posture_velocity`, scaled down as a whole where a joint's entry
would exceed ``NullSpace.velocity_limit``), so one :class:`NullSpace` parametrizes both law
kinds in physical units. docs/redundancy.md gives the stability argument and tuning.

The parameters live in one compiled record per law (:func:`null_space_dtype`, filled by
:func:`null_space_record`); for n = 6 the laws do not read it (their square path is unchanged).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from vfix.errors import ConfigurationError

__all__ = [
    "TASK_DOF",
    "NullSpace",
    "nb_posture_torque",
    "nb_posture_velocity",
    "nb_resolve",
    "nb_resolve_factored",
    "nb_resolve_metric",
    "nb_resolve_velocity",
    "nb_task_factor",
    "nb_task_factor_of",
    "null_space_dtype",
    "null_space_record",
]

TASK_DOF = 6  # task coordinates of the TCP: position (3) and orientation (3)
_F8 = np.float64

# Defaults for a Franka-class arm (docs/redundancy.md, "Tuning"): the self-motion of a 7-joint
# arm of that class (the elbow swinging about the shoulder-wrist line) has an inertia of about
# 0.5-0.7 kg m² about its joint axes; K_n = 15 N m/rad lets the elbow yield by about 4° under a
# 1 N m disturbance of the null space and return, B_n = 6 N m s/rad ≈ 2 √(K_n · 0.6 kg m²) is
# near critical damping for it, and the velocity laws' time constant B_n/K_n = 0.4 s.
DEFAULT_STIFFNESS = 15.0  # K_n [N m/rad]
DEFAULT_DAMPING = 6.0  # B_n [N m s/rad]
DEFAULT_LIMIT_MARGIN = 0.17  # [rad] ≈ 10°
DEFAULT_LIMIT_STIFFNESS = 50.0  # [N m/rad]: 8.5 N m at the limit with the default margin
# The velocity laws' q̇0 limit: the default posture error of 0.3 rad commands K_n/B_n · 0.3 =
# 0.75 rad/s and the joint-limit spring at the limit k_lim · margin / B_n ≈ 1.4 rad/s; 1 rad/s
# (≈ 40 % of a Franka-class arm's joint speed limits, 2.2-2.6 rad/s) caps a far-off rest
# posture (1 rad away: 2.5 rad/s) without slowing the default behaviour near the rest posture.
DEFAULT_VELOCITY_LIMIT = 1.0  # [rad/s] per joint


def _gain(value: Any, name: str, positive: bool) -> float | np.ndarray:
    """A scalar or 1-D gain, finite and >= 0 (> 0 if ``positive``); named in the message."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(
            f"NullSpace.{name} must be a number or a vector of numbers (one per joint), "
            f"got {value!r}",
            name=name,
            value=value,
        ) from exc
    if arr.ndim > 1 or (arr.ndim == 1 and arr.size == 0):
        raise ConfigurationError(
            f"NullSpace.{name} must be a scalar or a vector (n,), got shape {arr.shape}",
            name=name,
            value=value,
        )
    bad = ~np.isfinite(arr) | ((arr <= 0.0) if positive else (arr < 0.0))
    if np.any(bad):
        need = "> 0" if positive else ">= 0"
        raise ConfigurationError(
            f"NullSpace.{name} must be finite and {need}, got {value!r}",
            name=name,
            value=value,
        )
    if arr.ndim == 0:
        return float(arr)
    arr = arr.copy()
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True)
class NullSpace:
    """The null-space behaviour of a redundant arm (n > 6) under a manifold law.

    A joint-space spring-damper toward a rest posture and a joint-limit spring, acting only in
    the null space of the task Jacobian Ĵ (docs/redundancy.md): the torque laws (17)/(39) apply
    τ0 = K_n (q_r − q) − B_n q̇ + τ_lim through the dynamically consistent projector N̄ᵀ, the
    velocity laws (29)/(43) command q̇0 = B_n⁻¹ (K_n (q_r − q) + τ_lim) projected by
    I − Ĵ⁺Ĵ (weighted by B_n for per-joint dampings; :func:`nb_resolve`).

    Attributes:
        rest_posture: q_r (n,) [rad] the posture the null space returns to; None: the
            configuration at the controller's reset.
        stiffness: K_n [N m/rad], scalar or (n,), >= 0.
        damping: B_n [N m s/rad], scalar or (n,), > 0 (the velocity laws divide by it).
        limit_margin: [rad] >= 0, the joint-limit spring acts within this distance of a limit
            (0: no joint-limit avoidance).
        limit_stiffness: [N m/rad] >= 0, its stiffness: τ_lim,i = k_lim (q_lo,i + m − q_i) below
            q_lo,i + m, −k_lim (q_i − q_hi,i + m) above q_hi,i − m, else 0.
        velocity_limit: [rad/s], scalar or (n,), finite and > 0: the velocity laws' posture
            velocity q̇0 is scaled down as a whole (its direction kept) so that
            |q̇0,i| <= velocity_limit_i, so a far-off rest posture or the joint-limit spring
            cannot command a fast self-motion (the torque laws' τ0 is not limited: its
            self-motion is damped by B_n).
    """

    rest_posture: np.ndarray | None = None
    stiffness: float | np.ndarray = DEFAULT_STIFFNESS
    damping: float | np.ndarray = DEFAULT_DAMPING
    limit_margin: float = DEFAULT_LIMIT_MARGIN
    limit_stiffness: float = DEFAULT_LIMIT_STIFFNESS
    velocity_limit: float | np.ndarray = DEFAULT_VELOCITY_LIMIT

    def __post_init__(self) -> None:
        if self.rest_posture is not None:
            try:
                q = np.asarray(self.rest_posture, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ConfigurationError(
                    f"NullSpace.rest_posture must be a vector of joint angles [rad] or None, "
                    f"got {self.rest_posture!r}",
                    name="rest_posture",
                    value=self.rest_posture,
                ) from exc
            if q.ndim != 1 or q.size == 0 or not np.all(np.isfinite(q)):
                raise ConfigurationError(
                    f"NullSpace.rest_posture must be a finite vector (n,) [rad] or None (the "
                    f"posture at reset), got {self.rest_posture!r}",
                    name="rest_posture",
                    value=self.rest_posture,
                )
            q = q.copy()
            q.flags.writeable = False
            object.__setattr__(self, "rest_posture", q)
        object.__setattr__(self, "stiffness", _gain(self.stiffness, "stiffness", False))
        object.__setattr__(self, "damping", _gain(self.damping, "damping", True))
        object.__setattr__(
            self, "velocity_limit", _gain(self.velocity_limit, "velocity_limit", True)
        )
        for name in ("limit_margin", "limit_stiffness"):
            value = getattr(self, name)
            g = _gain(value, name, False)
            if not isinstance(g, float):
                raise ConfigurationError(
                    f"NullSpace.{name} must be a scalar, got {value!r}", name=name, value=value
                )
            object.__setattr__(self, name, g)


@functools.cache
def null_space_dtype(n: int) -> np.dtype:
    """The compiled record of a :class:`NullSpace` for n joints (all fields float64).

    * ``q_rest`` (n,) [rad], ``k`` (n,) K_n [N m/rad], ``b`` (n,) B_n [N m s/rad];
    * ``margin`` (n,) [rad], ``k_lim`` (n,) [N m/rad], ``q_lo``, ``q_hi`` (n,) [rad] the joint
      limits (±inf: none);
    * ``w_vel`` (n, n): diag(B_n), W of the velocity laws (the identity times B_n for a scalar
      damping, the weight that keeps the projected posture gradient a descent direction for
      per-joint dampings, docs/redundancy.md);
    * ``dq0_max`` (n,) [rad/s]: the limit of the velocity laws' q̇0 (``velocity_limit``);
    * ``active``: 1.0 for n > 6 (the laws resolve the redundancy), 0.0 for n = 6;
    * telemetry of the last sample: ``x0`` (n,) the secondary task before projection (τ0 [N m]
      or q̇0 [rad/s]), ``e_norm`` ‖q_r − q‖ [rad];
    * the factorization of the last Ĵ the laws resolved with (:func:`nb_task_factor_of`: one
      per sample for all the sample's resolutions): ``task_J`` (6, n) that Ĵ, ``task_lu``
      (n, 6) and ``task_perm`` (n,) its :func:`nb_task_factor`, ``task_z`` (n, max(n − 6, 1))
      the null-space basis, ``task_ok`` 1.0 if they belong to ``task_J``.
    """
    vec = (n,)
    return np.dtype(
        [
            ("q_rest", _F8, vec),
            ("k", _F8, vec),
            ("b", _F8, vec),
            ("margin", _F8, vec),
            ("k_lim", _F8, vec),
            ("q_lo", _F8, vec),
            ("q_hi", _F8, vec),
            ("w_vel", _F8, (n, n)),
            ("dq0_max", _F8, vec),
            ("active", _F8),
            ("x0", _F8, vec),
            ("e_norm", _F8),
            ("task_J", _F8, (TASK_DOF, n)),
            ("task_lu", _F8, (n, TASK_DOF)),
            ("task_perm", _F8, vec),
            ("task_z", _F8, (n, max(n - TASK_DOF, 1))),
            ("task_ok", _F8),
        ]
    )


def _per_joint(value: float | np.ndarray, name: str, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise ConfigurationError(
            f"NullSpace.{name} has {arr.size} entries, the robot has n = {n} joints: give a "
            f"scalar or one value per joint",
            name=name,
            value=value,
        )
    return arr


def null_space_record(
    null_space: NullSpace,
    n: int,
    q_min: np.ndarray,
    q_max: np.ndarray,
    q_reset: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Fill the compiled record (:func:`null_space_dtype`) of ``null_space`` for n joints.

    Args:
        null_space: the parameters.
        n: joint count (> 6: ``active`` = 1).
        q_min, q_max: the robot's joint limits (n,) [rad].
        q_reset: q at the controller's reset (n,) [rad], the rest posture if
            ``null_space.rest_posture`` is None.
        out: a (1,) array (or a view of a record field) of :func:`null_space_dtype` (n) to
            fill; None: a new one.

    Returns:
        ``out`` (or the new (1,) array).

    Raises:
        ConfigurationError: a gain or the rest posture does not have n entries, the rest
            posture lies outside the joint limits, or the margin does not fit a joint's range.
    """
    lo = np.asarray(q_min, dtype=np.float64).reshape(n)
    hi = np.asarray(q_max, dtype=np.float64).reshape(n)
    if null_space.rest_posture is None:
        q_rest = np.asarray(q_reset, dtype=np.float64).reshape(n)
    else:
        q_rest = null_space.rest_posture
        if q_rest.shape != (n,):
            raise ConfigurationError(
                f"NullSpace.rest_posture has {q_rest.size} entries, the robot has n = {n} "
                f"joints: give one angle [rad] per joint",
                name="rest_posture",
                value=q_rest,
            )
        outside = (q_rest < lo) | (q_rest > hi)
        if np.any(outside):
            j = int(np.argmax(outside))
            raise ConfigurationError(
                f"NullSpace.rest_posture[{j}] = {q_rest[j]:.4g} rad lies outside joint {j}'s "
                f"limits [{lo[j]:.4g}, {hi[j]:.4g}] rad: choose a rest posture inside the limits",
                name="rest_posture",
                value=q_rest,
            )
    margin = null_space.limit_margin
    span = hi - lo
    tight = np.isfinite(span) & (2.0 * margin >= span)
    if margin > 0.0 and np.any(tight):
        j = int(np.argmax(tight))
        raise ConfigurationError(
            f"NullSpace.limit_margin = {margin:.4g} rad is at least half of joint {j}'s range "
            f"{span[j]:.4g} rad: choose a margin below {0.5 * span[j]:.4g} rad",
            name="limit_margin",
            value=margin,
        )
    rec = np.zeros(1, dtype=null_space_dtype(n)) if out is None else out
    rec["q_rest"] = q_rest
    rec["k"] = _per_joint(null_space.stiffness, "stiffness", n)
    rec["b"] = _per_joint(null_space.damping, "damping", n)
    rec["margin"] = np.full(n, margin)
    rec["k_lim"] = np.full(n, null_space.limit_stiffness)
    rec["q_lo"] = lo
    rec["q_hi"] = hi
    rec["w_vel"] = np.diag(rec["b"][0])
    rec["dq0_max"] = _per_joint(null_space.velocity_limit, "velocity_limit", n)
    rec["active"] = 1.0 if n > TASK_DOF else 0.0
    rec["x0"] = 0.0
    rec["e_norm"] = 0.0
    rec["task_ok"] = 0.0  # no factorization yet
    return rec


@njit(cache=True, inline="always")
def _spring(ns: Any, q: np.ndarray, i: int) -> float:
    """K_n,i (q_r,i − q_i) plus the joint-limit spring of joint i [N m]."""
    qi = q[i]
    s = ns.k[i] * (ns.q_rest[i] - qi)
    m = ns.margin[i]
    if m > 0.0:
        lo = ns.q_lo[i] + m
        hi = ns.q_hi[i] - m
        if qi < lo:
            s += ns.k_lim[i] * (lo - qi)
        elif qi > hi:
            s -= ns.k_lim[i] * (qi - hi)
    return s


@njit(cache=True)
def nb_posture_torque(ns: Any, q: np.ndarray, dq: np.ndarray, tau0: np.ndarray) -> None:
    """Posture torque of the torque laws: τ0 = K_n (q_r − q) − B_n q̇ + τ_lim (n,) [N m].

    ``ns`` the null-space record (:func:`null_space_dtype`), q (n,) [rad], q̇ (n,) [rad/s];
    writes ``tau0`` (n,) and the telemetry ``ns.x0``, ``ns.e_norm``. τ_lim: see
    :class:`NullSpace`; it is the gradient of the potential ½ Σ k_lim (penetration of the
    margin)², so τ0 derives from V = ½ e_qᵀ K_n e_q + V_lim with the dissipation −B_n q̇.
    """
    e2 = 0.0
    for i in range(q.shape[0]):
        t = _spring(ns, q, i) - ns.b[i] * dq[i]
        tau0[i] = t
        ns.x0[i] = t
        d = ns.q_rest[i] - q[i]
        e2 += d * d
    ns.e_norm = math.sqrt(e2)


@njit(cache=True)
def nb_posture_velocity(ns: Any, q: np.ndarray, dq0: np.ndarray) -> None:
    """Posture velocity of the velocity laws: q̇0 = s B_n⁻¹ (K_n (q_r − q) + τ_lim) (n,) [rad/s].

    The massless limit of :func:`nb_posture_torque`'s spring-damper (B_n q̇ = K_n e_q + τ_lim):
    each joint's posture error decays at the rate K_n,i / B_n,i in the null space. The scale
    s = min(1, min_i q̇_max,i / |q̇0,i|) (``ns.dq0_max``, :attr:`NullSpace.velocity_limit`)
    keeps |q̇0,i| <= q̇_max,i; scaling the whole vector keeps its direction, the negative
    B_n-gradient of the posture energy, so the stability argument of docs/redundancy.md
    holds unchanged (s = 1 inside the limit: the same values as without it). Writes ``dq0``
    (n,) and the telemetry ``ns.x0`` (the limited q̇0), ``ns.e_norm``.
    """
    e2 = 0.0
    scale = 1.0
    for i in range(q.shape[0]):
        v = _spring(ns, q, i) / ns.b[i]
        dq0[i] = v
        lim = ns.dq0_max[i]
        if abs(v) * scale > lim:
            scale = lim / abs(v)
        d = ns.q_rest[i] - q[i]
        e2 += d * d
    for i in range(q.shape[0]):
        if scale < 1.0:
            dq0[i] *= scale
        ns.x0[i] = dq0[i]
    ns.e_norm = math.sqrt(e2)


@njit(cache=True, inline="always")
def _cholesky(A: np.ndarray, L: np.ndarray, rel_tol: float) -> bool:
    """A = L Lᵀ (lower L, A symmetric positive definite); False if a pivot is not above
    ``rel_tol`` times the largest diagonal entry of A, or not finite."""
    m = A.shape[0]
    scale = 0.0
    for i in range(m):
        scale = max(scale, A[i, i])
    if not (scale > 0.0 and math.isfinite(scale)):
        return False
    tol = rel_tol * scale
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > tol:
            return False
        d = math.sqrt(s)
        L[j, j] = d
        inv = 1.0 / d
        for i in range(j + 1, m):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t * inv
    return True


@njit(cache=True)
def nb_task_factor(J_hat: np.ndarray, lu: np.ndarray, perm: np.ndarray, z: np.ndarray) -> bool:
    """The part of the null-space method (:func:`nb_resolve_metric`) that depends on Ĵ only.

    Ĵᵀ = Pᵀ L U by Gaussian elimination with partial (row) pivoting (L (n, m) unit lower
    triangular, U (m, m) upper, P the row permutation), and the basis Z (n, k), k = n − m, of
    Ĵ's null space whose columns in permuted rows are y₂ = e_f, y₁ = −L₁⁻ᵀ L₂ᵀ e_f (L₁ the
    first m rows of L; entries of L bounded by 1).

    Args:
        J_hat: Ĵ (m, n), m = 6 <= n.
        lu: (n, m) receives P Ĵᵀ factored: U in its upper triangle (rows < m), the
            multipliers of L below the diagonal.
        perm: (n,) receives P as row indices (floats): row r of ``lu`` is row perm[r] of Ĵᵀ.
        z: (n, >= k) receives Z in its first k columns (original row order).

    Returns:
        False (outputs unspecified) if Ĵ is rank deficient: a pivot not above 1e-13 of Ĵ's
        largest |entry| (the criterion of the square solve
        :func:`vfix.geometry.primitives.nb_solve` of n = 6), or an entry is not finite.
    """
    m = TASK_DOF  # a compile-time constant: the loops over the task rows unroll
    n = J_hat.shape[1]
    k = n - m
    if J_hat.shape[0] != m or k < 0:
        return False
    scale = 0.0
    for j in range(n):
        perm[j] = j
        for i in range(m):
            v = J_hat[i, j]
            lu[j, i] = v
            scale = max(scale, abs(v))
    if not (scale > 0.0 and math.isfinite(scale)):
        return False
    tol = 1e-13 * scale
    for c in range(m):
        piv = c
        best = abs(lu[c, c])
        for r in range(c + 1, n):
            v = abs(lu[r, c])
            if v > best:
                best = v
                piv = r
        if not best > tol:
            return False
        if piv != c:
            for j in range(m):
                v = lu[c, j]
                lu[c, j] = lu[piv, j]
                lu[piv, j] = v
            v = perm[c]
            perm[c] = perm[piv]
            perm[piv] = v
        inv = 1.0 / lu[c, c]
        for r in range(c + 1, n):
            f = lu[r, c] * inv
            lu[r, c] = f
            if f != 0.0:
                for j in range(c + 1, m):
                    lu[r, j] -= f * lu[c, j]
    # column f of Z in permuted rows y: y₂ = e_f, then L₁ᵀ y₁ = −L₂ᵀ e_f (back substitution);
    # scattered to the original rows by P
    y = np.empty(n)
    for f in range(k):
        for r in range(m, n):
            y[r] = 1.0 if r - m == f else 0.0
        for i in range(m - 1, -1, -1):
            v = -lu[m + f, i]
            for j in range(i + 1, m):
                v -= lu[j, i] * y[j]
            y[i] = v
        for r in range(n):
            z[int(perm[r]), f] = y[r]
    return True


@njit(cache=True)
def nb_task_factor_of(ns: Any, J_hat: np.ndarray) -> bool:
    """:func:`nb_task_factor` of Ĵ (6, n) in the null-space record ``ns`` (its ``task_*``
    fields, :func:`null_space_dtype`), computed only if ``ns`` does not hold Ĵ's already: the
    resolutions of one sample (the command's, the friction stage's q̇_r and the self-motion
    admittance's) share one factorization. The record remembers the Ĵ it factored, entry by
    entry, so a factorization is never used for another Ĵ. False if Ĵ is rank deficient."""
    n = J_hat.shape[1]
    TJ = ns.task_J
    same = ns.task_ok == 1.0
    if same:
        for i in range(TASK_DOF):
            for j in range(n):
                if TJ[i, j] != J_hat[i, j]:
                    same = False
    if same:
        return True
    ns.task_ok = 0.0
    if not nb_task_factor(J_hat, ns.task_lu[:], ns.task_perm[:], ns.task_z[:]):
        return False
    for i in range(TASK_DOF):
        for j in range(n):
            TJ[i, j] = J_hat[i, j]
    ns.task_ok = 1.0
    return True


@njit(cache=True)
def nb_resolve_factored(
    lu: np.ndarray,
    perm: np.ndarray,
    z: np.ndarray,
    W: np.ndarray,
    a: np.ndarray,
    g: np.ndarray,
    x_out: np.ndarray,
    wx_out: np.ndarray,
) -> bool:
    """:func:`nb_resolve_metric` on Ĵ's factorization (``lu``, ``perm``, ``z`` of
    :func:`nb_task_factor`): the solution x_s of Ĵ x = a with y₂ = 0, i.e. Uᵀ w = a and
    L₁ᵀ y₁ = w, then x = x_s + Z t with (Zᵀ W Z) t = Zᵀ (g − W x_s) (Cholesky, k × k).

    Args:
        lu, perm, z: the factorization of Ĵ (6, n).
        W: (n, n) symmetric, positive definite on Ĵ's null space.
        a: (6,) the task values.
        g: (n,) W x0.
        x_out: (n,) receives x; wx_out: (n,) receives W x.

    Returns:
        False (outputs unspecified) if Zᵀ W Z is not positive definite (a Cholesky pivot not
        above 1e-15 of its largest diagonal entry) or an entry is not finite; else True.
    """
    m = TASK_DOF
    n = lu.shape[0]
    k = n - m
    c1 = k + 1  # columns of the solution block: x_s and the k null-space vectors
    # One scratch allocation S (n, ·), its blocks of columns (read by index: views of a
    # buffer cost as much as allocations here): X = [x_s Z] (n, k + 1), WX = W X, y (n) x_s in
    # permuted rows; H = Zᵀ W Z (k, k) and its Cholesky factor; t (k)
    oX = 0
    oWX = oX + c1
    oy = oWX + c1
    oH = oy + 1
    oL = oH + k
    ot = oL + k
    S = np.empty((n, ot + 1))
    # Uᵀ w = a (forward substitution, w in y₁'s rows), then L₁ᵀ y₁ = w (y₂ = 0)
    for i in range(m):
        v = a[i]
        for j in range(i):
            v -= lu[j, i] * S[j, oy]
        S[i, oy] = v / lu[i, i]
    for r in range(m, n):
        S[r, oy] = 0.0
    for i in range(m - 1, -1, -1):
        v = S[i, oy]
        for j in range(i + 1, m):
            v -= lu[j, i] * S[j, oy]
        S[i, oy] = v
    for r in range(n):
        pr = int(perm[r])
        S[pr, oX] = S[r, oy]
        for f in range(k):
            S[pr, oX + 1 + f] = z[pr, f]
    # W [x_s Z] in full also for a diagonal W (the velocity laws' B_n: its zeros add nothing);
    # a flag for the diagonal case would compile this kernel twice, once per literal value
    for i in range(n):
        for col in range(c1):
            S[i, oWX + col] = 0.0
        for j in range(n):
            f = W[i, j]
            for col in range(c1):
                S[i, oWX + col] += f * S[j, oX + col]
    if k > 0:
        # (Zᵀ W Z) t = Zᵀ (g − W x_s); H in S[:k, oH:oH + k], its factor in S[:k, oL:oL + k]
        for p in range(k):
            v = 0.0
            for i in range(n):
                v += S[i, oX + 1 + p] * (g[i] - S[i, oWX])
            S[p, ot] = v
            for q in range(p + 1):
                v = 0.0
                for i in range(n):
                    v += S[i, oX + 1 + p] * S[i, oWX + 1 + q]
                S[p, oH + q] = v
                S[q, oH + p] = v
        if not _cholesky(S[:k, oH : oH + k], S[:k, oL : oL + k], 1e-15):
            return False
        for i in range(k):
            v = S[i, ot]
            for j in range(i):
                v -= S[i, oL + j] * S[j, ot]
            S[i, ot] = v / S[i, oL + i]
        for i in range(k - 1, -1, -1):
            v = S[i, ot]
            for j in range(i + 1, k):
                v -= S[j, oL + i] * S[j, ot]
            S[i, ot] = v / S[i, oL + i]
    for i in range(n):
        v = S[i, oX]
        u = S[i, oWX]
        for p in range(k):
            tp = S[p, ot]
            v += S[i, oX + 1 + p] * tp
            u += S[i, oWX + 1 + p] * tp
        if not (math.isfinite(v) and math.isfinite(u)):
            return False
        x_out[i] = v
        wx_out[i] = u
    return True


@njit(cache=True)
def nb_resolve_metric(
    J_hat: np.ndarray,
    W: np.ndarray,
    a: np.ndarray,
    g: np.ndarray,
    x_out: np.ndarray,
    wx_out: np.ndarray,
) -> bool:
    """The redundancy resolution with the secondary task given as g = W x0: x = argmin
    ½ xᵀ W x − gᵀ x s.t. Ĵ x = a, i.e. x = x0 + W⁻¹ Ĵᵀ (Ĵ W⁻¹ Ĵᵀ)⁻¹ (a − Ĵ x0) (module
    docstring), and W x.

    The null-space method: Ĵᵀ = Pᵀ L U by Gaussian elimination with partial (row) pivoting
    and the null-space basis Z (n, k), k = n − m (:func:`nb_task_factor`), then the solution
    x_s of the task with y₂ = 0 and x = x_s + Z t with (Zᵀ W Z) t = Zᵀ (g − W x_s)
    (:func:`nb_resolve_factored`). With W = D, g = τ0 this is the dynamically consistent
    resolution of the torque laws (17)/(39) without a solve for D⁻¹ τ0, and W x = D q̈ their
    command term. The laws factor Ĵ once per sample in their null-space record
    (:func:`nb_task_factor_of`) and call :func:`nb_resolve_factored` directly.

    Args:
        J_hat: Ĵ (m, n), m <= n (the laws: m = 6).
        W: (n, n) symmetric, positive definite on Ĵ's null space.
        a: (m,) the task values.
        g: (n,) W x0, the secondary task in the metric's units (τ0 [N m] for W = D).
        x_out: (n,) receives x.
        wx_out: (n,) receives W x.

    Returns:
        False (outputs unspecified) if Ĵ is rank deficient (:func:`nb_task_factor`), or
        Zᵀ W Z is not positive definite, or an entry is not finite
        (:func:`nb_resolve_factored`); else True.
    """
    n = J_hat.shape[1]
    lu = np.empty((n, TASK_DOF))
    perm = np.empty(n)
    z = np.empty((n, max(n - TASK_DOF, 1)))
    if not nb_task_factor(J_hat, lu, perm, z):
        return False
    return nb_resolve_factored(lu, perm, z, W, a, g, x_out, wx_out)


@njit(cache=True)
def nb_resolve(
    J_hat: np.ndarray, W: np.ndarray, a: np.ndarray, x0: np.ndarray, x_out: np.ndarray
) -> bool:
    """The redundancy resolution: x = x0 + W⁻¹ Ĵᵀ (Ĵ W⁻¹ Ĵᵀ)⁻¹ (a − Ĵ x0).

    The solution of Ĵ x = a nearest to x0 in the metric W; with W = D and x0 = D⁻¹ τ0 the
    dynamically consistent resolution of the torque laws (17)/(39), with W = I and x0 = q̇0 the
    projected secondary task of the velocity laws (29)/(43) with W = B_n (module docstring).
    :func:`nb_resolve_metric` with g = W x0 (W read in full).

    Args:
        J_hat: Ĵ (6, n), full row rank.
        W: (n, n) symmetric positive definite (on Ĵ's null space suffices).
        a: (6,) the task values.
        x0: (n,) the secondary task.
        x_out: (n,) receives x (may be ``x0``).

    Returns:
        False (``x_out`` unspecified) if Ĵ loses rank or W is not positive definite on its
        null space (:func:`nb_resolve_metric`); else True.
    """
    n = W.shape[0]
    g = np.empty(n)
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += W[i, j] * x0[j]
        g[i] = s
    return nb_resolve_metric(J_hat, W, a, g, x_out, np.empty(n))


@njit(cache=True)
def nb_resolve_velocity(
    ns: Any, J_hat: np.ndarray, a: np.ndarray, dq0: np.ndarray, out: np.ndarray
) -> bool:
    """The velocity laws' resolution (29)/(43) for n > 6: q̇ = argmin ½ (q̇ − q̇0)ᵀ B_n
    (q̇ − q̇0) s.t. Ĵ q̇ = a, by :func:`nb_resolve_metric` with W = ``ns.w_vel`` = diag(B_n)
    and g = B_n q̇0. ``ns`` the null-space record, Ĵ (6, n), ``a`` (6,)
    [m/s, rad/s], ``dq0`` (n,) [rad/s] (zeros: the B_n-weighted least-norm solution);
    writes ``out`` (n,) [rad/s]. False where :func:`nb_resolve_metric` is. Ĵ is factored
    once per Ĵ in ``ns`` (:func:`nb_task_factor_of`)."""
    n = dq0.shape[0]
    g = np.empty(n)
    b = ns.b
    for i in range(n):
        g[i] = b[i] * dq0[i]
    if not nb_task_factor_of(ns, J_hat):
        return False
    W = ns.w_vel.reshape((n, n))
    return nb_resolve_factored(
        ns.task_lu[:], ns.task_perm[:], ns.task_z[:], W, a, g, out, np.empty(n)
    )


def robot_null_space_record(
    null_space: NullSpace | None,
    robot: Any,
    q_reset: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`null_space_record` of ``null_space`` (None: ``NullSpace()``) for ``robot``: its
    ``nq`` joints and joint limits ``q_min``/``q_max`` [rad] (a robot model without them:
    none, ±inf). ``q_reset`` (n,) [rad] is the rest posture if ``null_space.rest_posture`` is
    None; ``out`` as for :func:`null_space_record`."""
    n = int(robot.nq)
    lo = getattr(robot, "q_min", None)
    hi = getattr(robot, "q_max", None)
    return null_space_record(
        NullSpace() if null_space is None else null_space,
        n,
        np.full(n, -np.inf) if lo is None else lo,
        np.full(n, np.inf) if hi is None else hi,
        q_reset,
        out,
    )


@njit(cache=True)
def nb_null_admittance(
    ns: Any,
    J_hat: np.ndarray,
    tau_ext: np.ndarray,
    width: np.ndarray,
    dt: float,
    tau_adm: np.ndarray,
) -> None:
    """Null-space admittance of the torque laws: the posture reference yields to the external
    joint torque the disturbance observer estimates (docs/redundancy.md, "Disturbances").

    The torque laws' observer compensates every unexplained joint torque, a push on the elbow
    included; so that the posture still yields, its reference q_r moves by the virtual dynamics
    B_n q̇_r + K_n (q_r − q_rest) = ê and the posture torque pulls towards q_r: τ_adm =
    K_n (q_r − q_rest) (n,) [N m] is added to τ0 (:func:`nb_posture_torque`). Per joint the
    exact discretization over ``dt`` [s]: τ_adm ← τ_adm + β ⊙ (ê − τ_adm),
    β_i = 1 − exp(−dt K_n,i / B_n,i).

    ê is the null-space part of ``tau_ext`` (n,) [N m] (the estimated external torque: the
    observer's disturbance estimate beyond the model's friction at q̇) that friction cannot
    explain: with y = (I − Ĵ⁺ Ĵ) τ_ext (its component in the self-motion directions, z zᵀ τ_ext
    for one null direction z) and ``width`` (n,) [N m] the bound on how far the plant's joint
    friction may differ from the model's (its Coulomb level where a joint may stick),
    h = Σ_i |y_i| w_i / ‖y‖ is the largest component along y that such friction produces, and
    ê = y (1 − h / ‖y‖)₊: stiction never moves the posture reference, so the posture returns
    to q_rest once the push is gone. ``ns`` the null-space record (K_n ``k``, B_n ``b``).
    ``tau_adm`` is the state, updated in place (zero on a joint with K_n,i = 0: without a
    posture spring there is no reference to move); a singular Ĵ leaves it unchanged.
    """
    n = tau_ext.shape[0]
    y = np.empty(n)
    # y = (I − Ĵ⁺ Ĵ) τ_ext: the resolution with W = I, a = 0, x0 = τ_ext (g = W x0 = τ_ext) on
    # the sample's factorization of Ĵ (nb_task_factor_of: the command's resolution made it)
    if not nb_task_factor_of(ns, J_hat):
        return
    lu, perm, z = ns.task_lu[:], ns.task_perm[:], ns.task_z[:]
    if not nb_resolve_factored(lu, perm, z, np.eye(n), np.zeros(TASK_DOF), tau_ext, y, np.empty(n)):
        return
    y2 = 0.0
    h = 0.0
    for i in range(n):
        y2 += y[i] * y[i]
        h += abs(y[i]) * width[i]
    norm = math.sqrt(y2)
    scale = 0.0
    if norm > 0.0:
        h /= norm
        if norm > h:
            scale = 1.0 - h / norm
    for i in range(n):
        k = ns.k[i]
        if k > 0.0:
            tau_adm[i] += (1.0 - math.exp(-dt * k / ns.b[i])) * (scale * y[i] - tau_adm[i])
