"""Benchmark: one control sample of every law (median / p99 in µs), next to its parts.

Run: ``/work/venv/bin/python bench/bench_control.py [--samples N]``

Each law is reset on its manifold and then stepped along a slow joint-space wiggle (so the
warm-started projections do real work) with a constant operator wrench. ``step`` includes
``robot.compute`` and ``coordinates.update``; those are also timed alone, and the difference is
the cost of the law itself (references, position/orientation law, feedback, one numba kernel).
"""

from __future__ import annotations

import argparse
import gc
import math
import time
from collections.abc import Callable

import numpy as np

from vfix.control import (
    AdmittanceController,
    DynamicPFC,
    DynamicSFC,
    KinematicPFC,
    KinematicSFC,
)
from vfix.geometry import Circle, Paraboloid
from vfix.robot import Robot

SIG = np.array([0.0, math.pi / 4, math.pi - 0.1])
DT = 1e-3


def _timeit(fn: Callable[[int], object], n: int) -> tuple[float, float]:
    for i in range(200):  # warm-up (numba dispatch, caches)
        fn(i)
    ts = np.empty(n)
    gc.disable()
    try:
        for i in range(n):
            t0 = time.perf_counter_ns()
            fn(i)
            ts[i] = time.perf_counter_ns() - t0
    finally:
        gc.enable()
    return float(np.median(ts)) / 1e3, float(np.percentile(ts, 99)) / 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=5000)
    args = parser.parse_args()
    n = args.samples

    robot = Robot.builtin()
    surface = Paraboloid.paper()
    circle = Circle([0.83, 0.0, 0.9], 0.15, orientation=SIG)
    q_s = robot.inverse_kinematics(surface.point_at(np.array([0.02, -0.01])), SIG)
    q_p = robot.inverse_kinematics(circle.point_at(0.4), SIG)
    w = np.array([3.0, -2.0, 5.0, 0.1, -0.2, 0.05])
    wiggle = 0.002 * np.array([1.0, -0.7, 0.5, 0.3, -0.4, 0.6])

    def state(q0: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray]:
        s = 2 * math.pi * 0.5 * i * DT
        return q0 + wiggle * math.sin(s), wiggle * math.pi * math.cos(s)

    cases = [
        ("dynamic SFC (soft/soft)", DynamicSFC(robot, surface), q_s),
        ("kinematic SFC (hard/hard)", KinematicSFC(robot, surface), q_s),
        ("dynamic PFC (soft/soft)", DynamicPFC(robot, circle), q_p),
        ("kinematic PFC (hard/hard)", KinematicPFC(robot, circle), q_p),
        (
            "kinematic PFC, analytic J_a",
            KinematicPFC(robot, circle, orientation_jacobian="analytic"),
            q_p,
        ),
        ("admittance", AdmittanceController(robot), q_p),
    ]
    rows: list[tuple[str, float, float, float, float, float]] = []
    for name, ctl, q0 in cases:
        q, dq = state(q0, 0)
        ctl.reset(q, dq, 0.0)
        states = [state(q0, i) for i in range(n + 200)]
        step_med, step_p99 = _timeit(
            lambda i, c=ctl, st=states: c.step(st[i][0], st[i][1], w, i * DT), n
        )
        comp_med, _ = _timeit(lambda i, st=states: robot.compute(st[i][0], st[i][1]), n)
        coords = getattr(ctl, "coordinates", None)
        if coords is not None:
            pre = []
            for qq, dd in states:
                rs = robot.compute(qq, dd)
                pre.append((rs.p, rs.J @ dd, rs.J, rs.Jdot_qdot))
            upd_med, _ = _timeit(lambda i, c=coords, pr=pre: c.update(*pr[i]), n)
        else:
            upd_med = 0.0
        rows.append((name, step_med, step_p99, comp_med, upd_med, step_med - comp_med - upd_med))

    print(f"one control sample, {n} samples each (µs; p99/median in the last column)")
    hdr = (
        f"{'law':30s} {'step med':>9s} {'step p99':>9s} {'compute':>8s} {'update':>8s} "
        f"{'law only':>9s} {'p99/med':>8s}"
    )
    print(hdr)
    print("-" * len(hdr))
    for name, med, p99, comp, upd, own in rows:
        print(
            f"{name:30s} {med:9.1f} {p99:9.1f} {comp:8.1f} {upd:8.1f} {own:9.1f} {p99 / med:8.2f}"
        )


if __name__ == "__main__":
    main()
