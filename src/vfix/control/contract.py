"""The controller contract: what :mod:`vfix.sim` (and every wrapper) needs from a controller.

A controller maps one sample of measurements to one command (Sec. II of the paper: the PFC/SFC
laws (17)/(29)/(39)/(43), the admittance law (46)–(48), the forbidden-region state machine
and the baselines all have this shape)::

    reset(q, dq, t)            initialise the persistent state at the measured state
    step(q, dq, wrench, t)     -> command (n,): τ_d [N m] ("torque") or q̇_ref [rad/s] ("velocity")
    telemetry()                -> dict of the last sample's signals

with ``q``, ``q̇`` (n,) [rad, rad/s], ``wrench`` = [f (3,) N; m (3,) N m] in world axes about
the TCP and ``t`` [s]. :class:`ControllerBase` is that contract as an abstract base class. It
adds the runner's fast I/O as *default methods*, so every subclass has them and a subclass
overrides only what it can do faster:

* :meth:`ControllerBase.step_sensor` (``q, dq, wrench_sensor, t``): :meth:`~ControllerBase.step`
  with the wrench as the force/torque sensor reads it (sensor axes, about the sensor origin).
  Default: convert with ``self.robot.wrench_sensor_to_world_tcp`` (f = R_s f_s,
  m = R_s m_s + (p_s − p_tcp) × f), then :meth:`~ControllerBase.step`; the manifold laws convert
  inside their compiled sample instead.
* :meth:`ControllerBase.step_unchecked`: :meth:`~ControllerBase.step` without the input check
  below, for a caller that has checked the same inputs (a controller calling the law of its
  current state).
* :attr:`ControllerBase.last_wrench`: the wrench (world axes, about the TCP) the last sample
  used — what the runner logs as ``wrench_meas``.
* :attr:`ControllerBase.last_jacobian` / :attr:`ControllerBase.last_manifold_state`: J_g and
  the manifold coordinates the last sample computed (default None: none), so that a wrapper
  (the safety supervisor) need not evaluate them again.
* :meth:`ControllerBase.telemetry_spec` / :meth:`ControllerBase.telemetry_into`: a fixed
  telemetry layout ``((key, shape, kind), ...)`` (kind ``'f'``, ``'i'``, ``'b'``) and a writer
  of the last sample's values into one float64 row. Default: no fixed layout (``None``; the
  runner then records :meth:`~ControllerBase.telemetry` dicts, whose keys may appear late);
  a subclass that returns a spec gets a working :meth:`~ControllerBase.telemetry_into` for free
  (filled from :meth:`~ControllerBase.telemetry`), and may override it with a faster gather.

:class:`ForwardingController` is the base of wrappers (the safety supervisor, the sensorless
fixture, a user's logging wrapper): every method forwards to the wrapped controller, so a
wrapper keeps the wrapped law's fast paths and overrides only what it changes.

Input checks. The contract checks the arguments of ``reset``, ``step`` and ``step_sensor`` for
every subclass: each such method a subclass defines is wrapped once, at class creation
(:meth:`ControllerBase.__init_subclass__`), by a check that ``q``, ``q̇`` are real arrays of
shape (n,) (n = ``robot.nq``, else the length given to ``reset``), the wrench a real (6,)
array, ``t`` a real, finite number [s] that does not decrease from one call to the next
(equal is allowed: a sample at the time of ``reset`` is the reset's own sample). Anything else
raises :class:`~vfix.errors.ConfigurationError` naming the value. On the hot path (float64
arrays of the right shapes, a float ``t``) the check is a few identity and shape comparisons,
no allocation; other inputs (lists, ints, float32) are converted once. Non-finite *values*
pass: the laws report them themselves and the safety supervisor must see them to fall back.

Duck-typed controllers. An object that is not a :class:`ControllerBase` but has
``command_mode``, ``reset``, ``step`` and ``telemetry`` still runs: :func:`as_controller` (the
runner calls it once at the start of a run) wraps it in a :class:`ControllerAdapter`, which
gives it the default fast I/O (the sensor conversion with the runner's robot, the telemetry
dicts) and the input checks. Only the contract's methods are called; no class is inspected.
"""

from __future__ import annotations

import functools
import inspect
import math
import numbers
import sys
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError

__all__ = [
    "ControllerAdapter",
    "ControllerBase",
    "ForwardingController",
    "TelemetrySpec",
    "as_controller",
    "check_joint_vector",
    "check_time",
    "check_wrench",
]

TelemetrySpec = tuple[tuple[str, tuple[int, ...], str], ...]
"""``((key, shape, kind), ...)``: the layout of a flat telemetry row (kind 'f', 'i', 'b')."""

_ND = np.ndarray
_F64 = np.dtype(np.float64)
_INF = math.inf
_T_NONE = -sys.float_info.max
"""``t`` of the last call before any: below every finite time (−inf itself is refused)."""

_ZERO_WRENCH = np.zeros(6)
_ZERO_WRENCH.flags.writeable = False

_PROTOCOL = ("command_mode", "reset", "step", "telemetry")


# ============================================================================ input checks ===


def check_joint_vector(value: Any, name: str, n: int | None) -> np.ndarray:
    """``value`` as a float64 (n,) array (any length if ``n`` is None), or raise.

    Real numbers only (float, int; no complex, bool, strings or objects); non-finite values
    pass (the laws and the supervisor judge them).

    Raises:
        ConfigurationError: not a real array of shape (n,); the message names the value.
    """
    try:
        arr = value if isinstance(value, _ND) else np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(
            f"{name} must be a real array of shape ({n if n is not None else 'n'},), got {value!r}",
            name=name,
            value=value,
        ) from exc
    if arr.dtype.kind not in "fiu":
        raise ConfigurationError(
            f"{name} must be real (float), got dtype {arr.dtype}: {value!r}",
            name=name,
            value=value,
        )
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise ConfigurationError(
            f"{name} must have shape {want}, got shape {arr.shape}: {value!r}",
            name=name,
            value=value,
        )
    return np.ascontiguousarray(arr, dtype=np.float64)


def check_wrench(value: Any, name: str = "wrench") -> np.ndarray:
    """``value`` as a float64 (6,) wrench [f (3,) N; m (3,) N m], or raise (see
    :func:`check_joint_vector`)."""
    return check_joint_vector(value, name, 6)


def check_time(t: Any, t_last: float = _T_NONE) -> float:
    """``t`` [s] as a finite float not below ``t_last`` (the previous call's time), or raise.

    Raises:
        ConfigurationError: ``t`` is not a real number (a string, complex, bool, an array),
            is NaN or infinite, or runs backwards (``t < t_last``).
    """
    if t.__class__ is not float:
        if isinstance(t, bool | np.bool_) or not isinstance(t, numbers.Real):
            raise ConfigurationError(
                f"t must be a real number [s], got {t!r} ({type(t).__name__})", name="t", value=t
            )
        t = float(t)
    if not -_INF < t < _INF:
        raise ConfigurationError(f"t must be finite [s], got {t!r}", name="t", value=t)
    if t < t_last:
        raise ConfigurationError(
            f"t = {t!r} s runs backwards: the previous call was at t = {t_last!r} s (time may "
            "stay or advance between reset() and step(); reset() to start again earlier)",
            name="t",
            value=t,
        )
    return t


def _joint_count(ctl: Any, q: Any) -> int | None:
    n = getattr(getattr(ctl, "robot", None), "nq", None)
    if isinstance(n, int | np.integer) and n > 0:
        return int(n)
    shape = np.shape(q)
    return int(shape[0]) if len(shape) == 1 else None


def _checked_inputs(
    ctl: Any, q: Any, dq: Any, w: Any, t: Any, wname: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The slow path of the step check: convert or raise, naming the value."""
    n = ctl._nq
    q = check_joint_vector(q, "q", n if n > 0 else None)
    dq = check_joint_vector(dq, "dq", q.shape[0])
    w = check_wrench(w, wname)
    return q, dq, w, check_time(t, ctl._t_last)


def _inputs_ok(ctl: Any, q: Any, dq: Any, wrench: Any, t: Any) -> bool:
    """The hot path of the step check, no allocation: float64 arrays of shapes (n,), (n,), (6,)
    (anything without a dtype, e.g. a list, fails over to the conversion) and a float t that is
    finite and does not go back. False sends the call to :func:`_checked_inputs`."""
    f64 = _F64
    try:
        n = ctl._nq
        return (
            (q.dtype is f64 or q.dtype == f64)  # (numba makes equal, other dtypes)
            and (dq.dtype is f64 or dq.dtype == f64)
            and (wrench.dtype is f64 or wrench.dtype == f64)
            and q.ndim == 1
            and dq.ndim == 1
            and wrench.ndim == 1
            and q.size == n
            and dq.size == n
            and wrench.size == 6
            and t.__class__ is float
            and ctl._t_last <= t < _INF
        )
    except AttributeError:
        return False


def _exact(fn: Callable[..., Any], count: int) -> bool:
    """True if ``fn`` takes exactly ``count`` positional parameters (self included)."""
    try:
        params = list(inspect.signature(fn).parameters.values())
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return False
    return len(params) == count and all(
        p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD for p in params
    )


def _check_step(fn: Callable[..., Any], wname: str) -> Callable[..., Any]:
    """``fn`` (a ``step``/``step_sensor``) behind the contract's input check."""
    if _exact(fn, 5):

        def checked(self: Any, q: Any, dq: Any, wrench: Any, t: Any) -> Any:
            if not _inputs_ok(self, q, dq, wrench, t):
                q, dq, wrench, t = _checked_inputs(self, q, dq, wrench, t, wname)
            self._t_last = t
            return fn(self, q, dq, wrench, t)

    else:

        def checked(self: Any, q: Any, dq: Any, wrench: Any, t: Any, *args: Any, **kw: Any) -> Any:
            if not _inputs_ok(self, q, dq, wrench, t):
                q, dq, wrench, t = _checked_inputs(self, q, dq, wrench, t, wname)
            self._t_last = t
            return fn(self, q, dq, wrench, t, *args, **kw)

    functools.update_wrapper(checked, fn)
    checked._vfix_checked = True  # type: ignore[attr-defined]
    return checked


def _check_reset(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` (a ``reset``) behind the contract's input check; it re-bases the clock."""

    def checked(self: Any, q: Any, dq: Any, t: Any = 0.0, *args: Any, **kw: Any) -> Any:
        n = _joint_count(self, q)
        q = check_joint_vector(q, "q", n)
        dq = check_joint_vector(dq, "dq", q.shape[0])
        t = check_time(t)
        self._nq = q.shape[0]
        self._t_last = t
        return fn(self, q, dq, t, *args, **kw)

    functools.update_wrapper(checked, fn)
    checked._vfix_checked = True  # type: ignore[attr-defined]
    return checked


_CHECKS: dict[str, Callable[[Callable[..., Any]], Callable[..., Any]]] = {
    "reset": _check_reset,
    "step": lambda fn: _check_step(fn, "wrench"),
    "step_sensor": lambda fn: _check_step(fn, "wrench_sensor"),
}


# ============================================================================== the contract ===


class ControllerBase(ABC):
    """Base class of every controller: the contract :mod:`vfix.sim` runs (module docstring).

    Subclasses implement :meth:`reset`, :meth:`step` and :meth:`telemetry` and set
    :attr:`command_mode`; the fast I/O (:meth:`step_sensor`, :attr:`last_wrench`,
    :meth:`telemetry_spec`, :meth:`telemetry_into`) has working defaults. The ``reset``,
    ``step`` and ``step_sensor`` a subclass defines are wrapped by the contract's input check
    (module docstring): they receive float64 arrays of the right shapes and a float ``t``.

    Attributes:
        command_mode: ``"torque"`` (``step`` returns τ_d [N m]) or ``"velocity"`` (q̇_ref
            [rad/s]).
        mode_names: names of the control states ``telemetry()["mode"]`` indexes.
        robot: the :class:`vfix.robot.Robot` model (its ``nq`` fixes the joint count of the
            input check; the default :meth:`step_sensor` converts with its sensor pose), or
            None.
    """

    command_mode: str = ""
    mode_names: tuple[str, ...] = ()
    robot: Any = None
    # the input check's state (class defaults: before the first reset)
    _nq: int = -1  # joint count of the input check (set by reset)
    _t_last: float = _T_NONE
    _wrench_used: np.ndarray = _ZERO_WRENCH

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for name, check in _CHECKS.items():
            fn = getattr(cls, name, None)
            if (
                fn is None
                or getattr(fn, "_vfix_checked", False)
                or getattr(fn, "__isabstractmethod__", False)
                or not inspect.isfunction(fn)
            ):
                continue
            setattr(cls, name, check(fn))
            if name == "step" and "step_unchecked" not in cls.__dict__:
                # the class's own step without the check (a bound method of it costs what
                # calling that step directly costs: no extra frame)
                cls.step_unchecked = fn  # type: ignore[method-assign]

    # ------------------------------------------------------------------ the contract
    @abstractmethod
    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
        """Initialise the controller's persistent state at the measured state.

        Args:
            q: joint positions (n,) [rad].
            dq: joint velocities (n,) [rad/s].
            t: time [s] of this sample.
        """

    @abstractmethod
    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One control sample. Returns the command (n,): τ_d [N m] or q̇_ref [rad/s].

        Args:
            q: joint positions (n,) [rad].
            dq: joint velocities (n,) [rad/s].
            wrench: operator wrench [f (3,) N; m (3,) N m], world axes about the TCP.
            t: time [s], not decreasing from call to call.
        """

    @abstractmethod
    def telemetry(self) -> dict[str, Any]:
        """Signals of the last sample (``mode`` indexes :attr:`mode_names`)."""

    def step_unchecked(
        self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float
    ) -> np.ndarray:
        """:meth:`step` without the contract's per-call input check (same arguments, same
        command (n,)).

        For a caller that has checked the same inputs itself, in its own checked ``step``: q,
        q̇ float64 (n,), the wrench float64 (6,) [N, N m] (world axes, about the TCP), t a
        finite float [s] not before the last checked call — e.g. the forbidden-region
        controller calling the law of its current state once per sample. Anything else is
        not refused here (the law may raise or misread it). The check's record of the last
        time is not advanced (the next checked call compares with the last *checked* one;
        ``reset`` re-bases it).

        Every subclass that defines ``step`` gets its own ``step`` before the check as this
        method (set at class creation, with no call in between); a wrapper
        (:class:`ForwardingController`) forwards it to the wrapped controller unless it
        overrides ``step``.
        """
        return inspect.unwrap(type(self).step)(self, q, dq, wrench, t)

    # ------------------------------------------------------------------ fast I/O (defaults)
    def step_sensor(
        self, q: np.ndarray, dq: np.ndarray, wrench_sensor: np.ndarray, t: float
    ) -> np.ndarray:
        """:meth:`step` with the wrench as the force/torque sensor reads it.

        Default: ``step(q, dq, robot.wrench_sensor_to_world_tcp(q, wrench_sensor), t)`` with
        :attr:`robot` (f = R_s f_s, m = R_s m_s + (p_s − p_tcp) × f); :attr:`last_wrench`
        holds the converted wrench.

        Args:
            q: joint positions (n,) [rad].
            dq: joint velocities (n,) [rad/s].
            wrench_sensor: [f_s (3,) N; m_s (3,) N m] in sensor axes, about the sensor origin.
            t: time [s].

        Raises:
            ConfigurationError: bad inputs (as :meth:`step`), or no :attr:`robot` to convert
                with.
        """
        robot = self.robot
        if robot is None:
            raise ConfigurationError(
                f"{type(self).__name__}.step_sensor needs a robot model to convert the sensor "
                "reading (set its 'robot', or call step() with the wrench in world axes)",
                name="robot",
            )
        w = robot.wrench_sensor_to_world_tcp(q, wrench_sensor)
        self._wrench_used = w
        return self.step(q, dq, w, t)

    @property
    def last_wrench(self) -> np.ndarray:
        """The wrench [f; m] (6,) [N; N m], world axes about the TCP, that the last
        :meth:`step_sensor` used (zeros before). Copy it to keep it."""
        return self._wrench_used

    @last_wrench.setter
    def last_wrench(self, value: np.ndarray) -> None:
        self._wrench_used = value

    @property
    def last_jacobian(self) -> np.ndarray | None:
        """J_g(q) (6, n) [m/rad; 1] (world axes, at the TCP) at the q of the last sample, as the
        controller computed it for its law (a view, valid until the next sample), or None if
        it computed none (the default). A wrapper (the safety supervisor) reads it instead of
        evaluating the robot model again."""
        return None

    @property
    def last_manifold_state(self) -> Any:
        """The manifold coordinates of the last sample (a
        :class:`~vfix.control.manifold_state.ManifoldState`: θ*, β, ``feasible``, ...; views,
        valid until the next sample), or None if the controller has none (the default)."""
        return None

    def telemetry_spec(self) -> TelemetrySpec | None:
        """The fixed layout of :meth:`telemetry_into` (``(key, shape, kind)`` per
        :meth:`telemetry` key, in order; fixed from :meth:`reset` to the next reset), or None
        if the telemetry has no fixed layout (the default: record :meth:`telemetry` dicts)."""
        return None

    def telemetry_into(self, out: np.ndarray) -> None:
        """Write the last sample's :meth:`telemetry` into ``out`` (float64 (N,), N = Σ
        prod(shape) of :meth:`telemetry_spec`), flattened in spec order (ints, bools as
        floats). Default: filled from :meth:`telemetry`.

        Raises:
            ConfigurationError: the controller has no fixed layout (:meth:`telemetry_spec`
                None), or ``out`` is not a float64 (N,) array.
        """
        spec = self.telemetry_spec()
        if spec is None:
            raise ConfigurationError(
                f"{type(self).__name__} has no fixed telemetry layout (telemetry_spec() is "
                "None): read telemetry() instead",
                name="telemetry_spec",
            )
        from vfix.control.telemetry import fill_telemetry_row

        fill_telemetry_row(self.telemetry(), spec, out)


# =============================================================================== wrappers ===


class ControllerAdapter(ControllerBase):
    """A duck-typed controller (``command_mode``, ``reset``, ``step``, ``telemetry``, optional
    ``mode_names``) behind the contract: the defaults give it the fast I/O, the checks its
    inputs. Only those four members of the wrapped object are used.

    Args:
        inner: the object.
        robot: the robot model whose sensor pose converts the sensor reading (see
            :meth:`ControllerBase.step_sensor`), or None.
    """

    def __init__(self, inner: Any, robot: Any = None) -> None:
        _require_protocol(inner)
        self.inner = inner
        self.robot = robot
        self.command_mode = inner.command_mode
        self.mode_names = tuple(str(s) for s in getattr(inner, "mode_names", None) or ())

    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
        """``inner.reset(q, dq, t)``."""
        self.inner.reset(q, dq, t)

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """``inner.step(q, dq, wrench, t)``."""
        return self.inner.step(q, dq, wrench, t)

    def telemetry(self) -> dict[str, Any]:
        """``inner.telemetry()``."""
        return self.inner.telemetry()

    def telemetry_spec(self) -> TelemetrySpec | None:
        """The wrapped controller's, if it is a :class:`ControllerBase`, else None."""
        inner = self.inner
        return inner.telemetry_spec() if isinstance(inner, ControllerBase) else None

    def telemetry_into(self, out: np.ndarray) -> None:
        """The wrapped controller's, if it is a :class:`ControllerBase`, else the default."""
        inner = self.inner
        if isinstance(inner, ControllerBase):
            inner.telemetry_into(out)
        else:
            super().telemetry_into(out)

    def __repr__(self) -> str:
        return f"ControllerAdapter({self.inner!r})"


def _owner(cls: type, name: str) -> type | None:
    """The class of ``cls``'s MRO that defines ``name``."""
    for k in cls.__mro__:
        if name in k.__dict__:
            return k
    return None


def _require_protocol(obj: Any) -> None:
    for attr in _PROTOCOL:
        if not hasattr(obj, attr):
            raise ConfigurationError(
                f"controller must implement the Controller protocol (missing {attr!r}: "
                f"command_mode, reset(q, dq, t), step(q, dq, wrench, t), telemetry()), "
                f"got {obj!r}",
                name="controller",
                value=obj,
            )


def as_controller(obj: Any, robot: Any = None) -> ControllerBase:
    """``obj`` as a :class:`ControllerBase`: itself if it is one (and has a robot, or none is
    given), else a :class:`ControllerAdapter` with ``robot``.

    Raises:
        ConfigurationError: ``obj`` lacks ``command_mode``, ``reset``, ``step`` or
            ``telemetry``.
    """
    if isinstance(obj, ControllerBase) and (obj.robot is not None or robot is None):
        return obj
    return ControllerAdapter(obj, robot)


class ForwardingController(ControllerBase):
    """Base of controllers that wrap another one: every method forwards to it.

    A wrapper overrides what it changes (the supervisor: ``step``/``step_sensor`` around its
    checks, the telemetry with its keys appended) and inherits the rest, so the wrapped law's
    fast I/O stays in use: ``step_sensor`` reaches the law's compiled sensor conversion,
    ``telemetry_spec``/``telemetry_into`` its flat gather. Wrappers of wrappers compose.

    Consistency rule (applied when the subclass is created): a wrapper that overrides
    ``step`` but not ``step_sensor`` gets the default ``step_sensor`` (convert with
    :attr:`robot`, then its own ``step``), so it sees every sample the runner makes; one that
    overrides ``telemetry`` but not ``telemetry_spec`` gets no fixed layout (its
    ``telemetry()`` dicts are recorded). Override the pair to keep the fast path.

    Args:
        inner: the wrapped controller (a :class:`ControllerBase`, or a duck-typed one, which
            :func:`as_controller` adapts).
        robot: the robot model (the adapter's sensor conversion for a duck-typed ``inner``;
            default: ``inner.robot``).

    Attributes:
        inner: the wrapped object, as given.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        # a wrapper that changes step() but not step_sensor() must see every sample: it gets
        # the default step_sensor (convert, then its own step); one that changes telemetry()
        # but not the flat layout gets the dict path (telemetry_spec() None)
        if _owner(cls, "step") is not ForwardingController and (
            _owner(cls, "step_sensor") is ForwardingController
        ):
            cls.step_sensor = ControllerBase.step_sensor  # type: ignore[method-assign]
            cls.last_wrench = ControllerBase.last_wrench  # type: ignore[method-assign]
        if _owner(cls, "telemetry") is not ForwardingController and (
            _owner(cls, "telemetry_spec") is ForwardingController
        ):
            cls.telemetry_spec = ControllerBase.telemetry_spec  # type: ignore[method-assign]
            cls.telemetry_into = ControllerBase.telemetry_into  # type: ignore[method-assign]
        super().__init_subclass__(**kwargs)

    def __init__(self, inner: Any, robot: Any = None) -> None:
        _require_protocol(inner)
        self.inner = inner
        if robot is None:
            robot = getattr(inner, "robot", None)
        self.robot = robot
        self._inner: ControllerBase = as_controller(inner, robot)
        self._command_mode: str | None = None
        self._mode_names: tuple[str, ...] | None = None

    @property  # type: ignore[override]
    def command_mode(self) -> str:
        """The wrapped controller's (unless set)."""
        mode = self._command_mode
        return self._inner.command_mode if mode is None else mode

    @command_mode.setter
    def command_mode(self, value: str) -> None:
        self._command_mode = value

    @property  # type: ignore[override]
    def mode_names(self) -> tuple[str, ...]:
        """The wrapped controller's (unless set)."""
        names = self._mode_names
        if names is None:
            return tuple(str(s) for s in getattr(self._inner, "mode_names", None) or ())
        return names

    @mode_names.setter
    def mode_names(self, value: tuple[str, ...]) -> None:
        self._mode_names = tuple(value)

    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
        """Reset the wrapped controller."""
        self._inner.reset(q, dq, t)

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """The wrapped controller's sample."""
        return self._inner.step(q, dq, wrench, t)

    def step_unchecked(
        self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float
    ) -> np.ndarray:
        """The wrapped controller's :meth:`~ControllerBase.step_unchecked` (a wrapper that
        overrides ``step`` gets its own ``step`` without the check instead)."""
        return self._inner.step_unchecked(q, dq, wrench, t)

    def step_sensor(
        self, q: np.ndarray, dq: np.ndarray, wrench_sensor: np.ndarray, t: float
    ) -> np.ndarray:
        """The wrapped controller's :meth:`~ControllerBase.step_sensor`."""
        return self._inner.step_sensor(q, dq, wrench_sensor, t)

    @property
    def last_wrench(self) -> np.ndarray:
        """The wrapped controller's :attr:`~ControllerBase.last_wrench`."""
        return self._inner.last_wrench

    @last_wrench.setter
    def last_wrench(self, value: np.ndarray) -> None:
        self._wrench_used = value

    @property
    def last_jacobian(self) -> np.ndarray | None:
        """The wrapped controller's :attr:`~ControllerBase.last_jacobian`."""
        return self._inner.last_jacobian

    @property
    def last_manifold_state(self) -> Any:
        """The wrapped controller's :attr:`~ControllerBase.last_manifold_state`."""
        return self._inner.last_manifold_state

    def telemetry(self) -> dict[str, Any]:
        """The wrapped controller's telemetry."""
        return self._inner.telemetry()

    def telemetry_spec(self) -> TelemetrySpec | None:
        """The wrapped controller's layout."""
        return self._inner.telemetry_spec()

    def telemetry_into(self, out: np.ndarray) -> None:
        """The wrapped controller's row."""
        self._inner.telemetry_into(out)
