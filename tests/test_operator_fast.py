"""The compiled fast paths of vfix.sim's operators, trajectories and F/T sensor give the same
sequences as the straightforward numpy implementations they replaced (kept here as references).

Bitwise where the reference used plain float arithmetic; within 1e-12 of the signal's scale
where the reference went through BLAS (R_d Rᵀ, a (2,)@(2, 3) product, ‖·‖ by a dot product),
which rounds its sums differently by an ulp.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError
from vfix.geometry import (
    BSplineSurface,
    Circle,
    CubicSplineCurve,
    GraphSurface,
    Paraboloid,
    Plane,
    Sphere,
)
from vfix.geometry.rotations import matrix_from_euler_zyx
from vfix.scenarios.factories import ManifoldWaypoints
from vfix.sim.operator import (
    NOISE_BLOCK,
    CompositeOperator,
    ConstantWrench,
    HandOperator,
    ScriptedPush,
    TremorNoise,
    ZeroOperator,
    _rotvec,
    rotation_vector,
)
from vfix.sim.sensors import ForceTorqueSensor, SensorFault
from vfix.sim.trajectory import CircleTrajectory, ConstantTarget, WaypointTrajectory

EX2_POINTS = [
    [0.70, -0.20, 0.90],
    [0.78, -0.10, 0.95],
    [0.86, 0.00, 0.88],
    [0.94, 0.08, 0.93],
    [1.00, 0.18, 0.86],
]
EULER = [0.0, math.pi / 4, math.pi - 0.1]
N = 3000  # samples per sequence (> NOISE_BLOCK: several block refills)


# ----------------------------------------------------------------------------- references
def ref_rotation_vector(R: np.ndarray) -> np.ndarray:
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    angle = math.acos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = math.sin(angle)
    if angle < 1e-6:
        return 0.5 * w
    if math.pi - angle > 1e-6:
        return (angle / (2.0 * s)) * w
    B = 0.5 * (R + np.eye(3))
    i = int(np.argmax(np.diag(B)))
    a = B[:, i] / math.sqrt(max(B[i, i], 1e-300))
    if float(a @ w) < 0.0:
        a = -a
    return angle * a


class RefNoise:
    def __init__(self, std, cutoff_hz, dt, seed):
        self.std, self.seed = std, seed
        if cutoff_hz is None:
            self._a, self._gain = 0.0, 1.0
        else:
            a = math.exp(-2.0 * math.pi * cutoff_hz * dt)
            self._a, self._gain = a, math.sqrt((1.0 + a) / (1.0 - a))
        self.reset()

    def reset(self):
        self._rng = np.random.default_rng(self.seed)
        self._y = np.zeros(3)
        self._started = False

    def sample(self):
        x = self._rng.normal(0.0, self.std, 3)
        if self._a == 0.0:
            return x
        if not self._started:
            self._y, self._started = x, True
        else:
            self._y = self._a * self._y + (1.0 - self._a) * self._gain * x
        return self._y


class RefHand:
    """The numpy HandOperator.wrench the compiled kernel replaced."""

    def __init__(
        self,
        K,
        D,
        target,
        Kr=0.0,
        Dr=0.0,
        rot_target=None,
        max_force=None,
        max_torque=None,
        std=0.0,
        cutoff=None,
        dt=1e-3,
        seed=None,
        start_time=0.0,
    ):
        self.K, self.D = np.broadcast_to(K, 3) * 1.0, np.broadcast_to(D, 3) * 1.0
        self.Kr, self.Dr = np.broadcast_to(Kr, 3) * 1.0, np.broadcast_to(Dr, 3) * 1.0
        self.target, self.rot_target = target, rot_target
        self.max_force, self.max_torque, self.start_time = max_force, max_torque, start_time
        self.noise = RefNoise(std, cutoff, dt, seed) if std > 0 else None
        self.rot_on = bool(np.any(self.Kr > 0) or np.any(self.Dr > 0))
        self.R_hold = None

    def reset(self):
        self.R_hold = None
        if self.noise is not None:
            self.noise.reset()

    def wrench(self, t, p, R, v, omega):
        out = np.zeros(6)
        if t < self.start_time:
            return out
        pd, vd = self.target(t)
        (kx, ky, kz), (dx, dy, dz) = self.K.tolist(), self.D.tolist()
        pdl, vdl, pl, vl = pd.tolist(), vd.tolist(), p.tolist(), v.tolist()
        fx = kx * (pdl[0] - pl[0]) + dx * (vdl[0] - vl[0])
        fy = ky * (pdl[1] - pl[1]) + dy * (vdl[1] - vl[1])
        fz = kz * (pdl[2] - pl[2]) + dz * (vdl[2] - vl[2])
        if self.noise is not None:
            nx, ny, nz = self.noise.sample().tolist()
            fx, fy, fz = fx + nx, fy + ny, fz + nz
        if self.max_force is not None:
            nf = math.sqrt(fx * fx + fy * fy + fz * fz)
            if nf > self.max_force:
                sc = self.max_force / nf
                fx, fy, fz = fx * sc, fy * sc, fz * sc
        out[0], out[1], out[2] = fx, fy, fz
        if self.rot_on:
            Rd = self.rot_target
            if Rd is None:
                if self.R_hold is None:
                    self.R_hold = np.array(R, dtype=np.float64, copy=True)
                Rd = self.R_hold
            m = self.Kr * ref_rotation_vector(Rd @ R.T) - self.Dr * omega
            if self.max_torque is not None:
                nm = math.sqrt(float(m @ m))
                if nm > self.max_torque:
                    m = m * (self.max_torque / nm)
            out[3:] = m
        return out


def ref_waypoints(points, durations, start_time=0.0, profile="minimum_jerk"):
    """The numpy WaypointTrajectory.evaluate: t -> (p, v)."""
    pts = np.asarray(points, dtype=float)
    times = (start_time + np.concatenate(([0.0], np.cumsum(np.broadcast_to(durations,
             len(pts) - 1))))).tolist()  # fmt: skip

    def sv(tau):
        if tau <= 0.0:
            return 0.0, 0.0
        if tau >= 1.0:
            return 1.0, 0.0
        if profile == "linear":
            return tau, 1.0
        t2 = tau * tau
        t3 = t2 * tau
        return t3 * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2)

    def evaluate(t):
        if t <= times[0]:
            return pts[0].copy(), np.zeros(3)
        if t >= times[-1]:
            return pts[-1].copy(), np.zeros(3)
        i = bisect.bisect_right(times, t) - 1
        T = times[i + 1] - times[i]
        s, ds = sv((t - times[i]) / T)
        d = pts[i + 1] - pts[i]
        return pts[i] + s * d, (ds / T) * d

    return evaluate


def ref_manifold_target(manifold, theta, durations, start_time=0.0, normalized=False):
    """The numpy ManifoldWaypoints.evaluate (no offset): t -> (p, v)."""
    th = np.atleast_2d(np.asarray(theta, dtype=float))
    k = manifold.k
    if k == 1 and th.shape[0] == 1:
        th = th.T
    if normalized:
        dom = np.asarray(manifold.domain, dtype=float)
        th = dom[:, 0] + th * (dom[:, 1] - dom[:, 0])
    pts = np.zeros((th.shape[0], 3))
    pts[:, :k] = th
    param = ref_waypoints(pts, durations, start_time)

    def evaluate(t):
        pth, vth = param(t)
        if k == 1:
            d = manifold.derivatives(float(pth[0]))
            return np.array(d[0]), np.array(d[1] * float(vth[0]))
        jet = manifold.derivatives(pth[:2])
        return np.array(jet.p), np.array(vth[:2] @ jet.d1)

    return evaluate


class RefPush:
    """The numpy ScriptedPush.wrench (manifold frame) the compiled kernels replaced."""

    def __init__(self, start, duration, coeffs, magnitude, ramp, manifold):
        self.start, self.duration, self.ramp, self.magnitude = start, duration, ramp, magnitude
        self.coeffs, self.m, self.theta = np.asarray(coeffs, float), manifold, None

    def reset(self):
        self.theta = None

    def wrench(self, t, p):
        from vfix.sim.operator import smooth_window

        out = np.zeros(6)
        w = smooth_window(t, self.start, self.duration, self.ramp)
        if w == 0.0:
            return out
        proj = self.m.closest_point(p, self.theta)
        self.theta = proj.theta
        if self.m.k == 1:
            F = np.asarray(proj.frame)
        else:
            n = np.asarray(proj.normal, dtype=np.float64)
            d1 = np.asarray(self.m.derivatives(proj.theta).d1[0], dtype=np.float64)
            t1 = d1 / np.linalg.norm(d1)
            t2 = np.array([n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2],
                           n[0] * t1[1] - n[1] * t1[0]])  # fmt: skip
            F = np.column_stack((t1, t2, n))
        out[:3] = (self.magnitude * w) * (F @ self.coeffs)
        return out


class RefSensor:
    """The numpy ForceTorqueSensor.sample the compiled kernel replaced."""

    def __init__(self, sf=0.0, st=0.0, bias=None, cutoff=None, dt=1e-3, seed=None, faults=(),
                 hook=None):  # fmt: skip
        self.bias = np.zeros(6) if bias is None else np.asarray(bias, float)
        self.alpha = 1.0 if cutoff is None else 1.0 - math.exp(-2.0 * math.pi * cutoff * dt)
        self.std = np.array([sf] * 3 + [st] * 3)
        self.noisy = sf > 0.0 or st > 0.0
        self.faults, self.hook, self.seed = list(faults), hook, seed
        self.reset()

    def reset(self):
        self.rng = np.random.default_rng(self.seed)
        self.y, self.last_out, self.last_t = None, np.zeros(6), None

    def sample(self, t, w):
        if self.last_t is not None and t == self.last_t:
            return self.last_out.copy()
        if self.y is None or self.alpha == 1.0:
            self.y = np.array(w, dtype=np.float64, copy=True)
        else:
            self.y = self.y + self.alpha * (w - self.y)
        out = self.y + self.bias
        if self.noisy:
            out = out + self.std * self.rng.standard_normal(6)
        for f in self.faults:
            if f.start <= t < f.stop:
                if f.kind == "stale":
                    out = self.last_out.copy()
                elif f.kind == "dropout":
                    out = np.zeros(6)
                else:
                    out = np.full(6, np.nan)
                break
        if self.hook is not None:
            out = np.asarray(self.hook(t, out), dtype=np.float64).reshape(6)
        self.last_out, self.last_t = out, t
        return out.copy()


# ----------------------------------------------------------------------------- helpers
def poses(target, t0, n, seed, offset=0.004, angle=0.05):
    """Seeded (t, p, R, v, ω) per 1 ms sample near a target t -> (p, v)."""
    rng = np.random.default_rng(seed)
    R0 = matrix_from_euler_zyx(np.array(EULER))
    out = []
    for k in range(n):
        t = t0 + 1e-3 * k
        pd, vd = target(t)
        axis = rng.normal(size=3)
        a = angle * math.sin(0.7 * t + 0.3) * rng.random()
        out.append((t, pd + rng.normal(0.0, offset, 3), _rodrigues(axis, a) @ R0,
                    vd + rng.normal(0.0, 0.01, 3), rng.normal(0.0, 0.05, 3)))  # fmt: skip
    return out


def _rodrigues(axis, angle):
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def assert_ulp_close(fast, ref, rtol=1e-12):
    """|fast − ref| <= rtol · (scale of ref), per block of 3 columns (forces, moments)."""
    fast, ref = np.asarray(fast), np.asarray(ref)
    assert fast.shape == ref.shape
    for cols in (slice(0, 3), slice(3, 6)) if ref.shape[-1] == 6 else (slice(None),):
        scale = max(float(np.nanmax(np.abs(ref[..., cols]), initial=0.0)), 1e-300)
        err = np.nan_to_num(np.abs(fast[..., cols] - ref[..., cols]), nan=0.0)
        assert np.array_equal(np.isnan(fast[..., cols]), np.isnan(ref[..., cols]))
        assert float(err.max(initial=0.0)) <= rtol * scale


def ex2_spline():
    return CubicSplineCurve(EX2_POINTS, orientation=EULER)


# ----------------------------------------------------------------------------- random streams
def test_block_draws_of_the_generator_equal_per_sample_draws():
    a = np.random.default_rng(11)
    b = np.random.default_rng(11)
    per_sample = np.array([a.normal(0.0, 0.7, 3) for _ in range(2 * NOISE_BLOCK)])
    block = np.vstack([b.normal(0.0, 0.7, (NOISE_BLOCK, 3)) for _ in range(2)])
    assert np.array_equal(per_sample, block)
    a, b = np.random.default_rng(12), np.random.default_rng(12)
    std = np.array([0.2] * 3 + [0.005] * 3)
    per_sample = np.array([std * a.standard_normal(6) for _ in range(2 * NOISE_BLOCK)])
    block = np.vstack([std * b.standard_normal((NOISE_BLOCK, 6)) for _ in range(2)])
    assert np.array_equal(per_sample, block)


# ----------------------------------------------------------------------------- trajectories
def test_waypoint_circle_and_constant_flat_evaluation_equals_the_numpy_reference_bitwise():
    pts = [[0.0, 0.0, 0.0], [0.3, 0.1, -0.2], [0.3, 0.1, -0.2], [0.5, -0.4, 0.1]]
    for profile in ("minimum_jerk", "linear"):
        traj = WaypointTrajectory(pts, durations=[1.0, 0.4, 2.0], profile=profile,
                                  start_time=0.25)  # fmt: skip
        ref = ref_waypoints(pts, [1.0, 0.4, 2.0], 0.25, profile)
        for t in np.linspace(-0.5, 4.5, 4001):
            p, v = ref(t)
            flat = traj.evaluate_flat(t)
            assert np.array_equal(flat, np.concatenate([p, v]))
            pe, ve = traj.evaluate(t)
            assert np.array_equal(pe, p) and np.array_equal(ve, v)
    circ = CircleTrajectory([0.8, 0.0, 0.9], 0.15, speed=0.1, ramp_time=0.5, profile="trapezoid")
    for t in np.linspace(-0.1, 12.0, 2001):
        p, v = circ.evaluate(t)
        assert np.array_equal(circ.evaluate_flat(t), np.concatenate([p, v]))
    c = ConstantTarget([0.1, 0.2, 0.3])
    assert c.evaluate_flat(1.0) == (0.1, 0.2, 0.3, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("closed", [False, True])
def test_manifold_waypoints_on_a_curve_equal_the_numpy_reference_bitwise(closed):
    curve = Circle([0.83, 0.0, 0.9], 0.15) if closed else ex2_spline()
    theta = [[0.0], [1.0], [0.25], [1.3]] if closed else [[0.0], [1.0], [0.0]]
    durs = [2.0, 1.5, 1.0] if closed else [6.0, 7.0]
    traj = ManifoldWaypoints(curve, theta, durs, start_time=0.5, normalized=not closed)
    ref = ref_manifold_target(curve, theta, durs, 0.5, normalized=not closed)
    assert traj._fast is not None
    for t in np.linspace(0.0, 14.0, 3001):
        p, v = ref(t)
        assert np.array_equal(traj.evaluate_flat(t), np.concatenate([p, v]))
        pe, ve = traj.evaluate(t)
        assert np.array_equal(pe, p) and np.array_equal(ve, v)


def _bspline():
    u, v = np.meshgrid(np.linspace(0.0, 0.3, 5), np.linspace(-0.2, 0.2, 6), indexing="ij")
    P = np.stack([0.8 + u, v, 0.9 + 0.3 * u * u - 0.5 * v * v + 0.1 * u * v], axis=-1)
    return BSplineSurface(P)


@pytest.mark.parametrize("surface", ["paraboloid", "sphere", "bspline"])
def test_manifold_waypoints_on_a_surface_equal_the_numpy_reference_to_1e12(surface):
    par = {"paraboloid": Paraboloid.paper, "sphere": lambda: Sphere([0.9, 0.0, 0.8], 0.2),
           "bspline": _bspline}[surface]()  # fmt: skip
    theta = [[0.0, 0.0], [0.08, 0.0], [0.0, 0.08], [-0.08, 0.0], [0.0, 0.0]]
    theta = np.asarray(theta) + (0.5 if surface != "paraboloid" else 0.0)
    durs = [2.0, 2.5, 2.5, 2.0]
    traj = ManifoldWaypoints(par, theta, durs, start_time=0.5)
    assert traj.compiled is not None
    ref = ref_manifold_target(par, theta, durs, 0.5)
    ts = np.linspace(0.0, 10.0, 3001)
    fast = np.array([traj.evaluate_flat(t) for t in ts])
    expect = np.array([np.concatenate(ref(t)) for t in ts])
    assert np.array_equal(fast[:, :3], expect[:, :3])  # σ itself: the same kernel
    assert_ulp_close(fast[:, 3:], expect[:, 3:])


def test_manifold_waypoints_on_python_geometry_or_with_offset_use_the_generic_path():
    g = GraphSurface(lambda x, y: 0.5 * x * x, lambda x, y: (x, 0.0),
                     lambda x, y: ((1.0, 0.0), (0.0, 0.0)), lambda x, y: np.zeros((2, 2, 2)),
                     domain=[[-1.0, 1.0], [-1.0, 1.0]])  # fmt: skip
    traj = ManifoldWaypoints(g, [[0.0, 0.0], [0.5, 0.2]], 1.0)
    assert traj._fast is None
    ref = ref_manifold_target(g, [[0.0, 0.0], [0.5, 0.2]], 1.0)
    for t in (0.2, 0.5, 0.9):
        assert np.array_equal(traj.evaluate_flat(t), np.concatenate(ref(t)))
    off = ManifoldWaypoints(ex2_spline(), [[0.0], [1.0]], 2.0, normal_offset=0.01, normalized=True)
    assert off._fast is None
    p, v = off.evaluate(1.0)
    assert np.array_equal(off.evaluate_flat(1.0), np.concatenate([p, v]))


# ----------------------------------------------------------------------------- hand model
def test_rotation_kernel_equals_rotation_vector_bitwise_for_exact_matrices_and_near_pi():
    rng = np.random.default_rng(3)
    for angle in [0.0, 1e-9, 1e-7, 1e-3, 0.3, 2.0, math.pi - 1e-5, math.pi - 1e-8, math.pi]:
        for _ in range(20):
            M = _rodrigues(rng.normal(size=3), angle)
            assert np.array_equal(np.array(_rotvec(M)), rotation_vector(M))
            assert np.array_equal(rotation_vector(M), ref_rotation_vector(M))


def _hand_pair(target_fast, target_ref, **kw):
    hand = HandOperator(
        kw.get("K", 400.0), kw.get("D", 25.0), target_fast,
        rot_stiffness=kw.get("Kr", 1.5), rot_damping=kw.get("Dr", 0.1),
        rot_target=kw.get("rot_target"), max_force=kw.get("max_force"),
        max_torque=kw.get("max_torque"), force_noise_std=kw.get("std", 0.5),
        noise_cutoff_hz=kw.get("cutoff", 3.0), seed=kw.get("seed", 1000),
        start_time=kw.get("start_time", 0.0),
    )  # fmt: skip
    ref = RefHand(
        kw.get("K", 400.0), kw.get("D", 25.0), target_ref, kw.get("Kr", 1.5), kw.get("Dr", 0.1),
        kw.get("rot_target"), kw.get("max_force"), kw.get("max_torque"), kw.get("std", 0.5),
        kw.get("cutoff", 3.0), 1e-3, kw.get("seed", 1000), kw.get("start_time", 0.0),
    )  # fmt: skip
    return hand, ref


def _run(op, inputs):
    return np.array([op.wrench(*a) for a in inputs])


def test_hand_on_the_ex2_spline_equals_the_reference_force_bitwise_and_after_reset():
    spline = ex2_spline()
    traj = ManifoldWaypoints(spline, [[0.0], [1.0], [0.0]], [6.0, 7.0], start_time=0.5,
                             normalized=True)  # fmt: skip
    ref_t = ref_manifold_target(spline, [[0.0], [1.0], [0.0]], [6.0, 7.0], 0.5, True)
    # saturations active part of the time: ‖f‖ up to ~4 N, ‖m‖ up to ~0.2 Nm
    hand, ref = _hand_pair(traj, ref_t, max_force=2.5, max_torque=0.05, start_time=0.2)
    inputs = poses(ref_t, 0.0, N, seed=1)
    a = _run(hand, inputs)
    b = _run(ref, inputs)
    norms = np.linalg.norm(b[:, :3], axis=1)
    assert np.any(np.isclose(norms, 2.5, rtol=1e-12)) and np.any((norms < 2.4) & (norms > 0))
    assert np.any(np.isclose(np.linalg.norm(b[:, 3:], axis=1), 0.05, rtol=1e-12))
    assert np.all(a[:200] == 0.0)  # silent before start_time
    assert np.array_equal(a[:, :3], b[:, :3])
    assert_ulp_close(a, b)
    hand.reset()
    again = _run(hand, inputs)
    assert np.array_equal(again, a)


@pytest.mark.parametrize(
    "kw",
    [
        {"cutoff": None},  # white tremor
        {"std": 0.0, "Kr": [1.0, 2.0, 0.5], "Dr": 0.0},  # no noise
        {"rot_target": matrix_from_euler_zyx(np.array([0.1, 0.7, 3.0])), "max_torque": 0.3},
        {"Kr": 0.0, "Dr": 0.0, "K": [300.0, 500.0, 800.0], "D": [10.0, 0.0, 40.0]},
    ],
)
def test_hand_variants_on_waypoints_equal_the_reference(kw):
    pts = [[1.094, 0.02, 1.077], [1.0, 0.05, 0.9], [0.9, -0.05, 0.85]]
    traj = WaypointTrajectory(pts, durations=[1.0, 1.0])
    hand, ref = _hand_pair(traj, ref_waypoints(pts, [1.0, 1.0]), **kw)
    inputs = poses(ref_waypoints(pts, [1.0, 1.0]), 0.0, 1200, seed=2, angle=1.0)
    a, b = _run(hand, inputs), _run(ref, inputs)
    assert np.array_equal(a[:, :3], b[:, :3])
    assert_ulp_close(a, b)
    if kw.get("Kr", 1.5) == 0.0:
        assert np.all(a[:, 3:] == 0.0)


def test_hand_with_a_circle_target_through_evaluate_flat_equals_the_reference():
    circ = CircleTrajectory([0.83, 0.0, 0.9], 0.15, duration=2.0, start_time=0.1)
    assert circ.compiled is None
    hand, ref = _hand_pair(circ, circ.evaluate, max_force=3.0)
    inputs = poses(circ.evaluate, 0.0, 1500, seed=12)
    a, b = _run(hand, inputs), _run(ref, inputs)
    assert np.array_equal(a[:, :3], b[:, :3])
    assert_ulp_close(a, b)


class _ShiftedWaypoints(WaypointTrajectory):
    """A subclass redefining only evaluate: neither the compiled description nor the base
    class's evaluate_flat may be used for it."""

    def evaluate(self, t):
        p, v = WaypointTrajectory.evaluate(self, t)
        return p + 0.01, v


def test_hand_follows_an_overriding_subclass_and_a_reassigned_target():
    pts = [[1.0, 0.0, 1.0], [0.9, 0.1, 0.9]]
    shifted = _ShiftedWaypoints(pts, durations=1.0)
    assert shifted.compiled is None and WaypointTrajectory(pts, durations=1.0).compiled
    hand, ref = _hand_pair(shifted, shifted.evaluate, std=0.0, Kr=0.0, Dr=0.0)
    inputs = poses(shifted.evaluate, 0.0, 300, seed=13)
    assert np.array_equal(_run(hand, inputs), _run(ref, inputs))
    hand.target = [0.9, 0.0, 1.0]  # a point: wrapped in a ConstantTarget
    ref.target = ConstantTarget([0.9, 0.0, 1.0]).evaluate
    assert isinstance(hand.target, ConstantTarget)
    assert np.array_equal(_run(hand, inputs), _run(ref, inputs))


def test_hand_on_the_paraboloid_equals_the_reference_to_1e12():
    par = Paraboloid.paper()
    theta = [[0.0, 0.0], [0.08, 0.0], [0.0, 0.08]]
    traj = ManifoldWaypoints(par, theta, [1.5, 1.5], start_time=0.2)
    ref_t = ref_manifold_target(par, theta, [1.5, 1.5], 0.2)
    hand, ref = _hand_pair(traj, ref_t, max_force=60.0)
    inputs = poses(ref_t, 0.0, N, seed=4)
    assert_ulp_close(_run(hand, inputs), _run(ref, inputs))


# ----------------------------------------------------------------------------- pushes
@pytest.mark.parametrize(
    ("curve", "direction"),
    [
        ("spline", "normal"),
        ("spline", "binormal"),
        ("spline", "tangent"),
        ("spline", [0.3, -1.0, 0.5]),
        ("circle", "normal"),
    ],
)
def test_manifold_push_on_a_curve_equals_the_reference_sequence(curve, direction):
    m = ex2_spline() if curve == "spline" else Circle([0.83, 0.0, 0.9], 0.15)
    if isinstance(direction, str):
        coeffs = {"tangent": [1, 0, 0], "normal": [0, 1, 0], "binormal": [0, 0, 1]}[direction]
    else:
        coeffs = np.asarray(direction, float) / np.linalg.norm(direction)
    push = ScriptedPush(0.3, 1.2, direction, -40.0, frame="manifold", ramp=0.3, manifold=m)
    ref = RefPush(0.3, 1.2, coeffs, -40.0, 0.3, m)
    target = (
        ref_manifold_target(m, [[0.0], [1.0]], 2.0, normalized=True)
        if curve == "spline"
        else (lambda t: (m.point_at(2.0 * t), np.zeros(3)))
    )
    inputs = poses(target, 0.0, 2000, seed=5, offset=0.01)
    for _ in range(2):  # the window twice: reset() restarts with a global search
        a = np.array([push.wrench(t, p, R, v, w) for t, p, R, v, w in inputs])
        b = np.array([ref.wrench(t, p) for t, p, R, v, w in inputs])
        assert np.all(a[:300] == 0.0) and np.all(a[1500:] == 0.0) and np.all(a[:, 3:] == 0.0)
        if isinstance(direction, str):
            assert np.array_equal(a, b)
        else:
            assert_ulp_close(a, b)
        push.reset()
        ref.reset()


@pytest.mark.parametrize("surface", ["paraboloid", "plane", "sphere"])
@pytest.mark.parametrize("direction", ["normal", "tangent1", "tangent2"])
def test_manifold_push_on_a_surface_equals_the_reference_sequence(surface, direction):
    m = {
        "paraboloid": Paraboloid.paper(),
        "plane": Plane([0.9, 0.0, 0.8], [0.0, 0.6, 0.8]),
        "sphere": Sphere([0.9, 0.0, 0.8], 0.2),
    }[surface]
    coeffs = {"tangent1": [1, 0, 0], "tangent2": [0, 1, 0], "normal": [0, 0, 1]}[direction]
    push = ScriptedPush(0.2, 1.0, direction, 15.0, frame="manifold", ramp=0.2, manifold=m)
    ref = RefPush(0.2, 1.0, coeffs, 15.0, 0.2, m)
    th0 = np.array([0.02, -0.03]) if surface != "sphere" else np.array([0.3, 0.8])

    def target(t):
        return m.point_at(th0 + 0.05 * t), np.zeros(3)

    inputs = poses(target, 0.0, 1400, seed=6, offset=0.003)
    a = np.array([push.wrench(t, p, R, v, w) for t, p, R, v, w in inputs])
    b = np.array([ref.wrench(t, p) for t, p, R, v, w in inputs])
    if direction == "normal":
        assert np.array_equal(a, b)
    else:
        assert_ulp_close(a, b)
    assert np.all(a[:200] == 0.0) and np.all(a[1200:] == 0.0)


def test_manifold_push_rejects_a_non_finite_position_like_closest_point():
    for m in (ex2_spline(), Paraboloid.paper()):
        push = ScriptedPush(0.0, 1.0, "normal", 1.0, frame="manifold", manifold=m)
        push.wrench(0.5, np.array([0.8, 0.0, 0.9]), np.eye(3), np.zeros(3), np.zeros(3))
        with pytest.raises(ConfigurationError, match="must be finite"):
            push.wrench(0.5, np.array([np.nan, 0.0, 0.9]), np.eye(3), np.zeros(3), np.zeros(3))


def test_manifold_push_accepts_a_list_position_through_the_generic_path():
    m = ex2_spline()
    push = ScriptedPush(0.0, 1.0, "normal", 10.0, frame="manifold", manifold=m)
    ref = RefPush(0.0, 1.0, [0, 1, 0], 10.0, 0.0, m)
    p = [0.86, 0.01, 0.9]
    a = push.wrench(0.5, p, np.eye(3), np.zeros(3), np.zeros(3))
    assert np.array_equal(a, ref.wrench(0.5, np.array(p)))


# ----------------------------------------------------------------------------- noise, sums
def test_tremor_noise_equals_the_reference_and_restarts_on_reset():
    for cutoff in (None, 8.0):
        tremor = TremorNoise(0.5, cutoff_hz=cutoff, seed=3)
        ref = RefNoise(0.5, cutoff, 1e-3, 3)
        z = np.zeros(3)
        a = np.array([tremor.wrench(k * 1e-3, z, np.eye(3), z, z) for k in range(N)])
        b = np.array([ref.sample() for _ in range(N)])
        assert np.array_equal(a[:, :3], b) and np.all(a[:, 3:] == 0.0)
        tremor.reset()
        assert np.array_equal(tremor.wrench(0.0, z, np.eye(3), z, z), a[0])


class _DuckOperator:
    """Not an Operator subclass: only a wrench() method."""

    def wrench(self, t, p, R, v, omega):
        return np.array([t, -t, 0.5, 0.0, 0.1 * t, 0.0])


def test_composite_sum_equals_the_ordered_sum_of_member_wrenches_bitwise():
    spline = ex2_spline()
    traj = ManifoldWaypoints(spline, [[0.0], [1.0]], 3.0, normalized=True)
    members = [
        HandOperator(400.0, 25.0, traj, rot_stiffness=1.5, force_noise_std=0.5,
                     noise_cutoff_hz=3.0, seed=7),
        ScriptedPush(0.5, 1.0, "normal", 60.0, frame="manifold", ramp=0.2, manifold=spline),
        ScriptedPush(0.8, 1.0, [0.0, 0.0, -1.0], 20.0, ramp=0.1),
        TremorNoise(0.3, seed=8),
        ConstantWrench([1.0, 2.0, 3.0, 0.1, 0.2, 0.3], start=0.2, stop=1.5),
        ZeroOperator(),
        _DuckOperator(),
    ]  # fmt: skip
    twins = [
        HandOperator(400.0, 25.0, traj, rot_stiffness=1.5, force_noise_std=0.5,
                     noise_cutoff_hz=3.0, seed=7),
        ScriptedPush(0.5, 1.0, "normal", 60.0, frame="manifold", ramp=0.2, manifold=spline),
        ScriptedPush(0.8, 1.0, [0.0, 0.0, -1.0], 20.0, ramp=0.1),
        TremorNoise(0.3, seed=8),
        ConstantWrench([1.0, 2.0, 3.0, 0.1, 0.2, 0.3], start=0.2, stop=1.5),
        ZeroOperator(),
        _DuckOperator(),
    ]  # fmt: skip
    comp = CompositeOperator([members[0], CompositeOperator(members[1:4]), *members[4:]])
    inputs = poses(traj.evaluate, 0.0, 2000, seed=9)
    for t, p, R, v, w in inputs:
        total = np.zeros(6)
        for op in twins:
            total += op.wrench(t, p, R, v, w)
        assert np.array_equal(comp.wrench(t, p, R, v, w), total)
    comp.operators.append(ConstantWrench(np.ones(6)))  # a member added later counts too
    t, p, R, v, w = inputs[0]
    before = CompositeOperator(comp.operators[:-1])  # the same member objects
    before.reset()
    expected = before.wrench(t, p, R, v, w) + 1.0
    comp.reset()
    assert np.array_equal(comp.wrench(t, p, R, v, w), expected)


# ----------------------------------------------------------------------------- F/T sensor
def _sensor_inputs(n, seed):
    rng = np.random.default_rng(seed)
    ts = 1e-3 * np.arange(n)
    w = np.cumsum(rng.normal(0.0, 0.5, (n, 6)), axis=0)
    return ts, w


@pytest.mark.parametrize(
    "kw",
    [
        {"sf": 0.2, "st": 0.005, "bias": [0.3, -0.2, 0.4, 0.01, -0.01, 0.005], "cutoff": 200.0},
        {"sf": 0.4, "st": 0.0, "cutoff": None},
        {"sf": 0.0, "st": 0.0, "cutoff": 5.0, "bias": [1.0, 0, 0, 0, 0, -1.0]},
    ],
)
def test_sensor_equals_the_reference_with_faults_repeated_times_and_reset(kw):
    faults = [SensorFault("stale", 0.5, 0.7), SensorFault("dropout", 0.65, 0.9),
              SensorFault("nan", 1.2, 1.25)]  # fmt: skip
    sensor = ForceTorqueSensor(
        noise_std_force=kw["sf"], noise_std_torque=kw["st"], bias=kw.get("bias"),
        cutoff_hz=kw["cutoff"], seed=21, faults=faults,
    )  # fmt: skip
    ref = RefSensor(kw["sf"], kw["st"], kw.get("bias"), kw["cutoff"], 1e-3, 21, faults)
    ts, ws = _sensor_inputs(N, 22)
    for _ in range(2):  # reset() restarts generator, filter and last output
        for k, (t, w) in enumerate(zip(ts, ws, strict=True)):
            a = sensor.sample(t, w)
            b = ref.sample(t, w)
            assert np.array_equal(a, b, equal_nan=True)
            if k % 7 == 0:  # the same t again: the same value, the filter does not advance
                assert np.array_equal(sensor.sample(t, w + 5.0), ref.sample(t, w + 5.0),
                                      equal_nan=True)  # fmt: skip
        sensor.reset()
        ref.reset()


def test_sensor_fault_injected_mid_run_and_hook_keep_the_reference_sequence():
    def hook(t, w):
        return w * 2.0 if 1.0 <= t < 1.1 else w

    sensor = ForceTorqueSensor(noise_std_force=0.3, noise_std_torque=0.01, cutoff_hz=50.0,
                               seed=5, fault_hook=hook)  # fmt: skip
    ref = RefSensor(0.3, 0.01, None, 50.0, 1e-3, 5, (), hook)
    ts, ws = _sensor_inputs(N, 23)
    for k, (t, w) in enumerate(zip(ts, ws, strict=True)):
        if k == 1500:  # repacks the state buffer: filter and noise stream carry on
            sensor.inject_fault("stale", 1.6, 0.1)
            ref.faults.append(SensorFault("stale", 1.6, 1.6 + 0.1))
        if k == 2500:
            sensor.clear_faults()
            ref.faults.clear()
        assert np.array_equal(sensor.sample(t, w), ref.sample(t, w))
    out = sensor.sample(ts[-1] + 1e-3, ws[-1])
    out[:] = 1e9  # the caller owns the returned array
    assert np.array_equal(sensor.sample(ts[-1] + 1e-3, ws[-1]), ref.sample(ts[-1] + 1e-3, ws[-1]))


def test_sensor_bias_is_read_only_and_assigning_it_takes_effect():
    sensor = ForceTorqueSensor(bias=[1.0, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="read-only"):
        sensor.bias[0] = 2.0
    sensor.bias = [0.0, 3.0, 0, 0, 0, 0]
    assert np.array_equal(sensor.sample(0.0, np.zeros(6)), [0.0, 3.0, 0, 0, 0, 0])
    with pytest.raises(ConfigurationError, match="bias"):
        sensor.bias = [1.0, 2.0]


def test_short_inputs_raise_configuration_errors_instead_of_reading_out_of_bounds():
    hand = HandOperator(100.0, 1.0, np.zeros(3), rot_stiffness=1.0)
    with pytest.raises(ConfigurationError, match="needs p"):
        hand.wrench(0.0, np.zeros(2), np.eye(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ConfigurationError, match="needs p"):
        hand.wrench(0.0, np.zeros(3), np.eye(2), np.zeros(3), np.zeros(3))
    sensor = ForceTorqueSensor(noise_std_force=1.0, seed=0)
    with pytest.raises(ConfigurationError, match=r"shape \(6,\)"):
        sensor.sample(0.0, np.zeros(3))
    ref = RefSensor(1.0, 0.0, seed=0)
    assert np.array_equal(
        sensor.sample(0.0, [1, 2, 3, 4, 5, 6]), ref.sample(0.0, np.arange(1.0, 7))
    )
