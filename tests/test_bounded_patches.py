"""Bounded patches: one forbidden set for the controller's decisions and the metrics
(docs/fixtures.md, "Bounded patches"), on Example 4's cylinder, open at z = 1.1 m."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.fixtures.forbidden_region import ForbiddenRegionController
from vfix.fixtures.fr_decide import FREE_KEY, Limits, decide
from vfix.fixtures.patch_query import PatchQuery
from vfix.fixtures.region import ForbiddenRegion, Patch
from vfix.geometry import Cylinder, Plane, Sphere
from vfix.robot import Robot
from vfix.sim.operator import HandOperator
from vfix.sim.trajectory import WaypointTrajectory

SIGMA_R = np.array([0.0, math.pi / 4.0, math.pi - 0.1])
DT = 1e-3
RIM = 1.1  # top of Example 4's cylinder [m]
LIM = Limits(1e-3, 2.0, 0.02, 0.01, 0.3, 1.0 / 6.0, 0.02)


@pytest.fixture(scope="module")
def example4() -> ForbiddenRegion:
    return ForbiddenRegion.example4()


def decision_at(region: ForbiddenRegion, query: PatchQuery, p: np.ndarray):
    """The controller's decision inputs at p: its query and decide() (no force, at rest)."""
    query.reset(p, 0.0)
    return decide(
        (),
        FREE_KEY,
        -1.0,
        query,
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        0.0,
        LIM,
        lambda a: FREE_KEY if not a else None,
    )


def test_random_points_the_decision_and_the_metric_agree_on_the_forbidden_set(example4):
    rng = np.random.default_rng(12)
    query = PatchQuery(example4.patches, 0.02, hysteresis=2e-3)
    lo, hi = np.array([0.55, -0.35, 0.6]), np.array([1.25, 0.35, 1.3])
    counts = {True: 0, False: 0}
    for _ in range(600):
        p = rng.uniform(lo, hi)
        inside = example4.contains(p)
        d = decision_at(example4, query, p)
        assert d.feasible == inside, p
        sd = example4.signed_distance(p)
        if not inside:  # the query holds the patch that forbids p, with its depth
            held = [query.sxi[i] for i in query.near if query.valid[i]]
            assert min(held) == pytest.approx(sd, abs=1e-9)
            assert example4.penetration_depth(p) > 0.0
        else:
            assert example4.penetration_depth(p) == 0.0
        counts[inside] += 1
    assert min(counts.values()) > 100  # both sides sampled


def test_random_points_of_analytic_bounded_patches_agree_while_moving(example4):
    """Along random walks the query keeps seeing every analytic patch that forbids the point,
    also one entered across the open end of its extent (no re-projection of all patches)."""
    rng = np.random.default_rng(13)
    patches = [
        Patch(Cylinder([0.9, 0.0, 0.69], [0.0, 0.0, 1.0], 0.2, height=0.41), -1, "cyl"),
        Patch(Plane([1.0, 0.3, 1.0], [0.0, -1.0, 0.0], bounds=[[-0.1, 0.1], [-0.1, 0.1]]), 1),
        Patch(Sphere([0.7, -0.2, 1.0], 0.05), 1, "ball"),
    ]
    region = ForbiddenRegion(patches, edges=(), vertices=())
    query = PatchQuery(region.patches, 0.02, hysteresis=2e-3)
    for _ in range(20):
        p = rng.uniform([0.6, -0.3, 0.8], [1.2, 0.3, 1.25])
        query.reset(p, 0.0)
        for _ in range(300):
            p = p + rng.normal(0.0, 4e-3, 3)
            query.update(p, 0.0)
            forbidden = any(query.valid[i] and query.sxi[i] < 0.0 for i in query.near)
            assert forbidden == (not region.contains(p)), p


def test_the_set_depth_behind_an_open_end_is_the_way_out_across_it(example4):
    # outside the cylinder, 5 cm below its open top: 5 cm to F over the rim, not 25 cm
    p = np.array([1.35, 0.0, RIM - 0.05])
    assert example4.signed_distance(p) == pytest.approx(-0.25)
    assert example4.penetration_depth(p) == pytest.approx(0.05, abs=1e-6)
    # just behind the wall, far from the rim: the way back through the wall
    p = np.array([1.101, 0.0, 0.9])
    assert example4.penetration_depth(p) == pytest.approx(1e-3, abs=1e-9)
    # above the rim the cylinder bounds nothing
    for x in (0.9, 1.05, 1.2, 1.5):
        assert example4.contains([x, 0.0, RIM + 1e-3])


def test_a_tool_path_over_the_rim_controller_and_metric_agree_at_every_sample(example4, caplog):
    """The hand drags the tool up inside the cylinder, over the rim, out and down outside it
    (paper-ex4 campaign trial 73): the controller is free above the rim, where the region
    forbids nothing, and knows it is in the cylinder's forbidden part once the tool comes
    down outside it; it never pulls the tool back through the wall."""
    robot = Robot.builtin()
    ctrl = ForbiddenRegionController(robot, example4, orientation_reference=SIGMA_R)
    start = np.array([1.05, 0.0, 1.06])
    way = [start, [1.05, 0.0, 1.16], [1.3, 0.0, 1.16], [1.3, 0.0, 1.02]]
    hand = HandOperator(
        300.0, 40.0, WaypointTrajectory(np.array(way), speeds=0.15, start_time=0.05)
    )
    q = robot.inverse_kinematics(start, SIGMA_R)
    dq = np.zeros(6)
    ctrl.reset(q, dq, 0.0)
    hand.reset()
    zero3 = np.zeros(3)
    P, feas, modes = [], [], []
    for k in range(round(5.5 / DT)):
        t = k * DT
        rs = robot.compute(q, dq)
        w = hand.wrench(t, rs.p, rs.R, rs.J[:3] @ dq, zero3)
        dq = ctrl.step(q, dq, w, t)
        P.append(rs.p.copy())
        feas.append(ctrl.feasible)
        modes.append(ctrl.mode_name)
        q = q + DT * dq
    P = np.array(P)
    feas = np.array(feas)
    inside = np.array([example4.contains(p) for p in P])
    assert np.array_equal(feas, inside)
    assert np.all(np.linalg.norm(np.diff(P, axis=0), axis=1) < 0.5 * DT)  # no jump back
    over = P[:, 2] > RIM + 1e-3
    assert over.any() and feas[over].all()
    out = (P[:, 2] < RIM - 0.02) & (np.hypot(P[:, 0] - 0.9, P[:, 1]) > 0.3)
    assert out.sum() > 100 and not feas[out].any()
    assert all(m == "FREE" for m, o in zip(modes, out, strict=True) if o)
    depth = example4.penetration_depths(P[out])
    assert np.allclose(depth, RIM - P[out, 2], atol=1e-6)  # the way out over the rim
    assert "open end" in caplog.text
