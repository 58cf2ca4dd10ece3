"""Pieces shared by the baseline fixtures: constraint proximity, admittance filter, orientation.

None of this is part of the paper's method; it is the plumbing the literature baselines of
Sec. I (i), (iv), (v) need behind the same Controller protocol as the PFC/SFC laws:

* :class:`ManifoldTracker`: closest point of the TCP on a guidance curve/surface (warm-started
  like the PFC/SFC coordinates), the distance vector r = p − σ_t(θ*), the unit normals N (rows:
  curve e_⊥, e_⋔; surface e_⊥) and ξ = N r;
* :class:`RegionTracker`: per patch of a forbidden region, the signed distance d_i (> 0 on the
  feasible side) and the unit normal n_i pointing into the feasible side, for the patches whose
  closest point is an interior point (the projection is ``feasible``) — the "nearby patches";
* :class:`ForceAdmittance`: the Cartesian admittance m v̇ + d v = f as a first-order filter on
  the force (v = f_filt / d), so that a projection applied to the *output* keeps the velocity
  exactly in the projected subspace at every sample;
* :func:`orientation_rate`: ω = a_r log(R_d Rᵀ) (world axes), the hard-orientation hold all
  baselines use (σ_r of the manifold at θ*, or the orientation measured at reset).
"""

from __future__ import annotations

import logging
import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from vfix._validate import as_nonnegative, as_positive
from vfix.control.square_arm import require_square_arm
from vfix.errors import ConfigurationError, SingularityError
from vfix.geometry.manifold import manifold_dimension
from vfix.geometry.primitives import nb_solve
from vfix.geometry.rotations import matrix_from_euler_zyx

__all__ = [
    "ForceAdmittance",
    "ManifoldProximity",
    "ManifoldTracker",
    "OrientationTarget",
    "PatchProximity",
    "RegionTracker",
    "constraint_kind",
    "joint_velocity",
    "nb_admittance",
    "nb_orientation_rate",
    "nb_qp_terms",
    "nb_tangent_velocity",
    "nb_twist_solve",
    "orientation_rate",
    "patch_box",
    "region_patches",
]

logger = logging.getLogger(__name__)

_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


class ManifoldProximity(NamedTuple):
    """Where the TCP is relative to a guidance manifold at one sample.

    Attributes:
        theta: θ* (curve: float; surface: (2,)).
        point: σ_t(θ*), (3,) [m].
        r: distance vector p − σ_t(θ*), (3,) [m].
        normals: unit normals as rows, (3 − k, 3): curve (e_⊥, e_⋔), surface (e_⊥,).
        xi: transversal coordinates N r, (3 − k,) [m] (curve [ξ1, ξ3], surface [ξ1]).
        feasible: the projection's ``feasible`` flag (interior, unique closest point).
    """

    theta: Any
    point: np.ndarray
    r: np.ndarray
    normals: np.ndarray
    xi: np.ndarray
    feasible: bool


class PatchProximity(NamedTuple):
    """One nearby patch of a forbidden region at one sample.

    Attributes:
        index: patch index in the region.
        distance: signed distance d_i [m], > 0 on the feasible side, < 0 penetrating.
        normal: unit normal (3,) pointing into the feasible side.
        velocity: the patch's velocity ḋ (3,) [m/s] (zeros for a static patch).
    """

    index: int
    distance: float
    normal: np.ndarray
    velocity: np.ndarray


def constraint_kind(constraint: Any) -> str:
    """``"path"`` (a Curve, k = 1), ``"surface"`` (a Surface, k = 2) or ``"region"``.

    A forbidden region is anything with a ``patches`` sequence (each with ``surface`` and
    ``feasible_side``), e.g. :class:`vfix.fixtures.ForbiddenRegion`.

    Raises:
        ConfigurationError: none of these.
    """
    k = getattr(constraint, "k", None)
    if k == 1:
        return "path"
    if k == 2:
        return "surface"
    if hasattr(constraint, "patches"):
        return "region"
    raise ConfigurationError(
        "constraint must be a vfix.geometry Curve (k = 1), Surface (k = 2) or a forbidden "
        f"region with .patches (vfix.fixtures.ForbiddenRegion), got {constraint!r}",
        name="constraint",
        value=constraint,
    )


def region_patches(region: Any) -> list[tuple[Any, float]]:
    """``[(surface, feasible_side), ...]`` of a forbidden region's patches (validated)."""
    out = []
    for i, patch in enumerate(getattr(region, "patches", ())):
        surface = getattr(patch, "surface", None)
        side = getattr(patch, "feasible_side", None)
        if getattr(surface, "k", None) != 2 or side not in (1, -1, 1.0, -1.0):
            raise ConfigurationError(
                f"region.patches[{i}] must have a Surface .surface and .feasible_side +1 or "
                f"-1, got surface={surface!r}, feasible_side={side!r}",
                name="region",
                value=patch,
            )
        out.append((surface, float(side)))
    if not out:
        raise ConfigurationError(
            f"the forbidden region has no patches: {region!r}", name="region", value=region
        )
    return out


class ManifoldTracker:
    """Warm-started closest point of the TCP on a guidance curve or surface.

    Args:
        manifold: a vfix.geometry Curve (k = 1) or Surface (k = 2).
    """

    def __init__(self, manifold: Any) -> None:
        self.k = manifold_dimension(manifold)
        self.manifold = manifold
        self._theta: Any = None

    def reset(self) -> None:
        """Forget the warm start: the next :meth:`update` does a global search."""
        self._theta = None

    def update(self, p: np.ndarray) -> ManifoldProximity:
        """Project ``p`` (3,) [m] and return the :class:`ManifoldProximity`."""
        proj = self.manifold.closest_point(p, self._theta)
        self._theta = proj.theta
        point = np.asarray(proj.point, dtype=np.float64)
        r = p - point
        if self.k == 1:
            F = proj.frame
            normals = np.array((F[:, 1], F[:, 2]))
            xi = np.array(proj.xi[:2], dtype=np.float64)
        else:
            normals = np.asarray(proj.normal, dtype=np.float64).reshape(1, 3)
            xi = np.array((float(proj.distance),))
        return ManifoldProximity(proj.theta, point, r, normals, xi, bool(proj.feasible))


def patch_box(surface: Any, samples: int = 17) -> tuple[np.ndarray, np.ndarray] | None:
    """Padded axis-aligned bounding box (lo (3,), hi (3,)) [m] of a bounded surface patch, or
    None for an unbounded domain.

    The box of a ``samples`` × ``samples`` grid of σ_t over the domain, padded by 2 % of its
    largest extent plus 2 mm: this covers the bulge of the surface between grid points
    (h²/(8ρ) for spacing h and curvature radius ρ, about 4 mm for the r = 0.2 m cylinder of
    Example 4, whose box is 0.4 m across and padded by 10 mm).
    """
    dom = np.asarray(surface.domain, dtype=np.float64)
    if not np.all(np.isfinite(dom)):
        return None
    u = np.linspace(dom[0, 0], dom[0, 1], samples)
    v = np.linspace(dom[1, 0], dom[1, 1], samples)
    pts = np.array([surface.point_at(np.array((a, b))) for a in u for b in v])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.02 * float(np.max(hi - lo)) + 2e-3
    return lo - pad, hi + pad


class RegionTracker:
    """Signed distances and feasible-side normals of a forbidden region's nearby patches.

    A patch bounds the region at p where its closest point is interior to its parameter domain
    (``patch.interior(θ*)`` of :class:`vfix.fixtures.Patch`, else the projection's
    ``feasible`` flag); moving patches (``patch.project(y, t, θ0)``, ``patch.offset(t)``) are
    queried at the sample time and report their velocity ḋ. Patches whose padded bounding box
    (:func:`patch_box`) is farther than the activation distance are not projected at all (their
    warm start is dropped); unbounded and moving patches are always projected, and so is every
    patch while any patch was penetrated at the last sample and at the first update after
    construction or :meth:`reset`. From a feasible state a patch's forbidden side is entered
    through its activation band (the TCP moves far less than the band per sample), so the
    culling never hides a patch that bounds the motion.

    Args:
        region: a forbidden region (``.patches``: ``surface``, ``feasible_side``).
        activation_distance: patches farther than this on the feasible side are skipped [m].
    """

    def __init__(self, region: Any, activation_distance: float) -> None:
        self.region = region
        region_patches(region)  # validates
        self.patches = list(region.patches)
        self.activation_distance = as_positive(activation_distance, "activation_distance")
        self._theta: list[Any] = [None] * len(self.patches)
        boxes = [patch_box(p.surface) for p in self.patches]
        self._always = np.array(
            [
                b is None or getattr(p, "moving", False)
                for b, p in zip(boxes, self.patches, strict=True)
            ],
            dtype=bool,
        )
        self._lo = np.array([(-np.inf,) * 3 if b is None else b[0] for b in boxes])
        self._hi = np.array([(np.inf,) * 3 if b is None else b[1] for b in boxes])
        # patches penetrated at the last sample; all "unknown" (True) until the first update
        self._inside = np.ones(len(self.patches), dtype=bool)

    def reset(self) -> None:
        """Forget the warm starts (the next :meth:`update` searches globally)."""
        self._theta = [None] * len(self.patches)
        self._inside[:] = True

    def update(self, p: np.ndarray, t: float = 0.0) -> list[PatchProximity]:
        """Nearby patches at ``p`` (3,) [m] and time ``t`` [s]: d_i < activation distance and
        the closest point interior (a patch pinned to its domain edge does not bound p)."""
        out: list[PatchProximity] = []
        act = self.activation_distance
        gap = np.maximum(np.maximum(self._lo - p, p - self._hi), 0.0)
        if self._inside.any():  # penetrating somewhere: no culling at all
            near = np.ones(len(self.patches), dtype=bool)
        else:
            near = self._always | (np.einsum("ij,ij->i", gap, gap) <= act * act)
        for i in np.flatnonzero(~near).tolist():
            self._theta[i] = None  # far: re-enter with a global search
        for i in np.flatnonzero(near).tolist():
            patch = self.patches[i]
            side = float(patch.feasible_side)
            if hasattr(patch, "project"):
                proj = patch.project(p, t, self._theta[i])
                inside = patch.interior(proj.theta)
            else:
                proj = patch.surface.closest_point(p, self._theta[i])
                inside = bool(proj.feasible)
            self._theta[i] = proj.theta
            d = side * float(proj.distance)
            self._inside[i] = inside and d < 0.0
            if inside and d < act:
                n = side * np.asarray(proj.normal, dtype=np.float64)
                vel = patch.offset(t)[1] if getattr(patch, "moving", False) else _ZERO3
                out.append(PatchProximity(i, d, n, np.asarray(vel, dtype=np.float64)))
        return out


class ForceAdmittance:
    """Cartesian admittance m v̇ + d v = f (per axis) as a force filter: v = f_filt / d.

    ``f_filt`` follows τ ḟ_filt + f_filt = f with τ = m / d (explicit Euler, the paper's
    ordering: sample k uses the stored state, then integrates with the force of sample k);
    ``mass = 0`` is the pure admittance gain v = f / d.

    Args:
        mass: m >= 0 [kg].
        damping: d > 0 [N s/m].
        dt: sample time [s].
    """

    def __init__(self, mass: float, damping: float, dt: float) -> None:
        self.mass = as_nonnegative(mass, "mass")
        self.damping = as_positive(damping, "damping")
        self.dt = as_positive(dt, "dt")
        tau = self.mass / self.damping
        if tau > 0.0 and self.dt >= 2.0 * tau:
            raise ConfigurationError(
                f"explicit Euler of the admittance needs dt < 2 m/d = {2.0 * tau:g} s, got "
                f"dt = {self.dt!r} (mass {self.mass!r} kg, damping {self.damping!r} N s/m)",
                name="mass",
                value=self.mass,
            )
        self._pure = tau == 0.0
        self._alpha = 1.0 if self._pure else self.dt / tau
        self.force = np.zeros(3)
        self._v = np.zeros(3)

    def reset(self, velocity: np.ndarray | None = None) -> None:
        """Start at rest (or at ``velocity`` (3,) [m/s])."""
        self.force[:] = 0.0 if velocity is None else self.damping * np.asarray(velocity)

    def step(self, f: np.ndarray) -> np.ndarray:
        """Admittance velocity (3,) [m/s] of this sample; integrates with ``f`` (3,) [N]."""
        nb_admittance(self.force, f, self._pure, self._alpha, self.damping, self._v)
        return self._v.copy()


# ============================================================================ numba kernels ===
@njit(cache=True)
def nb_admittance(fstate, f, pure, alpha, damping, v):  # pragma: no cover - compiled
    """v = f_filt / d and the Euler update of τ ḟ_filt + f_filt = f (in place; see
    :class:`ForceAdmittance`). ``pure``: v = f / d (no filter)."""
    if pure:
        for i in range(3):
            fstate[i] = f[i]
            v[i] = f[i] / damping
        return
    for i in range(3):
        v[i] = fstate[i] / damping
        fstate[i] += alpha * (f[i] - fstate[i])


@njit(cache=True)
def nb_orientation_rate(R, R_d, a_r, out, o):  # pragma: no cover - compiled
    """out[o:o+3] = a_r · log(R_d Rᵀ) (see :func:`orientation_rate`)."""
    E = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            E[i, j] = R_d[i, 0] * R[j, 0] + R_d[i, 1] * R[j, 1] + R_d[i, 2] * R[j, 2]
    vx = 0.5 * (E[2, 1] - E[1, 2])
    vy = 0.5 * (E[0, 2] - E[2, 0])
    vz = 0.5 * (E[1, 0] - E[0, 1])
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    angle = math.atan2(s, c)
    if s > 1e-9:
        g = a_r * angle / s
    elif c > 0.0:
        g = a_r  # small angle: log ≈ vee(E − Eᵀ)/2
    else:  # angle ≈ π: axis from the symmetric part (E + I)/2 = a aᵀ
        best = 0
        for i in range(1, 3):
            if E[i, i] > E[best, best]:
                best = i
        bb = 0.5 * (E[best, best] + 1.0)
        inv = 1.0 / math.sqrt(max(bb, 1e-300))
        for i in range(3):
            b = 0.5 * (E[i, best] + (1.0 if i == best else 0.0))
            out[o + i] = a_r * math.pi * b * inv
        return
    out[o] = g * vx
    out[o + 1] = g * vy
    out[o + 2] = g * vz


@njit(cache=True)
def nb_tangent_velocity(v_adm, N, xi, keep, a_xi, out):  # pragma: no cover - compiled
    """out[0:3] = v_adm − Nᵀ((1 − keep) N v_adm + a_ξ ξ) (rows of N orthonormal)."""
    for i in range(3):
        out[i] = v_adm[i]
    for r in range(N.shape[0]):
        vn = N[r, 0] * v_adm[0] + N[r, 1] * v_adm[1] + N[r, 2] * v_adm[2]
        g = (1.0 - keep) * vn + a_xi * xi[r]
        for i in range(3):
            out[i] -= g * N[r, i]


@njit(cache=True)
def nb_qp_terms(J, W, reg, xdot, P, c):  # pragma: no cover - compiled
    """P = Jᵀ W J + reg I and c = −Jᵀ W ẋ (W diagonal (6,)), in place."""
    n = J.shape[1]
    for i in range(n):
        s = 0.0
        for k in range(6):
            s += J[k, i] * W[k] * xdot[k]
        c[i] = -s
        for j in range(i, n):
            s = 0.0
            for k in range(6):
                s += J[k, i] * W[k] * J[k, j]
            if i == j:
                s += reg
            P[i, j] = s
            P[j, i] = s


@njit(cache=True)
def nb_twist_solve(J, twist, out):  # pragma: no cover - compiled
    """out = J⁻¹ twist (LU, partial pivoting); False if J is singular."""
    return nb_solve(J, twist, out)


def orientation_rate(R: np.ndarray, R_d: np.ndarray, a_r: float) -> np.ndarray:
    """Hard-orientation hold ω = a_r · log(R_d Rᵀ) (3,) [rad/s], world axes.

    With Ṙ = [ω]× R this gives the error dynamics ė = −a_r e for the rotation vector e of
    R_d Rᵀ (exactly for a fixed axis).
    """
    out = np.empty(3)
    nb_orientation_rate(
        np.ascontiguousarray(R, dtype=np.float64),
        np.ascontiguousarray(R_d, dtype=np.float64),
        float(a_r),
        out,
        0,
    )
    return out


class OrientationTarget:
    """R_d of the hard-orientation hold: a fixed σ_r, the manifold's σ_r(θ*), or the
    orientation measured at :meth:`reset` (in this order of preference).

    Args:
        fixed: ZYX angles (3,) [rad] or None.
        manifold: a Curve/Surface (its ``orientation``) or None (e.g. a forbidden region).
    """

    def __init__(self, fixed: np.ndarray | None, manifold: Any = None) -> None:
        self._ori = None if manifold is None else getattr(manifold, "orientation", None)
        self._k = int(getattr(manifold, "k", 1) or 1)
        self._R: np.ndarray | None = None
        if fixed is not None:
            self._R = matrix_from_euler_zyx(fixed)
            self._ori = None
        elif self._ori is not None and getattr(self._ori, "is_constant", False):
            self._R = matrix_from_euler_zyx(self._ori.jet(np.zeros(self._k)).euler_zyx)
            self._ori = None
        self._latched = self._R is None and self._ori is None

    def reset(self, R_measured: np.ndarray) -> None:
        """Latch the measured orientation (3, 3) if there is no σ_r."""
        if self._latched:
            self._R = np.array(R_measured, dtype=np.float64)

    def matrix(self, theta: Any = None) -> np.ndarray:
        """R_d (3, 3) at θ* (``theta``; only used for a θ-dependent σ_r)."""
        if self._ori is not None:
            th = np.atleast_1d(np.asarray(theta, dtype=np.float64))
            return matrix_from_euler_zyx(self._ori.jet(th).euler_zyx)
        if self._R is None:
            raise ConfigurationError(
                "the orientation target is not set: call reset(q, dq, t) first", name="reset"
            )
        return self._R


def joint_velocity(J: np.ndarray, twist: np.ndarray, q: np.ndarray) -> np.ndarray:
    """q̇_ref = J_g⁻¹ [v; ω] (6,) [rad/s].

    Raises:
        SingularityError: J_g is singular (no LU pivot, or the solution is not finite).
    """
    dq = np.empty(6)
    ok = nb_twist_solve(
        np.ascontiguousarray(J, dtype=np.float64), np.ascontiguousarray(twist, dtype=np.float64), dq
    )
    if not ok or not np.all(np.isfinite(dq)):
        raise SingularityError(
            f"the geometric Jacobian J_g is singular at q = {np.asarray(q).tolist()}",
            value=np.asarray(q).tolist(),
        )
    return dq


def step_wrench(fixture: str, is_reset: bool | None, wrench: Any) -> np.ndarray:
    """The operator wrench [f; m] (6,) a baseline's ``step`` got, as float64, after the checks
    every baseline makes first: ``reset`` was called (skipped when ``is_reset`` is None) and
    the wrench has shape (6,). Raises ConfigurationError naming ``fixture`` or the wrench."""
    if is_reset is False:
        raise ConfigurationError(f"{fixture}.step called before reset(q, dq, t)", name="reset")
    wrench = np.asarray(wrench, dtype=np.float64)
    if wrench.shape != (6,):
        raise ConfigurationError(
            f"wrench must have shape (6,) [f; m], got shape {wrench.shape}",
            name="wrench",
            value=wrench,
        )
    return wrench


def check_robot(robot: Any) -> Any:
    """The robot must have ``compute`` and exactly 6 joints (square J_g): the baselines are
    the paper's comparison methods on its 6-joint arm
    (:func:`~vfix.control.square_arm.require_square_arm`).

    Raises:
        ConfigurationError: no ``compute``, or ``robot.nq`` != 6 (naming nq, why, and what to
            use instead).
    """
    if not hasattr(robot, "compute"):
        raise ConfigurationError(
            f"robot must be a vfix.robot.Robot (with compute(q, dq)), got {robot!r}",
            name="robot",
            value=robot,
        )
    require_square_arm(robot, "the baselines")
    return robot
