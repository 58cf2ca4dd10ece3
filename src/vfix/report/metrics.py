"""Scalar metrics of a simulation run, from plant truth (``SimLog``), as a plain dict.

All metrics are computed from the logged TRUE TCP positions (not from the controller's own
estimates), so they measure what a person watching the robot would see:

* :func:`transversal_deviation`: distance of p_tcp from a guidance manifold via its
  closest-point projection (curve: ‖ξ‖ = ‖[ξ1, ξ3]‖ of (37); surface: |ξ1| of (9), signed
  ξ1 also reported), max and RMS [m];
* :func:`penetration`: for a forbidden region given by a signed distance (> 0 feasible, < 0
  inside the forbidden region), the maximum penetration depth [m] and time spent inside [s];
* :func:`tangential_tracking_error`: ‖η − η^p‖ from the controller telemetry ``eta`` and
  ``eta_ref`` (if logged), max and RMS [m];
* :func:`peak_values`: peak operator force/torque (true), peak command and joint torque.

:func:`compute_metrics` gathers them into one flat dict (JSON-friendly floats);
:func:`write_metrics_json` writes it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError
from vfix.geometry.manifold import manifold_dimension

__all__ = [
    "compute_metrics",
    "json_ready",
    "peak_values",
    "penetration",
    "tangential_tracking_error",
    "transversal_deviation",
    "write_metrics_json",
]


def _window(log: Any, t_start: float, t_end: float | None, stride: int) -> np.ndarray:
    if int(stride) < 1:
        raise ConfigurationError(
            f"stride must be >= 1, got {stride!r}", name="stride", value=stride
        )
    t = np.asarray(log.t)
    mask = t >= t_start
    if t_end is not None:
        mask &= t <= t_end
    idx = np.flatnonzero(mask)[:: int(stride)]
    return idx


def _stats(x: np.ndarray, prefix: str) -> dict[str, float]:
    if x.size == 0:
        return {f"{prefix}_max": math.nan, f"{prefix}_rms": math.nan}
    return {f"{prefix}_max": float(np.max(x)), f"{prefix}_rms": float(np.sqrt(np.mean(x * x)))}


def transversal_deviation(
    log: Any,
    manifold: Any,
    *,
    t_start: float = 0.0,
    t_end: float | None = None,
    stride: int = 1,
    return_series: bool = False,
) -> dict[str, Any]:
    """Distance of the true TCP from a curve or surface, via its closest point.

    The distance is ‖p − σ(θ*)‖ with θ* the closest point over the whole bounded manifold
    (the geometry's projection clamps θ to the domain): beyond an open end of a path or an
    edge of a surface patch it is the distance to the end point / the edge, not the
    transversal ξ (which only measures the distance from the continued manifold).

    Args:
        log: a :class:`vfix.sim.log.SimLog` (uses ``t``, ``p_tcp``).
        manifold: a vfix.geometry Curve (``k = 1``) or Surface (``k = 2``).
        t_start, t_end: time window [s] (inclusive).
        stride: use every ``stride``-th sample.
        return_series: also return ``"t"`` and ``"deviation"`` arrays (not JSON-friendly).

    Returns:
        ``deviation_max``, ``deviation_rms`` [m] (the distance above), and for a surface also
        ``xi_min``, ``xi_max`` (signed ξ1 along e_⊥) [m]; ``infeasible_samples`` counts samples
        whose projection reported ``feasible = False``.
    """
    k = manifold_dimension(manifold)
    idx = _window(log, t_start, t_end, stride)
    p = np.asarray(log.p_tcp)
    dev = np.empty(idx.size)
    signed = np.empty(idx.size)
    infeasible = 0
    theta = None
    for j, i in enumerate(idx):
        proj = manifold.closest_point(p[i], theta)
        theta = proj.theta
        if k == 1:
            dev[j] = float(proj.distance)
            signed[j] = float(proj.xi[0])
        else:
            signed[j] = float(proj.distance)
            dev[j] = float(np.linalg.norm(p[i] - np.asarray(proj.point)))
        if not bool(proj.feasible):
            infeasible += 1
    out: dict[str, Any] = _stats(dev, "deviation")
    if k == 2 and idx.size:
        out["xi_min"] = float(np.min(signed))
        out["xi_max"] = float(np.max(signed))
    out["infeasible_samples"] = int(infeasible)
    if return_series:
        out["t"] = np.asarray(log.t)[idx]
        out["deviation"] = dev
    return out


def penetration(
    log: Any,
    signed_distance: Callable[[np.ndarray], float],
    *,
    t_start: float = 0.0,
    t_end: float | None = None,
    stride: int = 1,
) -> dict[str, float]:
    """Penetration of the true TCP into a forbidden region.

    Args:
        log: a SimLog.
        signed_distance: p (3,) -> d [m], > 0 in the feasible region, < 0 inside the forbidden
            region (e.g. min over the boundary surfaces' signed distances).
        t_start, t_end, stride: sample selection.

    Returns:
        ``penetration_max`` = max(0, −min d) [m], ``min_signed_distance`` [m],
        ``time_in_forbidden`` [s] (samples with d < 0 times dt · stride).
    """
    idx = _window(log, t_start, t_end, stride)
    p = np.asarray(log.p_tcp)
    d = np.array([float(signed_distance(p[i])) for i in idx])
    dt = float(log.dt) * int(stride)
    if d.size == 0:
        return {
            "penetration_max": math.nan,
            "min_signed_distance": math.nan,
            "time_in_forbidden": 0.0,
        }
    dmin = float(np.min(d))
    return {
        "penetration_max": max(0.0, -dmin),
        "min_signed_distance": dmin,
        "time_in_forbidden": float(np.count_nonzero(d < 0.0)) * dt,
    }


def tangential_tracking_error(
    log: Any, *, t_start: float = 0.0, t_end: float | None = None
) -> dict[str, float] | None:
    """‖η − η^p‖ from telemetry ``eta`` and ``eta_ref`` (None if either is missing).

    Rows where either is NaN (e.g. modes without a manifold) are skipped.

    Returns:
        ``eta_error_max``, ``eta_error_rms`` [m], ``eta_error_samples``.
    """
    eta = log.get("eta") if hasattr(log, "get") else None
    ref = log.get("eta_ref") if hasattr(log, "get") else None
    if eta is None or ref is None:
        return None
    eta = np.asarray(eta, dtype=np.float64)
    ref = np.asarray(ref, dtype=np.float64)
    if eta.shape != ref.shape:
        raise ConfigurationError(
            f"telemetry eta {eta.shape} and eta_ref {ref.shape} must have the same shape",
            name="eta_ref",
            value=ref.shape,
        )
    err = (eta - ref).reshape(eta.shape[0], -1)
    norm = np.sqrt(np.sum(err * err, axis=1))
    idx = _window(log, t_start, t_end, 1)
    norm = norm[idx]
    norm = norm[np.isfinite(norm)]
    out = _stats(norm, "eta_error")
    out["eta_error_samples"] = int(norm.size)
    return out


def peak_values(log: Any, *, t_start: float = 0.0, t_end: float | None = None) -> dict[str, float]:
    """Peak operator force/torque (true), measured force, command and joint torque.

    Returns:
        ``peak_operator_force`` [N] (max ‖f‖), ``peak_operator_torque`` [Nm] (max ‖m‖),
        ``peak_measured_force`` [N], ``peak_command`` (max |u_i|, command units),
        ``peak_tau`` [Nm] (max |τ_i|), ``peak_tcp_speed`` [m/s], ``peak_tcp_acceleration``
        [m/s²] (max ‖v_tcp,k+1 − v_tcp,k‖ / T_s of the plant's TCP velocity: a plain finite
        difference, no filter) and, if the log's metadata has the plant's ``tau_max``,
        ``torque_limit_samples`` (samples with some |τ_i| >= τ_max,i: actuator saturation).
    """
    idx = _window(log, t_start, t_end, 1)

    def peak_norm(a: np.ndarray) -> float:
        return float(np.max(np.linalg.norm(a[idx], axis=1))) if idx.size else math.nan

    def peak_abs(a: np.ndarray) -> float:
        return float(np.max(np.abs(a[idx]))) if idx.size else math.nan

    wt = np.asarray(log.wrench_true)
    v = np.asarray(log.v_tcp)[idx]
    acc = np.linalg.norm(np.diff(v, axis=0), axis=1) / float(log.dt) if len(v) > 1 else None
    out: dict[str, float] = {
        "peak_operator_force": peak_norm(wt[:, :3]),
        "peak_operator_torque": peak_norm(wt[:, 3:]),
        "peak_measured_force": peak_norm(np.asarray(log.wrench_meas)[:, :3]),
        "peak_command": peak_abs(np.asarray(log.command)),
        "peak_tau": peak_abs(np.asarray(log.tau)),
        "peak_tcp_speed": peak_norm(np.asarray(log.v_tcp)),
        "peak_tcp_acceleration": float(np.max(acc)) if acc is not None else math.nan,
    }
    tau_max = (getattr(log, "meta", None) or {}).get("plant", {}).get("tau_max")
    if tau_max is not None:
        tau = np.abs(np.asarray(log.tau)[idx])
        at = tau >= np.asarray(tau_max, dtype=np.float64) * (1.0 - 1e-9)
        out["torque_limit_samples"] = int(np.count_nonzero(np.any(at, axis=1)))
    return out


def compute_metrics(
    log: Any,
    manifold: Any = None,
    *,
    signed_distance: Callable[[np.ndarray], float] | None = None,
    t_start: float = 0.0,
    t_end: float | None = None,
    stride: int = 1,
) -> dict[str, Any]:
    """All applicable metrics in one flat dict (floats and ints only).

    Args:
        log: a :class:`vfix.sim.log.SimLog` (a ``log.npz`` on disk: ``vfix.sim.load_log(path)``;
            this package reads logs it is given and imports nothing of the simulator).
        manifold: guidance Curve/Surface for :func:`transversal_deviation` (optional).
        signed_distance: forbidden-region signed distance for :func:`penetration` (optional).
        t_start, t_end, stride: sample selection.

    Raises:
        ConfigurationError: ``log`` is a path (load it first).
    """
    if isinstance(log, str | Path):
        raise ConfigurationError(
            f"compute_metrics needs a loaded log, got the path {str(log)!r}: pass "
            "vfix.sim.load_log(path)",
            name="log",
            value=str(log),
        )
    out: dict[str, Any] = {
        "samples": len(log.t),
        "duration": float(len(log.t) * log.dt),
    }
    out.update(peak_values(log, t_start=t_start, t_end=t_end))
    if manifold is not None:
        out.update(
            transversal_deviation(log, manifold, t_start=t_start, t_end=t_end, stride=stride)
        )
    if signed_distance is not None:
        out.update(penetration(log, signed_distance, t_start=t_start, t_end=t_end, stride=stride))
    tang = tangential_tracking_error(log, t_start=t_start, t_end=t_end)
    if tang is not None:
        out.update(tang)
    modes = np.asarray(log.mode)
    out["mode_switches"] = int(np.count_nonzero(np.diff(modes))) if modes.size > 1 else 0
    return out


def json_ready(obj: Any) -> Any:
    """Plain-Python (JSON) version of numpy values (dicts, lists, arrays, numpy scalars, nested);
    non-finite floats become None (strict JSON), paths str."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, np.generic):
        return json_ready(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None  # strict JSON has no NaN/inf
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_metrics_json(path: str | Path, metrics: dict[str, Any]) -> Path:
    """Write ``metrics`` as indented, key-sorted JSON (NaN/inf become null). Returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(json_ready(metrics), indent=2, sort_keys=True) + "\n")
    return p
