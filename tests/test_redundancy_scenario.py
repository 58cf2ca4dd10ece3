"""Scenario keys of the null-space behaviour: ``[robot] rest_posture`` and ``[null_space]``
(stiffness, damping, limit_margin, limit_stiffness) reach the law of a 7-joint arm; for a
6-joint arm they are refused by key name; unknown keys stay errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vfix.control.redundancy import NullSpace
from vfix.errors import ScenarioError
from vfix.scenarios import load_scenario

SCENE7 = """
name = "null-space-scene"
kind = "guidance"
duration = 0.05

[robot]
model = "builtin"
name = "{robot}"
start_position = [0.55, 0.0, 0.4]
start_orientation = [0.0, 0.0, 3.141592653589793]
{robot_extra}

[plant]
dt = 0.001

[[manifold]]
type = "circle"
center = [0.45, 0.0, 0.4]
radius = 0.1
normal = [0.0, 0.0, 1.0]
orientation = [0.0, 0.0, 3.141592653589793]

[fixture]
level = "hard"
law = "kinematic"
sensor = true
orientation = "hard"
{extra}
"""


def _scene(tmp_path: Path, robot: str = "vfix7", robot_extra: str = "", extra: str = ""):  # type: ignore[no-untyped-def]
    path = tmp_path / "scene.toml"
    path.write_text(SCENE7.format(robot=robot, robot_extra=robot_extra, extra=extra))
    return load_scenario(path)


def _law(built):  # type: ignore[no-untyped-def]
    ctl = built.controller
    while not hasattr(ctl, "null_space") and hasattr(ctl, "inner"):
        ctl = ctl.inner
    return ctl


def test_null_space_keys_reach_the_seven_joint_law(tmp_path: Path) -> None:
    rest = [0.1, -0.5, 0.0, -2.0, 0.0, 1.6, 0.2]
    built = _scene(
        tmp_path,
        robot_extra=f"rest_posture = {rest}",
        extra="[null_space]\nstiffness = [10.0, 10.0, 10.0, 12.0, 8.0, 8.0, 8.0]\n"
        "damping = 4.0\nlimit_margin = 0.2\nlimit_stiffness = 30.0\n",
    ).build()
    law = _law(built)
    ns = law.null_space
    assert isinstance(ns, NullSpace)
    np.testing.assert_array_equal(ns.rest_posture, rest)
    np.testing.assert_array_equal(ns.stiffness, [10.0, 10.0, 10.0, 12.0, 8.0, 8.0, 8.0])
    assert (ns.damping, ns.limit_margin, ns.limit_stiffness) == (4.0, 0.2, 30.0)
    # without the keys: the defaults, the rest posture the start configuration
    law = _law(_scene(tmp_path).build())
    assert law.null_space == NullSpace()


def test_null_space_keys_for_a_six_joint_robot_are_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"null_space.*6 joints") as info:
        _scene(tmp_path, robot="vfix6", extra="[null_space]\nstiffness = 5.0\n").build()
    assert info.value.key == "null_space"
    with pytest.raises(ScenarioError, match=r"robot\.rest_posture.*6 joints"):
        _scene(tmp_path, robot="vfix6", robot_extra="rest_posture = [0.0, 0, 0, 0, 0, 0]").build()


def test_bad_or_unknown_null_space_keys_are_errors(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"null_space\.damping.*> 0"):
        _scene(tmp_path, extra="[null_space]\ndamping = 0.0\n").build()
    with pytest.raises(ScenarioError, match="stifness"):
        _scene(tmp_path, extra="[null_space]\nstifness = 5.0\n").build()
    with pytest.raises(ScenarioError, match=r"robot\.rest_posture"):
        _scene(tmp_path, robot_extra="rest_posture = [0.0, 0.0]").build()
