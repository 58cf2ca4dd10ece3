"""What the figures of :mod:`vfix.report.figures` share: decimation, 3-D axes, titles with the
paper's figure numbers, the joint-torque panel and the finish of a time-series figure, manifold
meshes and parameter boxes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = [
    "FIGURE_NUMBERS",
    "MAX_POINTS",
    "finish_panels",
    "joint_torque_panel",
]

FIGURE_NUMBERS: dict[str, tuple[int, int]] = {
    "sec4": (6, 7),
    "ex1": (8, 9),
    "ex2": (10, 11),
    "ex3": (12, 13),
    "ex4": (14, 15),
}


"""Paper figure numbers (geometry view, time-series panels) of each experiment."""


MAX_POINTS = 5000


"""Samples plotted per curve at most (longer logs are decimated by a fixed stride)."""


_EULER = ("φ", "ϑ", "ψ")


_MASK_OFFSET = 1e-3  # [m], see _region_meshes


_DEG = 180.0 / math.pi


def _stride(n: int) -> int:
    return max(1, math.ceil(n / MAX_POINTS))


def _as2d(a: Any) -> np.ndarray | None:
    if a is None:
        return None
    arr = np.asarray(a, dtype=np.float64)
    return arr[:, None] if arr.ndim == 1 else arr.reshape(arr.shape[0], -1)


def _equal_3d(ax: Any, pts: np.ndarray) -> None:
    """Equal scaling on a 3-D axes: a cube around the finite points."""
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.size == 0:
        return
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    r = max(r, 1e-3)
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def _label_3d(ax: Any) -> None:
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def _title(experiment: str | None, which: int, text: str, title: str | None = None) -> str:
    """A figure's title: ``text``, named as the paper's figure ``which`` (0: the geometry
    view, 1: the time series) of ``experiment`` if it has one, and the caller's ``title`` on
    its own line."""
    if experiment in FIGURE_NUMBERS:
        text = f"Equivalent of the paper's Fig. {FIGURE_NUMBERS[experiment][which]}: {text}"
    return text + (f"\n{title}" if title else "")


def joint_torque_panel(ax: Any, t: np.ndarray, tau: np.ndarray, panel: str) -> None:
    """Panel ``panel`` (its letter): the first three joint torques τ_1..τ_3 [N m] (columns of
    ``tau`` (N, n)) over t (N,) [s]."""
    for i in range(3):
        ax.plot(t, tau[:, i], color=f"C{i}", label=f"τ_{i + 1}")
    ax.set_ylabel("joint torque [Nm]")
    ax.set_title(f"({panel}) first three joint torques", fontsize=9)


def finish_panels(
    fig: Any, axes: Any, experiment: str | None, which: int, text: str, title: str | None
) -> Any:
    """The common finish of a time-series figure: grid, the t [s] axis label and a legend on
    each of ``axes`` (a legend only where lines are labelled), and the figure title
    (:func:`_title` of the paper's figure ``which``, then the caller's ``title`` on its own
    line). Returns ``fig``."""
    for ax in np.ravel(axes):
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(_title(experiment, which, text, title), fontsize=10)
    return fig


# ==================================================================== manifold geometry
def _theta_box(manifold: Any, theta: np.ndarray, margin: float = 0.25) -> np.ndarray:
    """Parameter box to draw: closed directions from the domain, the others around θ*.

    Each free direction spans the range of θ* plus ``margin`` on both sides, and at least
    0.6 times the widest free direction (so a nearly straight trace still shows a patch of
    surface), at least 0.02; finite domain bounds clip the box.
    """
    dom = np.array(manifold.domain, dtype=np.float64).reshape(-1, 2)
    closed = getattr(manifold, "closed", False)
    closed = (closed,) if isinstance(closed, bool) else tuple(closed)
    box = dom.copy()
    th = theta[np.all(np.isfinite(theta), axis=1)] if theta.size else theta
    free = [i for i in range(dom.shape[0]) if not (closed[i] and np.all(np.isfinite(dom[i])))]
    centre, span = {}, {}
    for i in free:
        lo, hi = (float(th[:, i].min()), float(th[:, i].max())) if th.size else (-0.1, 0.1)
        centre[i], span[i] = 0.5 * (lo + hi), (hi - lo) * (1.0 + 2.0 * margin)
    widest = max(span.values(), default=0.0)
    for i in free:
        half = 0.5 * max(span[i], 0.6 * widest, 0.02)
        lo = max(centre[i] - half, dom[i, 0])
        hi = min(centre[i] + half, dom[i, 1])
        box[i] = (lo, hi) if lo < hi else dom[i]
    return box


def _grid(box: np.ndarray, n: int) -> np.ndarray:
    a = np.linspace(box[0, 0], box[0, 1], n)
    b = np.linspace(box[1, 0], box[1, 1], n)
    A, B = np.meshgrid(a, b, indexing="ij")
    return np.column_stack([A.ravel(), B.ravel()])


def _surface_mesh(surface: Any, box: np.ndarray, n: int = 36) -> tuple[np.ndarray, ...]:
    """X, Y, Z (n, n) of σ on an n × n grid of the parameter box (2, 2)."""
    th = _grid(box, n)
    if hasattr(surface, "points"):
        pts = np.asarray(surface.points(th), dtype=np.float64)
    else:
        pts = np.array([surface.point_at(x) for x in th])
    return tuple(pts[:, i].reshape(n, n) for i in range(3))


def _curve_points(curve: Any, theta: np.ndarray, n: int = 400) -> np.ndarray:
    box = _theta_box(curve, theta.reshape(-1, 1), margin=0.1)
    ts = np.linspace(box[0, 0], box[0, 1], n)
    return np.array([curve.point_at(float(x)) for x in ts])


def _trace_3d(ax: Any, p: np.ndarray) -> None:
    ax.plot(p[:, 0], p[:, 1], p[:, 2], color="C3", lw=1.8, label="TCP trace y_t (plant)")
    ax.scatter([p[0, 0]], [p[0, 1]], [p[0, 2]], marker="*", s=80, color="k", label="start")
