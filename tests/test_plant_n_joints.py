"""The plant, the log and the run-health limit checks for an arm of n != 6 joints (issue 12 item 4).

A synthetic 7-joint serial arm of capsules (MJCF written here, hinge joints, a TCP site, an F/T
site) drives :class:`vfix.sim.plant.MujocoPlant` directly: the Pinocchio ``Robot`` loader is not
involved.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vfix.errors import ConfigurationError, SimulationError
from vfix.report.health import assess_run
from vfix.sim.log import SimLog, core_shapes, load_log
from vfix.sim.plant import MujocoPlant, PlantConfig
from vfix.sim.runner import run
from vfix.sim.sensors import world_wrench_from_sensor

NJ = 7
# alternating axes: z, y, z, y, z, y, z (a 7-joint anthropomorphic chain)
_AXES = ["0 0 1", "0 1 0", "0 0 1", "0 1 0", "0 0 1", "0 1 0", "0 0 1"]


def _arm_xml(nj: int) -> str:
    body = ""
    close = ""
    for i in range(nj):
        z = 0.1 if i == 0 else 0.2
        body += (
            f'<body name="link{i + 1}" pos="0 0 {z}">'
            f'<joint name="j{i + 1}" type="hinge" axis="{_AXES[i % len(_AXES)]}" '
            f'range="-2.9 2.9" limited="true" damping="0.05"/>'
            f'<geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.03" mass="{1.5 - 0.1 * i}"/>'
        )
        close += "</body>"
    tip = '<site name="ft_sensor" pos="0 0 0.2"/><site name="tcp" pos="0 0 0.25"/>'
    return (
        f'<mujoco model="arm{nj}"><compiler angle="radian"/>'
        f"<worldbody>{body}{tip}{close}</worldbody></mujoco>"
    )


@pytest.fixture(scope="module")
def arm7(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("arm7") / "arm7.xml"
    path.write_text(_arm_xml(NJ))
    return path


Q0 = np.array([0.1, 0.5, -0.2, 0.8, 0.3, -0.6, 0.2])


def _plant(path: Path, mode: str, **kw) -> MujocoPlant:
    cfg = PlantConfig(command_mode=mode, torque_limits=50.0, **kw)
    plant = MujocoPlant(path, cfg)
    plant.reset(Q0)
    return plant


def test_plant_sizes_joint_arrays_from_the_model(arm7):
    plant = _plant(arm7, "torque")
    assert plant.nq == NJ
    assert len(plant.joint_names) == NJ
    assert plant.q.shape == (NJ,) and plant.dq.shape == (NJ,)
    for arr in (plant.tau_max, plant.dq_max, plant.servo_kv, plant.servo_ki):
        assert arr.shape == (NJ,)
    assert np.all(plant.tau_max == 50.0)  # the scalar limit broadcast to the 7 joints
    assert plant.mass_matrix().shape == (NJ, NJ)
    assert plant.truth_vector().shape == (18,)  # task-space sizes stay
    assert plant.true_sensor_wrench().shape == (6,)


def test_gravity_makes_the_arm_fall_under_zero_torque(arm7):
    plant = _plant(arm7, "torque")
    p0, _ = plant.tcp_pose()
    for _ in range(200):
        plant.step(np.zeros(NJ), np.zeros(6))
    p1, _ = plant.tcp_pose()
    assert plant.q.shape == (NJ,) and plant.dq.shape == (NJ,)
    assert p1[2] < p0[2] - 0.01  # the TCP dropped by more than 1 cm in 0.2 s
    assert np.any(np.abs(plant.q - Q0) > 1e-3)
    assert np.allclose(plant.joint_torque(), 0.0)


def test_commanded_joint_velocity_is_tracked(arm7):
    plant = _plant(arm7, "velocity")
    ref = np.array([0.2, -0.1, 0.3, 0.15, -0.25, 0.1, 0.4])
    for _ in range(200):  # past the servo's transient (ms) and the joints' coupling
        plant.step(ref, np.zeros(6))
    q_mid = plant.q
    worst = 0.0
    for _ in range(100):
        plant.step(ref, np.zeros(6))
        worst = max(worst, float(np.max(np.abs(plant.dq - ref))))
    assert plant.dq.shape == (NJ,)
    assert worst < 1e-2  # every joint within 0.01 rad/s of its reference over 0.1 s
    # the integrated motion over those 0.1 s is the reference's
    assert np.allclose(plant.q - q_mid, 0.1 * ref, atol=1e-3)


def test_operator_wrench_moves_the_arm_through_its_7_joints(arm7):
    plant = _plant(arm7, "torque", gravity=(0.0, 0.0, 0.0))
    w = np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    plant.step(np.zeros(NJ), w)
    assert np.linalg.norm(plant.dq) > 0.0
    assert np.array_equal(plant.operator_wrench(), w)


def test_compiled_and_python_periods_agree_bit_for_bit_on_7_joints(arm7):
    a = _plant(arm7, "velocity")
    b = _plant(arm7, "velocity")
    b.compiled = False
    ref = np.linspace(-0.3, 0.3, NJ)
    w = np.array([1.0, -2.0, 0.5, 0.1, 0.0, -0.1])
    for _ in range(20):
        a.step(ref, w)
        b.step(ref, w)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.dq, b.dq)
    assert np.array_equal(a.joint_torque(), b.joint_torque())
    assert np.array_equal(a.truth_vector(), b.truth_vector())


def test_wrong_sizes_are_refused_with_the_joint_count(arm7):
    plant = _plant(arm7, "torque")
    with pytest.raises(SimulationError, match=r"\(7,\)"):
        plant.step(np.zeros(6), np.zeros(6))
    with pytest.raises(ConfigurationError, match="q0"):
        plant.reset(np.zeros(6))
    with pytest.raises(ConfigurationError, match="7"):
        MujocoPlant(arm7, PlantConfig(torque_limits=[10.0] * 6))
    with pytest.raises(ConfigurationError, match="7"):
        plant.tau_max = np.ones(6)


def _log7(n: int) -> SimLog:
    rng = np.random.default_rng(3)
    arrays = {k: rng.normal(size=(n, *s)) for k, s in core_shapes(NJ).items()}
    arrays["mode"] = np.zeros(n, dtype=np.int64)
    arrays["t"] = np.arange(n) * 1e-3
    return SimLog(**arrays, meta={"dt": 1e-3})


def test_simlog_accepts_and_round_trips_7_joint_rows(tmp_path):
    log = _log7(50)
    assert log.q.shape == (50, NJ) and log.tau.shape == (50, NJ)
    assert log.wrench_true.shape == (50, 6)
    path = tmp_path / "log.npz"
    log.save(path)
    back = load_log(path)
    for key in core_shapes(NJ):
        assert np.array_equal(getattr(back, key), getattr(log, key))


def test_simlog_refuses_mixed_joint_counts():
    log = _log7(10)
    arrays = {k: getattr(log, k) for k in core_shapes(NJ)}
    arrays["tau"] = arrays["tau"][:, :6]
    with pytest.raises(ConfigurationError, match="tau"):
        SimLog(**arrays)
    arrays = {k: getattr(log, k) for k in core_shapes(NJ)}
    arrays["wrench_true"] = np.zeros((10, NJ))  # task-space keys keep 6 columns
    with pytest.raises(ConfigurationError, match="wrench_true"):
        SimLog(**arrays)
    arrays = {k: getattr(log, k) for k in core_shapes(NJ)}
    arrays["q"] = np.zeros(10)  # no joint columns at all
    with pytest.raises(ConfigurationError, match="'q'"):
        SimLog(**arrays)


def test_health_limit_checks_handle_7_columns():
    n = 100
    log = _log7(n)
    log.q[:] = 0.0
    log.dq[:] = 0.1
    log.dq[40:45, 6] = 3.0  # the 7th joint beyond its 2 rad/s limit
    log.command[:] = 1.0
    log.tau[:] = 1.0
    dq_max = np.full(NJ, 2.0)
    tau_max = np.full(NJ, 10.0)
    fails = assess_run(log, command_mode="torque", tau_max=tau_max, dq_max=dq_max)
    kinds = {f.check for f in fails}
    assert "velocity_limit" in kinds
    vel = next(f for f in fails if f.check == "velocity_limit")
    assert "dq[6]" in vel.message
    log.dq[:] = 0.1
    log.command[:, 6] = 20.0  # the 7th joint's torque request beyond 10 Nm for the whole run
    fails = assess_run(log, command_mode="torque", tau_max=tau_max, dq_max=dq_max)
    assert "torque_limit" in {f.check for f in fails}
    assert "velocity_limit" not in {f.check for f in fails}


class _StubRobot:
    """The part of a Robot the runner's sensor conversion needs, from the plant's own poses."""

    def __init__(self, plant: MujocoPlant) -> None:
        self.plant = plant
        self.nq = plant.nq

    def wrench_sensor_to_world_tcp(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        p, _ = self.plant.tcp_pose()
        p_s, R_s = self.plant.sensor_pose()
        return world_wrench_from_sensor(w, p, p_s, R_s)


class _ConstantVelocity:
    command_mode = "velocity"

    def __init__(self, ref: np.ndarray) -> None:
        self.ref = ref

    def reset(self, q, dq, t) -> None:
        pass

    def step(self, q, dq, wrench, t) -> np.ndarray:
        return self.ref.copy()

    def telemetry(self) -> dict:
        return {}


def test_runner_logs_7_joint_columns_of_a_closed_loop(arm7, tmp_path):
    plant = _plant(arm7, "velocity")
    ref = np.linspace(0.1, 0.4, NJ)
    log = run(plant, _ConstantVelocity(ref), None, 0.2, robot=_StubRobot(plant))
    n = len(log)
    assert n == 200
    for key in ("q", "dq", "command", "tau"):
        assert getattr(log, key).shape == (n, NJ)
    assert log.wrench_true.shape == (n, 6)
    assert np.array_equal(log.command, np.tile(ref, (n, 1)))
    assert np.array_equal(log.q[0], Q0)  # row k is the state at t_k
    assert np.max(np.abs(log.dq[-1] - ref)) < 1e-2  # the servo tracked the command
    back = load_log(log.save(tmp_path / "run"))
    assert np.array_equal(back.q, log.q) and np.array_equal(back.tau, log.tau)
