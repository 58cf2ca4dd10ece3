"""The figures of a forbidden-region run (Figs. 14, 15): the region's patches masked to the
feasible boundary with the trace and the path segments, the state-machine mode and the plant's
signed distance over time, and the panels of the dominant surface segment (path D)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from vfix.errors import VfixError
from vfix.report.plotting import (
    _MASK_OFFSET,
    FIGURE_NUMBERS,
    _as2d,
    _equal_3d,
    _grid,
    _label_3d,
    _stride,
    _surface_mesh,
    _theta_box,
    _title,
    finish_panels,
    joint_torque_panel,
)
from vfix.report.series import (
    manifold_series,
    region_distances,
)

__all__ = [
    "region_figures",
]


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
        _title(experiment, 0, "forbidden region and TCP trace (segments A–G)", title),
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
    return finish_panels(
        fig,
        (a, b),
        experiment,
        0,
        "controller state and distance (path segments A–G shaded)",
        title,
    )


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
    joint_torque_panel(d, tt, np.asarray(log.tau, dtype=np.float64)[sel], "d")
    return finish_panels(
        fig, axes, experiment, 1, f"path segment {label} ({t0:.2f}–{t1:.2f} s)", title
    )
