"""Triangle meshes and polylines of the fixture geometry for the playground's 3-D scene.

Pure numpy on the :mod:`vfix.geometry` curve/surface API (``point_at``, ``domain``,
``closed``): a curve becomes a tube around sampled points, a surface a grid mesh over its
parameter domain with the domain boundary as polylines. No viser here (testable headless).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from vfix.errors import ConfigurationError

__all__ = ["Mesh", "curve_points", "surface_boundary", "surface_mesh", "tube_mesh"]


class Mesh(NamedTuple):
    """A triangle mesh.

    Attributes:
        vertices: (V, 3) [m], world frame.
        faces: (F, 3) int32 vertex indices, counter-clockwise seen from outside.
    """

    vertices: np.ndarray
    faces: np.ndarray


def curve_points(curve: Any, n: int = 200) -> np.ndarray:
    """n points (n, 3) [m] of a curve, evenly spaced in θ over its domain (closed: the last
    point equals the first)."""
    if n < 2:
        raise ConfigurationError(f"n must be >= 2, got {n!r}", name="n", value=n)
    lo, hi = (float(x) for x in np.asarray(curve.domain).reshape(-1)[:2])
    return np.array([curve.point_at(th) for th in np.linspace(lo, hi, n)], dtype=float)


def tube_mesh(points: Any, radius: float, sides: int = 10) -> Mesh:
    """A tube of ``radius`` [m] around a polyline (N, 3), N >= 2, with ``sides`` facets.

    The cross-section frame is parallel-transported along the polyline (no twist).
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < 2:
        raise ConfigurationError(
            f"points must be (N, 3) with N >= 2, got shape {P.shape}", name="points", value=P.shape
        )
    if not radius > 0.0:
        raise ConfigurationError(f"radius must be > 0, got {radius!r}", name="radius", value=radius)
    tangents = np.gradient(P, axis=0)
    norms = np.linalg.norm(tangents, axis=1, keepdims=True)
    tangents = tangents / np.where(norms > 0.0, norms, 1.0)
    t0 = tangents[0]
    a = np.array([1.0, 0.0, 0.0]) if abs(t0[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(t0, a)
    u /= np.linalg.norm(u)
    angles = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    rings = np.empty((len(P), sides, 3))
    for i, (p, t) in enumerate(zip(P, tangents, strict=True)):
        u = u - (u @ t) * t  # parallel transport: remove the tangential part
        nu = np.linalg.norm(u)
        u = u / nu if nu > 1e-12 else u
        w = np.cross(t, u)
        rings[i] = p + radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * w)
    faces = []
    for i in range(len(P) - 1):
        for j in range(sides):
            a0 = i * sides + j
            a1 = i * sides + (j + 1) % sides
            b0 = a0 + sides
            b1 = a1 + sides
            faces.append((a0, a1, b1))
            faces.append((a0, b1, b0))
    return Mesh(rings.reshape(-1, 3), np.asarray(faces, dtype=np.int32))


def _grid(surface: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    dom = np.asarray(surface.domain, dtype=float)
    return np.linspace(dom[0, 0], dom[0, 1], n), np.linspace(dom[1, 0], dom[1, 1], n)


def surface_mesh(surface: Any, n: int = 40) -> Mesh:
    """The surface sampled on an n × n grid over its parameter domain, as triangles."""
    if n < 2:
        raise ConfigurationError(f"n must be >= 2, got {n!r}", name="n", value=n)
    u, v = _grid(surface, n)
    V = np.array([surface.point_at(np.array([a, b])) for a in u for b in v], dtype=float)
    faces = []
    for i in range(n - 1):
        for j in range(n - 1):
            a = i * n + j
            faces.append((a, a + n, a + n + 1))
            faces.append((a, a + n + 1, a + 1))
    return Mesh(V, np.asarray(faces, dtype=np.int32))


def surface_boundary(surface: Any, n: int = 60) -> list[np.ndarray]:
    """The border of the surface's parameter domain mapped to the surface: polylines (n, 3).

    A closed parameter direction (e.g. a cylinder's angle) has no border of its own: only the
    two curves at the ends of the other direction remain (a fully closed surface has none).
    """
    dom = np.asarray(surface.domain, dtype=float)
    closed = tuple(bool(c) for c in surface.closed)
    lines: list[np.ndarray] = []
    for i in range(2):  # the border θ_i = const, running along the other direction
        if closed[i]:
            continue
        other = 1 - i
        s = np.linspace(dom[other, 0], dom[other, 1], n)
        for value in dom[i]:
            pts = []
            for x in s:
                th = np.empty(2)
                th[i] = value
                th[other] = x
                pts.append(surface.point_at(th))
            lines.append(np.asarray(pts, dtype=float))
    return lines
