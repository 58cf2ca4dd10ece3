"""Benchmark of the simulated operator and F/T sensor (vfix.sim); prints a table.

Run: ``python bench/bench_operator.py [--samples N] [--before SRC]``.

Every row times single calls (``time.perf_counter_ns`` around each call, garbage collector
off, after 200 warm-up calls) over a sequence of 1 ms samples with synthetic, smoothly moving
TCP poses near the hand target, and prints the median and the 99th percentile [µs] next to the
goal of issue 3. The objects are built as the builtin scenarios build them: ``ex2`` is
paper-ex2 (cubic spline path, hand on :class:`ManifoldWaypoints` with low-passed tremor and the
rotational spring, two manifold-frame pushes), ``sec4`` the paper paraboloid of paper-sec4.

``--before SRC`` also runs the same rows against another source tree (e.g. an older checkout's
``src``, exported with ``git archive``) in a subprocess and prints both columns: before/after.
Each row is the best (lowest) median of ``--repeat`` passes, with that pass's p99.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np

from vfix.geometry import CubicSplineCurve, Paraboloid
from vfix.geometry.rotations import matrix_from_euler_zyx
from vfix.scenarios.factories import ManifoldWaypoints
from vfix.sim.operator import CompositeOperator, HandOperator, ScriptedPush, TremorNoise
from vfix.sim.sensors import ForceTorqueSensor
from vfix.sim.trajectory import CircleTrajectory, WaypointTrajectory

EX2_POINTS = [
    [0.70, -0.20, 0.90],
    [0.78, -0.10, 0.95],
    [0.86, 0.00, 0.88],
    [0.94, 0.08, 0.93],
    [1.00, 0.18, 0.86],
]
EULER = [0.0, math.pi / 4, math.pi - 0.1]


def hand(target: object, seed: int = 1000) -> HandOperator:
    """The builtin scenarios' hand: 400 N/m, 25 Ns/m, rotational spring, 3 Hz tremor."""
    return HandOperator(
        400.0,
        25.0,
        target,
        rot_stiffness=1.5,
        rot_damping=0.1,
        force_noise_std=0.5,
        noise_cutoff_hz=3.0,
        max_force=80.0,
        noise_dt=1e-3,
        seed=seed,
    )


def inputs(target: object, t0: float, n: int) -> list[tuple]:
    """(t, p, R, v, ω) per 1 ms sample: the target plus a slowly varying offset and rotation."""
    R0 = matrix_from_euler_zyx(np.array(EULER))
    out = []
    for k in range(n):
        t = t0 + 1e-3 * k
        pd, vd = target.evaluate(t)  # type: ignore[attr-defined]
        off = 0.004 * np.array([math.sin(3.1 * t), math.cos(2.3 * t), math.sin(1.7 * t)])
        a = 0.05 * math.sin(1.3 * t)
        Rz = np.array(
            [[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0, 0, 1]]
        )
        out.append(
            (t, pd + off, Rz @ R0, 0.9 * vd, np.array([0.0, 0.0, 0.065 * math.cos(1.3 * t)]))
        )
    return out


def per_call(fn: Callable[..., object], args: list[tuple], reset: Callable[[], None]) -> np.ndarray:
    """Per-call wall times [µs] of fn(*a) over ``args`` (after a reset and 200 warm-up calls)."""
    reset()
    for a in args[:200]:
        fn(*a)
    reset()
    pc = time.perf_counter_ns
    dt = np.empty(len(args))
    gc.disable()
    try:
        for i, a in enumerate(args):
            t0 = pc()
            fn(*a)
            dt[i] = pc() - t0
    finally:
        gc.enable()
    return dt * 1e-3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=3, help="passes per row (best median)")
    parser.add_argument("--before", default=None, help="source tree to compare with")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    n = max(300, args.samples)
    before: dict[str, list[float]] = {}
    if args.before:
        env = dict(os.environ, PYTHONPATH=os.path.abspath(args.before))
        cmd = [sys.executable, __file__, "--json", "--samples", str(n), "--repeat",
               str(args.repeat)]  # fmt: skip
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
        before = json.loads(res.stdout.strip().splitlines()[-1])

    spline = CubicSplineCurve(EX2_POINTS, orientation=EULER)
    ex2_target = ManifoldWaypoints(
        spline, [[0.0], [1.0], [0.0]], [6.0, 7.0], start_time=0.5, normalized=True
    )
    par = Paraboloid.paper()
    sec4_target = ManifoldWaypoints(
        par,
        [[0.0, 0.0], [0.08, 0.0], [0.0, 0.08], [-0.08, 0.0], [0.0, -0.08], [0.08, 0.0], [0.0, 0.0]],
        [2.0, 2.5, 2.5, 2.5, 2.5, 2.0],
        start_time=0.5,
    )
    circle = CircleTrajectory([0.83, 0.0, 0.9], 0.15, duration=10.0, start_time=0.5)
    wp = WaypointTrajectory(
        [[1.094, 0.02, 1.077], [1.0, 0.05, 0.9], [0.9, -0.05, 0.85]], durations=[3.0, 3.0]
    )
    ex2_in = inputs(ex2_target, 1.0, n)
    ex2_push_in = inputs(ex2_target, 8.6, min(n, 1800))  # inside the push window
    sec4_in = inputs(sec4_target, 1.0, n)
    sec4_push_in = inputs(sec4_target, 3.55, min(n, 1400))
    circle_in = inputs(circle, 1.0, n)
    wp_in = inputs(wp, 0.5, n)

    push_ex2 = ScriptedPush(8.5, 2.0, "normal", 60.0, frame="manifold", ramp=0.4, manifold=spline)
    push_sec4 = ScriptedPush(3.5, 1.5, "normal", -20.0, frame="manifold", ramp=0.3, manifold=par)
    push_world = ScriptedPush(8.5, 2.0, [0.0, 0.0, -1.0], 60.0, ramp=0.4)
    h_ex2 = hand(ex2_target)
    composite = CompositeOperator(
        [
            hand(ex2_target),
            push_ex2,
            ScriptedPush(10.5, 2.0, "binormal", -50.0, frame="manifold", ramp=0.4, manifold=spline),
        ]
    )
    tremor = TremorNoise(0.5, cutoff_hz=3.0, seed=3)
    sensor = ForceTorqueSensor(
        noise_std_force=0.2,
        noise_std_torque=0.005,
        bias=[0.3, -0.2, 0.4, 0.01, -0.01, 0.005],
        cutoff_hz=200.0,
        dt=1e-3,
        seed=0,
    )
    w_true = np.array([3.0, -2.0, 10.0, 0.1, 0.2, -0.05])
    sensor_in = [(1e-3 * k, w_true) for k in range(n)]
    sensor_plain = ForceTorqueSensor()

    rows = [
        ("HandOperator ex2 (spline ManifoldWaypoints)", h_ex2.wrench, ex2_in, h_ex2.reset, 6.0),
    ]
    for label, target, ins in (
        ("HandOperator sec4 (paraboloid waypoints)", sec4_target, sec4_in),
        ("HandOperator circle target", circle, circle_in),
        ("HandOperator straight waypoints", wp, wp_in),
    ):
        h = hand(target)
        rows.append((label, h.wrench, ins, h.reset, math.nan))
    rows += [
        ("ScriptedPush manifold ex2 spline (window)", push_ex2.wrench, ex2_push_in,
         push_ex2.reset, 4.0),
        ("ScriptedPush manifold sec4 paraboloid", push_sec4.wrench, sec4_push_in,
         push_sec4.reset, 4.0),
        ("ScriptedPush world frame (window)", push_world.wrench, ex2_push_in, push_world.reset,
         math.nan),
        ("CompositeOperator ex2 (hand + 2 pushes)", composite.wrench, ex2_push_in,
         composite.reset, math.nan),
        ("TremorNoise (3 Hz low-pass)", tremor.wrench, ex2_in, tremor.reset, math.nan),
        ("ForceTorqueSensor.sample noise+LPF+bias", sensor.sample, sensor_in, sensor.reset, 2.0),
        ("ForceTorqueSensor.sample ideal", sensor_plain.sample, sensor_in, sensor_plain.reset,
         math.nan),
    ]  # fmt: skip
    results: dict[str, list[float]] = {}
    for label, fn, ins, reset, _goal in rows:
        best = [math.inf, math.inf]
        for _ in range(max(1, args.repeat)):
            dt = per_call(fn, ins, reset)
            med = float(np.median(dt))
            if med < best[0]:
                best = [med, float(np.percentile(dt, 99))]
        results[label] = best
    if args.json:
        print(json.dumps(results))
        return
    head = f"{'what (us per call)':44s}"
    if before:
        head += f" {'before med':>10s} {'p99':>7s} "
    print(f"{head} {'median':>7s} {'p99':>7s} {'goal':>5s}  calls")
    print("-" * len(head + "  median     p99  goal  calls"))
    for label, _fn, ins, _reset, goal in rows:
        med, p99 = results[label]
        line = f"{label:44s}"
        if before:
            b_med, b_p99 = before.get(label, [math.nan, math.nan])
            line += f" {b_med:10.2f} {b_p99:7.2f} "
        g = "" if math.isnan(goal) else f"{goal:5.1f}"
        print(f"{line} {med:7.2f} {p99:7.2f} {g:>5s}  {len(ins)}")


if __name__ == "__main__":
    main()
