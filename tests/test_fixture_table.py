"""The 24 rows of Tables I and II: as data, and each in closed loop on the MuJoCo plant.

Every row runs its built-in scenario (``FixtureRow.scenario_spec()``): 1 ms sampling, F/T
sensor noise 0.5 N / 0.02 N m, joint friction on (viscous + Coulomb with stiction in the plant,
a smooth model in the controller), torque plant for dynamic laws and the joint-velocity servo
plant for kinematic laws. The assertions use the PLANT's TCP pose (the log's ``p_tcp``,
``R_tcp``), projected onto the manifold here, not the controller's telemetry.

Bounds and why:

* hard, Table I, 50 N normal push (0.3 s ramps) + 3 N m moment: |ξ| <= 0.5 mm at every
  sample (the paper's Example 2 reports < 0.4 mm). Dynamic laws feed the measured wrench
  forward in (17)/(39), so only the sensor noise, its one-sample latency and friction act on the
  high-gain position loop (measured: < 1 µm, the plant's stiction holds against the residue);
  kinematic laws reject the push with the velocity servo (measured ≈ 0.2 mm). Orientation
  under the 3 N m moment: the tool's rotation from σ_r stays below a fifth of what the soft
  orientation's k_r = 34.4 N m/rad would give (17 mrad of 87; measured: kinematic 8 mrad, the
  velocity servo's compliance; dynamic < 1 mrad).
* soft, Table I: ξ1 in the settled window = −F/k_⊥ = −10 mm within 2 % (noise and friction
  hunting averaged over 1.1 s); the tool rotates about the applied moment's axis and the angle
  follows the rotational impedance (25), m_r φ̈ + d_r φ̇ + k_r φ = |m(t)| (Table IV; overdamped,
  time constant ≈ d_r/k_r = 0.7 s, so compared with its response, not its steady state):
  kinematic laws within 5 % (measured 0.3 %); dynamic laws between 30 % and 105 % of it
  (measured 50–75 %): the wrist joints' stiction (1.4–2.5 N m against the 3 N m moment) holds
  part of the rotation back against the orientation loop (26), which has no integral action
  and acts through the small wrist inertias (a_o,1 · D_66 ≈ 2.4 N m/rad on joint 6).
* dynamic rows: RMS(ξ − Δσ(t)) over [0.5, 2.5] s: kinematic laws <= 0.5 mm (2.5 % of the
  20 mm amplitude of Example 3), dynamic laws <= 1.5 mm: the torque laws feed the friction
  model forward, and the plant's stick-slip at joint-velocity reversals (the paper's
  Example 1 observes the same) is what remains (frictionless plant: 0.02 mm); ξ3 of a path
  (Δσ = 0 there) obeys the same bound.
* Table II (no sensor, joint friction scaled to 10 %: a back-drivable arm), 30 N push, no
  moment. Hard: integral action leaves |ξ| <= 0.1 mm averaged in the window and the transient
  peak below 3 mm (≈ (Λ̂⁻¹)_ξξ F / a_ξ,1 = 0.8 kg⁻¹ · 30 N / 10800 s⁻² = 2.2 mm). Soft: the push
  is a disturbance on the robot's own inertia against the small-gain loop, so quasi-statically
  a_ξ,1 e_ξ = (Ĵ D⁻¹ J_gᵀ w)_ξ: the measured ξ equals that prediction (from the logged q and
  wrench and the model's D, J_g) within 5 % in the window.
"""

from __future__ import annotations

import numpy as np
import pytest

from vfix.control import DynamicPFC, DynamicSFC, KinematicPFC, KinematicSFC
from vfix.errors import ConfigurationError
from vfix.fixtures import FIXTURE_TABLE, FixtureRow, GuidanceFixture, table_rows
from vfix.fixtures.guidance import SensorlessController
from vfix.fixtures.table import find_row, row_by_name
from vfix.geometry.rotations import matrix_from_euler_zyx
from vfix.robot import Robot
from vfix.sim import ForceTorqueSensor, MujocoPlant, Operator, PlantConfig, ScriptedPush, run
from vfix.sim.operator import smooth_window

# ----------------------------------------------------------------------------- the table data
PAPER_EQUATIONS = {
    # Table I: (static/dynamic, level, manifold) -> (dynamic law, kinematic law)
    ("static", "hard", "path"): (("(39)", "(41)", "(42a)"), ("(43)", "(45)", "(42a)")),
    ("static", "hard", "surface"): (("(17)", "(19)", "(23a)"), ("(29)", "(31)", "(23a)")),
    ("static", "soft", "path"): (("(39)", "(41)", "(42)"), ("(43)", "(45)", "(42)")),
    ("static", "soft", "surface"): (("(17)", "(19)", "(23)"), ("(29)", "(31)", "(23)")),
    ("dynamic", "hard", "path"): (
        ("(39)", "(41)", "(42a)", "(34)"),
        ("(43)", "(45)", "(42a)", "(34)"),
    ),
    ("dynamic", "hard", "surface"): (
        ("(17)", "(19)", "(23a)", "(35)"),
        ("(29)", "(31)", "(23a)", "(35)"),
    ),
    ("dynamic", "soft", "path"): (
        ("(39)", "(41)", "(42)", "(34)"),
        ("(43)", "(45)", "(42)", "(34)"),
    ),
    ("dynamic", "soft", "surface"): (
        ("(17)", "(19)", "(23)", "(35)"),
        ("(29)", "(31)", "(23)", "(35)"),
    ),
}
PAPER_TABLE2 = {
    ("static", "hard", "path"): ("(39)", "(41)"),
    ("static", "hard", "surface"): ("(17)", "(19)"),
    ("static", "soft", "path"): ("(39)", "(41)"),
    ("static", "soft", "surface"): ("(17)", "(19)"),
    ("dynamic", "hard", "path"): ("(39)", "(41)", "(34)"),
    ("dynamic", "hard", "surface"): ("(17)", "(19)", "(35)"),
    ("dynamic", "soft", "path"): ("(39)", "(41)", "(34)"),
    ("dynamic", "soft", "surface"): ("(17)", "(19)", "(35)"),
}


def test_table_has_16_rows_with_sensor_and_8_without_and_unique_names():
    assert len(FIXTURE_TABLE) == 24
    assert len(table_rows("I")) == 16 and len(table_rows("II")) == 8
    assert all(r.law == "dynamic" for r in table_rows("II"))
    names = [r.scenario for r in FIXTURE_TABLE]
    assert len(set(names)) == 24
    assert "table1-static-hard-path-dynamic" in names
    for r in FIXTURE_TABLE:
        static = "dynamic" if r.dynamic_manifold else "static"
        t = "1" if r.table == "I" else "2"
        assert r.scenario == f"table{t}-{static}-{r.level}-{r.manifold}-{r.law}"
        assert row_by_name(r.scenario) is r


def test_row_equations_are_those_printed_in_tables_1_and_2():
    for r in FIXTURE_TABLE:
        key = ("dynamic" if r.dynamic_manifold else "static", r.level, r.manifold)
        if r.table == "I":
            want = PAPER_EQUATIONS[key][0 if r.law == "dynamic" else 1]
        else:
            want = PAPER_TABLE2[key]
        assert r.equations == want, r.scenario


def test_find_row_rejects_a_kinematic_row_in_table_2():
    with pytest.raises(ConfigurationError, match="Table II"):
        find_row(table="II", dynamic_manifold=False, level="hard", manifold="path", law="kinematic")
    with pytest.raises(ConfigurationError, match="unknown fixture row"):
        row_by_name("table3-static-hard-path-dynamic")
    with pytest.raises(ConfigurationError, match="table"):
        table_rows("III")


_LAWS = {
    ("path", "dynamic"): DynamicPFC,
    ("path", "kinematic"): KinematicPFC,
    ("surface", "dynamic"): DynamicSFC,
    ("surface", "kinematic"): KinematicSFC,
}


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


@pytest.mark.parametrize("row", FIXTURE_TABLE, ids=str)
def test_row_fixture_round_trips_to_its_row_and_builds_the_tables_law(row: FixtureRow, robot):
    spec = row.scenario_spec()
    assert spec.name == row.scenario and spec.row is row
    fx = spec.fixture
    assert isinstance(fx, GuidanceFixture)
    assert fx.row is row
    assert set(row.equations) <= set(fx.equations)
    ctrl = fx.controller(robot, dt=1e-3, supervisor=False)  # the bare law
    law = ctrl.inner if isinstance(ctrl, SensorlessController) else ctrl
    assert isinstance(law, _LAWS[(row.manifold, row.law)])
    assert isinstance(ctrl, SensorlessController) == (row.table == "II")
    assert ctrl.command_mode == spec.command_mode
    assert law.transversal == ("hard" if row.table == "II" else row.level)


def test_row_fixture_rejects_a_manifold_of_the_other_kind_and_contradicting_overrides():
    circle_row = row_by_name("table1-static-soft-path-dynamic")
    surface = row_by_name("table1-static-soft-surface-dynamic").scenario_spec().manifold
    with pytest.raises(ConfigurationError, match="path"):
        circle_row.fixture(surface)
    circle = circle_row.scenario_spec().manifold
    with pytest.raises(ConfigurationError, match="level"):
        circle_row.fixture(circle, level="hard")
    with pytest.raises(ConfigurationError, match="static"):
        circle_row.fixture(circle, deviation=[0.01, 0.0])


# ----------------------------------------------------------------------------- closed loop
class _Moment(Operator):
    """The moment of a PushSpec (world axes), with the push's smooth window."""

    def __init__(self, push) -> None:
        self.push = push
        self.torque = np.asarray(push.torque, dtype=float)

    def wrench(self, t, p, R, v, omega):
        w = np.zeros(6)
        p_ = self.push
        w[3:] = smooth_window(t, p_.start, p_.duration, p_.ramp) * self.torque
        return w


_ROBOTS: dict[float, Robot] = {}


def _robot(scale: float) -> Robot:
    if scale not in _ROBOTS:
        base = Robot.builtin()
        _ROBOTS[scale] = (
            base if scale == 1.0 else Robot.builtin(friction=base.friction.scaled(scale))
        )
    return _ROBOTS[scale]


def _run(spec):
    robot = _robot(spec.friction_scale)
    p0, e0 = spec.start_pose()
    q0 = robot.inverse_kinematics(p0, e0)
    ctrl = spec.fixture.controller(robot, dt=1e-3)
    sensor = ForceTorqueSensor(
        noise_std_force=spec.noise_std_force, noise_std_torque=spec.noise_std_torque, seed=spec.seed
    )
    plant = MujocoPlant.from_robot(
        robot, PlantConfig(command_mode=spec.command_mode), sensor=sensor
    )
    plant.reset(q0)
    op = None
    if spec.push is not None:
        ps = spec.push
        op = ScriptedPush(
            ps.start,
            ps.duration,
            ps.direction,
            ps.magnitude,
            frame="manifold",
            manifold=spec.manifold,
            ramp=ps.ramp,
        )
        if any(ps.torque):
            op = op + _Moment(ps)
    log = run(plant, ctrl, op, spec.duration, robot=robot)
    return robot, log


def _plant_coordinates(manifold, P):
    """ξ (N, 3 − k) and frames of the plant's TCP positions (closest points, warm-started)."""
    xi, frames, theta = [], [], None
    for p in P:
        pr = manifold.closest_point(p, theta)
        theta = pr.theta
        if manifold.k == 1:
            xi.append(pr.xi)
            frames.append(pr.frame[:, 1:3])
        else:
            xi.append([pr.distance])
            frames.append(np.asarray(pr.normal).reshape(3, 1))
    return np.array(xi), np.array(frames)


def _rotation_angle(R_log, euler):
    Rd = matrix_from_euler_zyx(np.asarray(euler, dtype=float))
    c = (np.einsum("ij,nij->n", Rd, R_log) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def _rotation_axis(R, euler):
    """Unit rotation axis (world) of R R_dᵀ."""
    Rd = matrix_from_euler_zyx(np.asarray(euler, dtype=float))
    M = R @ Rd.T
    w = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    return w / np.linalg.norm(w)


def _impedance_response(t, push, m, d, k):
    """φ(t) of m φ̈ + d φ̇ + k φ = |torque| w(t), fine explicit integration (exact enough)."""
    tq = float(np.linalg.norm(push.torque))
    sub = 10
    h = (t[1] - t[0]) / sub
    x = v = 0.0
    out = np.empty_like(t)
    for i, ti in enumerate(t):
        out[i] = x
        for j in range(sub):
            u = tq * smooth_window(ti + j * h, push.start, push.duration, push.ramp)
            a = (u - d * v - k * x) / m
            x += h * v + 0.5 * h * h * a
            v += h * a
    return out


def _window(spec, t):
    return (t >= spec.settle[0]) & (t < spec.settle[1])


def _rows(expect: str) -> list[FixtureRow]:
    return [r for r in FIXTURE_TABLE if r.scenario_spec().expect == expect]


@pytest.mark.parametrize("row", _rows("hard"), ids=str)
def test_hard_rows_keep_xi_below_0p5mm_and_orientation_5x_stiffer_than_soft_under_push(row):
    spec = row.scenario_spec()
    _, log = _run(spec)
    xi, _ = _plant_coordinates(spec.manifold, log.p_tcp)
    assert np.linalg.norm(log.wrench_true[:, :3], axis=1).max() == pytest.approx(50.0, rel=1e-3)
    assert np.abs(xi).max() <= 0.5e-3
    soft_angle = np.linalg.norm(spec.push.torque) / spec.fixture.impedance.rotational.k
    assert _rotation_angle(log.R_tcp, spec.orientation).max() <= 0.2 * soft_angle


@pytest.mark.parametrize("row", _rows("soft"), ids=str)
def test_soft_rows_settle_at_xi_equal_F_over_k_within_2_percent(row):
    spec = row.scenario_spec()
    _, log = _run(spec)
    xi, _ = _plant_coordinates(spec.manifold, log.p_tcp)
    w = _window(spec, log.t)
    imp = spec.fixture.impedance
    expected = spec.push.magnitude / imp.normal.k  # −50 N / 5 kN/m = −10 mm along e_⊥
    assert xi[w, 0].mean() == pytest.approx(expected, rel=0.02)
    if row.manifold == "path":  # no force along e_⋔: ξ3 stays near 0
        assert abs(xi[w, 1].mean()) < 0.02 * abs(expected)
    # compliant orientation: the tool yields about the moment's axis as the rotational
    # impedance (25) of Table IV prescribes (rotation-vector component along the axis)
    rot = imp.rotational
    phi = _rotation_angle(log.R_tcp, spec.orientation)
    phi_ref = _impedance_response(log.t, spec.push, rot.m, rot.d, rot.k)
    torque_dir = np.asarray(spec.push.torque) / np.linalg.norm(spec.push.torque)
    along = phi[w] * np.array(
        [_rotation_axis(R, spec.orientation) @ torque_dir for R in log.R_tcp[w]]
    )
    ratio = along.mean() / phi_ref[w].mean()
    if row.law == "kinematic":
        assert ratio == pytest.approx(1.0, abs=0.05)
    else:  # the wrist's stiction holds part of the rotation back (module docstring)
        assert 0.3 <= ratio <= 1.05


@pytest.mark.parametrize("row", _rows("tracking"), ids=str)
def test_dynamic_rows_track_the_deviation_with_bounded_rms_error(row):
    spec = row.scenario_spec()
    _, log = _run(spec)
    xi, _ = _plant_coordinates(spec.manifold, log.p_tcp)
    dev = spec.fixture._deviation
    ref = np.array([dev(t).value for t in log.t])
    w = _window(spec, log.t)
    rms = np.sqrt(np.mean((xi[w] - ref[w]) ** 2, axis=0))
    bound = 0.5e-3 if row.law == "kinematic" else 1.5e-3
    assert np.all(rms <= bound), rms
    # the reference does move: at least the amplitude of the built-in Δσ is reached
    amp = 0.02 if row.manifold == "path" else 0.01
    assert xi[w, 0].max() > 0.9 * amp and xi[w, 0].min() < -0.9 * amp


@pytest.mark.parametrize("row", _rows("sensorless_hard"), ids=str)
def test_sensorless_hard_rows_return_to_the_manifold_under_30N_push(row):
    spec = row.scenario_spec()
    _, log = _run(spec)
    xi, _ = _plant_coordinates(spec.manifold, log.p_tcp)
    w = _window(spec, log.t)
    assert np.linalg.norm(log.wrench_true[w, :3], axis=1).max() == pytest.approx(30.0, rel=1e-3)
    assert np.all(np.abs(xi[w].mean(axis=0)) <= 0.1e-3)
    assert np.abs(xi).max() <= 3e-3


@pytest.mark.parametrize("row", _rows("sensorless_soft"), ids=str)
def test_sensorless_soft_rows_deflect_by_the_push_over_the_robots_inertia_and_gain(row):
    spec = row.scenario_spec()
    robot, log = _run(spec)
    xi, frames = _plant_coordinates(spec.manifold, log.p_tcp)
    w = np.flatnonzero(_window(spec, log.t))[::20]
    a1 = spec.fixture.default_gains().a_xi[1]
    pred = []
    for i in w:
        q = log.q[i]
        J = robot.jacobian(q)
        acc = J @ np.linalg.solve(robot.mass_matrix(q), J.T @ log.wrench_true[i])
        pred.append(frames[i].T @ acc[:3] / a1)
    pred = np.array(pred)
    meas = xi[w]
    assert np.abs(meas[:, 0].mean()) > 5e-3  # a soft fixture: a visible deflection
    scale = np.abs(pred).max()
    assert np.abs(meas.mean(axis=0) - pred.mean(axis=0)).max() <= 0.05 * scale
