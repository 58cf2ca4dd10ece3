"""Circular helix σ(θ) = c + r(cos θ·u + sin θ·v) + bθ·a, b = pitch/(2π)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vfix._validate import as_finite_float, as_positive, as_vector
from vfix.errors import InvalidGeometry
from vfix.geometry import _curve_kernels as ck
from vfix.geometry.circle import plane_basis
from vfix.geometry.curve import KernelCurve

__all__ = ["Helix"]


class Helix(KernelCurve):
    """Open circular helix about ``axis``; θ ∈ [0, 2π·turns] is the winding angle.

    σ(θ) = c + r(cos θ·u + sin θ·v) + bθ·a with b = pitch/(2π), (u, v, a) right-handed
    (:func:`vfix.geometry.circle.plane_basis`); it winds counter-clockwise about a and rises by
    ``pitch`` per turn (a negative pitch descends). ‖σ'‖ = w = √(r² + b²), arc length wθ.

    Frame (closed form, exactly rotation minimizing): with R = cos θ·u + sin θ·v (outward
    radial), Q = sin θ·u − cos θ·v, binormal B = (r·a + b·Q)/w and φ = bθ/w,

        e_∥ = (−r·Q + b·a)/w,  e_⊥ = cos φ·R + sin φ·B,  e_⋔ = e_∥ × e_⊥,

    which satisfies e_⊥' = (e_∥ᵀe_⊥')e_∥ exactly (no twist about the tangent) and starts at
    the outward radial direction, like :class:`~vfix.geometry.circle.Circle` and the generic
    rule (−principal normal) of :mod:`vfix.geometry.curve`.

    Closest point: safeguarded Newton (warm start) or a global search over 32 samples per
    turn (cold start). An endpoint minimum (a point beyond the first or last turn) is
    reported ``feasible=False``.

    Args:
        center: (3,) centre of the start circle [m].
        radius: r > 0 [m].
        pitch: rise per turn along ``axis`` [m], ≠ 0.
        turns: number of turns > 0.
        axis: (3,) nonzero helix axis (default +z).
        reference: optional (3,) direction of σ(0) − c (default world x made ⊥ axis).
        orientation: σ_r: Orientation, 3 ZYX Euler angles [rad], or None.

    Raises:
        InvalidGeometry: non-positive radius or turns, zero pitch or axis, non-finite values.
    """

    def __init__(
        self,
        center: Any,
        radius: float,
        pitch: float,
        turns: float,
        axis: Any = (0.0, 0.0, 1.0),
        *,
        reference: Any = None,
        orientation: Any = None,
    ) -> None:
        c = as_vector(center, "center", 3, InvalidGeometry)
        r = as_positive(radius, "radius", InvalidGeometry)
        p = as_finite_float(pitch, "pitch", InvalidGeometry)
        if p == 0.0:
            raise InvalidGeometry(
                "pitch must be nonzero (use Circle for a planar circle), got 0.0",
                name="pitch",
                value=pitch,
            )
        n_turns = as_positive(turns, "turns", InvalidGeometry)
        try:
            u, v, a = plane_basis(axis, reference)
        except InvalidGeometry as exc:
            if exc.name == "normal":
                raise InvalidGeometry(
                    str(exc).replace("normal", "axis"), name="axis", value=axis
                ) from exc
            raise
        b = p / (2.0 * math.pi)
        w = math.hypot(r, b)
        theta_max = 2.0 * math.pi * n_turns
        super().__init__((0.0, theta_max), False, orientation=orientation)
        self.center = c
        self.radius = r
        self.pitch = p
        self.turns = n_turns
        self.axis = a
        self.u = u
        self.v = v
        par = np.concatenate([c, u, v, a, [r, b, w]])
        samples = np.linspace(0.0, theta_max, max(math.ceil(32 * n_turns), 8) + 1)
        self._init_kernel(
            ck.KIND_HELIX,
            par,
            length=w * theta_max,
            samples=samples,
            max_step=math.pi / 4.0,
            name="helix",
        )

    def __repr__(self) -> str:
        return (
            f"Helix(center={self.center.tolist()}, radius={self.radius}, pitch={self.pitch}, "
            f"turns={self.turns}, axis={self.axis.tolist()})"
        )
