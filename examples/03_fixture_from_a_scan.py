"""Fixtures from the workpiece: a scanned patch becomes a hard surface fixture, a taught seam a
hard path fixture.

A synthetic scan of a saddle-shaped panel (3000 points, σ = 0.1 mm noise, 2 % outliers) is
fitted with ``fit_surface`` (a bicubic B-spline); a seam "taught" on it (400 noisy points of a
curve across the panel, in recording order) is fitted with ``fit_curve``. Each becomes a hard
kinematic fixture on the simulated arm, and a 10 N push (along and into the panel) moves the
tool over the fit; the script prints the fit reports and the largest distance of the plant's
TCP from the fitted manifold. Headless, 2 × 1 s of simulated time.

Run: ``python examples/03_fixture_from_a_scan.py``
"""

from __future__ import annotations

import math

import numpy as np

from vfix.fixtures import GuidanceFixture
from vfix.geometry import fit_curve, fit_surface
from vfix.robot import Robot
from vfix.sim import MujocoPlant, PlantConfig, ScriptedPush, run

SIGMA_R = [0.0, math.pi / 4.0, math.pi - 0.1]  # tool orientation σ_r [rad], ZYX


def panel(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The true panel: z = 0.9 + (x̃² − ỹ²)/0.6 m around (0.85, 0)."""
    return 0.9 + ((x - 0.85) ** 2 - y**2) / 0.6


def noisy(rng: np.random.Generator, P: np.ndarray) -> np.ndarray:
    P = P + rng.normal(0.0, 1e-4, P.shape)
    out = rng.random(len(P)) < 0.02
    P[out, 2] += rng.uniform(1e-3, 5e-3, out.sum())
    return P


def hold(robot: Robot, manifold, start: np.ndarray, direction) -> tuple[float, float]:
    """Hard kinematic fixture on ``manifold``, 10 N push: (max distance [mm], travel [mm])."""
    ctrl = GuidanceFixture(manifold, level="hard", law="kinematic").controller(robot)
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode="velocity"))
    plant.reset(robot.inverse_kinematics(start, SIGMA_R))
    push = ScriptedPush(start=0.1, duration=0.8, direction=direction, magnitude=10.0, ramp=0.3)
    log = run(plant, ctrl, push, 1.0, robot=robot)
    th, dist = None, []
    for p in log.p_tcp:
        pr = manifold.closest_point(p, th)
        th = pr.theta
        dist.append(abs(pr.distance) if manifold.k == 2 else pr.distance)
    return 1e3 * max(dist), 1e3 * float(np.linalg.norm(log.p_tcp[-1] - log.p_tcp[0]))


def main() -> None:
    rng = np.random.default_rng(0)
    xy = rng.uniform([0.75, -0.1], [0.95, 0.1], (3000, 2))
    scan = noisy(rng, np.column_stack([xy, panel(xy[:, 0], xy[:, 1])]))
    surface = fit_surface(scan, orientation=SIGMA_R)
    print("scan:", surface.fit_report.summary())

    s = np.linspace(0.0, 1.0, 400)
    x, y = 0.78 + 0.14 * s, -0.06 + 0.12 * s + 0.02 * np.sin(3 * s)
    seam = fit_curve(noisy(rng, np.column_stack([x, y, panel(x, y)])), orientation=SIGMA_R)
    print("seam:", seam.fit_report.summary())

    robot = Robot.builtin()
    d, travel = hold(robot, surface, surface.point_at([0.4, 0.5]), [1.0, 0.6, -1.0])
    print(f"surface fixture: TCP within {d:.3f} mm of the fit over {travel:.0f} mm of travel")
    d, travel = hold(robot, seam, seam.point_at(0.02), [1.0, 1.0, 0.0])
    print(f"path fixture:    TCP within {d:.3f} mm of the fit over {travel:.0f} mm of travel")


if __name__ == "__main__":
    main()
