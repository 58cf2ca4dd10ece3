"""Redundancy resolution for arms with n > 6 joints: the null-space behaviour of the laws.

The manifold laws design the task-space input v of the six task rows (η, ξ, orientation) and
end in a feedback transformation through Ĵ (6, n): for n = 6 the square solves of (17)/(39)
and (29)/(43). For n > 6 the same task equations Ĵ x = a have an (n − 6)-dimensional family of
solutions, and this module picks one, with one algorithm (:func:`nb_resolve`)::

    x = x0 + W⁻¹ Ĵᵀ (Ĵ W⁻¹ Ĵᵀ)⁻¹ (a − Ĵ x0)

which is the solution of Ĵ x = a closest to the secondary-task value x0 in the metric W
(min ½ (x − x0)ᵀ W (x − x0) s.t. Ĵ x = a).

* Torque laws (17)/(39): x = q̈, a = v − J̇̂ q̇, W = D(q), x0 = D⁻¹ τ0. Then
  D q̈ = Ĵᵀ Λ a + N̄ᵀ τ0 with Λ = (Ĵ D⁻¹ Ĵᵀ)⁻¹ and the dynamically consistent null-space
  projector N̄ᵀ = I − Ĵᵀ Λ Ĵ D⁻¹ (Khatib 1987); Ĵ D⁻¹ N̄ᵀ = 0, so the posture torque τ0
  produces no task acceleration and the task-space error dynamics are exactly the designed
  ones.
* Velocity laws (29)/(43): x = q̇_ref, a = v, W = B_n (the damping; W = I for a scalar one),
  x0 = q̇0: q̇_ref = Ĵ⁺ v + (I − Ĵ⁺ Ĵ) q̇0, the projected secondary task (Ĵ N = 0).

τ0 is a joint-space posture impedance K (q_r − q) − B q̇ plus a joint-limit spring
(:func:`nb_posture_torque`); q̇0 = B⁻¹ (K (q_r − q) + limit term) is the massless limit of the
same spring-damper (:func:`nb_posture_velocity`), so one :class:`NullSpace` parametrizes both
law kinds in physical units. docs/redundancy.md gives the stability argument and tuning.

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
    """

    rest_posture: np.ndarray | None = None
    stiffness: float | np.ndarray = DEFAULT_STIFFNESS
    damping: float | np.ndarray = DEFAULT_DAMPING
    limit_margin: float = DEFAULT_LIMIT_MARGIN
    limit_stiffness: float = DEFAULT_LIMIT_STIFFNESS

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
    * ``active``: 1.0 for n > 6 (the laws resolve the redundancy), 0.0 for n = 6;
    * telemetry of the last sample: ``x0`` (n,) the secondary task before projection (τ0 [N m]
      or q̇0 [rad/s]), ``e_norm`` ‖q_r − q‖ [rad].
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
            ("active", _F8),
            ("x0", _F8, vec),
            ("e_norm", _F8),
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
    rec["active"] = 1.0 if n > TASK_DOF else 0.0
    rec["x0"] = 0.0
    rec["e_norm"] = 0.0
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
    """Posture velocity of the velocity laws: q̇0 = B_n⁻¹ (K_n (q_r − q) + τ_lim) (n,) [rad/s].

    The massless limit of :func:`nb_posture_torque`'s spring-damper (B_n q̇ = K_n e_q + τ_lim):
    each joint's posture error decays at the rate K_n,i / B_n,i in the null space. Writes
    ``dq0`` (n,) and the telemetry ``ns.x0``, ``ns.e_norm``.
    """
    e2 = 0.0
    for i in range(q.shape[0]):
        v = _spring(ns, q, i) / ns.b[i]
        dq0[i] = v
        ns.x0[i] = v
        d = ns.q_rest[i] - q[i]
        e2 += d * d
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
def nb_resolve(
    J_hat: np.ndarray, W: np.ndarray, a: np.ndarray, x0: np.ndarray, x_out: np.ndarray
) -> bool:
    """The redundancy resolution: x = x0 + W⁻¹ Ĵᵀ (Ĵ W⁻¹ Ĵᵀ)⁻¹ (a − Ĵ x0).

    The solution of Ĵ x = a nearest to x0 in the metric W; with W = D and x0 = D⁻¹ τ0 the
    dynamically consistent resolution of the torque laws (17)/(39), with W = I and x0 = q̇0 the
    projected secondary task of the velocity laws (29)/(43) with W = B_n (module docstring).

    Args:
        J_hat: Ĵ (6, n), full row rank.
        W: (n, n) symmetric positive definite.
        a: (6,) the task values.
        x0: (n,) the secondary task.
        x_out: (n,) receives x (may not be ``x0``).

    Returns:
        False (``x_out`` unspecified) if W is not positive definite or Ĵ W⁻¹ Ĵᵀ is singular
        (Ĵ loses rank: a Cholesky pivot of it below 1e-14 of its largest diagonal entry, i.e.
        σ_min/σ_max of Ĵ W^-1/2 below about 1e-7, where rounding in Ĵ W⁻¹ Ĵᵀ is of the order
        of its smallest eigenvalue); else True.
    """
    n = W.shape[0]
    m = J_hat.shape[0]
    # one scratch allocation (the factors read only what they wrote)
    buf = np.empty(n * n + n * m + n + m * m + m * m + 2 * m)
    L = buf[: n * n].reshape((n, n))
    o = n * n
    Z = buf[o : o + n * m].reshape((n, m))
    o += n * m
    u = buf[o : o + n]
    o += n
    M = buf[o : o + m * m].reshape((m, m))
    o += m * m
    Lm = buf[o : o + m * m].reshape((m, m))
    o += m * m
    res = buf[o : o + m]
    inv_m = buf[o + m : o + 2 * m]
    if not _cholesky(W, L, 1e-15):
        return False
    # W = L Lᵀ: Z = L⁻¹ Ĵᵀ (n, m) by forward substitution (all m columns at once), so that
    # Ĵ W⁻¹ Ĵᵀ = Zᵀ Z and W⁻¹ Ĵᵀ λ = L⁻ᵀ (Z λ): one back substitution for the result
    for i in range(n):
        inv = 1.0 / L[i, i]
        u[i] = inv  # 1/L_ii, reused by the back substitution
        for c in range(m):
            t = J_hat[c, i]
            for k in range(i):
                t -= L[i, k] * Z[k, c]
            Z[i, c] = t * inv
    # M = Zᵀ Z (m, m), symmetric; r = a − Ĵ x0
    for r in range(m):
        t = a[r]
        for i in range(n):
            t -= J_hat[r, i] * x0[i]
        res[r] = t
        for c in range(r + 1):
            t = 0.0
            for i in range(n):
                t += Z[i, r] * Z[i, c]
            M[r, c] = t
            M[c, r] = t
    if not _cholesky(M, Lm, 1e-14):
        return False
    # λ = M⁻¹ r (in place in res)
    for i in range(m):
        inv_m[i] = 1.0 / Lm[i, i]
    for i in range(m):
        t = res[i]
        for k in range(i):
            t -= Lm[i, k] * res[k]
        res[i] = t * inv_m[i]
    for i in range(m - 1, -1, -1):
        t = res[i]
        for k in range(i + 1, m):
            t -= Lm[k, i] * res[k]
        res[i] = t * inv_m[i]
    # x = x0 + L⁻ᵀ (Z λ)
    for i in range(n - 1, -1, -1):
        t = 0.0
        for c in range(m):
            t += Z[i, c] * res[c]
        for k in range(i + 1, n):
            t -= L[k, i] * x_out[k]
        x_out[i] = t * u[i]
    for i in range(n):
        x_out[i] += x0[i]
    return True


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
    if not nb_resolve(J_hat, np.eye(n), np.zeros(TASK_DOF), tau_ext, y):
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
