"""Target trajectories for the simulated operator's hand (Sec. IV–V experiments).

A :class:`Trajectory` maps time t [s] to a hand target position p(t) (3,) [m] and velocity
ṗ(t) (3,) [m/s] in world axes. The hand model (:class:`vfix.sim.operators.HandOperator`) pulls the
tool towards it. Before its start time a trajectory holds its first point, after its end its last.

Speed profiles (rest-to-rest over a segment of length L and duration T, τ = t/T ∈ [0, 1]):

* ``"minimum_jerk"``: s(τ) = L (10τ³ − 15τ⁴ + 6τ⁵) (Flash & Hogan), peak speed 1.875 L/T,
  zero velocity and acceleration at both ends;
* ``"linear"``: s(τ) = L τ, constant speed L/T (velocity jumps at the ends).

:class:`CircleTrajectory` also offers ``"trapezoid"``: cruise at a given speed with smooth
(cosine) acceleration and deceleration ramps.

Hot path: :meth:`Trajectory.evaluate_flat` returns the same values as :meth:`Trajectory.evaluate`
as six plain floats (no arrays); the built-in trajectories compute it with ``math`` on floats.
A trajectory may also describe itself to compiled code by a :class:`CompiledTarget`
(``Trajectory.compiled``): :class:`vfix.sim.operators.HandOperator` then evaluates the target
inside its own kernel (one compiled call per control sample). :class:`WaypointTrajectory` does,
and :func:`compiled_manifold_target` builds the spec of a hand moving through waypoints in the
parameters of a built-in curve or surface (``vfix.scenarios``' ``ManifoldWaypoints``).
"""

from __future__ import annotations

import bisect
import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Any, Literal, NamedTuple

import numpy as np
from numba import njit

from vfix._jit import python_function
from vfix._validate import as_array, as_finite_float, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError
from vfix.geometry import kernels as gk

__all__ = [
    "CircleTrajectory",
    "CompiledTarget",
    "ConstantTarget",
    "FunctionTrajectory",
    "Profile",
    "Trajectory",
    "WaypointTrajectory",
    "compiled_manifold_target",
    "flat_evaluator",
]

Profile = Literal["minimum_jerk", "linear"]
_PROFILES = ("minimum_jerk", "linear")


def _profile_sv(profile: str, tau: float) -> tuple[float, float]:
    """Progress s(τ) ∈ [0, 1] and ds/dτ of a rest-to-rest profile, τ clipped to [0, 1]."""
    if tau <= 0.0:
        return 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0
    if profile == "linear":
        return tau, 1.0
    t2 = tau * tau
    t3 = t2 * tau
    s = t3 * (10.0 - 15.0 * tau + 6.0 * t2)
    ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2)
    return s, ds


def _overrides_evaluation(cls: type, base: type) -> bool:
    """True if ``cls`` redefines ``evaluate`` or ``evaluate_flat`` of ``base`` (then a compiled
    description of ``base`` would not describe it)."""
    names = ("evaluate", "evaluate_flat")
    return any(getattr(cls, name) is not getattr(base, name) for name in names)


def _defining_class(cls: type, name: str) -> type:
    return next(c for c in cls.__mro__ if name in c.__dict__)


def flat_evaluator(
    traj: Trajectory,
) -> Callable[[float], tuple[float, float, float, float, float, float]]:
    """``traj.evaluate_flat``, unless a subclass redefined ``evaluate`` below the class that
    defines ``evaluate_flat`` (then the flat values come from its ``evaluate``)."""
    cls = type(traj)
    if issubclass(_defining_class(cls, "evaluate_flat"), _defining_class(cls, "evaluate")):
        return traj.evaluate_flat
    return functools.partial(Trajectory.evaluate_flat, traj)


def _check_profile(profile: str, allowed: Sequence[str] = _PROFILES) -> str:
    if profile not in allowed:
        raise ConfigurationError(
            f"profile must be one of {list(allowed)}, got {profile!r}",
            name="profile",
            value=profile,
        )
    return profile


class Trajectory(ABC):
    """A hand target p(t) (3,) [m] with velocity ṗ(t) (3,) [m/s], world axes.

    Subclasses implement :meth:`evaluate`; ``duration`` is the time [s] after which the target
    stays still (``math.inf`` for unbounded ones).
    """

    duration: float = math.inf
    compiled: CompiledTarget | None = None
    """The trajectory as compiled code sees it (None: only through :meth:`evaluate_flat`). Set
    by the built-in trajectories only when ``evaluate``/``evaluate_flat`` are not overridden by
    a subclass."""

    @abstractmethod
    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(p, v)``: target position (3,) [m] and velocity (3,) [m/s] at time t [s]."""

    def evaluate_flat(self, t: float) -> tuple[float, float, float, float, float, float]:
        """``(p_x, p_y, p_z, v_x, v_y, v_z)`` at time t [s]: :meth:`evaluate` as plain floats.

        The hot path of :class:`vfix.sim.operators.HandOperator` (one call per control sample).
        The default converts :meth:`evaluate`; the built-in trajectories compute it directly
        (same values, bit for bit).
        """
        p, v = self.evaluate(t)
        px, py, pz = np.asarray(p, dtype=np.float64).reshape(3).tolist()
        vx, vy, vz = np.asarray(v, dtype=np.float64).reshape(3).tolist()
        return px, py, pz, vx, vy, vz

    def position(self, t: float) -> np.ndarray:
        """Target position p(t), (3,) [m]."""
        return self.evaluate(t)[0]

    def velocity(self, t: float) -> np.ndarray:
        """Target velocity ṗ(t), (3,) [m/s]."""
        return self.evaluate(t)[1]


class ConstantTarget(Trajectory):
    """A fixed hand target: p(t) = point, ṗ(t) = 0.

    Args:
        point: target position (3,) [m], world frame.
    """

    duration = 0.0

    def __init__(self, point: Any) -> None:
        self._p = as_vector(point, "point", 3)
        self._zero = np.zeros(3)
        self._flat = (*self._p.tolist(), 0.0, 0.0, 0.0)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(point, 0)``."""
        return self._p.copy(), self._zero.copy()

    def evaluate_flat(self, t: float) -> tuple[float, float, float, float, float, float]:
        """``(*point, 0, 0, 0)``."""
        return self._flat


class WaypointTrajectory(Trajectory):
    """Straight segments through waypoints, rest-to-rest on each segment.

    The target leaves ``points[0]`` at ``start_time`` and reaches ``points[i]`` at ``times[i]``
    (cumulative segment durations), stopping at every waypoint (velocity zero there with the
    minimum-jerk profile).

    Args:
        points: waypoints (N, 3) [m], N >= 2, world frame.
        speeds: average speed per segment [m/s], scalar or (N-1,); segment duration = length /
            speed (with ``"minimum_jerk"`` the peak speed is 1.875 times this). Exactly one of
            ``speeds`` and ``durations``.
        durations: segment durations [s], scalar or (N-1,), each > 0 (a zero-length segment with
            a duration is a dwell).
        profile: ``"minimum_jerk"`` (default) or ``"linear"``.
        start_time: time [s] at which the first segment starts.

    Raises:
        ConfigurationError: bad shapes, non-positive speeds/durations, or a zero-length segment
            with a speed.
    """

    def __init__(
        self,
        points: Any,
        speeds: Any = None,
        durations: Any = None,
        profile: Profile = "minimum_jerk",
        start_time: float = 0.0,
    ) -> None:
        pts = as_array(points, "points", (None, 3))
        if pts.shape[0] < 2:
            raise ConfigurationError(
                f"points must hold at least 2 waypoints, got shape {pts.shape}",
                name="points",
                value=points,
            )
        if (speeds is None) == (durations is None):
            raise ConfigurationError(
                "give exactly one of speeds and durations, "
                f"got speeds={speeds!r}, durations={durations!r}",
                name="speeds",
                value=speeds,
            )
        self.profile = _check_profile(profile)
        n_seg = pts.shape[0] - 1
        lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if speeds is not None:
            spd = np.broadcast_to(np.asarray(speeds, dtype=np.float64), (n_seg,)).copy()
            if not np.all(np.isfinite(spd)) or np.any(spd <= 0.0):
                raise ConfigurationError(
                    f"speeds must be finite and > 0, got {speeds!r}", name="speeds", value=speeds
                )
            if np.any(lengths <= 0.0):
                raise ConfigurationError(
                    "a zero-length segment needs a duration, not a speed; segment lengths "
                    f"{lengths.tolist()}",
                    name="points",
                    value=points,
                )
            durs = lengths / spd
        else:
            try:
                durs = np.broadcast_to(np.asarray(durations, dtype=np.float64), (n_seg,)).copy()
            except ValueError as exc:
                raise ConfigurationError(
                    f"durations must be a scalar or have shape ({n_seg},), got {durations!r}",
                    name="durations",
                    value=durations,
                ) from exc
            if not np.all(np.isfinite(durs)) or np.any(durs <= 0.0):
                raise ConfigurationError(
                    f"durations must be finite and > 0, got {durations!r}",
                    name="durations",
                    value=durations,
                )
        self.start_time = as_finite_float(start_time, "start_time")
        self.points = pts
        self.segment_durations = durs
        self.times = self.start_time + np.concatenate(([0.0], np.cumsum(durs)))
        self.duration = float(self.times[-1])
        self._times = self.times.tolist()
        deltas = pts[1:] - pts[:-1]
        self._starts = [tuple(pts[i].tolist()) for i in range(n_seg)]
        self._deltas = [tuple(deltas[i].tolist()) for i in range(n_seg)]
        self._first = (*pts[0].tolist(), 0.0, 0.0, 0.0)
        self._last = (*pts[-1].tolist(), 0.0, 0.0, 0.0)
        self._linear = self.profile == "linear"
        # packed for the compiled manifold targets: n_seg, linear, times, points, deltas
        self._packed = np.concatenate(
            ([n_seg, 1.0 if self._linear else 0.0], self.times, pts.ravel(), deltas.ravel())
        )
        if not _overrides_evaluation(type(self), WaypointTrajectory):
            self.compiled = CompiledTarget(TARGET_WAYPOINTS, (self._packed,))

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(p, v)`` at time t [s]: (3,) [m], (3,) [m/s]."""
        f = WaypointTrajectory.evaluate_flat(self, t)
        return np.array(f[:3]), np.array(f[3:])

    def evaluate_flat(self, t: float) -> tuple[float, float, float, float, float, float]:
        """``(p_x, p_y, p_z, v_x, v_y, v_z)`` at time t [s] (see :meth:`evaluate`)."""
        times = self._times
        if t <= times[0]:
            return self._first
        if t >= times[-1]:
            return self._last
        i = bisect.bisect_right(times, t) - 1
        T = times[i + 1] - times[i]
        tau = (t - times[i]) / T
        # _profile_sv inlined (τ is in (0, 1) here up to rounding)
        if tau <= 0.0:
            s = ds = 0.0
        elif tau >= 1.0:
            s, ds = 1.0, 0.0
        elif self._linear:
            s, ds = tau, 1.0
        else:
            t2 = tau * tau
            s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
            ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2)
        ax, ay, az = self._starts[i]
        dx, dy, dz = self._deltas[i]
        r = ds / T
        return ax + s * dx, ay + s * dy, az + s * dz, r * dx, r * dy, r * dz


class FunctionTrajectory(Trajectory):
    """A target given by a function p = fn(t) (3,) [m].

    Args:
        fn: callable t [s] -> position (3,) [m].
        velocity_fn: callable t -> velocity (3,) [m/s]; if None, a central difference of ``fn``
            with step ``fd_step`` is used.
        duration: informational end time [s] (``math.inf`` by default).
        fd_step: finite-difference step [s] (> 0).
    """

    def __init__(
        self,
        fn: Callable[[float], Any],
        velocity_fn: Callable[[float], Any] | None = None,
        duration: float = math.inf,
        fd_step: float = 1e-6,
    ) -> None:
        if not callable(fn):
            raise ConfigurationError(f"fn must be callable, got {fn!r}", name="fn", value=fn)
        if velocity_fn is not None and not callable(velocity_fn):
            raise ConfigurationError(
                f"velocity_fn must be callable or None, got {velocity_fn!r}",
                name="velocity_fn",
                value=velocity_fn,
            )
        self._fn = fn
        self._vfn = velocity_fn
        self.duration = float(duration)
        self._h = as_positive(fd_step, "fd_step")

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(fn(t), velocity)`` at time t [s]."""
        p = np.asarray(self._fn(t), dtype=np.float64).reshape(3)
        if self._vfn is not None:
            v = np.asarray(self._vfn(t), dtype=np.float64).reshape(3)
        else:
            h = self._h
            v = (
                np.asarray(self._fn(t + h), dtype=np.float64).reshape(3)
                - np.asarray(self._fn(t - h), dtype=np.float64).reshape(3)
            ) / (2.0 * h)
        return p, v


class CircleTrajectory(Trajectory):
    """A circular arc p = c + r (cos φ u + sin φ w), φ(t) = φ0 + angle · s(t) / L.

    The plane is spanned by u (``reference_axis`` projected into the plane orthogonal to
    ``normal``; default world x, or world y if the normal is along x) and w = n × u, so a positive
    ``angle`` turns counter-clockwise about ``normal``.

    Speed profile along the arc (length L = r |angle|):

    * ``"minimum_jerk"`` / ``"linear"``: rest-to-rest over ``duration``, or over L / ``speed``
      if only ``speed`` (average speed) is given;
    * ``"trapezoid"``: cruise at ``speed`` [m/s] with cosine ramps of ``ramp_time`` [s] at both
      ends (each ramp covers speed·ramp_time/2); total duration L/speed + ramp_time.

    Args:
        center: circle centre (3,) [m].
        radius: r > 0 [m].
        normal: plane normal (3,), normalized internally.
        start_angle: φ0 [rad] measured from u.
        angle: signed arc angle [rad] (default one revolution, 2π).
        duration: [s], for ``"minimum_jerk"``/``"linear"``.
        speed: [m/s] (> 0), cruise speed (``"trapezoid"``) or average speed.
        ramp_time: [s] (``"trapezoid"`` only).
        profile: ``"minimum_jerk"`` (default), ``"linear"`` or ``"trapezoid"``.
        start_time: [s].
        reference_axis: (3,) direction of φ = 0 before projection into the plane.
    """

    def __init__(
        self,
        center: Any,
        radius: float,
        *,
        normal: Any = (0.0, 0.0, 1.0),
        start_angle: float = 0.0,
        angle: float = 2.0 * math.pi,
        duration: float | None = None,
        speed: float | None = None,
        ramp_time: float = 0.0,
        profile: Literal["minimum_jerk", "linear", "trapezoid"] = "minimum_jerk",
        start_time: float = 0.0,
        reference_axis: Any = None,
    ) -> None:
        self.center = as_vector(center, "center", 3)
        self.radius = as_positive(radius, "radius")
        n = as_vector(normal, "normal", 3)
        nn = float(np.linalg.norm(n))
        if nn < 1e-12:
            raise ConfigurationError(f"normal must be non-zero, got {normal!r}", name="normal")
        n = n / nn
        if reference_axis is None:
            ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        else:
            ref = as_vector(reference_axis, "reference_axis", 3)
        u = ref - float(ref @ n) * n
        un = float(np.linalg.norm(u))
        if un < 1e-9:
            raise ConfigurationError(
                f"reference_axis must not be parallel to normal, got {reference_axis!r}",
                name="reference_axis",
                value=reference_axis,
            )
        self.normal = n
        self.u = u / un
        self.w = np.cross(n, self.u)
        self.start_angle = as_finite_float(start_angle, "start_angle")
        self.angle = as_finite_float(angle, "angle")
        if self.angle == 0.0:
            raise ConfigurationError("angle must be non-zero, got 0.0", name="angle", value=angle)
        self.profile = _check_profile(profile, (*_PROFILES, "trapezoid"))
        self.start_time = as_finite_float(start_time, "start_time")
        self.length = self.radius * abs(self.angle)
        self.ramp_time = as_nonnegative(ramp_time, "ramp_time")
        if self.profile == "trapezoid":
            if speed is None:
                raise ConfigurationError(
                    "profile 'trapezoid' needs speed", name="speed", value=speed
                )
            self.speed = as_positive(speed, "speed")
            if self.speed * self.ramp_time > self.length:
                raise ConfigurationError(
                    f"ramps too long: speed*ramp_time = {self.speed * self.ramp_time} m exceeds "
                    f"the arc length {self.length} m",
                    name="ramp_time",
                    value=ramp_time,
                )
            self._T = self.length / self.speed + self.ramp_time
        else:
            if (duration is None) == (speed is None):
                raise ConfigurationError(
                    f"give exactly one of duration and speed for profile {profile!r}, "
                    f"got duration={duration!r}, speed={speed!r}",
                    name="duration",
                    value=duration,
                )
            if duration is not None:
                self._T = as_positive(duration, "duration")
            else:
                self._T = self.length / as_positive(speed, "speed")
            self.speed = self.length / self._T
        self.duration = self.start_time + self._T
        self._c = tuple(self.center.tolist())
        self._u = tuple(self.u.tolist())
        self._w = tuple(self.w.tolist())

    def _arc(self, t: float) -> tuple[float, float]:
        """Arc progress fraction λ ∈ [0, 1] and dλ/dt [1/s] at time t."""
        tl = t - self.start_time
        T = self._T
        if tl <= 0.0:
            return 0.0, 0.0
        if tl >= T:
            return 1.0, 0.0
        if self.profile != "trapezoid":
            s, ds = _profile_sv(self.profile, tl / T)
            return s, ds / T
        v, Tr, L = self.speed, self.ramp_time, self.length
        if Tr > 0.0 and tl < Tr:  # v(t) = v (1 - cos(π t/Tr)) / 2
            dist = 0.5 * v * (tl - Tr / math.pi * math.sin(math.pi * tl / Tr))
            vel = 0.5 * v * (1.0 - math.cos(math.pi * tl / Tr))
        elif Tr > 0.0 and tl > T - Tr:
            tr = T - tl
            dist = L - 0.5 * v * (tr - Tr / math.pi * math.sin(math.pi * tr / Tr))
            vel = 0.5 * v * (1.0 - math.cos(math.pi * tr / Tr))
        else:
            dist = 0.5 * v * Tr + v * (tl - Tr)
            vel = v
        return dist / L, vel / L

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(p, v)`` at time t [s]: (3,) [m], (3,) [m/s]."""
        f = CircleTrajectory.evaluate_flat(self, t)
        return np.array(f[:3]), np.array(f[3:])

    def evaluate_flat(self, t: float) -> tuple[float, float, float, float, float, float]:
        """``(p_x, p_y, p_z, v_x, v_y, v_z)`` at time t [s] (see :meth:`evaluate`)."""
        lam, dlam = self._arc(t)
        phi = self.start_angle + self.angle * lam
        r = self.radius
        c, s = r * math.cos(phi), r * math.sin(phi)
        dphi = self.angle * dlam
        cx, cy, cz = self._c
        ux, uy, uz = self._u
        wx, wy, wz = self._w
        return (
            cx + c * ux + s * wx,
            cy + c * uy + s * wy,
            cz + c * uz + s * wz,
            dphi * (c * wx - s * ux),
            dphi * (c * wy - s * uy),
            dphi * (c * wz - s * uz),
        )

    def angle_at(self, t: float) -> float:
        """φ(t) [rad]."""
        return self.start_angle + self.angle * self._arc(t)[0]


# ----------------------------------------------------------------------------- compiled targets
TARGET_WAYPOINTS = 0
TARGET_CURVE = 1
TARGET_SURFACE = 2


class CompiledTarget(NamedTuple):
    """A hand target as compiled code evaluates it (:meth:`flat`, the hand model's kernels).

    Attributes:
        kind: ``TARGET_WAYPOINTS`` (args: ``(tw,)``, the packed waypoint trajectory),
            ``TARGET_CURVE`` (args: ``(par, knots, coef, tw, kind, closed, lo, hi)``: a
            built-in curve's kernel arrays and θ(t) in tw's first coordinate) or
            ``TARGET_SURFACE`` (args: ``(prm, kind, tw)``: a built-in surface, θ(t) in tw's
            first two coordinates).
        args: the kernel arguments before t.
    """

    kind: int
    args: tuple[Any, ...]

    def flat(self) -> Callable[[float], tuple[float, float, float, float, float, float]]:
        """The compiled t [s] -> ``(p_x, p_y, p_z, v_x, v_y, v_z)`` [m, m/s]."""
        fn = {TARGET_WAYPOINTS: _waypoints_target, TARGET_CURVE: _curve_target}.get(
            self.kind, _surface_target
        )
        return functools.partial(fn, *self.args)


@njit(cache=True, inline="always")
def _param_state(tw, t, dim):
    """θ(t) and θ̇(t) of a packed :class:`WaypointTrajectory` (``_packed``), first ``dim`` axes.

    The same floating-point operations as :meth:`WaypointTrajectory.evaluate_flat`; returns
    (θ (3,), θ̇ (3,)) as two small arrays.
    """
    n = int(tw[0])
    times = tw[2 : n + 3]
    a0 = n + 3
    d0 = a0 + 3 * (n + 1)
    th = np.zeros(3)
    dth = np.zeros(3)
    if t <= times[0]:
        for c in range(dim):
            th[c] = tw[a0 + c]
        return th, dth
    if t >= times[n]:
        for c in range(dim):
            th[c] = tw[a0 + 3 * n + c]
        return th, dth
    # bisect_right(times, t) - 1: the last i with times[i] <= t
    lo = 0
    hi = n + 1
    while lo < hi:
        mid = (lo + hi) // 2
        if t < times[mid]:
            hi = mid
        else:
            lo = mid + 1
    i = lo - 1
    T = times[i + 1] - times[i]
    tau = (t - times[i]) / T
    if tau <= 0.0:
        s = 0.0
        ds = 0.0
    elif tau >= 1.0:
        s = 1.0
        ds = 0.0
    elif tw[1] != 0.0:
        s = tau
        ds = 1.0
    else:
        t2 = tau * tau
        s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
        ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2)
    r = ds / T
    for c in range(dim):
        dc = tw[d0 + 3 * i + c]
        th[c] = tw[a0 + 3 * i + c] + s * dc
        dth[c] = r * dc
    return th, dth


@njit(cache=True)
def _waypoints_target(tw, t):
    """:meth:`WaypointTrajectory.evaluate_flat` compiled: 6 floats."""
    p, v = _param_state(tw, t, 3)
    return p[0], p[1], p[2], v[0], v[1], v[2]


@njit(cache=True)
def _curve_target(par, knots, coef, tw, kind, closed, lo, hi, t):
    """(σ(θ(t)), σ'(θ(t)) θ̇(t)) as 6 floats for a built-in curve (``gk.curve_arrays``)."""
    th, dth = _param_state(tw, t, 1)
    d = np.empty((4, 3))
    gk.curve_derivs_into(kind, par, knots, coef, closed, lo, hi, th[0], d)
    w = dth[0]
    return d[0, 0], d[0, 1], d[0, 2], d[1, 0] * w, d[1, 1] * w, d[1, 2] * w


@njit(cache=True)
def _surface_target(prm, kind, tw, t):
    """(σ(θ(t)), Σ θ̇(t)) as 6 floats for a built-in surface (``gk.surface_arrays``)."""
    th, dth = _param_state(tw, t, 2)
    jet = np.empty((15, 3))
    wk = np.empty(gk.SURFACE_WK_SIZE)
    # order 3 as Surface.derivatives; int64, not a literal: the signature the kernels use
    gk.surface_eval_jet(prm, kind, th[0], th[1], np.int64(3), jet, wk)
    a = dth[0]
    b = dth[1]
    return (
        jet[0, 0],
        jet[0, 1],
        jet[0, 2],
        a * jet[1, 0] + b * jet[2, 0],
        a * jet[1, 1] + b * jet[2, 1],
        a * jet[1, 2] + b * jet[2, 2],
    )


def compiled_manifold_target(manifold: Any, param: WaypointTrajectory) -> CompiledTarget | None:
    """Compiled hand target σ(θ(t)), σ̇ on a built-in curve or surface, or None.

    θ(t) is ``param`` (a :class:`WaypointTrajectory` whose first k coordinates are the manifold
    parameters θ); the target is p = σ(θ(t)) [m] and v = σ_θ θ̇(t) [m/s]: for a curve the same
    floating-point operations as ``curve.derivatives`` and ``param.evaluate`` (bit for bit), for
    a surface v = θ̇1 σ_θ1 + θ̇2 σ_θ2 summed in this order (numpy's BLAS may round the
    product differently, within an ulp). Returns None for geometry that is not backed by the
    compiled kernels (user subclasses written in Python): use ``manifold.derivatives`` then.
    """
    tw = np.ascontiguousarray(param._packed, dtype=np.float64)
    curve = gk.curve_arrays(manifold)
    if curve is not None:
        # the curve's arrays unpacked once here (views into its packed data; unpacking inside
        # the kernel would cost a few reshapes per call)
        c = python_function(gk.curve_unpack)(*curve)
        args = (c.par, c.knots, c.coef, tw, int(c.kind), bool(c.closed), float(c.lo), float(c.hi))
        return CompiledTarget(TARGET_CURVE, args)
    surface = gk.surface_arrays(manifold)
    if surface is not None:
        prm, kind, _bounds = surface
        return CompiledTarget(TARGET_SURFACE, (prm, kind, tw))
    return None
