"""The linear hand model: a spring-damper pulling the tool towards a moving target.

The usual hand model of haptics (e.g. Abbott & Okamura, the paper's ref. [9]):
f = K_h (p_d(t) − p) + D_h (ṗ_d(t) − v), an optional rotational spring-damper, force
saturation and seeded tremor noise (:mod:`vfix.sim.operators.noise`), all in one ``@njit``
kernel call per sample on the hand's named record (:func:`hand_dtype`). A hand target with a
compiled description (``Trajectory.compiled``: waypoints, the scenarios' manifold waypoints on
the built-in curves and surfaces) is evaluated inside the kernel, any other comes as six floats from
``Trajectory.evaluate_flat``. The results equal the plain numpy formulas of the docstrings bit
for bit, except where numpy went through BLAS (R_d Rᵀ, ‖m‖), which may round a sum
differently by an ulp.
"""

from __future__ import annotations

import enum
import functools
import math
from typing import Any

import numpy as np
from numba import njit

from vfix._validate import as_finite_float, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError
from vfix.geometry.primitives import t_mat, t_rotvec
from vfix.sim import trajectory as tj
from vfix.sim.operators.base import Operator, Vec
from vfix.sim.operators.noise import NOISE_BLOCK, _Noise, _noise_draw, noise_dtype
from vfix.sim.trajectory import ConstantTarget, Trajectory

__all__ = ["HandOperator", "HandStatus", "hand_dtype", "rotation_vector"]


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis · angle) of a rotation matrix, (3,) [rad], angle in [0, π]
    (:func:`vfix.geometry.primitives.t_rotvec`).

    Args:
        R: rotation matrix (3, 3).
    """
    return np.array(_rotvec(np.ascontiguousarray(R, dtype=np.float64)))


_F8, _I8 = np.float64, np.int64


@functools.cache
def hand_dtype() -> np.dtype:
    """The hand model's record (shape (1,) array; the kernels read it by name).

    Gains and saturations are set at construction, ``hold``/``R_d`` at ``reset`` or on the
    first call, ``noise`` is the tremor generator's record (:func:`~vfix.sim.operators.noise.
    noise_dtype`, unused when ``noise_on`` is 0).
    """
    return np.dtype(
        [
            ("K", _F8, (3,)),  # translational stiffness K_h per world axis [N/m]
            ("D", _F8, (3,)),  # translational damping D_h [N s/m]
            ("K_r", _F8, (3,)),  # rotational stiffness K_r [N m/rad]
            ("D_r", _F8, (3,)),  # rotational damping D_r [N m s/rad]
            ("max_force", _F8),  # saturation of ‖f‖ [N] (inf: none)
            ("max_torque", _F8),  # saturation of ‖m‖ [N m] (inf: none)
            ("rot", _I8),  # 1: the rotational spring-damper acts
            ("hold", _I8),  # 1: R_d holds the target orientation (0: capture it next call)
            ("R_d", _F8, (3, 3)),  # target orientation R_d (tool-to-world)
            ("noise_on", _I8),  # 1: tremor noise is added to the force
            ("noise", noise_dtype()),  # the tremor generator's state
        ]
    )


class HandStatus(enum.IntEnum):
    """What a hand kernel returns."""

    OK = 0  # the wrench was added
    REFILL = 1  # the wrench was added and the noise block is used up (refill it)
    BAD_INPUT = -1  # an input was too short: nothing computed


_OK, _REFILL, _BAD_INPUT = int(HandStatus.OK), int(HandStatus.REFILL), int(HandStatus.BAD_INPUT)


@njit(cache=True, inline="always")
def _rotvec(M):
    """:func:`vfix.geometry.primitives.t_rotvec` of M (3, 3) as 3 floats."""
    return t_rotvec(t_mat(M))


@njit(cache=True, inline="always")
def _saturate(x, y, z, limit):
    """(x, y, z) scaled to the norm ``limit`` if longer (limit = inf: unchanged)."""
    if limit < math.inf:
        n = math.sqrt(x * x + y * y + z * z)
        if n > limit:
            sc = limit / n
            return x * sc, y * sc, z * sc
    return x, y, z


@njit(cache=True, inline="always")
def _hand_core(ws, p, R, v, omega, out, pdx, pdy, pdz, vdx, vdy, vdz):
    """out (6,) += the HandOperator wrench for the target (p_d, ṗ_d).

    ``ws`` is the hand record (:func:`hand_dtype`, shape (1,)). Returns a :class:`HandStatus`
    code: OK, REFILL when the noise block is used up (the caller refills it), or BAD_INPUT
    (nothing computed) if an input is too short.
    """
    if p.shape[0] < 3 or v.shape[0] < 3 or omega.shape[0] < 3 or out.shape[0] < 6:
        return _BAD_INPUT
    if R.shape[0] < 3 or R.shape[1] < 3:
        return _BAD_INPUT
    h = ws[0]
    K = h.K
    D = h.D
    fx = K[0] * (pdx - p[0]) + D[0] * (vdx - v[0])
    fy = K[1] * (pdy - p[1]) + D[1] * (vdy - v[1])
    fz = K[2] * (pdz - p[2]) + D[2] * (vdz - v[2])
    status = _OK
    if h.noise_on != 0:
        nz = h.noise
        n0, n1, n2 = _noise_draw(nz)
        fx = fx + n0
        fy = fy + n1
        fz = fz + n2
        if nz.k >= NOISE_BLOCK:
            status = _REFILL
    fx, fy, fz = _saturate(fx, fy, fz, h.max_force)
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    rot = h.rot != 0
    if rot:
        Rd = h.R_d
        if h.hold == 0:  # hold the first seen orientation
            for i in range(3):
                for j in range(3):
                    Rd[i, j] = R[i, j]
            h.hold = 1
        M = np.empty((3, 3))  # R_d Rᵀ
        for i in range(3):
            for j in range(3):
                M[i, j] = Rd[i, 0] * R[j, 0] + Rd[i, 1] * R[j, 1] + Rd[i, 2] * R[j, 2]
        r0, r1, r2 = _rotvec(M)
        Kr = h.K_r
        Dr = h.D_r
        m0 = Kr[0] * r0 - Dr[0] * omega[0]
        m1 = Kr[1] * r1 - Dr[1] * omega[1]
        m2 = Kr[2] * r2 - Dr[2] * omega[2]
        m0, m1, m2 = _saturate(m0, m1, m2, h.max_torque)
    out[0] += fx
    out[1] += fy
    out[2] += fz
    if rot:
        out[3] += m0
        out[4] += m1
        out[5] += m2
    return status


@njit(cache=True)
def _hand_flat(ws, p, R, v, omega, out, pdx, pdy, pdz, vdx, vdy, vdz):
    """The hand wrench for a target given as 6 floats (any trajectory)."""
    return _hand_core(ws, p, R, v, omega, out, pdx, pdy, pdz, vdx, vdy, vdz)


@njit(cache=True)
def _hand_waypoints(ws, tw, p, R, v, omega, out, t):
    """The hand wrench with a :class:`WaypointTrajectory` target evaluated in the kernel."""
    pdx, pdy, pdz, vdx, vdy, vdz = tj._waypoints_target(tw, t)
    return _hand_core(ws, p, R, v, omega, out, pdx, pdy, pdz, vdx, vdy, vdz)


@njit(cache=True)
def _hand_curve(ws, par, knots, coef, tw, kind, closed, lo, hi, p, R, v, omega, out, t):
    """The hand wrench with a compiled curve target (``TARGET_CURVE``) evaluated in the kernel."""
    pdx, pdy, pdz, vdx, vdy, vdz = tj._curve_target(par, knots, coef, tw, kind, closed, lo, hi, t)
    return _hand_core(ws, p, R, v, omega, out, pdx, pdy, pdz, vdx, vdy, vdz)


@njit(cache=True)
def _hand_surface(ws, prm, kind, tw, p, R, v, omega, out, t):
    """The hand wrench with a compiled surface target (``TARGET_SURFACE``) in the kernel."""
    pdx, pdy, pdz, vdx, vdy, vdz = tj._surface_target(prm, kind, tw, t)
    return _hand_core(ws, p, R, v, omega, out, pdx, pdy, pdz, vdx, vdy, vdz)


class HandOperator(Operator):
    """Linear hand model: a spring-damper pulling the TCP towards a moving target.

    Force (world axes, diagonal gains):
    f = K_h (p_d(t) − p) + D_h (ṗ_d(t) − v) + n(t), saturated to ‖f‖ <= ``max_force``;
    moment (if ``rot_stiffness`` or ``rot_damping`` > 0):
    m = K_r · rotvec(R_d Rᵀ) − D_r ω, saturated to ‖m‖ <= ``max_torque``, where R_d is
    ``rot_target`` or, if that is None, the orientation the tool had at the first call after
    ``reset()`` (the hand holds its grip orientation).

    Everything runs in one compiled kernel per call; a target with a compiled description
    (``target.compiled``, e.g. :class:`~vfix.sim.trajectory.WaypointTrajectory` or the
    scenarios' manifold waypoints) is evaluated inside it, any other through
    ``target.evaluate_flat(t)``. Gains, saturations and ``rot_target`` are read at
    construction.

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
        noise_dt = as_positive(noise_dt, "noise_dt")
        self.start_time = as_finite_float(start_time, "start_time")
        self._rot_on = bool(np.any(self.rot_stiffness > 0.0) or np.any(self.rot_damping > 0.0))
        ws = np.zeros(1, dtype=hand_dtype())
        h = self._h = ws.view(np.recarray)[0]
        self._noise = None
        if std > 0.0:
            self._noise = _Noise(std, cutoff, noise_dt, seed, buf=ws["noise"])
            h.noise_on = 1
        h.K[:] = self.stiffness
        h.D[:] = self.damping
        h.K_r[:] = self.rot_stiffness
        h.D_r[:] = self.rot_damping
        h.max_force = math.inf if self.max_force is None else self.max_force
        h.max_torque = math.inf if self.max_torque is None else self.max_torque
        h.rot = 1 if self._rot_on else 0
        self._ws = ws
        self.target = target
        self.reset()

    @property
    def target(self) -> Trajectory:
        """The hand target (a :class:`~vfix.sim.trajectory.Trajectory`; a point (3,) [m] is
        wrapped in a :class:`~vfix.sim.trajectory.ConstantTarget` on assignment)."""
        return self._target

    @target.setter
    def target(self, target: Trajectory | Any) -> None:
        self._target = target if isinstance(target, Trajectory) else ConstantTarget(target)
        self._flat = tj.flat_evaluator(self._target)
        # the kernel with the target evaluated inside, its leading arguments bound:
        # call(p, R, v, omega, acc, t); None: the target through evaluate_flat
        spec = self._target.compiled
        kernels = {
            tj.TARGET_WAYPOINTS: _hand_waypoints,
            tj.TARGET_CURVE: _hand_curve,
            tj.TARGET_SURFACE: _hand_surface,
        }
        self._call = None
        if spec is not None and spec.kind in kernels:
            self._call = functools.partial(kernels[spec.kind], self._ws, *spec.args)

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

    @property
    def _R_hold(self) -> np.ndarray | None:
        """The held grip orientation R_d (3, 3), or None (not captured yet, or ``rot_target``)."""
        if self.rot_target is not None or self._h.hold == 0:
            return None
        return self._h.R_d.copy()

    def reset(self) -> None:
        """Forget the held orientation and restart the noise generator."""
        h = self._h
        if self.rot_target is not None:
            h.R_d[:] = self.rot_target
            h.hold = 1
        else:
            h.hold = 0
        if self._noise is not None:
            self._noise.reset()

    def add_wrench(self, t: float, p: Vec, R: Vec, v: Vec, omega: Vec, acc: Vec) -> None:
        """acc (6,) += the hand wrench [N, Nm], world axes about the TCP (class docstring)."""
        if t < self.start_time:
            return
        call = self._call
        if call is not None:
            code = call(p, R, v, omega, acc, t)
        else:
            code = _hand_flat(self._ws, p, R, v, omega, acc, *self._flat(t))
        if code:
            self._after_kernel(code, p, R, v, omega)

    def _after_kernel(self, code: int, p: Any, R: Any, v: Any, omega: Any) -> None:
        """Refill the noise block (``HandStatus.REFILL``) or raise on inputs the kernel rejected
        (``HandStatus.BAD_INPUT``)."""
        if code == _REFILL:
            self._noise.refill()  # type: ignore[union-attr]
            return
        raise ConfigurationError(
            "HandOperator.wrench needs p (3,), R (3, 3), v (3,), omega (3,), got shapes "
            f"{np.shape(p)}, {np.shape(R)}, {np.shape(v)}, {np.shape(omega)}",
            name="p",
            value=p,
        )
