"""Simulated human operators: the wrench a hand applies at the tool centre point.

Every operator answers ``wrench(t, p, R, v, omega) -> (6,)``: the wrench [f (3,) N; m (3,) Nm]
the operator exerts on the tool, in world axes about the TCP point, computed from the PLANT's
true TCP pose (p (3,) [m], R (3, 3)) and twist (v (3,) [m/s], ω (3,) [rad/s], world axes) at
time t [s]. Operators with state (noise filters, captured orientations, warm starts) are
cleared by ``reset()``; the runner calls it before a run.

Models:

* :class:`HandOperator`: the usual linear hand model of haptics (e.g. Abbott & Okamura, the
  paper's ref. [9]): a spring-damper pulling the tool towards a moving target,
  f = K_h (p_d(t) − p) + D_h (ṗ_d(t) − v), optional rotational spring-damper, force saturation
  and seeded tremor noise;
* :class:`ScriptedPush`: a force of given magnitude along a world direction or a direction of
  the manifold frame at the TCP's closest point (e.g. the normal), with smooth ramps;
* :class:`ConstantWrench`: a constant wrench over a time window;
* :class:`TremorNoise`: seeded (optionally low-passed) random force;
* :class:`CompositeOperator`: the sum of several operators (also ``op1 + op2``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable
from typing import Any, Literal

import numpy as np

from vfix._validate import as_finite_float, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError
from vfix.sim.sensors import _cross
from vfix.sim.trajectory import ConstantTarget, Trajectory

__all__ = [
    "CompositeOperator",
    "ConstantWrench",
    "HandOperator",
    "Operator",
    "ScriptedPush",
    "TremorNoise",
    "ZeroOperator",
    "rotation_vector",
    "smooth_window",
]


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis · angle) of a rotation matrix, (3,) [rad], angle in [0, π].

    Args:
        R: rotation matrix (3, 3).
    """
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    angle = math.acos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = math.sin(angle)
    if angle < 1e-6:
        return 0.5 * w  # first order: R ≈ I + [θ]×
    if math.pi - angle > 1e-6:
        return (angle / (2.0 * s)) * w
    # angle ≈ π: axis from the largest diagonal element of (R + I)/2 = a aᵀ
    B = 0.5 * (R + np.eye(3))
    i = int(np.argmax(np.diag(B)))
    a = B[:, i] / math.sqrt(max(B[i, i], 1e-300))
    if float(a @ w) < 0.0:  # the skew part 2 sin(angle) a still carries the axis sign
        a = -a
    return angle * a


def smooth_window(t: float, start: float, duration: float, ramp: float) -> float:
    """Window in [0, 1]: 0 outside [start, start + duration], 1 on the plateau, cosine ramps.

    The ramps (each ``ramp`` [s] long, inside the window) are w = (1 − cos(π τ/ramp))/2, so the
    window is C¹.
    """
    tl = t - start
    if tl <= 0.0 or tl >= duration:
        return 0.0
    if ramp <= 0.0:
        return 1.0
    if tl < ramp:
        return 0.5 * (1.0 - math.cos(math.pi * tl / ramp))
    tr = duration - tl
    if tr < ramp:
        return 0.5 * (1.0 - math.cos(math.pi * tr / ramp))
    return 1.0


class Operator(ABC):
    """A simulated operator: ``wrench(t, p, R, v, omega) -> (6,)`` (world axes, about the TCP)."""

    def reset(self) -> None:  # noqa: B027 - optional hook, stateless operators need nothing
        """Clear internal state before a run (default: nothing)."""

    @abstractmethod
    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """Operator wrench [f; m] (6,) [N, Nm] in world axes about the TCP point.

        Args:
            t: time [s].
            p: true TCP position (3,) [m], world frame.
            R: true TCP orientation (3, 3) (tool-to-world).
            v: true TCP linear velocity (3,) [m/s], world axes.
            omega: true TCP angular velocity (3,) [rad/s], world axes.
        """

    def __add__(self, other: Operator) -> CompositeOperator:
        return CompositeOperator([self, other])


class ZeroOperator(Operator):
    """No operator: the wrench is always zero."""

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """Return zeros (6,)."""
        return np.zeros(6)


class _Noise:
    """Seeded Gaussian noise, optionally first-order low-passed (tremor-like)."""

    def __init__(self, std: float, cutoff_hz: float | None, dt: float, seed: int | None) -> None:
        self.std = std
        self.seed = seed
        if cutoff_hz is None:
            self._a = 0.0
            self._gain = 1.0
        else:
            a = math.exp(-2.0 * math.pi * cutoff_hz * dt)
            self._a = a
            # stationary std of y_k = a y_{k-1} + (1 - a) g x_k equals std for white x of std
            self._gain = math.sqrt((1.0 + a) / (1.0 - a))
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._y = np.zeros(3)
        self._started = False

    def sample(self) -> np.ndarray:
        x = self._rng.normal(0.0, self.std, 3)
        if self._a == 0.0:
            return x
        if not self._started:  # start in the stationary distribution
            self._y = x
            self._started = True
        else:
            self._y = self._a * self._y + (1.0 - self._a) * self._gain * x
        return self._y


class HandOperator(Operator):
    """Linear hand model: a spring-damper pulling the TCP towards a moving target.

    Force (world axes, diagonal gains):
    f = K_h (p_d(t) − p) + D_h (ṗ_d(t) − v) + n(t), saturated to ‖f‖ <= ``max_force``;
    moment (if ``rot_stiffness`` or ``rot_damping`` > 0):
    m = K_r · rotvec(R_d Rᵀ) − D_r ω, saturated to ‖m‖ <= ``max_torque``, where R_d is
    ``rot_target`` or, if that is None, the orientation the tool had at the first call after
    ``reset()`` (the hand holds its grip orientation).

    Args:
        stiffness: K_h [N/m], scalar or (3,) (per world axis), >= 0.
        damping: D_h [Ns/m], scalar or (3,), >= 0.
        target: a :class:`~vfix.sim.trajectory.Trajectory`, or a fixed point (3,) [m].
        rot_stiffness: K_r [Nm/rad], scalar or (3,), >= 0 (default 0: no moment).
        rot_damping: D_r [Nms/rad], scalar or (3,), >= 0.
        rot_target: R_d (3, 3) or None (hold the initial orientation).
        max_force: saturation of ‖f‖ [N] (None: none).
        max_torque: saturation of ‖m‖ [Nm] (None: none).
        force_noise_std: tremor: per-axis std [N] of added Gaussian noise (0: off).
        noise_cutoff_hz: if given, the noise is first-order low-passed at this cutoff and scaled
            to keep the std, sampled at ``noise_dt``.
        noise_dt: assumed call period [s] for the noise filter (the control period).
        seed: seed of the noise generator (reproducible runs).
        start_time: the hand acts from this time [s] on (zero wrench before).
    """

    def __init__(
        self,
        stiffness: Any,
        damping: Any,
        target: Trajectory | Any,
        *,
        rot_stiffness: Any = 0.0,
        rot_damping: Any = 0.0,
        rot_target: Any = None,
        max_force: float | None = None,
        max_torque: float | None = None,
        force_noise_std: float = 0.0,
        noise_cutoff_hz: float | None = None,
        noise_dt: float = 1e-3,
        seed: int | None = None,
        start_time: float = 0.0,
    ) -> None:
        self.stiffness = self._gain(stiffness, "stiffness")
        self.damping = self._gain(damping, "damping")
        self.rot_stiffness = self._gain(rot_stiffness, "rot_stiffness")
        self.rot_damping = self._gain(rot_damping, "rot_damping")
        if isinstance(target, Trajectory):
            self.target = target
        else:
            self.target = ConstantTarget(target)
        self.rot_target = None
        if rot_target is not None:
            Rt = np.asarray(rot_target, dtype=np.float64)
            if Rt.shape != (3, 3) or not np.allclose(Rt @ Rt.T, np.eye(3), atol=1e-8):
                raise ConfigurationError(
                    f"rot_target must be a rotation matrix (3, 3), got {rot_target!r}",
                    name="rot_target",
                    value=rot_target,
                )
            self.rot_target = Rt
        self.max_force = None if max_force is None else as_positive(max_force, "max_force")
        self.max_torque = None if max_torque is None else as_positive(max_torque, "max_torque")
        std = as_nonnegative(force_noise_std, "force_noise_std")
        cutoff = (
            None if noise_cutoff_hz is None else as_positive(noise_cutoff_hz, "noise_cutoff_hz")
        )
        self._noise = None
        if std > 0.0:
            self._noise = _Noise(std, cutoff, as_positive(noise_dt, "noise_dt"), seed)
        self.start_time = as_finite_float(start_time, "start_time")
        self._k = tuple(self.stiffness.tolist())
        self._d = tuple(self.damping.tolist())
        self._rot_on = bool(np.any(self.rot_stiffness > 0.0) or np.any(self.rot_damping > 0.0))
        self._R_hold: np.ndarray | None = None

    @staticmethod
    def _gain(value: Any, name: str) -> np.ndarray:
        if np.ndim(value) == 0:
            arr = np.full(3, as_finite_float(value, name))
        else:
            arr = as_vector(value, name, 3)
        if np.any(arr < 0.0):
            raise ConfigurationError(
                f"{name} must be >= 0 (scalar or (3,)), got {value!r}", name=name, value=value
            )
        return arr

    def reset(self) -> None:
        """Forget the held orientation and restart the noise generator."""
        self._R_hold = None
        if self._noise is not None:
            self._noise.reset()

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """Hand wrench (6,) [N, Nm], world axes about the TCP (see class docstring)."""
        out = np.zeros(6)
        if t < self.start_time:
            return out
        pd, vd = self.target.evaluate(t)
        # plain floats: numpy overhead dominates on 3-vectors (same IEEE operations)
        (kx, ky, kz), (dx, dy, dz) = self._k, self._d
        pdl, vdl, pl, vl = pd.tolist(), vd.tolist(), p.tolist(), v.tolist()
        fx = kx * (pdl[0] - pl[0]) + dx * (vdl[0] - vl[0])
        fy = ky * (pdl[1] - pl[1]) + dy * (vdl[1] - vl[1])
        fz = kz * (pdl[2] - pl[2]) + dz * (vdl[2] - vl[2])
        if self._noise is not None:
            nx, ny, nz = self._noise.sample().tolist()
            fx, fy, fz = fx + nx, fy + ny, fz + nz
        if self.max_force is not None:
            nf = math.sqrt(fx * fx + fy * fy + fz * fz)
            if nf > self.max_force:
                sc = self.max_force / nf
                fx, fy, fz = fx * sc, fy * sc, fz * sc
        out[0], out[1], out[2] = fx, fy, fz
        if self._rot_on:
            Rd = self.rot_target
            if Rd is None:
                if self._R_hold is None:
                    self._R_hold = np.array(R, dtype=np.float64, copy=True)
                Rd = self._R_hold
            m = self.rot_stiffness * rotation_vector(Rd @ R.T) - self.rot_damping * omega
            if self.max_torque is not None:
                nm = math.sqrt(float(m @ m))
                if nm > self.max_torque:
                    m = m * (self.max_torque / nm)
            out[3:] = m
        return out


_CURVE_AXES = {"tangent": 0, "normal": 1, "binormal": 2}
_SURFACE_AXES = {"tangent": 0, "tangent1": 0, "tangent2": 1, "normal": 2}


class ScriptedPush(Operator):
    """A scripted force push: f(t) = magnitude · w(t) · d, no moment.

    w(t) is :func:`smooth_window` (0 outside [start, start + duration], 1 on the plateau,
    cosine ramps of ``ramp`` s inside the window).

    Args:
        start: push start time [s].
        duration: total push duration [s] (> 0), ramps included (2·ramp <= duration).
        direction: ``frame="world"``: a (3,) world direction (normalized internally).
            ``frame="manifold"``: a name or a (3,) vector of coefficients in the manifold frame
            at the closest point of the TCP. Curve frame (e_∥, e_⊥, e_⋔): names ``"tangent"``,
            ``"normal"`` (e_⊥), ``"binormal"`` (e_⋔). Surface frame (t1, t2, e_⊥) with
            t1 = σ_θ1/‖σ_θ1‖, t2 = e_⊥ × t1: names ``"tangent1"`` (or ``"tangent"``),
            ``"tangent2"``, ``"normal"`` (e_⊥ of (9)).
        magnitude: force magnitude [N] (negative flips the direction).
        frame: ``"world"`` or ``"manifold"``.
        ramp: ramp time [s] (>= 0).
        manifold: a vfix.geometry Curve or Surface (needed for ``frame="manifold"``).
    """

    def __init__(
        self,
        start: float,
        duration: float,
        direction: Any,
        magnitude: float,
        *,
        frame: Literal["world", "manifold"] = "world",
        ramp: float = 0.0,
        manifold: Any = None,
    ) -> None:
        self.start = as_finite_float(start, "start")
        self.duration = as_positive(duration, "duration")
        self.magnitude = as_finite_float(magnitude, "magnitude")
        self.ramp = as_nonnegative(ramp, "ramp")
        if 2.0 * self.ramp > self.duration:
            raise ConfigurationError(
                f"ramp must be <= duration/2 = {self.duration / 2}, got {ramp!r}",
                name="ramp",
                value=ramp,
            )
        if frame not in ("world", "manifold"):
            raise ConfigurationError(
                f"frame must be 'world' or 'manifold', got {frame!r}", name="frame", value=frame
            )
        self.frame = frame
        self.manifold = manifold
        self._theta: Any = None
        if frame == "world":
            if isinstance(direction, str):
                raise ConfigurationError(
                    f"a named direction needs frame='manifold', got direction={direction!r}",
                    name="direction",
                    value=direction,
                )
            self._coeffs = self._unit(direction)
            self._k = 0
        else:
            if manifold is None or getattr(manifold, "k", None) not in (1, 2):
                raise ConfigurationError(
                    "frame='manifold' needs a vfix.geometry Curve (k=1) or Surface (k=2), got "
                    f"{manifold!r}",
                    name="manifold",
                    value=manifold,
                )
            self._k = int(manifold.k)
            axes = _CURVE_AXES if self._k == 1 else _SURFACE_AXES
            if isinstance(direction, str):
                if direction not in axes:
                    raise ConfigurationError(
                        f"direction must be one of {sorted(axes)} for this manifold, got "
                        f"{direction!r}",
                        name="direction",
                        value=direction,
                    )
                c = np.zeros(3)
                c[axes[direction]] = 1.0
                self._coeffs = c
            else:
                self._coeffs = self._unit(direction)

    @staticmethod
    def _unit(direction: Any) -> np.ndarray:
        d = as_vector(direction, "direction", 3)
        n = float(np.linalg.norm(d))
        if n < 1e-12:
            raise ConfigurationError(
                f"direction must be non-zero, got {direction!r}", name="direction", value=direction
            )
        return d / n

    def reset(self) -> None:
        """Forget the closest-point warm start."""
        self._theta = None

    def manifold_frame(self, p: np.ndarray) -> np.ndarray:
        """Manifold frame (3, 3) (columns) at the closest point of p (see class docstring)."""
        m = self.manifold
        proj = m.closest_point(p, self._theta)
        self._theta = proj.theta
        if self._k == 1:
            return np.asarray(proj.frame)
        n = np.asarray(proj.normal, dtype=np.float64)
        d1 = np.asarray(m.derivatives(proj.theta).d1[0], dtype=np.float64)
        t1 = d1 / np.linalg.norm(d1)
        t2 = _cross(n, t1)
        return np.column_stack((t1, t2, n))

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """Push wrench (6,) [N, 0]; the moment part is zero."""
        out = np.zeros(6)
        w = smooth_window(t, self.start, self.duration, self.ramp)
        if w == 0.0:
            return out
        d = self._coeffs if self.frame == "world" else self.manifold_frame(p) @ self._coeffs
        out[:3] = (self.magnitude * w) * d
        return out


class TremorNoise(Operator):
    """Seeded random force (hand tremor / sensor-independent disturbance), no moment.

    Args:
        std: per-axis std [N] of the force (> 0).
        cutoff_hz: first-order low-pass cutoff [Hz] (None: white); the output std stays
            ``std`` (the input is scaled).
        dt: assumed call period [s] (the control period).
        seed: generator seed.
    """

    def __init__(
        self,
        std: float,
        cutoff_hz: float | None = None,
        dt: float = 1e-3,
        seed: int | None = None,
    ) -> None:
        cutoff = None if cutoff_hz is None else as_positive(cutoff_hz, "cutoff_hz")
        self._noise = _Noise(as_positive(std, "std"), cutoff, as_positive(dt, "dt"), seed)

    def reset(self) -> None:
        """Restart the generator (same seed: same sequence)."""
        self._noise.reset()

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """Random force (6,) [N, 0]."""
        out = np.zeros(6)
        out[:3] = self._noise.sample()
        return out


class ConstantWrench(Operator):
    """A constant wrench (6,) [N, Nm] (world axes, about the TCP) on [start, stop).

    Args:
        wrench: [f; m] (6,).
        start: [s].
        stop: [s] (default: forever).
    """

    def __init__(self, wrench: Any, start: float = 0.0, stop: float = math.inf) -> None:
        self.value = as_vector(wrench, "wrench", 6)
        self.start = as_finite_float(start, "start")
        self.stop = float(stop)
        if not self.stop > self.start:
            raise ConfigurationError(
                f"stop must be > start = {self.start}, got {stop!r}", name="stop", value=stop
            )

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """The constant wrench inside [start, stop), zeros outside."""
        if self.start <= t < self.stop:
            return self.value.copy()
        return np.zeros(6)


class CompositeOperator(Operator):
    """The sum of several operators' wrenches.

    Args:
        operators: the operators to add (at least one).
    """

    def __init__(self, operators: Iterable[Operator]) -> None:
        ops: list[Operator] = []
        for op in operators:
            if isinstance(op, CompositeOperator):
                ops.extend(op.operators)
            elif hasattr(op, "wrench"):
                ops.append(op)
            else:
                raise ConfigurationError(
                    f"operators must have a wrench() method, got {op!r}", name="operators", value=op
                )
        if not ops:
            raise ConfigurationError("operators must not be empty", name="operators", value=ops)
        self.operators = ops

    def reset(self) -> None:
        """Reset every member."""
        for op in self.operators:
            reset = getattr(op, "reset", None)
            if reset is not None:
                reset()

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """Sum of the members' wrenches (6,)."""
        total = np.zeros(6)
        for op in self.operators:
            total += op.wrench(t, p, R, v, omega)
        return total
