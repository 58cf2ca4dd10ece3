"""The compiled plant period (vfix.sim._mjc) is the Python-driven period, bit for bit.

``MujocoPlant.step`` runs one period in a numba kernel that calls MuJoCo's C API itself; with
``plant.compiled = False`` the same period is driven from Python through the bindings. Both must
give identical states, torques and TCP truth, in every mode and with every plant effect that
changes the period's arithmetic (friction, payload, torque saturation of the servo, feedforward,
substep count).
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from vfix.errors import ConfigurationError, SimulationError
from vfix.robot import Robot
from vfix.sim import _mjc
from vfix.sim.plant import MujocoPlant, PlantConfig

Q0 = np.array([0.1, 0.5, 0.6, 0.2, 1.0, -0.3])


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


def drive(plant: MujocoPlant, robot: Robot, n: int, seed: int) -> dict[str, np.ndarray]:
    """n periods of a seeded command/wrench sequence; returns the per-period records."""
    rng = np.random.default_rng(seed)
    plant.reset(Q0)
    keys = ("q", "dq", "tau", "truth", "integ", "sat", "sensor")
    rec: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    for k in range(n):
        t = k * plant.dt
        if plant.command_mode == "torque":
            cmd = robot.gravity(plant.q) + 3.0 * np.sin(7.0 * t + np.arange(6)) - 2.0 * plant.dq
        else:
            cmd = 0.4 * np.sin(3.0 * t + np.arange(6))
        w = np.concatenate([rng.normal(0.0, 20.0, 3), rng.normal(0.0, 1.0, 3)])
        plant.step(cmd, w)
        rec["q"].append(plant.q)
        rec["dq"].append(plant.dq)
        rec["tau"].append(plant.joint_torque())
        rec["truth"].append(plant.truth_vector().copy())
        rec["integ"].append(plant._integ.copy())
        rec["sat"].append(plant._saturated.copy())
        # the ideal sensor reads the transmitted wrench the period computed for the new pose
        reading = plant.measure().wrench_sensor
        np.testing.assert_allclose(reading, plant.true_sensor_wrench(), rtol=0, atol=1e-12)
        rec["sensor"].append(reading)
    return {k: np.array(v) for k, v in rec.items()}


CASES = {
    "velocity, friction": PlantConfig(command_mode="velocity"),
    "velocity, 1 substep": PlantConfig(command_mode="velocity", substeps=1),
    "velocity, 3 substeps, feedforward": PlantConfig(
        command_mode="velocity", substeps=3, servo_feedforward=True
    ),
    # small torque limits: the servo saturates (held torque, anti-windup branch)
    "velocity, saturating": PlantConfig(command_mode="velocity", torque_limits=8.0),
    "velocity, payload, no friction": PlantConfig(
        command_mode="velocity", payload_mass=2.0, friction=False, armature=0.5
    ),
    "torque, friction": PlantConfig(command_mode="torque"),
    "torque, saturating, payload": PlantConfig(
        command_mode="torque", torque_limits=15.0, payload_mass=1.5
    ),
}


def test_the_compiled_period_is_available_here() -> None:
    # the pip wheels ship libmujoco next to the bindings; without it the fast path is untested
    assert _mjc.available()
    table = _mjc.function_table()
    assert table is not None and table.shape == (1,) and table.dtype == _mjc.mj_functions_dtype
    # one field per C function, named as it, each the address of that exported symbol
    lib = _mjc._library()
    assert lib is not None
    for name in _mjc.mj_functions_dtype.names:
        address = ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
        assert int(table[0][name]) == address != 0, name
    assert len(set(table[0].tolist())) == len(_mjc.mj_functions_dtype.names)


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_period_equals_python_period_bitwise(robot: Robot, name: str) -> None:
    cfg = CASES[name]
    fast = MujocoPlant.from_robot(robot, cfg)
    slow = MujocoPlant.from_robot(robot, cfg)
    slow.compiled = False
    a = drive(fast, robot, 600, seed=3)
    b = drive(slow, robot, 600, seed=3)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    # the run must exercise what the case is about
    assert np.ptp(a["q"], axis=0).max() > 1e-3
    if name.startswith("torque, saturating"):
        assert np.max(np.abs(a["tau"])) == pytest.approx(float(np.min(fast.tau_max)), rel=1e-12)
    if name.startswith("velocity, saturating"):
        assert a["sat"].any() and not a["sat"].all()  # both servo branches taken


def test_truth_vector_is_the_plants_tcp_pose_and_twist(robot: Robot) -> None:
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode="velocity"))
    plant.reset(Q0)
    for k in range(50):
        plant.step(0.3 * np.cos(k * 0.01 + np.arange(6)), np.zeros(6))
    p, R = plant.tcp_pose()
    v, om = plant.tcp_velocity()
    truth = plant.truth_vector()
    np.testing.assert_array_equal(truth[0:3], p)
    np.testing.assert_array_equal(truth[3:12].reshape(3, 3), R)
    np.testing.assert_array_equal(truth[12:15], v)
    np.testing.assert_array_equal(truth[15:18], om)
    assert np.linalg.norm(v) > 1e-3  # moving: the twist is not trivially zero
    with pytest.raises(ValueError):
        truth[0] = 1.0  # read-only view
    # after reset the truth is that of the new state, not the last period's
    plant.reset(Q0 + 0.1)
    np.testing.assert_array_equal(plant.truth_vector()[0:3], plant.tcp_pose()[0])
    np.testing.assert_array_equal(plant.truth_vector()[12:], np.zeros(6))


@pytest.mark.parametrize("compiled", [True, False])
def test_non_finite_input_raises_and_leaves_the_state(robot: Robot, compiled: bool) -> None:
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode="velocity"))
    plant.compiled = compiled
    plant.reset(Q0)
    plant.step(np.full(6, 0.1), np.zeros(6))
    q, t = plant.q, plant.t
    bad = np.zeros(6)
    bad[2] = math.nan
    with pytest.raises(SimulationError, match=r"non-finite plant input.*nan"):
        plant.step(bad, np.zeros(6))
    with pytest.raises(SimulationError, match=r"wrench_op_world=.*inf"):
        plant.step(np.zeros(6), np.array([0, 0, math.inf, 0, 0, 0]))
    np.testing.assert_array_equal(plant.q, q)
    assert plant.t == t


def test_limit_attributes_are_validated_and_used(robot: Robot) -> None:
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode="velocity"))
    with pytest.raises(ConfigurationError, match=r"tau_max.*-1"):
        plant.tau_max = [1, 1, 1, 1, 1, -1]
    with pytest.raises(ConfigurationError, match="servo_kv"):
        plant.servo_kv = np.zeros(5)
    plant.reset(Q0)
    plant.tau_max = np.full(6, 4.0)  # the compiled period reads the new limits
    for _ in range(20):
        plant.step(np.full(6, 2.0), np.zeros(6))
    assert np.max(np.abs(plant.joint_torque())) == pytest.approx(4.0, rel=1e-12)
    plant.tau_max[:] = 6.0  # in-place edits too
    plant.step(np.full(6, 2.0), np.zeros(6))
    assert np.max(np.abs(plant.joint_torque())) == pytest.approx(6.0, rel=1e-12)
