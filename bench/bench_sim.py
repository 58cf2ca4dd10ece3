"""Benchmark of the simulated plant and the closed-loop runner (vfix.sim); prints a table.

Run: ``python bench/bench_sim.py [--steps N] [--repeat R]`` (best of R).

Rows: µs per ``MujocoPlant.step`` (torque and velocity mode, friction on, 2 and 4 substeps),
µs per ``measure`` / truth queries / sensor-wrench conversion / hand operator, µs per runner
iteration with a trivial controller (no operator, and with a hand operator), and simulated
seconds per wall second. Both wall-clock and process-CPU time are shown: on a shared machine
the CPU column is the robust one (wall includes time the process waited for a core).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from vfix.robot import Robot
from vfix.sim.operator import HandOperator
from vfix.sim.plant import MujocoPlant, PlantConfig
from vfix.sim.runner import run
from vfix.sim.trajectory import CircleTrajectory

Q0 = np.array([0.0, 0.5, 0.5, 0.0, 1.2, 0.0])


class Trivial:
    """Trivial controller: a constant command (the cheapest possible)."""

    def __init__(self, mode: str, command: np.ndarray) -> None:
        self.command_mode = mode
        self._u = command

    def reset(self, q, dq, t=0.0):
        pass

    def step(self, q, dq, wrench, t):
        return self._u

    def telemetry(self):
        return {"mode": 0}


def best_of(fn: Callable[[], None], repeat: int) -> tuple[float, float]:
    """Best wall and best CPU time [s] of ``repeat`` calls of fn."""
    wall = cpu = float("inf")
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def per_call(fn: Callable[[], object], n: int, repeat: int) -> tuple[float, float]:
    """(wall, cpu) µs per call of fn, best of ``repeat`` loops of n calls."""
    for _ in range(min(200, n)):
        fn()

    def loop() -> None:
        for _ in range(n):
            fn()

    wall, cpu = best_of(loop, repeat)
    return wall / n * 1e6, cpu / n * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=3, help="best of this many timings")
    args = parser.parse_args()
    n, rep = args.steps, max(1, args.repeat)
    robot = Robot.builtin()
    g = robot.gravity(Q0)
    zero = np.zeros(6)
    rows: list[tuple[str, float, float, bool]] = []  # name, wall µs, cpu µs, is a loop

    for substeps in (2, 4):
        for mode, cmd in (("torque", g), ("velocity", zero)):
            plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode=mode, substeps=substeps))
            plant.reset(Q0)
            w, c = per_call(lambda p=plant, u=cmd: p.step(u, zero), n, rep)
            rows.append((f"plant.step {mode:8s} substeps={substeps}", w, c, True))

    plant = MujocoPlant.from_robot(robot)
    plant.reset(Q0)
    rows.append(("plant.measure", *per_call(plant.measure, n, rep), False))
    rows.append(
        (
            "plant.tcp_pose + tcp_velocity",
            *per_call(lambda: (plant.tcp_pose(), plant.tcp_velocity()), n, rep),
            False,
        )
    )
    meas = plant.measure()
    rows.append(
        (
            "robot.wrench_sensor_to_world_tcp",
            *per_call(lambda: robot.wrench_sensor_to_world_tcp(meas.q, meas.wrench_sensor), n, rep),
            False,
        )
    )
    hand = HandOperator(300.0, 20.0, CircleTrajectory([0.83, 0.0, 0.9], 0.15, duration=10.0))
    p, R = plant.tcp_pose()
    rows.append(
        (
            "HandOperator.wrench (circle target)",
            *per_call(lambda: hand.wrench(0.5, p, R, zero[:3], zero[:3]), n, rep),
            False,
        )
    )

    duration = n * 1e-3
    for mode, cmd in (("torque", g), ("velocity", zero)):
        for label, op in (("no operator", None), ("hand operator", hand)):
            plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode=mode))

            def once(pl=plant, m=mode, u=cmd, o=op) -> None:
                pl.reset(Q0)
                run(pl, Trivial(m, u), o, duration, robot=robot)

            wall, cpu = best_of(once, rep)
            rows.append((f"runner iter {mode:8s} {label}", wall / n * 1e6, cpu / n * 1e6, True))

    head = f"{'what':44s} {'wall us':>8s} {'cpu us':>8s}"
    print(f"{head}  {'sim s/wall s':>12s} {'sim s/cpu s':>12s}")
    print("-" * 90)
    for name, w, c, loop in rows:
        extra = f"{1e3 / w:11.1f}x {1e3 / c:11.1f}x" if loop else ""
        print(f"{name:44s} {w:8.2f} {c:8.2f}  {extra}")


if __name__ == "__main__":
    main()
