"""A scripted force push along a world direction or a direction of the manifold frame.

f(t) = magnitude · w(t) · d with the C¹ window w of :func:`smooth_window`. A manifold-frame push
on a built-in curve or surface runs the warm-started projection and the frame at the closest
point in one compiled call (:mod:`vfix.geometry.kernels`, the same kernels as
``closest_point``); otherwise, and when the warm start does not converge, it goes through
``closest_point``. A manifold-frame direction that is not a single axis may round a sum
differently from numpy's BLAS by an ulp.
"""

from __future__ import annotations

import enum
import functools
import math
from typing import Any, Literal

import numpy as np
from numba import njit

from vfix._validate import as_finite_float, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError
from vfix.geometry import kernels as gk
from vfix.geometry.primitives import t_cross
from vfix.sim.operators.base import Operator, Vec

__all__ = ["PushMode", "ScriptedPush", "push_dtype", "smooth_window"]


def smooth_window(t: float, start: float, duration: float, ramp: float) -> float:
    """Window in [0, 1]: 0 outside [start, start + duration], 1 on the plateau, cosine ramps.

    The ramps (each ``ramp`` [s] long, inside the window) are w = (1 − cos(π τ/ramp))/2, so the
    window is C¹.
    """
    tl = t - start
    if tl <= 0.0 or tl >= duration:
        return 0.0
    if ramp <= 0.0:
        return 1.0
    if tl < ramp:
        return 0.5 * (1.0 - math.cos(math.pi * tl / ramp))
    tr = duration - tl
    if tr < ramp:
        return 0.5 * (1.0 - math.cos(math.pi * tr / ramp))
    return 1.0


_F8, _I8 = np.float64, np.int64


@functools.cache
def push_dtype() -> np.dtype:
    """The manifold-frame push's state record (shape (1,) array; the kernels read it by name).

    The projection's work fields (``bounds``, ``res``, ``jet``, ``wk``) are used on a surface
    only; a curve uses ``theta[0]``.
    """
    return np.dtype(
        [
            ("theta", _F8, (2,)),  # warm start θ* of the closest point (a curve: theta[0])
            ("warm", _I8),  # 1: theta holds a warm start (0: cold, after reset)
            ("c", _F8, (3,)),  # direction coefficients in the manifold frame (unit)
            ("bounds", _F8, (4,)),  # surface: the domain box the projection stays in
            ("res", _F8, (gk.SURFACE_RES_SIZE,)),  # surface: the projection's result (θ*, n, …)
            ("jet", _F8, (15, 3)),  # surface: σ and its derivatives at θ* [m]
            ("wk", _F8, (gk.SURFACE_WK_SIZE,)),  # surface: the evaluators' work space
        ]
    )


class PushMode(enum.IntEnum):
    """How :class:`ScriptedPush` finds its direction."""

    WORLD = 0  # a fixed world direction
    CURVE = 1  # the frame of a built-in curve, compiled
    SURFACE = 2  # the frame of a built-in surface, compiled
    PYTHON = 3  # the frame through ``closest_point`` (a Python manifold)


@njit(cache=True)
def _push_out(out, scale, d0, d1, d2):
    """out[:3] += scale · (d0, d1, d2)."""
    out[0] += scale * d0
    out[1] += scale * d1
    out[2] += scale * d2


@njit(cache=True, inline="always")
def _push_frame(out, scale, c, a0, a1, a2, b0, b1, b2, n0, n1, n2):
    """out[:3] += scale · [a b n] c: the frame's columns a, b, n times the coefficients c (3,)."""
    c0 = c[0]
    c1 = c[1]
    c2 = c[2]
    _push_out(
        out,
        scale,
        a0 * c0 + b0 * c1 + n0 * c2,
        a1 * c0 + b1 * c1 + n1 * c2,
        a2 * c0 + b2 * c1 + n2 * c2,
    )


@njit(cache=True, inline="always")
def _writable(p):
    """A writable copy (3,) of the (read-only) TCP position: the projections are compiled for
    the writable arrays the coordinates pass, and a read-only one would compile them again."""
    y = np.empty(3)
    for i in range(3):
        y[i] = p[i]
    return y


@njit(cache=True)
def _push_curve(meta, data, st, p, out, scale):
    """Manifold-frame push on a built-in curve: warm-started closest point (cold on the first
    call), frame (e_∥, e_⊥, e_⋔) there, out[:3] += scale · F c; ``st`` the push record
    (:func:`push_dtype`, shape (1,)). Returns the status."""
    s = st[0]
    c = gk.curve_unpack(meta, data)
    theta, status, d = gk.curve_project(
        c.kind, c.par, c.knots, c.coef, c.samp_t, c.samp_p, c.closed, c.lo, c.hi, c.maxstep,
        _writable(p), s.theta[0], s.warm != 0,
    )  # fmt: skip
    if status == gk.CURVE_NONFINITE:
        return status
    F = np.empty((3, 3, 3))
    gk.curve_frame_into(c.kind, c.par, c.fgrid, c.fcoef, c.closed, c.lo, c.hi, theta, d, F)
    s.theta[0] = theta
    s.warm = 1
    _push_frame(
        out, scale, s.c, F[0, 0, 0], F[0, 1, 0], F[0, 2, 0], F[0, 0, 1], F[0, 1, 1], F[0, 2, 1],
        F[0, 0, 2], F[0, 1, 2], F[0, 2, 2],
    )  # fmt: skip
    return status


@njit(cache=True)
def _push_surface(prm, kind, st, p, out, scale):
    """Manifold-frame push on a built-in surface from the warm start in st: frame
    (t1, t2, e_⊥), out[:3] += scale · F c; ``st`` the push record (:func:`push_dtype`, shape
    (1,)). Returns the projection status; above PINNED
    nothing is written (the caller falls back to ``Surface.closest_point``, which also does
    the global search of a cold start: without a warm start this returns NOT_CONVERGED)."""
    s = st[0]
    if s.warm == 0:
        return gk.SURFACE_NOT_CONVERGED
    # slices: plain arrays, so the projection is compiled once for every caller
    res = s.res[:]
    jet = s.jet[:]
    wk = s.wk[:]
    status = gk.surface_project(
        prm, kind, _writable(p), s.theta[:], s.bounds[:], gk.SURFACE_MAX_ITER, res, jet, wk
    )
    if status > gk.SURFACE_PINNED:
        return status
    t1 = res[0]
    t2 = res[1]
    s.theta[0] = t1
    s.theta[1] = t2
    gk.surface_eval_jet(prm, kind, t1, t2, np.int64(3), jet, wk)
    u0 = jet[1, 0]
    u1 = jet[1, 1]
    u2 = jet[1, 2]
    nu = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    a0 = u0 / nu
    a1 = u1 / nu
    a2 = u2 / nu
    n0 = res[5]
    n1 = res[6]
    n2 = res[7]
    b0 = n1 * a2 - n2 * a1  # t2 = e_⊥ × t1
    b1 = n2 * a0 - n0 * a2
    b2 = n0 * a1 - n1 * a0
    _push_frame(out, scale, s.c, a0, a1, a2, b0, b1, b2, n0, n1, n2)
    return status


_WORLD = PushMode.WORLD
_CURVE_AXES = {"tangent": 0, "normal": 1, "binormal": 2}
_SURFACE_AXES = {"tangent": 0, "tangent1": 0, "tangent2": 1, "normal": 2}


class ScriptedPush(Operator):
    """A scripted force push: f(t) = magnitude · w(t) · d, no moment.

    w(t) is :func:`smooth_window` (0 outside [start, start + duration], 1 on the plateau,
    cosine ramps of ``ramp`` s inside the window).

    Args:
        start: push start time [s].
        duration: total push duration [s] (> 0), ramps included (2·ramp <= duration).
        direction: ``frame="world"``: a (3,) world direction (normalized internally).
            ``frame="manifold"``: a name or a (3,) vector of coefficients in the manifold frame
            at the closest point of the TCP. Curve frame (e_∥, e_⊥, e_⋔): names ``"tangent"``,
            ``"normal"`` (e_⊥), ``"binormal"`` (e_⋔). Surface frame (t1, t2, e_⊥) with
            t1 = σ_θ1/‖σ_θ1‖, t2 = e_⊥ × t1: names ``"tangent1"`` (or ``"tangent"``),
            ``"tangent2"``, ``"normal"`` (e_⊥ of (9)).
        magnitude: force magnitude [N] (negative flips the direction).
        frame: ``"world"`` or ``"manifold"``.
        ramp: ramp time [s] (>= 0).
        manifold: a vfix.geometry Curve or Surface (needed for ``frame="manifold"``).

    The closest point is warm-started from the previous call's θ* (a global search on the
    first call in the window and after ``reset()``); on the built-in curves and surfaces the
    projection and the frame run in one compiled call (the same kernels as
    ``closest_point``), falling back to ``closest_point`` when the warm start does not converge.
    """

    def __init__(
        self,
        start: float,
        duration: float,
        direction: Any,
        magnitude: float,
        *,
        frame: Literal["world", "manifold"] = "world",
        ramp: float = 0.0,
        manifold: Any = None,
    ) -> None:
        self.start = as_finite_float(start, "start")
        self.duration = as_positive(duration, "duration")
        self.magnitude = as_finite_float(magnitude, "magnitude")
        self.ramp = as_nonnegative(ramp, "ramp")
        if 2.0 * self.ramp > self.duration:
            raise ConfigurationError(
                f"ramp must be <= duration/2 = {self.duration / 2}, got {ramp!r}",
                name="ramp",
                value=ramp,
            )
        if frame not in ("world", "manifold"):
            raise ConfigurationError(
                f"frame must be 'world' or 'manifold', got {frame!r}", name="frame", value=frame
            )
        self.frame = frame
        self.manifold = manifold
        self._st = np.zeros(1, dtype=push_dtype())
        self._s = self._st.view(np.recarray)[0]
        self._mode = PushMode.WORLD
        curve = surface = None  # the compiled arrays of a built-in manifold
        if frame == "world":
            if isinstance(direction, str):
                raise ConfigurationError(
                    f"a named direction needs frame='manifold', got direction={direction!r}",
                    name="direction",
                    value=direction,
                )
            self._coeffs = self._unit(direction)
            self._k = 0
        else:
            if manifold is None or getattr(manifold, "k", None) not in (1, 2):
                raise ConfigurationError(
                    "frame='manifold' needs a vfix.geometry Curve (k=1) or Surface (k=2), got "
                    f"{manifold!r}",
                    name="manifold",
                    value=manifold,
                )
            self._k = int(manifold.k)
            axes = _CURVE_AXES if self._k == 1 else _SURFACE_AXES
            if isinstance(direction, str):
                if direction not in axes:
                    raise ConfigurationError(
                        f"direction must be one of {sorted(axes)} for this manifold, got "
                        f"{direction!r}",
                        name="direction",
                        value=direction,
                    )
                c = np.zeros(3)
                c[axes[direction]] = 1.0
                self._coeffs = c
            else:
                self._coeffs = self._unit(direction)
            self._mode = PushMode.PYTHON
            curve = gk.curve_arrays(manifold)
            surface = gk.surface_arrays(manifold)
            if curve is not None:
                self._mode = PushMode.CURVE
            elif surface is not None:
                self._mode = PushMode.SURFACE
                self._s.bounds[:] = surface[2]
        self._s.c[:] = self._coeffs
        self._cw = tuple(self._coeffs.tolist())
        # compiled frame: call(p, acc, scale) -> status; acc was added to if status <= _ok_max
        self._kcall: Any = None
        self._ok_max = -1
        if self._mode == PushMode.CURVE:
            self._kcall = functools.partial(_push_curve, *curve, self._st)
            self._ok_max = gk.CURVE_NONFINITE - 1
        elif self._mode == PushMode.SURFACE:
            prm, kind, _bounds = surface
            self._kcall = functools.partial(_push_surface, prm, kind, self._st)
            self._ok_max = gk.SURFACE_PINNED

    @property
    def _theta(self) -> Any:
        """Warm start θ* of the closest point (float for a curve, (2,) for a surface) or None."""
        s = self._s
        if s.warm == 0:
            return None
        return float(s.theta[0]) if self._k == 1 else s.theta.copy()

    @_theta.setter
    def _theta(self, value: Any) -> None:
        s = self._s
        if value is None:
            s.warm = 0
            return
        s.theta[: self._k] = value
        s.warm = 1

    @staticmethod
    def _unit(direction: Any) -> np.ndarray:
        d = as_vector(direction, "direction", 3)
        n = float(np.linalg.norm(d))
        if n < 1e-12:
            raise ConfigurationError(
                f"direction must be non-zero, got {direction!r}", name="direction", value=direction
            )
        return d / n

    def reset(self) -> None:
        """Forget the closest-point warm start."""
        self._theta = None

    def manifold_frame(self, p: np.ndarray) -> np.ndarray:
        """Manifold frame (3, 3) (columns) at the closest point of p (see class docstring)."""
        m = self.manifold
        proj = m.closest_point(p, self._theta)
        self._theta = proj.theta
        if self._k == 1:
            return np.asarray(proj.frame)
        n = np.asarray(proj.normal, dtype=np.float64)
        d1 = np.asarray(m.derivatives(proj.theta).d1[0], dtype=np.float64)
        t1 = d1 / np.linalg.norm(d1)
        t2 = np.array(t_cross(tuple(n.tolist()), tuple(t1.tolist())))
        return np.column_stack((t1, t2, n))

    def add_wrench(self, t: float, p: Vec, R: Vec, v: Vec, omega: Vec, acc: Vec) -> None:
        """acc[:3] += the push force [N] (no moment; see the class docstring)."""
        w = smooth_window(t, self.start, self.duration, self.ramp)
        if w == 0.0:
            return
        scale = self.magnitude * w
        if self._mode is _WORLD:
            c0, c1, c2 = self._cw
            _push_out(acc, scale, c0, c1, c2)
            return
        call = self._kcall
        if call is not None and p.__class__ is np.ndarray and p.shape == (3,):
            if call(p, acc, scale) <= self._ok_max:
                return
        self._push_py(p, acc, scale)

    def _push_py(self, p: Any, acc: np.ndarray, scale: float) -> None:
        """acc[:3] += scale · (manifold frame at the closest point of p) · coefficients by
        ``manifold_frame`` (cold start of a surface, fallback, Python geometry, p not a (3,)
        array); raises like ``closest_point`` on a bad p."""
        acc[:3] += scale * (self.manifold_frame(p) @ self._coeffs)
