"""Circle σ(θ) = c + r(cos θ·u + sin θ·v), counter-clockwise about its normal (Example 1, 3)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vfix._validate import as_positive, as_vector
from vfix.errors import InvalidGeometry
from vfix.geometry import _curve_kernels as ck
from vfix.geometry.curve import KernelCurve

__all__ = ["Circle", "plane_basis"]


def plane_basis(normal: Any, reference: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Right-handed (u, v, n) with n = normal/‖normal‖ and u ⊥ n.

    u is ``reference`` made orthogonal to n if given, else the world x axis made orthogonal
    to n (world y if |n·x| > 0.9); v = n × u.

    Raises:
        InvalidGeometry: zero/non-finite normal, reference parallel to the normal.
    """
    n = as_vector(normal, "normal", 3, InvalidGeometry)
    nn = float(np.linalg.norm(n))
    if not nn > 0.0:
        raise InvalidGeometry(
            f"normal must be a nonzero vector, got {n.tolist()}", name="normal", value=normal
        )
    n = n / nn
    if reference is None:
        ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) <= 0.9 else np.array([0.0, 1.0, 0.0])
        name = "normal"
    else:
        ref = as_vector(reference, "reference", 3, InvalidGeometry)
        name = "reference"
    u = ref - (ref @ n) * n
    if np.linalg.norm(u) <= 1e-6 * max(float(np.linalg.norm(ref)), 1e-300):
        raise InvalidGeometry(
            f"reference must not be zero or parallel to the normal {n.tolist()}, "
            f"got {ref.tolist()}",
            name=name,
            value=reference,
        )
    u = u / np.linalg.norm(u)
    return u, np.cross(n, u), n


class Circle(KernelCurve):
    """Closed circle, counter-clockwise about ``normal``; θ ∈ [0, 2π) is the angle.

    σ(θ) = c + r(cos θ·u + sin θ·v) with (u, v, n) from :func:`plane_basis`: u is the
    direction of σ(0) from the centre (``reference`` made orthogonal to n, default world x;
    world y if the normal is near x). For normal = +z: u = x, v = y, as Example 3's
    Δσ = a sin(2πft)[cos θ, sin θ, 0].

    Frame (closed form, exactly parallel transported): e_∥ = −sin θ·u + cos θ·v,
    e_⊥ = cos θ·u + sin θ·v (outward radial, SPEC §3), e_⋔ = e_∥ × e_⊥ = −n.
    Arc length s = rθ; length 2πr.

    Closest point (closed form): θ* = atan2(vᵀ(y − c), uᵀ(y − c)). The denominator is
    h = r·ρ (ρ the distance from the axis), so every point off the axis is feasible with
    β = r/ρ; points on the axis (ρ ≤ 1e-12 r) are reported ``feasible=False`` (θ* = theta0 if
    given, else 0).

    Args:
        center: (3,) [m].
        radius: r > 0 [m].
        normal: (3,) plane normal, nonzero (default +z).
        reference: optional (3,) direction of σ(0) from the centre.
        orientation: σ_r: Orientation, 3 ZYX Euler angles [rad], or None.

    Raises:
        InvalidGeometry: non-positive radius, zero normal, non-finite values, bad shapes.
    """

    def __init__(
        self,
        center: Any,
        radius: float,
        normal: Any = (0.0, 0.0, 1.0),
        *,
        reference: Any = None,
        orientation: Any = None,
    ) -> None:
        c = as_vector(center, "center", 3, InvalidGeometry)
        r = as_positive(radius, "radius", InvalidGeometry)
        u, v, n = plane_basis(normal, reference)
        super().__init__((0.0, 2.0 * math.pi), True, orientation=orientation)
        self.center = c
        self.radius = r
        self.normal = n
        self.u = u
        self.v = v
        par = np.concatenate([c, u, v, n, [r, 0.0, r]])
        self._init_kernel(ck.KIND_CIRCLE, par, length=2.0 * math.pi * r, name="circle")

    def __repr__(self) -> str:
        return (
            f"Circle(center={self.center.tolist()}, radius={self.radius}, "
            f"normal={self.normal.tolist()})"
        )
