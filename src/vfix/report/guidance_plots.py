"""The figures of a guidance run (Figs. 6–13): the 3-D view of the manifold with the plant's TCP
trace (Example 3: the xy-plane view with the circles of minimum and maximum radius), and the
six-panel states figure (η vs η^p, ξ vs ξ^p, τ, φ_ed vs φ_pd, μ, joint torques)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from vfix.report.metrics import manifold_dimension
from vfix.report.plotting import (
    _DEG,
    _EULER,
    FIGURE_NUMBERS,
    _as2d,
    _curve_points,
    _equal_3d,
    _label_3d,
    _stride,
    _surface_mesh,
    _theta_box,
    _title,
    _trace_3d,
    finish_panels,
    joint_torque_panel,
)
from vfix.report.series import (
    ManifoldSeries,
    _matrices_from_euler,
    manifold_series,
    relative_euler_series,
)

__all__ = [
    "guidance_figures",
]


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
    k = manifold_dimension(manifold)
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
    ax.set_title(_title(experiment, 0, what, title), fontsize=9)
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
        _title(experiment, 0, "circles of min./max. radius and TCP trace (xy plane)", title),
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

    joint_torque_panel(f, t, np.asarray(log.tau, dtype=np.float64)[s.index], "f")
    return finish_panels(fig, axes, experiment, 1, "states, forces and torques", title)
