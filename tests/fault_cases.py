"""Fault injection into built-in scenarios run under ``vfix run``'s default supervisor.

Shared by ``test_fault_injection.py`` and the fault table of docs/safety.md: :func:`inject`
runs one (scenario, fault) case through :func:`vfix.sim.run` with the scenario's loop
controller and returns the measured :class:`FaultResult`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vfix.scenarios import load_scenario
from vfix.sim import ConstantWrench, run

__all__ = ["FAULTS", "LAWS", "FaultResult", "inject"]

T_FAULT = 0.3
"""Injection time [s]."""
DURATION = 0.8

LAWS = {
    "dynamic": "table1-static-hard-path-dynamic",
    "kinematic": "table1-static-hard-path-kinematic",
}
FAULTS = ("ft_nan", "ft_stale", "bias_jump_30N", "spike_500N", "encoder_nan", "push_300N")


@dataclass
class FaultResult:
    """Measured outcome: the first fallback sample, samples from the injection to the
    fallback, the latched fault names, peak TCP speed after the injection [m/s], TCP travel
    after the injection [m], command finite and inside the limits, the supervisor's events."""

    law: str
    fault: str
    k_fault: int
    k_fallback: int | None
    samples_to_fallback: int | None
    faults: tuple[str, ...]
    peak_speed: float
    travel: float
    command_ok: bool
    events: list[dict[str, Any]]


class _EncoderNaN:
    """A plant whose joint encoders read NaN at the sample at ``t0`` (one sample)."""

    def __init__(self, plant: Any, t0: float) -> None:
        self._plant, self._t0 = plant, t0
        self._measure = plant.measure

    def __call__(self) -> Any:
        m = self._measure()
        if abs(m.t - self._t0) < 0.5 * self._plant.dt:
            return m._replace(q=np.full(6, np.nan))
        return m


def inject(law: str, fault: str) -> FaultResult:
    """Run the scenario of ``law`` with ``fault`` injected at :data:`T_FAULT`."""
    from vfix.fixtures.supervisor import decode_faults

    built = load_scenario(LAWS[law]).build()
    plant = built.plant
    sensor = plant.sensor
    operator = built.operator
    if fault == "ft_nan":
        sensor.inject_fault("nan", T_FAULT, 0.2)
    elif fault == "ft_stale":
        sensor.inject_fault("stale", T_FAULT, 0.3)
    elif fault == "bias_jump_30N":
        sensor.fault_hook = lambda t, w: w + (np.array([30.0, 0, 0, 0, 0, 0]) * (t >= T_FAULT))
    elif fault == "spike_500N":
        sensor.fault_hook = lambda t, w: (
            w + (np.array([0, 0, 500.0, 0, 0, 0]) * (abs(t - T_FAULT) < 0.5e-3))
        )
    elif fault == "encoder_nan":
        plant.measure = _EncoderNaN(plant, T_FAULT)
    elif fault == "push_300N":
        # the sensor fails, then the operator leans on the braked arm with 300 N
        from vfix.sim import CompositeOperator

        sensor.inject_fault("nan", T_FAULT, 0.5)
        push = ConstantWrench([0.0, 300.0, 0.0, 0.0, 0.0, 0.0], start=T_FAULT + 0.02, stop=0.7)
        operator = push if operator is None else CompositeOperator([operator, push])
    else:  # pragma: no cover
        raise ValueError(fault)
    ctrl = built.loop_controller
    log = run(plant, ctrl, operator, DURATION, robot=built.robot)
    code = np.asarray(log.get("supervisor")).astype(np.int64)
    k_fault = round(T_FAULT / log.dt)
    idx = np.flatnonzero(code[k_fault:] != 0)
    k_fb = int(k_fault + idx[0]) if idx.size else None
    lim = np.asarray(plant.tau_max if plant.command_mode == "torque" else plant.dq_max)
    cmd = np.asarray(log.command)
    command_ok = bool(np.all(np.isfinite(cmd)) and np.all(np.abs(cmd) <= lim * (1 + 1e-9)))
    v = np.linalg.norm(log.v_tcp[k_fault:], axis=1)
    p = log.p_tcp[k_fault:]
    return FaultResult(
        law=law,
        fault=fault,
        k_fault=k_fault,
        k_fallback=k_fb,
        samples_to_fallback=None if k_fb is None else k_fb - k_fault,
        faults=decode_faults(int(np.bitwise_or.reduce(code))) if code.size else (),
        peak_speed=float(v.max()) if v.size else math.nan,
        travel=float(np.linalg.norm(p - p[0], axis=1).max()) if len(p) else math.nan,
        command_ok=command_ok,
        events=list(getattr(ctrl, "events", [])),
    )
