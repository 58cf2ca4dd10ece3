"""Forbidden region: keep the tool inside a box corner while a hand pushes it into the walls.

Three planes meet in a vertex; the controller of Fig. 3 switches from free admittance motion to
surface following on a wall, to path following on an edge and to set-point stabilization at the
vertex, and back. The penetration is measured from the simulated plant's TCP.
"""

from __future__ import annotations

import numpy as np

import vfix
from vfix.fixtures import ForbiddenRegion, ForbiddenRegionController
from vfix.sim import HandOperator, MujocoPlant, PlantConfig, WaypointTrajectory, run


def main() -> None:
    robot = vfix.Robot.builtin()
    orientation = [0.0, np.pi / 4, np.pi - 0.1]
    corner = np.array([0.85, -0.05, 0.80])  # feasible: x > 0.85, y > -0.05, z > 0.80
    region = ForbiddenRegion.box_corner(corner)  # three planes, their edges and the vertex
    controller = ForbiddenRegionController(robot, region)

    start = corner + np.full(3, 0.06)
    drive = {"servo_bandwidth_hz": 120.0, "servo_integral_ratio": 0.5, "armature": 1.0}
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode="velocity", **drive))
    plant.reset(robot.inverse_kinematics(start, orientation))
    # the hand aims 3 cm beyond the floor, then the wall, then into the corner itself
    targets = [
        start,
        start - 0.09 * np.eye(3)[2],
        corner + np.array([0.05, -0.03, -0.03]),
        corner - 0.03,
    ]
    hand = HandOperator(500.0, 30.0, WaypointTrajectory(targets, durations=[1.0, 1.0, 1.0]))
    log = run(plant, controller, hand, 3.5, robot=robot)

    depth = -min(0.0, min(region.signed_distance(p) for p in log.p_tcp))
    states = [log.mode_names[m] for m in np.unique(log.mode)]
    print(f"states visited: {', '.join(states)}")
    force = np.linalg.norm(log.wrench_true[:, :3], axis=1).max()
    print(f"max penetration (plant): {1e3 * depth:.3f} mm, hand force up to {force:.0f} N")


if __name__ == "__main__":
    main()
