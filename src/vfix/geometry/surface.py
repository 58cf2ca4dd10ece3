"""Regular parametrized surfaces σ_t(θ), θ = [θ1, θ2], and their closest-point projection.

Paper Sec. II-A.1–2. A surface answers σ and its θ-derivatives up to third order
(:meth:`Surface.derivatives`, needed by the dynamic SFC), the unit normal
e_⊥ = σ_θ1 × σ_θ2 / ‖σ_θ1 × σ_θ2‖ and the solution θ* of the closest-point problem (4)

    θ* = argmin_θ f(y, θ),   f = ½‖y − σ(θ)‖²,

with the Hessian H_ij = σ_θiᵀσ_θj − σ_θiθjᵀ(y − σ) of (5) and the feasibility measures
β1 = H11 (6a) and β2 = det H (6b).

Projection (:meth:`Surface.closest_point`):

* warm start (``theta0`` given, e.g. θ* of the previous sample): a safeguarded Newton method
  (Armijo backtracking; Gauss–Newton step with G = ΣᵀΣ when H is not positive definite; box
  domain with an active set; closed directions wrap). Plane, sphere and cylinder use closed
  forms instead. It returns the local minimizer reached from ``theta0``.
* cold start (``theta0=None``): a global search. The default samples the (finite) search box on
  a grid, keeps a :class:`scipy.spatial.cKDTree` of the sample points and runs Newton from the
  nearest samples; subclasses provide faster exact seeds where the geometry allows (cubic
  equation for the paraboloid, meridian reduction for surfaces of revolution, the vertical
  foot and a bounding box argument for graphs, per-patch bounding boxes for B-splines).

The result is flagged ``feasible=False`` when the minimizer is not strict (β1 or β2 not
positive, with the margin ``EPS_PD`` relative to the metric G), when it lies on the edge of a
bounded domain, or when Newton did not converge. A warm start that fails to converge falls back
to the global search; if that fails too, :class:`~vfix.errors.ProjectionError` is raised.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from vfix.errors import ConfigurationError, InvalidGeometry, ProjectionError
from vfix.geometry import _py_surface
from vfix.geometry import _surface_kernels as kern
from vfix.geometry.orientation import ConstantOrientation, Orientation

__all__ = ["Surface", "SurfaceJet", "SurfaceProjection"]

logger = logging.getLogger(__name__)

EPS_PD = kern.EPS_PD
STEP_TOL = kern.STEP_TOL
QUAD_TOL = kern.QUAD_TOL
MAX_ITER = kern.MAX_ITER
_INF = math.inf


class SurfaceJet(NamedTuple):
    """σ and its θ-derivatives at one θ.

    Attributes:
        p: σ(θ), (3,) [m].
        d1: σ_θi, (2, 3); row i is ∂σ/∂θ_i.
        d2: σ_θiθj, (2, 2, 3), symmetric in (i, j).
        d3: σ_θiθjθk, (2, 2, 2, 3), symmetric in (i, j, k).
    """

    p: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    d3: np.ndarray


class SurfaceProjection(NamedTuple):
    """Solution of the closest-point problem (4).

    Attributes:
        theta: θ*, (2,).
        point: σ(θ*), (3,) [m].
        distance: ξ1 = e_⊥ᵀ(y − σ(θ*)) of (9), signed along the normal [m].
        normal: e_⊥(θ*), (3,) unit (zeros if the parametrization degenerates at θ*).
        beta1: β1 = H11 of (6a) [m² per unit θ1²].
        beta2: β2 = det H of (6b).
        hessian: H = ∂²f/∂θ² at θ*, (2, 2).
        feasible: True if H is positive definite (margin ``EPS_PD`` relative to ΣᵀΣ), θ* is an
            interior point of a bounded domain and the iteration converged.
    """

    theta: np.ndarray
    point: np.ndarray
    distance: float
    normal: np.ndarray
    beta1: float
    beta2: float
    hessian: np.ndarray
    feasible: bool


# ----------------------------------------------------------------------------- validation
_F64 = np.dtype(np.float64)


def as_query_point(y: Any) -> np.ndarray:
    """Fast validation of a query point: float64, C-contiguous, writeable, shape (3,)
    (finiteness is checked by the projection itself). A read-only array (e.g. the plant's TCP
    view) is copied: the compiled projection would otherwise compile a second signature."""
    if (
        y.__class__ is np.ndarray
        and y.dtype is _F64
        and y.shape == (3,)
        and y.strides == (8,)
        and y.flags.writeable
    ):
        return y
    if type(y) is not np.ndarray or y.dtype != np.float64:
        try:
            y = np.asarray(y, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(f"y must be numeric, got {y!r}", name="y", value=y) from exc
    if y.shape != (3,):
        raise ConfigurationError(f"y must have shape (3,), got shape {y.shape}", name="y", value=y)
    if not (y.flags.c_contiguous and y.flags.writeable):
        y = np.array(y)
    return y


def as_theta(theta: Any, name: str = "theta0") -> np.ndarray:
    """Fast validation of a parameter vector θ: float64, C-contiguous, shape (2,)."""
    if (
        theta.__class__ is np.ndarray
        and theta.dtype is _F64
        and theta.shape == (2,)
        and theta.strides == (8,)
    ):
        return theta
    if type(theta) is not np.ndarray or theta.dtype != np.float64:
        try:
            theta = np.asarray(theta, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(
                f"{name} must be numeric, got {theta!r}", name=name, value=theta
            ) from exc
    if theta.shape != (2,):
        raise ConfigurationError(
            f"{name} must have shape (2,), got shape {theta.shape}", name=name, value=theta
        )
    if not theta.flags.c_contiguous:
        theta = np.ascontiguousarray(theta)
    return theta


def as_domain(value: Any, name: str = "domain") -> np.ndarray:
    """A (2, 2) parameter box [[lo1, hi1], [lo2, hi2]]; ±inf allowed, NaN not, lo < hi."""
    try:
        d = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidGeometry(
            f"{name} must be numeric, got {value!r}", name=name, value=value
        ) from exc
    if d.shape != (2, 2):
        raise InvalidGeometry(
            f"{name} must have shape (2, 2) [[lo1, hi1], [lo2, hi2]], got shape {d.shape}",
            name=name,
            value=value,
        )
    if np.any(np.isnan(d)):
        raise InvalidGeometry(
            f"{name} must not contain NaN, got {d.tolist()}", name=name, value=value
        )
    if not (d[0, 0] < d[0, 1] and d[1, 0] < d[1, 1]):
        raise InvalidGeometry(
            f"{name} must satisfy lo < hi in both rows, got {d.tolist()}", name=name, value=value
        )
    return d


def as_orientation(orientation: Any) -> Orientation | None:
    """``None``, an :class:`Orientation` with k = 2, or 3 ZYX Euler angles [rad]."""
    if orientation is None or isinstance(orientation, Orientation):
        if orientation is not None and getattr(orientation, "k", 2) != 2:
            raise InvalidGeometry(
                f"orientation of a surface must have k = 2, got k = {orientation.k}",
                name="orientation",
                value=orientation,
            )
        return orientation
    return ConstantOrientation(orientation, k=2)


def frame_from_axis(
    axis: Any, u_axis: Any = None, *, axis_name: str = "axis"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Right-handed orthonormal (u, v, w) with w = axis/‖axis‖ and u along ``u_axis``.

    ``u_axis`` (optional) is projected onto the plane normal to w; by default the world axis
    least aligned with w is used.

    Raises:
        InvalidGeometry: zero/NaN axis, or ``u_axis`` zero or parallel to the axis.
    """
    a = _as_vec3(axis, axis_name)
    na = _norm3(a)
    if not na > 1e-12:
        raise InvalidGeometry(
            f"{axis_name} must be a nonzero vector, got {a.tolist()}", name=axis_name, value=axis
        )
    w = a / na
    if u_axis is None:
        e = np.zeros(3)
        e[int(np.argmin(np.abs(w)))] = 1.0
        uu = e - (e @ w) * w
    else:
        ua0 = _as_vec3(u_axis, "u_axis")
        nu = _norm3(ua0)
        ua = ua0 / nu if nu > 1e-12 else ua0
        uu = ua - (ua @ w) * w
        if not nu > 1e-12 or math.sqrt(float(uu @ uu)) <= 1e-9:
            raise InvalidGeometry(
                f"u_axis must be nonzero and not parallel to {axis_name}, got {ua0.tolist()}",
                name="u_axis",
                value=u_axis,
            )
    u = uu / math.sqrt(float(uu @ uu))
    v = np.cross(w, u)
    return u, v, w


def _norm3(a: np.ndarray) -> float:
    """‖a‖ without overflow or underflow of the squares (an axis of 1e300 is a direction too)."""
    s = float(np.max(np.abs(a)))
    if not (s > 0.0 and math.isfinite(s)):
        return s
    b = a / s
    return s * math.sqrt(float(b @ b))


def _as_vec3(value: Any, name: str) -> np.ndarray:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidGeometry(
            f"{name} must be numeric, got {value!r}", name=name, value=value
        ) from exc
    if a.shape != (3,):
        raise InvalidGeometry(
            f"{name} must have shape (3,), got shape {a.shape}", name=name, value=value
        )
    if not np.all(np.isfinite(a)):
        raise InvalidGeometry(f"{name} must be finite, got {a.tolist()}", name=name, value=value)
    return a


def as_radius(value: Any, name: str = "radius") -> float:
    """A finite radius > 0 [m]."""
    try:
        r = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidGeometry(
            f"{name} must be a number, got {value!r}", name=name, value=value
        ) from exc
    if not (math.isfinite(r) and r > 0.0):
        raise InvalidGeometry(
            f"{name} must be finite and > 0, got {value!r}", name=name, value=value
        )
    return r


# ----------------------------------------------------------------------------- Python surfaces
EvalFn = Callable[[float, float], tuple[float, ...]]
"""Order-2 evaluator (t1, t2) -> 18 floats: σ, σ_1, σ_2, σ_11, σ_12, σ_22 (3 each)."""


def projection_from_res(res: np.ndarray) -> SurfaceProjection:
    """:class:`SurfaceProjection` (views) from a kernel result vector (RES_SIZE,)."""
    r = res.tolist()
    return _new_tuple(
        SurfaceProjection,
        (res[0:2], res[2:5], r[8], res[5:8], r[9], r[10], res[11:15].reshape(2, 2), r[15] == 0.0),
    )


_new_tuple = tuple.__new__


def _euclid(y: np.ndarray, proj: SurfaceProjection) -> float:
    d = y - proj.point
    return math.sqrt(float(d @ d))


# ----------------------------------------------------------------------------- base class
class Surface:
    """Abstract regular surface σ_t(θ) of class C³ (paper Sec. II-A.1).

    A user surface subclasses this, calls ``super().__init__(domain, closed, orientation)`` and
    implements :meth:`derivatives`; projection, the KD-tree global search (on a grid over the
    domain, which must then be finite) and :meth:`check_regular` come for free. The built-in
    surfaces are backed by numba kernels (``_kind >= 0``). A surface given by Python callables
    runs the same compiled Newton (:func:`~vfix.geometry._surface_kernels.newton_with`) with an
    evaluator that calls back into Python for its order-2 evaluation (:meth:`derivatives`, or
    ``_eval2``, 18 floats, if the subclass gives one; :mod:`vfix.geometry._py_surface`).
    Cost: ~3× a compiled kind per warm projection (e.g. ~12 µs for
    :class:`~vfix.geometry.GraphSurface` callables vs ~4 µs for its ``polynomial`` form on the
    bench machine): ~0.5 µs per callback (about 3 per warm projection) plus the user's
    evaluations; the first projection in a process loads (after a source change: compiles)
    that kernel.
    Optional speed-ups: ``points`` (vectorized σ), ``_eval2``, ``_global_search``.

    Args:
        domain: parameter box (2, 2) [[lo1, hi1], [lo2, hi2]], ±inf for unbounded directions;
            for a closed direction the period is ``hi - lo`` (must be finite).
        closed: wrap-around per direction.
        orientation: σ_r, an :class:`Orientation` (k = 2), 3 ZYX Euler angles [rad] (constant)
            or None.

    Attributes:
        k: manifold dimension, 2.
        domain: parameter box [[lo1, hi1], [lo2, hi2]], (2, 2).
        closed: (closed1, closed2).
        orientation: σ_r(θ) (an :class:`Orientation` with k = 2) or None.
    """

    k = 2
    _kind = -1
    _grid_n = 48
    _n_seeds = 6

    def __init__(
        self,
        domain: Any,
        closed: tuple[bool, bool] = (False, False),
        orientation: Any = None,
    ) -> None:
        d = as_domain(domain)
        self.closed = (bool(closed[0]), bool(closed[1]))
        for i in range(2):
            if self.closed[i] and not np.all(np.isfinite(d[i])):
                raise InvalidGeometry(
                    f"a closed direction needs a finite period, got domain row {i} = "
                    f"{d[i].tolist()}",
                    name="domain",
                    value=d,
                )
        d.setflags(write=False)
        self.domain = d
        self._box = (float(d[0, 0]), float(d[0, 1]), float(d[1, 0]), float(d[1, 1]))
        # the kernels' header record (kern.SURFACE_HEADER): domain box and closed flags
        self._hdr = kern.surface_header(self._box, self.closed)
        self.orientation = as_orientation(orientation)
        self._tree: Any = None
        self._grid_theta: np.ndarray | None = None

    # -- kernel plumbing (kernel-backed subclasses call this from __init__)
    def _set_kernel(self, kind: int, data: np.ndarray) -> None:
        # prm = the words of the kern.SURFACE_HEADER record, then the kind's (kern.pack_params)
        # (kept writable: a read-only array is a different numba type and would compile the
        # kernels a second time)
        prm = np.ascontiguousarray(
            np.concatenate([self._hdr, np.asarray(data, np.float64).ravel()])
        )
        self._kind = int(kind)
        self._prm = prm
        self._bounds = np.array(self._box, dtype=np.float64)
        self._jet = np.empty((15, 3))
        self._wk = np.empty(kern.WK_SIZE)

    # -- evaluation
    def derivatives(self, theta: Any) -> SurfaceJet:
        """σ and its derivatives up to third order at ``theta`` (2,). See :class:`SurfaceJet`."""
        if self._kind < 0:  # pragma: no cover - interface
            raise NotImplementedError(f"{type(self).__name__} must implement derivatives()")
        th = as_theta(theta, "theta")
        jet = np.empty((15, 3))
        kern.eval_jet(self._prm, self._kind, float(th[0]), float(th[1]), 3, jet, self._wk)
        return jet_to_surface_jet(jet)

    def jet_array(self, theta: Any, order: int = 3) -> np.ndarray:
        """σ and derivatives as the packed (15, 3) array of ``_surface_kernels`` (rows 0: σ,
        1–2: σ_i, 3 + 2i + j: σ_ij, 7 + 4i + 2j + k: σ_ijk)."""
        if self._kind >= 0:
            th = as_theta(theta, "theta")
            jet = np.empty((15, 3))
            kern.eval_jet(self._prm, self._kind, float(th[0]), float(th[1]), order, jet, self._wk)
            return jet
        return surface_jet_to_array(self.derivatives(theta))

    def _jet_packed(self, theta: np.ndarray) -> np.ndarray:
        """Order-3 jet at θ as the packed (15, 3) array (hot path of the SFC coordinates for
        Python surfaces; subclasses may override with a faster evaluation)."""
        return surface_jet_to_array(self.derivatives(theta))

    def point_at(self, theta: Any) -> np.ndarray:
        """σ(θ), (3,) [m]."""
        if self._kind >= 0:
            th = as_theta(theta, "theta")
            kern.eval_jet(self._prm, self._kind, float(th[0]), float(th[1]), 0, self._jet, self._wk)
            return self._jet[0].copy()
        return self.derivatives(theta).p

    def normal_at(self, theta: Any) -> np.ndarray:
        """e_⊥(θ) = σ_θ1 × σ_θ2 / ‖σ_θ1 × σ_θ2‖, (3,).

        Raises:
            InvalidGeometry: if the parametrization is singular at θ (σ_θ1 × σ_θ2 = 0).
        """
        if self._kind >= 0:
            th = as_theta(theta, "theta")
            kern.eval_jet(self._prm, self._kind, float(th[0]), float(th[1]), 1, self._jet, self._wk)
            d1 = self._jet[1:3]
        else:
            d1 = self.derivatives(theta).d1
        c = np.cross(d1[0], d1[1])
        nc = math.sqrt(float(c @ c))
        scale = float(d1[0] @ d1[0]) + float(d1[1] @ d1[1])
        if not nc > 1e-12 * scale or not math.isfinite(nc):
            raise InvalidGeometry(
                f"{type(self).__name__} is not regular at theta = {np.asarray(theta).tolist()}: "
                f"|sigma_1 x sigma_2| = {nc:.3g}",
                name="theta",
                value=theta,
            )
        return c / nc

    def points(self, thetas: Any) -> np.ndarray:
        """σ at many parameters: ``thetas`` (m, 2) -> (m, 3) [m]."""
        th = np.ascontiguousarray(np.asarray(thetas, dtype=np.float64).reshape(-1, 2))
        if self._kind >= 0:
            jets = np.empty((th.shape[0], 15, 3))
            kern.eval_jets(self._prm, self._kind, th, 0, jets)
            return jets[:, 0].copy()
        out = np.empty((th.shape[0], 3))
        for i in range(th.shape[0]):
            out[i] = self.derivatives(th[i]).p
        return out

    # -- regularity
    def check_regular(self, thetas: Any = None, rel_tol: float = 1e-9) -> None:
        """Raise :class:`InvalidGeometry` if σ_θ1 × σ_θ2 vanishes (or σ is not finite) at any of
        ``thetas`` (m, 2); default: a 16 × 16 grid over the finite part of the domain.

        "Vanishes" means ‖σ_θ1 × σ_θ2‖ <= rel_tol·(‖σ_θ1‖² + ‖σ_θ2‖²): this catches parallel
        tangents as well as a single vanishing tangent (pole, collapsed edge)."""
        th = self._regularity_grid(16) if thetas is None else np.asarray(thetas, float)
        th = np.ascontiguousarray(th.reshape(-1, 2))
        if self._kind >= 0:
            jets = np.empty((th.shape[0], 15, 3))
            kern.eval_jets(self._prm, self._kind, th, 1, jets)
            d1 = jets[:, 1:3]
        else:
            d1 = np.array([self.derivatives(t).d1 for t in th])
        c = np.cross(d1[:, 0], d1[:, 1])
        nc = np.linalg.norm(c, axis=1)
        scale = np.sum(d1[:, 0] ** 2, axis=1) + np.sum(d1[:, 1] ** 2, axis=1)
        bad = ~np.isfinite(nc) | ~np.isfinite(scale) | ~(nc > rel_tol * scale)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise InvalidGeometry(
                f"{type(self).__name__} is not regular: |sigma_1 x sigma_2| = {nc[i]:.3g} "
                f"(|sigma_1|^2 + |sigma_2|^2 = {scale[i]:.3g}) at theta = {th[i].tolist()}; a "
                "regular parametrization needs sigma_1 x sigma_2 != 0",
                name="theta",
                value=th[i],
            )

    def _regularity_grid(self, n: int) -> np.ndarray:
        box = self._finite_box()
        a = np.linspace(box[0, 0], box[0, 1], n)
        b = np.linspace(box[1, 0], box[1, 1], n)
        A, B = np.meshgrid(a, b, indexing="ij")
        return np.column_stack([A.ravel(), B.ravel()])

    def _finite_box(self, margin: float = 1.0) -> np.ndarray:
        """The domain with infinite bounds replaced by the other bound ∓ ``margin`` (or ±margin)."""
        box = np.array(self.domain, dtype=float)
        for i in range(2):
            lo, hi = box[i]
            if not math.isfinite(lo) and not math.isfinite(hi):
                box[i] = (-margin, margin)
            elif not math.isfinite(lo):
                box[i, 0] = hi - 2.0 * margin
            elif not math.isfinite(hi):
                box[i, 1] = lo + 2.0 * margin
        return box

    def _search_box(self) -> np.ndarray:
        """Finite parameter box for sampling (the domain; subclasses replace infinite rows)."""
        if not np.all(np.isfinite(self.domain)):
            raise ProjectionError(
                f"{type(self).__name__} has an unbounded domain {self.domain.tolist()} and no "
                "global search; give a bounded domain or a warm start theta0"
            )
        return np.array(self.domain, dtype=float)

    # -- projection
    def closest_point(self, y: Any, theta0: Any = None) -> SurfaceProjection:
        """Closest point θ* of (4) for the point ``y`` (3,) [m].

        Args:
            y: query point (3,) [m].
            theta0: warm start (2,) (θ* of the previous sample); None: global search.

        Returns:
            :class:`SurfaceProjection` (θ*, σ(θ*), signed ξ1, e_⊥, β1, β2, H, feasible).

        Raises:
            ConfigurationError: ``y`` or ``theta0`` has a wrong shape or is not finite.
            ProjectionError: neither the warm start nor the global search converged.
        """
        y = as_query_point(y)
        if theta0 is None:
            return self._cold(y)
        th = as_theta(theta0)
        if self._kind >= 0:
            res = np.empty(kern.RES_SIZE)
            status = kern.project(
                self._prm, self._kind, y, th, self._bounds, MAX_ITER, res, self._jet, self._wk
            )
            if status <= kern.PINNED:
                return projection_from_res(res)
            if status == kern.NONFINITE:
                self._raise_nonfinite(y, th)
        else:
            status, proj = self._local_py(y, th, self._box)
            if status <= kern.PINNED:
                return proj
            if status == kern.NONFINITE:
                self._raise_nonfinite(y, th)
        logger.debug("warm start from %s did not converge for y = %s; global search", th, y)
        return self._cold(y)

    def _raise_nonfinite(self, y: np.ndarray, th: np.ndarray) -> None:
        if not np.all(np.isfinite(y)):
            raise ConfigurationError(f"y must be finite, got {y.tolist()}", name="y", value=y)
        if not np.all(np.isfinite(th)):
            raise ConfigurationError(
                f"theta0 must be finite, got {th.tolist()}", name="theta0", value=th
            )
        raise InvalidGeometry(
            f"{type(self).__name__} evaluates to a non-finite point near theta = {th.tolist()}",
            name="theta",
            value=th,
        )

    def _eval2(self, t1: float, t2: float) -> tuple[float, ...]:
        """Order-2 evaluation (18 floats, see :data:`EvalFn`) that the compiled projection of
        a surface without a kernel calls back (:mod:`vfix.geometry._py_surface`; generic: from
        :meth:`derivatives`)."""
        j = self.derivatives(np.array((t1, t2)))
        return (*j.p.tolist(), *j.d1.ravel().tolist(), *j.d2[0, 0].tolist(),
                *j.d2[0, 1].tolist(), *j.d2[1, 1].tolist())  # fmt: skip

    def _local_py(
        self, y: np.ndarray, th: np.ndarray, box: tuple[float, float, float, float]
    ) -> tuple[int, SurfaceProjection | None]:
        """:meth:`_local` for a surface without a kernel: the compiled Newton with the
        evaluation called back in Python (:func:`vfix.geometry._py_surface.project`)."""
        y0, y1, y2 = float(y[0]), float(y[1]), float(y[2])
        if not (math.isfinite(y0) and math.isfinite(y1) and math.isfinite(y2)):
            return kern.NONFINITE, None
        t1, t2 = float(th[0]), float(th[1])
        if not (math.isfinite(t1) and math.isfinite(t2)):
            return kern.NONFINITE, None
        res = np.empty(kern.RES_SIZE)
        st = _py_surface.project(self, y0, y1, y2, t1, t2, box, MAX_ITER, np.empty((15, 3)), res)
        if st == kern.NONFINITE or not math.isfinite(res[8]):
            return kern.NONFINITE, None
        return st, projection_from_res(res)

    def _local(
        self, y: np.ndarray, th: np.ndarray, box: tuple[float, float, float, float] | None = None
    ) -> tuple[int, SurfaceProjection | None]:
        """Local projection from ``th`` with Newton restricted to ``box`` (default: the domain).

        Returns (status, result). Status and ``feasible`` always refer to the whole domain, so a
        result on the edge of a smaller ``box`` is only a candidate for a global search.
        """
        if box is None:
            box = self._box
        if self._kind >= 0:
            res = np.empty(kern.RES_SIZE)
            st = kern.project(
                self._prm, self._kind, y, th, np.array(box), MAX_ITER, res, self._jet, self._wk
            )
            if st == kern.NONFINITE or st == kern.NOT_CONVERGED:
                return int(st), None
            return int(st), projection_from_res(res)
        return self._local_py(y, th, box)

    # -- global search
    def _cold(self, y: np.ndarray) -> SurfaceProjection:
        if not np.all(np.isfinite(y)):
            raise ConfigurationError(f"y must be finite, got {y.tolist()}", name="y", value=y)
        best = self._global_search(y)
        if best is None:
            raise ProjectionError(
                f"closest-point search on {type(self).__name__} did not converge for "
                f"y = {y.tolist()}"
            )
        return best

    def _global_search(self, y: np.ndarray) -> SurfaceProjection | None:
        """Default global search: KD-tree seeds on a sample grid + Newton from each."""
        return self._best_of(y, self._grid_seeds(y))

    def _best_of(
        self,
        y: np.ndarray,
        seeds: np.ndarray,
        box: tuple[float, float, float, float] | None = None,
        best: SurfaceProjection | None = None,
    ) -> SurfaceProjection | None:
        """Newton from every seed (m, 2); the converged result closest to ``y`` (feasible
        results win ties within 1e-12 m)."""
        bd = _euclid(y, best) if best is not None else _INF
        for s in np.asarray(seeds, dtype=float).reshape(-1, 2):
            st, proj = self._local(y, np.ascontiguousarray(s), box)
            if proj is None or st == kern.NOT_CONVERGED:
                continue
            d = _euclid(y, proj)
            if d < bd - 1e-12 or (abs(d - bd) <= 1e-12 and proj.feasible and not best.feasible):
                best, bd = proj, d
        return best

    def _grid_seeds(self, y: np.ndarray, k: int | None = None) -> np.ndarray:
        tree, grid = self._kdtree()
        k = self._n_seeds if k is None else k
        _, idx = tree.query(y, k=min(k, grid.shape[0]))
        return grid[np.atleast_1d(idx)]

    def _kdtree(self) -> tuple[Any, np.ndarray]:
        if self._tree is None:
            from scipy.spatial import cKDTree

            grid = self._sample_thetas()
            pts = self.points(grid)
            ok = np.all(np.isfinite(pts), axis=1)
            self._grid_theta = grid[ok]
            self._tree = cKDTree(pts[ok])
        return self._tree, self._grid_theta

    def _sample_thetas(self) -> np.ndarray:
        """Sample parameters for the KD-tree (default: ``_grid_n``² grid on the search box;
        closed directions without the duplicate end point)."""
        box = self._search_box()
        axes = []
        for i in range(2):
            if self.closed[i]:
                axes.append(np.linspace(box[i, 0], box[i, 1], self._grid_n, endpoint=False))
            else:
                axes.append(np.linspace(box[i, 0], box[i, 1], self._grid_n))
        A, B = np.meshgrid(axes[0], axes[1], indexing="ij")
        return np.column_stack([A.ravel(), B.ravel()])

    def __repr__(self) -> str:
        return f"{type(self).__name__}(domain={self.domain.tolist()}, closed={self.closed})"


def jet_to_surface_jet(jet: np.ndarray) -> SurfaceJet:
    """:class:`SurfaceJet` views of a packed (15, 3) jet."""
    return SurfaceJet(jet[0], jet[1:3], jet[3:7].reshape(2, 2, 3), jet[7:15].reshape(2, 2, 2, 3))


def surface_jet_to_array(j: SurfaceJet) -> np.ndarray:
    """Packed (15, 3) jet from a :class:`SurfaceJet`."""
    jet = np.empty((15, 3))
    jet[0] = j.p
    jet[1:3] = j.d1
    jet[3:7] = np.asarray(j.d2).reshape(4, 3)
    jet[7:15] = np.asarray(j.d3).reshape(8, 3)
    return jet
