"""The linear hand model: a spring-damper pulling the tool towards a moving target.

The usual hand model of haptics (e.g. Abbott & Okamura, the paper's ref. [9]):
f = K_h (p_d(t) − p) + D_h (ṗ_d(t) − v), an optional rotational spring-damper, force
saturation and seeded tremor noise (:mod:`vfix.sim.operators.noise`), all in one ``@njit``
kernel call on a packed float64 buffer per sample. A hand target with a compiled description
(``Trajectory.compiled``: waypoints, the scenarios' manifold waypoints on the built-in curves
and surfaces) is evaluated inside the kernel, any other comes as six floats from
``Trajectory.evaluate_flat``. The results equal the plain numpy formulas of the docstrings bit
for bit, except where numpy went through BLAS (R_d Rᵀ, ‖m‖), which may round a sum
differently by an ulp.
"""

from __future__ import annotations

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
from vfix.sim.operators.noise import _N_K, _N_SIZE, NOISE_BLOCK, _Noise, _noise_draw
from vfix.sim.trajectory import ConstantTarget, Trajectory

__all__ = ["HandOperator", "rotation_vector"]


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis · angle) of a rotation matrix, (3,) [rad], angle in [0, π]
    (:func:`vfix.geometry.primitives.t_rotvec`).

    Args:
        R: rotation matrix (3, 3).
    """
    return np.array(_rotvec(np.ascontiguousarray(R, dtype=np.float64)))


# hand buffer: K (3), D (3), K_r (3), D_r (3), max force, max torque, rot on, R_d valid,
# R_d (9, row-major), noise on; then (if on) the noise buffer
_H_K, _H_D, _H_KR, _H_DR, _H_FMAX, _H_MMAX, _H_ROT, _H_HOLD, _H_RD, _H_NOISE, _H_SIZE = (
    0, 3, 6, 9, 12, 13, 14, 15, 16, 25, 26
)  # fmt: skip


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

    Returns 0, 1 when the noise block is used up (the caller refills it), or -1 (nothing
    computed) if an input is too short.
    """
    if p.shape[0] < 3 or v.shape[0] < 3 or omega.shape[0] < 3 or out.shape[0] < 6:
        return -1
    if R.shape[0] < 3 or R.shape[1] < 3:
        return -1
    fx = ws[_H_K] * (pdx - p[0]) + ws[_H_D] * (vdx - v[0])
    fy = ws[_H_K + 1] * (pdy - p[1]) + ws[_H_D + 1] * (vdy - v[1])
    fz = ws[_H_K + 2] * (pdz - p[2]) + ws[_H_D + 2] * (vdz - v[2])
    refill = 0
    if ws[_H_NOISE] != 0.0:
        n0, n1, n2 = _noise_draw(ws, _H_SIZE)
        fx = fx + n0
        fy = fy + n1
        fz = fz + n2
        if ws[_H_SIZE + _N_K] >= NOISE_BLOCK:
            refill = 1
    fx, fy, fz = _saturate(fx, fy, fz, ws[_H_FMAX])
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    rot = ws[_H_ROT] != 0.0
    if rot:
        if ws[_H_HOLD] == 0.0:  # hold the first seen orientation
            for i in range(3):
                for j in range(3):
                    ws[_H_RD + 3 * i + j] = R[i, j]
            ws[_H_HOLD] = 1.0
        M = np.empty((3, 3))  # R_d Rᵀ
        for i in range(3):
            for j in range(3):
                M[i, j] = (
                    ws[_H_RD + 3 * i] * R[j, 0]
                    + ws[_H_RD + 3 * i + 1] * R[j, 1]
                    + ws[_H_RD + 3 * i + 2] * R[j, 2]
                )
        r0, r1, r2 = _rotvec(M)
        m0 = ws[_H_KR] * r0 - ws[_H_DR] * omega[0]
        m1 = ws[_H_KR + 1] * r1 - ws[_H_DR + 1] * omega[1]
        m2 = ws[_H_KR + 2] * r2 - ws[_H_DR + 2] * omega[2]
        m0, m1, m2 = _saturate(m0, m1, m2, ws[_H_MMAX])
    out[0] += fx
    out[1] += fy
    out[2] += fz
    if rot:
        out[3] += m0
        out[4] += m1
        out[5] += m2
    return refill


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
        ws = np.zeros(_H_SIZE + (_N_SIZE if std > 0.0 else 0))
        self._noise = None
        if std > 0.0:
            self._noise = _Noise(std, cutoff, noise_dt, seed, buf=ws[_H_SIZE:])
            ws[_H_NOISE] = 1.0
        ws[_H_K : _H_K + 3] = self.stiffness
        ws[_H_D : _H_D + 3] = self.damping
        ws[_H_KR : _H_KR + 3] = self.rot_stiffness
        ws[_H_DR : _H_DR + 3] = self.rot_damping
        ws[_H_FMAX] = math.inf if self.max_force is None else self.max_force
        ws[_H_MMAX] = math.inf if self.max_torque is None else self.max_torque
        ws[_H_ROT] = 1.0 if self._rot_on else 0.0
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
        if self.rot_target is not None or self._ws[_H_HOLD] == 0.0:
            return None
        return self._ws[_H_RD : _H_RD + 9].reshape(3, 3).copy()

    def reset(self) -> None:
        """Forget the held orientation and restart the noise generator."""
        ws = self._ws
        if self.rot_target is not None:
            ws[_H_RD : _H_RD + 9] = self.rot_target.ravel()
            ws[_H_HOLD] = 1.0
        else:
            ws[_H_HOLD] = 0.0
        if self._noise is not None:
            self._noise.reset()

    def add_wrench(self, t: float, p: Vec, R: Vec, v: Vec, omega: Vec, acc: Vec) -> None:
        """acc (6,) += the hand wrench [N, Nm], world axes about the TCP (class docstring)."""
        if t < self.start_time:
            return
        call = self._call
        if call is not None:
            refill = call(p, R, v, omega, acc, t)
        else:
            refill = _hand_flat(self._ws, p, R, v, omega, acc, *self._flat(t))
        if refill:
            self._after_kernel(refill, p, R, v, omega)

    def _after_kernel(self, code: int, p: Any, R: Any, v: Any, omega: Any) -> None:
        """Refill the noise block (code 1) or raise on inputs the kernel rejected (code -1)."""
        if code > 0:
            self._noise.refill()  # type: ignore[union-attr]
            return
        raise ConfigurationError(
            "HandOperator.wrench needs p (3,), R (3, 3), v (3,), omega (3,), got shapes "
            f"{np.shape(p)}, {np.shape(R)}, {np.shape(v)}, {np.shape(omega)}",
            name="p",
            value=p,
        )
