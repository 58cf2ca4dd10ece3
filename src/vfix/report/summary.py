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

The series it is computed from are :mod:`vfix.report.series` (manifold coordinates from plant
truth), the paper's headline metrics and targets :mod:`vfix.report.targets`, the files of a run
:mod:`vfix.report.outputs`; this module re-exports their public names under their old paths.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from vfix.report import metrics as _metrics
from vfix.report.metrics import json_ready
from vfix.report.outputs import write_outputs
from vfix.report.series import (
    ManifoldSeries,
    _as2d,
    _CachedDistance,
    _norm_rows,
    _stats,
    deviation_series,
    linear_fit,
    manifold_series,
    mode_statistics,
    parse_segments,
    region_depths,
    region_distances,
    relative_euler_series,
    sinusoid_tracking_error,
)
from vfix.report.targets import EXPERIMENTS, _ex1, _ex2, _ex3, _ex4, _sec4, target_entry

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
                out[key] = json_ready(getattr(cfg, key))
    for key in ("viscous", "coulomb"):
        value = getattr(plant, key, None)
        if value is not None:
            out[key] = json_ready(np.asarray(value, dtype=np.float64))
    sensor = getattr(plant, "sensor", None)
    if sensor is not None:
        out["sensor"] = {
            "noise_std_force": json_ready(getattr(sensor, "noise_std_force", None)),
            "noise_std_torque": json_ready(getattr(sensor, "noise_std_torque", None)),
            "bias": json_ready(getattr(sensor, "bias", None)),
            "cutoff_hz": json_ready(getattr(sensor, "cutoff_hz", None)),
        }
    return out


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
        ``orientation_error_max`` [rad], ``modes``, with a ``link_push`` operator
        ``link_push_force_max`` {link: peak ‖F‖ [N]}), ``plant`` (:func:`plant_effects`),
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
    # link pushes (scenario operator link_push, upstream of the F/T sensor): peak force per link,
    # from the log's own description of them (meta "link_pushes": body and telemetry key)
    pushed = {}
    for push in log.meta.get("link_pushes", []):
        w = np.asarray(log.telemetry.get(push["key"], ()), dtype=np.float64)
        if len(w):
            pushed[push["body"]] = float(_norm_rows(w[:, :3]).max())
    if pushed:
        out["link_push_force_max"] = pushed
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
    return json_ready(out)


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
