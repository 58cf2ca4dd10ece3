"""The paper targets: the headline metrics of the paper's five experiments, ours next to theirs.

For the paper's five experiments (``experiment = "sec4" | "ex1" | ... | "ex4"`` in the scenario
file, SPEC §7) :func:`vfix.report.summary.summarize` adds the headline metrics and a
``"targets"`` dict ``{metric: {"ours", "paper", "target", "met", ...}}``
(:func:`target_entry`), computed here from the series of :mod:`vfix.report.series`.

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
from collections.abc import Sequence
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError
from vfix.report.series import (
    ManifoldSeries,
    _as2d,
    _error_stats,
    _norm_rows,
    _push_mask,
    _push_windows,
    _stats,
    deviation_series,
    linear_fit,
    mode_statistics,
    parse_segments,
    relative_euler_series,
)

__all__ = [
    "DEFAULT_MOVING_SPEED",
    "EXPERIMENTS",
    "MIN_FIT_RANGE",
    "target_entry",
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
