"""Run summaries: the metrics of one simulation run (``metrics.json``) and its output files.

:func:`summarize` turns a :class:`~vfix.scenarios.scenario.BuiltScenario` and the
:class:`~vfix.sim.log.SimLog` of its run into a JSON-serializable dict:

* generic metrics of every run, from PLANT truth (the logged TCP pose and the applied operator
  wrench, not the controller's estimates): max/RMS transversal deviation from the guidance
  manifold (:func:`vfix.report.metrics.compute_metrics`), penetration of a forbidden region,
  tangential tracking error ‖η − η^p‖ (telemetry), peak/RMS operator force, peak command, time
  in each controller mode and the number of mode switches;
* for the paper's five experiments (``experiment = "sec4" | "ex1" | ... | "ex4"`` in the
  scenario file, SPEC §7) the headline metrics with the paper's value next to ours, and a
  ``"targets"`` dict ``{metric: {"ours", "paper", "target", "met", ...}}``.

Manifold coordinates from plant truth (:func:`manifold_series`): the closest point θ* of every
logged TCP position p (warm-started at the previous sample), the signed transversal coordinates
ξ (surface: ξ1 = e_⊥ᵀ(p − σ) of (9); path: [ξ1, ξ3] = [e_⊥ᵀ r, e_⋔ᵀ r] of App. A), and the true
operator force in manifold coordinates τ = E⁻ᵀ f_op of (22) evaluated at θ*: for a surface
τ = [b1ᵀf, b2ᵀf, e_⊥ᵀf] with the orthonormal tangent basis b1 = σ_θ1/‖σ_θ1‖, b2 = e_⊥ × b1 of
(7) (E_s = [∇g; e_⊥ᵀ] and ∇g = [b1 b2]ᵀ on the surface); for a path τ = [e_∥ᵀf/β, e_⊥ᵀf,
e_⋔ᵀf] (E_p = [β e_∥ᵀ; e_⊥ᵀ; e_⋔ᵀ]).

Keys read from the scenario's ``[analysis]`` table (all optional):

* ``segments = [["A", t0, t1], ...]``: labelled time windows [s] (Example 4's path A–G);
* ``push_window = [t0, t1]``: the window of the deliberate transversal push [s] (ex1, ex2);
  default: the windows of the scenario's scripted pushes (``ScriptedPush`` operators), else
  the samples where the true transversal force exceeds max(5 N, ½ its peak);
* ``moving_speed``: TCP speed [m/s] above which the robot counts as moving (sec4, default 0.01);
* ``xi_ref_amplitude``, ``xi_ref_frequency``, ``xi_ref_phase``: ex3's ξ1^p = a sin(2πft + φ)
  [m, Hz, rad] if the controller has no deviation Δσ(t) to evaluate.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from vfix.errors import ConfigurationError, VfixError
from vfix.geometry.primitives import nb_euler_from_matrices, nb_matrices_from_euler
from vfix.report import metrics as _metrics
from vfix.report.metrics import _plain

__all__ = [
    "EXPERIMENTS",
    "ManifoldSeries",
    "deviation_series",
    "linear_fit",
    "manifold_series",
    "mode_statistics",
    "parse_segments",
    "plant_effects",
    "region_depths",
    "region_distances",
    "relative_euler_series",
    "sinusoid_tracking_error",
    "summarize",
    "target_entry",
    "write_outputs",
]

logger = logging.getLogger(__name__)

EXPERIMENTS: dict[str, str] = {
    "sec4": "Sec. IV-B: dynamic SFC on the paraboloid (36), soft guidance (Figs. 6, 7)",
    "ex1": "Example 1: soft guidance on a circle, dynamic PFC (Figs. 8, 9)",
    "ex2": "Example 2: hard guidance on a spline path, kinematic PFC (Figs. 10, 11)",
    "ex3": "Example 3: hard dynamic guidance on an oscillating circle (Figs. 12, 13)",
    "ex4": "Example 4: hard forbidden region, AdmC + kinematic SFC/PFC (Figs. 14, 15)",
}
"""The paper's experiments (scenario key ``experiment``) and what they reproduce."""

DEFAULT_MOVING_SPEED = 0.01
"""TCP speed [m/s] above which the robot counts as moving (sec4's force-to-move metric)."""

MIN_FIT_RANGE = 10.0
"""Range [N] of a transversal force below which a failed ξ-vs-τ/k fit (ex1) is explained by
the small force range in the target's note (both directions always get targets)."""


# ================================================================ manifold series (plant)
class ManifoldSeries(NamedTuple):
    """Plant-truth manifold coordinates of a logged run (see the module docstring).

    Attributes:
        t: (n,) sample times [s].
        index: (n,) indices into the log.
        theta: (n, k) closest-point parameters θ*.
        xi: (n, 3 − k) signed transversal coordinates [m] (surface ξ1; path ξ1, ξ3).
        force: (n, 3) true operator force in manifold coordinates τ = E⁻ᵀ f_op [N]
            (surface [τ_∥1, τ_∥2, τ_⊥]; path [τ_∥, τ_⊥, τ_⋔]).
        force_tangential: (n,) norm of the true force's tangential part ‖f − f_normal‖ [N].
        euler_ref: (n, 3) σ_r(θ*) [rad] (NaN if the manifold has no orientation).
        feasible: (n,) bool, the projection reported a feasible point.
        distance: (n,) plant-truth distance ‖p − σ(θ*)‖ [m] of the TCP from the manifold
            itself: θ* is the closest point over the bounded domain, so beyond an open end
            or a patch edge this is the distance to the end / the edge (ξ is not).
    """

    t: np.ndarray
    index: np.ndarray
    theta: np.ndarray
    xi: np.ndarray
    force: np.ndarray
    force_tangential: np.ndarray
    euler_ref: np.ndarray
    feasible: np.ndarray
    distance: np.ndarray


def _window_indices(t: np.ndarray, t_start: float, t_end: float | None, stride: int) -> np.ndarray:
    if int(stride) < 1:
        raise ConfigurationError(
            f"stride must be >= 1, got {stride!r}", name="stride", value=stride
        )
    mask = t >= t_start
    if t_end is not None:
        mask &= t <= t_end
    return np.flatnonzero(mask)[:: int(stride)]


def manifold_series(
    log: Any,
    manifold: Any,
    *,
    stride: int = 1,
    t_start: float = 0.0,
    t_end: float | None = None,
) -> ManifoldSeries:
    """Project the logged TRUE TCP positions onto a curve or surface (module docstring).

    Args:
        log: a :class:`~vfix.sim.log.SimLog` (uses ``t``, ``p_tcp``, ``wrench_true``).
        manifold: a vfix Curve (``k = 1``) or Surface (``k = 2``).
        stride: use every ``stride``-th sample.
        t_start, t_end: time window [s] (inclusive).

    Returns:
        A :class:`ManifoldSeries`; samples whose projection fails are NaN (and infeasible).

    Raises:
        ConfigurationError: ``manifold`` is neither a curve nor a surface, or bad stride.
    """
    k = getattr(manifold, "k", None)
    if k not in (1, 2):
        raise ConfigurationError(
            f"manifold must be a Curve (k=1) or Surface (k=2), got {manifold!r}",
            name="manifold",
            value=manifold,
        )
    t_all = np.asarray(log.t, dtype=np.float64)
    idx = _window_indices(t_all, t_start, t_end, stride)
    p = np.asarray(log.p_tcp, dtype=np.float64)
    f = np.asarray(log.wrench_true, dtype=np.float64)[:, :3]
    n = idx.size
    theta = np.full((n, k), np.nan)
    xi = np.full((n, 3 - k), np.nan)
    force = np.full((n, 3), np.nan)
    f_tan = np.full(n, np.nan)
    feasible = np.zeros(n, dtype=bool)
    dist = np.full(n, np.nan)
    warm: Any = None
    for j, i in enumerate(idx):
        try:
            proj = manifold.closest_point(p[i], warm)
        except VfixError as exc:
            logger.debug("projection failed at t=%g: %s", t_all[i], exc)
            warm = None
            continue
        warm = proj.theta
        fi = f[i]
        theta[j] = proj.theta
        feasible[j] = bool(proj.feasible)
        dist[j] = math.sqrt(float(np.sum((p[i] - np.asarray(proj.point)) ** 2)))
        if k == 1:
            F = proj.frame
            xi[j] = proj.xi
            along = float(F[:, 0] @ fi)
            beta = float(proj.beta)
            force[j, 0] = along / beta if beta != 0.0 else math.nan
            force[j, 1] = float(F[:, 1] @ fi)
            force[j, 2] = float(F[:, 2] @ fi)
            f_tan[j] = abs(along)
        else:
            nrm = proj.normal
            d1 = manifold.derivatives(proj.theta).d1
            b1 = d1[0] / math.sqrt(float(d1[0] @ d1[0]))
            b2 = np.cross(nrm, b1)
            fn = float(nrm @ fi)
            xi[j, 0] = proj.distance
            force[j] = (float(b1 @ fi), float(b2 @ fi), fn)
            f_tan[j] = math.sqrt(max(float(fi @ fi) - fn * fn, 0.0))
    euler_ref = _orientation_series(manifold, theta)
    return ManifoldSeries(t_all[idx], idx, theta, xi, force, f_tan, euler_ref, feasible, dist)


def _orientation_series(manifold: Any, theta: np.ndarray) -> np.ndarray:
    n = theta.shape[0]
    out = np.full((n, 3), np.nan)
    ori = getattr(manifold, "orientation", None)
    if ori is None:
        return out
    if getattr(ori, "is_constant", False):
        out[:] = np.asarray(ori.jet(np.zeros(theta.shape[1])).euler_zyx, dtype=np.float64)
        return out
    for j in range(n):
        if np.all(np.isfinite(theta[j])):
            out[j] = ori.jet(theta[j]).euler_zyx
    return out


def _matrices_from_euler(e: np.ndarray) -> np.ndarray:
    """R = Rz(φ) Ry(ϑ) Rx(ψ) for (n, 3) angles. Returns (n, 3, 3)."""
    return nb_matrices_from_euler(np.ascontiguousarray(e, dtype=np.float64).reshape(-1, 3))


def relative_euler_series(euler_ref: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ_ed = ZYX(R_dᵀ R_e) and the rotation angle of R_dᵀ R_e, per sample.

    Args:
        euler_ref: (n, 3) reference ZYX angles σ_r [rad] (R_d = R(σ_r)).
        R: (n, 3, 3) actual orientations R_e (tool to world).

    Returns:
        ``(phi_ed (n, 3) [rad], angle (n,) [rad])``; NaN rows where σ_r is NaN.
    """
    e = np.asarray(euler_ref, dtype=np.float64).reshape(-1, 3)
    R = np.asarray(R, dtype=np.float64).reshape(-1, 3, 3)
    if e.shape[0] != R.shape[0]:
        raise ConfigurationError(
            f"euler_ref has {e.shape[0]} rows and R {R.shape[0]}; they must match",
            name="R",
            value=R.shape,
        )
    Rd = _matrices_from_euler(e)
    M = np.einsum("nji,njk->nik", Rd, R)
    tr = np.clip((np.trace(M, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    return nb_euler_from_matrices(np.ascontiguousarray(M)), np.arccos(tr)


# ========================================================================== small pieces
def deviation_series(deviation: Any, t: np.ndarray) -> np.ndarray | None:
    """Δσ(t) of a :class:`~vfix.control.references.Deviation` at the times ``t`` (n,).

    Returns:
        (n, m) values [m], or None if ``deviation`` is not callable.
    """
    if deviation is None or not callable(deviation):
        return None
    t = np.asarray(t, dtype=np.float64).ravel()
    rows = [np.atleast_1d(np.asarray(deviation(float(ti)).value, dtype=np.float64)) for ti in t]
    if not rows:
        return np.zeros((0, int(getattr(deviation, "dim", 1))))
    return np.vstack(rows)


def sinusoid_tracking_error(
    t: np.ndarray,
    xi: np.ndarray,
    amplitude: float,
    frequency: float,
    phase: float = 0.0,
    offset: float = 0.0,
) -> dict[str, float]:
    """Tracking error of a transversal coordinate against ξ^p = offset + a sin(2πft + φ).

    Example 3 (Sec. V-C): ξ1^p = a_rp sin(2π f_rp t), a_rp = 20 mm, f_rp = 0.5 Hz.

    Args:
        t: (n,) times [s].
        xi: (n,) measured ξ [m] (plant truth).
        amplitude: a [m]. frequency: f [Hz]. phase: φ [rad]. offset: [m].

    Returns:
        ``rms``, ``max`` (of |ξ − ξ^p|) and ``mean`` (signed) [m] over the finite samples.
    """
    t = np.asarray(t, dtype=np.float64).ravel()
    xi = np.asarray(xi, dtype=np.float64).ravel()
    if t.shape != xi.shape:
        raise ConfigurationError(
            f"t {t.shape} and xi {xi.shape} must have the same shape", name="xi", value=xi.shape
        )
    ref = offset + amplitude * np.sin(2.0 * math.pi * frequency * t + phase)
    return _error_stats(xi - ref)


def _error_stats(err: np.ndarray) -> dict[str, float]:
    e = np.asarray(err, dtype=np.float64).ravel()
    e = e[np.isfinite(e)]
    if e.size == 0:
        return {"rms": math.nan, "max": math.nan, "mean": math.nan}
    return {
        "rms": float(np.sqrt(np.mean(e * e))),
        "max": float(np.max(np.abs(e))),
        "mean": float(np.mean(e)),
    }


def linear_fit(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Least-squares line y ≈ slope·x + intercept and Pearson's r over the finite pairs.

    Returns:
        ``slope``, ``intercept``, ``r``, ``samples``, ``x_range`` (max − min of x); slope and r
        are NaN if x does not vary.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    out = {"slope": math.nan, "intercept": math.nan, "r": math.nan, "samples": int(x.size)}
    out["x_range"] = float(np.ptp(x)) if x.size else math.nan
    if x.size < 2:
        return out
    xm, ym = float(np.mean(x)), float(np.mean(y))
    dx, dy = x - xm, y - ym
    sxx, syy, sxy = float(dx @ dx), float(dy @ dy), float(dx @ dy)
    if not sxx > 0.0:
        return out
    slope = sxy / sxx
    out["slope"] = slope
    out["intercept"] = ym - slope * xm
    out["r"] = sxy / math.sqrt(sxx * syy) if syy > 0.0 else math.nan
    return out


def mode_statistics(log: Any) -> dict[str, Any]:
    """Time in each controller mode, number of switches and the visited sequence.

    Returns:
        ``time_in_mode`` {name: s}, ``switches`` int, ``sequence`` [names of consecutive runs]
        (at most 200 entries), ``names`` (index -> name).
    """
    mode = np.asarray(log.mode).astype(np.int64).ravel()
    names = list(getattr(log, "mode_names", []) or [])
    dt = float(log.dt)
    dt = dt if math.isfinite(dt) else 0.0

    def name(i: int) -> str:
        return names[i] if 0 <= i < len(names) else f"mode{i}"

    time_in: dict[str, float] = {}
    for value, count in zip(*np.unique(mode, return_counts=True), strict=True):
        time_in[name(int(value))] = float(count) * dt
    starts = np.flatnonzero(np.diff(mode)) + 1 if mode.size > 1 else np.zeros(0, int)
    seq = [name(int(mode[0]))] if mode.size else []
    seq += [name(int(mode[s])) for s in starts[:199]]
    return {
        "time_in_mode": time_in,
        "switches": int(starts.size),
        "sequence": seq,
        "names": [name(i) for i in range(max(len(names), int(mode.max()) + 1 if mode.size else 0))],
    }


def parse_segments(analysis: dict[str, Any]) -> list[tuple[str, float, float]]:
    """``analysis["segments"]`` as a list of (label, t0, t1) with t0 < t1 (empty if absent).

    Raises:
        ConfigurationError: an entry is not ``[label, t0, t1]`` with finite t0 < t1.
    """
    raw = (analysis or {}).get("segments", [])
    out = []
    for i, seg in enumerate(raw):
        if not (isinstance(seg, Sequence) and not isinstance(seg, str) and len(seg) == 3):
            raise ConfigurationError(
                f"analysis.segments[{i}] must be [label, t0, t1], got {seg!r}",
                name="analysis.segments",
                value=seg,
            )
        label, t0, t1 = str(seg[0]), float(seg[1]), float(seg[2])
        if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
            raise ConfigurationError(
                f"analysis.segments[{i}] needs finite t0 < t1 [s], got {seg!r}",
                name="analysis.segments",
                value=seg,
            )
        out.append((label, t0, t1))
    return out


def _window_from_analysis(analysis: dict[str, Any], key: str) -> tuple[float, float] | None:
    raw = (analysis or {}).get(key)
    if raw is None:
        return None
    if not (isinstance(raw, Sequence) and not isinstance(raw, str) and len(raw) == 2):
        raise ConfigurationError(
            f"analysis.{key} must be [t0, t1] in [s], got {raw!r}",
            name=f"analysis.{key}",
            value=raw,
        )
    t0, t1 = float(raw[0]), float(raw[1])
    if not t0 < t1:
        raise ConfigurationError(
            f"analysis.{key} needs t0 < t1, got {raw!r}", name=f"analysis.{key}", value=raw
        )
    return t0, t1


def _push_windows(built: Any, analysis: dict[str, Any]) -> list[tuple[float, float]] | None:
    """Windows [s] of the deliberate push: ``analysis.push_window``, else the scripted pushes."""
    window = _window_from_analysis(analysis, "push_window")
    if window is not None:
        return [window]
    op = getattr(built, "operator", None)
    ops = list(getattr(op, "operators", None) or ([op] if op is not None else []))
    out = []
    for o in ops:
        if type(o).__name__ == "ScriptedPush" and hasattr(o, "start") and hasattr(o, "duration"):
            out.append((float(o.start), float(o.start) + float(o.duration)))
    return out or None


def _push_mask(
    t: np.ndarray, normal_force: np.ndarray, windows: list[tuple[float, float]] | None
) -> np.ndarray:
    """Samples of the deliberate transversal push: in the windows, else |f_n| > max(5 N, ½ peak)."""
    if windows:
        mask = np.zeros(t.shape, dtype=bool)
        for t0, t1 in windows:
            mask |= (t >= t0) & (t <= t1)
        return mask
    fn = np.nan_to_num(np.asarray(normal_force, dtype=np.float64), nan=0.0)
    if fn.size == 0:
        return np.zeros(0, dtype=bool)
    return fn > max(5.0, 0.5 * float(np.max(fn)))


def target_entry(
    label: str,
    ours: float | None,
    target: float | Sequence[float],
    *,
    relation: str = "<=",
    paper: float | None = None,
    paper_text: str = "",
    unit: str = "",
    scale: float = 1.0,
    note: str = "",
) -> dict[str, Any]:
    """One entry of ``metrics["targets"]``: our value, the paper's, our target and whether met.

    Args:
        label: what is measured (human-readable).
        ours: our value in SI units (None/NaN: not measured, never met).
        target: the bound (``"<="``/``">="``) or the interval [lo, hi] (``"in"``), SI units.
        relation: ``"<="``, ``">="`` or ``"in"``.
        paper: the paper's value (SI) if it gives a number.
        paper_text: how the paper states it (e.g. ``"< 0.4 mm"``).
        unit: display unit; scale: factor SI -> display unit (e.g. 1000 for mm).
        note: why a target is missed, when that is known (printed with the miss).

    Raises:
        ConfigurationError: unknown relation or a malformed interval.
    """
    if relation not in ("<=", ">=", "in"):
        raise ConfigurationError(
            f"relation must be '<=', '>=' or 'in', got {relation!r}",
            name="relation",
            value=relation,
        )
    value = None if ours is None or not math.isfinite(float(ours)) else float(ours)
    if relation == "in":
        lo, hi = (float(x) for x in target)  # type: ignore[union-attr]
        if not lo <= hi:
            raise ConfigurationError(
                f"target interval must have lo <= hi, got {target!r}", name="target", value=target
            )
        tgt: Any = [lo, hi]
        met = value is not None and lo <= value <= hi
    else:
        tgt = float(target)  # type: ignore[arg-type]
        met = value is not None and (value <= tgt if relation == "<=" else value >= tgt)
    return {
        "label": label,
        "ours": value,
        "paper": None if paper is None else float(paper),
        "paper_text": paper_text,
        "target": tgt,
        "relation": relation,
        "unit": unit,
        "scale": float(scale),
        "met": bool(met),
        "note": "" if met else str(note),
    }


def plant_effects(built: Any) -> dict[str, Any]:
    """The plant effects that were on in a run (friction, sensor, servo, substeps, ...).

    Reads ``built.plant.config`` (:class:`~vfix.sim.plant.PlantConfig`) and ``built.plant.sensor``
    (:class:`~vfix.sim.sensors.ForceTorqueSensor`); keys that are unavailable are left out.
    """
    plant = getattr(built, "plant", None)
    out: dict[str, Any] = {}
    cfg = getattr(plant, "config", None)
    if cfg is not None:
        for key in (
            "dt", "substeps", "integrator", "command_mode", "friction", "armature",
            "servo_bandwidth_hz", "servo_feedforward", "payload_mass",
        ):  # fmt: skip
            if hasattr(cfg, key):
                out[key] = _plain(getattr(cfg, key))
    for key in ("viscous", "coulomb"):
        value = getattr(plant, key, None)
        if value is not None:
            out[key] = _plain(np.asarray(value, dtype=np.float64))
    sensor = getattr(plant, "sensor", None)
    if sensor is not None:
        out["sensor"] = {
            "noise_std_force": _plain(getattr(sensor, "noise_std_force", None)),
            "noise_std_torque": _plain(getattr(sensor, "noise_std_torque", None)),
            "bias": _plain(getattr(sensor, "bias", None)),
            "cutoff_hz": _plain(getattr(sensor, "cutoff_hz", None)),
        }
    return out


def _as2d(a: Any) -> np.ndarray | None:
    if a is None:
        return None
    arr = np.asarray(a, dtype=np.float64)
    return arr[:, None] if arr.ndim == 1 else arr.reshape(arr.shape[0], -1)


def _stats(x: np.ndarray) -> tuple[float, float]:
    x = np.asarray(x, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan
    return float(np.max(np.abs(x))), float(np.sqrt(np.mean(x * x)))


def _norm_rows(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(np.asarray(a, dtype=np.float64) ** 2, axis=1))


def _normal_stiffness(controller: Any, default: float = 5000.0) -> float:
    imp = getattr(controller, "impedance", None)
    normal = getattr(imp, "normal", None)
    if normal is None:
        return default
    if hasattr(normal, "stiffness"):
        return float(normal.stiffness(0.0))
    return float(getattr(normal, "k", default))


def _controller_deviation(built: Any) -> Any:
    for owner in (getattr(built, "controller", None), getattr(built, "fixture", None)):
        dev = getattr(owner, "deviation", None)
        if dev is not None and callable(dev):
            return dev
    return None


def region_distances(region: Any, points: Any, times: Any = None) -> np.ndarray:
    """Signed distance [m] of points (e.g. the logged TRUE TCP positions) to a forbidden region.

    Uses ``region.signed_distances(points, times)`` (warm-started, time-aware for moving
    regions) if the region has it, else ``region.signed_distance(p)`` per point. Positive is
    feasible, negative forbidden, +inf where no patch bounds the point.

    Args:
        region: a :class:`vfix.fixtures.ForbiddenRegion` (or anything with ``signed_distance``).
        points: (N, 3) [m]. times: (N,) [s] or None (t = 0).

    Returns:
        (N,) [m].
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if hasattr(region, "signed_distances"):
        t = np.zeros(len(p)) if times is None else np.asarray(times, dtype=np.float64)
        return np.asarray(region.signed_distances(p, t), dtype=np.float64).reshape(-1)
    return np.array([float(region.signed_distance(q)) for q in p])


def region_depths(region: Any, points: Any, times: Any, signed: Any) -> np.ndarray:
    """Set penetration depth [m] of points (the logged TRUE TCP positions) into a forbidden
    region: ``region.penetration_depths`` (the distance to the feasible region as a set,
    :meth:`vfix.fixtures.ForbiddenRegion.penetration_depth`) if the region has it, else the
    per-face depth max(0, −d) of the signed distances ``signed`` (N,); 0 where no patch bounds
    a point.

    Returns:
        (N,) [m], >= 0.
    """
    d = np.asarray(signed, dtype=np.float64).reshape(-1)
    if hasattr(region, "penetration_depths"):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        t = np.zeros(len(p)) if times is None else np.asarray(times, dtype=np.float64)
        return np.asarray(region.penetration_depths(p, t, signed=d), dtype=np.float64)
    return np.where(np.isfinite(d), np.maximum(-d, 0.0), 0.0)


class _CachedDistance:
    """A signed-distance callable answering precomputed samples (one pass over the log)."""

    def __init__(self, fn: Callable[[np.ndarray], float], points: np.ndarray, values: Any):
        self.values = np.asarray(values, dtype=np.float64)
        self._lookup = {p.tobytes(): v for p, v in zip(points, self.values, strict=True)}
        self._fn = fn

    def __call__(self, p: np.ndarray) -> float:
        v = self._lookup.get(np.asarray(p, dtype=np.float64).tobytes())
        return float(self._fn(p)) if v is None else float(v)


# ========================================================================== summarize
def summarize(built: Any, log: Any) -> dict[str, Any]:
    """Metrics of one run (JSON-serializable, non-finite values as None).

    Args:
        built: the :class:`~vfix.scenarios.scenario.BuiltScenario` that was run (uses
            ``.scenario`` (name, title, kind, data), ``.manifolds``, ``.region``,
            ``.controller``, ``.analysis``, ``.seed``, ``.plant``).
        log: the run's :class:`~vfix.sim.log.SimLog`.

    Returns:
        A flat dict of generic metrics (see :func:`vfix.report.metrics.compute_metrics`, plus
        ``rms_operator_force`` [N], ``xi_tracking_error_max/rms`` [m] (plant ξ − ξ^p),
        ``orientation_error_max`` [rad], ``modes``), ``plant`` (:func:`plant_effects`),
        ``headline`` (experiment metrics) and ``targets`` ({metric: :func:`target_entry`}).
    """
    sc = built.scenario
    data = getattr(sc, "data", {}) or {}
    experiment = data.get("experiment")
    kind = str(getattr(sc, "kind", data.get("kind", "guidance")))
    analysis = dict(getattr(built, "analysis", {}) or {})
    manifold = built.manifolds[0] if kind == "guidance" and built.manifolds else None
    region = getattr(built, "region", None)
    p = np.asarray(log.p_tcp, dtype=np.float64)

    cached = None
    depth = None
    if region is not None and hasattr(region, "signed_distance"):
        d = region_distances(region, p, log.t)
        cached = _CachedDistance(region.signed_distance, p, d)
        depth = region_depths(region, p, log.t, d)
        # +inf: no patch bounds the point (e.g. the tool escaped beyond every patch's domain);
        # the penetration there is not measured, so the count is reported separately
        unbounded = int(np.count_nonzero(np.isposinf(d)))
    out: dict[str, Any] = {
        "scenario": str(sc.name),
        "title": str(getattr(sc, "title", sc.name)),
        "kind": kind,
        "experiment": experiment,
        "seed": int(getattr(built, "seed", 0)),
        "dt": float(log.dt),
    }
    out.update(_metrics.compute_metrics(log, manifold, signed_distance=cached))
    if cached is not None:
        # the headline penetration is the depth into the region as a set; the per-face depth
        # −min d (the deepest single face) is kept next to it
        out["penetration_face_max"] = out.get("penetration_max")
        out["penetration_max"] = float(np.max(depth)) if depth.size else math.nan
        out["region_unbounded_samples"] = unbounded
        out["region_unbounded_time"] = unbounded * float(log.dt)
    f = np.asarray(log.wrench_true, dtype=np.float64)[:, :3]
    fn = _norm_rows(f)
    out["rms_operator_force"] = float(np.sqrt(np.mean(fn * fn))) if fn.size else math.nan
    out["modes"] = mode_statistics(log)
    out["plant"] = plant_effects(built)
    headline: dict[str, Any] = {}
    targets: dict[str, Any] = {}
    series = None
    if manifold is not None:
        series = manifold_series(log, manifold)
        _guidance_generic(out, built, log, series)
    if experiment == "sec4" and series is not None:
        _sec4(headline, targets, built, log, series, analysis)
    elif experiment == "ex1" and series is not None:
        _ex1(headline, targets, built, log, series, analysis)
    elif experiment == "ex2" and series is not None:
        _ex2(headline, targets, built, log, series, analysis)
    elif experiment == "ex3" and series is not None:
        _ex3(headline, targets, built, log, series, analysis)
    elif experiment == "ex4":
        _ex4(headline, targets, built, log, cached, depth, analysis)
    elif experiment is not None and experiment not in EXPERIMENTS:
        logger.warning("unknown experiment %r: only generic metrics", experiment)
    out["headline"] = headline
    out["targets"] = targets
    return _plain(out)


def _guidance_generic(out: dict[str, Any], built: Any, log: Any, s: ManifoldSeries) -> None:
    xi_ref = _as2d(log.get("xi_ref"))
    if xi_ref is not None and xi_ref.shape[1] == s.xi.shape[1]:
        err = s.xi - xi_ref[s.index]
        e = _norm_rows(err)
        out["xi_tracking_error_max"], out["xi_tracking_error_rms"] = _stats(e)
    if np.any(np.isfinite(s.euler_ref)):
        R = np.asarray(log.R_tcp, dtype=np.float64)[s.index]
        _, ang = relative_euler_series(s.euler_ref, R)
        soft = getattr(getattr(built, "controller", None), "orientation", "hard") == "soft"
        out["orientation_deviation_max"] = _stats(ang)[0]
        if not soft:
            out["orientation_error_max"] = out["orientation_deviation_max"]


def _distance_headline(h: dict, s: ManifoldSeries) -> tuple[float, float]:
    """The headline figure of a guidance run: the plant-truth distance of the TCP from the
    manifold itself (closest point over the bounded manifold, ends and edges included), next
    to the largest transversal |ξ| (which does not see a tool beyond an end). Returns
    ``(distance_max, xi_max)``."""
    d_max, d_rms = _stats(s.distance)
    xi_max = _stats(_norm_rows(s.xi))[0]
    h["distance_max"] = d_max
    h["distance_rms"] = d_rms
    h["xi_max"] = xi_max
    return d_max, xi_max


def _sec4(h: dict, tg: dict, built: Any, log: Any, s: ManifoldSeries, analysis: dict) -> None:
    _distance_headline(h, s)
    v_min = float(analysis.get("moving_speed", DEFAULT_MOVING_SPEED))
    speed = _norm_rows(np.asarray(log.v_tcp, dtype=np.float64)[s.index])
    moving = speed > v_min
    ft = s.force_tangential[moving]
    ft = ft[np.isfinite(ft)]
    peak = float(np.max(ft)) if ft.size else math.nan
    p95 = float(np.percentile(ft, 95.0)) if ft.size else math.nan
    h["moving_speed_threshold"] = v_min
    h["moving_time"] = float(np.count_nonzero(moving)) * float(log.dt)
    h["tangential_force_peak"] = peak
    h["tangential_force_p95"] = p95
    k_n = _normal_stiffness(built.controller)
    fit = linear_fit(s.force[:, 2] / k_n, s.xi[:, 0])
    h["xi1_vs_tau_perp_over_k"] = fit
    tg["sec4_tangential_force_peak"] = target_entry(
        "peak tangential operator force while moving", peak, 20.0,
        paper=20.0, paper_text="< 20 N", unit="N",
    )  # fmt: skip
    tg["sec4_tangential_force_p95"] = target_entry(
        "95th percentile of the tangential operator force while moving", p95, 20.0,
        paper=20.0, paper_text="< 20 N", unit="N",
    )  # fmt: skip


def _ex1(h: dict, tg: dict, built: Any, log: Any, s: ManifoldSeries, analysis: dict) -> None:
    """Example 1: ξ1, ξ3 against τ_⊥/k_⊥, τ_⋔/k_⊥ (the static normal impedance k ξ^p = τ).

    Both directions get slope/correlation targets, failures included; a failed fit says why
    when the data show it (a force range below :data:`MIN_FIT_RANGE`, or a deviation larger
    than the force explains: the motion, not the operator's force, moved the tool).
    """
    k_n = _normal_stiffness(built.controller)
    h["k_normal"] = k_n
    for i, (xname, fname) in enumerate((("xi1", "tau_perp"), ("xi3", "tau_pitchfork"))):
        fit = linear_fit(s.force[:, 1 + i] / k_n, s.xi[:, i])
        h[f"{xname}_vs_{fname}_over_k"] = fit
        rng = fit["x_range"] * k_n if math.isfinite(fit["x_range"]) else 0.0
        dev = _stats(s.xi[:, i])[0]
        expl = _stats(s.force[:, 1 + i] / k_n)[0]
        h[f"{xname}_max"] = dev
        h[f"{fname}_over_k_max"] = expl
        note = ""
        if rng < MIN_FIT_RANGE:
            note = f"the {fname} force spans only {rng:.1f} N (< {MIN_FIT_RANGE:g} N)"
        if dev > 1.5 * expl:
            note += ("; " if note else "") + (
                f"|{xname}| reaches {1e3 * dev:.2f} mm while |{fname}|/k_perp <= "
                f"{1e3 * expl:.2f} mm: the deviation comes from the motion (the dynamic law's "
                "tracking error under joint friction while moving), not from the force"
            )
        tg[f"ex1_{xname}_slope"] = target_entry(
            f"slope of {xname} against {fname}/k_perp (plant truth)", fit["slope"],
            (0.9, 1.1), relation="in", paper_text="ξ follows τ (qualitative, Fig. 9)", note=note,
        )  # fmt: skip
        tg[f"ex1_{xname}_correlation"] = target_entry(
            f"correlation of {xname} with {fname}/k_perp", fit["r"], 0.95,
            relation=">=", paper_text="ξ follows τ (qualitative, Fig. 9)", note=note,
        )  # fmt: skip
    normal_force = _norm_rows(s.force[:, 1:])
    mask = _push_mask(s.t, normal_force, _push_windows(built, analysis))
    xi_norm = _norm_rows(s.xi)
    _distance_headline(h, s)
    h["xi_max_push"] = _stats(xi_norm[mask])[0]
    h["push_duration"] = float(np.count_nonzero(mask)) * float(log.dt)
    h["normal_force_peak"] = _stats(normal_force)[0]
    ref = _as2d(log.get("xi_ref"))
    if ref is not None and ref.shape[1] == 2:
        h["xi_minus_xi_ref_rms"] = _stats(_norm_rows(s.xi - ref[s.index]))[1]


def _ex2(h: dict, tg: dict, built: Any, log: Any, s: ManifoldSeries, analysis: dict) -> None:
    xi_norm = _norm_rows(s.xi)
    normal_force = _norm_rows(s.force[:, 1:])
    mask = _push_mask(s.t, normal_force, _push_windows(built, analysis))
    d_max, xi_max = _distance_headline(h, s)
    xi_push = _stats(xi_norm[mask])[0]
    h["xi_rms"] = _stats(xi_norm)[1]
    h["xi_max_push"] = xi_push
    h["push_duration"] = float(np.count_nonzero(mask)) * float(log.dt)
    h["normal_force_peak_push"] = _stats(normal_force[mask])[0]
    if np.any(np.isfinite(s.euler_ref)):
        _, ang = relative_euler_series(s.euler_ref, np.asarray(log.R_tcp)[s.index])
        h["orientation_error_max"] = _stats(ang)[0]
    beyond = d_max > 1.5 * xi_max
    tg["ex2_distance_max"] = target_entry(
        "max distance of the TCP from the spline itself, ends included (plant truth)", d_max,
        5e-5, paper=4e-4, paper_text="< 0.4 mm (ξ)", unit="mm", scale=1e3,
        note="the tool left the path through an open end (distance > |ξ|)" if beyond else "",
    )  # fmt: skip
    tg["ex2_xi_max"] = target_entry(
        "max |ξ| over the whole run (plant truth)", xi_max, 1e-4,
        paper=4e-4, paper_text="< 0.4 mm", unit="mm", scale=1e3,
    )  # fmt: skip
    tg["ex2_xi_max_push"] = target_entry(
        "max |ξ| during the normal push (plant truth)", xi_push, 1e-4,
        paper=4e-4, paper_text="< 0.4 mm", unit="mm", scale=1e3,
    )  # fmt: skip


def _ex3_reference(built: Any, log: Any, s: ManifoldSeries, analysis: dict):
    """ξ1^p series and how it was obtained."""
    dev = _controller_deviation(built)
    if dev is not None:
        values = deviation_series(dev, s.t)
        if values is not None and values.shape[1] >= 1:
            return values[:, 0], "controller deviation Δσ(t)"
    if "xi_ref_amplitude" in analysis:
        a = float(analysis["xi_ref_amplitude"])
        fr = float(analysis.get("xi_ref_frequency", 0.5))
        ph = float(analysis.get("xi_ref_phase", 0.0))
        return a * np.sin(2.0 * math.pi * fr * s.t + ph), "analysis a sin(2πft)"
    xd = _as2d(log.get("xi_desired"))
    if xd is not None:
        return xd[s.index, 0], "telemetry xi_desired"
    return None, "none"


def _ex3(h: dict, tg: dict, built: Any, log: Any, s: ManifoldSeries, analysis: dict) -> None:
    ref, source = _ex3_reference(built, log, s, analysis)
    h["xi1_reference_source"] = source
    if ref is None:
        rms = mx = math.nan
    else:
        st = _error_stats(s.xi[:, 0] - ref)
        rms, mx = st["rms"], st["max"]
        h["xi1_reference_amplitude"] = float(np.nanmax(np.abs(ref))) if ref.size else math.nan
    h["xi1_error_rms"] = rms
    h["xi1_error_max"] = mx
    h["xi3_max"] = _stats(s.xi[:, 1])[0]
    d = s.distance
    h["distance_nominal_max"] = _stats(d)[0]  # from the circle at rest (it oscillates by Δσ)
    if ref is not None:
        # distance from the displaced circle: |ξ − Δσ| in both transversal directions
        err = np.column_stack([s.xi[:, 0] - ref, s.xi[:, 1]])
        h["distance_max"] = _stats(_norm_rows(err))[0]
        h["distance_rms"] = _stats(_norm_rows(err))[1]
        h["xi_max"] = _stats(_norm_rows(s.xi))[0]
        tg["ex3_distance_max"] = target_entry(
            "max distance from the moving circle, ‖ξ − Δσ(t)‖ (plant truth)",
            h["distance_max"], 4e-4, paper_text="follows without noticeable error", unit="mm",
            scale=1e3,
        )  # fmt: skip
    tg["ex3_xi1_error_rms"] = target_entry(
        "RMS of ξ1 − ξ1^p (plant truth)", rms, 1e-4,
        paper_text="follows without noticeable error", unit="mm", scale=1e3,
    )  # fmt: skip
    tg["ex3_xi1_error_max"] = target_entry(
        "max |ξ1 − ξ1^p| (plant truth)", mx, 4e-4,
        paper_text="follows without noticeable error", unit="mm", scale=1e3,
    )  # fmt: skip


def _ex4(h: dict, tg: dict, built: Any, log: Any, cached: Any, depth: Any, analysis: dict) -> None:
    stats = mode_statistics(log)
    h["time_in_state"] = stats["time_in_mode"]
    h["switches"] = stats["switches"]
    h["state_sequence"] = stats["sequence"]
    t = np.asarray(log.t, dtype=np.float64)
    pen = pen_face = math.nan
    d = None
    if cached is not None:
        d = cached.values
        pen_face = max(0.0, -float(np.min(d))) if d.size else math.nan
        pen = float(np.max(depth)) if d.size else math.nan
        mode = np.asarray(log.mode).astype(int)
        names = stats["names"]
        by_mode, by_mode_face = {}, {}
        for m in np.unique(mode):
            sel = mode == m
            name = names[m] if m < len(names) else f"mode{m}"
            by_mode[name] = float(np.max(depth[sel]))
            by_mode_face[name] = max(0.0, -float(np.min(d[sel])))
        h["penetration_by_state"] = by_mode
        h["penetration_face_by_state"] = by_mode_face
    h["penetration_max"] = pen
    h["penetration_face_max"] = pen_face
    unbounded = float(np.count_nonzero(np.isposinf(d))) * float(log.dt) if d is not None else 0.0
    h["unbounded_time"] = unbounded
    segs = []
    for label, t0, t1 in parse_segments(analysis):
        sel = (t >= t0) & (t <= t1)
        entry: dict[str, Any] = {"label": label, "t0": t0, "t1": t1}
        modes = np.asarray(log.mode).astype(int)[sel]
        if modes.size:
            vals, counts = np.unique(modes, return_counts=True)
            m = int(vals[np.argmax(counts)])
            entry["dominant_state"] = stats["names"][m] if m < len(stats["names"]) else f"mode{m}"
        if d is not None and np.any(sel):
            entry["penetration_max"] = float(np.max(depth[sel]))
            entry["penetration_face_max"] = max(0.0, -float(np.min(d[sel])))
        segs.append(entry)
    h["segments"] = segs
    tg["ex4_penetration_max"] = target_entry(
        "max penetration depth into the forbidden region as a set (plant truth)", pen, 5e-5,
        paper=2e-4, paper_text="< 0.2 mm", unit="mm", scale=1e3,
    )  # fmt: skip
    tg["ex4_unbounded_time"] = target_entry(
        "time outside every patch's domain (escaped: penetration not measurable)", unbounded,
        0.0, paper_text="— (implied 0)", unit="s",
    )  # fmt: skip


# ========================================================================== outputs
def write_outputs(
    built: Any, log: Any, metrics: dict[str, Any], out_dir: str | Path, figures: bool = True
) -> list[Path]:
    """Write ``out_dir/log.npz``, ``out_dir/metrics.json`` and (optionally) the figures.

    ``metrics.json`` is written before the figures (so it survives a plotting error) and again
    afterwards with the list of figure files (``metrics["figures"]``, names relative to
    ``out_dir``).

    Args:
        built: the BuiltScenario of the run.
        log: its SimLog.
        metrics: the dict of :func:`summarize` (plus anything the caller added).
        out_dir: output directory (created).
        figures: also write the PNG/PDF figures (:func:`vfix.report.figures.write_figures`).

    Returns:
        The paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [Path(log.save(out / "log.npz"))]
    mpath = _metrics.write_metrics_json(out / "metrics.json", metrics)
    written.append(mpath)
    if figures:
        from vfix.report.figures import write_figures

        files = write_figures(built, log, out)
        written.extend(files)
        metrics["figures"] = [str(Path(f).relative_to(out)) for f in files]
        _metrics.write_metrics_json(mpath, metrics)
    return written
