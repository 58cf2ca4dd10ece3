"""Straight line segment σ(θ) = start + θ·e_∥, θ ∈ [0, L] = arc length (paper App. A)."""

from __future__ import annotations

from typing import Any

import numpy as np

from vfix._validate import as_vector
from vfix.errors import InvalidGeometry
from vfix.geometry import _curve_kernels as ck
from vfix.geometry.curve import KernelCurve, default_normal

__all__ = ["Line"]


class Line(KernelCurve):
    """Open straight segment from ``start`` to ``end``, parametrized by arc length.

    σ(θ) = start + θ·e_∥ with e_∥ = (end − start)/L, θ ∈ [0, L], L = ‖end − start‖; hence
    ‖σ'‖ = 1, σ'' = σ''' = 0, the arc length is θ and β = 1 everywhere (SPEC §3).

    Frame (constant, trivially parallel transported): e_⊥ is ``normal`` made orthogonal to
    e_∥ if given, otherwise the world z axis made orthogonal to e_∥ (world x if |e_∥·z| > 0.9);
    e_⋔ = e_∥ × e_⊥.

    Closest point (closed form): θ* = clip(e_∥ᵀ(y − start), 0, L); a point beyond either end
    projects to the endpoint and is reported ``feasible=False``.

    Args:
        start: (3,) [m].
        end: (3,) [m], ≠ start.
        normal: optional (3,) direction for e_⊥ (not parallel to the line).
        orientation: σ_r: Orientation, 3 ZYX Euler angles [rad], or None.

    Raises:
        InvalidGeometry: non-finite or wrongly shaped points, zero length, normal ∥ line.
    """

    def __init__(
        self, start: Any, end: Any, *, normal: Any = None, orientation: Any = None
    ) -> None:
        a = as_vector(start, "start", 3, InvalidGeometry)
        b = as_vector(end, "end", 3, InvalidGeometry)
        length = float(np.linalg.norm(b - a))
        if not length > 1e-12 * max(1.0, float(np.linalg.norm(a))):
            raise InvalidGeometry(
                f"end must differ from start (zero-length line), got start={a.tolist()}, "
                f"end={b.tolist()}",
                name="end",
                value=end,
            )
        t = (b - a) / length
        if normal is None:
            p = default_normal(t)
        else:
            n = as_vector(normal, "normal", 3, InvalidGeometry)
            m = n - (n @ t) * t
            if np.linalg.norm(m) <= 1e-6 * max(float(np.linalg.norm(n)), 1e-300):
                raise InvalidGeometry(
                    f"normal must not be zero or parallel to the line direction {t.tolist()},"
                    f" got {n.tolist()}",
                    name="normal",
                    value=normal,
                )
            p = m / np.linalg.norm(m)
        super().__init__((0.0, length), False, orientation=orientation)
        self.start = a
        self.end = b
        self.direction = t
        par = np.concatenate([a, t, p, np.cross(t, p)])
        self._init_kernel(ck.KIND_LINE, par, length=length, name="line")

    def __repr__(self) -> str:
        return f"Line(start={self.start.tolist()}, end={self.end.tolist()})"
