"""Figures of a run, equivalent to the paper's Figs. 6–15 (matplotlib, no display).

Guidance runs (sec4, ex1, ex2, ex3 and any guidance scenario) get two figures:

* a 3-D view of the manifold (surface mesh or curve) with the plant's TCP trace (Figs. 6, 8,
  10); for Example 3 the xy-plane view of Fig. 12 with the circles of minimum and maximum radius;
* a six-panel figure (Figs. 7, 9, 11, 13): (a) tangential states η vs η^p [m], (b) transversal
  ξ (plant truth) vs ξ^p [mm], (c) true operator forces in manifold coordinates τ [N], (d)
  orientation deviations φ_ed (plant truth) vs φ_pd [deg], (e) true operator torques in the
  σ_r frame μ = R_dᵀ m_op [Nm], (f) first three joint torques [Nm].

Forbidden-region runs (ex4, Figs. 14, 15): a 3-D view of the region's patches (masked to the
feasible boundary) with the trace and the path segments A–G marked; the state-machine mode and
the plant's signed distance to the region over time with the segments shaded; and the panels
of path segment D (tangential, transversal, forces, joint torques).

Figures are :class:`matplotlib.figure.Figure` objects built without pyplot (no GUI backend, no
global state); :func:`save_figures` writes PNG (150 dpi) and PDF. Long logs are decimated to at
most :data:`MAX_POINTS` samples for plotting.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from vfix.errors import ConfigurationError, VfixError
from vfix.report.series import (
    ManifoldSeries,
    _matrices_from_euler,
    deviation_series,
    manifold_series,
    parse_segments,
    region_distances,
    relative_euler_series,
)

__all__ = [
    "FIGURE_NUMBERS",
    "MAX_POINTS",
    "build_figures",
    "guidance_figures",
    "region_figures",
    "save_figures",
    "write_figures",
]

logger = logging.getLogger(__name__)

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


def _title(experiment: str | None, which: int, text: str) -> str:
    if experiment in FIGURE_NUMBERS:
        return f"Equivalent of the paper's Fig. {FIGURE_NUMBERS[experiment][which]}: {text}"
    return text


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


# ==================================================================== guidance figures
def guidance_figures(
    log: Any,
    manifold: Any,
    *,
    experiment: str | None = None,
    series: ManifoldSeries | None = None,
    euler_reference_absolute: bool = False,
    radius_band: tuple[float, float] | None = None,
    title: str = "",
) -> dict[str, Figure]:
    """The geometry view and the six-panel state figure of a guidance run.

    Args:
        log: the run's SimLog (uses p_tcp, R_tcp, wrench_true, tau and the telemetry keys
            ``eta``, ``eta_ref``, ``xi_ref``, ``phi_pd``).
        manifold: the guidance Curve or Surface.
        experiment: ``"sec4" | "ex1" | "ex2" | "ex3"`` (names and titles the figures after the
            paper's), or None.
        series: precomputed :func:`~vfix.report.series.manifold_series` (default: computed
            with a stride of at most :data:`MAX_POINTS` samples).
        euler_reference_absolute: telemetry ``phi_pd`` holds the absolute Euler reference y_r^p
            (analytic-Jacobian laws) instead of the deviation φ_pd; it is converted.
        radius_band: (r_min, r_max) [m] of a dynamic circle (Example 3's Fig. 12 view).
        title: scenario title for the figure titles.

    Returns:
        ``{name: Figure}``; names ``figNN_<what>`` for the paper's experiments, else
        ``manifold`` and ``states``.
    """
    k = getattr(manifold, "k", None)
    if k not in (1, 2):
        raise ConfigurationError(
            f"manifold must be a Curve (k=1) or Surface (k=2), got {manifold!r}",
            name="manifold",
            value=manifold,
        )
    if series is None:
        series = manifold_series(log, manifold, stride=_stride(len(log.t)))
    nums = FIGURE_NUMBERS.get(experiment or "")
    geo_name = f"fig{nums[0]:02d}_" if nums else ""
    st_name = f"fig{nums[1]:02d}_states" if nums else "states"
    figs: dict[str, Figure] = {}
    if radius_band is not None and k == 1 and hasattr(manifold, "center"):
        figs[(geo_name + "radius_band") if nums else "manifold"] = _circle_band_figure(
            log, manifold, radius_band, series, experiment, title
        )
    else:
        figs[(geo_name + ("surface" if k == 2 else "path")) if nums else "manifold"] = (
            _geometry_figure(log, manifold, series, experiment, title)
        )
    figs[st_name] = _states_figure(
        log, manifold, series, experiment, euler_reference_absolute, title
    )
    return figs


def _geometry_figure(
    log: Any, manifold: Any, s: ManifoldSeries, experiment: str | None, title: str
) -> Figure:
    fig = Figure(figsize=(7.0, 6.0))
    ax = fig.add_subplot(projection="3d")
    p = np.asarray(log.p_tcp, dtype=np.float64)[s.index]
    if manifold.k == 2:
        X, Y, Z = _surface_mesh(manifold, _theta_box(manifold, s.theta))
        ax.plot_surface(X, Y, Z, alpha=0.3, color="C0", linewidth=0.2, edgecolor="C0")
        ax.plot([], [], [], color="C0", lw=4, alpha=0.4, label="surface S_t")
        mesh = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
        what = "surface S_t and TCP trace y_t"
    else:
        mesh = _curve_points(manifold, s.theta[:, 0])
        ax.plot(mesh[:, 0], mesh[:, 1], mesh[:, 2], color="C0", lw=1.0, alpha=0.7, label="path γ_t")
        what = "path γ_t and TCP trace y_t"
    _trace_3d(ax, p)
    _equal_3d(ax, np.vstack([mesh, p]))
    _label_3d(ax)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(_title(experiment, 0, what) + (f"\n{title}" if title else ""), fontsize=9)
    return fig


def _circle_band_figure(
    log: Any,
    circle: Any,
    band: tuple[float, float],
    s: ManifoldSeries,
    experiment: str | None,
    title: str,
) -> Figure:
    fig = Figure(figsize=(6.5, 6.0))
    ax = fig.add_subplot()
    c = np.asarray(circle.center, dtype=np.float64)
    u = np.asarray(getattr(circle, "u", (1.0, 0.0, 0.0)), dtype=np.float64)
    v = np.asarray(getattr(circle, "v", (0.0, 1.0, 0.0)), dtype=np.float64)
    ang = np.linspace(0.0, 2.0 * math.pi, 361)
    ring = np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v
    for r, style, lab in (
        (band[0], "--", f"r_p,min = {band[0]:.3f} m"),
        (float(circle.radius), ":", f"r_pc = {float(circle.radius):.3f} m"),
        (band[1], "--", f"r_p,max = {band[1]:.3f} m"),
    ):
        pts = c + r * ring
        ax.plot(pts[:, 0], pts[:, 1], style, color="C0", lw=1.2, label=lab)
    p = np.asarray(log.p_tcp, dtype=np.float64)[s.index]
    ax.plot(p[:, 0], p[:, 1], color="C3", lw=1.0, label="TCP trace y_t (plant)")
    ax.plot([p[0, 0]], [p[0, 1]], "k*", ms=10, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(
        _title(experiment, 0, "circles of min./max. radius and TCP trace (xy plane)")
        + (f"\n{title}" if title else ""),
        fontsize=9,
    )
    return fig


def _orientation_panels(
    log: Any, s: ManifoldSeries, absolute: bool
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, str]:
    """(φ_ed plant, φ_pd, μ = R_dᵀ m_op, σ_r note) on the series' samples.

    Without σ_r on the manifold the laws hold the orientation measured at reset, so R_d is
    the logged orientation of the first sample.
    """
    R = np.asarray(log.R_tcp, dtype=np.float64)[s.index]
    m = np.asarray(log.wrench_true, dtype=np.float64)[s.index, 3:]
    euler_ref = s.euler_ref
    note = "σ_r"
    if not np.all(np.isfinite(euler_ref)):
        R0 = np.asarray(log.R_tcp, dtype=np.float64)[0]
        e0 = relative_euler_series(np.zeros((1, 3)), R0[None])[0][0]
        euler_ref = np.repeat(e0[None], s.index.size, axis=0)
        note = "the start orientation"
    phi_ed, _ = relative_euler_series(euler_ref, R)
    phi_pd = _as2d(log.get("phi_pd"))
    phi_pd = None if phi_pd is None or phi_pd.shape[1] != 3 else phi_pd[s.index]
    if phi_pd is not None and absolute:
        phi_pd, _ = relative_euler_series(euler_ref, _matrices_from_euler(phi_pd))
    mu = np.einsum("nji,nj->ni", _matrices_from_euler(euler_ref), m)
    return phi_ed, phi_pd, mu, note


def _end_stops(log: Any, manifold: Any, s: ManifoldSeries, eta: np.ndarray | None) -> list[float]:
    """η of the two ends of an open path in the controller's η (empty otherwise): from the
    telemetry ``end_margin_lo/hi`` (η ∓ margin) when logged, else from the plant's θ* (η =
    arc length + offset)."""
    if getattr(manifold, "k", None) != 1 or bool(getattr(manifold, "closed", True)) or eta is None:
        return []
    lo, hi = _as2d(log.get("end_margin_lo")), _as2d(log.get("end_margin_hi"))
    e = eta[s.index, 0]
    if lo is not None and hi is not None and np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)):
        return [float(np.median(e - lo[s.index, 0])), float(np.median(e + hi[s.index, 0]))]
    if not hasattr(manifold, "arc_length"):
        return []
    arc = np.array(
        [manifold.arc_length(float(x)) if np.isfinite(x) else np.nan for x in s.theta[:, 0]]
    )
    off = e - arc
    off = off[np.isfinite(off)]
    if off.size == 0:
        return []
    o = float(np.median(off))
    return [o, o + float(manifold.length)]


def _states_figure(
    log: Any,
    manifold: Any,
    s: ManifoldSeries,
    experiment: str | None,
    absolute: bool,
    title: str,
) -> Figure:
    k = manifold.k
    t = s.t
    fig = Figure(figsize=(11.0, 9.0))
    axes = fig.subplots(3, 2, sharex=True)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.06, top=0.91, hspace=0.38, wspace=0.2)
    a, b, c, d, e, f = axes.ravel()
    t_names = ("η_1,1", "η_1,2") if k == 2 else ("η_1",)
    x_names = ("ξ_1",) if k == 2 else ("ξ_1", "ξ_3")
    f_names = ("τ_∥1", "τ_∥2", "τ_⊥") if k == 2 else ("τ_∥", "τ_⊥", "τ_⋔")

    eta, eta_ref = _as2d(log.get("eta")), _as2d(log.get("eta_ref"))
    if eta is not None:
        for i in range(min(k, eta.shape[1])):
            a.plot(t, eta[s.index, i], color=f"C{i}", label=t_names[i])
            if eta_ref is not None and i < eta_ref.shape[1]:
                a.plot(t, eta_ref[s.index, i], "--", color=f"C{i}", label=t_names[i] + "^p")
    elif k == 1 and hasattr(manifold, "arc_length"):
        arc = [manifold.arc_length(float(x)) if np.isfinite(x) else np.nan for x in s.theta[:, 0]]
        a.plot(t, arc, color="C0", label="arc length of θ* (plant)")
    stops = _end_stops(log, manifold, s, eta)
    for j, y in enumerate(stops):
        a.axhline(
            y, color="k", ls=":", lw=1.0, label="end stops (η of the ends)" if j == 0 else None
        )
    a.set_ylabel("η [m]")
    a.set_title(
        "(a) tangential states" + (" and the path's end stops" if stops else ""), fontsize=9
    )

    xi_ref = _as2d(log.get("xi_ref"))
    b.plot(t, 1e3 * s.distance, color="k", lw=0.9, label="distance from the manifold (plant)")
    for i in range(s.xi.shape[1]):
        b.plot(t, 1e3 * s.xi[:, i], color=f"C{i}", label=x_names[i] + " (plant)")
        if xi_ref is not None and i < xi_ref.shape[1]:
            b.plot(t, 1e3 * xi_ref[s.index, i], "--", color=f"C{i}", label=x_names[i] + "^p")
    if xi_ref is not None and xi_ref.shape[1] == s.xi.shape[1]:
        err = np.sqrt(np.sum((s.xi - xi_ref[s.index]) ** 2, axis=1))
        if np.any(np.isfinite(err)):
            b.text(
                0.02, 0.04, f"max ‖ξ − ξ^p‖ = {1e3 * float(np.nanmax(err)):.3g} mm",
                transform=b.transAxes, fontsize=8, va="bottom",
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.7"},
            )  # fmt: skip
    b.set_ylabel("ξ, distance [mm]")
    b.set_title("(b) transversal states and distance from the manifold (ends included)", fontsize=9)

    for i in range(3):
        c.plot(t, s.force[:, i], color=f"C{i}", label=f_names[i])
    c.set_ylabel("τ [N]")
    c.set_title("(c) operator forces in manifold coordinates (true)", fontsize=9)

    phi_ed, phi_pd, mu, note = _orientation_panels(log, s, absolute)
    for i in range(3):
        d.plot(t, _DEG * phi_ed[:, i], color=f"C{i}", label=f"{_EULER[i]}_ed (plant)")
        if phi_pd is not None:
            d.plot(t, _DEG * phi_pd[:, i], "--", color=f"C{i}", label=f"{_EULER[i]}_pd")
    d.set_ylabel("φ [deg]")
    d.set_title(f"(d) orientation deviation from {note}", fontsize=9)

    for i in range(3):
        e.plot(t, mu[:, i], color=f"C{i}", label=f"μ_{_EULER[i]}")
    e.set_ylabel("μ [Nm]")
    e.set_title("(e) operator torques μ = R_dᵀ m_op (true)", fontsize=9)

    tau = np.asarray(log.tau, dtype=np.float64)[s.index]
    for i in range(3):
        f.plot(t, tau[:, i], color=f"C{i}", label=f"τ_{i + 1}")
    f.set_ylabel("joint torque [Nm]")
    f.set_title("(f) first three joint torques", fontsize=9)

    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(
        _title(experiment, 1, "states, forces and torques") + (f"\n{title}" if title else ""),
        fontsize=10,
    )
    return fig


# ============================================================== forbidden-region figures
def _patches(region: Any) -> list[tuple[str, Any, int]]:
    out = []
    for i, patch in enumerate(getattr(region, "patches", []) or []):
        surface = getattr(patch, "surface", patch)
        name = str(getattr(patch, "name", None) or f"patch{i}")
        side = int(getattr(patch, "feasible_side", 1))
        out.append((name, surface, side))
    return out


def _project_thetas(surface: Any, pts: np.ndarray) -> np.ndarray:
    th = []
    warm = None
    for p in pts:
        try:
            proj = surface.closest_point(p, warm)
        except VfixError:
            warm = None
            continue
        warm = proj.theta
        th.append(np.asarray(proj.theta, dtype=np.float64))
    return np.array(th).reshape(-1, 2)


def _normals(surface: Any, thetas: np.ndarray) -> np.ndarray:
    out = np.zeros((thetas.shape[0], 3))
    for j, th in enumerate(thetas):
        try:
            out[j] = surface.normal_at(th)
        except VfixError:
            out[j] = 0.0  # singular parametrization point: test it unshifted
    return out


def _region_meshes(region: Any, trace: np.ndarray, n: int = 32) -> list[tuple[str, tuple]]:
    """Mesh of every patch, masked (NaN) where another patch makes it forbidden."""
    patches = _patches(region)
    samples = [trace[:: max(1, len(trace) // 400)]]
    for _, surface, _ in patches:
        if np.all(np.isfinite(surface.domain)):
            mesh = _surface_mesh(surface, surface.domain, 8)
            samples.append(np.column_stack([A.ravel() for A in mesh]))
    cloud = np.vstack(samples)
    has_sd = hasattr(region, "signed_distance") or hasattr(region, "signed_distances")
    out = []
    for name, surface, side in patches:
        if np.all(np.isfinite(surface.domain)):
            box = np.array(surface.domain, dtype=np.float64)
        else:
            box = _theta_box(surface, _project_thetas(surface, cloud), margin=0.05)
        X, Y, Z = _surface_mesh(surface, box, n)
        if has_sd:
            # test each mesh point 1 mm off the patch on its feasible side: a point of the
            # boundary is kept unless another patch makes it forbidden
            pts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
            pts = pts + _MASK_OFFSET * side * _normals(surface, _grid(box, n))
            bad = (region_distances(region, pts) < -1e-4).reshape(X.shape)
            X, Y, Z = (np.where(bad, np.nan, A) for A in (X, Y, Z))
        out.append((name, (X, Y, Z)))
    return out


def _dominant_surface_window(log: Any) -> tuple[str, float, float] | None:
    """Longest contiguous run of a ``SURFACE`` mode, as a stand-in for path D."""
    mode = np.asarray(log.mode).astype(int)
    names = list(log.mode_names or [])
    t = np.asarray(log.t)
    if mode.size == 0:
        return None
    edges = np.flatnonzero(np.diff(mode)) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [mode.size]])
    best = None
    for a, b in zip(starts, stops, strict=True):
        m = mode[a]
        if m < len(names) and names[m].upper().startswith("SURFACE"):
            if best is None or b - a > best[1] - best[0]:
                best = (a, b)
    if best is None:
        return None
    return ("D", float(t[best[0]]), float(t[best[1] - 1]))


def region_figures(
    log: Any,
    region: Any,
    *,
    segments: Sequence[tuple[str, float, float]] = (),
    experiment: str | None = "ex4",
    title: str = "",
) -> dict[str, Figure]:
    """The region view, the mode/distance timeline and the path-D panels (Figs. 14, 15).

    Args:
        log: the run's SimLog (p_tcp, mode, mode_names, wrench_true, tau, telemetry ``eta``,
            ``eta_ref``, ``xi``).
        region: a :class:`vfix.fixtures.ForbiddenRegion` (``patches`` with ``surface``,
            ``name``, ``feasible_side``; ``signed_distance(p)``, > 0 feasible).
        segments: labelled windows (label, t0, t1) [s], e.g. Example 4's A–G; the panels use
            the one labelled ``"D"`` (default: the longest stay in one SURFACE mode).
        experiment: names/titles after the paper's figures if ``"ex4"``.
        title: scenario title for the figure titles.

    Returns:
        ``{name: Figure}``: ``fig14_region``, ``fig14_states``, ``fig15_path_D`` (names without
        the ``figNN_`` prefix if ``experiment`` is not a paper experiment); the path-D figure is
        left out if there is no such window.
    """
    n = len(log.t)
    idx = np.arange(0, n, _stride(n))
    t = np.asarray(log.t, dtype=np.float64)
    p = np.asarray(log.p_tcp, dtype=np.float64)
    segs = [(str(a), float(b), float(c)) for a, b, c in segments]
    nums = FIGURE_NUMBERS.get(experiment or "")
    pre = (f"fig{nums[0]:02d}_", f"fig{nums[1]:02d}_") if nums else ("", "")
    figs: dict[str, Figure] = {}

    fig = Figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    pts = [p[idx]]
    for i, (name, (X, Y, Z)) in enumerate(_region_meshes(region, p[idx])):
        ax.plot_surface(X, Y, Z, alpha=0.25, color=f"C{i}", linewidth=0.1, edgecolor=f"C{i}")
        ax.plot([], [], [], color=f"C{i}", lw=4, alpha=0.4, label=f"patch {name}")
        pts.append(np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]))
    ax.plot(p[idx, 0], p[idx, 1], p[idx, 2], color="k", lw=1.2, label="TCP trace y_t (plant)")
    ax.scatter([p[0, 0]], [p[0, 1]], [p[0, 2]], marker="*", s=90, color="k", label="start")
    for label, t0, _ in segs:
        j = int(np.searchsorted(t, t0))
        if j < n:
            ax.text(p[j, 0], p[j, 1], p[j, 2], label, fontsize=9, color="C3", weight="bold")
    _equal_3d(ax, np.vstack(pts))
    _label_3d(ax)
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title(
        _title(experiment, 0, "forbidden region and TCP trace (segments A–G)")
        + (f"\n{title}" if title else ""),
        fontsize=9,
    )
    figs[pre[0] + "region"] = fig

    figs[pre[0] + "states"] = _mode_figure(log, region, idx, segs, experiment, title)

    window = next(((a, b, c) for a, b, c in segs if a.upper() == "D"), None)
    if window is None:
        window = _dominant_surface_window(log)
    if window is not None:
        figs[pre[1] + "path_D"] = _path_d_figure(log, region, window, experiment, title)
    return figs


def _mode_figure(
    log: Any, region: Any, idx: np.ndarray, segs: list, experiment: str | None, title: str
) -> Figure:
    t = np.asarray(log.t, dtype=np.float64)
    mode = np.asarray(log.mode).astype(int)
    names = list(log.mode_names or [])
    fig = Figure(figsize=(10.0, 6.0))
    a, b = fig.subplots(2, 1, sharex=True)
    fig.subplots_adjust(left=0.16, right=0.98, bottom=0.09, top=0.87, hspace=0.35)
    a.step(t[idx], mode[idx], where="post", color="C0")
    used = sorted(set(int(m) for m in np.unique(mode)))
    a.set_yticks(used)
    a.set_yticklabels([names[m] if m < len(names) else f"mode{m}" for m in used], fontsize=7)
    a.set_ylabel("state")
    a.set_title("(a) state machine of Fig. 3 over time", fontsize=9)
    if hasattr(region, "signed_distance") or hasattr(region, "signed_distances"):
        p = np.asarray(log.p_tcp, dtype=np.float64)
        d = region_distances(region, p[idx], t[idx])
        d = np.where(np.isfinite(d), d, np.nan)
        b.plot(t[idx], 1e3 * d, color="C3", label="signed distance (plant; < 0 = penetration)")
        b.axhline(0.0, color="k", lw=0.8)
        b.set_yscale("symlog", linthresh=0.1)  # sub-0.1 mm penetrations and 100 mm both visible
    b.set_ylabel("distance [mm] (symlog)")
    b.set_title("(b) distance of the TCP to the region boundary", fontsize=9)
    for ax in (a, b):
        for i, (label, t0, t1) in enumerate(segs):
            ax.axvspan(t0, t1, color="0.85" if i % 2 == 0 else "0.93", zorder=0)
            if ax is a:
                ax.text(0.5 * (t0 + t1), 0.97, label, transform=ax.get_xaxis_transform(),
                        ha="center", va="top", fontsize=9, weight="bold")  # fmt: skip
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(
        _title(experiment, 0, "controller state and distance (path segments A–G shaded)")
        + (f"\n{title}" if title else ""),
        fontsize=10,
    )
    return fig


def _active_patch(log: Any, region: Any, window: tuple[str, float, float]):
    patches = _patches(region)
    if not patches:
        return None
    t = np.asarray(log.t)
    sel = (t >= window[1]) & (t <= window[2])
    mode = np.asarray(log.mode).astype(int)[sel]
    names = list(log.mode_names or [])
    if mode.size:
        vals, counts = np.unique(mode, return_counts=True)
        m = int(vals[np.argmax(counts)])
        mname = names[m] if m < len(names) else ""
        if ":" in mname:
            target = mname.split(":", 1)[1]
            for entry in patches:
                if entry[0] == target:
                    return entry
    p = np.asarray(log.p_tcp, dtype=np.float64)[sel]
    p = p[:: max(1, len(p) // 50)]
    best, best_d = patches[0], math.inf
    for entry in patches:
        try:
            d = np.mean([abs(entry[1].closest_point(q).distance) for q in p]) if len(p) else 0.0
        except VfixError:
            continue
        if d < best_d:
            best, best_d = entry, d
    return best


def _path_d_figure(
    log: Any, region: Any, window: tuple[str, float, float], experiment: str | None, title: str
) -> Figure:
    label, t0, t1 = window
    t = np.asarray(log.t, dtype=np.float64)
    sel = np.flatnonzero((t >= t0) & (t <= t1))
    sel = sel[:: _stride(sel.size)] if sel.size else sel
    fig = Figure(figsize=(11.0, 7.0))
    axes = fig.subplots(2, 2, sharex=True)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.08, top=0.88, hspace=0.3, wspace=0.2)
    a, b, c, d = axes.ravel()
    tt = t[sel]
    eta, eta_ref = _as2d(log.get("eta")), _as2d(log.get("eta_ref"))
    if eta is not None:
        for i in range(min(2, eta.shape[1])):
            a.plot(tt, eta[sel, i], color=f"C{i}", label=f"η_1,{i + 1}")
            if eta_ref is not None and i < eta_ref.shape[1]:
                a.plot(tt, eta_ref[sel, i], "--", color=f"C{i}", label=f"η_1,{i + 1}^p")
    a.set_ylabel("η [m]")
    a.set_title("(a) tangential states", fontsize=9)
    patch = _active_patch(log, region, window)
    pname = "?"
    if patch is not None:
        pname, surface, side = patch
        dt = float(log.dt) if math.isfinite(float(log.dt)) else 0.0
        s = manifold_series(
            log, surface, t_start=t0 - 0.5 * dt, t_end=t1 + 0.5 * dt, stride=_stride(sel.size)
        )
        b.plot(s.t, 1e3 * side * s.xi[:, 0], color="C0", label=f"s_fr·ξ_1 to {pname} (plant)")
        names = ("τ_∥1", "τ_∥2", "s_fr·τ_⊥")
        for i in range(3):
            scale = side if i == 2 else 1.0
            c.plot(s.t, scale * s.force[:, i], color=f"C{i}", label=names[i])
    xi = _as2d(log.get("xi"))
    if xi is not None:
        side = patch[2] if patch is not None else 1
        b.plot(tt, 1e3 * side * xi[sel, 0], ":", color="C1", label="s_fr·ξ_1 (controller)")
    b.axhline(0.0, color="k", lw=0.8)
    b.set_ylabel("ξ [mm]")
    b.set_title("(b) transversal state (< 0: penetration)", fontsize=9)
    c.set_ylabel("τ [N]")
    c.set_title(f"(c) operator forces in the coordinates of {pname} (true)", fontsize=9)
    tau = np.asarray(log.tau, dtype=np.float64)[sel]
    for i in range(3):
        d.plot(tt, tau[:, i], color=f"C{i}", label=f"τ_{i + 1}")
    d.set_ylabel("joint torque [Nm]")
    d.set_title("(d) first three joint torques", fontsize=9)
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(
        _title(experiment, 1, f"path segment {label} ({t0:.2f}–{t1:.2f} s)")
        + (f"\n{title}" if title else ""),
        fontsize=10,
    )
    return fig


# ==================================================================== dispatch and save
def _radius_band(built: Any, log: Any) -> tuple[float, float] | None:
    circle = built.manifolds[0]
    if not hasattr(circle, "radius"):
        return None
    dev = None
    for owner in (getattr(built, "controller", None), getattr(built, "fixture", None)):
        cand = getattr(owner, "deviation", None)
        if cand is not None and callable(cand):
            dev = cand
            break
    r = float(circle.radius)
    amp = getattr(dev, "amplitude", None)
    if amp is not None:  # a sinusoid: the full band, even if the log is shorter than a period
        a = abs(float(np.atleast_1d(amp)[0]))
        off = float(np.atleast_1d(getattr(dev, "offset", 0.0))[0])
        return r + off - a, r + off + a
    t = np.asarray(log.t, dtype=np.float64)
    values = deviation_series(dev, t[:: _stride(t.size)]) if dev is not None else None
    if values is None:
        ref = _as2d(log.get("xi_ref"))
        values = None if ref is None else ref[np.isfinite(ref[:, 0])]
    if values is None or values.size == 0:
        return None
    return r + float(np.min(values[:, 0])), r + float(np.max(values[:, 0]))


def build_figures(built: Any, log: Any) -> dict[str, Figure]:
    """All figures of a run (guidance or forbidden region), keyed by file stem.

    Args:
        built: the :class:`~vfix.scenarios.scenario.BuiltScenario` (uses ``scenario``,
            ``manifolds``, ``region``, ``controller``, ``analysis``).
        log: the run's SimLog.
    """
    sc = built.scenario
    data = getattr(sc, "data", {}) or {}
    experiment = data.get("experiment")
    title = str(getattr(sc, "title", ""))
    region = getattr(built, "region", None)
    if region is not None:
        segs = parse_segments(dict(getattr(built, "analysis", {}) or {}))
        return region_figures(log, region, segments=segs, experiment=experiment, title=title)
    if not built.manifolds:
        return {}
    ctrl = getattr(built, "controller", None)
    band = _radius_band(built, log) if experiment == "ex3" else None
    return guidance_figures(
        log,
        built.manifolds[0],
        experiment=experiment,
        euler_reference_absolute=bool(getattr(ctrl, "euler_mode", False)),
        radius_band=band,
        title=title,
    )


def save_figures(
    figures: dict[str, Figure],
    out_dir: str | Path,
    *,
    dpi: int = 150,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """Write every figure as ``out_dir/<name>.<format>``. Returns the written paths."""
    for fmt in formats:
        if fmt not in ("png", "pdf", "svg"):
            raise ConfigurationError(
                f"formats must be among 'png', 'pdf', 'svg', got {fmt!r}", name="formats", value=fmt
            )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figures.items():
        for fmt in formats:
            path = out / f"{name}.{fmt}"
            fig.savefig(path, dpi=dpi)
            written.append(path)
    logger.debug("wrote %d figure files to %s", len(written), out)
    return written


def write_figures(built: Any, log: Any, out_dir: str | Path) -> list[Path]:
    """:func:`build_figures` then :func:`save_figures` (PNG 150 dpi + PDF). Returns the paths."""
    return save_figures(build_figures(built, log), out_dir)
