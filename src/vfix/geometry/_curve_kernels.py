"""Numba kernels of the built-in curves (private).

Every built-in curve (Line, Circle, Helix, CubicSplineCurve) is described to these kernels by
the same bundle of arrays, so one compiled specialization serves all of them: one
:class:`CurveArrays` (the packed entry points take it as the two arrays of :func:`pack` and
read it with :func:`unpack`). They are compiled
with ``error_model="numpy"``: a division by zero gives inf/NaN, which the status codes report,
instead of raising ZeroDivisionError inside the control loop (issue 11).


* ``kind``: :data:`KIND_LINE`, :data:`KIND_CIRCLE`, :data:`KIND_HELIX`, :data:`KIND_SPLINE`.
* ``par`` (float64 vector): closed-form parameters (layout per kind, see the curve modules).
* ``knots`` (m+1,), ``coef`` (4, m, 3): piecewise cubic σ(θ) in scipy's ``PPoly`` layout
  (spline only; dummies otherwise).
* ``fgrid`` (N+1,), ``fcoef`` (6, N, 3): piecewise quintic s(θ) of the transported normals
  (generic parallel-transport frame; spline and Python curves).
* ``cum`` (N+1,): arc length at ``fgrid`` (spline).
* ``samp_t`` (M,), ``samp_p`` (M, 3): samples for the global (cold-start) search.

Frame arrays ``F`` have shape (3, 3, 3): ``F[k, :, j]`` is the k-th θ-derivative of frame
column j (e_∥, e_⊥, e_⋔).
"""

from __future__ import annotations

import enum
import functools
import math
from typing import NamedTuple

import numpy as np
from numba import njit

KIND_PY = -1
KIND_LINE = 0
KIND_CIRCLE = 1
KIND_HELIX = 2
KIND_SPLINE = 3


class CurveStatus(enum.IntEnum):
    """Result of the closest-point problem on a curve (the foot point θ* of (37))."""

    OK = 0  # converged to an interior minimum
    ENDPOINT = 1  # the minimum is an end of an open curve (η saturates there)
    NOT_CONVERGED = 2  # Newton did not converge (or ended on a non-minimum)
    DEGENERATE = 3  # every point is closest (the axis of a circle)
    NONFINITE = 4  # the query point is not finite


class PathError(enum.IntEnum):
    """Result of one stateful path-coordinates step (:func:`path_step`)."""

    NONE = 0  # a feasible sample
    YDOT = 1  # ẏ not finite (nothing written)
    JDQ = 2  # J̇q̇ not finite (nothing written)
    J = 3  # J not finite (nothing written)
    P = 4  # p not finite (nothing written)
    INFEASIBLE = 5  # not an error: a valid sample outside the feasible neighbourhood (h <= 0)


# module-level ints for the kernels (numba folds them as constants)
STATUS_OK = int(CurveStatus.OK)
STATUS_ENDPOINT = int(CurveStatus.ENDPOINT)
STATUS_NOT_CONVERGED = int(CurveStatus.NOT_CONVERGED)
STATUS_DEGENERATE = int(CurveStatus.DEGENERATE)
STATUS_NONFINITE = int(CurveStatus.NONFINITE)
ERR_NONE = int(PathError.NONE)
ERR_YDOT = int(PathError.YDOT)
ERR_JDQ = int(PathError.JDQ)
ERR_J = int(PathError.J)
ERR_P = int(PathError.P)
ERR_INFEASIBLE = int(PathError.INFEASIBLE)

H_TOL = 1e-9
"""Feasible iff the denominator h = ‖σ'‖² − σ''ᵀr exceeds ``H_TOL·‖σ'‖²`` (i.e. β < 1e9)."""

MAX_ITER = 60
N_CANDIDATES = 6
_STEP_TOL = 1e-11  # [m]: stop when a Newton step moves the foot point less than this
_NO_LS_STEP = 1e-7  # [m]: Newton steps shorter than this skip the line search (round-off)

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
GL_X = np.ascontiguousarray(_GL_X)
GL_W = np.ascontiguousarray(_GL_W)


# ----------------------------------------------------------------------------- small helpers
@njit(cache=True, error_model="numpy", inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, error_model="numpy")
def _wrap(theta, lo, hi):
    p = hi - lo
    t = theta - p * math.floor((theta - lo) / p)
    if t >= hi or t < lo:
        t = lo
    return t


@njit(cache=True, error_model="numpy")
def locate(breaks, x):
    """Index i of the piece with breaks[i] <= x < breaks[i+1], clamped to [0, m-1]."""
    m = breaks.shape[0] - 1
    if x < breaks[1]:
        return 0
    if x >= breaks[m - 1]:
        return m - 1
    lo = 1
    hi = m - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if breaks[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, error_model="numpy")
def pp3(breaks, coef, x, out, nder):
    """Evaluate a 3-D piecewise cubic and its derivatives up to ``nder`` into out[0..nder]."""
    i = locate(breaks, x)
    t = x - breaks[i]
    for c in range(3):
        c0 = coef[0, i, c]
        c1 = coef[1, i, c]
        c2 = coef[2, i, c]
        c3 = coef[3, i, c]
        out[0, c] = ((c0 * t + c1) * t + c2) * t + c3
        if nder >= 1:
            out[1, c] = (3.0 * c0 * t + 2.0 * c1) * t + c2
        if nder >= 2:
            out[2, c] = 6.0 * c0 * t + 2.0 * c1
        if nder >= 3:
            out[3, c] = 6.0 * c0


@njit(cache=True, error_model="numpy")
def pp5(breaks, coef, x, out):
    """Evaluate a 3-D piecewise quintic (coef (6, m, 3)) with 2 derivatives into out[0..2]."""
    i = locate(breaks, x)
    t = x - breaks[i]
    for c in range(3):
        c0 = coef[0, i, c]
        c1 = coef[1, i, c]
        c2 = coef[2, i, c]
        c3 = coef[3, i, c]
        c4 = coef[4, i, c]
        c5 = coef[5, i, c]
        out[0, c] = ((((c0 * t + c1) * t + c2) * t + c3) * t + c4) * t + c5
        out[1, c] = (((5.0 * c0 * t + 4.0 * c1) * t + 3.0 * c2) * t + 2.0 * c3) * t + c4
        out[2, c] = ((20.0 * c0 * t + 12.0 * c1) * t + 6.0 * c2) * t + 2.0 * c3


# ----------------------------------------------------------------------------- σ and derivatives
@njit(cache=True, error_model="numpy")
def derivs_into(kind, par, knots, coef, closed, lo, hi, theta, d):
    """Rows σ, σ', σ'', σ''' at θ into d (4, 3)."""
    if closed:
        theta = _wrap(theta, lo, hi)
    if kind == KIND_LINE:
        # par: start (0:3), unit direction (3:6), e_perp (6:9), e_trans (9:12)
        for c in range(3):
            d[0, c] = par[c] + theta * par[3 + c]
            d[1, c] = par[3 + c]
            d[2, c] = 0.0
            d[3, c] = 0.0
    elif kind == KIND_CIRCLE or kind == KIND_HELIX:
        # par: centre (0:3), u (3:6), v (6:9), axis (9:12), r (12), b (13), w (14)
        r = par[12]
        b = par[13]
        ct = math.cos(theta)
        st = math.sin(theta)
        for c in range(3):
            R = ct * par[3 + c] + st * par[6 + c]
            Q = st * par[3 + c] - ct * par[6 + c]
            d[0, c] = par[c] + r * R + b * theta * par[9 + c]
            d[1, c] = -r * Q + b * par[9 + c]
            d[2, c] = -r * R
            d[3, c] = r * Q
    else:
        pp3(knots, coef, theta, d, 3)


@njit(cache=True, error_model="numpy")
def derivs(kind, par, knots, coef, closed, lo, hi, theta):
    d = np.empty((4, 3))
    derivs_into(kind, par, knots, coef, closed, lo, hi, theta, d)
    return d


@njit(cache=True, error_model="numpy")
def derivs_grid(kind, par, knots, coef, closed, lo, hi, thetas):
    """σ..σ''' at many θ: (m, 4, 3)."""
    n = thetas.shape[0]
    out = np.empty((n, 4, 3))
    for i in range(n):
        derivs_into(kind, par, knots, coef, closed, lo, hi, thetas[i], out[i])
    return out


# ----------------------------------------------------------------------------- frames
@njit(cache=True, error_model="numpy")
def _normalize_jet(U, F, j):
    """Column j of F <- (w, w', w'') with w = u/‖u‖ (exact); U (3, 3) rows u, u', u''."""
    nu = math.sqrt(U[0, 0] * U[0, 0] + U[0, 1] * U[0, 1] + U[0, 2] * U[0, 2])
    inv = 1.0 / nu
    nu1 = 0.0
    for c in range(3):
        F[0, c, j] = U[0, c] * inv
        nu1 += F[0, c, j] * U[1, c]
    nu2 = -nu1 * nu1
    for c in range(3):
        F[1, c, j] = (U[1, c] - F[0, c, j] * nu1) * inv
        nu2 += U[1, c] * U[1, c] + U[0, c] * U[2, c]
    nu2 *= inv
    for c in range(3):
        F[2, c, j] = (U[2, c] - 2.0 * F[1, c, j] * nu1 - F[0, c, j] * nu2) * inv


@njit(cache=True, error_model="numpy")
def _third_column(F):
    """e_⋔ = e_∥ × e_⊥ and its first two derivatives (product rule)."""
    for k in range(3):
        for c in range(3):
            F[k, c, 2] = 0.0
    # (order of t, order of p, weight) for k = 0, 1, 2
    for k in range(3):
        for i in range(k + 1):
            w = 1.0 if (i == 0 or i == k) else 2.0
            a0 = F[i, 0, 0]
            a1 = F[i, 1, 0]
            a2 = F[i, 2, 0]
            b0 = F[k - i, 0, 1]
            b1 = F[k - i, 1, 1]
            b2 = F[k - i, 2, 1]
            F[k, 0, 2] += w * (a1 * b2 - a2 * b1)
            F[k, 1, 2] += w * (a2 * b0 - a0 * b2)
            F[k, 2, 2] += w * (a0 * b1 - a1 * b0)


@njit(cache=True, error_model="numpy")
def frame_from_normal(d, s, F):
    """Frame jet of e_∥ = σ'/‖σ'‖, e_⊥ = normalize((I − e_∥e_∥ᵀ) s), e_⋔ = e_∥ × e_⊥.

    d: (4, 3) σ..σ'''; s: (3, 3) s, s', s'' of the normal interpolant; F: (3, 3, 3) output.
    """
    U = np.empty((3, 3))
    for k in range(3):
        for c in range(3):
            U[k, c] = d[k + 1, c]
    _normalize_jet(U, F, np.int64(0))  # not a literal: one specialization for both columns
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    for c in range(3):
        t0 = F[0, c, 0]
        t1 = F[1, c, 0]
        t2 = F[2, c, 0]
        a0 += t0 * s[0, c]
        a1 += t1 * s[0, c] + t0 * s[1, c]
        a2 += t2 * s[0, c] + 2.0 * t1 * s[1, c] + t0 * s[2, c]
    for c in range(3):
        t0 = F[0, c, 0]
        t1 = F[1, c, 0]
        t2 = F[2, c, 0]
        U[0, c] = s[0, c] - t0 * a0
        U[1, c] = s[1, c] - t1 * a0 - t0 * a1
        U[2, c] = s[2, c] - t2 * a0 - 2.0 * t1 * a1 - t0 * a2
    _normalize_jet(U, F, np.int64(1))
    _third_column(F)


@njit(cache=True, error_model="numpy")
def rmf_frame_into(d, fgrid, fcoef, closed, lo, hi, theta, F):
    """Generic parallel-transport frame jet at θ from the normal spline (fgrid, fcoef)."""
    if closed:
        theta = _wrap(theta, lo, hi)
    s = np.empty((3, 3))
    pp5(fgrid, fcoef, theta, s)
    frame_from_normal(d, s, F)


@njit(cache=True, error_model="numpy")
def rmf_frame(d, fgrid, fcoef, closed, lo, hi, theta):
    F = np.empty((3, 3, 3))
    rmf_frame_into(d, fgrid, fcoef, closed, lo, hi, theta, F)
    return F


@njit(cache=True, error_model="numpy")
def frame_into(kind, par, fgrid, fcoef, closed, lo, hi, theta, d, F):
    """Frame jet [F, F', F''] at θ for a built-in curve (d = derivatives at θ)."""
    if kind == KIND_LINE:
        for c in range(3):
            F[0, c, 0] = par[3 + c]
            F[0, c, 1] = par[6 + c]
            F[0, c, 2] = par[9 + c]
        for k in range(1, 3):
            for c in range(3):
                for j in range(3):
                    F[k, c, j] = 0.0
    elif kind == KIND_CIRCLE:
        ct = math.cos(theta)
        st = math.sin(theta)
        for c in range(3):
            R = ct * par[3 + c] + st * par[6 + c]
            Q = st * par[3 + c] - ct * par[6 + c]
            F[0, c, 0] = -Q
            F[1, c, 0] = -R
            F[2, c, 0] = Q
            F[0, c, 1] = R
            F[1, c, 1] = -Q
            F[2, c, 1] = -R
            F[0, c, 2] = -par[9 + c]
            F[1, c, 2] = 0.0
            F[2, c, 2] = 0.0
    elif kind == KIND_HELIX:
        # closed-form rotation-minimizing frame, see vfix.geometry.helix
        r = par[12]
        b = par[13]
        w = par[14]
        k = b / w
        ct = math.cos(theta)
        st = math.sin(theta)
        phi = k * theta
        cp = math.cos(phi)
        sp = math.sin(phi)
        for c in range(3):
            u = par[3 + c]
            v = par[6 + c]
            a = par[9 + c]
            R = ct * u + st * v
            Q = st * u - ct * v
            B = (r * a + b * Q) / w
            F[0, c, 0] = (-r * Q + b * a) / w
            F[1, c, 0] = -r * R / w
            F[2, c, 0] = r * Q / w
            F[0, c, 1] = cp * R + sp * B
            F[1, c, 1] = -cp * Q + k * cp * B
            F[2, c, 1] = k * sp * Q - k * k * sp * B + (k * k - 1.0) * cp * R
        _third_column(F)
    else:
        rmf_frame_into(d, fgrid, fcoef, closed, lo, hi, theta, F)


@njit(cache=True, error_model="numpy")
def jet(kind, par, knots, coef, fgrid, fcoef, closed, lo, hi, theta):
    """(d (4, 3), F (3, 3, 3)) at θ."""
    d = np.empty((4, 3))
    F = np.empty((3, 3, 3))
    derivs_into(kind, par, knots, coef, closed, lo, hi, theta, d)
    frame_into(kind, par, fgrid, fcoef, closed, lo, hi, theta, d, F)
    return d, F


@njit(cache=True, error_model="numpy")
def double_reflection(pts, tan, r0):
    """Rotation-minimizing normals by the double-reflection method (Wang et al. 2008).

    pts, tan: (N+1, 3) points and unit tangents; r0: (3,) unit normal ⊥ tan[0].
    Returns (N+1, 3) unit normals, each ⊥ its tangent.
    """
    n = pts.shape[0]
    r = np.empty((n, 3))
    for c in range(3):
        r[0, c] = r0[c]
    v1 = np.empty(3)
    rl = np.empty(3)
    tl = np.empty(3)
    v2 = np.empty(3)
    for i in range(n - 1):
        for c in range(3):
            v1[c] = pts[i + 1, c] - pts[i, c]
        c1 = _dot(v1, v1)
        if c1 <= 0.0:
            for c in range(3):
                r[i + 1, c] = r[i, c]
            continue
        f = 0.0
        g = 0.0
        for c in range(3):
            f += v1[c] * r[i, c]
            g += v1[c] * tan[i, c]
        f *= 2.0 / c1
        g *= 2.0 / c1
        for c in range(3):
            rl[c] = r[i, c] - f * v1[c]
            tl[c] = tan[i, c] - g * v1[c]
            v2[c] = tan[i + 1, c] - tl[c]
        c2 = _dot(v2, v2)
        f2 = 0.0 if c2 <= 1e-300 else 2.0 / c2 * _dot(v2, rl)
        q = 0.0
        for c in range(3):
            r[i + 1, c] = rl[c] - f2 * v2[c]
            q += r[i + 1, c] * tan[i + 1, c]
        # remove round-off drift: re-orthogonalize against the tangent and normalize
        nr = 0.0
        for c in range(3):
            r[i + 1, c] -= q * tan[i + 1, c]
            nr += r[i + 1, c] * r[i + 1, c]
        nr = math.sqrt(nr)
        for c in range(3):
            r[i + 1, c] /= nr
    return r


# ----------------------------------------------------------------------------- arc length
@njit(cache=True, error_model="numpy")
def _speed_integral(kind, par, knots, coef, closed, lo, hi, a, b):
    """∫_a^b ‖σ'‖ dθ by 8-point Gauss-Legendre."""
    half = 0.5 * (b - a)
    mid = 0.5 * (a + b)
    d = np.empty((4, 3))
    acc = 0.0
    for i in range(GL_X.shape[0]):
        derivs_into(kind, par, knots, coef, closed, lo, hi, mid + half * GL_X[i], d)
        acc += GL_W[i] * math.sqrt(_dot(d[1], d[1]))
    return acc * half


@njit(cache=True, error_model="numpy")
def cumulative_arc_length(kind, par, knots, coef, closed, lo, hi, grid):
    n = grid.shape[0]
    cum = np.empty(n)
    cum[0] = 0.0
    for i in range(n - 1):
        cum[i + 1] = cum[i] + _speed_integral(
            kind, par, knots, coef, closed, lo, hi, grid[i], grid[i + 1]
        )
    return cum


@njit(cache=True, error_model="numpy")
def arc_length(kind, par, knots, coef, fgrid, cum, closed, lo, hi, total, theta):
    """Arc length from lo to θ (closed curves: unwrapped, whole laps add ``total``)."""
    base = 0.0
    if closed:
        p = hi - lo
        k = math.floor((theta - lo) / p)
        theta = theta - k * p
        base = k * total
    if kind == KIND_LINE:
        return base + (theta - lo)
    if kind == KIND_CIRCLE or kind == KIND_HELIX:
        return base + par[14] * (theta - lo)
    j = locate(fgrid, theta)
    return base + cum[j] + _speed_integral(kind, par, knots, coef, closed, lo, hi, fgrid[j], theta)


# ----------------------------------------------------------------------------- projection
@njit(cache=True, error_model="numpy")
def _copy43(src, dst):
    for i in range(4):
        for c in range(3):
            dst[i, c] = src[i, c]


@njit(cache=True, error_model="numpy", inline="always")
def _f_g_h(d, y):
    rr = 0.0
    g = 0.0
    h = 0.0
    for c in range(3):
        r = y[c] - d[0, c]
        rr += r * r
        g -= d[1, c] * r
        h += d[1, c] * d[1, c] - d[2, c] * r
    return 0.5 * rr, g, h


@njit(cache=True, error_model="numpy")
def derivs_ctx(ctx, theta, d):
    """The evaluator of a compiled kind for :func:`newton_with`: ``ctx`` = (kind, par, knots,
    coef, closed, lo, hi) of :func:`derivs_into`."""
    derivs_into(ctx[0], ctx[1], ctx[2], ctx[3], ctx[4], ctx[5], ctx[6], theta, d)


@njit(cache=True, error_model="numpy")
def newton(kind, par, knots, coef, closed, lo, hi, y, theta, maxstep, d):
    """:func:`newton_with` for a compiled kind. Returns (θ, status)."""
    ctx = (kind, par, knots, coef, closed, lo, hi)
    return newton_with(derivs_ctx, ctx, closed, lo, hi, y, theta, maxstep, d)


@njit(cache=True, error_model="numpy", inline="always")
def newton_with(ev, ctx, closed, lo, hi, y, theta, maxstep, d):
    """Safeguarded Newton on f(θ) = ½‖y − σ(θ)‖² from θ; d <- derivatives at the result.

    The one implementation for every curve: ``ev(ctx, θ, d)`` writes σ and its derivatives
    (4, 3) at θ (compiled kinds: :func:`derivs_ctx`; a curve given by Python callables runs
    this function's ``py_func`` with a Python evaluator, :meth:`vfix.geometry.curve.Curve.
    _project_jet`). Newton step −f'/f'' where f'' = h > 0, otherwise a descent step of length
    ``maxstep``; steps are limited to ``maxstep`` and backtracked until f decreases (Armijo).
    Open curves clamp to [lo, hi]; closed curves wrap. Returns (θ, status).
    """
    if closed:
        theta = _wrap(theta, lo, hi)
    else:
        theta = min(max(theta, lo), hi)
    ev(ctx, theta, d)
    f, g, h = _f_g_h(d, y)
    dn = np.empty((4, 3))
    for _ in range(MAX_ITER):
        if not closed:
            if theta <= lo and g >= 0.0:
                return theta, STATUS_ENDPOINT
            if theta >= hi and g <= 0.0:
                return theta, STATUS_ENDPOINT
        if h > 0.0:
            step = -g / h
        elif g != 0.0:
            step = -maxstep if g > 0.0 else maxstep
        else:
            step = 1e-3 * maxstep  # stationary but not a minimum: leave the maximum
        if step > maxstep:
            step = maxstep
        elif step < -maxstep:
            step = -maxstep
        speed = math.sqrt(_dot(d[1], d[1]))
        small = abs(step) * speed < _NO_LS_STEP
        alpha = 1.0
        tn = theta
        fn = f
        gn = g
        hn = h
        moved = False
        for _ls in range(60):
            tn = theta + alpha * step
            if closed:
                tn = _wrap(tn, lo, hi)
            else:
                tn = min(max(tn, lo), hi)
            ev(ctx, tn, dn)
            fn, gn, hn = _f_g_h(dn, y)
            if small or fn <= f + 1e-4 * alpha * step * g:
                moved = True
                break
            alpha *= 0.5
        if not moved:
            # no decrease possible at round-off level: we are at the minimum
            return theta, STATUS_OK if h > 0.0 else STATUS_NOT_CONVERGED
        taken = abs(alpha * step)
        theta = tn
        f = fn
        g = gn
        h = hn
        _copy43(dn, d)
        if taken * speed <= _STEP_TOL:
            if not closed and (theta <= lo or theta >= hi):
                continue  # let the endpoint test above decide
            return theta, STATUS_OK
    return theta, STATUS_NOT_CONVERGED


@njit(cache=True, error_model="numpy")
def cold_start(kind, par, knots, coef, samp_t, samp_p, closed, lo, hi, y, maxstep, d):
    """:func:`cold_start_with` for a compiled kind. Returns (θ, status)."""
    ctx = (kind, par, knots, coef, closed, lo, hi)
    best_i, nc = cold_candidates(samp_p, closed, y)
    return cold_start_with(newton_with, derivs_ctx, ctx, samp_t, best_i, nc, closed, lo, hi, y,
                           maxstep, d)  # fmt: skip


@njit(cache=True, error_model="numpy")
def cold_candidates(samp_p, closed, y):
    """The N_CANDIDATES best discrete local minima of the sampled distance ‖y − σ(θ_i)‖:
    (indices (N_CANDIDATES,), sorted best first; how many there are)."""
    n = samp_p.shape[0]
    dist2 = np.empty(n)
    for i in range(n):
        a = y[0] - samp_p[i, 0]
        b = y[1] - samp_p[i, 1]
        c = y[2] - samp_p[i, 2]
        dist2[i] = a * a + b * b + c * c
    # keep the N_CANDIDATES best discrete local minima, sorted (insertion; no argsort)
    best_i = np.full(N_CANDIDATES, -1, dtype=np.int64)
    best_d = np.full(N_CANDIDATES, np.inf)
    nc = 0
    for i in range(n):
        if closed:
            left = dist2[(i - 1) % n]
            right = dist2[(i + 1) % n]
        else:
            left = dist2[i - 1] if i > 0 else np.inf
            right = dist2[i + 1] if i < n - 1 else np.inf
        di = dist2[i]
        if di <= left and di <= right and di < best_d[N_CANDIDATES - 1]:
            k = N_CANDIDATES - 1
            while k > 0 and best_d[k - 1] > di:
                best_d[k] = best_d[k - 1]
                best_i[k] = best_i[k - 1]
                k -= 1
            best_d[k] = di
            best_i[k] = i
            nc = min(nc + 1, N_CANDIDATES)
    return best_i, nc


@njit(cache=True, error_model="numpy", inline="always")
def cold_start_with(newton_fn, ev, ctx, samp_t, best_i, nc, closed, lo, hi, y, maxstep, d):
    """Global search: ``newton_fn`` (:func:`newton_with`, or its Python function for a Python
    evaluator) from the candidates of :func:`cold_candidates`; the best result wins (a converged
    one on a tie). Returns (θ, status); d <- derivatives at θ."""
    best_f = np.inf
    best_t = samp_t[best_i[0]]
    best_s = STATUS_NOT_CONVERGED
    dd = np.empty((4, 3))
    for jj in range(nc):
        t0 = samp_t[best_i[jj]]
        t, s = newton_fn(ev, ctx, closed, lo, hi, y, t0, maxstep, dd)
        f, _g, _h = _f_g_h(dd, y)
        better = f < best_f * (1.0 - 1e-12) - 1e-30
        tie = abs(f - best_f) <= 1e-12 * best_f + 1e-30
        if better or (tie and s == STATUS_OK and best_s != STATUS_OK):
            best_f = f
            best_t = t
            best_s = s
            _copy43(dd, d)
    return best_t, best_s


@njit(cache=True, error_model="numpy")
def project(kind, par, knots, coef, samp_t, samp_p, closed, lo, hi, maxstep, y, theta0, warm):
    """Closest point: returns (θ*, status, d (4, 3) at θ*)."""
    d = np.empty((4, 3))
    if not (math.isfinite(y[0]) and math.isfinite(y[1]) and math.isfinite(y[2])):
        derivs_into(kind, par, knots, coef, closed, lo, hi, lo, d)
        return lo, STATUS_NONFINITE, d
    if warm and not math.isfinite(theta0):
        warm = False
    status = STATUS_OK
    if kind == KIND_LINE:
        s = 0.0
        for c in range(3):
            s += par[3 + c] * (y[c] - par[c])
        if s <= lo:
            s = lo
            status = STATUS_ENDPOINT
        elif s >= hi:
            s = hi
            status = STATUS_ENDPOINT
        theta = s
    elif kind == KIND_CIRCLE:
        x = 0.0
        z = 0.0
        for c in range(3):
            q = y[c] - par[c]
            x += par[3 + c] * q
            z += par[6 + c] * q
        rho = math.hypot(x, z)
        if rho <= 1e-12 * par[12]:
            theta = _wrap(theta0, lo, hi) if warm else lo
            status = STATUS_DEGENERATE
        else:
            theta = math.atan2(z, x)
            if theta < 0.0:
                theta += 2.0 * math.pi
            if theta >= hi:
                theta = lo
    else:
        if warm:
            theta, status = newton(kind, par, knots, coef, closed, lo, hi, y, theta0, maxstep, d)
        else:
            theta, status = cold_start(
                kind, par, knots, coef, samp_t, samp_p, closed, lo, hi, y, maxstep, d
            )
        return theta, status, d
    derivs_into(kind, par, knots, coef, closed, lo, hi, theta, d)
    return theta, status, d


# ----------------------------------------------------------------------------- path coordinates
@njit(cache=True, error_model="numpy", inline="always")
def input_code(ydot, jdq, J):
    """ERR_NONE if ydot (6,), jdq (6,), J (6, n) are finite, else ERR_YDOT, ERR_JDQ or ERR_J
    (:class:`PathError`).

    Per index the last non-finite entry of ydot/jdq decides (as the original loop did).
    """
    n = J.shape[1]
    code = ERR_NONE
    for i in range(6):
        if not math.isfinite(ydot[i]):
            code = ERR_YDOT
        elif not math.isfinite(jdq[i]):
            code = ERR_JDQ
    if code == ERR_NONE:
        for i in range(6):
            for j in range(n):
                if not math.isfinite(J[i, j]):
                    code = ERR_J
    return code


@njit(cache=True, error_model="numpy", inline="always")
def path_coordinates_into(d, F, y, ydot, jdq, J, E, yhd, jdh, Jh, xi):
    """PFC coordinate transformation (37)-(38) and its time derivative, into the outputs.

    E (3,3) = E_p, yhd (6,) = L_p ẏ, jdh (6,) = L̇_p ẏ + L_p J̇q̇, Jh (6,n) = L_p J, xi (2,).
    Returns (h, theta_dot, code) with code 0 = ok, 1 = non-finite ydot, 2 = non-finite
    Jdot_qdot, 3 = non-finite J.
    """
    n = J.shape[1]
    code = input_code(ydot, jdq, J)
    s1 = d[1]
    s2 = d[2]
    s3 = d[3]
    r0 = y[0] - d[0, 0]
    r1 = y[1] - d[0, 1]
    r2 = y[2] - d[0, 2]
    r = np.empty(3)
    r[0] = r0
    r[1] = r1
    r[2] = r2
    sp2 = _dot(s1, s1)
    sp = math.sqrt(sp2)
    h = sp2 - _dot(s2, r)
    hmin = H_TOL * sp2
    hs = h
    if abs(h) < hmin:
        hs = -hmin if h < 0.0 else hmin
    G = np.empty((8, 3))  # contiguous copies: e_⊥, e_⋔ and derivatives, v, a
    for c in range(3):
        for k in range(3):
            G[2 * k, c] = F[k, c, 1]
            G[2 * k + 1, c] = F[k, c, 2]
        G[6, c] = ydot[c]
        G[7, c] = jdq[c]
    ep = G[0]
    et = G[1]
    ep1 = G[2]
    et1 = G[3]
    ep2 = G[4]
    et2 = G[5]
    v = G[6]
    a = G[7]
    c1 = _dot(ep1, r)
    c3 = _dot(et1, r)
    for c in range(3):
        E[0, c] = sp * s1[c] / hs
        E[1, c] = ep[c] + c1 * s1[c] / hs
        E[2, c] = et[c] + c3 * s1[c] / hs
    th_d = _dot(s1, v) / hs
    yhd[0] = sp * th_d
    yhd[1] = _dot(ep, v) + c1 * th_d
    yhd[2] = _dot(et, v) + c3 * th_d
    rd = np.empty(3)
    for c in range(3):
        rd[c] = v[c] - s1[c] * th_d
    hdot = (2.0 * _dot(s1, s2) - _dot(s3, r)) * th_d - _dot(s2, rd)
    th_dd = (_dot(s1, a) + _dot(s2, v) * th_d - hdot * th_d) / hs
    jdh[0] = sp * th_dd + _dot(s1, s2) / sp * th_d * th_d
    jdh[1] = (
        _dot(ep1, v) * th_d
        + _dot(ep, a)
        + (_dot(ep2, r) * th_d + _dot(ep1, rd)) * th_d
        + c1 * th_dd
    )
    jdh[2] = (
        _dot(et1, v) * th_d
        + _dot(et, a)
        + (_dot(et2, r) * th_d + _dot(et1, rd)) * th_d
        + c3 * th_dd
    )
    for i in range(3, 6):
        yhd[i] = ydot[i]
        jdh[i] = jdq[i]
    for j in range(n):
        for i in range(3):
            Jh[i, j] = E[i, 0] * J[0, j] + E[i, 1] * J[1, j] + E[i, 2] * J[2, j]
        for i in range(3, 6):
            Jh[i, j] = J[i, j]
    xi[0] = _dot(ep, r)
    xi[1] = _dot(et, r)
    return h, th_d, code


# ----------------------------------------------------------------------------- packed entry points
# Python -> numba dispatch costs ~0.1 µs per argument and ~0.7 µs per returned array, and a
# structured array costs more to type than a plain one, so a curve travels as two plain arrays
# (meta, data) and outputs are filled in place:
#
# * meta (int64): the 8-byte words of one CURVE_META record (the kernels read it by field name
#   through ``meta.view(CURVE_META)[0]``);
# * data (float64): the arrays par, knots, coef, fgrid, fcoef, cum, samp_t, samp_p one after the
#   other, each flattened (C order), their sizes in the CURVE_META record.
#
# ``unpack(meta, data)`` returns them as one CurveArrays (views into data, no copies).
_I8 = np.int64

CURVE_META = np.dtype(
    [
        ("kind", _I8),  # KIND_LINE, KIND_CIRCLE, KIND_HELIX or KIND_SPLINE
        ("closed", _I8),  # 1: a closed curve (θ wraps in [lo, hi)), 0: open
        ("lo", np.float64),  # θ_min, the start of the domain
        ("hi", np.float64),  # θ_max, its end (lo + period on closed curves)
        ("total", np.float64),  # length L of the curve over [lo, hi] [m]
        ("maxstep", np.float64),  # the longest Newton step of the projection [θ]
        ("n_par", _I8),  # len(par)
        ("n_knots", _I8),  # len(knots) = m + 1
        ("m_coef", _I8),  # m: coef is (4, m, 3)
        ("n_fgrid", _I8),  # len(fgrid) = N + 1
        ("m_fcoef", _I8),  # N: fcoef is (6, N, 3)
        ("n_cum", _I8),  # len(cum)
        ("n_samp", _I8),  # M: samp_t is (M,), samp_p (M, 3)
    ]
)
"""The scalars of a packed curve and the sizes of its arrays in ``data`` (see :func:`pack`)."""


class CurveArrays(NamedTuple):
    """One built-in curve as the kernels see it (:func:`unpack`; views into the packed data).

    The module docstring describes the arrays; ``lo``, ``hi``, ``total`` and ``maxstep`` are
    those of :data:`CURVE_META`.
    """

    kind: int
    closed: bool
    lo: float
    hi: float
    total: float
    maxstep: float
    par: np.ndarray
    knots: np.ndarray
    coef: np.ndarray
    fgrid: np.ndarray
    fcoef: np.ndarray
    cum: np.ndarray
    samp_t: np.ndarray
    samp_p: np.ndarray


def pack(kind, closed, lo, hi, total, maxstep, par, knots, coef, fgrid, fcoef, cum, samp_t, samp_p):
    """(meta, data) arrays for the packed kernels (plain Python, called at construction).

    ``meta`` (int64): the words of one :data:`CURVE_META` record; ``data`` (float64): the arrays
    in the order of :class:`CurveArrays`, flattened.
    """
    head = np.zeros(1, dtype=CURVE_META)[0]
    head["kind"] = kind
    head["closed"] = 1 if closed else 0
    head["lo"] = lo
    head["hi"] = hi
    head["total"] = total
    head["maxstep"] = maxstep
    head["n_par"] = par.size
    head["n_knots"] = knots.size
    head["m_coef"] = coef.shape[1]
    head["n_fgrid"] = fgrid.size
    head["m_fcoef"] = fcoef.shape[1]
    head["n_cum"] = cum.size
    head["n_samp"] = samp_t.size
    meta = np.ascontiguousarray(np.array([head]).view(np.int64))
    parts = [
        np.ascontiguousarray(arr, dtype=np.float64).ravel()
        for arr in (par, knots, coef, fgrid, fcoef, cum, samp_t, samp_p)
    ]
    return meta, np.ascontiguousarray(np.concatenate(parts))


@njit(cache=True, error_model="numpy", inline="always")
def unpack(meta, data):
    """The :class:`CurveArrays` of the packed ``(meta, data)`` of :func:`pack`."""
    head = meta.view(CURVE_META)[0]
    m = head["m_coef"]
    mf = head["m_fcoef"]
    ns = head["n_samp"]
    par_end = head["n_par"]
    knots_end = par_end + head["n_knots"]
    coef_end = knots_end + 12 * m
    fgrid_end = coef_end + head["n_fgrid"]
    fcoef_end = fgrid_end + 18 * mf
    cum_end = fcoef_end + head["n_cum"]
    samp_t_end = cum_end + ns
    return CurveArrays(
        head["kind"],
        head["closed"] != 0,
        head["lo"],
        head["hi"],
        head["total"],
        head["maxstep"],
        data[:par_end],
        data[par_end:knots_end],
        data[knots_end:coef_end].reshape((4, m, 3)),
        data[coef_end:fgrid_end],
        data[fgrid_end:fcoef_end].reshape((6, mf, 3)),
        data[fcoef_end:cum_end],
        data[cum_end:samp_t_end],
        data[samp_t_end : samp_t_end + 3 * ns].reshape((ns, 3)),
    )


@njit(cache=True, error_model="numpy")
def k_derivs(meta, data, theta):
    c = unpack(meta, data)
    return derivs(c.kind, c.par, c.knots, c.coef, c.closed, c.lo, c.hi, theta)


@njit(cache=True, error_model="numpy")
def k_derivs_grid(meta, data, thetas):
    c = unpack(meta, data)
    return derivs_grid(c.kind, c.par, c.knots, c.coef, c.closed, c.lo, c.hi, thetas)


@njit(cache=True, error_model="numpy")
def k_cumulative(meta, data, grid):
    c = unpack(meta, data)
    return cumulative_arc_length(c.kind, c.par, c.knots, c.coef, c.closed, c.lo, c.hi, grid)


@njit(cache=True, error_model="numpy")
def k_jet(meta, data, theta):
    c = unpack(meta, data)
    return jet(c.kind, c.par, c.knots, c.coef, c.fgrid, c.fcoef, c.closed, c.lo, c.hi, theta)


@njit(cache=True, error_model="numpy")
def k_arc(meta, data, theta):
    c = unpack(meta, data)
    return arc_length(
        c.kind, c.par, c.knots, c.coef, c.fgrid, c.cum, c.closed, c.lo, c.hi, c.total, theta
    )


@njit(cache=True, error_model="numpy")
def k_closest(meta, data, y, theta0, warm, point, frame, xi):
    """Closest point into point (3,), frame (3,3), xi (2,); returns (θ*, status, dist, h, ‖σ'‖²)."""
    c = unpack(meta, data)
    theta, status, d = project(
        c.kind, c.par, c.knots, c.coef, c.samp_t, c.samp_p, c.closed, c.lo, c.hi, c.maxstep, y,
        theta0, warm,
    )  # fmt: skip
    F = np.empty((3, 3, 3))
    frame_into(c.kind, c.par, c.fgrid, c.fcoef, c.closed, c.lo, c.hi, theta, d, F)
    rr = 0.0
    x1 = 0.0
    x3 = 0.0
    h = 0.0
    sp2 = 0.0
    for i in range(3):
        r = y[i] - d[0, i]
        rr += r * r
        x1 += F[0, i, 1] * r
        x3 += F[0, i, 2] * r
        h += d[1, i] * d[1, i] - d[2, i] * r
        sp2 += d[1, i] * d[1, i]
        point[i] = d[0, i]
        for j in range(3):
            frame[i, j] = F[0, i, j]
    xi[0] = x1
    xi[1] = x3
    return theta, status, math.sqrt(rr), h, sp2


# ----------------------------------------------------------------------------- stateful step
# PathCoordinates keeps its state in one PATH_STATE record and writes one sample into one
# path_sample_dtype(n) record (the ManifoldState fields are views of it). Both are numpy
# structured records; the kernels read and write them by field name.
_F8 = np.float64

PATH_STATE = np.dtype(
    [
        ("theta", _F8),  # θ* of the last update (unwrapped on closed curves)
        ("theta_dot", _F8),  # θ̇* = σ'ᵀẏ_t / h of the last update (37) (0 if infeasible)
        ("offset", _F8),  # η1 = s(θ*) + offset [m]
        ("arc", _F8),  # arc length s(θ*) at the last update [m]
        ("has_theta", _F8),  # 1.0 after the first update since reset
        ("seed", _F8),  # θ seed of the next update (reset(theta0))
        ("has_seed", _F8),  # 1.0: ``seed`` is set
        ("pending_eta", _F8),  # η1 wanted at the next update (reset(eta0) / set_eta) [m]
        ("has_pending", _F8),  # 1.0: ``pending_eta`` is set
        ("dt", _F8),  # sample time T_s [s] (warm-start prediction θ* + θ̇*·T_s)
        ("predict", _F8),  # 1.0: predict the warm start with θ̇*·T_s
        ("extend", _F8),  # 1.0: continue an open curve beyond its ends along the end tangents
    ]
)
"""The state a :class:`~vfix.control.path_coordinates.PathCoordinates` keeps between samples."""


@functools.cache
def path_sample_dtype(n: int) -> np.dtype:
    """The path coordinates of one sample, (37)–(38) and App. A, for a J with n columns.

    Field names are those of :class:`~vfix.control.manifold_state.ManifoldState` (and of
    :func:`vfix.geometry._surface_kernels.surface_sample_dtype` for the common ones); with
    r = y_t − σ(θ*) and h = ‖σ'‖² − σ''ᵀr. All fields are float64.
    """
    return np.dtype(
        [
            ("theta", _F8, (1,)),  # θ* (unwrapped on closed curves)
            ("point", _F8, (3,)),  # σ(θ*) [m]
            ("frame", _F8, (3, 3)),  # columns e_∥, e_⊥, e_⋔ at θ*
            ("eta", _F8, (1,)),  # η1 = s(θ*) + offset [m] (37)
            ("xi", _F8, (2,)),  # [ξ1, ξ3] = [e_⊥ᵀr, e_⋔ᵀr] [m] (37)
            ("y_hat_dot", _F8, (6,)),  # L_p ẏ = [η̇1, ξ̇1, ξ̇3, ẏ_r] (38)
            ("E", _F8, (3, 3)),  # E_p of (38): [η̇1; ξ̇1; ξ̇3] = E_p ẏ_t
            ("Jdot_hat_qdot", _F8, (6,)),  # J̇̂_p q̇ = L̇_p ẏ + L_p J̇q̇ (App. A)
            ("beta", _F8, (1,)),  # β = ‖σ'‖²/h (h clamped to ±H_TOL‖σ'‖²)
            ("feasible", _F8),  # 1.0 inside the feasible neighbourhood, else 0.0
            ("h", _F8),  # the denominator h [m²/θ²]
            ("status", _F8),  # CurveStatus of the projection
            ("margin", _F8, (2,)),  # [η − η(start), η(end) − η] [m] (+inf: closed), extend_into
            ("dmap", _F8, (1, 1)),  # [[1]]: η increments -> end coordinates (arc length)
            ("J_hat", _F8, (6, n)),  # Ĵ_p = L_p J, L_p = blockdiag(E_p, I3)
        ]
    )


@njit(cache=True, error_model="numpy", inline="always")
def finish_step(st, theta, status, arc, h, th_d, sp2, out):
    """Feasibility, β, the η offset and the state update of one step (shared by all curves).

    ``st``: a :data:`PATH_STATE` record, ``out``: a :func:`path_sample_dtype` record.
    """
    hmin = H_TOL * sp2
    feasible = status == STATUS_OK and h > hmin
    hs = h
    if abs(h) < hmin:
        hs = math.copysign(hmin, h)
    beta = sp2 / hs
    if st.has_pending != 0.0:
        st.offset = st.pending_eta - arc
        st.has_pending = 0.0
    st.arc = arc
    st.theta = theta
    st.has_theta = 1.0
    st.theta_dot = th_d if feasible else 0.0
    out.theta[0] = theta
    out.eta[0] = arc + st.offset
    out.beta[0] = beta
    out.feasible = 1.0 if feasible else 0.0
    out.h = h
    out.status = status
    return feasible


@njit(cache=True, error_model="numpy", inline="always")
def extend_into(st, closed, total, status, d, F, y, ydot, jdq, J, arc, out):
    """Ends of an open curve: the margins and, beyond an end, the tangent-line coordinates.

    Beyond an open end the closest point is the endpoint (``status`` STATUS_ENDPOINT) and the
    arc length saturates, so η alone cannot see how far the tool went. With ``st.extend``
    the curve is continued by its end tangent: with r = y − σ(θ_end) and the end frame
    (e_∥, e_⊥, e_⋔), η = s(θ_end) + e_∥ᵀr, ξ = [e_⊥ᵀr, e_⋔ᵀr], E_p = [e_∥ᵀ; e_⊥ᵀ; e_⋔ᵀ]
    (θ̇* = 0, β = 1): the exact coordinates of the straight continuation, C¹ with (37)–(38) at
    the end where r ⊥ e_∥. ``out`` must hold the sample of (37)–(38) at the endpoint; the
    translational rows of E, ŷ̇, J̇̂q̇, Ĵ and ξ are overwritten.

    Writes ``out.margin`` = [s_ext − 0, L − s_ext] (s_ext the continued arc length,
    L = ``total``; +inf for closed curves). Returns ``(arc, extended)`` with the continued arc
    length.
    """
    if closed:
        out.margin[0] = math.inf
        out.margin[1] = math.inf
        return arc, False
    extended = st.extend != 0.0 and status == STATUS_ENDPOINT
    if extended:
        n = J.shape[1]
        rp = 0.0
        for c in range(3):
            rp += F[0, c, 0] * (y[c] - d[0, c])
        arc = arc + rp
        for i in range(3):
            e0 = F[0, 0, i]
            e1 = F[0, 1, i]
            e2 = F[0, 2, i]
            out.E[i, 0] = e0
            out.E[i, 1] = e1
            out.E[i, 2] = e2
            out.y_hat_dot[i] = e0 * ydot[0] + e1 * ydot[1] + e2 * ydot[2]
            out.Jdot_hat_qdot[i] = e0 * jdq[0] + e1 * jdq[1] + e2 * jdq[2]
            for j in range(n):
                out.J_hat[i, j] = e0 * J[0, j] + e1 * J[1, j] + e2 * J[2, j]
            if i > 0:
                out.xi[i - 1] = (
                    e0 * (y[0] - d[0, 0]) + e1 * (y[1] - d[0, 1]) + e2 * (y[2] - d[0, 2])
                )
    out.margin[0] = arc
    out.margin[1] = total - arc
    return arc, extended


@njit(cache=True, error_model="numpy", inline="always")
def _path_sample(st, closed, total, theta, status, arc, d, F, y, ydot, jdq, J, out):
    """The sample at the foot point θ*: (37)–(38) into ``out``, the ends (:func:`extend_into`),
    feasibility and the state update (:func:`finish_step`). ``d`` (4, 3) and ``F`` (3, 3, 3)
    are the derivatives and the frame jet at θ*, ``arc`` = s(θ*). Returns ERR_NONE or
    ERR_INFEASIBLE. Shared by the compiled curves (:func:`path_step`) and the curves written
    in Python (:func:`k_path_sample`)."""
    h, th_d, _code = path_coordinates_into(
        d, F, y, ydot, jdq, J, out.E, out.y_hat_dot, out.Jdot_hat_qdot, out.J_hat, out.xi
    )
    sp2 = 0.0
    for c in range(3):
        sp2 += d[1, c] * d[1, c]
        out.point[c] = d[0, c]
        for j in range(3):
            out.frame[c, j] = F[0, c, j]
    out.dmap[0, 0] = 1.0
    arc, extended = extend_into(st, closed, total, status, d, F, y, ydot, jdq, J, arc, out)
    if extended:  # the straight continuation: regular, θ̇* = 0, β = 1
        finish_step(st, theta, STATUS_OK, arc, sp2, 0.0, sp2, out)
        out.status = status
        return ERR_NONE
    if finish_step(st, theta, status, arc, h, th_d, sp2, out):
        return ERR_NONE
    return ERR_INFEASIBLE


@njit(cache=True, error_model="numpy")
def k_path_sample(st, closed, total, theta, status, arc, d, F, y, ydot, jdq, J, out):
    """Array interface of :func:`_path_sample` for curves without compiled kernels (their
    projection runs in Python): ``st`` (1,) :data:`PATH_STATE`, ``out`` (1,)
    :func:`path_sample_dtype`."""
    return _path_sample(st[0], closed, total, theta, status, arc, d, F, y, ydot, jdq, J, out[0])


@njit(cache=True, error_model="numpy")
def path_step(meta, data, st, y, ydot, jdq, J, out):
    """One PathCoordinates update of a built-in curve, (37)–(38): warm start from ``st``,
    projection, unwrapping, arc length, the sample into ``out``, feasibility and the state.

    Args (records by field name, arrays C-contiguous float64):
        meta, data: the curve's packed arrays (:func:`pack`).
        st: the :data:`PATH_STATE` record (updated in place).
        y: (3,) TCP position y_t [m]; ydot: (6,) ẏ = J q̇; jdq: (6,) J̇ q̇; J: (6, n).
        out: the :func:`path_sample_dtype` (n) record.

    Returns a :class:`PathError`: ERR_NONE (feasible) or ERR_INFEASIBLE (valid sample, not
    feasible), or an input error (ERR_P, ERR_YDOT, ERR_JDQ, ERR_J), in which case neither
    ``st`` nor ``out`` is modified.
    """
    if not (math.isfinite(y[0]) and math.isfinite(y[1]) and math.isfinite(y[2])):
        return ERR_P
    code = input_code(ydot, jdq, J)
    if code != ERR_NONE:
        return code
    c = unpack(meta, data)
    if st.has_theta != 0.0:
        warm = True
        ref = st.theta
        theta0 = ref
        if st.predict != 0.0:
            theta0 = ref + st.theta_dot * st.dt
    else:
        warm = st.has_seed != 0.0
        theta0 = st.seed if warm else 0.0
        ref = theta0
    theta, status, d = project(
        c.kind, c.par, c.knots, c.coef, c.samp_t, c.samp_p, c.closed, c.lo, c.hi, c.maxstep, y,
        theta0, warm,
    )  # fmt: skip
    F = np.empty((3, 3, 3))
    frame_into(c.kind, c.par, c.fgrid, c.fcoef, c.closed, c.lo, c.hi, theta, d, F)
    if c.closed and warm:
        p = c.hi - c.lo
        theta += math.floor((ref - theta) / p + 0.5) * p
    arc = arc_length(
        c.kind, c.par, c.knots, c.coef, c.fgrid, c.cum, c.closed, c.lo, c.hi, c.total, theta
    )
    return _path_sample(st, c.closed, c.total, theta, status, arc, d, F, y, ydot, jdq, J, out)


@njit(cache=True, error_model="numpy")
def k_path_step(meta, data, st, y, ydot, jdq, J, out):
    """Array interface of :func:`path_step` (the Python API): ``st`` (1,) :data:`PATH_STATE`,
    ``out`` (1,) :func:`path_sample_dtype` (n)."""
    return path_step(meta, data, st[0], y, ydot, jdq, J, out[0])
