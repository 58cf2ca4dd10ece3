"""Issue 10 (2): hard fixtures with the dynamic (torque) laws hold while the operator moves the
tool, under plant friction ×0 (off), ×0.5, ×1, ×2 of the controller's model.

Plant: MuJoCo with its own (non-smooth, stiction) friction loss, scaled against the model the
controller uses; F/T noise 0.3 N. Operator: a hand spring-damper (400 N/m, 25 N s/m, ≤ 60 N)
pulling the tool through waypoints on the manifold at up to 0.2 m/s, plus a 40 N push along
the manifold normal. Measured from the PLANT log with independent geometry: the maximum
distance of p_tcp from the manifold (``closest_point``). Bound 0.3 mm in every variant (the
issue's requirement; measured worst 0.17 mm, see docs/equations.md "Friction"); before the
friction handling 3.7–5.4 mm, and with the plant's friction off the loop diverged in ~10 ms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.control import FrictionCompensation
from vfix.errors import SimulationError
from vfix.fixtures import GuidanceFixture
from vfix.geometry import Circle
from vfix.robot import Robot
from vfix.scenarios import load_scenario
from vfix.scenarios.setups import (
    bspline_patch,
    closed_spline,
    distances,
    friction_plant,
    hand_and_push,
)
from vfix.sim import MujocoPlant, PlantConfig, run

E = np.array([0.0, math.pi / 4, math.pi - 0.1])
C = np.array([0.83, 0.0, 0.9])
BOUND = 0.3e-3
SCALES = [0.0, 0.5, 1.0, 2.0]


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


def _manifold(kind: str):  # type: ignore[no-untyped-def]
    """(manifold, waypoints θ, segment durations [s], normalized)."""
    if kind == "circle":
        return Circle(C, 0.15, orientation=E), [[0.0], [math.pi]], [4.6], False
    if kind == "spline":
        return closed_spline(C), [[0.0], [0.5]], [4.6], True
    th = [[0.5, 0.5], [0.8, 0.5], [0.8, 0.8], [0.5, 0.5]]
    return bspline_patch(), th, [1.4, 1.4, 1.8], False


def _hand_guided(robot: Robot, kind: str, scale: float):  # type: ignore[no-untyped-def]
    m, theta, durs, normalized = _manifold(kind)
    # the bare law: plant friction x0 and x2 are model errors the supervisor's residual flags
    ctrl = GuidanceFixture(m, level="hard", law="dynamic").controller(robot, supervisor=False)
    plant = friction_plant(robot, scale, seed=2)
    operator, traj = hand_and_push(m, theta, durs, normalized=normalized, push=(1.2, 1.6))
    plant.reset(robot.inverse_kinematics(traj.evaluate(0.0)[0], E))
    log = run(plant, ctrl, operator, 0.4 + sum(durs), robot=robot)
    return log, distances(m, log.p_tcp)


@pytest.mark.parametrize("kind", ["circle", "spline", "surface"])
def test_hard_dynamic_fixture_holds_within_0p3mm_while_hand_guided_under_friction_x0_to_x2(
    robot, kind
):
    worst = []
    for scale in SCALES:
        log, dist = _hand_guided(robot, kind, scale)
        speed = np.linalg.norm(log.v_tcp, axis=1)
        travelled = np.sum(np.linalg.norm(np.diff(log.p_tcp, axis=0), axis=1))
        # the hand really moved the tool (at up to 0.2 m/s) and pushed 40 N
        assert travelled > 0.25 and 0.1 < speed.max() <= 0.21, (scale, travelled, speed.max())
        assert np.linalg.norm(log.wrench_true[:, :3], axis=1).max() > 39.0
        assert np.all(np.isfinite(dist)) and np.all(np.isfinite(log.tau))
        worst.append(dist.max())
    assert max(worst) <= BOUND, (
        f"{kind}: max distance per scale {np.round(1e3 * np.array(worst), 3)} mm"
    )


def test_friction_off_plant_with_the_default_scenario_controller_is_stable(tmp_path):
    """``[plant] friction = false`` with the default dynamic hard fixture: bounded torques, the
    tool stays on the circle (the printed law with the model's narrow tanh diverges here)."""
    src = load_scenario("table1-static-hard-path-dynamic").file.read_text()
    text = src.replace("[plant]\n", "[plant]\nfriction = false\n", 1)
    path = tmp_path / "nofriction.toml"
    path.write_text(text)
    built = load_scenario(path).build()
    log = run(built.plant, built.controller, built.operator, 1.0, robot=built.robot)
    dist = [np.linalg.norm(p - built.manifolds[0].closest_point(p).point) for p in log.p_tcp[::10]]
    assert max(dist) < 0.1e-3
    assert np.all(np.abs(log.tau).max(axis=0) < 0.5 * built.robot.tau_max)


def test_paper_friction_handling_is_the_printed_law_and_diverges_without_plant_friction(robot):
    """The reason for the default: FrictionCompensation.paper() (τ_f(q̇) of the model in n, no
    observer) on a frictionless plant has up to τ_c/v_s = 1000 N m s/rad of negative damping
    at standstill: the tool leaves the circle (or the run aborts) within half a second."""
    m = _manifold("circle")[0]
    paper = FrictionCompensation.paper()
    # the bare law: the supervisor would stop the divergence this test demonstrates
    ctrl = GuidanceFixture(m, level="hard", law="dynamic", friction_compensation=paper).controller(
        robot, supervisor=False
    )
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode="torque", friction=False))
    plant.reset(robot.inverse_kinematics(m.derivatives(0.0)[0], E))
    try:
        log = run(plant, ctrl, None, 0.5, robot=robot)
    except SimulationError as exc:  # diverged: the runner stops on a non-finite state
        log = exc.log
    p = log.p_tcp[np.all(np.isfinite(log.p_tcp), axis=1)]
    far = max(np.linalg.norm(x - m.closest_point(x).point) for x in p[-50:])
    assert len(p) < len(log.t) or far > 0.01


def test_scenario_friction_compensation_table_sets_the_law_and_names_bad_keys(tmp_path):
    src = load_scenario("table1-static-hard-path-dynamic").file.read_text()
    cases = {
        'observer_gain = 200.0\ncoulomb_gain = 0.0\nfeedforward = "none"': FrictionCompensation(
            observer_gain=200.0, coulomb_gain=0.0, feedforward="none"
        ),
        'preset = "paper"': FrictionCompensation.paper(),
        "": FrictionCompensation(),
    }
    for body, want in cases.items():
        extra = f"\n[fixture.friction_compensation]\n{body}\n" if body else ""
        path = tmp_path / "fc.toml"
        path.write_text(src.replace('orientation = "hard"\n', 'orientation = "hard"\n' + extra, 1))
        built = load_scenario(path).build()
        assert built.controller.friction_compensation == want
    path.write_text(
        src.replace(
            'orientation = "hard"\n',
            'orientation = "hard"\n\n[fixture.friction_compensation]\nobserver_gain = -1.0\n',
            1,
        )
    )
    with pytest.raises(Exception, match="observer_gain"):
        load_scenario(path).build()
