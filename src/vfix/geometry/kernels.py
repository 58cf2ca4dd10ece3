"""The public compiled API of the built-in curves and surfaces, for other packages' kernels.

The geometry's compiled implementation lives in the private modules ``_curve_kernels`` and
``_surface_kernels`` (their layouts may change with the geometry). Code outside
:mod:`vfix.geometry` that evaluates a built-in curve or surface inside its own ``@njit``
kernel (the simulated operator's hand target and manifold-frame push, :mod:`vfix.sim`) uses
these names instead: the same kernels, so the results equal ``Curve.derivatives``,
``Curve.closest_point``, ``Surface.derivatives`` and ``Surface.closest_point`` of the objects.

Curves (a :class:`~vfix.geometry.curve.KernelCurve`; ``args = curve_arrays(curve)``):

* :func:`curve_arrays` ``(curve) -> (meta, data) | None``: the curve's packed arrays, None for
  a curve without compiled kernels;
* ``curve_unpack(meta, data) -> CurveArrays``: the named tuple (``kind``, ``closed``, ``lo``,
  ``hi``, ``total``, ``maxstep``, ``par``, ``knots``, ``coef``, ``fgrid``, ``fcoef``, ``cum``,
  ``samp_t``, ``samp_p``) of views into the packed arrays, read by name (``c.coef``);
* ``curve_derivs_into(kind, par, knots, coef, closed, lo, hi, θ, d)``: σ, σ', σ'', σ''' at θ
  into d (4, 3) [m, m/rad, ...];
* ``curve_project(kind, par, knots, coef, samp_t, samp_p, closed, lo, hi, maxstep, y (3,), θ0,
  warm) -> (θ*, status, d (4, 3) at θ*)``: the closest point of y, warm-started at θ0 if
  ``warm`` (else a global search); status one of ``CURVE_OK`` … ``CURVE_NONFINITE``;
* ``curve_frame_into(kind, par, fgrid, fcoef, closed, lo, hi, θ, d, F)``: the frame jet
  [F, F', F''] (3, 3, 3) at θ (F columns e_∥, e_⊥, e_⋔; d = derivatives at θ).

Surfaces (a :class:`~vfix.geometry.surface.Surface` with compiled kernels;
``args = surface_arrays(surface)``):

* :func:`surface_arrays` ``(surface) -> (prm, kind, bounds (4,)) | None``: ``prm`` the words of
  the surface's ``SURFACE_HEADER`` record (domain, closed flags) and of its kind's parameter
  record (``PLANE_PARAMS`` …, read by name in the kernels), then the kind's arrays;
* ``surface_eval_jet(prm, kind, θ1, θ2, order, jet (15, 3), wk (SURFACE_WK_SIZE,))``: σ and its
  θ-derivatives up to ``order`` into ``jet`` (rows σ, σ_θ1, σ_θ2, then the higher orders);
* ``surface_project(prm, kind, y (3,), θ0 (2,), bounds (4,), max_iter, res
  (SURFACE_RES_SIZE,), jet, wk) -> status``: Newton projection from θ0; ``res[0:2]`` θ*,
  ``res[5:8]`` the normal e_⊥ of (9); status ``SURFACE_OK`` … ``SURFACE_NONFINITE``
  (``SURFACE_PINNED``: converged on the edge of a bounded domain).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vfix.geometry import _curve_kernels as _ck
from vfix.geometry import _surface_kernels as _sk
from vfix.geometry.curve import KernelCurve
from vfix.geometry.surface import Surface

__all__ = [
    "CURVE_NONFINITE",
    "CURVE_OK",
    "SURFACE_MAX_ITER",
    "SURFACE_NONFINITE",
    "SURFACE_NOT_CONVERGED",
    "SURFACE_OK",
    "SURFACE_PINNED",
    "SURFACE_RES_SIZE",
    "SURFACE_WK_SIZE",
    "CurveArrays",
    "curve_arrays",
    "curve_derivs_into",
    "curve_frame_into",
    "curve_project",
    "curve_unpack",
    "surface_arrays",
    "surface_eval_jet",
    "surface_project",
]

CURVE_OK = _ck.STATUS_OK
CURVE_NONFINITE = _ck.STATUS_NONFINITE
"""Curve projection status: the query point is not finite (nothing else is meaningful)."""

CurveArrays = _ck.CurveArrays
curve_unpack = _ck.unpack
curve_derivs_into = _ck.derivs_into
curve_project = _ck.project
curve_frame_into = _ck.frame_into

SURFACE_OK = _sk.OK
SURFACE_PINNED = _sk.PINNED
SURFACE_NOT_CONVERGED = _sk.NOT_CONVERGED
SURFACE_NONFINITE = _sk.NONFINITE
SURFACE_RES_SIZE = _sk.RES_SIZE
SURFACE_WK_SIZE = _sk.WK_SIZE
SURFACE_MAX_ITER = _sk.MAX_ITER

surface_eval_jet = _sk.eval_jet
surface_project = _sk.project


def curve_arrays(curve: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """The packed kernel arrays ``(meta, data)`` of a built-in curve, or None (a curve written
    in Python, without compiled kernels)."""
    if isinstance(curve, KernelCurve):
        return curve._meta, curve._data
    return None


def surface_arrays(surface: Any) -> tuple[np.ndarray, int, np.ndarray] | None:
    """``(prm, kind, bounds (4,))`` of a surface with compiled kernels (the built-in ones), or
    None (a surface written in Python)."""
    if isinstance(surface, Surface) and getattr(surface, "_kind", -1) >= 0:
        return surface._prm, int(surface._kind), np.array(surface._bounds, dtype=np.float64)
    return None
