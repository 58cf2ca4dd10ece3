"""Guidance fixture on a circle: declare a Table I row, guide the tool by hand, push it off.

The fixture of the paper's Example 1 (static, soft, path, dynamic PFC (39), (41), (42)) on
its circle (r = 0.15 m, centre [0.83, 0, 0.9] m, σ_r = [0, π/4, π − 0.1] rad), wrapped in the
safety supervisor. A simulated hand (spring-damper, 300 N/m) drags the tool a quarter turn
around the circle in 4 s; from 1.5 s to 3.5 s it also pushes 40 N down (−z, along −e_⋔). The
soft fixture yields by about F/k_⊥ = 8 mm and springs back; along the circle the tool follows the
hand. Headless, about 5 s of simulated time.

Run: ``python examples/01_guidance_fixture.py``
"""

from __future__ import annotations

import math

import numpy as np

from vfix.fixtures import GuidanceFixture
from vfix.geometry import Circle
from vfix.robot import Robot
from vfix.sim import (
    CircleTrajectory,
    ForceTorqueSensor,
    HandOperator,
    MujocoPlant,
    PlantConfig,
    ScriptedPush,
    run,
)

SIGMA_R = [0.0, math.pi / 4.0, math.pi - 0.1]


def main() -> None:
    """Build, run and summarize the example."""
    robot = Robot.builtin()
    circle = Circle([0.83, 0.0, 0.9], 0.15, orientation=SIGMA_R)

    fixture = GuidanceFixture(circle, level="soft", law="dynamic", orientation="soft")
    print(f"row: {fixture.row.scenario}  equations: {' '.join(fixture.equations)}")
    controller = fixture.controller(robot, dt=1e-3)  # supervised (SafetySupervisor) by default

    q0 = robot.inverse_kinematics(circle.point_at(0.0), SIGMA_R)
    sensor = ForceTorqueSensor(noise_std_force=0.5, noise_std_torque=0.02, seed=1)
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode="torque"), sensor=sensor)
    plant.reset(q0)

    target = CircleTrajectory(
        circle.center, circle.radius, angle=math.pi / 2, duration=4.0, start_time=0.3
    )
    hand = HandOperator(300.0, 40.0, target, max_force=60.0)
    push = ScriptedPush(1.5, 2.0, [0.0, 0.0, -1.0], 40.0, ramp=0.3)
    log = run(plant, controller, hand + push, 5.0, robot=robot)

    xi = np.array([circle.closest_point(p).xi for p in log.p_tcp])
    arc = log.telemetry["eta"][:, 0]
    pushed = (log.t > 2.2) & (log.t < 3.2)
    k = fixture.impedance.normal.k
    print(f"arc length travelled:        {arc[-1] - arc[0]:.3f} m (quarter turn: 0.236 m)")
    # e_⋔ = e_∥ × e_⊥ = −z here, so the downward push deflects ξ3 positively; the hand's
    # 300 N/m spring, pulling back towards its target on the circle, shares the load
    expected = 40.0 / (k + 300.0)
    print(f"xi3 during the 40 N push:    {1e3 * xi[pushed, 1].mean():+.2f} mm", end="")
    print(f" (F/(k_perp + K_hand) = {1e3 * expected:+.2f} mm)")
    print(f"max |xi1| (radial):          {1e3 * np.abs(xi[:, 0]).max():.2f} mm")
    print(f"|xi| at the end:             {1e3 * np.linalg.norm(xi[-1]):.2f} mm")
    print(f"supervisor faults:           {controller.fault_names or 'none'}")


if __name__ == "__main__":
    main()
