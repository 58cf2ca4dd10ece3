"""Issue property (v): a hard path fixture under realistic plant effects.

Plant (MuJoCo): joint friction on (viscous + Coulomb with stiction), F/T sensor noise 0.3 N /
0.01 N m with a bias, 1 ms sampling, and a payload of 7.7 kg at the tool while the controller's
Pinocchio model assumes 7.0 kg (10 % payload-mass mismatch, 0.7 kg ≈ 6.9 N of unmodelled
weight). The operator's hand pulls the tool a quarter of the circle of Example 1 in 3 s.
|ξ| is measured from the PLANT's TCP positions, projected onto the circle here.

Bounds and why:
* kinematic PFC (43), (45), Table VI: the joint-velocity servo's integral action rejects the
  unmodelled weight and the friction; what remains is the servo's finite bandwidth acting on the
  hand's push. Bound 0.05 mm (measured ≈ 0.015 mm).
* dynamic PFC (39), (41), Table III (with integral action): the torque law feeds the model's
  gravity and a smooth friction model forward, so the mismatch (6.9 N) and the plant's stiction
  at joint-velocity reversals act on the closed loop e''' + a2 e'' + a1 e' + a0 e = F/Λ. For a
  Cartesian mass Λ ≈ 10 kg and a_ξ,1 = 2028 s⁻² a 7 N step gives a transient of about
  7 / (10 · 2028) m ≈ 0.35 mm before the integral term removes it; friction reversals add
  similar spikes (the paper's Example 1 notes the same). Bound 0.6 mm (measured ≈ 0.42 mm;
  0.35 mm with an exact payload model).
"""

from __future__ import annotations

import numpy as np
import pytest

from vfix.fixtures import GuidanceFixture
from vfix.geometry import Circle
from vfix.robot import Robot
from vfix.sim import (
    CircleTrajectory,
    ForceTorqueSensor,
    HandOperator,
    MujocoPlant,
    PlantConfig,
    run,
)

E = [0.0, np.pi / 4, np.pi - 0.1]
BOUND = {"kinematic": 0.05e-3, "dynamic": 0.6e-3}


@pytest.mark.parametrize("law", ["kinematic", "dynamic"])
def test_hard_path_fixture_bounds_plant_xi_with_friction_noise_and_payload_mismatch(law):
    model = Robot.builtin().with_payload(7.0)
    circle = Circle([0.83, 0.0, 0.9], 0.15, orientation=E)
    ctrl = GuidanceFixture(circle, level="hard", law=law).controller(model)
    sensor = ForceTorqueSensor(
        noise_std_force=0.3, noise_std_torque=0.01, bias=[0.3, -0.2, 0.4, 0, 0, 0], seed=1
    )
    plant = MujocoPlant.from_robot(
        model,
        PlantConfig(command_mode=ctrl.command_mode, friction=True, payload_mass=7.7),
        sensor=sensor,
    )
    plant.reset(model.inverse_kinematics([0.98, 0.0, 0.9], E))
    target = CircleTrajectory([0.83, 0.0, 0.9], 0.15, angle=np.pi / 2, duration=3.0, start_time=0.2)
    log = run(plant, ctrl, HandOperator(400.0, 25.0, target, max_force=60.0), 3.5, robot=model)

    theta, xi = None, []
    for p in log.p_tcp:
        pr = circle.closest_point(p, theta)
        theta = pr.theta
        xi.append(np.hypot(*pr.xi))
    xi = np.asarray(xi)
    travelled = np.linalg.norm(log.p_tcp[-1] - log.p_tcp[0])
    assert travelled > 0.15, "the hand must actually move the tool along the circle"
    assert np.all(np.isfinite(xi))
    assert xi.max() <= BOUND[law], f"max |xi| = {1e3 * xi.max():.3f} mm"
