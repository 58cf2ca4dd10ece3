"""The playground's state logic without a browser (vfix.play.session, pacing, geometry).

Properties measured from the plant log and the geometry: a push across a soft fixture moves
the tool by τ⊥/k⊥, a hard fixture holds within its bound, the dragged hand moves the tool
along the manifold, a recording is the same log a single run writes, the pacer counts missed
periods, the meshes lie on the manifold.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError, ScenarioError
from vfix.geometry import Circle, Cylinder
from vfix.play import geometry as geo
from vfix.play.pacing import RealTimePacer
from vfix.play.session import (
    HARD_BOUND,
    REGION_BOUND,
    FixtureSettings,
    PlaySession,
    fixture_overrides,
)
from vfix.scenarios import load_scenario
from vfix.sim import run
from vfix.sim.log import SimLog


# --------------------------------------------------------------------------- pacing
class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_pacer_releases_periods_with_the_wall_clock_and_counts_the_missed_ones():
    clock = FakeClock()
    pacer = RealTimePacer(1e-3, max_lag=0.05, window=1.0, clock=clock)
    assert pacer.due() == 0
    clock.now += 0.0105
    assert pacer.due() == 10  # 10 whole periods have elapsed
    pacer.done(10)
    clock.now += 0.2  # the loop stalls for 200 ms: 200 periods owed, 50 made up
    assert pacer.due() == 50
    assert pacer.missed == 150
    pacer.done(50)
    assert pacer.due() == 0
    # the simulated clock slipped by the missed periods: 260 periods of wall time, 60 simulated
    assert pacer.done_periods + pacer.missed == 210
    assert pacer.realtime_factor == pytest.approx(60e-3 / 0.2105, rel=1e-9)


def test_pacer_keeps_real_time_factor_one_when_it_keeps_up_and_pause_misses_nothing():
    clock = FakeClock()
    pacer = RealTimePacer(1e-3, window=0.5, clock=clock)
    for _ in range(200):
        clock.now += 0.005
        pacer.done(pacer.due())
    assert pacer.missed == 0
    assert pacer.realtime_factor == pytest.approx(1.0, abs=0.02)
    pacer.pause()
    clock.now += 3.0
    assert pacer.due() == 0
    pacer.resume()
    clock.now += 0.004
    assert pacer.due() == 4
    assert pacer.missed == 0


# --------------------------------------------------------------------------- geometry
def test_tube_lies_at_its_radius_around_the_curve_and_surface_mesh_on_the_surface():
    circle = Circle(center=[0.8, 0.0, 0.9], radius=0.15, normal=[0, 0, 1])
    pts = geo.curve_points(circle, 120)
    assert np.allclose(np.linalg.norm(pts[:, :2] - [0.8, 0.0], axis=1), 0.15)
    tube = geo.tube_mesh(pts, 0.004, sides=8)
    d = [circle.closest_point(v).distance for v in tube.vertices[::7]]
    assert np.allclose(d, 0.004, atol=2e-5)
    assert tube.faces.max() < len(tube.vertices)

    cyl = Cylinder(point=[0.9, 0.0, 0.6], axis=[0, 0, 1], radius=0.2, height=0.5)
    mesh = geo.surface_mesh(cyl, 12)
    assert np.allclose(np.linalg.norm(mesh.vertices[:, :2] - [0.9, 0.0], axis=1), 0.2)
    loops = geo.surface_boundary(cyl)  # the angle is closed: only the two end circles
    assert len(loops) == 2
    assert {round(float(loop[:, 2].mean()), 6) for loop in loops} == {0.6, 1.1}


# --------------------------------------------------------------------------- settings
def test_fixture_overrides_map_bandwidths_to_triple_poles_and_keep_the_file_otherwise():
    data = load_scenario("paper-ex1").data
    out = fixture_overrides(data, FixtureSettings(bandwidth_eta=10.0, bandwidth_xi=20.0))
    assert out["fixture"]["gains"]["a_xi"] == [8000.0, 1200.0, 60.0]  # (s + 20)³
    assert out["fixture"]["gains"]["a_eta"] == [1000.0, 300.0, 30.0]
    assert out["fixture"]["level"] == data["fixture"]["level"]
    assert "gains" not in data["fixture"]  # the loaded scenario is untouched
    hard = fixture_overrides(data, FixtureSettings(level="hard", normal_stiffness=2000.0))
    assert hard["fixture"]["level"] == "hard" and "normal_stiffness" not in hard["fixture"]


# --------------------------------------------------------------------------- session
@pytest.fixture(scope="module")
def soft():
    return PlaySession("paper-ex1")


def _plateau_mean(session, n_chunks, chunk=10):
    xi, pred = [], []
    for _ in range(n_chunks):
        session.advance(chunk)
        r = session.readout()
        xi.append(r.xi[0])
        pred.append(r.force_across / session.fixture_stiffness)
    return float(np.mean(xi)), float(np.mean(pred))


def test_push_across_a_soft_fixture_yields_by_the_normal_stiffness(soft):
    soft.reset()
    soft.advance(200)
    xi0 = soft.readout().xi[0]
    soft.push("normal", 20.0, duration=1.6, ramp=0.2)
    soft.advance(500)  # ramp and settling
    xi, pred = _plateau_mean(soft, 80)  # 0.8 s of the plateau
    # ξ1 = τ⊥/k⊥ (23b at rest) with τ⊥ the whole operator force across (push − hand spring)
    assert xi - xi0 == pytest.approx(pred, rel=0.1)
    kh = soft.hand_params["stiffness"]
    assert xi - xi0 == pytest.approx(20.0 / (soft.fixture_stiffness + kh), rel=0.15)
    soft.advance(600)
    assert not soft.readout().pushing
    assert abs(soft.readout().xi[0] - xi0) < 1e-3  # released: back onto the circle


def test_push_against_a_hard_fixture_stays_within_the_bound():
    s = PlaySession("paper-ex1", FixtureSettings(level="hard"))
    assert s.level == "hard" and math.isnan(s.fixture_stiffness)
    s.advance(200)
    s.push("normal", 20.0, duration=1.0, ramp=0.2)
    worst = 0.0
    for _ in range(100):
        s.advance(10)
        worst = max(worst, s.readout().deviation)
    assert s.readout().bound == HARD_BOUND
    assert worst < HARD_BOUND


def test_dragged_hand_moves_the_tool_along_the_circle_and_the_recording_is_a_run_log(
    soft, tmp_path
):
    soft.reset()
    circle = soft.manifold
    soft.advance(100)
    th0 = circle.closest_point(soft.readout().p_tcp).theta
    soft.start_recording()
    for k in range(1, 61):  # the hand target walks 0.3 rad (4.5 cm) along the circle in 1.2 s
        soft.set_hand_target(circle.point_at(th0 + 0.3 * min(1.0, k / 50)))
        soft.advance(20)
    path = soft.stop_recording(tmp_path / "rec")
    log = SimLog.load(path)
    assert len(log) == 1200
    assert np.allclose(np.diff(log.t), soft.dt)
    th = np.array([circle.closest_point(p).theta for p in log.p_tcp[::20]])
    dist = np.array([circle.closest_point(p).distance for p in log.p_tcp[::20]])
    assert th[-1] - th0 > 0.2  # followed the hand along the circle (> 3 cm)
    assert dist.max() < 2e-3  # while staying on it (soft: only the small radial pull yields)
    metrics = json.loads((tmp_path / "rec" / "metrics.json").read_text())
    assert metrics["scenario"] == "paper-ex1"
    assert metrics["deviation_max"] == pytest.approx(dist.max(), abs=5e-4)
    assert metrics["samples"] == len(log)
    assert log.meta["recorded_by"] == "vfix play"


def test_chunks_of_a_live_run_join_to_the_single_run():
    sc = load_scenario("paper-ex1")
    a, b = sc.build(), sc.build()
    whole = run(a.plant, a.controller, a.operator, 0.06, robot=a.robot)
    parts = [run(b.plant, b.controller, b.operator, 0.02, robot=b.robot)]
    parts += [
        run(b.plant, b.controller, b.operator, 0.02, robot=b.robot, reset=False) for _ in (1, 2)
    ]
    joined = SimLog.concatenate(parts)
    for key in ("t", "q", "dq", "p_tcp", "wrench_true", "wrench_meas", "command", "tau"):
        assert np.array_equal(getattr(joined, key), getattr(whole, key)), key
    assert set(joined.telemetry) == set(whole.telemetry)
    assert np.array_equal(joined.telemetry["xi"], whole.telemetry["xi"])


def test_bad_inputs_name_the_value():
    with pytest.raises(ScenarioError, match="no built-in scenario 'paper-ex9'"):
        PlaySession("paper-ex9")
    s = PlaySession.__new__(PlaySession)  # direction check needs no scenario
    with pytest.raises(ConfigurationError, match="push direction must be one of"):
        PlaySession.push(s, "sideways", 10.0)
    with pytest.raises(ConfigurationError, match="at least one log"):
        SimLog.concatenate([])


def test_hand_pulled_into_the_forbidden_region_lands_on_its_surface_and_stays_out():
    s = PlaySession("paper-ex4")
    s.advance(50)
    p0 = s.readout().p_tcp
    goal = p0 + np.array([-0.12, -0.02, -0.23])  # inside the dome
    dome = s.region.patches[s.region.index("dome")]
    depth = -dome.feasible_side * dome.project(goal).distance
    assert depth > 0.01
    worst = np.inf
    for k in range(1, 41):  # drag over 1 s, then hold for 2 s
        s.set_hand_target(p0 + (goal - p0) * k / 40)
        s.advance(25)
        worst = min(worst, s.readout().deviation)
    modes = set()
    for _ in range(80):
        s.advance(25)
        r = s.readout()
        worst = min(worst, r.deviation)
        modes.add(r.mode_name)
    r = s.readout()
    assert "SURFACE:dome" in modes
    assert r.bound == REGION_BOUND
    assert worst > -REGION_BOUND  # the hard region held: penetration below the bound
    assert r.deviation < 1e-3  # on the surface (the hand pulls it in)
    # ... against the hand's spring, stretched by the target's depth behind the surface
    assert r.force_across == pytest.approx(s.hand_params["stiffness"] * depth, rel=0.2)
    s.push("normal", 20.0, duration=0.6, ramp=0.1)  # the nearest patch's normal, inwards
    for _ in range(30):
        s.advance(20)
        worst = min(worst, s.readout().deviation)
    assert worst > -REGION_BOUND


def test_a_replayed_log_names_its_scenario_from_its_meta_or_the_metrics_beside_it(tmp_path):
    from vfix.play.app import _scenario_of_log

    sc = load_scenario("paper-ex1").build()
    log = run(sc.plant, sc.controller, None, 0.005, robot=sc.robot)
    path = log.save(tmp_path / "a")
    with pytest.raises(ConfigurationError, match="does not name its scenario"):
        _scenario_of_log(path, log)
    (tmp_path / "a" / "metrics.json").write_text(json.dumps({"scenario": "paper-ex2"}))
    assert _scenario_of_log(path, log) == "paper-ex2"  # as `vfix run` writes it
    log.meta["scenario"] = "paper-ex1"  # as `vfix play` records it
    assert _scenario_of_log(path, log) == "paper-ex1"


def test_a_moving_fixture_shows_the_deviation_from_its_reference():
    s = PlaySession("paper-ex3")  # hard, the circle oscillating by Δσ(t) (34)
    assert s.moving
    shown, nominal = [], []
    for _ in range(60):
        log = s.advance(20)
        r = s.readout()
        shown.append(r.deviation)
        nominal.append(s.manifold.closest_point(log.p_tcp[-1]).distance)
    assert max(nominal) > 10 * HARD_BOUND  # the tool moves with the fixture ...
    assert max(shown) < HARD_BOUND  # ... and stays on it
