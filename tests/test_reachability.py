"""Reachability of a scenario's manifolds (issue 13 item 4): samples from the scenario, IK on a
time budget (a fake clock makes the budget deterministic), warm starts, the margin table, the
``vfix reach`` command."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from vfix.cli.main import main
from vfix.errors import ConfigurationError
from vfix.geometry.rotations import matrix_from_euler_zyx
from vfix.robot import Robot
from vfix.robot.reachability import (
    NOT_TRIED,
    OUT_OF_REACH,
    PAPER_TOOL_EULER_ZYX,
    REACHED,
    UNREACHABLE,
    SampleGroup,
    reach_bound,
    reach_samples,
)
from vfix.scenarios.reach import reach_scenario, scenario_sample_groups


def _tiny_arm_urdf(link: float = 0.05) -> str:
    """A 6-joint arm of ``link`` m links (reach 0.35 m): it reaches none of the paper scenes."""
    axes = ["0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0"]
    inertial = (
        '<inertial><origin xyz="0 0 0.02"/><mass value="0.2"/>'
        '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>'
    )
    links = "".join(f'<link name="l{i}">{inertial}</link>' for i in range(7))
    joints = "".join(
        f'<joint name="j{i + 1}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0 {link}"/><axis xyz="{axes[i]}"/>'
        f'<limit lower="-3" upper="3" velocity="2" effort="10"/></joint>'
        for i in range(6)
    )
    tcp = (
        f'<link name="tcp">{inertial}</link><joint name="tcp_joint" type="fixed">'
        f'<parent link="l6"/><child link="tcp"/><origin xyz="0 0 {link}"/></joint>'
    )
    return f'<?xml version="1.0"?><robot name="tiny">{links}{joints}{tcp}</robot>'


@pytest.fixture(scope="module")
def builtin() -> Robot:
    return Robot.builtin()


@pytest.fixture(scope="module")
def tiny_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("tiny") / "tiny.urdf"
    path.write_text(_tiny_arm_urdf())
    return path


@pytest.fixture(scope="module")
def tiny(tiny_path: Path) -> Robot:
    return Robot.from_urdf(tiny_path, tcp_frame="tcp")


class FakeClock:
    """Advances ``step`` seconds at every reading: the budget logic without wall time."""

    def __init__(self, step: float) -> None:
        self.t = 0.0
        self.step = step

    def __call__(self) -> float:
        self.t += self.step
        return self.t


def test_reach_bound_is_the_sum_of_link_lengths(tiny, builtin):
    o1, bound = reach_bound(tiny)
    np.testing.assert_allclose(o1, [0.0, 0.0, 0.05], atol=1e-12)
    assert bound == pytest.approx(6 * 0.05, abs=1e-12)  # joint 2 ... joint 6 and the TCP
    # the built-in arm: no random posture puts the TCP beyond the bound
    o1, bound = reach_bound(builtin)
    rng = np.random.default_rng(0)
    for q in rng.uniform(builtin.q_min, builtin.q_max, size=(300, 6)):
        assert np.linalg.norm(builtin.fk(q)[0] - o1) <= bound + 1e-12


def test_an_arm_that_reaches_nothing_is_told_so_without_ik(tiny):
    report = reach_scenario("paper-ex1", tiny, budget=2.0, progress=False)
    assert report.complete
    assert len(report.unreachable) == len(report.status) == 73  # start + 72 along the circle
    assert np.all(report.status == OUT_OF_REACH)
    assert np.all(report.ik_runs == 0)  # rejected by the reach bound, no IK time spent
    assert np.all(report.reach_margin < -0.5)  # the circle is ~1 m beyond a 0.3 m arm
    # the reach is that of the stretched arm (0.30 m from joint 1's origin), the bound too
    assert report.reach_radius == pytest.approx(0.30, abs=1e-3)
    assert report.reach_bound == pytest.approx(0.30, abs=1e-12)
    for g in report.groups:
        assert g.n_reached == 0 and g.n_unreachable == g.n_samples
        assert math.isnan(g.min_sigma) and g.min_reach_margin < 0


def test_builtin_arm_on_a_builtin_scenario_reports_its_margins(builtin):
    report = reach_scenario("paper-ex1", builtin, progress=False)
    assert report.complete and len(report.unreachable) == 0
    assert [g.name for g in report.groups] == ["start", "manifold 1 (circle)"]
    circle = report.groups[1]
    assert circle.n_samples == circle.n_reached == 72
    assert 0.3 < circle.min_sigma < 1.0
    assert 0.4 < circle.min_limit_margin < math.pi and circle.worst_joint in range(1, 7)
    assert 0.0 < circle.min_reach_margin < report.reach_radius
    assert circle.max_residual < 1e-8
    # the samples lie on the scenario's circle and are reached with its orientation reference
    sel = report.group == 1
    P = report.positions[sel]
    np.testing.assert_allclose(np.linalg.norm(P[:, :2] - [0.83, 0.0], axis=1), 0.15, atol=1e-12)
    np.testing.assert_allclose(P[:, 2], 0.9, atol=1e-12)
    R_d = matrix_from_euler_zyx([0.0, 0.7853981633974483, 3.041592653589793])
    for q, p in zip(report.q[sel], P, strict=True):
        p_q, R_q = builtin.fk(q)
        assert np.linalg.norm(p_q - p) < 1e-8
        assert np.linalg.norm(pin.log3(R_d @ R_q.T)) < 1e-8
    # the per-sample margins are those of the returned postures
    k = int(np.flatnonzero(sel)[0])
    assert report.limit_margin[k] == pytest.approx(builtin.limit_margin(report.q[k]).min())
    text = report.table()
    assert "manifold 1 (circle)" in text and "min σ_min(J)" in text


def test_neighbour_warm_starts_converge_in_fewer_iterations(builtin):
    report = reach_scenario("paper-ex1", builtin, progress=False)
    runs = report.ik_runs[report.group == 1]
    assert np.all(runs[1:] == 1)  # every sample after the first: one run, from its neighbour
    cold = reach_scenario("paper-ex1", builtin, progress=False, warm_start=False)
    np.testing.assert_array_equal(cold.status, report.status)
    warm_it = report.ik_iterations[report.group == 1][1:]
    cold_it = cold.ik_iterations[cold.group == 1][1:]
    assert warm_it.sum() < cold_it.sum(), (warm_it.sum(), cold_it.sum())


def test_the_overall_budget_stops_early_and_names_what_was_not_tried(builtin):
    # within the reach bound but not reachable with the paper's tool orientation
    pts = np.column_stack((np.linspace(-0.5, 0.5, 60), np.full(60, -2.0), np.full(60, 1.0)))
    clock = FakeClock(0.01)
    report = reach_samples(
        builtin,
        [SampleGroup("behind", pts, PAPER_TOOL_EULER_ZYX)],
        budget=0.5,
        sample_budget=0.05,
        progress=False,
        clock=clock,
    )
    assert not report.complete and len(report.not_tried) > 0
    tried = report.status != NOT_TRIED
    assert np.all(report.status[tried] == UNREACHABLE)
    # the samples are tried in order: the untried ones are the tail
    assert np.all(np.diff(tried.astype(int)) <= 0)
    assert report.groups[0].n_not_tried == len(report.not_tried)
    # budget kept to within one sample's IK runs (one clock step per reading)
    assert report.elapsed <= 0.5 + 0.1
    # the sample budget: after the preferred starts, no more than ~0.05 s of seeds
    assert np.all(report.ik_runs[tried] <= 3 + 5)
    assert np.all(np.isfinite(report.residual[tried]))


def test_no_budget_tries_every_sample(builtin):
    pts = np.array([[0.9, 0.0, 0.9], [0.0, -2.0, 1.0], [5.0, 0.0, 0.0]])
    report = reach_samples(
        builtin,
        [SampleGroup("mixed", pts, PAPER_TOOL_EULER_ZYX)],
        budget=None,
        sample_budget=None,
        n_random_seeds=4,
        progress=False,
    )
    np.testing.assert_array_equal(report.status, [REACHED, UNREACHABLE, OUT_OF_REACH])
    assert report.ik_runs[1] == 1 + 2 + 4  # the neighbour, aimed q_home, q_home, 4 seeds
    assert report.complete and report.groups[0].n_unreachable == 2


def test_progress_line_goes_to_the_given_stream(builtin):
    out = io.StringIO()
    reach_scenario("paper-ex1", builtin, progress=out)
    lines = out.getvalue().splitlines()
    assert lines[-1].startswith("vfix reach paper-ex1: 73/73 samples, 0 unreachable")
    assert 2 <= len(lines) <= 12  # a line per tenth, not per sample


def test_unbounded_surfaces_are_sampled_around_the_start(builtin):
    groups = scenario_sample_groups("compare-plane-hard", builtin, extent=0.1)
    start, plane = groups
    assert plane.positions.shape == (169, 3) and np.all(np.isfinite(plane.positions))
    d = np.linalg.norm(plane.positions - start.positions[0], axis=1)
    assert d.max() < 0.1 * math.sqrt(2) + 0.1  # the window about the start's closest point
    # serpentine order: consecutive samples are grid neighbours
    steps = np.linalg.norm(np.diff(plane.positions, axis=0), axis=1)
    assert steps.max() < 2 * 0.2 / 12 + 1e-9


def test_bad_arguments_raise_errors_naming_the_value(builtin):
    with pytest.raises(ConfigurationError, match="-1"):
        reach_samples(builtin, [], budget=-1)
    with pytest.raises(ConfigurationError, match="'bad'"):
        reach_samples(builtin, [SampleGroup("bad", np.zeros((2, 2)), PAPER_TOOL_EULER_ZYX)])
    with pytest.raises(ConfigurationError, match="0"):
        scenario_sample_groups("paper-ex1", density=0)


def test_vfix_reach_command(tiny_path, tmp_path, capsys):
    out = tmp_path / "reach.json"
    assert main(["reach", "paper-ex1", "--quiet", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "manifold 1 (circle)" in printed
    doc = json.loads(out.read_text())
    assert doc["complete"] and doc["groups"][1]["n_reached"] == 72
    assert main(["reach", "paper-ex1", "--quiet", "--robot", str(tiny_path)]) == 1
    assert "73 sample(s) unreachable" in capsys.readouterr().err
    assert main(["reach", "paper-ex1", "--quiet", "--robot", "nosuch-arm"]) == 2
    assert "'nosuch-arm'" in capsys.readouterr().err
