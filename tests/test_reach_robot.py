"""``vfix reach --robot NAME`` on a paper scenario uses the robot ``vfix run --robot NAME``
builds: the scenario's ``[for_robot.NAME.robot]`` mount (base_position, base_rpy) applied by the
same functions (:func:`vfix.scenarios.reach.robot_document`, ``select_robot``, ``build_robot``).
The paper scenes lie beyond the unmounted Panda-class arm's reach; mounted they are reached."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vfix.cli.main import main
from vfix.errors import ConfigurationError
from vfix.robot import Robot
from vfix.robot.reachability import REACHED, reach_bound
from vfix.scenarios.reach import reach_scenario, robot_document, scenario_robot
from vfix.scenarios.scenario import load_scenario

SCENARIO = "paper-ex1"
MOUNT = [1.274, -0.424, 0.5]  # paper-ex1's [for_robot.vfix7.robot] base_position [m]


@pytest.fixture(scope="module")
def mounted():
    sc = load_scenario(SCENARIO)
    data = robot_document(sc, "vfix7")
    return sc, data, scenario_robot(sc, data)


def test_the_robot_document_carries_the_scenarios_mount(mounted) -> None:
    _sc, data, robot = mounted
    assert robot.nq == 7
    assert data["robot"]["name"] == "vfix7"
    np.testing.assert_allclose(data["robot"]["base_position"], MOUNT)
    # the joint-1 origin sits on the mount (joint 1 is 0.333 m above the base frame)
    o1, _bound = reach_bound(robot)
    np.testing.assert_allclose(o1, np.array(MOUNT) + np.array([0.0, 0.0, 0.333]), atol=1e-9)


def test_reach_margins_use_the_mounted_base(mounted) -> None:
    sc, _data, robot = mounted
    on_mount = reach_scenario(sc, robot_name="vfix7", budget=None, progress=False)
    unmounted = reach_scenario(sc, Robot.builtin(name="vfix7"), budget=None, progress=False)
    # the reach margin of every sample is r_max − ‖p − o₁‖ about the mounted joint-1 origin
    o1, _ = reach_bound(robot)
    d = np.linalg.norm(on_mount.positions - o1, axis=1)
    np.testing.assert_allclose(on_mount.reach_margin, on_mount.reach_radius - d, atol=1e-12)
    # mounted every sample is reached; unmounted the scene lies beyond the arm's reach
    assert np.mean(on_mount.status == REACHED) == 1.0, [g.n_reached for g in on_mount.groups]
    assert np.mean(unmounted.status == REACHED) < 0.5
    assert np.min(unmounted.reach_margin) < 0.0


def test_vfix_reach_robot_vfix7_reports_the_mount(tmp_path, capsys) -> None:
    out = tmp_path / "reach.json"
    code = main(["reach", SCENARIO, "--quiet", "--robot", "vfix7", "--json", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "base_position = [1.274, -0.424, 0.5]" in printed.splitlines()[0]
    doc = json.loads(out.read_text())
    assert doc["base_position"] == MOUNT
    assert doc["complete"] and all(g["n_unreachable"] == 0 for g in doc["groups"])


def test_robot_and_robot_name_together_are_refused() -> None:
    with pytest.raises(ConfigurationError, match="'vfix7'"):
        reach_scenario(SCENARIO, Robot.builtin(name="vfix7"), robot_name="vfix7", progress=False)
