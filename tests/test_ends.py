"""Ends of open paths and edges of bounded surfaces (issue 10 item 1) and the pull-in of a hard
fixture started off its manifold (item 6), measured from the PLANT log (p_tcp, v_tcp) with
independent geometry (the end points and tangents, the plane's bounds)."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

import vfix
from vfix.control.ends import Ends, PullIn
from vfix.errors import ConfigurationError
from vfix.geometry import Plane
from vfix.scenarios.setups import helix, helix_end, pushed_run

ORI = [0.0, math.pi / 4, math.pi - 0.1]
PUSH = 40.0  # [N] along the manifold at its boundary


@pytest.fixture(scope="module")
def robot():
    return vfix.Robot.builtin()


def _helix():
    return helix()


def _simulate(
    robot, manifold, law, start, push_dir, duration=1.2, push=PUSH, supervisor=True, **fixture
):
    return pushed_run(
        robot,
        manifold,
        law,
        start,
        push_dir,
        duration=duration,
        force=push,
        supervisor=supervisor,
        **fixture,
    )


def _plateau(log, width=0.2):
    """Samples of the last ``width`` s of the push's plateau (before its 0.15 s ramp-down)."""
    t_end = float(log.t[-1]) - 0.15
    return (log.t >= t_end - width) & (log.t <= t_end)


def _helix_end(which):
    return helix_end(which)


@pytest.mark.parametrize("law", ["kinematic", "dynamic"])
@pytest.mark.parametrize("which", ["start", "end"])
def test_hard_path_pushed_40N_along_its_tangent_stops_at_each_open_end(robot, law, which):
    h, p_end, out = _helix_end(which)
    # start on the path 15 mm before the end, pushed outward along the end tangent
    th = float(h.closest_point(p_end - 0.015 * out).theta)
    log = _simulate(robot, h, law, h.point_at(th), out)
    past = (log.p_tcp - p_end) @ out  # plant: how far beyond the end plane
    assert past.max() <= 0.5e-3, f"{1e3 * past.max():.3f} mm past the {which}"
    # ... and it did reach the end (the stop is at the end, not somewhere before it)
    assert past[_plateau(log)].mean() >= -1.0e-3
    if law == "kinematic":  # (the dynamic law's transversal error under friction: issue 10.2)
        dist = np.array([h.closest_point(p).distance for p in log.p_tcp[::20]])
        assert dist.max() <= 0.5e-3


def test_without_an_end_law_the_push_slides_the_tool_off_the_path(robot):
    h, p_end, out = _helix_end("end")
    th = float(h.closest_point(p_end - 0.015 * out).theta)
    # the bare law (the supervisor would stop it at the end of the feasible neighbourhood)
    log = _simulate(robot, h, "kinematic", h.point_at(th), out, ends="none", supervisor=False)
    assert ((log.p_tcp - p_end) @ out).max() >= 20e-3


def _patch():
    # a 0.2 m x 0.16 m horizontal patch in front of the robot (θ in metres along x, y)
    return Plane(
        point=[0.83, 0.0, 0.85],
        normal=[0.0, 0.0, 1.0],
        bounds=[[-0.1, 0.1], [-0.08, 0.08]],
        u_axis=[1.0, 0.0, 0.0],
        orientation=ORI,
    )


@pytest.mark.parametrize(
    ("law", "direction"),
    [
        ("kinematic", [1.0, 0.0, 0.0]),
        ("dynamic", [1.0, 0.0, 0.0]),
        ("dynamic", [0.0, -1.0, 0.0]),
        ("kinematic", [-1.0, 1.0, 0.0]),
    ],
    ids=["kinematic-edge+x", "dynamic-edge+x", "dynamic-edge-y", "kinematic-corner"],
)
def test_bounded_surface_pushed_out_over_an_edge_stops_at_the_edge(robot, law, direction):
    s = _patch()
    d = np.asarray(direction, dtype=float)
    d /= np.linalg.norm(d)
    # start 12 mm inside the boundary the push points at
    lo, hi = np.array([-0.1, -0.08]), np.array([0.1, 0.08])
    edge = np.where(d[:2] > 0, hi, np.where(d[:2] < 0, lo, 0.0))
    th0 = np.where(d[:2] != 0, edge - 0.012 * np.sign(d[:2]), 0.0)
    log = _simulate(robot, s, law, s.point_at(th0), d)
    rel = log.p_tcp[:, :2] - np.array([0.83, 0.0])
    beyond = np.maximum(rel - hi, lo - rel)  # > 0 outside the bounds, per direction
    over = beyond[:, d[:2] != 0].max()
    assert over <= 0.5e-3, f"{1e3 * over:.3f} mm over the edge"
    assert beyond[_plateau(log)][:, d[:2] != 0].mean() >= -1.0e-3  # it reached the edge
    assert np.abs(log.p_tcp[:, 2] - 0.85).max() <= 0.5e-3


def test_release_lets_the_tool_go_beyond_the_end_and_logs_the_mode_change(robot, caplog):
    h, p_end, out = _helix_end("end")
    th = float(h.closest_point(p_end - 0.015 * out).theta)
    side = h.closest_point(p_end).frame[:, 1]  # e_⊥ at the end
    push = out + 0.5 * side  # along the path and sideways
    with caplog.at_level(logging.WARNING, logger="vfix.control.controller"):
        log = _simulate(robot, h, "kinematic", h.point_at(th), push, ends="release", duration=0.8)
    past = (log.p_tcp - p_end) @ out
    assert past.max() >= 20e-3  # free beyond the end ...
    assert ((log.p_tcp - p_end) @ side).max() >= 10e-3  # ... also across the continued path
    assert "released" in log.mode_names
    rel = np.asarray(log.mode) == log.mode_names.index("released")
    assert rel.any() and past[np.argmax(rel)] >= -1e-3  # released at the end, not before
    assert any("released" in r.getMessage() for r in caplog.records)


def test_soft_end_spring_holds_the_push_at_force_over_stiffness(robot):
    h, p_end, out = _helix_end("end")
    th = float(h.closest_point(p_end - 0.005 * out).theta)
    ends = Ends(mode="spring", stiffness=2000.0, damping=150.0)
    log = _simulate(robot, h, "kinematic", h.point_at(th), out, ends=ends, duration=1.5)
    past = (log.p_tcp - p_end) @ out
    # equilibrium: k_e p + k_∥ (η − η^d) = F; k_∥ = 1.5 N/m adds < 0.1 %
    assert abs(past[_plateau(log)].mean() - PUSH / 2000.0) <= 0.05 * PUSH / 2000.0


def test_hard_fixture_started_off_the_path_pulls_in_at_the_bounded_speed(robot, caplog):
    h = _helix()
    th = 0.5 * float(h.domain[0, 1])
    frame = h.closest_point(h.point_at(th)).frame
    start = h.point_at(th) + 0.02 * frame[:, 1]  # 20 mm off along e_⊥
    pin = PullIn(speed=0.04)
    with caplog.at_level(logging.WARNING, logger="vfix.control.controller"):
        log = _simulate(robot, h, "kinematic", start, frame[:, 0], push=0.0, pull_in=pin)
    dist = np.array([h.closest_point(p).distance for p in log.p_tcp])
    speed = -np.diff(dist) / log.dt  # plant: rate of approach to the path
    assert dist[0] >= 19e-3 and dist[-1] <= 0.1e-3
    # the reference approaches at <= pin.speed; the plant adds the velocity servo's lag at the
    # end of the 0.25 m/s² ramp (measured +2 %)
    assert speed.max() <= 1.05 * pin.speed, f"peak approach {speed.max():.4f} m/s"
    assert any(
        "20.0" in r.getMessage() and "off its path" in r.getMessage() for r in caplog.records
    )


def test_end_law_parameters_are_validated():
    with pytest.raises(ConfigurationError, match="ends must be one of"):
        Ends(mode="bounce")
    with pytest.raises(ConfigurationError, match="rate"):
        Ends(rate=1000.0).check(1e-3, 3.0, 90.0, 1.5)
    with pytest.raises(ConfigurationError, match="explicit reference integration"):
        Ends(mode="spring", stiffness=1e6, damping=10.0).check(1e-3, 3.0, 90.0, 1.5)
