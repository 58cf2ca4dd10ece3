"""Fault injection into built-in scenarios run under ``vfix run``'s default supervisor.

Shared by ``test_fault_injection.py`` and the fault table of docs/safety.md: :func:`inject`
runs one (law, fault) case through :func:`vfix.sim.run` with the scenario's loop controller
and returns the measured :class:`FaultResult`. Each case runs only as long as its property
needs (:data:`DURATION`): the sensor and encoder faults are decided within a few samples, the
model-residual faults within the observer's filter time, the push in the fallback over 0.4 s.

Print the table (docs/safety.md)::

    PYTHONPATH=src python tests/fault_cases.py
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vfix.scenarios import load_scenario
from vfix.sim import ConstantWrench, run

__all__ = ["DURATION", "FAULTS", "KINDS", "LAWS", "FaultResult", "inject"]

T_FAULT = 0.3
"""Injection time [s]."""

LAWS = {
    "dynamic": "table1-static-hard-path-dynamic",
    "kinematic": "table1-static-hard-path-kinematic",
}
"""One scenario per law family: a hard path under the dynamic PFC (torque mode) and the
kinematic PFC (velocity mode)."""

KINDS = {
    ("dynamic", "surface"): "table1-static-hard-surface-dynamic",
    ("kinematic", "surface"): "table1-static-hard-surface-kinematic",
    ("kinematic", "region"): "paper-ex4",
}
"""Further fixture kinds (surface, forbidden region) for the model-residual faults."""

FAULTS = (
    "ft_nan",
    "ft_stale",
    "bias_jump_30N",
    "spike_500N",
    "encoder_nan",
    "push_300N",
    "payload_2x",
    "bias_drift",
)

DURATION = {
    "ft_nan": 0.35,
    "ft_stale": 0.4,
    "bias_jump_30N": 0.9,  # the latch must not release (0.5 s dwell) with the bias present
    "spike_500N": 0.35,
    "encoder_nan": 0.35,
    "push_300N": 0.7,
    "payload_2x": 0.6,
    "bias_drift": 1.3,
}
"""Simulated time [s] per fault (the injection is at :data:`T_FAULT`)."""

PAYLOAD = 3.5
"""Payload [kg] known to model and plant at the start; ``payload_2x`` doubles the plant's."""
DRIFT_RATE = 50.0
"""Bias drift [N/s] of ``bias_drift`` (0.05 N per sample: far below ``sensor_jump``)."""


@dataclass
class FaultResult:
    """Measured outcome of one case.

    Attributes:
        law, fault, scenario: the case.
        k_fault: sample of the injection.
        k_detect: first sample at or after it with a supervisor condition (telemetry
            ``supervisor_conditions``), or None.
        k_fallback: first sample at or after it in the fallback (telemetry ``supervisor``).
        samples_to_fallback: k_fallback − k_fault (None: no fallback).
        faults: names of every latched fault bit of the run.
        peak_speed: peak true TCP speed after the injection [m/s].
        travel: largest TCP distance from its position at the injection [m].
        command_ok: every command finite and inside the plant's limits.
        released: the latch was released during the run.
        events: the supervisor's events.
    """

    law: str
    fault: str
    scenario: str
    k_fault: int
    k_detect: int | None
    k_fallback: int | None
    samples_to_fallback: int | None
    faults: tuple[str, ...]
    peak_speed: float
    travel: float
    command_ok: bool
    released: bool
    events: list[dict[str, Any]]


class _AtSample:
    """Wrap ``plant.measure`` to call ``action(measurement)`` from the sample at ``t0`` on."""

    def __init__(self, plant: Any, t0: float, action: Any, once: bool = False) -> None:
        self._plant, self._t0, self._action, self._once = plant, t0, action, once
        self._measure = plant.measure
        self._done = False

    def __call__(self) -> Any:
        m = self._measure()
        due = m.t >= self._t0 - 0.5 * self._plant.dt
        if due and not (self._once and self._done):
            self._done = True
            return self._action(m)
        return m


def _payload_body(plant: Any) -> int:
    import mujoco

    return int(mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_BODY, "vfix_payload"))


def _built(scenario: str, fault: str) -> Any:
    sc = load_scenario(scenario)
    if fault == "payload_2x":
        sc.data.setdefault("robot", {})["model_payload_mass"] = PAYLOAD
        sc.data.setdefault("plant", {})["payload_mass"] = PAYLOAD
    return sc.build()


def inject(law: str, fault: str, scenario: str | None = None) -> FaultResult:
    """Run the scenario of ``law`` (or ``scenario``) with ``fault`` injected at
    :data:`T_FAULT` for :data:`DURATION` ``[fault]`` seconds."""
    from vfix.fixtures.supervisor import decode_faults

    name = scenario or LAWS[law]
    built = _built(name, fault)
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
        plant.measure = _AtSample(
            plant, T_FAULT, lambda m: m._replace(q=np.full(6, np.nan)), once=True
        )
    elif fault == "push_300N":
        # the sensor fails, then the operator leans on the braked arm with 300 N
        from vfix.sim import CompositeOperator

        sensor.inject_fault("nan", T_FAULT, 0.5)
        push = ConstantWrench([0.0, 300.0, 0.0, 0.0, 0.0, 0.0], start=T_FAULT + 0.02, stop=0.7)
        operator = push if operator is None else CompositeOperator([operator, push])
    elif fault == "payload_2x":
        body = _payload_body(plant)

        def heavier(m: Any) -> Any:
            plant.model.body_mass[body] = 2.0 * PAYLOAD
            plant.model.body_inertia[body] *= 2.0
            return m

        plant.measure = _AtSample(plant, T_FAULT, heavier, once=True)
    elif fault == "bias_drift":
        e = np.array([1.0, 0, 0, 0, 0, 0])
        sensor.fault_hook = lambda t, w: w + e * DRIFT_RATE * max(t - T_FAULT, 0.0)
    else:  # pragma: no cover
        raise ValueError(fault)
    ctrl = built.loop_controller
    log = run(plant, ctrl, operator, DURATION[fault], robot=built.robot)
    code = np.asarray(log.get("supervisor")).astype(np.int64)
    cond = np.asarray(log.get("supervisor_conditions")).astype(np.int64)
    k_fault = round(T_FAULT / log.dt)
    idx = np.flatnonzero(code[k_fault:] != 0)
    k_fb = int(k_fault + idx[0]) if idx.size else None
    idx = np.flatnonzero(cond[k_fault:] != 0)
    k_det = int(k_fault + idx[0]) if idx.size else None
    lim = np.asarray(plant.tau_max if plant.command_mode == "torque" else plant.dq_max)
    cmd = np.asarray(log.command)
    command_ok = bool(np.all(np.isfinite(cmd)) and np.all(np.abs(cmd) <= lim * (1 + 1e-9)))
    v = np.linalg.norm(log.v_tcp[k_fault:], axis=1)
    p = log.p_tcp[k_fault:]
    events = list(getattr(ctrl, "events", []))
    return FaultResult(
        law=law,
        fault=fault,
        scenario=name,
        k_fault=k_fault,
        k_detect=k_det,
        k_fallback=k_fb,
        samples_to_fallback=None if k_fb is None else k_fb - k_fault,
        faults=decode_faults(int(np.bitwise_or.reduce(code))) if code.size else (),
        peak_speed=float(v.max()) if v.size else math.nan,
        travel=float(np.linalg.norm(p - p[0], axis=1).max()) if len(p) else math.nan,
        command_ok=command_ok,
        released=any(e["event"] == "release" for e in events),
        events=events,
    )


def main() -> None:
    """Print the fault table of docs/safety.md (markdown)."""
    print(
        "| law | scenario | fault | samples to fallback | detected as | peak TCP speed [m/s] "
        "| travel [mm] | command ok |"
    )
    print("|---|---|---|---|---|---|---|---|")
    cases = [(law, f, None) for law in LAWS for f in FAULTS]
    cases += [(law, f, sc) for (law, _kind), sc in KINDS.items() for f in RESIDUAL_FAULTS]
    for law, fault, sc in cases:
        r = inject(law, fault, sc)
        print(
            f"| {law} | {r.scenario} | {fault} | {r.samples_to_fallback} | "
            f"{', '.join(r.faults)} | {r.peak_speed:.3f} | {1e3 * r.travel:.1f} | "
            f"{r.command_ok} |",
            flush=True,
        )


RESIDUAL_FAULTS = ("payload_2x", "bias_drift")
"""The faults only the model residual detects."""


if __name__ == "__main__":
    main()
