"""Numba kernels behind the built-in surfaces (private).

Everything that runs once per control sample lives here, compiled with
``@njit(cache=True, error_model="numpy")``: a division by zero gives inf/NaN, which the status
codes report (NONFINITE, NOT_CONVERGED), as on the pure-Python path, instead of raising
ZeroDivisionError inside the control loop (issue 11):

* ``eval_jet``: σ and its θ-derivatives up to third order for every built-in surface kind,
  written into a ``(15, 3)`` *jet* array with rows

  ====  ==========================================================
  0     σ
  1, 2  σ_θ1, σ_θ2
  3..6  σ_θiθj at row ``3 + 2 i + j``
  7..14 σ_θiθjθk at row ``7 + 4 i + 2 j + k``
  ====  ==========================================================

* ``newton``: the safeguarded Newton method for the closest-point problem (4),
  f = ½‖y − σ(θ)‖², H_ij = σ_iᵀσ_j − σ_ijᵀ(y − σ) (the Hessian of (5)–(6)); Armijo
  backtracking, Gauss–Newton fall-back when H is not positive definite, a step along the most
  negative curvature at stationary points that are not minima (saddle/maximum, e.g. y beyond
  the centre of curvature on the normal line of θ0), projection onto the box domain with an
  active set, wrap-around of closed directions.
* ``project``: closed forms (plane, sphere, cylinder) or ``newton``, then :func:`fill_result`.
* ``coords_core`` / ``surface_step``: the SFC coordinates (7)–(13) and J̇̂q̇ (needs σ_ijk),
  into a :func:`surface_sample_dtype` record, with the state in a :data:`SURFACE_STATE`
  record (both read and written by field name).

All surface data are packed into one float64 vector ``prm`` (one argument, cheap to pass): the
words of a :data:`SURFACE_HEADER` record (the domain box and the closed flags), then those of
the kind's parameter record (:data:`PLANE_PARAMS` … :data:`BSPLINE_PARAMS`), then the kind's
arrays, if any (revolution, polynomial graph, B-spline). :func:`pack_params` writes them by
field name; the kernels read them back by field name (:func:`header`, ``_plane(prm)``, …).
"""

from __future__ import annotations

import enum
import functools
import math

import numpy as np
from numba import njit

# surface kinds
PLANE = 0
SPHERE = 1
CYLINDER = 2
PARABOLOID = 3
BSPLINE = 4
REVOLUTION = 5
POLY_GRAPH = 6

_F8 = np.float64
_V3 = (_F8, (3,))

SURFACE_HEADER = np.dtype(
    [
        ("lo1", _F8),  # the domain box [lo1, hi1] × [lo2, hi2] (±inf: unbounded)
        ("hi1", _F8),
        ("lo2", _F8),
        ("hi2", _F8),
        ("closed1", _F8),  # 1.0: θ1 is periodic (wraps in [lo1, hi1)), 0.0: not
        ("closed2", _F8),  # 1.0: θ2 is periodic, 0.0: not
    ]
)
"""The first words of every ``prm``: the domain and the closed flags (:func:`header`)."""

HDR = SURFACE_HEADER.itemsize // 8
"""Number of float64 words of :data:`SURFACE_HEADER` (where the kind's parameters start)."""

PLANE_PARAMS = np.dtype([("origin", *_V3), ("u", *_V3), ("v", *_V3), ("normal", *_V3)])
"""Plane σ = origin + θ1 u + θ2 v; (u, v, normal) orthonormal, right-handed."""
SPHERE_PARAMS = np.dtype(
    [("center", *_V3), ("radius", _F8), ("u", *_V3), ("v", *_V3), ("pole_axis", *_V3)]
)
"""Sphere of ``radius`` [m]: θ1 the longitude from u towards v, θ2 the latitude towards the pole."""
CYLINDER_PARAMS = np.dtype(
    [("point", *_V3), ("radius", _F8), ("u", *_V3), ("v", *_V3), ("axis", *_V3)]
)
"""Cylinder about the line ``point`` + t·axis: θ1 the arc length around, θ2 the height."""
PARABOLOID_PARAMS = np.dtype([("apex", *_V3), ("a", _F8), ("u", *_V3), ("v", *_V3), ("axis", *_V3)])
"""Paraboloid σ = apex + θ1 u + θ2 v + a (θ1² + θ2²) axis (a [1/m])."""
REVOLUTION_PARAMS = np.dtype(
    [("axis_point", *_V3), ("u", *_V3), ("v", *_V3), ("axis", *_V3), ("n_breaks", _F8)]
)
"""Surface of revolution about ``axis`` (θ1 the angle, θ2 the height); followed in ``prm`` by
the profile r(z), a cubic spline: its breaks (n_breaks,) and coefficients (4, n_breaks − 1)
(scipy ``CubicSpline.c``, highest power first)."""
POLY_GRAPH_PARAMS = np.dtype([("origin", *_V3), ("nx", _F8), ("ny", _F8)])
"""Polynomial graph σ = origin + [θ1, θ2, Σ_ij c_ij θ1^i θ2^j]; followed in ``prm`` by c
(nx, ny), row-major."""
BSPLINE_PARAMS = np.dtype([("nu", _F8), ("nv", _F8)])
"""Bicubic B-spline with nu × nv control points; followed in ``prm`` by the clamped knot vectors
(nu + 4,), (nv + 4,) and the control points (nu, nv, 3)."""


def pack_params(dtype: np.dtype, **fields) -> np.ndarray:
    """The float64 words of one ``dtype`` record (a header or a kind's parameters) with
    ``fields`` set by name (plain Python, called at construction)."""
    rec = np.zeros(1, dtype=dtype)
    for name, value in fields.items():
        rec[name] = value
    return rec.view(np.float64).copy()


def surface_header(box: tuple[float, float, float, float], closed: tuple[bool, bool]) -> np.ndarray:
    """The words (6,) of the :data:`SURFACE_HEADER` record of the domain box
    ``(lo1, hi1, lo2, hi2)`` and the closed flags (plain Python)."""
    lo1, hi1, lo2, hi2 = box
    return pack_params(
        SURFACE_HEADER, lo1=lo1, hi1=hi1, lo2=lo2, hi2=hi2,
        closed1=1.0 if closed[0] else 0.0, closed2=1.0 if closed[1] else 0.0,
    )  # fmt: skip


def _words(dtype: np.dtype) -> int:
    return dtype.itemsize // 8


_PLANE_END = HDR + _words(PLANE_PARAMS)
_SPHERE_END = HDR + _words(SPHERE_PARAMS)
_CYLINDER_END = HDR + _words(CYLINDER_PARAMS)
_PARABOLOID_END = HDR + _words(PARABOLOID_PARAMS)
_REVOLUTION_END = HDR + _words(REVOLUTION_PARAMS)
_POLY_GRAPH_END = HDR + _words(POLY_GRAPH_PARAMS)
_BSPLINE_END = HDR + _words(BSPLINE_PARAMS)


class SurfaceStatus(enum.IntEnum):
    """Result of a surface projection (4) and of a coordinates step (:func:`surface_step`)."""

    OK = 0  # converged, inside the feasible neighbourhood (6)
    INFEASIBLE = 1  # converged, but β <= 0 (H not positive definite) or a degenerate normal
    PINNED = 2  # converged to a point on the edge of a bounded domain
    NOT_CONVERGED = 3  # Newton did not converge (a step: nothing but the status written)
    NONFINITE = 4  # the query point (or the surface evaluation, or an input) is not finite


# module-level ints for the kernels (numba folds them as constants)
OK = int(SurfaceStatus.OK)
INFEASIBLE = int(SurfaceStatus.INFEASIBLE)
PINNED = int(SurfaceStatus.PINNED)
NOT_CONVERGED = int(SurfaceStatus.NOT_CONVERGED)
NONFINITE = int(SurfaceStatus.NONFINITE)

RES_SIZE = 16
"""Layout of a projection result: θ (2), σ (3), e_⊥ (3), ξ1, β1, β2, H (4, row-major), status."""

STEP_TOL = 1e-10
"""Newton stops when the metric length ‖Σ Δθ‖ of the next step is below this [m]."""
QUAD_TOL = 1e-6
"""Below this step length [m] a full Newton step (H positive definite, not clamped) is taken
without line search: the error after it is O(κ·step²), verified by the next iteration."""
EPS_PD = 1e-10
"""H counts as positive definite when H11 > EPS_PD·G11 and det H > EPS_PD·det G (G = ΣᵀΣ)."""
MAX_ITER = 100
WK_SIZE = 160

# the SFC coordinates of one sample and the state between samples, as named records

SURFACE_STATE = np.dtype(
    [
        ("theta", _F8, (2,)),  # θ*_{k−1}: the warm start of the next projection (4)
        ("eta", _F8, (2,)),  # η_k: returned by the next step, then η_{k+1} = η_k + T_s η̇_k (7)
        ("dt", _F8),  # sample time T_s [s] of the η integrator
    ]
)
"""The state a :class:`~vfix.control.surface_coordinates.SurfaceCoordinates` keeps between
samples (the warm-start flag stays in Python: a cold start is a Python global search)."""


@functools.cache
def surface_sample_dtype(n: int) -> np.dtype:
    """The SFC coordinates of one sample, (7)–(13), for a J with n columns.

    Field names are those of :class:`~vfix.control.manifold_state.ManifoldState` (and of
    :func:`vfix.geometry._curve_kernels.path_sample_dtype` for the common ones). With
    Σ = [σ_θ1 σ_θ2], r = y_t − σ(θ*) and H = ΣᵀΣ − [σ_θiθjᵀ r] (5). All fields are float64.
    """
    return np.dtype(
        [
            ("theta", _F8, (2,)),  # θ* (4)
            ("point", _F8, (3,)),  # σ(θ*) [m]
            ("frame", _F8, (3, 3)),  # columns t1 = σ_θ1/‖σ_θ1‖, t2 = e_⊥ × t1, e_⊥
            ("eta", _F8, (2,)),  # η [m], integrated by explicit Euler (7)
            ("xi", _F8, (1,)),  # ξ1 = e_⊥ᵀ r [m] (9)
            ("y_hat_dot", _F8, (6,)),  # L_s ẏ = [η̇ (2); ξ̇1; ẏ_r (3)] (10)–(12)
            ("E", _F8, (3, 3)),  # E_s = [∇g (8); e_⊥ᵀ]: [η̇; ξ̇1] = E_s ẏ_t
            ("Jdot_hat_qdot", _F8, (6,)),  # J̇̂_s q̇ = L̇_s ẏ + L_s J̇q̇
            ("beta", _F8, (2,)),  # [β1, β2] = [H11, det H] (6a)–(6b)
            ("feasible", _F8),  # 1.0 iff status OK, else 0.0
            ("status", _F8),  # SurfaceStatus of the sample
            ("margin", _F8, (4,)),  # distances to the edges [lo1, lo2, hi1, hi2] [m]
            ("dmap", _F8, (2, 2)),  # η increments -> edge coordinates of ``margin``
            ("J_hat", _F8, (6, n)),  # Ĵ_s = L_s J, L_s = blockdiag(E_s, I3) (13)
        ]
    )


# ----------------------------------------------------------------------------- prm records
@njit(cache=True, error_model="numpy", inline="always")
def header(prm):
    """The :data:`SURFACE_HEADER` record of ``prm`` (a view)."""
    return prm[:HDR].view(SURFACE_HEADER)[0]


@njit(cache=True, error_model="numpy", inline="always")
def _plane(prm):
    return prm[HDR:_PLANE_END].view(PLANE_PARAMS)[0]


@njit(cache=True, error_model="numpy", inline="always")
def _sphere(prm):
    return prm[HDR:_SPHERE_END].view(SPHERE_PARAMS)[0]


@njit(cache=True, error_model="numpy", inline="always")
def _cylinder(prm):
    return prm[HDR:_CYLINDER_END].view(CYLINDER_PARAMS)[0]


@njit(cache=True, error_model="numpy", inline="always")
def _paraboloid(prm):
    return prm[HDR:_PARABOLOID_END].view(PARABOLOID_PARAMS)[0]


@njit(cache=True, error_model="numpy", inline="always")
def _revolution(prm):
    """The :data:`REVOLUTION_PARAMS` record, the profile's breaks (m,) and coefficients
    (4, m − 1)."""
    rp = prm[HDR:_REVOLUTION_END].view(REVOLUTION_PARAMS)[0]
    m = int(rp.n_breaks)
    breaks = prm[_REVOLUTION_END : _REVOLUTION_END + m]
    coef = prm[_REVOLUTION_END + m : _REVOLUTION_END + m + 4 * (m - 1)].reshape((4, m - 1))
    return rp, breaks, coef


@njit(cache=True, error_model="numpy", inline="always")
def _poly_graph(prm):
    """The :data:`POLY_GRAPH_PARAMS` record and the coefficients c (nx, ny)."""
    gp = prm[HDR:_POLY_GRAPH_END].view(POLY_GRAPH_PARAMS)[0]
    nx = int(gp.nx)
    ny = int(gp.ny)
    return gp, prm[_POLY_GRAPH_END : _POLY_GRAPH_END + nx * ny].reshape((nx, ny))


@njit(cache=True, error_model="numpy", inline="always")
def _bspline(prm):
    """nu, nv, the knot vectors (nu + 4,), (nv + 4,) and the control points (nu, nv, 3)."""
    bp = prm[HDR:_BSPLINE_END].view(BSPLINE_PARAMS)[0]
    nu = int(bp.nu)
    nv = int(bp.nv)
    uo = _BSPLINE_END
    vo = uo + nu + 4
    po = vo + nv + 4
    return nu, nv, prm[uo:vo], prm[vo:po], prm[po : po + 3 * nu * nv].reshape((nu, nv, 3))


# ----------------------------------------------------------------------------- helpers
# Note: integer and boolean *literals* passed to another jitted function make numba compile a
# separate specialization (Literal[int](2), ...) of the whole callee tree. Internal calls
# therefore pass np.int64(...) or variables, never bare literals.
@njit(cache=True, error_model="numpy")
def _sym(jet, order):
    """Copy the unique mixed partials into the symmetric rows of the jet."""
    if order >= 2:
        for q in range(3):
            jet[5, q] = jet[4, q]
    if order >= 3:
        for q in range(3):
            jet[9, q] = jet[8, q]
            jet[11, q] = jet[8, q]
            jet[12, q] = jet[10, q]
            jet[13, q] = jet[10, q]


# ----------------------------------------------------------------------------- surfaces
@njit(cache=True, error_model="numpy")
def _eval_plane(prm, t1, t2, order, jet):
    pl = _plane(prm)
    o = pl.origin
    u = pl.u
    v = pl.v
    for q in range(3):
        jet[0, q] = o[q] + t1 * u[q] + t2 * v[q]
    if order >= 1:
        for q in range(3):
            jet[1, q] = u[q]
            jet[2, q] = v[q]
    if order >= 2:
        jet[3:7, :] = 0.0
    if order >= 3:
        jet[7:15, :] = 0.0


@njit(cache=True, error_model="numpy")
def _eval_sphere(prm, t1, t2, order, jet):
    # θ1 = longitude φ, θ2 = latitude λ; A = cφ u + sφ v, B = -sφ u + cφ v, e = cλ A + sλ w
    sph = _sphere(prm)
    c = sph.center
    R = sph.radius
    u = sph.u
    v = sph.v
    w = sph.pole_axis
    cp, sp = math.cos(t1), math.sin(t1)
    cl, sl = math.cos(t2), math.sin(t2)
    for q in range(3):
        A = cp * u[q] + sp * v[q]
        B = -sp * u[q] + cp * v[q]
        jet[0, q] = c[q] + R * (cl * A + sl * w[q])
        if order >= 1:
            jet[1, q] = R * cl * B
            jet[2, q] = R * (-sl * A + cl * w[q])
        if order >= 2:
            jet[3, q] = -R * cl * A
            jet[4, q] = -R * sl * B
            jet[6, q] = -R * (cl * A + sl * w[q])
        if order >= 3:
            jet[7, q] = -R * cl * B
            jet[8, q] = R * sl * A
            jet[10, q] = -R * cl * B
            jet[14, q] = R * (sl * A - cl * w[q])
    _sym(jet, order)


@njit(cache=True, error_model="numpy")
def _eval_cylinder(prm, t1, t2, order, jet):
    # θ1 = arc length around (φ = θ1/R), θ2 = height along w
    cyl = _cylinder(prm)
    p0 = cyl.point
    R = cyl.radius
    u = cyl.u
    v = cyl.v
    w = cyl.axis
    phi = t1 / R
    cp, sp = math.cos(phi), math.sin(phi)
    for q in range(3):
        A = cp * u[q] + sp * v[q]
        B = -sp * u[q] + cp * v[q]
        jet[0, q] = p0[q] + R * A + t2 * w[q]
        if order >= 1:
            jet[1, q] = B
            jet[2, q] = w[q]
        if order >= 2:
            jet[3, q] = -A / R
            jet[4, q] = 0.0
            jet[6, q] = 0.0
        if order >= 3:
            jet[7, q] = -B / (R * R)
            jet[8, q] = 0.0
            jet[10, q] = 0.0
            jet[14, q] = 0.0
    _sym(jet, order)


@njit(cache=True, error_model="numpy")
def _eval_paraboloid(prm, t1, t2, order, jet):
    # σ = apex + θ1 u + θ2 v + a (θ1² + θ2²) w
    par = _paraboloid(prm)
    ap = par.apex
    a = par.a
    u = par.u
    v = par.v
    w = par.axis
    h = a * (t1 * t1 + t2 * t2)
    for q in range(3):
        jet[0, q] = ap[q] + t1 * u[q] + t2 * v[q] + h * w[q]
        if order >= 1:
            jet[1, q] = u[q] + 2.0 * a * t1 * w[q]
            jet[2, q] = v[q] + 2.0 * a * t2 * w[q]
        if order >= 2:
            jet[3, q] = 2.0 * a * w[q]
            jet[4, q] = 0.0
            jet[6, q] = 2.0 * a * w[q]
    if order >= 3:
        jet[7:15, :] = 0.0
    _sym(jet, order)


@njit(cache=True, error_model="numpy")
def _eval_revolution(prm, t1, t2, order, jet):
    # θ1 = angle φ about w, θ2 = z along w; profile r(z) = cubic spline (x breaks, c coeffs)
    rv, x, k = _revolution(prm)
    c0 = rv.axis_point
    u = rv.u
    v = rv.v
    w = rv.axis
    nseg = x.shape[0] - 1
    # interval search (binary), extrapolating with the end pieces
    lo = 0
    hi = nseg - 1
    if t2 >= x[hi]:
        i = hi
    else:
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if x[mid] <= t2:
                lo = mid
            else:
                hi = mid - 1
        i = lo
    dz = t2 - x[i]
    k0 = k[0, i]
    k1 = k[1, i]
    k2 = k[2, i]
    k3 = k[3, i]
    r = ((k0 * dz + k1) * dz + k2) * dz + k3
    r1 = (3.0 * k0 * dz + 2.0 * k1) * dz + k2
    r2 = 6.0 * k0 * dz + 2.0 * k1
    r3 = 6.0 * k0
    cp, sp = math.cos(t1), math.sin(t1)
    for q in range(3):
        A = cp * u[q] + sp * v[q]
        B = -sp * u[q] + cp * v[q]
        jet[0, q] = c0[q] + r * A + t2 * w[q]
        if order >= 1:
            jet[1, q] = r * B
            jet[2, q] = r1 * A + w[q]
        if order >= 2:
            jet[3, q] = -r * A
            jet[4, q] = r1 * B
            jet[6, q] = r2 * A
        if order >= 3:
            jet[7, q] = -r * B
            jet[8, q] = -r1 * A
            jet[10, q] = r2 * B
            jet[14, q] = r3 * A
    _sym(jet, order)


@njit(cache=True, error_model="numpy")
def _eval_poly_graph(prm, t1, t2, order, jet, wk):
    # σ = o + [θ1, θ2, f(θ1, θ2)], f = Σ_ij c_ij θ1^i θ2^j; c (nx, ny) row-major after the header
    gp, coef = _poly_graph(prm)
    o = gp.origin
    nx = coef.shape[0]
    ny = coef.shape[1]
    px = wk[0:nx]
    py = wk[64 : 64 + ny]
    acc = 1.0
    for i in range(nx):
        px[i] = acc
        acc *= t1
    acc = 1.0
    for j in range(ny):
        py[j] = acc
        acc *= t2
    nrow = 1 if order == 0 else (3 if order == 1 else (7 if order == 2 else 15))
    jet[0:nrow, :] = 0.0
    jet[0, 0] = o[0] + t1
    jet[0, 1] = o[1] + t2
    for a in range(order + 1):
        for b in range(order + 1 - a):
            s = 0.0
            for i in range(a, nx):
                fa = 1.0
                for m in range(a):
                    fa *= i - m
                xi = fa * px[i - a]
                for j in range(b, ny):
                    fb = 1.0
                    for m in range(b):
                        fb *= j - m
                    s += coef[i, j] * xi * fb * py[j - b]
            if a + b == 0:
                jet[0, 2] = o[2] + s
            elif a + b == 1:
                jet[1 if a == 1 else 2, 2] = s
            elif a + b == 2:
                jet[3 if a == 2 else (4 if a == 1 else 6), 2] = s
            else:
                jet[7 if a == 3 else (8 if a == 2 else (10 if a == 1 else 14)), 2] = s
    if order >= 1:
        jet[1, 0] = 1.0
        jet[2, 1] = 1.0
    _sym(jet, order)


@njit(cache=True, error_model="numpy")
def _bspline_span(n, t):
    """Knot span index (Piegl–Tiller A2.1) for a clamped uniform cubic knot vector, n points."""
    nspan = n - 3
    s = math.floor(t * nspan)
    if s < 0:
        s = 0
    if s > nspan - 1:
        s = nspan - 1
    return s + 3


@njit(cache=True, error_model="numpy")
def _ders_basis(span, t, U, order, wk, do):
    """Basis functions N_{span-3..span,3}(t) and their derivatives up to ``order``.

    Piegl & Tiller, The NURBS Book, algorithm A2.3 (degree p = 3), on flat scratch storage:
    the k-th derivative of N_{span-3+j} goes to ``wk[do + 4 k + j]``; ``U`` the knot vector;
    wk[64:96] is used as scratch (ndu (4, 4), left, right, a (2, 4)).
    """
    p = 3
    nd = 64  # ndu[j, r] at nd + 4 j + r
    lf = 80  # left[j]
    rt = 84  # right[j]
    aa = 88  # a[s, j] at aa + 4 s + j
    wk[nd] = 1.0
    for j in range(1, p + 1):
        wk[lf + j] = t - U[span + 1 - j]
        wk[rt + j] = U[span + j] - t
        saved = 0.0
        for r in range(j):
            wk[nd + 4 * j + r] = wk[rt + r + 1] + wk[lf + j - r]
            temp = wk[nd + 4 * r + j - 1] / wk[nd + 4 * j + r]
            wk[nd + 4 * r + j] = saved + wk[rt + r + 1] * temp
            saved = wk[lf + j - r] * temp
        wk[nd + 4 * j + j] = saved
    for j in range(p + 1):
        wk[do + j] = wk[nd + 4 * j + p]
    for r in range(p + 1):
        s1 = 0
        s2 = 1
        wk[aa] = 1.0
        for k in range(1, order + 1):
            d = 0.0
            rk = r - k
            pk = p - k
            if r >= k:
                wk[aa + 4 * s2] = wk[aa + 4 * s1] / wk[nd + 4 * (pk + 1) + rk]
                d = wk[aa + 4 * s2] * wk[nd + 4 * rk + pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                wk[aa + 4 * s2 + j] = (wk[aa + 4 * s1 + j] - wk[aa + 4 * s1 + j - 1]) / wk[
                    nd + 4 * (pk + 1) + rk + j
                ]
                d += wk[aa + 4 * s2 + j] * wk[nd + 4 * (rk + j) + pk]
            if r <= pk:
                wk[aa + 4 * s2 + k] = -wk[aa + 4 * s1 + k - 1] / wk[nd + 4 * (pk + 1) + r]
                d += wk[aa + 4 * s2 + k] * wk[nd + 4 * r + pk]
            wk[do + 4 * k + r] = d
            s1, s2 = s2, s1
    fac = float(p)
    for k in range(1, order + 1):
        for j in range(p + 1):
            wk[do + 4 * k + j] *= fac
        fac *= p - k


@njit(cache=True, error_model="numpy")
def _eval_bspline(prm, t1, t2, order, jet, wk):
    nu, nv, knots_u, knots_v, P = _bspline(prm)
    su = _bspline_span(nu, t1)
    sv = _bspline_span(nv, t2)
    du = np.int64(0)  # du[a, i] at wk[du + 4 a + i] (int64, not a literal: one signature)
    dv = np.int64(16)
    _ders_basis(su, t1, knots_u, order, wk, du)
    _ders_basis(sv, t2, knots_v, order, wk, dv)
    # Q[b, i, :] = Σ_j dv[b, j] P[su-3+i, sv-3+j] at wk[96 + 12 b + 3 i + q] (48 floats)
    qo = 96
    for b in range(order + 1):
        for i in range(4):
            pi = su - 3 + i
            x = 0.0
            y = 0.0
            z = 0.0
            for j in range(4):
                c = wk[dv + 4 * b + j]
                pj = sv - 3 + j
                x += c * P[pi, pj, 0]
                y += c * P[pi, pj, 1]
                z += c * P[pi, pj, 2]
            o = qo + 12 * b + 3 * i
            wk[o] = x
            wk[o + 1] = y
            wk[o + 2] = z
    # σ^(a,b) = Σ_i du[a, i] Q[b, i]
    for a_ in range(order + 1):
        for b in range(order + 1 - a_):
            if a_ == 0 and b == 0:
                row = 0
            elif a_ + b == 1:
                row = 1 if a_ == 1 else 2
            elif a_ + b == 2:
                row = 3 if a_ == 2 else (4 if a_ == 1 else 6)
            else:
                row = 7 if a_ == 3 else (8 if a_ == 2 else (10 if a_ == 1 else 14))
            for q in range(3):
                acc = 0.0
                for i in range(4):
                    acc += wk[du + 4 * a_ + i] * wk[qo + 12 * b + 3 * i + q]
                jet[row, q] = acc
    _sym(jet, order)


@njit(cache=True, error_model="numpy")
def eval_jet(prm, kind, t1, t2, order, jet, wk):
    """Fill ``jet`` (15, 3) with σ and its derivatives up to ``order`` (0..3) at (t1, t2)."""
    if kind == PLANE:
        _eval_plane(prm, t1, t2, order, jet)
    elif kind == SPHERE:
        _eval_sphere(prm, t1, t2, order, jet)
    elif kind == CYLINDER:
        _eval_cylinder(prm, t1, t2, order, jet)
    elif kind == PARABOLOID:
        _eval_paraboloid(prm, t1, t2, order, jet)
    elif kind == BSPLINE:
        _eval_bspline(prm, t1, t2, order, jet, wk)
    elif kind == POLY_GRAPH:
        _eval_poly_graph(prm, t1, t2, order, jet, wk)
    else:
        _eval_revolution(prm, t1, t2, order, jet)


@njit(cache=True, error_model="numpy")
def eval_jets(prm, kind, thetas, order, out):
    """Jets at every row of ``thetas`` (m, 2) into ``out`` (m, 15, 3)."""
    wk = np.empty(WK_SIZE)
    for i in range(thetas.shape[0]):
        eval_jet(prm, kind, thetas[i, 0], thetas[i, 1], order, out[i], wk)


# ----------------------------------------------------------------------------- Newton
@njit(cache=True, error_model="numpy")
def _wrap(t, lo, hi):
    per = hi - lo
    return lo + (t - lo) % per


@njit(cache=True, error_model="numpy")
def newton_direction(g1, g2, G11, G12, G22, H11, H12, H22, t1, t2, lo1, hi1, lo2, hi2, c1, c2):
    """Descent direction for f at (t1, t2) with gradient g, metric G = ΣᵀΣ and Hessian H.

    Newton (-H⁻¹g) when H is positive definite, Gauss–Newton (-G⁻¹g) otherwise; bounded
    directions that sit on their bound with the gradient pointing outward are held fixed
    (active set) and the remaining direction takes the 1-D step. Returns (d1, d2, is_newton),
    is_newton telling whether the step used H (quadratic convergence) rather than G.
    """
    detH = H11 * H22 - H12 * H12
    detG = G11 * G22 - G12 * G12
    is_newton = H11 > EPS_PD * G11 and detH > EPS_PD * detG
    if is_newton:
        A11, A12, A22, detA = H11, H12, H22, detH
    else:
        A11, A12, A22, detA = G11, G12, G22, detG
    fix1 = (not c1) and ((t1 <= lo1 and g1 > 0.0) or (t1 >= hi1 and g1 < 0.0))
    fix2 = (not c2) and ((t2 <= lo2 and g2 > 0.0) or (t2 >= hi2 and g2 < 0.0))
    if fix1 and fix2:
        return 0.0, 0.0, False
    if fix1:
        if H22 > EPS_PD * G22:
            return 0.0, -g2 / H22, True
        return 0.0, -g2 / G22, False
    if fix2:
        if H11 > EPS_PD * G11:
            return -g1 / H11, 0.0, True
        return -g1 / G11, 0.0, False
    d1 = -(A22 * g1 - A12 * g2) / detA
    d2 = -(-A12 * g1 + A11 * g2) / detA
    return d1, d2, is_newton


@njit(cache=True, error_model="numpy")
def negative_curvature_direction(G11, G12, G22, H11, H12, H22):
    """Direction v of most negative curvature of f in the metric G, scaled to ‖v‖_G = 1.

    λ = smallest root of det(H − λG) = 0. Returns (v1, v2, λ); v = 0 when λ >= −EPS_PD (H is
    positive semidefinite: θ is a (possibly degenerate) minimizer, not a saddle).
    """
    detG = G11 * G22 - G12 * G12
    detH = H11 * H22 - H12 * H12
    b = H11 * G22 + H22 * G11 - 2.0 * H12 * G12
    disc = max(b * b - 4.0 * detG * detH, 0.0)
    lam = (b - math.sqrt(disc)) / (2.0 * detG)
    if not lam < -EPS_PD:
        return 0.0, 0.0, lam
    a1, a2 = -(H12 - lam * G12), H11 - lam * G11
    b1, b2 = H22 - lam * G22, -(H12 - lam * G12)
    if a1 * a1 + a2 * a2 < b1 * b1 + b2 * b2:
        a1, a2 = b1, b2
    if a1 * a1 + a2 * a2 <= 1e-24 * (H11 * H11 + H22 * H22 + G11 * G11 + G22 * G22):
        a1, a2 = 1.0, 0.0  # H = λG: every direction has curvature λ
    nrm = math.sqrt(max(G11 * a1 * a1 + 2.0 * G12 * a1 * a2 + G22 * a2 * a2, 1e-300))
    return a1 / nrm, a2 / nrm, lam


@njit(cache=True, error_model="numpy")
def _clip(t, lo, hi):
    if t < lo:
        return lo
    if t > hi:
        return hi
    return t


@njit(cache=True, error_model="numpy")
def _clamp(t, lo, hi, closed):
    if closed:
        return t
    if t < lo:
        return lo
    if t > hi:
        return hi
    return t


@njit(cache=True, error_model="numpy")
def _grad_hess(y0, y1, y2, jet):
    r0 = y0 - jet[0, 0]
    r1 = y1 - jet[0, 1]
    r2 = y2 - jet[0, 2]
    g1 = -(jet[1, 0] * r0 + jet[1, 1] * r1 + jet[1, 2] * r2)
    g2 = -(jet[2, 0] * r0 + jet[2, 1] * r1 + jet[2, 2] * r2)
    G11 = jet[1, 0] * jet[1, 0] + jet[1, 1] * jet[1, 1] + jet[1, 2] * jet[1, 2]
    G12 = jet[1, 0] * jet[2, 0] + jet[1, 1] * jet[2, 1] + jet[1, 2] * jet[2, 2]
    G22 = jet[2, 0] * jet[2, 0] + jet[2, 1] * jet[2, 1] + jet[2, 2] * jet[2, 2]
    H11 = G11 - (jet[3, 0] * r0 + jet[3, 1] * r1 + jet[3, 2] * r2)
    H12 = G12 - (jet[4, 0] * r0 + jet[4, 1] * r1 + jet[4, 2] * r2)
    H22 = G22 - (jet[6, 0] * r0 + jet[6, 1] * r1 + jet[6, 2] * r2)
    return g1, g2, G11, G12, G22, H11, H12, H22


@njit(cache=True, error_model="numpy")
def _fval(y0, y1, y2, jet):
    r0 = y0 - jet[0, 0]
    r1 = y1 - jet[0, 1]
    r2 = y2 - jet[0, 2]
    return 0.5 * (r0 * r0 + r1 * r1 + r2 * r2)


@njit(cache=True, error_model="numpy")
def eval2_kind(ctx, t1, t2, jet):
    """The order-2 evaluator of a compiled kind for :func:`newton_with`: ``ctx`` = (prm,
    kind, wk)."""
    eval_jet(ctx[0], ctx[1], t1, t2, np.int64(2), jet, ctx[2])


@njit(cache=True, error_model="numpy")
def newton(prm, kind, y0, y1, y2, t1, t2, lo1, hi1, lo2, hi2, max_iter, jet, wk):
    """Safeguarded Newton for (4) on the box [lo1, hi1] × [lo2, hi2] of a compiled kind
    (closed flags in the header of prm): :func:`newton_with` and :func:`eval2_kind`."""
    hd = header(prm)
    return newton_with(
        eval2_kind, (prm, kind, wk), y0, y1, y2, t1, t2, lo1, hi1, lo2, hi2,
        hd.closed1 > 0.5, hd.closed2 > 0.5, max_iter, jet,
    )  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def newton_with(ev, ctx, y0, y1, y2, t1, t2, lo1, hi1, lo2, hi2, c1, c2, max_iter, jet):
    """Safeguarded Newton for the closest point (4) on the box [lo1, hi1] × [lo2, hi2].

    The one implementation, for every surface: ``ev(ctx, t1, t2, jet)`` writes the order-2
    jet (rows 0–6 of the packed (15, 3) layout) at (t1, t2); compiled kinds pass
    :func:`eval2_kind`, a surface given by Python callables the evaluator that calls it back
    (:func:`vfix.geometry._py_surface.eval2_python`). ``c1``, ``c2``:
    closed (wrap-around) directions. Leaves the order-2 jet of the returned θ in ``jet``.
    Returns (t1, t2, code) with code ``OK`` (converged), ``NOT_CONVERGED`` or ``NONFINITE``
    (σ is not finite at the start).
    """
    if c1:
        t1 = _wrap(t1, lo1, hi1)
    else:
        t1 = _clip(t1, lo1, hi1)
    if c2:
        t2 = _wrap(t2, lo2, hi2)
    else:
        t2 = _clip(t2, lo2, hi2)
    ev(ctx, t1, t2, jet)
    f = _fval(y0, y1, y2, jet)
    if not math.isfinite(f):
        return t1, t2, NONFINITE
    for _it in range(max_iter):
        g1, g2, G11, G12, G22, H11, H12, H22 = _grad_hess(y0, y1, y2, jet)
        d1, d2, is_newton = newton_direction(
            g1, g2, G11, G12, G22, H11, H12, H22, t1, t2, lo1, hi1, lo2, hi2, c1, c2
        )
        n1 = t1 + d1
        n2 = t2 + d2
        m1 = _clamp(n1, lo1, hi1, c1)
        m2 = _clamp(n2, lo2, hi2, c2)
        if m1 != n1 or m2 != n2:
            is_newton = False
        D1 = m1 - t1
        D2 = m2 - t2
        slope = g1 * D1 + g2 * D2
        if slope > 0.0:
            # projected Newton step is not a descent direction: scaled projected gradient
            D1 = _clamp(t1 - g1 / G11, lo1, hi1, c1) - t1
            D2 = _clamp(t2 - g2 / G22, lo2, hi2, c2) - t2
            slope = g1 * D1 + g2 * D2
            is_newton = False
        step = math.sqrt(max(G11 * D1 * D1 + 2.0 * G12 * D1 * D2 + G22 * D2 * D2, 0.0))
        if step <= STEP_TOL:
            # stationary; if H has negative curvature (saddle or maximum, e.g. y beyond the
            # centre of curvature on the normal line of θ), move along it
            if is_newton:
                return t1, t2, OK
            v1, v2, _lam = negative_curvature_direction(G11, G12, G22, H11, H12, H22)
            if v1 == 0.0 and v2 == 0.0:
                return t1, t2, OK
            ell = math.sqrt(2.0 * f) + 1e-9
            moved = False
            for _ls in range(60):
                for sgn in (1.0, -1.0):
                    n1 = _clamp(t1 + sgn * ell * v1, lo1, hi1, c1)
                    n2 = _clamp(t2 + sgn * ell * v2, lo2, hi2, c2)
                    ev(ctx, n1, n2, jet)
                    fn = _fval(y0, y1, y2, jet)
                    if math.isfinite(fn) and fn < f * (1.0 - 1e-12):
                        moved = True
                        break
                if moved:
                    break
                ell *= 0.5
            if not moved:
                ev(ctx, t1, t2, jet)
                return t1, t2, OK
            t1 = _wrap(n1, lo1, hi1) if c1 else n1
            t2 = _wrap(n2, lo2, hi2) if c2 else n2
            f = fn
            continue
        if is_newton and step <= QUAD_TOL:
            # quadratic regime: take the full step, the next iteration verifies it
            t1 += D1
            t2 += D2
            if c1:
                t1 = _wrap(t1, lo1, hi1)
            if c2:
                t2 = _wrap(t2, lo2, hi2)
            ev(ctx, t1, t2, jet)
            f = _fval(y0, y1, y2, jet)
            continue
        alpha = 1.0
        accepted = False
        # rounding level of f: |r|·eps·(|y| + |r|) (accept steps whose effect is below it)
        slack = 4.0 * 2.3e-16 * math.sqrt(2.0 * f) * (abs(y0) + abs(y1) + abs(y2) + 1.0)
        fn = f
        for _ls in range(60):
            n1 = t1 + alpha * D1
            n2 = t2 + alpha * D2
            ev(ctx, n1, n2, jet)
            fn = _fval(y0, y1, y2, jet)
            if math.isfinite(fn) and fn <= f + 1e-4 * alpha * slope + slack:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            ev(ctx, t1, t2, jet)
            if step < 1e-7:
                return t1, t2, OK
            return t1, t2, NOT_CONVERGED
        t1 = n1
        t2 = n2
        if c1:
            t1 = _wrap(t1, lo1, hi1)
        if c2:
            t2 = _wrap(t2, lo2, hi2)
        f = fn
    return t1, t2, NOT_CONVERGED


@njit(cache=True, error_model="numpy")
def fill_result(prm, y0, y1, y2, t1, t2, code, jet, res):
    """Write θ, σ, e_⊥, ξ1, β1, β2, H and the status into ``res`` from the order-2 jet."""
    r0 = y0 - jet[0, 0]
    r1 = y1 - jet[0, 1]
    r2 = y2 - jet[0, 2]
    cx = jet[1, 1] * jet[2, 2] - jet[1, 2] * jet[2, 1]
    cy = jet[1, 2] * jet[2, 0] - jet[1, 0] * jet[2, 2]
    cz = jet[1, 0] * jet[2, 1] - jet[1, 1] * jet[2, 0]
    cn = math.sqrt(cx * cx + cy * cy + cz * cz)
    _g1, _g2, G11, G12, G22, H11, H12, H22 = _grad_hess(y0, y1, y2, jet)
    detG = G11 * G22 - G12 * G12
    detH = H11 * H22 - H12 * H12
    if cn > 0.0:
        nx, ny, nz = cx / cn, cy / cn, cz / cn
    else:
        nx, ny, nz = 0.0, 0.0, 0.0
    res[0] = t1
    res[1] = t2
    res[2] = jet[0, 0]
    res[3] = jet[0, 1]
    res[4] = jet[0, 2]
    res[5] = nx
    res[6] = ny
    res[7] = nz
    res[8] = nx * r0 + ny * r1 + nz * r2
    res[9] = H11
    res[10] = detH
    res[11] = H11
    res[12] = H12
    res[13] = H12
    res[14] = H22
    status = code
    if status == OK:
        hd = header(prm)
        c1 = hd.closed1 > 0.5
        c2 = hd.closed2 > 0.5
        if (not c1) and (t1 <= hd.lo1 or t1 >= hd.hi1):
            status = PINNED
        elif (not c2) and (t2 <= hd.lo2 or t2 >= hd.hi2):
            status = PINNED
        elif not (cn > 0.0 and H11 > EPS_PD * G11 and detH > EPS_PD * detG):
            status = INFEASIBLE
    res[15] = status
    return status


@njit(cache=True, error_model="numpy")
def _closed_form(prm, kind, y0, y1, y2, th1, th2):
    """Closed-form closest point of plane, sphere, cylinder. Returns (t1, t2, clamped)."""
    hd = header(prm)
    if kind == PLANE:
        pl = _plane(prm)
        d0 = y0 - pl.origin[0]
        d1 = y1 - pl.origin[1]
        d2 = y2 - pl.origin[2]
        a = d0 * pl.u[0] + d1 * pl.u[1] + d2 * pl.u[2]
        b = d0 * pl.v[0] + d1 * pl.v[1] + d2 * pl.v[2]
        ca = _clip(a, hd.lo1, hd.hi1)
        cb = _clip(b, hd.lo2, hd.hi2)
        return ca, cb, (ca != a) or (cb != b)
    if kind == SPHERE:
        sph = _sphere(prm)
        c, R, u, v, w = sph.center, sph.radius, sph.u, sph.v, sph.pole_axis
    else:
        cyl = _cylinder(prm)
        c, R, u, v, w = cyl.point, cyl.radius, cyl.u, cyl.v, cyl.axis
    d0 = y0 - c[0]
    d1 = y1 - c[1]
    d2 = y2 - c[2]
    X = d0 * u[0] + d1 * u[1] + d2 * u[2]
    Y = d0 * v[0] + d1 * v[1] + d2 * v[2]
    Z = d0 * w[0] + d1 * w[1] + d2 * w[2]
    rho = math.hypot(X, Y)
    if kind == SPHERE:
        if rho == 0.0 and Z == 0.0:
            return _wrap(th1, hd.lo1, hd.hi1), th2, False
        phi = math.atan2(Y, X) if rho > 0.0 else th1
        lam = math.atan2(Z, rho)
        return _wrap(phi, hd.lo1, hd.hi1), lam, False
    # cylinder
    phi = math.atan2(Y, X) * R if rho > 0.0 else th1
    h = _clip(Z, hd.lo2, hd.hi2)
    return _wrap(phi, hd.lo1, hd.hi1), h, h != Z


@njit(cache=True, error_model="numpy")
def project(prm, kind, y, th0, bounds, max_iter, res, jet, wk):
    """Closest point of ``y`` (3,) from the start ``th0`` (2,) on the box ``bounds`` (4,).

    Plane, sphere and cylinder use their closed forms (``th0`` only resolves degenerate
    directions); the other kinds run :func:`newton`. Writes ``res`` (RES_SIZE,) and leaves the
    order-2 jet at θ* in ``jet``. Returns the status code.
    """
    y0 = y[0]
    y1 = y[1]
    y2 = y[2]
    if not (math.isfinite(y0) and math.isfinite(y1) and math.isfinite(y2)):
        res[15] = NONFINITE
        return NONFINITE
    if not (math.isfinite(th0[0]) and math.isfinite(th0[1])):
        res[15] = NONFINITE
        return NONFINITE
    if kind == PLANE or kind == SPHERE or kind == CYLINDER:
        t1, t2, _clamped = _closed_form(prm, kind, y0, y1, y2, th0[0], th0[1])
        eval_jet(prm, kind, t1, t2, np.int64(2), jet, wk)
        st = fill_result(prm, y0, y1, y2, t1, t2, np.int64(0), jet, res)  # code OK = 0
        if kind == SPHERE and res[5] == 0.0 and res[6] == 0.0 and res[7] == 0.0:
            # pole: σ_φ = 0, but the outward normal (σ − c)/R and ξ1 are still defined
            sph = _sphere(prm)
            d = 0.0
            for q in range(3):
                res[5 + q] = (jet[0, q] - sph.center[q]) / sph.radius
                d += res[5 + q] * (y[q] - jet[0, q])
            res[8] = d
        return st
    t1, t2, code = newton(
        prm,
        kind,
        y0,
        y1,
        y2,
        th0[0],
        th0[1],
        bounds[0],
        bounds[1],
        bounds[2],
        bounds[3],
        max_iter,
        jet,
        wk,
    )
    return fill_result(prm, y0, y1, y2, t1, t2, code, jet, res)


# ----------------------------------------------------------------------------- SFC coordinates
@njit(cache=True, error_model="numpy")
def coords_core(jet, y, ydot, J, Jdq, st, out):
    """SFC coordinates (7)–(13) and J̇̂q̇ from the order-3 jet at θ* (written by the caller).

    ``y`` (3,) TCP position, ``ydot`` (6,) = J q̇, ``J`` (6, n), ``Jdq`` (6,) = J̇ q̇, ``st`` the
    :data:`SURFACE_STATE` record: ``st.eta`` the integrator state η_k (returned as is, then
    advanced in place to η_k + T_s·η̇_k with T_s = ``st.dt``). Fills the
    :func:`surface_sample_dtype` record ``out`` but ``theta``, ``status``, ``feasible``,
    ``margin`` and ``dmap`` (the caller's).

    Notation: Σ = [σ_1 σ_2], r = y − σ, H = ΣᵀΣ − [σ_ijᵀ r], t1 = σ_1/‖σ_1‖, e_⊥ = σ_1×σ_2/‖·‖,
    t2 = e_⊥ × t1, Υ = [t1 t2]ᵀ Σ (the matrix of (7)), θ̇ = H⁻¹ Σᵀ ẏ, ∇g = Υ H⁻¹ Σᵀ (8).
    Second order (terms without ÿ): θ̈₀ = H⁻¹(Σ̇ᵀẏ − Ḣθ̇) with
    Ḣ_ij = (σ_ikᵀσ_j + σ_iᵀσ_jk − σ_ijkᵀ r) θ̇_k − σ_ijᵀ ṙ, ṙ = ẏ − Σθ̇;
    η̈₀ = [ṫ1 ṫ2]ᵀ Σθ̇ + [t1 t2]ᵀ(Σ̇θ̇ + Σθ̈₀), ξ̈₀ = ė_⊥ᵀ ẏ.
    Returns 0 if H is positive definite (with margin EPS_PD), else INFEASIBLE.
    """
    yd0 = ydot[0]
    yd1 = ydot[1]
    yd2 = ydot[2]
    r = np.empty(3)
    s1 = jet[1]
    s2 = jet[2]
    for q in range(3):
        r[q] = y[q] - jet[0, q]
    # metric, Hessian
    G11 = s1[0] * s1[0] + s1[1] * s1[1] + s1[2] * s1[2]
    G12 = s1[0] * s2[0] + s1[1] * s2[1] + s1[2] * s2[2]
    G22 = s2[0] * s2[0] + s2[1] * s2[1] + s2[2] * s2[2]
    H11 = G11 - (jet[3, 0] * r[0] + jet[3, 1] * r[1] + jet[3, 2] * r[2])
    H12 = G12 - (jet[4, 0] * r[0] + jet[4, 1] * r[1] + jet[4, 2] * r[2])
    H22 = G22 - (jet[6, 0] * r[0] + jet[6, 1] * r[1] + jet[6, 2] * r[2])
    detH = H11 * H22 - H12 * H12
    detG = G11 * G22 - G12 * G12
    status = 0
    if not (H11 > EPS_PD * G11 and detH > EPS_PD * detG):
        status = INFEASIBLE
    if abs(detH) < 1e-300:
        detH = 1e-300 if detH >= 0.0 else -1e-300
    i11 = H22 / detH
    i12 = -H12 / detH
    i22 = H11 / detH
    # frame
    cx = s1[1] * s2[2] - s1[2] * s2[1]
    cy = s1[2] * s2[0] - s1[0] * s2[2]
    cz = s1[0] * s2[1] - s1[1] * s2[0]
    cn = math.sqrt(cx * cx + cy * cy + cz * cz)
    if cn == 0.0:
        cn = 1e-300
        status = INFEASIBLE
    n0, n1, n2 = cx / cn, cy / cn, cz / cn
    l1 = math.sqrt(G11)
    if l1 == 0.0:
        l1 = 1e-300
    a0, a1, a2 = s1[0] / l1, s1[1] / l1, s1[2] / l1  # t1
    b0 = n1 * a2 - n2 * a1  # t2 = n × t1
    b1 = n2 * a0 - n0 * a2
    b2 = n0 * a1 - n1 * a0
    # Υ = [t1 t2]ᵀ Σ
    U11 = l1
    U12 = a0 * s2[0] + a1 * s2[1] + a2 * s2[2]
    U21 = b0 * s1[0] + b1 * s1[1] + b2 * s1[2]  # = 0 up to rounding
    U22 = b0 * s2[0] + b1 * s2[1] + b2 * s2[2]
    # M = Υ H⁻¹
    M11 = U11 * i11 + U12 * i12
    M12 = U11 * i12 + U12 * i22
    M21 = U21 * i11 + U22 * i12
    M22 = U21 * i12 + U22 * i22
    # E rows: ∇g = M Σᵀ, e_⊥ᵀ
    E = out.E
    for q in range(3):
        E[0, q] = M11 * s1[q] + M12 * s2[q]
        E[1, q] = M21 * s1[q] + M22 * s2[q]
    E[2, 0] = n0
    E[2, 1] = n1
    E[2, 2] = n2
    # first order
    sy1 = s1[0] * yd0 + s1[1] * yd1 + s1[2] * yd2
    sy2 = s2[0] * yd0 + s2[1] * yd1 + s2[2] * yd2
    th1 = i11 * sy1 + i12 * sy2
    th2 = i12 * sy1 + i22 * sy2
    etad1 = E[0, 0] * yd0 + E[0, 1] * yd1 + E[0, 2] * yd2
    etad2 = E[1, 0] * yd0 + E[1, 1] * yd1 + E[1, 2] * yd2
    xid = n0 * yd0 + n1 * yd1 + n2 * yd2
    # second order: σ̇_i = σ_ik θ̇_k, ṙ, Ḣ
    sd1 = np.empty(3)
    sd2 = np.empty(3)
    rd = np.empty(3)
    vt = np.empty(3)
    for q in range(3):
        sd1[q] = jet[3, q] * th1 + jet[4, q] * th2
        sd2[q] = jet[5, q] * th1 + jet[6, q] * th2
        vt[q] = s1[q] * th1 + s2[q] * th2
        rd[q] = ydot[q] - vt[q]
    # Σ_k σ_ijk θ̇_k for (i, j) = (0,0), (0,1), (1,1)
    t000 = 0.0
    t010 = 0.0
    t110 = 0.0
    d11 = 0.0
    d12 = 0.0
    d22 = 0.0
    for q in range(3):
        w00 = jet[7, q] * th1 + jet[8, q] * th2
        w01 = jet[9, q] * th1 + jet[10, q] * th2
        w11 = jet[13, q] * th1 + jet[14, q] * th2
        t000 += w00 * r[q]
        t010 += w01 * r[q]
        t110 += w11 * r[q]
        d11 += 2.0 * sd1[q] * s1[q] - jet[3, q] * rd[q]
        d12 += sd1[q] * s2[q] + s1[q] * sd2[q] - jet[4, q] * rd[q]
        d22 += 2.0 * sd2[q] * s2[q] - jet[6, q] * rd[q]
    Hd11 = d11 - t000
    Hd12 = d12 - t010
    Hd22 = d22 - t110
    sdy1 = sd1[0] * yd0 + sd1[1] * yd1 + sd1[2] * yd2
    sdy2 = sd2[0] * yd0 + sd2[1] * yd1 + sd2[2] * yd2
    q1 = sdy1 - (Hd11 * th1 + Hd12 * th2)
    q2 = sdy2 - (Hd12 * th1 + Hd22 * th2)
    thdd1 = i11 * q1 + i12 * q2
    thdd2 = i12 * q1 + i22 * q2
    # ṫ1, ė_⊥, ṫ2
    p1 = a0 * sd1[0] + a1 * sd1[1] + a2 * sd1[2]
    ta0 = (sd1[0] - a0 * p1) / l1
    ta1 = (sd1[1] - a1 * p1) / l1
    ta2 = (sd1[2] - a2 * p1) / l1
    # ċ = σ̇_1 × σ_2 + σ_1 × σ̇_2
    ccx = sd1[1] * s2[2] - sd1[2] * s2[1] + s1[1] * sd2[2] - s1[2] * sd2[1]
    ccy = sd1[2] * s2[0] - sd1[0] * s2[2] + s1[2] * sd2[0] - s1[0] * sd2[2]
    ccz = sd1[0] * s2[1] - sd1[1] * s2[0] + s1[0] * sd2[1] - s1[1] * sd2[0]
    pn = n0 * ccx + n1 * ccy + n2 * ccz
    nd0 = (ccx - n0 * pn) / cn
    nd1 = (ccy - n1 * pn) / cn
    nd2 = (ccz - n2 * pn) / cn
    tb0 = nd1 * a2 - nd2 * a1 + n1 * ta2 - n2 * ta1
    tb1 = nd2 * a0 - nd0 * a2 + n2 * ta0 - n0 * ta2
    tb2 = nd0 * a1 - nd1 * a0 + n0 * ta1 - n1 * ta0
    at0 = sd1[0] * th1 + sd2[0] * th2 + s1[0] * thdd1 + s2[0] * thdd2
    at1 = sd1[1] * th1 + sd2[1] * th2 + s1[1] * thdd1 + s2[1] * thdd2
    at2 = sd1[2] * th1 + sd2[2] * th2 + s1[2] * thdd1 + s2[2] * thdd2
    e1dd = ta0 * vt[0] + ta1 * vt[1] + ta2 * vt[2] + a0 * at0 + a1 * at1 + a2 * at2
    e2dd = tb0 * vt[0] + tb1 * vt[1] + tb2 * vt[2] + b0 * at0 + b1 * at1 + b2 * at2
    xidd = nd0 * yd0 + nd1 * yd1 + nd2 * yd2
    # outputs
    for q in range(3):
        out.point[q] = jet[0, q]
    F = out.frame  # columns t1, t2, e_⊥
    F[0, 0] = a0
    F[1, 0] = a1
    F[2, 0] = a2
    F[0, 1] = b0
    F[1, 1] = b1
    F[2, 1] = b2
    F[0, 2] = n0
    F[1, 2] = n1
    F[2, 2] = n2
    eta = st.eta
    out.eta[0] = eta[0]
    out.eta[1] = eta[1]
    out.xi[0] = n0 * r[0] + n1 * r[1] + n2 * r[2]
    yhd = out.y_hat_dot
    yhd[0] = etad1
    yhd[1] = etad2
    yhd[2] = xid
    yhd[3] = ydot[3]
    yhd[4] = ydot[4]
    yhd[5] = ydot[5]
    jdh = out.Jdot_hat_qdot
    jdh[0] = e1dd + E[0, 0] * Jdq[0] + E[0, 1] * Jdq[1] + E[0, 2] * Jdq[2]
    jdh[1] = e2dd + E[1, 0] * Jdq[0] + E[1, 1] * Jdq[1] + E[1, 2] * Jdq[2]
    jdh[2] = xidd + n0 * Jdq[0] + n1 * Jdq[1] + n2 * Jdq[2]
    jdh[3] = Jdq[3]
    jdh[4] = Jdq[4]
    jdh[5] = Jdq[5]
    out.beta[0] = H11
    out.beta[1] = H11 * H22 - H12 * H12
    Jh = out.J_hat
    nc = J.shape[1]
    for i in range(3):
        for c in range(nc):
            Jh[i, c] = E[i, 0] * J[0, c] + E[i, 1] * J[1, c] + E[i, 2] * J[2, c]
    for i in range(3, 6):
        for c in range(nc):
            Jh[i, c] = J[i, c]
    # explicit Euler (7): η_{k+1} = η_k + T_s·η̇_k
    dt = st.dt
    eta[0] += dt * etad1
    eta[1] += dt * etad2
    return status


@njit(cache=True, error_model="numpy", inline="always")
def edge_margins_into(prm, theta, jet, y, out):
    """Distances of the TCP to the edges of a bounded domain, in the tangential coordinates.

    ``prm`` the packed surface (its :data:`SURFACE_HEADER`: the domain and the closed
    flags), ``theta`` (2,) θ*,
    ``jet`` the jet at θ* (rows σ, σ_θ1, σ_θ2), ``y`` (3,) the TCP. With t1 = σ_θ1/‖σ_θ1‖,
    t2 = e_⊥ × t1 and Υ = [t1 t2]ᵀ Σ = [[U11, U12], [0, U22]] (the matrix of (7)), the point
    is continued beyond an edge along the tangent plane: θ_v = θ* + Υ⁻¹ [t1 t2]ᵀ r (r = y − σ;
    inside the domain [t1 t2]ᵀ r = 0 and θ_v = θ*). Writes ``out.margin`` = [(θ_v1 − lo1)
    U11, (θ_v2 − lo2) U22, (hi1 − θ_v1) U11, (hi2 − θ_v2) U22] [m] (> 0 inside, < 0 beyond;
    +inf for a closed or unbounded direction) and ``out.dmap`` (2, 2) = diag(U11, U22) Υ⁻¹ =
    [[1, −U12/U22], [0, 1]], which maps an increment of η to the increments of these edge
    coordinates (exact for an orthogonal parametrization, U12 = 0, to first order otherwise).
    """
    s1 = jet[1]
    s2 = jet[2]
    l1 = math.sqrt(s1[0] * s1[0] + s1[1] * s1[1] + s1[2] * s1[2])
    if l1 == 0.0:
        l1 = 1e-300
    a0, a1, a2 = s1[0] / l1, s1[1] / l1, s1[2] / l1
    cx = s1[1] * s2[2] - s1[2] * s2[1]
    cy = s1[2] * s2[0] - s1[0] * s2[2]
    cz = s1[0] * s2[1] - s1[1] * s2[0]
    cn = math.sqrt(cx * cx + cy * cy + cz * cz)
    if cn == 0.0:
        cn = 1e-300
    n0, n1, n2 = cx / cn, cy / cn, cz / cn
    b0 = n1 * a2 - n2 * a1
    b1 = n2 * a0 - n0 * a2
    b2 = n0 * a1 - n1 * a0
    U12 = a0 * s2[0] + a1 * s2[1] + a2 * s2[2]
    U22 = b0 * s2[0] + b1 * s2[1] + b2 * s2[2]
    if U22 == 0.0:
        U22 = 1e-300
    r0 = y[0] - jet[0, 0]
    r1 = y[1] - jet[0, 1]
    r2 = y[2] - jet[0, 2]
    rt1 = a0 * r0 + a1 * r1 + a2 * r2
    rt2 = b0 * r0 + b1 * r1 + b2 * r2
    d2 = rt2 / U22
    d1 = (rt1 - U12 * d2) / l1
    tv = (theta[0] + d1, theta[1] + d2)
    scale = (l1, U22)
    hd = header(prm)
    margin = out.margin
    for j in range(2):
        lo = hd.lo1 if j == 0 else hd.lo2
        hi = hd.hi1 if j == 0 else hd.hi2
        closed = (hd.closed1 if j == 0 else hd.closed2) > 0.5
        if closed or not math.isfinite(lo):
            margin[j] = math.inf
        else:
            margin[j] = (tv[j] - lo) * scale[j]
        if closed or not math.isfinite(hi):
            margin[2 + j] = math.inf
        else:
            margin[2 + j] = (hi - tv[j]) * scale[j]
    out.dmap[0, 0] = 1.0
    out.dmap[0, 1] = -U12 / U22
    out.dmap[1, 0] = 0.0
    out.dmap[1, 1] = 1.0


@njit(cache=True, error_model="numpy")
def surface_step(prm, kind, st, p, ydot, Jdq, J, out):
    """One SurfaceCoordinates update of a built-in surface, (4) and (7)–(13): the warm
    projection from ``st.theta`` (θ*_{k−1}), :func:`coords_core` and the edge margins.

    Args (records by field name, arrays C-contiguous float64):
        prm, kind: the surface's packed parameters and kind.
        st: the :data:`SURFACE_STATE` record, updated in place (θ*_k, η_{k+1}).
        p: (3,) TCP position y_t [m]; ydot: (6,) ẏ = J q̇; Jdq: (6,) J̇ q̇; J: (6, n).
        out: the :func:`surface_sample_dtype` (n) record.

    Returns the :class:`SurfaceStatus` (OK, INFEASIBLE, PINNED, NOT_CONVERGED, NONFINITE); on
    NOT_CONVERGED / NONFINITE nothing but ``out.status`` and ``out.feasible`` is written and
    ``st`` is unchanged.
    """
    jet = np.empty((15, 3))
    wk = np.empty(WK_SIZE)
    res = np.empty(RES_SIZE)
    out.feasible = 0.0
    for q in range(6):
        if not (math.isfinite(ydot[q]) and math.isfinite(Jdq[q])):
            out.status = NONFINITE
            return NONFINITE
        for c in range(J.shape[1]):
            if not math.isfinite(J[q, c]):
                out.status = NONFINITE
                return NONFINITE
    box = prm[0:4]  # the header's domain box lo1, hi1, lo2, hi2 (SURFACE_HEADER)
    code = project(prm, kind, p, st.theta[:], box, np.int64(MAX_ITER), res, jet, wk)
    if code == NOT_CONVERGED or code == NONFINITE:
        out.status = code
        return code
    t1 = res[0]
    t2 = res[1]
    eval_jet(prm, kind, t1, t2, np.int64(3), jet, wk)
    status = coords_core(jet, p, ydot, J, Jdq, st, out)
    edge_margins_into(prm, res[0:2], jet, p, out)
    if code == OK and status != 0:
        code = status
    out.theta[0] = t1
    out.theta[1] = t2
    out.status = code
    out.feasible = 1.0 if code == OK else 0.0
    st.theta[0] = t1
    st.theta[1] = t2
    return code


@njit(cache=True, error_model="numpy")
def k_surface_step(prm, kind, st, p, ydot, Jdq, J, out):
    """Array interface of :func:`surface_step` (the Python API): ``st`` (1,)
    :data:`SURFACE_STATE`, ``out`` (1,) :func:`surface_sample_dtype` (n)."""
    return surface_step(prm, kind, st[0], p, ydot, Jdq, J, out[0])


@njit(cache=True, error_model="numpy")
def k_surface_sample(hdr, theta, projected, jet, p, ydot, Jdq, J, st, out):
    """The sample of a surface without compiled kernels at its (Python) projection θ*: the
    same :func:`coords_core` and edge margins as :func:`surface_step`. ``projected`` is the
    projection's status (OK, or INFEASIBLE when it reports ``feasible`` False); ``st`` (1,)
    :data:`SURFACE_STATE` (its θ set to θ*), ``out`` (1,) :func:`surface_sample_dtype`.
    Returns the sample's :class:`SurfaceStatus`."""
    s = st[0]
    o = out[0]
    status = coords_core(jet, p, ydot, J, Jdq, s, o)
    edge_margins_into(hdr, theta, jet, p, o)
    code = projected
    if code == OK and status != 0:
        code = status
    o.theta[0] = theta[0]
    o.theta[1] = theta[1]
    o.status = code
    o.feasible = 1.0 if code == OK else 0.0
    s.theta[0] = theta[0]
    s.theta[1] = theta[1]
    return code


# ----------------------------------------------------------------------------- patch search
@njit(cache=True, error_model="numpy")
def _dist_jet(y0, y1, y2, jet):
    return math.sqrt(2.0 * _fval(y0, y1, y2, jet))


@njit(cache=True, error_model="numpy")
def _nearest_sample(y0, y1, y2, pts, p):
    """Index of the sample of patch ``p`` nearest to y (pts (npatch, m, 3)), squared distance."""
    best = math.inf
    kb = 0
    for k in range(pts.shape[1]):
        a = pts[p, k, 0] - y0
        b = pts[p, k, 1] - y1
        c = pts[p, k, 2] - y2
        d2 = a * a + b * b + c * c
        if d2 < best:
            best = d2
            kb = k
    return kb, best


@njit(cache=True, error_model="numpy")
def patch_search(prm, kind, y, samp_th, samp_pts, axes, lo, hi, boxes, max_iter, res, jet, wk):
    """Global closest point of ``y`` on a surface made of polynomial patches (B-spline).

    ``samp_th`` (npatch, m, 2) / ``samp_pts`` (npatch, m, 3): samples of each patch (within the
    domain); ``axes`` (npatch, 3, 3) orthonormal rows and ``lo``/``hi`` (npatch, 3): oriented
    bounding boxes of the patches in those axes (for a B-spline, of their 4 × 4 control
    points: convex-hull property), whose distance to y bounds the patch's from below;
    ``boxes`` (npatch, 4): the patches' parameter boxes (clipped to the domain). Newton runs on
    the whole domain from the nearest sample, then on every patch whose bounding box is closer
    than the best distance found (nearest first, from its nearest sample, restricted to the
    patch), and the best candidate is polished on the whole domain. Exact up to Newton's local
    convergence inside each patch.
    Writes ``res`` (RES_SIZE,) and returns the status (NOT_CONVERGED if no start converged).
    """
    y0 = y[0]
    y1 = y[1]
    y2 = y[2]
    hd = header(prm)
    npatch = samp_th.shape[0]
    lb = np.empty(npatch)
    dmin = math.inf
    sp_ = 0
    sk = 0
    for p in range(npatch):
        g = 0.0
        for q in range(3):
            yl = axes[p, q, 0] * y0 + axes[p, q, 1] * y1 + axes[p, q, 2] * y2
            e = max(lo[p, q] - yl, yl - hi[p, q], 0.0)
            g += e * e
        lb[p] = math.sqrt(g)
        k, d2 = _nearest_sample(y0, y1, y2, samp_pts, p)
        if d2 < dmin:
            dmin = d2
            sp_ = p
            sk = k
    b1 = samp_th[sp_, sk, 0]
    b2 = samp_th[sp_, sk, 1]
    bd = math.inf
    t1, t2, code = newton(prm, kind, y0, y1, y2, b1, b2, hd.lo1, hd.hi1, hd.lo2, hd.hi2,
                          max_iter, jet, wk)  # fmt: skip
    if code == OK:
        b1 = t1
        b2 = t2
        bd = _dist_jet(y0, y1, y2, jet)
    order = np.argsort(lb)
    for i in range(npatch):
        p = order[i]
        if lb[p] >= bd - 1e-12:
            break
        k, _d2 = _nearest_sample(y0, y1, y2, samp_pts, p)
        t1, t2, code = newton(prm, kind, y0, y1, y2, samp_th[p, k, 0], samp_th[p, k, 1],
                              boxes[p, 0], boxes[p, 1], boxes[p, 2], boxes[p, 3], max_iter,
                              jet, wk)  # fmt: skip
        if code == OK:
            d = _dist_jet(y0, y1, y2, jet)
            if d < bd - 1e-12:
                bd = d
                b1 = t1
                b2 = t2
    if bd == math.inf:
        res[15] = NOT_CONVERGED
        return NOT_CONVERGED
    t1, t2, code = newton(prm, kind, y0, y1, y2, b1, b2, hd.lo1, hd.hi1, hd.lo2, hd.hi2,
                          max_iter, jet, wk)  # fmt: skip
    if code != OK or _dist_jet(y0, y1, y2, jet) > bd + 1e-12:
        t1 = b1
        t2 = b2
        code = OK
        eval_jet(prm, kind, t1, t2, np.int64(2), jet, wk)
    return fill_result(prm, y0, y1, y2, t1, t2, code, jet, res)
