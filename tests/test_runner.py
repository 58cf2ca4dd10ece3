"""Properties of the closed-loop runner, the SimLog file format and the run metrics."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vfix.control.contract import ControllerBase
from vfix.errors import ConfigurationError, SimulationError
from vfix.geometry import Circle, Plane
from vfix.report.metrics import (
    compute_metrics,
    penetration,
    tangential_tracking_error,
    transversal_deviation,
    write_metrics_json,
)
from vfix.robot import Robot
from vfix.sim.log import CORE_KEYS, SimLog, load_log
from vfix.sim.operator import ConstantWrench, HandOperator
from vfix.sim.plant import MujocoPlant, PlantConfig
from vfix.sim.runner import run
from vfix.sim.sensors import ForceTorqueSensor

Q0 = np.array([0.0, 0.5, 0.5, 0.0, 1.2, 0.0])


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


class JointPD:
    """Joint PD around the start posture with gravity compensation (a cheap test controller)."""

    command_mode = "torque"
    mode_names = ("hold", "odd")

    def __init__(self, robot: Robot, kp: float = 3000.0, kd: float = 150.0, nan_at: int = -1):
        self.robot, self.kp, self.kd, self.nan_at = robot, kp, kd, nan_at

    def reset(self, q, dq, t=0.0):
        self.q_d = np.array(q, copy=True)
        self.k = 0
        self.resets = getattr(self, "resets", 0) + 1

    def step(self, q, dq, wrench, t):
        self._e = self.q_d - q
        self._w = np.array(wrench, copy=True)
        tau = self.robot.gravity(q) + self.kp * self._e - self.kd * dq
        if self.k == self.nan_at:
            tau[2] = np.nan
        self.k += 1
        return tau

    def telemetry(self):
        return {"mode": self.k % 2, "err": self._e, "count": self.k, "flag": self.k > 3}


class VelocityZero:
    command_mode = "velocity"

    def reset(self, q, dq, t=0.0):
        pass

    def step(self, q, dq, wrench, t):
        return np.zeros(6)

    def telemetry(self):
        return {}


def make_plant(robot, **kw) -> MujocoPlant:
    plant = MujocoPlant.from_robot(robot, PlantConfig(**kw))
    plant.reset(Q0)
    return plant


# ----------------------------------------------------------------------------- runner


def test_runner_records_duration_over_dt_samples_at_k_dt(robot):
    plant = make_plant(robot)
    log = run(plant, JointPD(robot), None, 0.25, robot=robot)
    assert len(log) == 250
    assert np.allclose(log.t, np.arange(250) * 1e-3, rtol=0, atol=1e-15)
    for key, shape in CORE_KEYS.items():
        assert getattr(log, key).shape == (250, *shape)
    assert log.meta["dt"] == 1e-3 and log.meta["samples"] == 250


def test_runner_log_holds_plant_truth_consistent_with_robot_fk(robot):
    plant = make_plant(robot)
    op = ConstantWrench(np.array([0.0, 0.0, -30.0, 0.0, 0.0, 0.0]), start=0.05)
    log = run(plant, JointPD(robot), op, 0.2, robot=robot)
    for k in (0, 77, 199):
        p, R = robot.fk(log.q[k])
        assert np.max(np.abs(log.p_tcp[k] - p)) < 1e-9
        assert np.max(np.abs(log.R_tcp[k] - R)) < 1e-9
        twist = robot.jacobian(log.q[k]) @ log.dq[k]
        assert np.max(np.abs(log.v_tcp[k] - twist[:3])) < 1e-9
    assert np.max(np.abs(log.p_tcp[-1] - log.p_tcp[0])) > 1e-5  # the push moved it


def test_ideal_sensor_gives_the_controller_last_periods_operator_wrench(robot):
    """Ordering: measure → control → operator → step, so wrench_meas[k+1] = wrench_true[k]."""
    plant = make_plant(robot)
    hand = HandOperator(400.0, 20.0, np.array([0.95, 0.05, 0.8]))
    log = run(plant, JointPD(robot), hand, 0.1, robot=robot)
    assert np.max(np.abs(log.wrench_meas[1:] - log.wrench_true[:-1])) < 1e-9
    assert np.max(np.abs(log.wrench_true[:, :3])) > 1.0


def test_runner_stacks_telemetry_and_extracts_mode(robot):
    plant = make_plant(robot)
    ctrl = JointPD(robot)
    log = run(plant, ctrl, None, 0.01, robot=robot)
    assert log.mode.dtype.kind == "i"
    assert np.array_equal(log.mode, (np.arange(10) + 1) % 2)
    assert log.mode_names == ["hold", "odd"]
    assert log.telemetry["err"].shape == (10, 6)
    assert np.array_equal(log.telemetry["count"], np.arange(1, 11))
    assert log.telemetry["flag"].dtype == np.bool_
    assert "mode" not in log.telemetry
    assert ctrl.resets == 1


class FlatJointPD(JointPD, ControllerBase):
    """JointPD declaring the controller contract with its own flat telemetry and sensor-frame
    step (the runner's fast paths; a duck-typed class's own fast methods are not looked for)."""

    def telemetry_spec(self):
        return (("mode", (), "i"), ("err", (6,), "f"), ("count", (), "i"), ("flag", (), "b"))

    def telemetry_into(self, out):
        tel = self.telemetry()
        out[0] = tel["mode"]
        out[1:7] = tel["err"]
        out[7] = tel["count"]
        out[8] = tel["flag"]

    def step_sensor(self, q, dq, wrench_sensor, t):
        self.last_wrench = self.robot.wrench_sensor_to_world_tcp(q, wrench_sensor)
        self.sensor_calls = getattr(self, "sensor_calls", 0) + 1
        return self.step(q, dq, self.last_wrench, t)


def test_flat_telemetry_and_sensor_step_give_the_same_log_as_the_dict_path(robot):
    sensor = ForceTorqueSensor(noise_std_force=0.5, noise_std_torque=0.01, seed=4)
    hand = HandOperator(400.0, 20.0, np.array([0.95, 0.05, 0.8]), force_noise_std=1.0, seed=2)
    logs = []
    for cls in (JointPD, FlatJointPD):
        plant = MujocoPlant.from_robot(robot, PlantConfig(), sensor=sensor)
        plant.reset(Q0)
        ctrl = cls(robot)
        logs.append(run(plant, ctrl, hand, 0.05, robot=robot))
    assert ctrl.sensor_calls == 50  # the runner used step_sensor
    a, b = logs
    for key in CORE_KEYS:
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    assert a.telemetry.keys() == b.telemetry.keys()
    for key in a.telemetry:
        assert a.telemetry[key].dtype == b.telemetry[key].dtype, key
        np.testing.assert_array_equal(a.telemetry[key], b.telemetry[key], err_msg=key)
    assert np.max(np.abs(a.wrench_meas)) > 1.0


class Forwarding:
    """A wrapper forwarding unknown attributes to its inner law (like a sensorless fixture)."""

    def __init__(self, inner):
        self.inner = inner
        self.steps = 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def step(self, q, dq, wrench, t):
        self.steps += 1
        return self.inner.step(q, dq, wrench, t)

    def telemetry(self):
        return {**self.inner.telemetry(), "wrapped": 1.0}


def test_runner_uses_a_wrappers_own_step_and_telemetry_not_its_inner_fast_paths(robot):
    ctrl = Forwarding(FlatJointPD(robot))
    log = run(make_plant(robot), ctrl, None, 0.02, robot=robot)
    assert ctrl.steps == 20 and getattr(ctrl.inner, "sensor_calls", 0) == 0
    assert np.all(log.telemetry["wrapped"] == 1.0)


def test_runner_telemetry_off_records_no_telemetry(robot):
    log = run(make_plant(robot), JointPD(robot), None, 0.01, robot=robot, telemetry=False)
    assert log.telemetry == {} and np.all(log.mode == 0)


def test_runner_progress_is_monotone_and_ends_at_one(robot):
    seen = []
    run(make_plant(robot), JointPD(robot), None, 0.255, robot=robot, progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == 1.0 and 50 <= len(seen) <= 130


def test_nan_command_raises_simulation_error_and_preserves_the_log_so_far(robot):
    plant = make_plant(robot)
    with pytest.raises(SimulationError, match="non-finite command") as info:
        run(plant, JointPD(robot, nan_at=37), None, 0.1, robot=robot)
    partial = info.value.log
    assert isinstance(partial, SimLog)
    assert len(partial) == 37
    assert np.all(np.isfinite(partial.command))
    assert partial.telemetry["err"].shape == (37, 6)


class Huge(JointPD):
    """Finite but absurd torques after a few samples: the plant state diverges."""

    def step(self, q, dq, wrench, t):
        tau = super().step(q, dq, wrench, t)
        return tau if self.k <= 5 else np.full(6, 1e200)


def test_diverging_plant_raises_simulation_error_with_the_log_before_it(robot):
    plant = make_plant(robot, torque_limits=1e300, velocity_limit_action="ignore")
    with pytest.raises(SimulationError, match=r"bad acceleration|diverged") as info:
        run(plant, Huge(robot), None, 0.1, robot=robot)
    partial = info.value.log
    assert len(partial) == 5
    assert np.all(np.isfinite(partial.q)) and np.all(np.abs(partial.command) < 1e6)


def test_command_mode_mismatch_raises_configuration_error(robot):
    plant = make_plant(robot)  # torque
    with pytest.raises(ConfigurationError, match="does not match the plant's command mode"):
        run(plant, VelocityZero(), None, 0.01, robot=robot)


def test_runner_rejects_duration_below_one_period(robot):
    with pytest.raises(ConfigurationError, match="at least one period"):
        run(make_plant(robot), JointPD(robot), None, 1e-4, robot=robot)


def test_velocity_mode_run_holds_still_with_zero_reference(robot):
    plant = make_plant(robot, command_mode="velocity")
    log = run(plant, VelocityZero(), None, 0.2, robot=robot)
    assert np.max(np.abs(log.q - Q0)) < 1e-4


def test_measured_wrench_carries_the_sensor_bias_in_world_axes(robot):
    bias = np.array([2.0, -1.0, 3.0, 0.1, 0.0, -0.2])
    plant = MujocoPlant.from_robot(robot, sensor=ForceTorqueSensor(bias=bias))
    plant.reset(Q0)
    log = run(plant, JointPD(robot), None, 0.01, robot=robot)
    assert np.allclose(log.wrench_sensor, bias, atol=1e-12)
    expected = robot.wrench_sensor_to_world_tcp(log.q[5], bias)
    assert np.allclose(log.wrench_meas[5], expected, atol=1e-9)


# ----------------------------------------------------------------------------- log file


def test_log_round_trips_through_save_and_load(robot, tmp_path):
    plant = make_plant(robot)
    hand = HandOperator(300.0, 10.0, np.array([0.9, 0.0, 0.8]))
    log = run(plant, JointPD(robot), hand, 0.05, robot=robot)
    path = log.save(tmp_path / "run1")
    assert path.name == "log.npz"
    back = load_log(tmp_path / "run1")
    for key in CORE_KEYS:
        a, b = getattr(log, key), getattr(back, key)
        assert a.dtype == b.dtype and np.array_equal(a, b), key
    assert back.mode_names == log.mode_names
    assert set(back.telemetry) == set(log.telemetry)
    for key in log.telemetry:
        assert np.array_equal(back.telemetry[key], log.telemetry[key])
    assert back.meta["dt"] == log.meta["dt"]
    with np.load(path) as raw:
        assert "tm_err" in raw.files and "meta_json" in raw.files
        assert raw["mode_names"].dtype.kind == "U"
    assert back.get("tm_err") is back.telemetry["err"]


def test_log_save_compressed_to_explicit_file_name(robot, tmp_path):
    log = run(make_plant(robot), JointPD(robot), None, 0.01, robot=robot)
    path = log.save(tmp_path / "sub" / "x.npz", compress=True)
    assert path == tmp_path / "sub" / "x.npz"
    assert np.array_equal(SimLog.load(path).q, log.q)


def test_log_rejects_inconsistent_shapes():
    n = 4
    arrays = {k: np.zeros((n, *s)) for k, s in CORE_KEYS.items()}
    arrays["q"] = np.zeros((n + 1, 6))
    with pytest.raises(ConfigurationError, match="'q' must have shape"):
        SimLog(**arrays)


def test_truncated_log_keeps_the_first_samples(robot):
    log = run(make_plant(robot), JointPD(robot), None, 0.02, robot=robot)
    short = log.truncated(7)
    assert len(short) == 7 and np.array_equal(short.q, log.q[:7])
    assert short.telemetry["err"].shape == (7, 6)


# ----------------------------------------------------------------------------- metrics


def synthetic_log(p: np.ndarray, **extra) -> SimLog:
    n = p.shape[0]
    arrays = {k: np.zeros((n, *s)) for k, s in CORE_KEYS.items()}
    arrays["t"] = np.arange(n) * 1e-3
    arrays["p_tcp"] = p
    arrays["mode"] = np.zeros(n, dtype=np.int64)
    arrays.update(extra)
    tel = arrays.pop("telemetry", {})
    return SimLog(**arrays, telemetry=tel, meta={"dt": 1e-3})


def test_transversal_deviation_of_points_at_known_offsets_from_a_circle():
    c, r = np.array([0.83, 0.0, 0.9]), 0.15
    phi = np.linspace(0.0, 2.0 * math.pi, 400, endpoint=False)
    offset = 0.002 * np.sin(3 * phi)  # radial deviation [m]
    lift = 0.001 * np.cos(phi)  # out of plane [m]
    p = np.column_stack(
        [c[0] + (r + offset) * np.cos(phi), c[1] + (r + offset) * np.sin(phi), c[2] + lift]
    )
    out = transversal_deviation(synthetic_log(p), Circle(c, r))
    dist = np.sqrt(offset**2 + lift**2)
    assert out["deviation_max"] == pytest.approx(dist.max(), abs=1e-9)
    assert out["deviation_rms"] == pytest.approx(np.sqrt(np.mean(dist**2)), abs=1e-9)
    assert out["infeasible_samples"] == 0


def test_transversal_deviation_of_a_plane_reports_signed_extremes():
    plane = Plane([0.9, 0.0, 0.8], [0.0, 0.0, 1.0])
    z = np.array([0.801, 0.797, 0.8, 0.8005])
    p = np.column_stack([np.full(4, 0.9), np.zeros(4), z])
    out = transversal_deviation(synthetic_log(p), plane)
    assert out["deviation_max"] == pytest.approx(0.003, abs=1e-12)
    assert out["xi_min"] == pytest.approx(-0.003, abs=1e-12)
    assert out["xi_max"] == pytest.approx(0.001, abs=1e-12)


def test_penetration_is_the_deepest_negative_signed_distance():
    z = np.array([0.75, 0.71, 0.6998, 0.6995, 0.702])
    p = np.column_stack([np.zeros(5), np.zeros(5), z])
    out = penetration(synthetic_log(p), lambda x: x[2] - 0.7)  # floor z_min = 0.7
    assert out["penetration_max"] == pytest.approx(0.0005, abs=1e-12)
    assert out["time_in_forbidden"] == pytest.approx(2e-3)


def test_tangential_tracking_error_from_telemetry_skips_nan_rows():
    eta = np.array([[0.0, 0.0], [0.1, 0.0], [np.nan, np.nan], [0.3, 0.4]])
    ref = np.array([[0.0, 0.0], [0.1, 0.003], [0.0, 0.0], [0.3, 0.396]])
    log = synthetic_log(np.zeros((4, 3)), telemetry={"eta": eta, "eta_ref": ref})
    out = tangential_tracking_error(log)
    assert out["eta_error_max"] == pytest.approx(0.004, abs=1e-12)
    assert out["eta_error_samples"] == 3
    assert tangential_tracking_error(synthetic_log(np.zeros((4, 3)))) is None


def test_compute_metrics_peaks_and_json_file(tmp_path):
    n = 5
    wt = np.zeros((n, 6))
    wt[2, :3] = [3.0, 4.0, 0.0]
    cmd = np.zeros((n, 6))
    cmd[3, 1] = -7.5
    log = synthetic_log(np.zeros((n, 3)), wrench_true=wt, command=cmd)
    m = compute_metrics(log, Plane([0, 0, 0], [0, 0, 1]), signed_distance=lambda x: 1.0)
    assert m["peak_operator_force"] == 5.0 and m["peak_command"] == 7.5
    assert m["penetration_max"] == 0.0 and m["samples"] == 5
    path = write_metrics_json(tmp_path / "m" / "metrics.json", {**m, "nan": math.nan})
    back = json.loads(path.read_text())
    assert back["peak_operator_force"] == 5.0 and back["nan"] is None
