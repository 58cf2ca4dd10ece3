"""The closest-point projection (4) of a surface given by Python callables, compiled.

A surface without a compiled kind (``_kind < 0``: a user :class:`~vfix.geometry.Surface`
subclass, a :class:`~vfix.geometry.GraphSurface` or :class:`~vfix.geometry.RevolutionSurface`
of Python functions) is projected by the one Newton of (4),
:func:`~vfix.geometry._surface_kernels.newton_with`, and the one result
(:func:`~vfix.geometry._surface_kernels.fill_result`), compiled here once with the evaluator
:func:`eval2_python`. That evaluator calls back into Python (numba ``objmode``) for the
surface's order-2 evaluation ``Surface._eval2(t1, t2)`` (18 floats: σ, σ_1, σ_2, σ_11, σ_12,
σ_22 [m]) and writes rows 0–6 of the packed (15, 3) jet; the iteration, its safeguards and
the result run compiled.

Cost of a warm projection: one call of :func:`project_python` (~1–2 µs of argument typing)
plus, per evaluation of the surface (about 3 per warm projection at 1 kHz), one callback
(~0.5 µs) and the user's functions (``GraphSurface.paper_paraboloid()``: ~12 µs per warm
``closest_point`` in all, ~4 µs for its compiled ``polynomial`` form, on the bench machine).
The first projection of the process loads (or, after a source change, compiles) this kernel.

An exception raised by the user's functions propagates unchanged out of the projection.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
from numba import njit, objmode

from vfix._jit import compiled_entry
from vfix.geometry._surface_kernels import NONFINITE, fill_result, header, newton_with

__all__ = ["eval2_python", "project", "project_python"]

_active = threading.local()
"""``surface``: the surface whose Python evaluation the running projection calls back (per
thread; :func:`project` sets and restores it, so a user function may project another
Python surface)."""


def _eval2_active(t1: float, t2: float) -> tuple[float, ...]:
    """The callback of :func:`eval2_python`: the active surface's ``_eval2(t1, t2)``."""
    return _active.surface._eval2(t1, t2)


@njit(cache=True, error_model="numpy")
def eval2_python(ctx, t1, t2, jet):
    """Order-2 evaluator for :func:`newton_with` of the active Python surface: σ and its first
    and second derivatives at (t1, t2) into rows 0–6 of ``jet`` (15, 3) (row 5, σ_21, = σ_12).
    ``ctx`` is unused (the surface is the thread's active one)."""
    with objmode(e="UniTuple(float64, 18)"):
        e = _eval2_active(t1, t2)
    for i in range(3):
        jet[0, i] = e[i]
        jet[1, i] = e[3 + i]
        jet[2, i] = e[6 + i]
        jet[3, i] = e[9 + i]
        jet[4, i] = e[12 + i]
        jet[5, i] = e[12 + i]
        jet[6, i] = e[15 + i]


@njit(cache=True, error_model="numpy")
def project_python(hdr, y0, y1, y2, t1, t2, lo1, hi1, lo2, hi2, max_iter, jet, res):
    """Warm projection (4) of y = (y0, y1, y2) [m] from θ = (t1, t2) on the box
    [lo1, hi1] × [lo2, hi2] of the active Python surface.

    ``hdr`` (6,): the words of the surface's :data:`~vfix.geometry._surface_kernels.SURFACE_HEADER`
    record (domain box and closed flags, ``Surface._hdr``); ``jet``
    (15, 3) scratch; ``res`` (RES_SIZE,) receives θ*, σ(θ*), e_⊥, ξ1, β1, β2, H and the status
    (:func:`fill_result`). Returns the status, or ``NONFINITE`` (``res`` not written) if σ is
    not finite at the start.
    """
    hd = header(hdr)
    t1, t2, code = newton_with(
        eval2_python, hdr, y0, y1, y2, t1, t2, lo1, hi1, lo2, hi2,
        hd.closed1 > 0.5, hd.closed2 > 0.5, max_iter, jet,
    )  # fmt: skip
    if code == NONFINITE:
        return code
    return fill_result(hdr, y0, y1, y2, t1, t2, code, jet, res)


def project(
    surface: Any,
    y0: float,
    y1: float,
    y2: float,
    t1: float,
    t2: float,
    box: tuple[float, float, float, float],
    max_iter: int,
    jet: np.ndarray,
    res: np.ndarray,
) -> int:
    """:func:`project_python` with ``surface`` as the active surface of this thread (restored
    afterwards, also when its functions raise). Returns the status (see there)."""
    global _entry
    entry = _entry
    lo1, hi1, lo2, hi2 = box
    args = (surface._hdr, y0, y1, y2, t1, t2, lo1, hi1, lo2, hi2, max_iter, jet, res)
    prev = getattr(_active, "surface", None)
    _active.surface = surface
    try:
        if entry is None:
            # the machine-code entry for these argument types (no typing per call); ours are
            # always a float64 (6,) header, floats, an int and float64 C arrays
            entry = _entry = compiled_entry(project_python, args)
        return int(entry(*args))
    finally:
        _active.surface = prev


_entry: Any = None
"""The :func:`~vfix._jit.compiled_entry` of :func:`project_python` (bound at the first call)."""
