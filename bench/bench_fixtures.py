"""Benchmark: the cost per control sample of the fixture layer (median / p99 in µs).

Run: ``python bench/bench_fixtures.py [--samples N]``

Rows: a bare law's ``step`` (dynamic / kinematic PFC on the Example 1 circle), the same law
under the :class:`~vfix.fixtures.SafetySupervisor` (all checks on: input kernel, σ_min(J_g),
feasibility ratio, command limits), the sensorless wrapper without and with a
:class:`~vfix.fixtures.MomentumObserver`, the observer's ``update`` alone, the supervisor's
σ_min check alone, and a world-frame deviation Δσ_t(t, θ) projected by (34). Each law is
stepped along a slow joint-space wiggle with a constant wrench, as in bench_control.py.
"""

from __future__ import annotations

import argparse
import gc
import math
import time
from collections.abc import Callable

import numpy as np

from vfix.fixtures import GuidanceFixture, MomentumObserver, SafetySupervisor
from vfix.fixtures.guidance import WorldPathDeviation
from vfix.fixtures.supervisor_kernels import k_singular, new_state
from vfix.geometry import Circle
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
    circle = Circle([0.83, 0.0, 0.9], 0.15, orientation=SIG)
    q0 = robot.inverse_kinematics(circle.point_at(0.4), SIG)
    rng = np.random.default_rng(0)  # a noisy reading (a constant one is a stale sensor)
    wrenches = np.array([5.0, -3.0, 2.0, 0.1, 0.0, -0.1]) + 0.3 * rng.standard_normal((n + 200, 6))
    wiggle = np.array([0.02, -0.015, 0.01, 0.0, 0.01, 0.0])

    def state(i: int) -> tuple[np.ndarray, np.ndarray]:
        s = math.sin(2.0 * math.pi * 0.5 * i * DT)
        c = math.cos(2.0 * math.pi * 0.5 * i * DT)
        return q0 + wiggle * s, wiggle * (math.pi * c)

    states = [state(i) for i in range(n + 200)]

    def stepper(ctrl: object) -> Callable[[int], object]:
        q, dq = states[0]
        ctrl.reset(q, dq, 0.0)
        count = [0]  # the sample clock must advance (warm-up and timed calls in one sequence)

        def fn(i: int) -> object:
            count[0] += 1
            k = count[0] % len(states)
            q, dq = states[k]
            return ctrl.step(q, dq, wrenches[k], count[0] * DT)

        return fn

    rows: list[tuple[str, float, float]] = []
    for law in ("dynamic", "kinematic"):
        fx = GuidanceFixture(circle, level="soft", law=law)
        rows.append(
            (
                f"{law} PFC step (bare law)",
                *_timeit(stepper(fx.controller(robot, supervisor=False)), n),
            )
        )
    fx = GuidanceFixture(circle, level="soft", law="kinematic")
    sup = SafetySupervisor(fx.controller(robot, supervisor=False), robot)
    rows.append(("kinematic PFC step under SafetySupervisor", *_timeit(stepper(sup), n)))
    assert not sup.latched, sup.last_fault_message  # timed in normal operation

    class Zero:  # the supervisor's own cost: wrap a controller that costs nothing
        command_mode = "torque"
        mode_names = ("zero",)
        _cmd = np.zeros(6)

        def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
            pass

        def step(self, q: np.ndarray, dq: np.ndarray, w: np.ndarray, t: float) -> np.ndarray:
            return self._cmd

        def telemetry(self) -> dict[str, object]:
            return {}

    sup0 = SafetySupervisor(Zero(), robot)
    rows.append(("SafetySupervisor overhead (zero controller)", *_timeit(stepper(sup0), n)))
    assert not sup0.latched, sup0.last_fault_message
    fx = GuidanceFixture(circle, level="soft", sensor=False)
    rows.append(
        (
            "sensorless dynamic PFC step (no observer)",
            *_timeit(stepper(fx.controller(robot, supervisor=False)), n),
        )
    )
    fx = GuidanceFixture(circle, level="soft", sensor=False, observer=30.0)
    rows.append(
        (
            "sensorless dynamic PFC step + observer",
            *_timeit(stepper(fx.controller(robot, supervisor=False)), n),
        )
    )

    obs = MomentumObserver(robot, 30.0, DT)
    obs.reset(*states[0])
    tau = robot.gravity(q0)
    rows.append(("MomentumObserver.update", *_timeit(lambda i: obs.update(*states[i], tau), n)))
    sup_state = new_state(robot.nq)
    rows.append(
        (
            "supervisor sigma_min check (jacobian + kernel)",
            *_timeit(lambda i: k_singular(sup_state, robot.jacobian(states[i][0])), n),
        )
    )

    law = GuidanceFixture(circle, level="hard", law="kinematic").controller(robot, supervisor=False)
    law.reset(*states[0], 0.0)
    a, w = 0.02, math.pi

    def dsig(t: float, theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c, s = math.cos(theta), math.sin(theta)
        u = np.array([c, s, 0.0])
        return (
            a * math.sin(w * t) * u,
            a * w * math.cos(w * t) * u,
            -a * w * w * math.sin(w * t) * u,
        )

    dev = WorldPathDeviation(dsig, circle)
    dev.bind(law.coordinates)
    rows.append(("WorldPathDeviation (34), 3 user calls", *_timeit(lambda i: dev(i * DT), n)))

    width = max(len(r[0]) for r in rows)
    print(f"{'fixture layer, one call':<{width}}  {'median µs':>10}  {'p99 µs':>8}")
    for name, med, p99 in rows:
        print(f"{name:<{width}}  {med:10.1f}  {p99:8.1f}")


if __name__ == "__main__":
    main()
