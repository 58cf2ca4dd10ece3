"""The scenario operator ``type = "link_push"`` (vfix.sim.operators.link_push.LinkPush from a
scenario file): the shipped example examples/scenarios/elbow_push_vfix7.toml pushes vfix7's elbow
in the MuJoCo plant, the run log carries the applied link wrench (``link_wrench_link4``), the
summary its peak; bad tables are refused with messages naming the key and the value (an unknown
link lists the plant's links)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from vfix.errors import ScenarioError
from vfix.report.summary import summarize
from vfix.scenarios.scenario import load_scenario
from vfix.sim.operators.link_push import LinkPush, link_pushes
from vfix.sim.operators.push import smooth_window

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "elbow_push_vfix7.toml"
FORCE = np.array([0.0, 20.0, 0.0])


@pytest.fixture(scope="module")
def pushed_run():
    built = load_scenario(EXAMPLE).build()
    built.duration = 1.6  # the 0.5–1.5 s window and the release after it
    return built, built.simulate()


def test_the_example_builds_a_link_push_on_the_elbow(pushed_run) -> None:
    built, _log = pushed_run
    (push,) = link_pushes(built.operator)
    assert isinstance(push, LinkPush) and push.plant is built.plant
    assert push.body == "link4"
    np.testing.assert_array_equal(push.force, FORCE)
    assert (push.start, push.duration, push.ramp) == (0.5, 1.0, 0.1)


def test_the_run_log_carries_the_applied_link_wrench(pushed_run) -> None:
    built, log = pushed_run
    w = log.telemetry["link_wrench_link4"]
    assert w.shape == (len(log), 6)
    window = np.array([smooth_window(t, 0.5, 1.0, 0.1) for t in log.t])
    np.testing.assert_allclose(w[:, :3], window[:, None] * FORCE, atol=1e-12)
    assert not w[:, 3:].any()
    assert np.abs(w[(log.t < 0.5) | (log.t >= 1.5)]).max() == 0.0
    plateau = (log.t > 0.65) & (log.t < 1.35)
    np.testing.assert_array_equal(
        w[plateau], np.tile([0.0, 20.0, 0.0, 0, 0, 0], (plateau.sum(), 1))
    )
    entry = log.meta["link_pushes"][0]
    assert entry["body"] == "link4" and entry["key"] == "link_wrench_link4"
    # the plant was pushed: the elbow moved, upstream of the sensor (the tool wrench is 0)
    robot = built.robot
    elbow = np.array([robot.fk(q, frame="link4")[0] for q in log.q])
    assert np.linalg.norm(elbow - elbow[0], axis=1)[log.t > 0.7].max() > 1e-5
    assert np.abs(log.wrench_true).max() == 0.0
    # the summary tabulates the push's peak force
    assert summarize(built, log)["link_push_force_max"] == {"link4": pytest.approx(20.0)}


def _with_operator(tmp_path: Path, operator: str) -> Path:
    text = EXAMPLE.read_text(encoding="utf-8")
    head = text[: text.index("[[operator]]")]
    path = tmp_path / "push.toml"
    path.write_text(head + '[[operator]]\ntype = "link_push"\n' + operator, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("operator", "key", "pattern"),
    [
        (
            'link = "link9"\nforce = [0.0, 20.0, 0.0]\nstart = 0.5\nduration = 1.0\n',
            "link",
            r"'link9'.*link1, link2, link3, link4, link5, link6, link7",
        ),
        ("force = [0.0, 20.0, 0.0]\nstart = 0.5\nduration = 1.0\n", "link", "link"),
        ('link = "link4"\nforce = [0.0, 20.0]\nstart = 0.5\nduration = 1.0\n', "force", "3"),
        (
            'link = "link4"\nforce = [0.0, 20.0, 0.0]\nstart = 0.5\nduration = 0.0\n',
            "duration",
            "> 0",
        ),
        (
            'link = "link4"\nforce = [0.0, 20.0, 0.0]\nstart = 0.5\nduration = 1.0\nramp = 0.8\n',
            "ramp",
            r"half the duration.*0\.8",
        ),
        (
            'link = "link4"\nforse = [0.0, 20.0, 0.0]\nstart = 0.5\nduration = 1.0\n',
            "force",
            "force",
        ),
        (
            'link = "link4"\nforce = [0.0, 20.0, 0.0]\nstart = 0.5\nduration = 1.0\n\n'
            '[[operator]]\ntype = "link_push"\nlink = "link4"\nforce = [0.0, 0.0, 5.0]\n'
            "start = 0.0\nduration = 1.0\n",
            "link",
            "another link_push",
        ),
    ],
)
def test_bad_link_push_tables_are_refused_naming_the_key(tmp_path, operator, key, pattern) -> None:
    path = _with_operator(tmp_path, operator)
    with pytest.raises(ScenarioError, match=pattern) as err:
        load_scenario(path).build()
    assert re.search(r"operator", str(err.value)) and key in str(err.value)
