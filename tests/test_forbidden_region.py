"""Forbidden-region controller: the state machine of Fig. 3 with synthetic inputs, and closed
loops on an exact kinematic plant (q̇ = q̇_ref integrated), incl. a moving region."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from vfix.control.setpoint import SetpointController
from vfix.errors import ConfigurationError
from vfix.fixtures.forbidden_region import ForbiddenRegionController
from vfix.fixtures.region import ForbiddenRegion, Patch, Translation
from vfix.geometry import Plane, Sphere
from vfix.robot import Robot
from vfix.sim.operator import CompositeOperator, HandOperator, ScriptedPush
from vfix.sim.trajectory import WaypointTrajectory

SIGMA_R = np.array([0.0, math.pi / 4.0, math.pi - 0.1])
CORNER = np.array([0.95, -0.05, 0.85])
DT = 1e-3
RAW = {"force_filter_hz": None}  # single-sample logic tests: transitions on the raw force


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


@pytest.fixture(scope="module")
def corner() -> ForbiddenRegion:
    return ForbiddenRegion.box_corner(CORNER)


@pytest.fixture(scope="module")
def example4() -> ForbiddenRegion:
    return ForbiddenRegion.example4()


def q_at(robot: Robot, p) -> np.ndarray:
    return robot.inverse_kinematics(np.asarray(p, dtype=float), SIGMA_R)


def wrench(f) -> np.ndarray:
    return np.array([*f, 0.0, 0.0, 0.0], dtype=float)


def mode(ctrl: ForbiddenRegionController) -> str:
    assert ctrl.mode_names[ctrl.telemetry()["mode"]] == ctrl.mode_name
    return ctrl.mode_name


def kinematic_run(ctrl, robot, q, operator, duration, t0=0.0):
    """Exact kinematic plant: q_{k+1} = q_k + T_s q̇_ref; the operator sees the true pose."""
    n = round(duration / DT)
    dq = np.zeros(6)
    ctrl.reset(q, dq, t0)
    if operator is not None:
        operator.reset()
    P = np.empty((n, 3))
    V = np.empty((n, 3))
    modes = np.empty(n, dtype=int)
    zero3 = np.zeros(3)
    for k in range(n):
        t = t0 + k * DT
        rs = robot.compute(q, dq)
        v = rs.J[:3] @ dq
        w = np.zeros(6) if operator is None else operator.wrench(t, rs.p, rs.R, v, zero3)
        dq = ctrl.step(q, dq, w, t)
        assert np.all(np.isfinite(dq))
        modes[k] = ctrl.mode
        P[k], V[k] = rs.p, v
        q = q + DT * dq
    return P, V, modes, q


def quick_returns(modes: np.ndarray, window: float) -> int:
    """Number of switches back to the previous state within ``window`` [s] (chattering)."""
    idx = np.flatnonzero(np.diff(modes)) + 1
    return sum(
        1 for u, v in itertools.pairwise(idx) if modes[v] == modes[u - 1] and (v - u) * DT < window
    )


def contact_events(modes: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) sample indices of the maximal runs of non-FREE states."""
    nonfree = modes != 0
    edges = np.flatnonzero(np.diff(nonfree.astype(int)))
    starts = list(edges[nonfree[edges + 1]] + 1)
    ends = list(edges[~nonfree[edges + 1]])
    if nonfree[0]:
        starts.insert(0, 0)
    if nonfree[-1]:
        ends.append(len(modes) - 1)
    return list(zip(starts, ends, strict=True))


# ============================================================ state machine, synthetic inputs
def test_surface_is_entered_within_d_fr_only_when_the_force_points_into_the_forbidden_side(
    robot, corner
):
    ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R, **RAW)
    q = q_at(robot, CORNER + np.array([0.05, 0.05, 0.0005]))  # 0.5 mm above the floor z
    ctrl.reset(q, np.zeros(6))
    assert mode(ctrl) == "FREE"
    ctrl.step(q, np.zeros(6), wrench([3.0, 0.0, 5.0]), 0.001)  # pulls away: stay free
    assert mode(ctrl) == "FREE"
    ctrl.step(q, np.zeros(6), wrench([3.0, 0.0, -0.5]), 0.002)  # s_fr e_⊥ᵀ f < 0
    assert mode(ctrl) == "SURFACE:z"
    q_far = q_at(robot, CORNER + np.array([0.05, 0.05, 0.003]))  # 3 mm > d_fr, at rest
    ctrl.reset(q_far, np.zeros(6))
    ctrl.step(q_far, np.zeros(6), wrench([0.0, 0.0, -50.0]), 0.001)
    assert mode(ctrl) == "FREE"


def test_lookahead_enters_earlier_at_higher_approach_speed(robot, corner):
    ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R, **RAW)
    q = q_at(robot, CORNER + np.array([0.05, 0.05, 0.003]))  # 3 mm above the floor
    v = np.array([0.0, 0.0, -0.5, 0.0, 0.0, 0.0])  # approaching at 0.5 m/s
    dq = np.linalg.solve(robot.jacobian(q), v)
    ctrl.reset(q, np.zeros(6))
    ctrl.step(q, dq, wrench([0.0, 0.0, -10.0]), 0.001)  # reach 1 mm + 5 ms * 0.5 m/s
    assert mode(ctrl) == "SURFACE:z"
    ctrl.reset(q, np.zeros(6))
    ctrl.step(q, 0.1 * dq, wrench([0.0, 0.0, -10.0]), 0.001)  # 0.05 m/s: reach 1.25 mm
    assert mode(ctrl) == "FREE"


def test_release_needs_more_than_f_fr_and_the_dwell_time(robot, corner):
    ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R, **RAW)
    q = q_at(robot, CORNER + np.array([0.05, 0.05, 0.0002]))
    dq = np.zeros(6)
    ctrl.reset(q, dq, 0.0)
    ctrl.step(q, dq, wrench([0.0, 0.0, -5.0]), 0.001)
    assert mode(ctrl) == "SURFACE:z"
    t = 0.001
    for _ in range(60):  # 0 < pull < f_fr: inside the hysteresis band, stays
        t += DT
        ctrl.step(q, dq, wrench([0.0, 0.0, 0.9 * corner.f_fr]), t)
        assert mode(ctrl) == "SURFACE:z"
    ctrl.reset(q, dq, 0.0)
    ctrl.step(q, dq, wrench([0.0, 0.0, -5.0]), 0.001)
    t, left = 0.001, None
    for _ in range(60):  # pull 1.5 f_fr right after the entry: released after the dwell
        t += DT
        ctrl.step(q, dq, wrench([0.0, 0.0, 1.5 * corner.f_fr]), t)
        if mode(ctrl) == "FREE":
            left = t
            break
    assert left is not None
    assert left - 0.001 == pytest.approx(ctrl.dwell_time, abs=1.5 * DT)
    assert ctrl.switches == 2 and ctrl.contacts == 1


def test_corner_contacts_enter_the_edge_or_vertex_in_one_sample(robot, corner):
    ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R, **RAW)
    for offset, f, expected in (
        ([0.0004, 0.05, 0.0004], [-5.0, 0.0, -5.0], "EDGE:x|z"),
        ([0.0004, 0.0004, 0.05], [-5.0, -5.0, 1.0], "EDGE:x|y"),
        ([0.0004, 0.0004, 0.0004], [-5.0, -5.0, -5.0], "VERTEX:x|y|z"),
        ([0.0004, 0.05, 0.0004], [-5.0, 0.0, 5.0], "SURFACE:x"),
    ):
        q = q_at(robot, CORNER + offset)
        ctrl.reset(q, np.zeros(6))
        ctrl.step(q, np.zeros(6), wrench(f), 0.001)
        assert mode(ctrl) == expected
        assert ctrl.switches == 1


def test_edge_releases_follow_the_papers_per_surface_rule_for_orthogonal_patches(robot, corner):
    """At the x|z edge (orthogonal normals) the multiplier rule releases patch k exactly when
    s_fr,k e_⊥,kᵀ f > f_fr (Sec. III-A)."""
    rng = np.random.default_rng(4)
    ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R, **RAW)
    q = q_at(robot, CORNER + np.array([0.0002, 0.06, 0.0002]))
    normals = {"x": np.array([1.0, 0, 0]), "z": np.array([0, 0, 1.0])}
    for _ in range(25):
        ctrl.reset(q, np.zeros(6))
        ctrl.step(q, np.zeros(6), wrench([-5.0, 0.0, -5.0]), 0.001)
        assert mode(ctrl) == "EDGE:x|z"
        f = rng.uniform(-8.0, 8.0, 3)
        f[1] = abs(f[1])  # never into y (far anyway)
        ctrl.step(q, np.zeros(6), wrench(f), 0.001 + ctrl.dwell_time + DT)
        kept = sorted(k for k, n in normals.items() if n @ f <= corner.f_fr)
        expected = ("FREE", f"SURFACE:{kept[0] if kept else ''}", "EDGE:x|z")[len(kept)]
        assert mode(ctrl) == expected, f"force {f}"


def test_force_noise_inside_the_hysteresis_band_does_not_chatter_with_the_filter(robot, corner):
    """Normal pull of 1 N (inside [0, f_fr]) plus white noise of 1 N std per sample: the
    filtered transition force stays inside the band; the raw force would chatter."""
    rng = np.random.default_rng(8)
    q = q_at(robot, CORNER + np.array([0.05, 0.05, 0.0002]))
    noise = rng.normal(0.0, 1.0, (1500, 3))
    counts = {}
    for label, kw in (("filtered", {}), ("raw", RAW)):
        ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R, **kw)
        ctrl.reset(q, np.zeros(6))
        ctrl.step(q, np.zeros(6), wrench([0.0, 0.0, -5.0]), 0.0)
        assert mode(ctrl) == "SURFACE:z"
        for k in range(1500):
            ctrl.step(q, np.zeros(6), wrench(np.array([0.0, 0.0, 1.0]) + noise[k]), (k + 1) * DT)
        counts[label] = ctrl.switches
    assert counts["filtered"] == 1  # the entry only
    assert counts["raw"] > 5


def test_tool_starting_in_the_forbidden_side_is_captured_at_reset(robot, corner):
    ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R)
    q = q_at(robot, CORNER + np.array([0.05, 0.05, -0.0002]))
    ctrl.reset(q, np.zeros(6))
    assert mode(ctrl) == "SURFACE:z"


def test_two_touching_patches_without_an_edge_stay_on_one_surface(robot):
    planes = [Patch(Plane(CORNER, [1, 0, 0]), 1, "x"), Patch(Plane(CORNER, [0, 0, 1]), 1, "z")]
    region = ForbiddenRegion(planes, edges=(), vertices=())
    ctrl = ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R, **RAW)
    q = q_at(robot, CORNER + np.array([0.0004, 0.05, 0.0004]))
    ctrl.reset(q, np.zeros(6))
    ctrl.step(q, np.zeros(6), wrench([-5.0, 0.0, -8.0]), 0.001)
    assert mode(ctrl) == "SURFACE:z"  # the more strongly pushed patch


def test_telemetry_has_fixed_shapes_in_every_state(robot, corner):
    ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R, **RAW)
    shapes = None
    for n, (offset, f) in enumerate(
        (
            ([0.05, 0.05, 0.05], [0.0, 0.0, 0.0]),
            ([0.05, 0.05, 0.0004], [0.0, 0.0, -5.0]),
            ([0.0004, 0.05, 0.0004], [-5.0, 0.0, -5.0]),
            ([0.0004, 0.0004, 0.0004], [-5.0, -5.0, -5.0]),
        )
    ):
        q = q_at(robot, CORNER + offset)
        ctrl.reset(q, np.zeros(6))
        ctrl.step(q, np.zeros(6), wrench(f), 0.001)
        tel = ctrl.telemetry()
        assert tel["mode"] == (0, 3, 1 + 3 + 1, 1 + 3 + 3)[n]
        now = {k: np.shape(v) for k, v in tel.items()}
        assert shapes is None or now == shapes
        shapes = now
        assert np.isfinite(tel["signed_distance"]) and tel["n_near"] >= n
        assert np.count_nonzero(tel["active"] >= 0) == (0, 1, 2, 3)[n]


def test_controller_rejects_bad_configuration(robot, corner):
    with pytest.raises(ConfigurationError, match="ForbiddenRegion"):
        ForbiddenRegionController(robot, [Plane(CORNER, [0, 0, 1])])
    with pytest.raises(ConfigurationError, match="orientation"):
        ForbiddenRegionController(robot, corner, orientation="loose")
    ctrl = ForbiddenRegionController(robot, corner)
    with pytest.raises(ConfigurationError, match="before reset"):
        ctrl.step(np.zeros(6), np.zeros(6), np.zeros(6), 0.0)


# ============================================================ set-point law
def test_setpoint_error_decays_exponentially_with_rate_a_xi_on_a_kinematic_plant(robot):
    target = np.array([1.0, 0.0, 1.0])
    q = q_at(robot, target + np.array([0.01, -0.015, 0.008]))
    sp = SetpointController(robot, target, orientation_reference=SIGMA_R)
    dq = np.zeros(6)
    sp.reset(q, dq)
    e0 = np.linalg.norm(robot.fk(q)[0] - target)
    for k in range(200):
        dq = sp.step(q, dq, np.zeros(6), k * DT)
        q = q + DT * dq
    e1 = np.linalg.norm(robot.fk(q)[0] - target)
    a = sp.gains.a_xi
    assert e1 / e0 == pytest.approx((1.0 - a * DT) ** 200, rel=2e-3)  # explicit Euler of ė = −a e
    assert np.abs(sp.telemetry()["phi_ep"]).max() < 1e-6


def test_setpoint_follows_a_moving_point_with_its_velocity_feedforward(robot):
    p0 = np.array([1.0, 0.0, 1.0])
    v = np.array([0.05, 0.02, 0.0])
    q = q_at(robot, p0)
    sp = SetpointController(robot, p0, orientation_reference=SIGMA_R)
    dq = np.zeros(6)
    sp.reset(q, dq)
    for k in range(300):
        sp.set_point(p0 + v * k * DT, v)
        dq = sp.step(q, dq, np.zeros(6), k * DT)
        q = q + DT * dq
    err = robot.fk(q)[0] - (p0 + v * 300 * DT)
    assert np.linalg.norm(err) < 1e-6


# ============================================================ closed loop, kinematic plant
def _example4_operator() -> HandOperator:
    """Path A–G of Sec. V-D as hand targets beyond the boundary (pull <= 100 N)."""
    p0 = [1.094, 0.02, 1.077]
    pts = [
        p0,
        [0.95, 0.0, 0.85],  # A/B: into the dome, slide on it
        [0.95, 0.08, 0.85],
        [1.2, 0.05, 0.95],  # C/D: to the cylinder wall, down along it
        [1.15, 0.0, 0.6],  # E: below the floor and outside the cylinder: the edge circle
        [1.05, 0.0, 0.6],  # F: inwards below the floor: the floor
        [1.0, 0.0, 1.0],  # G: up, free
    ]
    return HandOperator(300.0, 10.0, WaypointTrajectory(pts, durations=1.0), max_force=100.0)


def test_example4_path_a_to_g_never_penetrates_more_than_0p1mm(robot, example4):
    ctrl = ForbiddenRegionController(robot, example4, orientation_reference=SIGMA_R)
    q = q_at(robot, [1.094, 0.02, 1.077])
    P, _, modes, _ = kinematic_run(ctrl, robot, q, _example4_operator(), 6.5)
    sd = example4.signed_distances(P)
    assert -sd.min() <= 1e-4
    visited = [ctrl.mode_names[m] for m in modes[np.r_[0, np.flatnonzero(np.diff(modes)) + 1]]]
    assert visited == [
        "FREE",
        "SURFACE:dome",
        "FREE",
        "SURFACE:cylinder",
        "EDGE:cylinder|floor",
        "SURFACE:floor",
        "FREE",
    ]
    for a, b in contact_events(modes):
        assert np.count_nonzero(np.diff(modes[a : b + 2])) <= 3  # no chattering


def test_tangential_velocity_is_continuous_at_every_switch(robot, example4):
    ctrl = ForbiddenRegionController(robot, example4, orientation_reference=SIGMA_R)
    q = q_at(robot, [1.094, 0.02, 1.077])
    P, V, modes, _ = kinematic_run(ctrl, robot, q, _example4_operator(), 6.5)
    idx = np.flatnonzero(np.diff(modes)) + 1
    for k in idx:
        before, after = V[k], V[k + 1]  # V[k+1] is the velocity commanded at sample k
        name = ctrl.mode_names[modes[k]]
        if name.startswith("SURFACE:"):
            patch = example4.patches[example4.index(name.split(":")[1])]
            n = patch.surface.closest_point(P[k]).normal
            jump = (after - before) - ((after - before) @ n) * n  # tangential part
        elif name.startswith("EDGE:"):
            (e,) = [e for e in example4.edges if e.name == name.split(":")[1]]
            tangent = e.curve.closest_point(P[k]).frame[:, 0]
            jump = ((after - before) @ tangent) * tangent
        else:
            jump = after - before
        assert np.linalg.norm(jump) < 0.02 * max(np.linalg.norm(before), 0.05), name


def _corner_push_operator(seed: int | None = None) -> CompositeOperator:
    """Hand drags the tool around the corner cell; scripted 100 N pushes into a face, an edge
    and the vertex (total force <= 100 N during the pushes)."""
    c = CORNER
    hand = HandOperator(
        250.0,
        15.0,
        WaypointTrajectory(
            c + np.array([[0.06, 0.06, 0.06], [-0.03, 0.06, 0.06], [-0.03, 0.06, -0.03],
                          [-0.03, -0.03, -0.03]]),
            durations=0.6,
        ),
        max_force=30.0,
        force_noise_std=0.0 if seed is None else 0.5,
        seed=seed,
    )  # fmt: skip
    d = np.array([-1.0, -1.0, -1.0]) / math.sqrt(3.0)
    return CompositeOperator(
        [
            hand,
            ScriptedPush(0.45, 0.5, [-1.0, 0.0, 0.0], 70.0, ramp=0.1),
            ScriptedPush(1.05, 0.5, [-1.0, 0.0, -1.0], 70.0, ramp=0.1),
            ScriptedPush(1.7, 0.6, d, 70.0, ramp=0.1),
        ]
    )


def test_box_corner_pushes_into_face_edge_and_vertex_stay_within_0p1mm(robot, corner):
    ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R)
    q = q_at(robot, CORNER + np.array([0.06, 0.06, 0.06]))
    P, _, modes, _ = kinematic_run(ctrl, robot, q, _corner_push_operator(), 2.4)
    sd = corner.signed_distances(P)
    assert -sd.min() <= 1e-4
    names = {ctrl.mode_names[m] for m in modes}
    assert {"SURFACE:x", "EDGE:x|z", "VERTEX:x|y|z"} <= names
    assert ctrl.contacts <= 2


def test_box_corner_switches_are_bumpless_within_the_rate_limit(robot, corner):
    """At every switch (FREE → face → edge → vertex) the commanded TCP velocity J q̇_ref
    changes by at most a_L T_s (the landing acceleration over one sample) and the angular
    one by at most 1 rad/s² · T_s; the paper's switch (ξ^p ≡ 0 at once) jumps by the whole
    approach speed. Exact kinematic plant."""
    jumps = {}
    for bumpless in (True, False):
        ctrl = ForbiddenRegionController(
            robot, corner, orientation_reference=SIGMA_R, bumpless=bumpless
        )
        q = q_at(robot, CORNER + np.array([0.06, 0.06, 0.06]))
        op = _corner_push_operator()
        dq, qs, cmds, modes = np.zeros(6), [], [], []
        ctrl.reset(q, dq, 0.0)
        op.reset()
        for k in range(2000):
            t = k * DT
            rs = robot.compute(q, dq)
            dq = ctrl.step(q, dq, op.wrench(t, rs.p, rs.R, rs.J[:3] @ dq, np.zeros(3)), t)
            qs.append(q)
            cmds.append(dq.copy())
            modes.append(ctrl.mode)
            q = q + DT * dq
        sw = np.flatnonzero(np.diff(modes)) + 1
        names = [ctrl.mode_names[modes[k]] for k in sw]
        assert names == ["SURFACE:x", "EDGE:x|z", "VERTEX:x|y|z"]
        twist = [robot.jacobian(qs[k]) @ (cmds[k] - cmds[k - 1]) for k in sw]
        jumps[bumpless] = [(np.linalg.norm(w[:3]), np.linalg.norm(w[3:])) for w in twist]
    a_l = ctrl.landing_acceleration
    for lin, ang in jumps[True]:
        assert lin <= a_l * DT and ang <= 1.0 * DT
    assert min(lin for lin, _ in jumps[False]) > 0.1  # m/s in one sample


def test_set_deviation_swaps_the_transversal_reference_of_a_running_law(robot):
    """The hook the landing uses: a hard kinematic SFC tracks Δσ = 1 mm after
    set_deviation(1 mm) and returns to ξ = 0 after set_deviation(None), each with ė = −a_ξ e."""
    from vfix.control.sfc import KinematicSFC

    floor = Plane(CORNER, [0.0, 0.0, 1.0])
    law = KinematicSFC(robot, floor, transversal="hard", orientation_reference=SIGMA_R)
    q = q_at(robot, CORNER + np.array([0.05, 0.05, 0.0]))
    dq = np.zeros(6)
    law.reset(q, dq, 0.0)
    a_xi = law.gains.a_xi
    t = 0.0
    for target in (1e-3, None):
        law.set_deviation(target)
        for _ in range(1000):
            dq = law.step(q, dq, np.zeros(6), t)
            q = q + DT * dq
            t += DT
        xi = robot.fk(q)[0][2] - CORNER[2]
        goal = 0.0 if target is None else target
        assert abs(xi - goal) <= 1e-3 * math.exp(-a_xi * 1.0) * 1.1


def test_landing_reference_starts_at_the_handed_over_state_and_stays_feasible():
    """ξ^p(τ) of a switch: starts at (x0, v0), stays in the feasible cone A z >= 0 for all τ,
    decays to 0; a penetration-side residual of x0 is removed (projected onto the cone)."""
    from vfix.fixtures.forbidden_region import _Landing

    rng = np.random.default_rng(3)
    taus = np.r_[0.0, np.geomspace(1e-4, 5.0, 400)]
    for dim in (1, 2, 3):
        for _ in range(20):
            A = rng.normal(size=(dim, dim))  # a random pointed cone (edge wedge, vertex)
            if abs(np.linalg.det(A)) < 0.2:
                continue
            z = rng.uniform(0.0, 5e-3, dim)  # A x0 = z >= 0: x0 in the cone
            x0 = np.linalg.solve(A, z)
            v0 = rng.normal(0.0, 0.2, dim)
            land = _Landing(dim, 5.0, 1e6, DT)
            land.start(0.0, x0, v0, A)
            xs = np.array([land(t).value for t in taus])
            assert np.all(xs @ A.T >= -1e-12)
            assert np.allclose(xs[0], x0, atol=1e-15)
            assert np.linalg.norm(xs[-1]) < 1e-6
            if np.all(A @ v0 >= 0.0) or np.all(z > 1e-4):
                assert np.allclose(land.initial_rate, v0, atol=1e-12)
    land = _Landing(1, 5.0, 250.0, DT)
    land.start(0.0, [-2e-5], [-0.01], [[1.0]])  # 20 µm inside, moving further in
    assert land(0.0).value[0] == 0.0 and land.initial_rate[0] >= 0.0


def test_random_operator_trials_never_penetrate_and_never_chatter(robot, corner):
    rng = np.random.default_rng(2024)
    ctrl = ForbiddenRegionController(robot, corner, orientation_reference=SIGMA_R)
    worst = 0.0
    for trial in range(20):
        start = CORNER + rng.uniform(0.02, 0.08, 3)
        targets = [start] + [CORNER + rng.uniform(-0.05, 0.1, 3) for _ in range(3)]
        hand = HandOperator(
            rng.uniform(150.0, 400.0),
            rng.uniform(5.0, 20.0),
            WaypointTrajectory(targets, durations=0.5),
            max_force=100.0,
            force_noise_std=0.5,
            seed=trial,
        )
        P, _, modes, _ = kinematic_run(ctrl, robot, q_at(robot, start), hand, 1.5)
        sd = corner.signed_distances(P)
        worst = max(worst, -sd.min())
        assert np.all(np.isfinite(P))
        assert quick_returns(modes, 2.0 * ctrl.dwell_time) == 0, f"trial {trial}"
        for a, b in contact_events(modes):
            assert np.count_nonzero(np.diff(modes[a : b + 2])) <= 6, f"trial {trial}"
    assert worst <= 2e-4


# ============================================================ moving region
def test_translating_plane_pushes_a_resting_tool_without_penetration(robot):
    """A floor rising at 5 cm/s meets the tool (no operator force): SFC holds ξ = 0 relative
    to the moving plane and the tool rides on it."""
    motion = Translation([0.0, 0.0, 0.05])
    floor = Patch(Plane([0.9, 0.0, 0.80], [0.0, 0.0, 1.0]), +1, "floor", motion=motion)
    region = ForbiddenRegion([floor])
    ctrl = ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R)
    q = q_at(robot, [1.0, 0.0, 0.82])
    P, V, modes, _ = kinematic_run(ctrl, robot, q, None, 1.0)
    t = np.arange(len(P)) * DT
    sd = region.signed_distances(P, t)
    assert -sd.min() <= 1e-4
    assert ctrl.mode_names[modes[-1]] == "SURFACE:floor"
    assert V[-1, 2] == pytest.approx(0.05, abs=1e-3)  # carried along with the plane
    assert sd[-1] == pytest.approx(0.0, abs=2e-4)


def test_translating_sphere_is_avoided_while_the_operator_holds_the_tool(robot):
    """A sphere sweeping through the tool's position pushes it aside; the tool never enters."""
    motion = Translation([-0.08, 0.0, 0.0])
    ball = Patch(Sphere([1.15, 0.0, 0.95], 0.05), +1, "ball", motion=motion)
    region = ForbiddenRegion([ball])
    ctrl = ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R)
    start = np.array([1.0, 0.01, 0.95])
    hold = HandOperator(200.0, 10.0, start, max_force=100.0)
    P, _, modes, _ = kinematic_run(ctrl, robot, q_at(robot, start), hold, 1.8)
    t = np.arange(len(P)) * DT
    sd = region.signed_distances(P, t)
    assert -sd.min() <= 1e-4
    assert "SURFACE:ball" in {ctrl.mode_names[m] for m in modes}


# ============================================================ n joints
@pytest.mark.parametrize("n", [6, 7])
def test_velocity_feed_forward_moves_the_tcp_with_the_patch_without_rotating_it_for_n_joints(n):
    from vfix.fixtures.fr_handover import velocity_feed_forward

    rng = np.random.default_rng(n)
    J = rng.normal(size=(6, n))
    d_dot = np.array([0.02, -0.01, 0.03])
    dq = velocity_feed_forward(J, d_dot)
    assert dq.shape == (n,)
    np.testing.assert_allclose(J @ dq, [*d_dot, 0.0, 0.0, 0.0], atol=1e-12)
    if n > 6:  # the minimum-norm solution: no part in the null space of J
        null = np.linalg.svd(J)[2][6:]
        np.testing.assert_allclose(null @ dq, 0.0, atol=1e-12)
