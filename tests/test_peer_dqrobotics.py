"""The DQ Robotics peer baseline (vfix.baselines.DQRoboticsFixture): the peer's model of the
built-in arm against Pinocchio, and the vector-field inequalities / equalities it hands to the
peer's solver, checked with vfix's own geometry at the sample instant."""

from __future__ import annotations

import math

import dqrobotics as dq
import numpy as np
import pytest

from vfix.baselines.dqrobotics_vfi import DQRoboticsFixture, dq_serial_manipulator
from vfix.control.gains import KinematicGains
from vfix.errors import ConfigurationError
from vfix.fixtures.region import ForbiddenRegion, Patch
from vfix.geometry import Cylinder, Line, Paraboloid, Plane
from vfix.robot import Robot
from vfix.robot.builtin import builtin_dh_table

SIGMA_R = np.array([0.0, math.pi / 4, math.pi - 0.1])
GAINS = KinematicGains(a_eta=10.0, a_xi=15.0, a_r=12.0)


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


@pytest.fixture(scope="module")
def q_ref(robot: Robot) -> np.ndarray:
    return np.asarray(robot.inverse_kinematics([0.85, 0.0, 0.9], SIGMA_R), dtype=float)


def _rotation(r: np.ndarray) -> np.ndarray:
    w, x, y, z = r
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_peer_forward_kinematics_and_jacobian_match_pinocchio(robot: Robot) -> None:
    arm = dq_serial_manipulator()
    rng = np.random.default_rng(7)
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -math.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, math.pi)
    for _ in range(20):
        q = rng.uniform(lo, hi)
        x = arm.fkm(q)
        p, R = robot.fk(q)
        np.testing.assert_allclose(dq.vec3(dq.translation(x)), p, atol=1e-9)
        np.testing.assert_allclose(_rotation(dq.vec4(dq.rotation(x))), R, atol=1e-9)
        # the peer's translation Jacobian is Pinocchio's J_g (linear rows, world axes)
        from dqrobotics.robot_modeling import DQ_Kinematics

        Jt = DQ_Kinematics.translation_jacobian(arm.pose_jacobian(q), x)[1:4]
        np.testing.assert_allclose(Jt, robot.jacobian(q)[:3], atol=1e-9)


def test_a_dh_table_that_is_not_the_robots_is_rejected(robot: Robot) -> None:
    dh = builtin_dh_table()._replace(tcp_offset=(0.0, 0.0, 0.1))
    with pytest.raises(ConfigurationError, match="DH table"):
        DQRoboticsFixture(robot, Plane([0.85, 0, 0.9], [0, 0, 1]), dh=dh)


def _tcp_velocity(robot: Robot, q: np.ndarray, u: np.ndarray) -> np.ndarray:
    return robot.jacobian(q)[:3] @ u


@pytest.mark.parametrize("offset", [0.0, 0.004, -0.003])
def test_plane_guidance_equality_and_free_tangential_motion(
    robot: Robot, q_ref: np.ndarray, offset: float
) -> None:
    p0, _ = robot.fk(q_ref)
    normal = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    plane = Plane(p0 - offset * normal, normal, orientation=SIGMA_R)
    ctrl = DQRoboticsFixture(robot, plane, gains=GAINS, mass=0.0)
    ctrl.reset(q_ref, np.zeros(6))
    push = np.array([12.0, -6.0, -40.0, 0.0, 0.0, 0.0])
    u = ctrl.step(q_ref, np.zeros(6), push, 0.0)
    v = _tcp_velocity(robot, q_ref, u)
    # the equality row: normal velocity = −a_ξ · signed distance, whatever the push
    assert abs(normal @ v + GAINS.a_xi * offset) < 1e-9
    # the tangential part of the admittance velocity f/d passes (damping λ_d: < 1 % off)
    f_t = push[:3] - (normal @ push[:3]) * normal
    v_t = v - (normal @ v) * normal
    np.testing.assert_allclose(v_t, f_t / 90.0, rtol=1e-2, atol=1e-4)


def test_line_guidance_equalities_and_tube(robot: Robot, q_ref: np.ndarray) -> None:
    p0, _ = robot.fk(q_ref)
    e = np.array([1.0, 0.3, 0.0]) / np.linalg.norm([1.0, 0.3, 0.0])
    off = np.array([0.0, 0.0, 0.002])
    line = Line(p0 - 0.1 * e - off, p0 + 0.1 * e - off, orientation=SIGMA_R)
    push = np.array([20.0, 15.0, -30.0, 0.0, 0.0, 0.0])
    hard = DQRoboticsFixture(robot, line, gains=GAINS, mass=0.0)
    hard.reset(q_ref, np.zeros(6))
    v = _tcp_velocity(robot, q_ref, hard.step(q_ref, np.zeros(6), push, 0.0))
    # both normals: velocity across the line = −a_ξ · offset (the offset is along +z)
    np.testing.assert_allclose(v - (e @ v) * e, -GAINS.a_xi * off, atol=1e-9)
    tube = DQRoboticsFixture(robot, line, gains=GAINS, mass=0.0, tube_radius=0.003, eta=2.0)
    tube.reset(q_ref, np.zeros(6))
    away = np.array([20.0, 15.0, 30.0, 0.0, 0.0, 0.0])  # up: away from the line
    v = _tcp_velocity(robot, q_ref, tube.step(q_ref, np.zeros(6), away, 0.0))
    # the tube VFI: −d/dt ‖p − line‖² = −2 r·v ≥ −η (r_tube² − ‖r‖²), active under this push
    r = off  # p − closest point on the line
    lhs = -2.0 * r @ v
    assert lhs >= -2.0 * (0.003**2 - r @ r) - 1e-12
    assert lhs == pytest.approx(-2.0 * (0.003**2 - r @ r), abs=1e-9)


def _region(p: np.ndarray, *, dome: bool = False) -> ForbiddenRegion:
    """A cylinder (keep inside, axis 5 cm from p) above a floor 3 mm below p; with ``dome``
    also a paraboloid dome whose surface passes about 1 cm from p."""
    floor = Plane(p - np.array([0.0, 0.0, 0.003]), [0, 0, 1], bounds=[[-0.5, 0.5], [-0.5, 0.5]])
    wall = Cylinder(p + np.array([0.05, 0.0, -0.2]), [0, 0, 1], 0.2, height=0.6)
    patches = [Patch(floor, 1, "floor"), Patch(wall, -1, "wall")]
    if dome:
        apex = p + np.array([0.0, 0.03, 0.01])
        cap = Paraboloid(apex, [0.0, 0.0, -1.0], 30.0, [[-0.06, 0.06]] * 2)
        patches.append(Patch(cap, -1, "dome"))
    return ForbiddenRegion(patches)


def test_floor_row_bounds_the_approach_velocity_by_eta_times_distance(
    robot: Robot, q_ref: np.ndarray
) -> None:
    p, _ = robot.fk(q_ref)
    eta = 4.0
    ctrl = DQRoboticsFixture(robot, _region(p), gains=GAINS, eta=eta, mass=0.0)
    ctrl.reset(q_ref, np.zeros(6))
    push = np.array([0.0, 0.0, -60.0, 0.0, 0.0, 0.0])  # 0.67 m/s into the floor
    v = _tcp_velocity(robot, q_ref, ctrl.step(q_ref, np.zeros(6), push, 0.0))
    assert [r.name for r in ctrl.last_rows] == ["plane:floor", "line:wall"]
    # the floor VFI is active: ḋ = −η d (3 mm → 12 mm/s down, not 0.67 m/s)
    assert v[2] == pytest.approx(-eta * 0.003, abs=1e-9)


def test_wall_row_bounds_the_squared_distance_rate(robot: Robot, q_ref: np.ndarray) -> None:
    p, _ = robot.fk(q_ref)
    eta = 1.0
    ctrl = DQRoboticsFixture(robot, _region(p), gains=GAINS, eta=eta, mass=0.0)
    ctrl.reset(q_ref, np.zeros(6))
    u = ctrl.step(q_ref, np.zeros(6), np.array([-60.0, 0.0, 0.0, 0, 0, 0]), 0.0)
    v = _tcp_velocity(robot, q_ref, u)
    rho = np.array([-0.05, 0.0])  # p − axis, horizontal
    slack = 0.2**2 - rho @ rho
    # d/dt (R² − ρ²) = −2 ρ·v ≥ −η (R² − ρ²): active (the free push would give −0.067 m²/s)
    assert -2.0 * rho @ v[:2] == pytest.approx(-eta * slack, abs=1e-9)
    assert ctrl.telemetry()["min_distance"] == pytest.approx(0.003, abs=1e-12)


def test_curved_patch_becomes_a_tangent_plane_row_near_it(robot: Robot, q_ref: np.ndarray) -> None:
    p, _ = robot.fk(q_ref)
    region = _region(p, dome=True)
    ctrl = DQRoboticsFixture(robot, region, gains=GAINS, eta=2.0, mass=0.0)
    ctrl.reset(q_ref, np.zeros(6))
    proj = region.patches[2].surface.closest_point(p)
    d = -float(proj.distance)  # feasible side −1
    assert bool(proj.feasible) and 0.0 < d < 0.05
    normal = -np.asarray(proj.normal)
    u = ctrl.step(q_ref, np.zeros(6), np.concatenate([-80.0 * normal, np.zeros(3)]), 0.0)
    rows = {r.name: r.distance for r in ctrl.last_rows}
    assert rows["tangent-plane:dome"] == pytest.approx(d, abs=1e-12)
    # pushing straight at the dome: the tangent-plane VFI n·v ≥ −η d is active
    v = _tcp_velocity(robot, q_ref, u)
    assert normal @ v == pytest.approx(-2.0 * d, abs=1e-9)


def test_moving_patches_and_curved_guidance_are_rejected(robot: Robot) -> None:
    from vfix.fixtures.region import Translation

    moving = ForbiddenRegion(
        [Patch(Plane([0, 0, 0.7], [0, 0, 1]), 1, motion=Translation([0.0, 0.0, 0.01]))]
    )
    with pytest.raises(ConfigurationError, match="static patches"):
        DQRoboticsFixture(robot, moving)
    from vfix.geometry import Circle

    with pytest.raises(ConfigurationError, match="Plane or Line"):
        DQRoboticsFixture(robot, Circle([0.83, 0, 0.9], 0.15))


# ------------------------------------------------------------------------- in the arena
def test_compare_runs_the_peer_where_it_applies_and_says_where_it_does_not() -> None:
    from vfix.scenarios.compare import run_comparison

    ex2 = run_comparison("paper-ex2", duration=0.005, methods=None)
    assert "dqrobotics" not in [r.key for r in ex2.methods]
    assert any("DQ Robotics peer does not run" in n and "CubicSplineCurve" in n for n in ex2.notes)
    plane = run_comparison("compare-plane-hard", duration=0.005)
    assert [r.key for r in plane.methods][-1] == "dqrobotics"


def test_short_plane_compare_peer_row_holds_the_plane_like_the_sfc(tmp_path) -> None:
    import json

    from vfix.scenarios.compare import compare

    # 3.6 s: the hand drags the tool along the plane and presses it in with 60 N from 3.0 s
    compare(
        "compare-plane-hard",
        out=tmp_path,
        duration=3.6,
        methods=["fixture", "dqrobotics"],
        figures=False,
    )
    doc = json.loads((tmp_path / "compare.json").read_text())
    fix, peer = doc["methods"]
    assert peer["key"] == "dqrobotics" and peer["status"] == "ok"
    assert peer["qp_failures"] == 0
    # hard on the plane (plant truth) while the operator pushes 60 N into it
    assert peer["peak_normal_force_N"] > 40.0
    assert peer["deviation_max_mm"] < 0.05
    assert peer["deviation_max_mm"] <= 1.5 * fix["deviation_max_mm"] + 1e-3
    # the same trial: the tool went the same way with the same effort and smoothness
    assert abs(peer["effort_Ns"] - fix["effort_Ns"]) < 0.05 * fix["effort_Ns"]
    assert 0.0 < peer["tcp_accel_peak"] < 5.0
    assert peer["step_us_median"] <= peer["step_us_p99"]


def test_short_ex4_peer_keeps_out_of_the_dome_and_brakes_smoothly() -> None:
    from vfix.scenarios.compare import run_comparison

    # Example 4 up to 8.5 s: the hand aims into the dome (A) and drags the tool over it (B)
    cmp = run_comparison("paper-ex4", duration=8.5, methods=["dqrobotics"])
    (peer,) = cmp.methods
    m = peer.metrics
    assert peer.status == "ok" and m["qp_failures"] == 0
    assert m["peak_normal_force_N"] > 20.0  # the operator pushes into the dome (within 2 mm)
    assert m["penetration_max_mm"] < 0.05
    # the always-present VFI rows brake the approach gradually (no jump at an activation band)
    assert m["tcp_accel_peak"] < 3.0


def test_without_dqrobotics_the_error_names_the_peers_extra(robot: Robot, monkeypatch) -> None:
    import sys

    from vfix.errors import MissingDependency

    monkeypatch.setitem(sys.modules, "dqrobotics", None)  # import dqrobotics -> ImportError
    with pytest.raises(MissingDependency, match=r"vfix\[peers\]"):
        DQRoboticsFixture(robot, Plane([0.85, 0, 0.9], [0, 0, 1]))
