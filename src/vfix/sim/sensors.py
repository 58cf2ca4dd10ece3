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

Performance: one :meth:`ForceTorqueSensor.sample` is one compiled call on the sensor's named
state record (filter, bias, noise: :func:`sensor_dtype`) and its fault windows
(:func:`fault_dtype`); the noise is drawn ``NOISE_BLOCK`` samples at a
time (numpy's generator fills a block with the same stream as per-sample draws, so a seed gives
the same sequence as drawing 6 values per sample).
"""

from __future__ import annotations

import enum
import functools
import math
from collections.abc import Callable, Sequence
from typing import Any, Literal, NamedTuple

import numpy as np
from numba import njit

from vfix._jit import compiled_entry
from vfix._validate import as_finite_float, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError
from vfix.geometry.primitives import nb_wrench_sensor_to_world, nb_wrench_world_to_sensor

__all__ = [
    "FaultCode",
    "FaultKind",
    "ForceTorqueSensor",
    "SensorFault",
    "fault_dtype",
    "sensor_dtype",
    "sensor_wrench_from_world",
    "world_wrench_from_sensor",
]

_F64 = np.dtype(np.float64)
FaultKind = Literal["stale", "dropout", "nan"]
_FAULT_KINDS = ("stale", "dropout", "nan")

NOISE_BLOCK = 256
"""Noise samples (rows of 6) drawn per call of the generator (the stream does not depend on it)."""

_F8, _I8 = np.float64, np.int64


class FaultCode(enum.IntEnum):
    """The kernel's code of a :data:`FaultKind` (``FaultCode[kind.upper()]``)."""

    STALE = 0  # the output freezes at its last value
    DROPOUT = 1  # zeros
    NAN = 2  # NaN


_STALE, _DROPOUT = int(FaultCode.STALE), int(FaultCode.DROPOUT)


@functools.cache
def sensor_dtype() -> np.dtype:
    """The sensor's state record (shape (1,) array; the kernel reads it by name).

    Filter, bias, last output and the current block of noise draws; the fault windows are the
    separate array :func:`fault_dtype` (their number changes, this record's layout does not).
    """
    return np.dtype(
        [
            ("alpha", _F8),  # low-pass coefficient α = 1 − exp(−2π f_c dt) (1: no filter)
            ("started", _I8),  # 1 once the filter holds its first sample
            ("k", _I8),  # next row of ``noise`` (NOISE_BLOCK: used up, refill)
            ("noisy", _I8),  # 1: white noise is added
            ("y", _F8, (6,)),  # low-pass output y_k [N, N m], sensor axes
            ("bias", _F8, (6,)),  # constant offset [N, N m], sensor axes
            ("last", _F8, (6,)),  # the last output (what a stale fault repeats) [N, N m]
            ("noise", _F8, (NOISE_BLOCK, 6)),  # noise draws, std · N(0, 1), row by row
        ]
    )


@functools.cache
def fault_dtype() -> np.dtype:
    """One fault window of the sensor output (an array (n_faults,) of these)."""
    return np.dtype(
        [
            ("kind", _I8),  # a FaultCode
            ("start", _F8),  # window start [s]
            ("stop", _F8),  # window end [s] (exclusive)
        ]
    )


@njit(cache=True)
def _sensor_kernel(st, faults, w, t, out):
    """One sensor sample of the true wrench w (6,) at time t [s] into out (6,) (and the
    record's ``last``): low-pass, bias, noise, the first fault window containing t.

    ``st`` is the state record (:func:`sensor_dtype`, shape (1,)), ``faults`` the windows
    (:func:`fault_dtype`, shape (n_faults,)). True when the noise block is used up (the caller
    refills it)."""
    s = st[0]
    alpha = s.alpha
    y = s.y
    if s.started == 0 or alpha == 1.0:
        for i in range(6):
            y[i] = w[i]
        s.started = 1
    else:
        for i in range(6):
            yi = y[i]
            y[i] = yi + alpha * (w[i] - yi)
    for i in range(6):
        out[i] = y[i] + s.bias[i]
    refill = False
    if s.noisy != 0:
        k = s.k
        if k >= NOISE_BLOCK:  # memory safety only: the caller refills when the block is used up
            k = 0
        for i in range(6):
            out[i] = out[i] + s.noise[k, i]
        s.k = k + 1
        refill = k + 1 >= NOISE_BLOCK
    for j in range(faults.shape[0]):
        f = faults[j]
        if f.start <= t < f.stop:
            code = f.kind
            for i in range(6):
                if code == _STALE:
                    out[i] = s.last[i]
                elif code == _DROPOUT:
                    out[i] = 0.0
                else:
                    out[i] = np.nan
            break
    for i in range(6):
        s.last[i] = out[i]
    return refill


_entry: Any = None


def _sensor_entry() -> Any:
    """:func:`_sensor_kernel`'s compiled entry (:func:`vfix._jit.compiled_entry`) for the state
    and fault records, a C-contiguous float64 wrench (6,), a float t and out (6,): the
    dispatcher would type the two records on every sample."""
    global _entry
    if _entry is None:
        st, faults = np.zeros(1, dtype=sensor_dtype()), np.zeros(0, dtype=fault_dtype())
        _entry = compiled_entry(_sensor_kernel, (st, faults, np.zeros(6), 0.0, np.empty(6)))
    return _entry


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
        self._kernel = _sensor_entry()
        self._st = np.zeros(1, dtype=sensor_dtype())
        self._s = self._st.view(np.recarray)[0]
        self._fault_windows = np.zeros(0, dtype=fault_dtype())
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
        self._s.bias[:] = b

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
        self._s.alpha = self._alpha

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
        """Rebuild the fault windows' array for the current fault list (the state record, with
        filter and noise, is kept)."""
        fw = np.zeros(len(self._faults), dtype=fault_dtype())
        for j, f in enumerate(self._faults):
            fw[j] = (FaultCode[f.kind.upper()], f.start, f.stop)
        self._fault_windows = fw

    def reset(self) -> None:
        """Restart the noise generator and the filter (the next sample initializes it)."""
        self._rng = np.random.default_rng(self.seed)
        s = self._s
        s.alpha = self._alpha
        s.started = 0
        s.noisy = 1 if self._noisy else 0
        s.y[:] = 0.0
        s.bias[:] = self._bias
        s.last[:] = 0.0
        self._last_t = math.nan
        if self._noisy:
            self._refill()

    def _refill(self) -> None:
        """Next noise block: std · N(0, 1), NOISE_BLOCK rows of 6, in sample order."""
        z = self._rng.standard_normal((NOISE_BLOCK, 6))
        self._s.noise[:] = self._std * z
        self._s.k = 0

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
            return self._s.last.copy()
        w = wrench_sensor_true
        if (
            w.__class__ is not np.ndarray
            or w.dtype is not _F64
            or w.shape != (6,)
            or not w.flags.c_contiguous
        ):
            w = np.ascontiguousarray(w, dtype=np.float64)
            if w.shape != (6,):
                raise ConfigurationError(
                    f"wrench_sensor_true must have shape (6,), got {w.shape}",
                    name="wrench_sensor_true",
                    value=wrench_sensor_true,
                )
        out = np.empty(6)
        if self._kernel(self._st, self._fault_windows, w, t, out):
            self._refill()
        if self.fault_hook is not None:
            out = np.array(self.fault_hook(t, out), dtype=np.float64).reshape(6)
            self._s.last[:] = out
        self._last_t = t
        return out
