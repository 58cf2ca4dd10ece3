"""Curves σ_t(θ) for path following control (paper App. A) and their closest-point problem.

A :class:`Curve` answers σ and its θ-derivatives up to third order, a parallel-transport
(rotation-minimizing) frame (e_∥, e_⊥, e_⋔) with its first two θ-derivatives, the arc length,
and the closest-point problem (4) restricted to k = 1:

    θ* = argmin_θ f(θ),  f(θ) = ½‖y − σ(θ)‖²,

whose stationarity condition σ'ᵀr = 0 (r = y − σ(θ*)) differentiated in time gives
θ̇* = σ'ᵀẏ / h with the denominator h = ‖σ'‖² − σ''ᵀr = f''(θ*) (SPEC §3). The point y is in
the feasible neighbourhood when h > 0; then β = ‖σ'‖²/h.

Parallel-transport frame (SPEC §3). The generic frame, used by any subclass that does not
override :meth:`Curve.frame_jet`, is built once on a dense grid θ_0 < … < θ_N:

1. the initial normal r_0 ⊥ e_∥(θ_0) follows :ref:`the initial-normal rule <initial-normal>`;
2. r_i is transported along the grid by the double-reflection method (Wang et al. 2008,
   "Computation of rotation minimizing frames", ACM TOG 27(1)), fourth-order accurate;
3. closed curves: the holonomy angle α between r_N and r_0 (a non-planar closed curve does not
   return its transported normal) is removed by rotating r_i about e_∥ by −α·s(θ_i)/L, i.e.
   spread linearly in arc length, so the frame is periodic (with a constant twist α/L);
4. the grid normals are interpolated componentwise by s(θ), a piecewise quintic Hermite
   polynomial matching r_i and the exact r'_i, r''_i of the transport equation
   r' = −(rᵀe_∥')e_∥ (+ the spread twist) at every node (C² in θ, periodic for closed curves;
   C¹ at spline knots, where σ''' jumps anyway). A cubic spline through the r_i alone smears
   the jumps of r'' at spline knots into a twist error ~500 times larger. The frame is then
   *defined* as

       e_∥ = σ'/‖σ'‖,  e_⊥ = normalize((I − e_∥e_∥ᵀ) s(θ)),  e_⋔ = e_∥ × e_⊥,

   with exact analytic first and second θ-derivatives of that definition. It is rotation
   minimizing up to the grid error (twist e_⊥'·e_⋔/‖σ'‖ below 2e-6·κ_max on the default spline
   grid of 16 steps per knot interval, 1e-9 rad/m on the 512-interval grid of a smooth curve;
   see the tests), and exactly consistent with its derivatives, which is what the PFC
   coordinates need.

.. _initial-normal:

Initial-normal rule (r_0 at θ_0 = domain[0, 0]), first that applies:

* ``initial_normal`` given: its component orthogonal to e_∥(θ_0), normalized;
* straight curve (collinear samples): the world z axis made orthogonal to e_∥ (the world x axis
  if |e_∥·z| > 0.9), as :class:`vfix.geometry.line.Line`;
* planar curve: e_⊥ = e_∥ × n_p, n_p the plane normal oriented so that the curve (closed by its
  chord if open) runs counter-clockwise about n_p. This is the outward in-plane normal; for a
  circle the outward radial direction, and e_⋔ = e_∥ × e_⊥ = −n_p (SPEC §3, Example 3);
* otherwise: −N(θ_0), the principal normal pointing away from the centre of curvature (the
  straight-curve rule if the curvature at θ_0 vanishes).
"""

from __future__ import annotations

import abc
import logging
import math
from typing import Any, NamedTuple

import numpy as np

from vfix._jit import python_function
from vfix._validate import as_vector
from vfix.errors import ConfigurationError, InvalidGeometry
from vfix.geometry import _curve_kernels as ck
from vfix.geometry.orientation import ConstantOrientation, Orientation

__all__ = ["Curve", "CurveProjection", "default_normal"]

logger = logging.getLogger(__name__)

_GRID_INTERVALS = 512
"""Dense transport-frame grid of a generic curve: intervals over the domain."""


_newton_py = python_function(ck.newton_with)
"""The compiled Newton of (4) for curves, :func:`vfix.geometry._curve_kernels.newton_with`, run
as Python: the one algorithm for a curve whose evaluation is a Python callable (its helpers stay
compiled)."""
_cold_start_py = python_function(ck.cold_start_with)


def _derivs_into(crv: Curve, theta: float, d: np.ndarray) -> None:
    """The evaluator :func:`_newton_py` calls: ``crv.derivatives(θ)`` into ``d`` (4, 3)."""
    d[:] = crv.derivatives(theta)


class CurveProjection(NamedTuple):
    """Solution of the closest-point problem (4) on a curve.

    Attributes:
        theta: θ*, in the domain (closed curves: wrapped into [domain[0,0], domain[0,1])).
        point: σ(θ*), (3,) [m].
        distance: ‖y − σ(θ*)‖ [m], >= 0.
        frame: (3, 3) parallel-transport frame at θ*, columns (e_∥, e_⊥, e_⋔).
        xi: (2,) [m], [ξ1, ξ3] = [e_⊥ᵀr, e_⋔ᵀr] with r = y − σ(θ*).
        beta: β = ‖σ'‖²/(‖σ'‖² − σ''ᵀr) (SPEC §3; 1 on the curve, ±inf if the denominator is 0).
        denominator: h = ‖σ'‖² − σ''ᵀr = f''(θ*) [m²/θ²].
        feasible: h > 1e-9·‖σ'‖², θ* interior for open curves (an endpoint minimum is not
            feasible) and the Newton iteration converged.
    """

    theta: float
    point: np.ndarray
    distance: float
    frame: np.ndarray
    xi: np.ndarray
    beta: float
    denominator: float
    feasible: bool


def default_normal(tangent: np.ndarray) -> np.ndarray:
    """Unit vector ⊥ ``tangent`` (3,): world z made orthogonal (world x if |t_z| > 0.9)."""
    t = np.asarray(tangent, dtype=np.float64)
    t = t / np.linalg.norm(t)
    c = np.array([0.0, 0.0, 1.0]) if abs(t[2]) <= 0.9 else np.array([1.0, 0.0, 0.0])
    m = c - (c @ t) * t
    return m / np.linalg.norm(m)


def as_orientation(orientation: Any) -> Orientation | None:
    """``None``, an :class:`Orientation` with k = 1, or 3 ZYX Euler angles [rad]."""
    if orientation is None or isinstance(orientation, Orientation):
        if orientation is not None and getattr(orientation, "k", 1) != 1:
            raise InvalidGeometry(
                f"orientation of a curve must have k = 1, got k = {orientation.k}",
                name="orientation",
                value=orientation,
            )
        return orientation
    euler = as_vector(orientation, "orientation", 3, InvalidGeometry)
    return ConstantOrientation(euler, k=1)


_F64 = np.dtype(np.float64)


def _vec3(y: Any, name: str) -> np.ndarray:
    """Fast path for the hot loop: a contiguous float64 (3,) array is used as is."""
    if type(y) is np.ndarray and y.shape == (3,) and y.dtype is _F64 and y.strides[0] == 8:
        return y
    return np.ascontiguousarray(as_vector(y, name, 3))


def _theta(theta: Any, name: str = "theta") -> float:
    try:
        t = float(theta)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(
            f"{name} must be a real number, got {theta!r}", name=name, value=theta
        ) from exc
    if not math.isfinite(t):
        raise ConfigurationError(f"{name} must be finite, got {theta!r}", name=name, value=theta)
    return t


class _Transport(NamedTuple):
    grid: np.ndarray  # (N+1,)
    coef: np.ndarray  # (6, N, 3) normal interpolant s(θ), quintic
    cum: np.ndarray  # (N+1,) arc length at grid
    samp_t: np.ndarray  # (M,) cold-start samples
    samp_p: np.ndarray  # (M, 3)
    holonomy: float


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def initial_normal_rule(
    d_grid: np.ndarray, closed: bool, initial_normal: np.ndarray | None
) -> np.ndarray:
    """Initial normal r_0 of the transport frame (module docstring, initial-normal rule).

    Args:
        d_grid: (N+1, 4, 3) derivatives σ..σ''' on the transport grid.
        closed: whether the curve is closed (then d_grid[-1] repeats d_grid[0]).
        initial_normal: optional (3,) user choice.

    Returns:
        (3,) unit vector ⊥ e_∥(θ_0).
    """
    t0 = _unit(d_grid[0, 1])
    if initial_normal is not None:
        n = as_vector(initial_normal, "initial_normal", 3, InvalidGeometry)
        m = n - (n @ t0) * t0
        if np.linalg.norm(m) <= 1e-6 * max(np.linalg.norm(n), 1e-300):
            raise InvalidGeometry(
                f"initial_normal must not be parallel to the tangent {t0.tolist()} at the start,"
                f" got {n.tolist()}",
                name="initial_normal",
                value=initial_normal,
            )
        return _unit(m)
    pts = d_grid[:-1, 0] if closed else d_grid[:, 0]
    c = pts - pts.mean(axis=0)
    _, sv, vt = np.linalg.svd(c, full_matrices=False)
    scale = sv[0]
    if sv[1] <= 1e-10 * scale:
        return default_normal(t0)
    if sv[2] <= 1e-10 * scale:
        n_p = vt[2].copy()
        area = float(np.sum(np.cross(c, np.roll(c, -1, axis=0)) @ n_p))
        extent = float(np.max(np.linalg.norm(c, axis=1)))
        if abs(area) <= 1e-9 * extent * extent:
            for axis in (2, 1, 0):
                if abs(n_p[axis]) > 1e-12:
                    if n_p[axis] < 0.0:
                        n_p = -n_p
                    break
        elif area < 0.0:
            n_p = -n_p
        return _unit(np.cross(t0, n_p))
    sp = d_grid[0, 1]
    dt = (d_grid[0, 2] - t0 * (t0 @ d_grid[0, 2])) / np.linalg.norm(sp)
    if np.linalg.norm(dt) <= 1e-9 * np.linalg.norm(sp) / max(scale, 1e-300):
        return default_normal(t0)
    return -_unit(dt)


def _dot_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=1)


def _normal_jet_at_nodes(
    d: np.ndarray, r: np.ndarray, rate_scale: float
) -> tuple[np.ndarray, np.ndarray]:
    """r' and r'' of the transported normal at the nodes (exact, from the transport ODE).

    r' = −(rᵀt')t + ρ(t × r) with ρ = rate_scale·‖σ'‖ (the spread holonomy twist rate).
    """
    s1, s2, s3 = d[:, 1], d[:, 2], d[:, 3]
    sp = np.linalg.norm(s1, axis=1)[:, None]
    t = s1 / sp
    sp1 = _dot_rows(t, s2)[:, None]
    t1 = (s2 - t * sp1) / sp
    sp2 = (_dot_rows(s2, s2)[:, None] + _dot_rows(s1, s3)[:, None] - sp1 * sp1) / sp
    t2 = (s3 - 2.0 * t1 * sp1 - t * sp2) / sp
    rho = rate_scale * sp
    rho1 = rate_scale * sp1
    rt1 = _dot_rows(r, t1)[:, None]
    r1 = -rt1 * t + rho * np.cross(t, r)
    r2 = (
        -(_dot_rows(r1, t1) + _dot_rows(r, t2))[:, None] * t
        - rt1 * t1
        + rho1 * np.cross(t, r)
        + rho * (np.cross(t1, r) + np.cross(t, r1))
    )
    return r1, r2


def quintic_hermite(
    x: np.ndarray,
    p: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    v_left: np.ndarray | None = None,
    a_left: np.ndarray | None = None,
) -> np.ndarray:
    """Piecewise quintic Hermite interpolant of values p, slopes v, curvatures a at x.

    Args:
        x: (N+1,) increasing nodes.
        p, v, a: (N+1, 3) value, first and second derivative at the nodes (right limits).
        v_left, a_left: optional (N+1, 3) left limits used at the right end of each piece.

    Returns:
        coef (6, N, 3): power-form coefficients, highest power first (scipy PPoly layout).
    """
    v_left = v if v_left is None else v_left
    a_left = a if a_left is None else a_left
    h = np.diff(x)[:, None]
    p0, p1 = p[:-1], p[1:]
    v0, v1 = h * v[:-1], h * v_left[1:]
    a0, a1 = h * h * a[:-1], h * h * a_left[1:]
    c = np.empty((6, len(h), 3))
    c[5] = p0
    c[4] = v0 / h
    c[3] = 0.5 * a0 / h**2
    c[2] = (-10.0 * p0 - 6.0 * v0 - 1.5 * a0 + 0.5 * a1 - 4.0 * v1 + 10.0 * p1) / h**3
    c[1] = (15.0 * p0 + 8.0 * v0 + 1.5 * a0 - a1 + 7.0 * v1 - 15.0 * p1) / h**4
    c[0] = (-6.0 * p0 - 3.0 * v0 - 0.5 * a0 + 0.5 * a1 - 3.0 * v1 + 6.0 * p1) / h**5
    return c


def transport_normals(
    grid: np.ndarray,
    d_grid: np.ndarray,
    cum: np.ndarray,
    closed: bool,
    initial_normal: np.ndarray | None = None,
    d_grid_left: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Normal interpolant s(θ) of the generic parallel-transport frame (module docstring).

    The transported normals r_i (double reflection, holonomy spread for closed curves) are
    interpolated by a piecewise quintic Hermite polynomial matching r_i and the exact r'_i,
    r''_i of the transport ODE r' = −(rᵀe_∥')e_∥ + ρ(e_∥ × r) (ρ the spread holonomy twist
    rate): s is C² (C¹ where σ''' jumps, if ``d_grid_left`` gives those left limits), and the
    twist of the resulting frame is at the level of the double-reflection error.

    Args:
        grid: (N+1,) increasing θ grid covering the domain.
        d_grid: (N+1, 4, 3) σ..σ''' at ``grid`` (right limits).
        cum: (N+1,) arc length at ``grid`` [m].
        closed: periodic curve (then the holonomy is spread and s(θ) is periodic).
        initial_normal: optional (3,) initial normal.
        d_grid_left: optional (N+1, 4, 3) left limits of the derivatives (piecewise curves).

    Returns:
        (coef (6, N, 3) power form, highest power first; holonomy angle α [rad], 0 if open).
    """
    d_grid = d_grid.copy()
    if closed:
        d_grid[-1] = d_grid[0]
    pts = np.ascontiguousarray(d_grid[:, 0])
    tan = d_grid[:, 1] / np.linalg.norm(d_grid[:, 1], axis=1)[:, None]
    tan = np.ascontiguousarray(tan)
    r0 = initial_normal_rule(d_grid, closed, initial_normal)
    r = ck.double_reflection(pts, tan, np.ascontiguousarray(r0))
    holonomy = 0.0
    if closed:
        t0 = tan[0]
        rn = r[-1]
        holonomy = math.atan2(float(np.cross(r0, rn) @ t0), float(r0 @ rn))
        phi = -holonomy * cum / cum[-1]
        r = r * np.cos(phi)[:, None] + np.cross(tan, r) * np.sin(phi)[:, None]
        r[-1] = r[0]
    rate_scale = -holonomy / float(cum[-1]) if closed else 0.0
    r1, r2 = _normal_jet_at_nodes(d_grid, r, rate_scale)
    if d_grid_left is None:
        coef = quintic_hermite(grid, r, r1, r2)
    else:
        r1l, r2l = _normal_jet_at_nodes(d_grid_left, r, rate_scale)
        coef = quintic_hermite(grid, r, r1, r2, r1l, r2l)
    return np.ascontiguousarray(coef), float(holonomy)


class Curve(abc.ABC):
    """Base class of curves σ_t(θ) with a parallel-transport frame (paper App. A).

    Subclasses implement :meth:`derivatives` (θ-derivatives up to third order, analytic); the
    base class provides the generic parallel-transport frame (module docstring), arc length by
    Gauss-Legendre quadrature, and the closest-point projection (safeguarded Newton, warm- or
    cold-started). Built-in curves override all of it with compiled closed forms. A curve given
    by Python callables runs the compiled projection's own source as Python
    (:func:`~vfix.geometry._curve_kernels.newton_with`, ``cold_start_with``) with
    :meth:`derivatives` as the evaluator: ~50 µs per warm projection on the bench machine, vs
    ~3 µs for a built-in curve.

    Args:
        domain: (θ_min, θ_max) parameter interval (the period for closed curves).
        closed: σ is periodic in θ with period θ_max − θ_min.
        orientation: σ_r(θ): an :class:`Orientation` (k = 1), 3 ZYX Euler angles [rad]
            (→ ``ConstantOrientation``), or None.
        initial_normal: optional (3,) initial normal of the generic transport frame.

    Raises:
        InvalidGeometry: bad domain or orientation.
    """

    k: int = 1

    def __init__(
        self,
        domain: tuple[float, float],
        closed: bool,
        *,
        orientation: Any = None,
        initial_normal: Any = None,
    ) -> None:
        lo = _theta(domain[0], "domain[0]")
        hi = _theta(domain[1], "domain[1]")
        if not hi > lo:
            raise InvalidGeometry(
                f"domain must satisfy domain[0] < domain[1], got {domain!r}",
                name="domain",
                value=domain,
            )
        self._lo = lo
        self._hi = hi
        self._closed = bool(closed)
        self._orientation = as_orientation(orientation)
        self._initial_normal = (
            None
            if initial_normal is None
            else as_vector(initial_normal, "initial_normal", 3, InvalidGeometry)
        )
        self._transport: _Transport | None = None

    # ------------------------------------------------------------------ basic properties
    @property
    def closed(self) -> bool:
        """True if σ is periodic in θ."""
        return self._closed

    @property
    def domain(self) -> np.ndarray:
        """(1, 2) parameter interval [[θ_min, θ_max]]; the period for closed curves."""
        return np.array([[self._lo, self._hi]])

    @property
    def period(self) -> float:
        """θ_max − θ_min."""
        return self._hi - self._lo

    @property
    def orientation(self) -> Orientation | None:
        """σ_r(θ) (ZYX Euler angles as a function of θ), or None."""
        return self._orientation

    @property
    def length(self) -> float:
        """Length of the curve over its domain [m]."""
        return float(self._ensure_transport().cum[-1])

    @property
    def holonomy(self) -> float:
        """Holonomy angle [rad] removed from a closed curve's transport frame (0 if open)."""
        return self._ensure_transport().holonomy

    # ------------------------------------------------------------------ σ and derivatives
    @abc.abstractmethod
    def derivatives(self, theta: float) -> np.ndarray:
        """Rows σ, σ', σ'', σ''' at θ: (4, 3) [m, m/θ, m/θ², m/θ³]."""

    def point_at(self, theta: float) -> np.ndarray:
        """σ(θ), (3,) [m]."""
        return self.derivatives(theta)[0].copy()

    def frame(self, theta: float) -> np.ndarray:
        """Parallel-transport frame (3, 3), columns (e_∥, e_⊥, e_⋔)."""
        return self.frame_jet(theta)[0].copy()

    def frame_jet(self, theta: float) -> np.ndarray:
        """[F, dF/dθ, d²F/dθ²], (3, 3, 3); F's columns (e_∥, e_⊥, e_⋔) (SPEC §3).

        Generic parallel-transport frame of the module docstring with its exact derivatives.
        """
        t = _theta(theta)
        tr = self._ensure_transport()
        d = np.ascontiguousarray(self.derivatives(t), dtype=np.float64)
        return ck.rmf_frame(d, tr.grid, tr.coef, self._closed, self._lo, self._hi, t)

    def arc_length(self, theta: float) -> float:
        """Arc length s(θ) from θ_min [m]; closed curves unwrapped (each period adds length)."""
        t = _theta(theta)
        tr = self._ensure_transport()
        base = 0.0
        if self._closed:
            k = math.floor((t - self._lo) / self.period)
            t -= k * self.period
            base = k * float(tr.cum[-1])
        j = int(np.clip(np.searchsorted(tr.grid, t, side="right") - 1, 0, len(tr.grid) - 2))
        return base + float(tr.cum[j]) + self._speed_integral(float(tr.grid[j]), t)

    # ------------------------------------------------------------------ projection
    def closest_point(self, y: Any, theta0: float | None = None) -> CurveProjection:
        """Closest point (4) of y on the curve.

        Args:
            y: (3,) point [m].
            theta0: warm start (e.g. the previous sample's θ*): safeguarded Newton from it.
                None: global search (dense sampling, Newton from the best candidates).

        Returns:
            :class:`CurveProjection`; ``feasible`` is False for an endpoint minimum of an open
            curve, a vanishing or negative denominator h, or a failed iteration.

        Raises:
            ConfigurationError: y not a finite (3,) vector or theta0 not finite.
        """
        yv = _vec3(y, "y")
        t0 = None if theta0 is None else _theta(theta0, "theta0")
        theta, status, d, F, xi, dist, h = self._project_jet(yv, t0)
        if status == ck.STATUS_NONFINITE:
            raise ConfigurationError(f"y must be finite, got {y!r}", name="y", value=y)
        sp2 = d[1, 0] * d[1, 0] + d[1, 1] * d[1, 1] + d[1, 2] * d[1, 2]
        beta = float(sp2 / h) if h != 0.0 else math.copysign(math.inf, h)
        feasible = status == ck.STATUS_OK and h > ck.H_TOL * sp2
        return CurveProjection(theta, d[0], dist, F[0], xi, beta, h, bool(feasible))

    # ------------------------------------------------------------------ internals
    def _jet(self, theta: float) -> tuple[np.ndarray, np.ndarray]:
        """(derivatives (4, 3), frame jet (3, 3, 3)) at θ."""
        return np.ascontiguousarray(self.derivatives(theta), dtype=np.float64), self.frame_jet(
            theta
        )

    def _arc(self, theta: float) -> float:
        return self.arc_length(theta)

    def _transport_grid(self) -> np.ndarray:
        """θ grid of the generic transport frame (N+1,), covering the domain."""
        return np.linspace(self._lo, self._hi, _GRID_INTERVALS + 1)

    def _derivatives_grid(self, thetas: np.ndarray) -> np.ndarray:
        """Derivatives at many θ, (m, 4, 3)."""
        return np.array([self.derivatives(float(t)) for t in thetas], dtype=np.float64)

    def _speed_integral(self, a: float, b: float) -> float:
        half = 0.5 * (b - a)
        mid = 0.5 * (a + b)
        acc = 0.0
        for x, w in zip(ck.GL_X, ck.GL_W, strict=True):
            d1 = self.derivatives(mid + half * float(x))[1]
            acc += float(w) * math.sqrt(float(d1 @ d1))
        return acc * half

    def _cumulative(self, grid: np.ndarray) -> np.ndarray:
        cum = np.zeros(len(grid))
        for i in range(len(grid) - 1):
            cum[i + 1] = cum[i] + self._speed_integral(float(grid[i]), float(grid[i + 1]))
        return cum

    def _check_regular(self, grid: np.ndarray, d_grid: np.ndarray, name: str) -> None:
        speed = np.linalg.norm(d_grid[:, 1], axis=1)
        if not np.all(np.isfinite(d_grid)):
            raise InvalidGeometry(
                f"{name}: the curve's derivatives are not finite on its domain", name=name
            )
        ref = float(np.median(speed))
        bad = np.flatnonzero(speed <= 1e-6 * max(ref, 1e-300))
        if ref <= 0.0 or bad.size:
            at = float(grid[bad[0]]) if bad.size else float(grid[0])
            raise InvalidGeometry(
                f"{name}: parametrization is not regular (‖σ'‖ = 0) near θ = {at:.6g}; "
                "a regular curve (σ' ≠ 0 everywhere) is required",
                name=name,
                value=at,
            )

    def _build_transport(
        self,
        grid: np.ndarray,
        d_grid: np.ndarray,
        cum: np.ndarray,
        name: str = "curve",
        d_grid_left: np.ndarray | None = None,
    ) -> _Transport:
        self._check_regular(grid, d_grid, name)
        coef, holonomy = transport_normals(
            grid, d_grid, cum, self._closed, self._initial_normal, d_grid_left
        )
        n = len(grid) - 1 if self._closed else len(grid)
        samp_p = np.ascontiguousarray(d_grid[:n, 0])
        if holonomy != 0.0:
            logger.debug("closed curve: holonomy %.3e rad spread along the frame", holonomy)
        return _Transport(
            np.ascontiguousarray(grid, dtype=np.float64),
            coef,
            np.ascontiguousarray(cum),
            np.ascontiguousarray(grid[:n]),
            samp_p,
            holonomy,
        )

    def _ensure_transport(self) -> _Transport:
        if self._transport is None:
            grid = self._transport_grid()
            self._transport = self._build_transport(
                grid, self._derivatives_grid(grid), self._cumulative(grid)
            )
        return self._transport

    def _max_step(self) -> float:
        return self.period / 16.0

    def _project_jet(
        self, y: np.ndarray, theta0: float | None
    ) -> tuple[float, int, np.ndarray, np.ndarray, np.ndarray, float, float]:
        """(θ*, status, d (4,3), F (3,3,3), xi (2,), distance, h): the projection kernel."""
        if not np.all(np.isfinite(y)):
            d, F = self._jet(self._lo)
            return self._lo, ck.STATUS_NONFINITE, d, F, np.zeros(2), math.nan, math.nan
        lo, hi, closed, maxstep = self._lo, self._hi, self._closed, self._max_step()
        d = np.empty((4, 3))
        if theta0 is not None:
            theta, status = _newton_py(_derivs_into, self, closed, lo, hi, y, theta0, maxstep, d)
        else:
            tr = self._ensure_transport()
            best_i, nc = ck.cold_candidates(tr.samp_p, closed, y)
            theta, status = _cold_start_py(_newton_py, _derivs_into, self, tr.samp_t, best_i, nc,
                                           closed, lo, hi, y, maxstep, d)  # fmt: skip
        d, F = self._jet(theta)
        r = y - d[0]
        xi = np.array([F[0, :, 1] @ r, F[0, :, 2] @ r])
        h = float(d[1] @ d[1] - d[2] @ r)
        return theta, status, d, F, xi, float(np.linalg.norm(r)), h


class KernelCurve(Curve):
    """Base of the built-in curves: every query runs in :mod:`vfix.geometry._curve_kernels`.

    Subclasses call :meth:`_init_kernel` at the end of their constructor. The curve data are
    packed into two plain arrays (``_meta``, ``_data``, see ``_curve_kernels.pack``: the words of
    one ``CURVE_META`` record and the concatenated curve arrays) so that a query costs one cheap
    dispatch; the kernels read them as one named ``CurveArrays``.
    """

    _kind: int

    def _init_kernel(
        self,
        kind: int,
        par: np.ndarray,
        *,
        length: float,
        knots: np.ndarray | None = None,
        coef: np.ndarray | None = None,
        samples: np.ndarray | None = None,
        max_step: float | None = None,
        transport_grid: np.ndarray | None = None,
        transport_left: np.ndarray | None = None,
        name: str = "curve",
    ) -> None:
        self._kind = int(kind)
        par = np.ascontiguousarray(par, dtype=np.float64)
        knots = np.zeros(2) if knots is None else np.ascontiguousarray(knots, dtype=np.float64)
        coef = np.zeros((4, 1, 3)) if coef is None else np.ascontiguousarray(coef, np.float64)
        self._total = float(length)
        maxstep = float(max_step if max_step is not None else self.period / 16.0)
        fgrid, fcoef, cum = np.zeros(2), np.zeros((6, 1, 3)), np.zeros(2)
        samp_t, samp_p = np.zeros(1), np.zeros((1, 3))

        def repack() -> None:
            self._meta, self._data = ck.pack(
                self._kind, self._closed, self._lo, self._hi, self._total, maxstep, par, knots,
                coef, fgrid, fcoef, cum, samp_t, samp_p,
            )  # fmt: skip

        repack()
        if transport_grid is not None:
            grid = np.ascontiguousarray(transport_grid, dtype=np.float64)
            d_grid = self._derivatives_grid(grid)
            cum_grid = ck.k_cumulative(self._meta, self._data, grid)
            self._transport = self._build_transport(grid, d_grid, cum_grid, name, transport_left)
            self._total = float(cum_grid[-1])
            tr = self._transport
            fgrid, fcoef, cum = tr.grid, tr.coef, tr.cum
            samp_t, samp_p = tr.samp_t, tr.samp_p
        if samples is not None:
            samp_t = np.ascontiguousarray(samples, dtype=np.float64)
            samp_p = np.ascontiguousarray(self._derivatives_grid(samp_t)[:, 0])
        repack()

    @property
    def length(self) -> float:
        """Length of the curve over its domain [m]."""
        return self._total

    @property
    def holonomy(self) -> float:
        """Holonomy angle [rad] removed from a closed curve's transport frame (0 if open)."""
        return 0.0 if self._transport is None else self._transport.holonomy

    def derivatives(self, theta: float) -> np.ndarray:
        """Rows σ, σ', σ'', σ''' at θ: (4, 3) [m, m/θ, m/θ², m/θ³] (analytic)."""
        return ck.k_derivs(self._meta, self._data, _theta(theta))

    def _derivatives_grid(self, thetas: np.ndarray) -> np.ndarray:
        return ck.k_derivs_grid(
            self._meta, self._data, np.ascontiguousarray(thetas, dtype=np.float64)
        )

    def frame_jet(self, theta: float) -> np.ndarray:
        """[F, dF/dθ, d²F/dθ²], (3, 3, 3); F's columns (e_∥, e_⊥, e_⋔) (SPEC §3)."""
        return ck.k_jet(self._meta, self._data, _theta(theta))[1]

    def _jet(self, theta: float) -> tuple[np.ndarray, np.ndarray]:
        return ck.k_jet(self._meta, self._data, theta)

    def arc_length(self, theta: float) -> float:
        """Arc length s(θ) from θ_min [m]; closed curves unwrapped (each period adds length)."""
        return ck.k_arc(self._meta, self._data, _theta(theta))

    def _arc(self, theta: float) -> float:
        return ck.k_arc(self._meta, self._data, theta)

    def _project_jet(
        self, y: np.ndarray, theta0: float | None
    ) -> tuple[float, int, np.ndarray, np.ndarray, np.ndarray, float, float]:
        warm = theta0 is not None
        point, frame, xi = np.empty(3), np.empty((3, 3)), np.empty(2)
        theta, status, dist, h, _sp2 = ck.k_closest(
            self._meta, self._data, y, theta0 if warm else 0.0, warm, point, frame, xi
        )
        d, F = ck.k_jet(self._meta, self._data, theta)
        return theta, status, d, F, xi, dist, h

    def closest_point(self, y: Any, theta0: float | None = None) -> CurveProjection:
        """Closest point (4) of y on the curve (compiled; see :meth:`Curve.closest_point`)."""
        yv = _vec3(y, "y")
        if theta0 is None:
            t0, warm = 0.0, False
        else:
            t0, warm = _theta(theta0, "theta0"), True
        point = np.empty(3)
        frame = np.empty((3, 3))
        xi = np.empty(2)
        theta, status, dist, h, sp2 = ck.k_closest(
            self._meta, self._data, yv, t0, warm, point, frame, xi
        )
        if status == ck.STATUS_NONFINITE:
            raise ConfigurationError(f"y must be finite, got {y!r}", name="y", value=y)
        beta = sp2 / h if h != 0.0 else math.copysign(math.inf, h)
        feasible = status == ck.STATUS_OK and h > ck.H_TOL * sp2
        return CurveProjection(theta, point, dist, frame, xi, beta, h, feasible)
