"""Simulated six-axis force/torque sensor at the flange.

The sensor sits between the flange and the tool (handle). It measures the wrench transmitted
from the tool into the flange, with the tool's own gravity and inertia assumed compensated (as a
real installation does with a tool load identification), so the true reading is the operator's
wrench moved to the sensor origin and expressed in sensor axes. With the operator wrench
[f_w; m_w] in world axes about the TCP point p_tcp and the sensor frame (p_s, R_s):

    f_s = R_sᵀ f_w,    m_s = R_sᵀ (m_w + (p_tcp − p_s) × f_w).

Sign: the wrench the operator exerts on the tool, as
:meth:`vfix.robot.Robot.wrench_sensor_to_world_tcp` expects. The measured value adds, in this
order (per sample at the control period dt): a first-order low-pass (cutoff f_c:
y_k = y_{k−1} + α (x_k − y_{k−1}), α = 1 − exp(−2π f_c dt), exact sampling of 1/(1 + s/(2π f_c))
for a step), a constant bias, white Gaussian noise (std per force / torque component), and
faults.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Literal, NamedTuple

import numpy as np

from vfix._validate import as_finite_float, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError

__all__ = [
    "FaultKind",
    "ForceTorqueSensor",
    "SensorFault",
    "sensor_wrench_from_world",
    "world_wrench_from_sensor",
]

FaultKind = Literal["stale", "dropout", "nan"]
_FAULT_KINDS = ("stale", "dropout", "nan")


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (np.cross costs tens of µs on tiny arrays)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def sensor_wrench_from_world(
    wrench_world_tcp: np.ndarray, p_tcp: np.ndarray, p_sensor: np.ndarray, R_sensor: np.ndarray
) -> np.ndarray:
    """Transmitted wrench in sensor axes about the sensor origin, (6,) [N, Nm].

    f_s = R_sᵀ f_w, m_s = R_sᵀ (m_w + (p_tcp − p_s) × f_w).

    Args:
        wrench_world_tcp: [f_w; m_w] (6,), world axes, about the TCP point.
        p_tcp: TCP position (3,) [m], world.
        p_sensor: sensor origin (3,) [m], world.
        R_sensor: sensor orientation (3, 3) (sensor-to-world).
    """
    f = wrench_world_tcp[:3]
    r = p_tcp - p_sensor
    m = wrench_world_tcp[3:] + _cross(r, f)
    out = np.empty(6)
    out[:3] = R_sensor.T @ f
    out[3:] = R_sensor.T @ m
    return out


def world_wrench_from_sensor(
    wrench_sensor: np.ndarray, p_tcp: np.ndarray, p_sensor: np.ndarray, R_sensor: np.ndarray
) -> np.ndarray:
    """Inverse of :func:`sensor_wrench_from_world`: world axes about the TCP, (6,) [N, Nm]."""
    f = R_sensor @ wrench_sensor[:3]
    m = R_sensor @ wrench_sensor[3:] - _cross(p_tcp - p_sensor, f)
    out = np.empty(6)
    out[:3] = f
    out[3:] = m
    return out


class SensorFault(NamedTuple):
    """A fault window of the sensor output.

    Attributes:
        kind: ``"stale"`` (the output freezes at its last value), ``"dropout"`` (zeros) or
            ``"nan"`` (NaN, to test a controller's input checks).
        start: [s].
        stop: [s] (exclusive).
    """

    kind: FaultKind
    start: float
    stop: float


class ForceTorqueSensor:
    """Six-axis F/T sensor model: low-pass, bias, seeded white noise, fault injection.

    Args:
        noise_std_force: std [N] of white noise on each force component (>= 0).
        noise_std_torque: std [Nm] of white noise on each torque component (>= 0).
        bias: constant offset (6,) [N, Nm] in sensor axes (default zeros).
        cutoff_hz: first-order low-pass cutoff [Hz] (None: no filter).
        dt: sample period [s] (the plant sets it to its control period).
        seed: seed of the noise generator.
        faults: fault windows (see :class:`SensorFault`).
        fault_hook: optional callable ``(t, wrench) -> wrench`` applied to every output last
            (custom faults; return the argument unchanged for none).
    """

    def __init__(
        self,
        noise_std_force: float = 0.0,
        noise_std_torque: float = 0.0,
        bias: Any = None,
        cutoff_hz: float | None = None,
        dt: float = 1e-3,
        seed: int | None = None,
        faults: Sequence[SensorFault] = (),
        fault_hook: Callable[[float, np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.noise_std_force = as_nonnegative(noise_std_force, "noise_std_force")
        self.noise_std_torque = as_nonnegative(noise_std_torque, "noise_std_torque")
        self.bias = np.zeros(6) if bias is None else as_vector(bias, "bias", 6)
        self.cutoff_hz = None if cutoff_hz is None else as_positive(cutoff_hz, "cutoff_hz")
        self.seed = seed
        self._faults: list[SensorFault] = []
        for f in faults:
            self.inject_fault(f.kind, f.start, f.stop - f.start)
        if fault_hook is not None and not callable(fault_hook):
            raise ConfigurationError(
                f"fault_hook must be callable or None, got {fault_hook!r}",
                name="fault_hook",
                value=fault_hook,
            )
        self.fault_hook = fault_hook
        self._std = np.array([self.noise_std_force] * 3 + [self.noise_std_torque] * 3)
        self._noisy = bool(self.noise_std_force > 0.0 or self.noise_std_torque > 0.0)
        self.set_dt(dt)
        self.reset()

    @property
    def alpha(self) -> float:
        """Low-pass coefficient α = 1 − exp(−2π f_c dt) (1 without a filter)."""
        return self._alpha

    @property
    def dt(self) -> float:
        """Sample period [s]."""
        return self._dt

    def set_dt(self, dt: float) -> None:
        """Set the sample period [s] (recomputes the low-pass coefficient)."""
        self._dt = as_positive(dt, "dt")
        if self.cutoff_hz is None:
            self._alpha = 1.0
        else:
            self._alpha = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * self._dt)

    @property
    def faults(self) -> tuple[SensorFault, ...]:
        """The configured fault windows."""
        return tuple(self._faults)

    def inject_fault(self, kind: FaultKind, start: float, duration: float) -> None:
        """Add a fault window [start, start + duration) of ``kind`` (see :class:`SensorFault`)."""
        if kind not in _FAULT_KINDS:
            raise ConfigurationError(
                f"fault kind must be one of {list(_FAULT_KINDS)}, got {kind!r}",
                name="kind",
                value=kind,
            )
        t0 = as_finite_float(start, "start")
        d = as_positive(duration, "duration")
        self._faults.append(SensorFault(kind, t0, t0 + d))

    def clear_faults(self) -> None:
        """Remove all fault windows."""
        self._faults.clear()

    def reset(self) -> None:
        """Restart the noise generator and the filter (the next sample initializes it)."""
        self._rng = np.random.default_rng(self.seed)
        self._y: np.ndarray | None = None
        self._last_out = np.zeros(6)
        self._last_t: float | None = None

    def sample(self, t: float, wrench_sensor_true: np.ndarray) -> np.ndarray:
        """One measurement (6,) [N, Nm] in sensor axes at time t [s].

        Calling again with the same t returns the same value (the filter advances once per
        sample).

        Args:
            t: sample time [s].
            wrench_sensor_true: true transmitted wrench (6,) in sensor axes about its origin
                (see :func:`sensor_wrench_from_world`).
        """
        if self._last_t is not None and t == self._last_t:
            return self._last_out.copy()
        if self._y is None:
            self._y = np.array(wrench_sensor_true, dtype=np.float64, copy=True)
        elif self._alpha == 1.0:
            self._y = np.array(wrench_sensor_true, dtype=np.float64, copy=True)
        else:
            self._y = self._y + self._alpha * (wrench_sensor_true - self._y)
        out = self._y + self.bias
        if self._noisy:
            out = out + self._std * self._rng.standard_normal(6)
        for fault in self._faults:
            if fault.start <= t < fault.stop:
                if fault.kind == "stale":
                    out = self._last_out.copy()
                elif fault.kind == "dropout":
                    out = np.zeros(6)
                else:
                    out = np.full(6, np.nan)
                break
        if self.fault_hook is not None:
            out = np.asarray(self.fault_hook(t, out), dtype=np.float64).reshape(6)
        self._last_out = out
        self._last_t = t
        return out.copy()
