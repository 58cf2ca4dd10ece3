"""Is a completed run a success? Checks of the plant log that make a diverged or faulted run fail.

:func:`assess_run` reads the plant's own log (``q``, ``dq``, ``v_tcp``, ``command``, ``tau``,
the supervisor telemetry) and returns one :class:`RunFailure` per violated check:

=================  ==========================================================================
``nonfinite``      a NaN/inf in the plant state, TCP truth, command or applied torque
``velocity_limit`` some |q̇_i| > q̇_max,i (the plant's count ``velocity_limit_violations``)
``torque_limit``   torque mode: the command asked for more than τ_max,i (the plant clipped it)
                   in any sample (``HealthLimits.saturated_time``, default 0 s); velocity
                   mode: the servo torque sat at τ_max,i for longer than
                   ``HealthLimits.servo_saturated_time`` [s] in all
``tcp_speed``      the true TCP speed ‖v_tcp‖ exceeded ``HealthLimits.tcp_speed`` [m/s]
``supervisor``     the safety supervisor latched its fallback (telemetry ``supervisor`` ≠ 0)
=================  ==========================================================================

``vfix run`` records the result in ``metrics.json`` (``"status": "failed"``, ``"reason"``,
``"failures"``) and exits non-zero (docs/safety.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError

__all__ = ["HealthLimits", "RunFailure", "assess_built_run", "assess_run"]


@dataclass(frozen=True)
class HealthLimits:
    """Thresholds of :func:`assess_run`.

    Attributes:
        tcp_speed: largest acceptable true TCP speed [m/s] (hand guiding: a person's hand
            rarely exceeds 1 m/s; a fixture that moves the tool faster has run away).
        saturated_time: torque mode: total time [s] a dynamic law's command may exceed the
            torque limits (>= 0). Default 0: a law whose command the drives clip is no longer
            the designed closed loop (the exact linearization (17)/(39) assumes τ_d is
            applied; a clipped τ_d leaves a model error the position loop was not designed
            for, and the supervisor's ``command_limit`` check falls back at once anyway).
        servo_saturated_time: velocity mode: total time [s] the plant's velocity servo may
            sit at its torque limits (>= 0). The servo is the plant's own inner PI loop
            with conditional integration, not the law: at a step of q̇_ref (a mode switch,
            the pull-in's start) it saturates for a few samples by design and recovers; a
            diverging loop saturates for good (reported in ``torque_limit_samples`` of
            metrics.json either way).
    """

    tcp_speed: float = 1.5
    saturated_time: float = 0.0
    servo_saturated_time: float = 0.02


@dataclass(frozen=True)
class RunFailure:
    """One violated check: ``check`` (name, table in the module docstring), ``message``
    (value, limit, where) and ``time`` [s] of the first violating sample (NaN if unknown)."""

    check: str
    message: str
    time: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        return {
            "check": self.check,
            "message": self.message,
            "time": self.time if math.isfinite(self.time) else None,
        }


def _first_time(t: np.ndarray, mask: np.ndarray) -> float:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size and t.size > idx[0] else math.nan


def _joint_limits(value: Any, name: str, nj: int) -> np.ndarray:
    """Per-joint limits as (nj,) (a scalar is broadcast); ConfigurationError on a size mismatch."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return np.full(nj, float(arr))
    arr = arr.reshape(-1)
    if arr.shape != (nj,):
        raise ConfigurationError(
            f"{name} must have one entry per joint of the log ({nj}), got {arr.size}",
            name=name,
            value=arr.tolist(),
        )
    return arr


def assess_run(
    log: Any,
    *,
    tau_max: Any,
    dq_max: Any,
    command_mode: str,
    limits: HealthLimits | None = None,
    fault_names: Any = None,
) -> list[RunFailure]:
    """The failed checks of a completed run (empty list: the run is healthy).

    Args:
        log: the :class:`~vfix.sim.log.SimLog` of the run.
        tau_max: (n,) joint torque limits [N m] of the plant (n: the log's joint count).
        dq_max: (n,) joint velocity limits [rad/s] of the plant.
        command_mode: ``"torque"`` or ``"velocity"``.
        limits: :class:`HealthLimits` (default: defaults).
        fault_names: optional callable ``code -> tuple of names`` decoding the supervisor's
            fault bits (:func:`vfix.fixtures.supervisor.decode_faults`).

    Returns:
        One :class:`RunFailure` per violated check, in the order of the module table.
    """
    lim = HealthLimits() if limits is None else limits
    out: list[RunFailure] = []
    t = np.asarray(log.t, dtype=np.float64)
    n = t.shape[0]
    if n == 0:
        return out
    # non-finite values
    bad = np.zeros(n, dtype=bool)
    names = []
    for key in ("q", "dq", "p_tcp", "v_tcp", "command", "tau"):
        a = np.asarray(log.get(key), dtype=np.float64).reshape(n, -1)
        rows = ~np.all(np.isfinite(a), axis=1)
        if rows.any():
            names.append(key)
            bad |= rows
    if bad.any():
        out.append(
            RunFailure(
                "nonfinite",
                f"non-finite values in {', '.join(names)} from t={_first_time(t, bad):.4f} s",
                _first_time(t, bad),
            )
        )
    # joint velocity limits
    nj = np.asarray(log.q).shape[1]
    dq_lim = _joint_limits(dq_max, "dq_max", nj)
    dq = np.abs(np.asarray(log.dq, dtype=np.float64))
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = dq / np.where(np.isfinite(dq_lim) & (dq_lim > 0), dq_lim, np.inf)
    over = np.any(ratio > 1.0, axis=1)
    violations = int(log.meta.get("velocity_limit_violations", 0)) if log.meta else 0
    if over.any() or violations:
        k = int(np.nanargmax(np.nanmax(ratio, axis=1))) if np.isfinite(ratio).any() else 0
        j = int(np.nanargmax(ratio[k])) if np.isfinite(ratio[k]).any() else 0
        out.append(
            RunFailure(
                "velocity_limit",
                f"joint velocity beyond its limit in {max(int(over.sum()), violations)} samples "
                f"(peak |dq[{j}]| = {dq[k, j]:.4g} rad/s, limit {dq_lim[j]:.4g} rad/s, "
                f"at t={t[k]:.4f} s)",
                _first_time(t, over),
            )
        )
    # torque limits
    tau_lim = _joint_limits(tau_max, "tau_max", nj)
    ask = np.asarray(log.command if command_mode == "torque" else log.tau, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        tr = np.abs(ask) / np.where(np.isfinite(tau_lim) & (tau_lim > 0), tau_lim, np.inf)
    # velocity mode: the servo's torque is clipped to τ_max, so "at the limit" is the test
    sat = np.any(tr > (1.0 if command_mode == "torque" else 1.0 - 1e-9), axis=1)
    nsat = int(sat.sum())
    dt = float(log.dt) if n > 1 or log.meta else math.nan
    allowed = lim.saturated_time if command_mode == "torque" else lim.servo_saturated_time
    if nsat * dt > allowed + 1e-12:
        k = int(np.nanargmax(np.nanmax(np.where(np.isfinite(tr), tr, 0.0), axis=1)))
        j = int(np.nanargmax(np.where(np.isfinite(tr[k]), tr[k], 0.0)))
        what = "commanded torque" if command_mode == "torque" else "servo torque"
        out.append(
            RunFailure(
                "torque_limit",
                f"{what} at or beyond the joint torque limit in {nsat} samples ("
                f"{nsat * dt:.4g} s, allowed {allowed:g} s; peak |tau[{j}]| = "
                f"{abs(ask[k, j]):.4g} N m, limit {tau_lim[j]:.4g} N m, at t={t[k]:.4f} s)",
                _first_time(t, sat),
            )
        )
    # TCP speed
    v = np.linalg.norm(np.asarray(log.v_tcp, dtype=np.float64), axis=1)
    fast = ~(v <= lim.tcp_speed)
    if fast.any():
        vmax = float(np.nanmax(v)) if np.isfinite(v).any() else math.inf
        out.append(
            RunFailure(
                "tcp_speed",
                f"TCP speed {vmax:.4g} m/s beyond {lim.tcp_speed:g} m/s (first at "
                f"t={_first_time(t, fast):.4f} s)",
                _first_time(t, fast),
            )
        )
    # supervisor latch
    code = log.get("supervisor")
    if code is not None:
        code = np.asarray(code).astype(np.int64).reshape(n)
        latched = code != 0
        if latched.any():
            allbits = int(np.bitwise_or.reduce(code))
            label = ", ".join(fault_names(allbits)) if fault_names is not None else str(allbits)
            out.append(
                RunFailure(
                    "supervisor",
                    f"the safety supervisor fell back ({label}) at t="
                    f"{_first_time(t, latched):.4f} s for {int(latched.sum())} samples",
                    _first_time(t, latched),
                )
            )
    return out


def assess_built_run(built: Any, log: Any) -> list[RunFailure]:
    """:func:`assess_run` of a finished run of a built scenario (``vfix.scenarios``'
    ``BuiltScenario``), against its plant's torque and velocity limits, its
    ``health_limits`` if set, and the supervisor's fault names. ``vfix run`` and every
    campaign trial judge a run with this one call, so both call the same runs failed."""
    from vfix.fixtures.supervisor import decode_faults

    return assess_run(
        log,
        tau_max=built.plant.tau_max,
        dq_max=built.plant.dq_max,
        command_mode=built.plant.command_mode,
        limits=getattr(built, "health_limits", None),
        fault_names=decode_faults,
    )
