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

Performance (one call per 1 ms control sample): :class:`HandOperator`, the manifold-frame
:class:`ScriptedPush` on the built-in curves and surfaces and the noise each run in one
``@njit`` kernel call on a packed float64 buffer; a hand target with a compiled description
(``Trajectory.compiled``: waypoints, the scenarios' manifold waypoints) is evaluated inside the
hand's kernel, any other comes as six floats from ``Trajectory.evaluate_flat``. Tremor noise is
drawn in blocks of ``NOISE_BLOCK`` samples (numpy's generator fills a block with the same
stream as per-sample draws, so a seed gives the same sequence); :class:`CompositeOperator`
sums its members into one buffer. The results equal the plain numpy formulas of the
docstrings bit for bit, except where numpy went through BLAS (R_d Rᵀ, ‖m‖, ‖σ_θ1‖, a
manifold-frame direction that is not a single axis), which may round a sum differently by an
ulp.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Iterable
from typing import Any, Literal

import numpy as np
from numba import njit

from vfix._validate import as_finite_float, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError
from vfix.geometry import _curve_kernels as ck
from vfix.geometry import _surface_kernels as sk
from vfix.sim import trajectory as tj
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


# ----------------------------------------------------------------------------- kernels
NOISE_BLOCK = 256
"""Tremor samples drawn per call of the generator (the stream does not depend on it)."""

# noise buffer (offsets from its start): k (next row), a, c = (1 − a)·gain, started, y (3),
# then the block (B, 3)
_N_K, _N_A, _N_C, _N_STARTED, _N_Y, _N_HDR = 0, 1, 2, 3, 4, 8
_N_SIZE = _N_HDR + 3 * NOISE_BLOCK

# hand buffer: K (3), D (3), K_r (3), D_r (3), max force, max torque, rot on, R_d valid,
# R_d (9, row-major), noise on; then (if on) the noise buffer
_H_K, _H_D, _H_KR, _H_DR, _H_FMAX, _H_MMAX, _H_ROT, _H_HOLD, _H_RD, _H_NOISE, _H_SIZE = (
    0, 3, 6, 9, 12, 13, 14, 15, 16, 25, 26
)  # fmt: skip

# push state: θ (2), warm, direction coefficients (3); surfaces add bounds (4), res, jet, wk
_P_TH, _P_WARM, _P_C, _P_BOUNDS, _P_RES = 0, 2, 3, 6, 10
_P_JET = _P_RES + sk.RES_SIZE
_P_WK = _P_JET + 45
_P_SIZE_SURFACE = _P_WK + sk.WK_SIZE
_P_SIZE = 6
_PUSH_WORLD, _PUSH_CURVE, _PUSH_SURFACE, _PUSH_PY = 0, 1, 2, 3


@njit(cache=True, inline="always")
def _noise_draw(buf, o):
    """Next tremor sample (3 floats) from the noise buffer at offset o; advances the filter."""
    k = int(buf[o + _N_K])
    if k >= NOISE_BLOCK:  # memory safety only: the callers refill when the block is used up
        k = 0
    j = o + _N_HDR + 3 * k
    x0 = buf[j]
    x1 = buf[j + 1]
    x2 = buf[j + 2]
    buf[o + _N_K] = k + 1
    a = buf[o + _N_A]
    if a == 0.0:
        return x0, x1, x2
    y = o + _N_Y
    if buf[o + _N_STARTED] == 0.0:  # start in the stationary distribution
        buf[o + _N_STARTED] = 1.0
        y0, y1, y2 = x0, x1, x2
    else:
        c = buf[o + _N_C]
        y0 = a * buf[y] + c * x0
        y1 = a * buf[y + 1] + c * x1
        y2 = a * buf[y + 2] + c * x2
    buf[y] = y0
    buf[y + 1] = y1
    buf[y + 2] = y2
    return y0, y1, y2


@njit(cache=True)
def _noise_into(buf, out, acc):
    """out[0:3] (+)= next tremor sample; returns True when the block is used up."""
    n0, n1, n2 = _noise_draw(buf, 0)
    if acc:
        out[0] += n0
        out[1] += n1
        out[2] += n2
    else:
        out[0] = n0
        out[1] = n1
        out[2] = n2
    return buf[_N_K] >= NOISE_BLOCK


@njit(cache=True, inline="always")
def _rotvec(M):
    """:func:`rotation_vector` of M (3, 3) as 3 floats (the same operations)."""
    c = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    c = c if c > -1.0 else -1.0  # Python's max(-1.0, c) / min(1.0, c), NaN included
    c = c if c < 1.0 else 1.0
    angle = math.acos(c)
    w0 = M[2, 1] - M[1, 2]
    w1 = M[0, 2] - M[2, 0]
    w2 = M[1, 0] - M[0, 1]
    s = math.sin(angle)
    if angle < 1e-6:
        return 0.5 * w0, 0.5 * w1, 0.5 * w2
    if math.pi - angle > 1e-6:
        f = angle / (2.0 * s)
        return f * w0, f * w1, f * w2
    i = 0
    bi = 0.5 * (M[0, 0] + 1.0)
    for j in range(1, 3):
        bj = 0.5 * (M[j, j] + 1.0)
        if bj > bi:
            i = j
            bi = bj
    den = math.sqrt(1e-300 if 1e-300 > bi else bi)
    a0 = 0.5 * (M[0, i] + (1.0 if i == 0 else 0.0)) / den
    a1 = 0.5 * (M[1, i] + (1.0 if i == 1 else 0.0)) / den
    a2 = 0.5 * (M[2, i] + (1.0 if i == 2 else 0.0)) / den
    if a0 * w0 + a1 * w1 + a2 * w2 < 0.0:
        a0, a1, a2 = -a0, -a1, -a2
    return angle * a0, angle * a1, angle * a2


@njit(cache=True, inline="always")
def _hand_core(ws, p, R, v, omega, out, acc, pdx, pdy, pdz, vdx, vdy, vdz):
    """HandOperator wrench into out (6,) (added if ``acc``) for the target (p_d, ṗ_d).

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
    fmax = ws[_H_FMAX]
    if fmax < math.inf:
        nf = math.sqrt(fx * fx + fy * fy + fz * fz)
        if nf > fmax:
            sc = fmax / nf
            fx = fx * sc
            fy = fy * sc
            fz = fz * sc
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
        mmax = ws[_H_MMAX]
        if mmax < math.inf:
            nm = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
            if nm > mmax:
                sc = mmax / nm
                m0 = m0 * sc
                m1 = m1 * sc
                m2 = m2 * sc
    if acc:
        out[0] += fx
        out[1] += fy
        out[2] += fz
        if rot:
            out[3] += m0
            out[4] += m1
            out[5] += m2
    else:
        out[0] = fx
        out[1] = fy
        out[2] = fz
        out[3] = m0
        out[4] = m1
        out[5] = m2
    return refill


@njit(cache=True)
def _hand_flat(ws, p, R, v, omega, out, acc, pdx, pdy, pdz, vdx, vdy, vdz):
    """The hand wrench for a target given as 6 floats (any trajectory)."""
    return _hand_core(ws, p, R, v, omega, out, acc, pdx, pdy, pdz, vdx, vdy, vdz)


@njit(cache=True)
def _hand_waypoints(ws, tw, p, R, v, omega, out, acc, t):
    """The hand wrench with a :class:`WaypointTrajectory` target evaluated in the kernel."""
    pdx, pdy, pdz, vdx, vdy, vdz = tj._waypoints_target(tw, t)
    return _hand_core(ws, p, R, v, omega, out, acc, pdx, pdy, pdz, vdx, vdy, vdz)


@njit(cache=True)
def _hand_curve(ws, par, knots, coef, tw, kind, closed, lo, hi, p, R, v, omega, out, acc, t):
    """The hand wrench with a compiled curve target (``TARGET_CURVE``) evaluated in the kernel."""
    pdx, pdy, pdz, vdx, vdy, vdz = tj._curve_target(par, knots, coef, tw, kind, closed, lo, hi, t)
    return _hand_core(ws, p, R, v, omega, out, acc, pdx, pdy, pdz, vdx, vdy, vdz)


@njit(cache=True)
def _hand_surface(ws, prm, kind, tw, p, R, v, omega, out, acc, t):
    """The hand wrench with a compiled surface target (``TARGET_SURFACE``) in the kernel."""
    pdx, pdy, pdz, vdx, vdy, vdz = tj._surface_target(prm, kind, tw, t)
    return _hand_core(ws, p, R, v, omega, out, acc, pdx, pdy, pdz, vdx, vdy, vdz)


@njit(cache=True)
def _push_out(out, acc, scale, d0, d1, d2):
    if acc:
        out[0] += scale * d0
        out[1] += scale * d1
        out[2] += scale * d2
    else:
        out[0] = scale * d0
        out[1] = scale * d1
        out[2] = scale * d2
        out[3] = 0.0
        out[4] = 0.0
        out[5] = 0.0


@njit(cache=True)
def _push_curve(meta, data, st, p, out, acc, scale):
    """Manifold-frame push on a built-in curve: warm-started closest point (cold on the first
    call), frame (e_∥, e_⊥, e_⋔) there, out[:3] (+)= scale · F c. Returns the status."""
    kind, closed, lo, hi, _t, maxstep, par, knots, coef, fgrid, fcoef, _c, samp_t, samp_p = (
        ck.unpack(meta, data)
    )
    theta, status, d = ck.project(
        kind, par, knots, coef, samp_t, samp_p, closed, lo, hi, maxstep, p, st[_P_TH],
        st[_P_WARM] != 0.0,
    )  # fmt: skip
    if status == ck.STATUS_NONFINITE:
        return status
    F = np.empty((3, 3, 3))
    ck.frame_into(kind, par, fgrid, fcoef, closed, lo, hi, theta, d, F)
    st[_P_TH] = theta
    st[_P_WARM] = 1.0
    c0 = st[_P_C]
    c1 = st[_P_C + 1]
    c2 = st[_P_C + 2]
    _push_out(
        out,
        acc,
        scale,
        F[0, 0, 0] * c0 + F[0, 0, 1] * c1 + F[0, 0, 2] * c2,
        F[0, 1, 0] * c0 + F[0, 1, 1] * c1 + F[0, 1, 2] * c2,
        F[0, 2, 0] * c0 + F[0, 2, 1] * c1 + F[0, 2, 2] * c2,
    )
    return status


@njit(cache=True)
def _push_surface(prm, kind, st, p, out, acc, scale):
    """Manifold-frame push on a built-in surface from the warm start in st: frame
    (t1, t2, e_⊥), out[:3] (+)= scale · F c. Returns the projection status; above PINNED
    nothing is written (the caller falls back to ``Surface.closest_point``, which also does
    the global search of a cold start: without a warm start this returns NOT_CONVERGED)."""
    if st[_P_WARM] == 0.0:
        return sk.NOT_CONVERGED
    res = st[_P_RES : _P_RES + sk.RES_SIZE]
    jet = st[_P_JET : _P_JET + 45].reshape((15, 3))
    wk = st[_P_WK : _P_WK + sk.WK_SIZE]
    status = sk.project(
        prm, kind, p, st[_P_TH : _P_TH + 2], st[_P_BOUNDS : _P_BOUNDS + 4], sk.MAX_ITER, res,
        jet, wk,
    )  # fmt: skip
    if status > sk.PINNED:
        return status
    t1 = res[0]
    t2 = res[1]
    st[_P_TH] = t1
    st[_P_TH + 1] = t2
    sk.eval_jet(prm, kind, t1, t2, np.int64(3), jet, wk)
    u0 = jet[1, 0]
    u1 = jet[1, 1]
    u2 = jet[1, 2]
    nu = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    a0 = u0 / nu
    a1 = u1 / nu
    a2 = u2 / nu
    n0 = res[5]
    n1 = res[6]
    n2 = res[7]
    b0 = n1 * a2 - n2 * a1  # t2 = e_⊥ × t1
    b1 = n2 * a0 - n0 * a2
    b2 = n0 * a1 - n1 * a0
    c0 = st[_P_C]
    c1 = st[_P_C + 1]
    c2 = st[_P_C + 2]
    _push_out(
        out,
        acc,
        scale,
        a0 * c0 + b0 * c1 + n0 * c2,
        a1 * c0 + b1 * c1 + n1 * c2,
        a2 * c0 + b2 * c1 + n2 * c2,
    )
    return status


# ----------------------------------------------------------------------------- operators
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

    def _add_wrench(
        self,
        t: float,
        p: np.ndarray,
        R: np.ndarray,
        v: np.ndarray,
        omega: np.ndarray,
        acc: np.ndarray,
    ) -> None:
        """acc (6,) += wrench(t, p, R, v, omega) (:class:`CompositeOperator`'s hot path)."""
        acc += self.wrench(t, p, R, v, omega)

    def __add__(self, other: Operator) -> CompositeOperator:
        return CompositeOperator([self, other])


class ZeroOperator(Operator):
    """No operator: the wrench is always zero."""

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """Return zeros (6,)."""
        return np.zeros(6)

    def _add_wrench(
        self,
        t: float,
        p: np.ndarray,
        R: np.ndarray,
        v: np.ndarray,
        omega: np.ndarray,
        acc: np.ndarray,
    ) -> None:
        return


class _Noise:
    """Seeded Gaussian noise, optionally first-order low-passed (tremor-like).

    x_k ~ N(0, std²) per axis; white: n_k = x_k; low-passed: n_0 = x_0 (stationary start),
    n_k = a n_{k−1} + (1 − a) g x_k with a = exp(−2π f_c dt) and g = √((1 + a)/(1 − a)), which
    keeps the stationary std at ``std``. The x_k are drawn ``NOISE_BLOCK`` samples at a time
    into ``buf`` (layout ``_N_*``, refilled in place); the kernels consume them row by row.
    """

    def __init__(
        self,
        std: float,
        cutoff_hz: float | None,
        dt: float,
        seed: int | None,
        buf: np.ndarray | None = None,
    ) -> None:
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
        # the buffer (_N_SIZE,) may be a view into the owner's kernel buffer
        self.buf = np.zeros(_N_SIZE) if buf is None else buf
        self.buf[_N_A] = self._a
        self.buf[_N_C] = (1.0 - self._a) * self._gain
        self.reset()

    def reset(self) -> None:
        """Restart the generator from the seed and the filter."""
        self._rng = np.random.default_rng(self.seed)
        self.buf[_N_STARTED] = 0.0
        self.buf[_N_Y : _N_Y + 3] = 0.0
        self.refill()

    def refill(self) -> None:
        """Draw the next block of raw samples (in place: the kernels hold ``buf``)."""
        self.buf[_N_HDR:] = self._rng.normal(0.0, self.std, (NOISE_BLOCK, 3)).ravel()
        self.buf[_N_K] = 0.0

    def sample(self) -> np.ndarray:
        """Next sample (3,) [N]."""
        out = np.empty(3)
        if _noise_into(self.buf, out, False):
            self.refill()
        return out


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
        # call(p, R, v, omega, out, acc, t); None: the target through evaluate_flat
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

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """Hand wrench (6,) [N, Nm], world axes about the TCP (see class docstring)."""
        if t < self.start_time:
            return np.zeros(6)
        out = np.empty(6)
        call = self._call
        if call is not None:
            refill = call(p, R, v, omega, out, False, t)
        else:
            refill = _hand_flat(self._ws, p, R, v, omega, out, False, *self._flat(t))
        if refill:
            self._after_kernel(refill, p, R, v, omega)
        return out

    def _add_wrench(
        self,
        t: float,
        p: np.ndarray,
        R: np.ndarray,
        v: np.ndarray,
        omega: np.ndarray,
        acc: np.ndarray,
    ) -> None:
        if t < self.start_time:
            return
        call = self._call
        if call is not None:
            refill = call(p, R, v, omega, acc, True, t)
        else:
            refill = _hand_flat(self._ws, p, R, v, omega, acc, True, *self._flat(t))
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

    The closest point is warm-started from the previous call's θ* (a global search on the
    first call in the window and after ``reset()``); on the built-in curves and surfaces the
    projection and the frame run in one compiled call (the same kernels as
    ``closest_point``), falling back to ``closest_point`` when the warm start does not converge.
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
        self._st = np.zeros(_P_SIZE)
        self._mode = _PUSH_WORLD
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
            self._mode = _PUSH_PY
            from vfix.geometry.curve import KernelCurve
            from vfix.geometry.surface import Surface

            if isinstance(manifold, KernelCurve):
                self._mode = _PUSH_CURVE
            elif isinstance(manifold, Surface) and getattr(manifold, "_kind", -1) >= 0:
                self._mode = _PUSH_SURFACE
                self._st = np.zeros(_P_SIZE_SURFACE)
                self._st[_P_BOUNDS : _P_BOUNDS + 4] = manifold._bounds
        self._st[_P_C : _P_C + 3] = self._coeffs
        self._cw = tuple(self._coeffs.tolist())
        # compiled frame: call(p, out, acc, scale) -> status, a result if status <= _ok_max
        self._kcall: Any = None
        self._ok_max = -1
        if self._mode == _PUSH_CURVE:
            self._kcall = functools.partial(_push_curve, manifold._meta, manifold._data, self._st)
            self._ok_max = ck.STATUS_NONFINITE - 1
        elif self._mode == _PUSH_SURFACE:
            kind = int(manifold._kind)
            self._kcall = functools.partial(_push_surface, manifold._prm, kind, self._st)
            self._ok_max = sk.PINNED

    @property
    def _theta(self) -> Any:
        """Warm start θ* of the closest point (float for a curve, (2,) for a surface) or None."""
        st = self._st
        if st[_P_WARM] == 0.0:
            return None
        return float(st[_P_TH]) if self._k == 1 else st[_P_TH : _P_TH + 2].copy()

    @_theta.setter
    def _theta(self, value: Any) -> None:
        st = self._st
        if value is None:
            st[_P_WARM] = 0.0
            return
        st[_P_TH : _P_TH + self._k] = value
        st[_P_WARM] = 1.0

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
        w = smooth_window(t, self.start, self.duration, self.ramp)
        if w == 0.0:
            return np.zeros(6)
        scale = self.magnitude * w
        call = self._kcall
        if call is not None and p.__class__ is np.ndarray and p.shape == (3,):
            out = np.empty(6)
            if call(p, out, False, scale) <= self._ok_max:
                return out
        if self._mode == _PUSH_WORLD:
            c0, c1, c2 = self._cw
            return np.array((scale * c0, scale * c1, scale * c2, 0.0, 0.0, 0.0))
        out = np.empty(6)
        self._push_py(p, out, False, scale)
        return out

    def _add_wrench(
        self,
        t: float,
        p: np.ndarray,
        R: np.ndarray,
        v: np.ndarray,
        omega: np.ndarray,
        acc: np.ndarray,
    ) -> None:
        tl = t - self.start
        if tl <= 0.0 or tl >= self.duration:  # outside the window (smooth_window's test)
            return
        w = smooth_window(t, self.start, self.duration, self.ramp)
        if w == 0.0:
            return
        scale = self.magnitude * w
        call = self._kcall
        if call is not None and p.__class__ is np.ndarray and p.shape == (3,):
            if call(p, acc, True, scale) <= self._ok_max:
                return
        if self._mode == _PUSH_WORLD:
            c0, c1, c2 = self._cw
            acc[0] += scale * c0
            acc[1] += scale * c1
            acc[2] += scale * c2
            return
        self._push_py(p, acc, True, scale)

    def _push_py(self, p: Any, out: np.ndarray, acc: bool, scale: float) -> None:
        """out[:3] (+)= scale · (manifold frame at the closest point of p) · coefficients by
        ``manifold_frame`` (cold start of a surface, fallback, Python geometry, p not a (3,)
        array); raises like ``closest_point`` on a bad p."""
        d = self.manifold_frame(p) @ self._coeffs
        if acc:
            out[:3] += scale * d
        else:
            out[:3] = scale * d
            out[3:] = 0.0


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
        self._buf = self._noise.buf

    def reset(self) -> None:
        """Restart the generator (same seed: same sequence)."""
        self._noise.reset()

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """Random force (6,) [N, 0]."""
        out = np.zeros(6)
        if _noise_into(self._buf, out, False):
            self._noise.refill()
        return out

    def _add_wrench(
        self,
        t: float,
        p: np.ndarray,
        R: np.ndarray,
        v: np.ndarray,
        omega: np.ndarray,
        acc: np.ndarray,
    ) -> None:
        if _noise_into(self._buf, acc, True):
            self._noise.refill()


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

    def _add_wrench(
        self,
        t: float,
        p: np.ndarray,
        R: np.ndarray,
        v: np.ndarray,
        omega: np.ndarray,
        acc: np.ndarray,
    ) -> None:
        if self.start <= t < self.stop:
            acc += self.value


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
        self._adders_for: list[Any] = []
        self._adders: list[Any] = []

    def reset(self) -> None:
        """Reset every member."""
        for op in self.operators:
            reset = getattr(op, "reset", None)
            if reset is not None:
                reset()

    def _members(self) -> list[Any]:
        """Per member a callable (t, p, R, v, ω, acc) adding its wrench into acc (cached)."""
        if self._adders_for != self.operators:
            adders = []
            for op in self.operators:
                if isinstance(op, Operator):
                    adders.append(op._add_wrench)
                else:

                    def add(t: float, p: Any, R: Any, v: Any, om: Any, acc: Any, op: Any = op):
                        acc += op.wrench(t, p, R, v, om)

                    adders.append(add)
            self._adders, self._adders_for = adders, list(self.operators)
        return self._adders

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray
    ) -> np.ndarray:
        """Sum of the members' wrenches (6,), added in order into one buffer."""
        total = np.zeros(6)
        for add in self._members():
            add(t, p, R, v, omega, total)
        return total

    def _add_wrench(
        self,
        t: float,
        p: np.ndarray,
        R: np.ndarray,
        v: np.ndarray,
        omega: np.ndarray,
        acc: np.ndarray,
    ) -> None:
        for add in self._members():
            add(t, p, R, v, omega, acc)
