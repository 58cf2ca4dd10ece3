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

Performance: one :meth:`ForceTorqueSensor.sample` is one compiled call on a packed state
buffer (filter, bias, noise, fault windows); the noise is drawn ``NOISE_BLOCK`` samples at a
time (numpy's generator fills a block with the same stream as per-sample draws, so a seed gives
the same sequence as drawing 6 values per sample).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Literal, NamedTuple

import numpy as np
from numba import njit

from vfix._validate import as_finite_float, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError
from vfix.geometry.primitives import nb_wrench_sensor_to_world, nb_wrench_world_to_sensor

__all__ = [
    "FaultKind",
    "ForceTorqueSensor",
    "SensorFault",
    "sensor_wrench_from_world",
    "world_wrench_from_sensor",
]

_F64 = np.dtype(np.float64)
FaultKind = Literal["stale", "dropout", "nan"]
_FAULT_KINDS = ("stale", "dropout", "nan")

NOISE_BLOCK = 256
"""Noise samples (rows of 6) drawn per call of the generator (the stream does not depend on it)."""

# state buffer: α, filter started, next noise row, noisy, number of faults, then y (6),
# bias (6), last output (6), faults (n × [kind code, start, stop]), noise block (B × 6,
# already multiplied by the per-component std)
_S_ALPHA, _S_STARTED, _S_K, _S_NOISY, _S_NF = 0, 1, 2, 3, 4
_S_Y, _S_BIAS, _S_LAST, _S_FAULTS = 8, 14, 20, 26


@njit(cache=True)
def _sensor_kernel(st, w, t, out):
    """One sensor sample into out (6,) (and st's last output); True when the noise block is
    used up (the caller refills it)."""
    alpha = st[_S_ALPHA]
    if st[_S_STARTED] == 0.0 or alpha == 1.0:
        for i in range(6):
            st[_S_Y + i] = w[i]
        st[_S_STARTED] = 1.0
    else:
        for i in range(6):
            y = st[_S_Y + i]
            st[_S_Y + i] = y + alpha * (w[i] - y)
    for i in range(6):
        out[i] = st[_S_Y + i] + st[_S_BIAS + i]
    nf = int(st[_S_NF])
    refill = False
    if st[_S_NOISY] != 0.0:
        k = int(st[_S_K])
        if k >= NOISE_BLOCK:  # memory safety only: the caller refills when the block is used up
            k = 0
        o = _S_FAULTS + 3 * nf + 6 * k
        for i in range(6):
            out[i] = out[i] + st[o + i]
        st[_S_K] = k + 1
        refill = k + 1 >= NOISE_BLOCK
    for j in range(nf):
        f = _S_FAULTS + 3 * j
        if st[f + 1] <= t < st[f + 2]:
            code = st[f]
            for i in range(6):
                if code == 0.0:  # stale
                    out[i] = st[_S_LAST + i]
                elif code == 1.0:  # dropout
                    out[i] = 0.0
                else:
                    out[i] = np.nan
            break
    for i in range(6):
        st[_S_LAST + i] = out[i]
    return refill


def _wrench_args(w: Any, p_tcp: Any, p_sensor: Any, R_sensor: Any) -> tuple[np.ndarray, ...]:
    return (
        np.ascontiguousarray(w, dtype=np.float64).reshape(6),
        np.ascontiguousarray(p_tcp, dtype=np.float64).reshape(3),
        np.ascontiguousarray(p_sensor, dtype=np.float64).reshape(3),
        np.ascontiguousarray(R_sensor, dtype=np.float64).reshape(3, 3),
    )


def sensor_wrench_from_world(
    wrench_world_tcp: np.ndarray, p_tcp: np.ndarray, p_sensor: np.ndarray, R_sensor: np.ndarray
) -> np.ndarray:
    """Transmitted wrench in sensor axes about the sensor origin, (6,) [N, Nm].

    f_s = R_sᵀ f_w, m_s = R_sᵀ (m_w + (p_tcp − p_s) × f_w)
    (:func:`vfix.geometry.primitives.nb_wrench_world_to_sensor`).

    Args:
        wrench_world_tcp: [f_w; m_w] (6,), world axes, about the TCP point.
        p_tcp: TCP position (3,) [m], world.
        p_sensor: sensor origin (3,) [m], world.
        R_sensor: sensor orientation (3, 3) (sensor-to-world).
    """
    w, p, p_s, R_s = _wrench_args(wrench_world_tcp, p_tcp, p_sensor, R_sensor)
    out = np.empty(6)
    nb_wrench_world_to_sensor(R_s, p_s, p, w, out)
    return out


def world_wrench_from_sensor(
    wrench_sensor: np.ndarray, p_tcp: np.ndarray, p_sensor: np.ndarray, R_sensor: np.ndarray
) -> np.ndarray:
    """Inverse of :func:`sensor_wrench_from_world`: world axes about the TCP, (6,) [N, Nm]
    (:func:`vfix.geometry.primitives.nb_wrench_sensor_to_world`)."""
    w, p, p_s, R_s = _wrench_args(wrench_sensor, p_tcp, p_sensor, R_sensor)
    out = np.empty(6)
    nb_wrench_sensor_to_world(R_s, p_s, p, w, out)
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
        self.cutoff_hz = None if cutoff_hz is None else as_positive(cutoff_hz, "cutoff_hz")
        self.seed = seed
        if fault_hook is not None and not callable(fault_hook):
            raise ConfigurationError(
                f"fault_hook must be callable or None, got {fault_hook!r}",
                name="fault_hook",
                value=fault_hook,
            )
        self.fault_hook = fault_hook
        self._std = np.array([self.noise_std_force] * 3 + [self.noise_std_torque] * 3)
        self._noisy = bool(self.noise_std_force > 0.0 or self.noise_std_torque > 0.0)
        self._faults: list[SensorFault] = []
        self._st = np.zeros(_S_FAULTS)
        self.bias = np.zeros(6) if bias is None else bias
        for f in faults:
            self.inject_fault(f.kind, f.start, f.stop - f.start)
        self.set_dt(dt)
        self.reset()

    @property
    def bias(self) -> np.ndarray:
        """Constant offset (6,) [N, Nm] in sensor axes (read-only array; assign to change it)."""
        return self._bias

    @bias.setter
    def bias(self, value: Any) -> None:
        b = as_vector(value, "bias", 6).copy()
        b.setflags(write=False)
        self._bias = b
        self._st[_S_BIAS : _S_BIAS + 6] = b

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
        self._st[_S_ALPHA] = self._alpha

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
        self._repack()

    def clear_faults(self) -> None:
        """Remove all fault windows."""
        self._faults.clear()
        self._repack()

    def _repack(self) -> None:
        """Rebuild the state buffer for the current fault list (keeps filter and noise state)."""
        old = self._st
        nf = len(self._faults)
        n_noise = 6 * NOISE_BLOCK if self._noisy else 0
        st = np.zeros(_S_FAULTS + 3 * nf + n_noise)
        st[:_S_FAULTS] = old[:_S_FAULTS]
        st[_S_NF] = nf
        for j, f in enumerate(self._faults):
            st[_S_FAULTS + 3 * j : _S_FAULTS + 3 * j + 3] = (
                _FAULT_KINDS.index(f.kind), f.start, f.stop
            )  # fmt: skip
        o_old = _S_FAULTS + 3 * int(old[_S_NF])
        if n_noise and old.size == o_old + n_noise:
            st[_S_FAULTS + 3 * nf :] = old[o_old:]
        self._st = st

    def reset(self) -> None:
        """Restart the noise generator and the filter (the next sample initializes it)."""
        self._rng = np.random.default_rng(self.seed)
        self._repack()
        st = self._st
        st[_S_ALPHA] = self._alpha
        st[_S_STARTED] = 0.0
        st[_S_NOISY] = 1.0 if self._noisy else 0.0
        st[_S_Y : _S_Y + 6] = 0.0
        st[_S_BIAS : _S_BIAS + 6] = self._bias
        st[_S_LAST : _S_LAST + 6] = 0.0
        self._last_t = math.nan
        if self._noisy:
            self._refill()

    def _refill(self) -> None:
        """Next noise block: std · N(0, 1), NOISE_BLOCK rows of 6, in sample order."""
        st = self._st
        o = _S_FAULTS + 3 * int(st[_S_NF])
        z = self._rng.standard_normal((NOISE_BLOCK, 6))
        st[o:] = (self._std * z).ravel()
        st[_S_K] = 0.0

    def sample(self, t: float, wrench_sensor_true: np.ndarray) -> np.ndarray:
        """One measurement (6,) [N, Nm] in sensor axes at time t [s].

        Calling again with the same t returns the same value (the filter advances once per
        sample).

        Args:
            t: sample time [s].
            wrench_sensor_true: true transmitted wrench (6,) in sensor axes about its origin
                (see :func:`sensor_wrench_from_world`).
        """
        if t == self._last_t:
            return self._st[_S_LAST : _S_LAST + 6].copy()
        w = wrench_sensor_true
        if w.__class__ is not np.ndarray or w.dtype is not _F64 or w.shape != (6,):
            w = np.ascontiguousarray(w, dtype=np.float64)
            if w.shape != (6,):
                raise ConfigurationError(
                    f"wrench_sensor_true must have shape (6,), got {w.shape}",
                    name="wrench_sensor_true",
                    value=wrench_sensor_true,
                )
        out = np.empty(6)
        if _sensor_kernel(self._st, w, t, out):
            self._refill()
        if self.fault_hook is not None:
            out = np.array(self.fault_hook(t, out), dtype=np.float64).reshape(6)
            self._st[_S_LAST : _S_LAST + 6] = out
        self._last_t = t
        return out
