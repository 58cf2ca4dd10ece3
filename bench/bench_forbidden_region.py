"""Benchmark: µs per control step of the forbidden-region controller vs. the number of patches.

For M = 1, 3, 10, 50, 200 patches (a box corner of three planes plus M − 3 random bounded
planes, spheres and cubic B-spline patches scattered around the workspace, none closer than
2 cm to the corner's feasible cell, each with its feasible side facing the cell), the
controller is stepped on an exact kinematic plant (q ← q + T_s q̇_ref) in three states:

* FREE: the TCP moves freely inside the corner cell (a slow circle, no contact);
* SURFACE: the TCP slides on the floor plane z under a downward push;
* EDGE: the TCP slides along the x|z edge under a push into both planes.

Reported: median and 99th percentile of the wall time of ``controller.step`` [µs], and, for
reference, ``robot.compute`` alone (one Pinocchio pass, the floor of any law) and the plain
AdmittanceController step.

With ``--plant`` it also prints the penetrations measured on the MuJoCo plant (velocity servo,
joint friction, F/T noise) for the scenarios of tests/test_forbidden_region_plant.py, for the
plant's default drive (30 Hz velocity loop, no reflected rotor inertia) and a stiff industrial
drive (100 Hz, armature 2.0/2.0/1.5/0.3/0.3/0.2 kg m²). Run::

    python bench/bench_forbidden_region.py [--steps 3000] [--plant]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from vfix.control.admittance import AdmittanceController
from vfix.fixtures.forbidden_region import ForbiddenRegionController
from vfix.fixtures.intersection import intersect_surfaces
from vfix.fixtures.region import ForbiddenRegion, Patch
from vfix.geometry import BSplineSurface, Plane, Sphere
from vfix.robot import Robot

SIGMA_R = np.array([0.0, math.pi / 4.0, math.pi - 0.1])
CORNER = np.array([0.95, -0.05, 0.85])


def random_patches(n: int, rng: np.random.Generator) -> list[Patch]:
    """n random bounded patches in the workspace, at least 2 cm away from the corner cell."""
    out: list[Patch] = []
    lo = np.array([0.55, -0.45, 0.55])
    hi = np.array([1.35, 0.45, 1.3])
    cell_lo, cell_hi = CORNER - 0.02, CORNER + 0.17
    ticks = np.linspace(0.0, 1.0, 5)
    cell_probes = [
        cell_lo + (cell_hi - cell_lo) * np.array([a, b, c])
        for a in ticks
        for b in ticks
        for c in ticks
    ]
    while len(out) < n:
        c = rng.uniform(lo, hi)
        size = rng.uniform(0.02, 0.06)
        if np.all(c > cell_lo - size) and np.all(c < cell_hi + size):
            continue
        kind = len(out) % 3
        if kind == 0:
            s = Plane(c, rng.normal(size=3), bounds=[[-size, size], [-size, size]])
        elif kind == 1:
            s = Sphere(c, size)
        else:
            g = np.empty((4, 4, 3))
            for a in range(4):
                for b in range(4):
                    g[a, b] = c + size * np.array([(a - 1.5) / 1.5, (b - 1.5) / 1.5, 0.0])
                    g[a, b, 2] += 0.01 * rng.normal()
            s = BSplineSurface(g)
        # the feasible side faces the cell: a patch whose extent's forbidden side held the
        # cell would forbid the TCP's position (docs/fixtures.md, "Bounded patches")
        probe = Patch(s, +1)
        side = -1 if any(probe.signed_distance(x) < 0.0 for x in cell_probes) else +1
        out.append(Patch(s, side, f"r{len(out)}"))
    return out


def make_region(M: int, rng: np.random.Generator) -> ForbiddenRegion:
    """Box corner (patches x, y, z with their edges and vertex) plus M − 3 random patches."""
    corner = ForbiddenRegion.box_corner(CORNER, extent=0.5)
    order = [2, 0, 1][: min(M, 3)]  # z (floor) first, then x, y
    keep = [corner.patches[i] for i in order]
    new = {old: k for k, old in enumerate(order)}
    edges = [
        (new[e.patches[0]], new[e.patches[1]], e.curve)
        for e in corner.edges
        if set(e.patches) <= set(order)
    ]
    verts = [
        (*(new[i] for i in v.patches), v.point)
        for v in corner.vertices
        if set(v.patches) <= set(order)
    ]
    patches = keep + (random_patches(M - 3, rng) if M > 3 else [])
    return ForbiddenRegion(patches, edges=edges, vertices=verts)


def timed_run(
    ctrl: ForbiddenRegionController,
    robot: Robot,
    q: np.ndarray,
    wrench_fn,
    steps: int,
    mode_prefix: str,
) -> tuple[np.ndarray, float]:
    """Step the controller on a kinematic plant; returns (step times [s], fraction of samples
    in a mode whose name starts with ``mode_prefix``)."""
    dt = ctrl.dt
    dq = np.zeros(6)
    ctrl.reset(q, dq, 0.0)
    times = np.empty(steps)
    hits = 0
    for k in range(steps):
        t = k * dt
        w = wrench_fn(t)
        t0 = time.perf_counter()
        dq = ctrl.step(q, dq, w, t)
        times[k] = time.perf_counter() - t0
        q = q + dt * dq
        if ctrl.mode_names[ctrl._mode].startswith(mode_prefix):
            hits += 1
    return times, hits / steps


def plant_penetrations(robot: Robot) -> None:
    """Penetration [mm] of the plant's TCP (max over the run) per scenario and drive."""
    from vfix.sim.operator import CompositeOperator, HandOperator, ScriptedPush
    from vfix.sim.plant import MujocoPlant, PlantConfig
    from vfix.sim.runner import run
    from vfix.sim.sensors import ForceTorqueSensor
    from vfix.sim.trajectory import WaypointTrajectory

    drives = {
        "default 30 Hz": {"servo_bandwidth_hz": 30.0},
        "stiff 100 Hz+arm": {
            "servo_bandwidth_hz": 100.0,
            "armature": (2.0, 2.0, 1.5, 0.3, 0.3, 0.2),
        },
    }

    def plant(q0: np.ndarray, cfg: dict, seed: int = 0) -> MujocoPlant:
        sensor = ForceTorqueSensor(noise_std_force=0.3, noise_std_torque=0.02, seed=seed)
        pl = MujocoPlant.from_robot(
            robot, PlantConfig(command_mode="velocity", **cfg), sensor=sensor
        )
        pl.reset(q0)
        return pl

    def q_at(p: np.ndarray) -> np.ndarray:
        return robot.inverse_kinematics(np.asarray(p, dtype=float), SIGMA_R)

    ex4 = ForbiddenRegion.example4()
    corner = ForbiddenRegion.box_corner(CORNER)
    c = CORNER
    s3 = 1.0 / math.sqrt(3.0)
    p0 = np.array([1.094, 0.02, 1.077])
    ex4_pts = [p0, [0.95, 0.0, 0.85], [0.95, 0.08, 0.85], [1.2, 0.05, 0.95],
               [1.15, 0.0, 0.6], [1.05, 0.0, 0.6], [1.0, 0.0, 1.0]]  # fmt: skip
    corner_pts = c + np.array([[0.06, 0.06, 0.06], [-0.03, 0.06, 0.06], [-0.03, 0.06, -0.03],
                               [-0.03, -0.03, -0.03]])  # fmt: skip
    print()
    print(f"{'scenario':<44} | " + " | ".join(f"{d:>16}" for d in drives))
    rows: dict[str, list[str]] = {}
    for cfg in drives.values():
        ctrl = ForbiddenRegionController(robot, ex4, orientation_reference=SIGMA_R)
        hand = HandOperator(
            300.0,
            10.0,
            WaypointTrajectory(ex4_pts, durations=1.0),
            max_force=100.0,
            force_noise_std=0.3,
            noise_cutoff_hz=10.0,
            seed=1,
        )
        log = run(plant(q_at(p0), cfg), ctrl, hand, 6.5, robot=robot, telemetry=False)
        pen = max(0.0, -ex4.signed_distances(log.p_tcp).min())
        rows.setdefault("Example 4, path A-G (hand <= 100 N)", []).append(f"{pen * 1e3:16.4f}")
        ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R)
        op = CompositeOperator([
            HandOperator(250.0, 15.0, WaypointTrajectory(corner_pts, durations=0.8),
                         max_force=30.0, force_noise_std=0.5, noise_cutoff_hz=10.0, seed=3),
            ScriptedPush(0.9, 0.5, [-1.0, 0.0, 0.0], 70.0, ramp=0.1),
            ScriptedPush(1.7, 0.5, [-1.0, 0.0, -1.0], 70.0, ramp=0.1),
            ScriptedPush(2.5, 0.6, [-s3, -s3, -s3], 70.0, ramp=0.1),
        ])  # fmt: skip
        log = run(plant(q_at(corner_pts[0]), cfg), ctrl, op, 3.2, robot=robot, telemetry=False)
        pen = max(0.0, -corner.signed_distances(log.p_tcp).min())
        rows.setdefault("box corner: face, edge, vertex (<= 100 N)", []).append(
            f"{pen * 1e3:16.4f}"
        )
        worst = 0.0
        for axis in range(3):
            off = np.full(3, 0.05)
            off[axis] = 0.0005
            d = np.zeros(3)
            d[axis] = -1.0
            ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R)
            log = run(plant(q_at(c + off), cfg), ctrl, ScriptedPush(0.1, 0.6, d, 100.0, ramp=0.1),
                      0.8, robot=robot, telemetry=False)  # fmt: skip
            worst = max(worst, -corner.signed_distances(log.p_tcp).min())
        rows.setdefault("box corner: 100 N normal push, worst face", []).append(
            f"{worst * 1e3:16.4f}"
        )
        rng = np.random.default_rng(2024)
        ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R)
        pl = plant(q_at(c + 0.05), cfg)
        worst = 0.0
        for trial in range(50):
            start = c + rng.uniform(0.02, 0.08, 3)
            targets = [start] + [c + rng.uniform(-0.05, 0.1, 3) for _ in range(3)]
            hand = HandOperator(rng.uniform(150.0, 400.0), rng.uniform(5.0, 20.0),
                                WaypointTrajectory(targets, durations=0.5), max_force=100.0,
                                force_noise_std=0.5, seed=trial)  # fmt: skip
            pl.reset(q_at(start))
            log = run(pl, ctrl, hand, 1.5, robot=robot, telemetry=False)
            worst = max(worst, -corner.signed_distances(log.p_tcp).min())
        rows.setdefault("50 random hand trials (<= 100 N), worst", []).append(
            f"{worst * 1e3:16.4f}"
        )
    for name, vals in rows.items():
        print(f"{name:<44} | " + " | ".join(vals))
    print("(penetration [mm] = max(0, -min signed distance) of the plant's TCP)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--plant", action="store_true", help="also the (5c) penetrations")
    args = parser.parse_args()
    rng = np.random.default_rng(7)
    robot = Robot.builtin()
    dq0 = np.zeros(6)

    def q_at(p: np.ndarray) -> np.ndarray:
        return robot.inverse_kinematics(p, SIGMA_R)

    # reference costs
    q_free = q_at(CORNER + np.array([0.08, 0.08, 0.08]))
    n = args.steps
    t_comp = np.empty(n)
    for k in range(n):
        t0 = time.perf_counter()
        robot.compute(q_free, dq0)
        t_comp[k] = time.perf_counter() - t0
    adm = AdmittanceController(robot, orientation="hard", orientation_reference=SIGMA_R)
    adm.reset(q_free, dq0)
    t_adm = np.empty(n)
    w0 = np.zeros(6)
    for k in range(n):
        t0 = time.perf_counter()
        adm.step(q_free, dq0, w0, k * 1e-3)
        t_adm[k] = time.perf_counter() - t0

    def us(a: np.ndarray) -> str:
        return f"{np.median(a) * 1e6:7.1f} {np.percentile(a, 99) * 1e6:7.1f}"

    print(f"reference: robot.compute  median/p99 [us] {us(t_comp)}")
    print(f"reference: admittance     median/p99 [us] {us(t_adm)}")
    print()
    print(f"{'M':>4} | {'FREE med':>8} {'p99':>7} | {'SURF med':>8} {'p99':>7} | "
          f"{'EDGE med':>8} {'p99':>7} | in-state fraction F/S/E")  # fmt: skip

    def free_wrench(t: float) -> np.ndarray:
        w = np.zeros(6)
        w[0] = 6.0 * math.cos(2.0 * math.pi * 0.5 * t)
        w[1] = 6.0 * math.sin(2.0 * math.pi * 0.5 * t)
        return w

    def surface_wrench(t: float) -> np.ndarray:
        return np.array([8.0 * math.cos(math.pi * t), 8.0, -40.0, 0.0, 0.0, 0.0])

    def edge_wrench(t: float) -> np.ndarray:
        return np.array([-30.0, 8.0, -30.0, 0.0, 0.0, 0.0])

    for M in (1, 3, 10, 50, 200):
        region = make_region(M, rng)
        row = []
        fr = []
        for start, fn, prefix in (
            (CORNER + np.array([0.08, 0.08, 0.08]), free_wrench, "FREE"),
            (CORNER + np.array([0.08, 0.05, 0.0003]), surface_wrench, "SURFACE"),
            (
                CORNER + np.array([0.0003, 0.04, 0.0003]),
                edge_wrench,
                "EDGE" if M >= 2 else "SURFACE",
            ),
        ):
            ctrl = ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R)
            ts, frac = timed_run(ctrl, robot, q_at(start), fn, n, prefix)
            row.append(us(ts[n // 10 :]))
            fr.append(f"{frac:.2f}")
        print(f"{M:>4} | {row[0]} | {row[1]} | {row[2]} | {'/'.join(fr)}")
    # a check that the corner's edges exist as expected
    c = ForbiddenRegion.box_corner(CORNER)
    if len(intersect_surfaces(c.patches[0].surface, c.patches[2].surface)) != 1:
        raise RuntimeError("box corner planes x and z must meet in one line")
    if args.plant:
        plant_penetrations(robot)


if __name__ == "__main__":
    main()
