"""The controller contract (vfix.control.contract): wrapped controllers keep the fast I/O and
give the same results as unwrapped ones, the runner uses only the contract's methods, and every
controller refuses malformed inputs with the value in the message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.control import AdmittanceController
from vfix.control.contract import (
    ControllerAdapter,
    ControllerBase,
    ForwardingController,
    as_controller,
)
from vfix.control.controller import Controller
from vfix.errors import ConfigurationError
from vfix.fixtures import GuidanceFixture, SafetySupervisor
from vfix.fixtures.guidance import SensorlessController
from vfix.geometry import Circle
from vfix.robot import Robot
from vfix.sim import ForceTorqueSensor, HandOperator, MujocoPlant, PlantConfig, run
from vfix.sim.log import CORE_KEYS

SIGMA_R = [0.0, math.pi / 4.0, math.pi - 0.1]
Q0 = np.array([0.0, 0.5, 0.5, 0.0, 1.2, 0.0])
DT = 1e-3


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


@pytest.fixture(scope="module")
def circle() -> Circle:
    return Circle([0.83, 0.0, 0.9], 0.15, orientation=SIGMA_R)


def _start(robot: Robot, circle: Circle) -> np.ndarray:
    return robot.inverse_kinematics(circle.point_at(0.0), SIGMA_R)


def _law(robot: Robot, circle: Circle, law: str = "dynamic", sensor: bool = True) -> object:
    fx = GuidanceFixture(circle, level="soft", law=law, sensor=sensor, orientation="soft")
    return fx.controller(robot, DT, supervisor=False)  # the bare law


def _plant(robot: Robot, q0: np.ndarray, mode: str) -> MujocoPlant:
    sensor = ForceTorqueSensor(noise_std_force=0.3, noise_std_torque=0.01, seed=3)
    plant = MujocoPlant.from_robot(robot, PlantConfig(command_mode=mode), sensor=sensor)
    plant.reset(q0)
    return plant


def _hand(robot: Robot, q0: np.ndarray) -> HandOperator:
    p0 = robot.fk(q0)[0]
    return HandOperator(300.0, 15.0, p0 + np.array([0.0, 0.03, 0.0]), force_noise_std=0.5, seed=1)


def _run(robot: Robot, ctl: object, q0: np.ndarray, duration: float = 0.06):
    return run(_plant(robot, q0, ctl.command_mode), ctl, _hand(robot, q0), duration, robot=robot)


class Counter:
    """Counts calls of instance methods (instance attributes shadow the class's methods)."""

    def __init__(self, obj: object, *names: str) -> None:
        self.calls = dict.fromkeys(names, 0)
        for name in names:
            fn = getattr(obj, name)

            def counted(*args, _fn=fn, _name=name):
                self.calls[_name] += 1
                return _fn(*args)

            setattr(obj, name, counted)


def _assert_same_log(a, b, keys=None) -> None:
    for key in CORE_KEYS:
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    for key in keys if keys is not None else a.telemetry:
        np.testing.assert_array_equal(a.telemetry[key], b.telemetry[key], err_msg=key)


class Duck:
    """A duck-typed controller (no ControllerBase): only reset/step/telemetry/command_mode.

    Its class also defines fast-I/O methods that raise: the runner must never look for them.
    """

    def __init__(self, inner: object) -> None:
        self.inner = inner
        self.command_mode = inner.command_mode
        self.mode_names = inner.mode_names
        self.steps = 0

    def reset(self, q, dq, t=0.0):
        self.inner.reset(q, dq, t)

    def step(self, q, dq, wrench, t):
        self.steps += 1
        return self.inner.step(q, dq, wrench, t)

    def telemetry(self):
        return self.inner.telemetry()

    def step_sensor(self, q, dq, wrench_sensor, t):
        raise AssertionError("the runner looked up a duck-typed class's step_sensor")

    def telemetry_spec(self):
        raise AssertionError("the runner looked up a duck-typed class's telemetry_spec")

    def telemetry_into(self, out):
        raise AssertionError("the runner looked up a duck-typed class's telemetry_into")


# ----------------------------------------------------------------------- the contract itself


def test_controller_is_the_contract_and_every_library_controller_subclasses_it(robot, circle):
    from vfix.baselines.dqrobotics_vfi import DQRoboticsFixture
    from vfix.baselines.proximity_spring import ProximitySpringFixture
    from vfix.baselines.qp_fixture import QPFixture
    from vfix.baselines.reference_direction import ReferenceDirectionFixture
    from vfix.control import ManifoldController, SetpointController
    from vfix.fixtures.forbidden_region import ForbiddenRegionController

    assert Controller is ControllerBase
    assert isinstance(_law(robot, circle), Controller)
    for cls in (
        ManifoldController,
        AdmittanceController,
        SetpointController,
        ForbiddenRegionController,
        QPFixture,
        ReferenceDirectionFixture,
        ProximitySpringFixture,
        DQRoboticsFixture,
    ):
        assert issubclass(cls, ControllerBase), cls
    for cls in (SafetySupervisor, SensorlessController):
        assert issubclass(cls, ForwardingController), cls


def test_as_controller_adapts_a_duck_once_and_returns_a_controller_base_as_is(robot, circle):
    law = _law(robot, circle)
    assert as_controller(law, robot) is law
    duck = Duck(law)
    adapted = as_controller(duck, robot)
    assert isinstance(adapted, ControllerAdapter) and adapted.inner is duck
    assert adapted.command_mode == "torque" and adapted.telemetry_spec() is None
    with pytest.raises(ConfigurationError, match="Controller protocol"):
        as_controller(object(), robot)


# ------------------------------------------------------------- wrapped controllers: fast path


def test_supervised_fixture_runs_the_laws_fast_path_bit_identical_to_the_bare_law(robot, circle):
    q0 = _start(robot, circle)
    bare = _law(robot, circle)
    law = _law(robot, circle)
    calls = Counter(law, "step", "step_sensor", "telemetry", "telemetry_into")
    sup = SafetySupervisor(law, robot)
    log_sup = _run(robot, sup, q0)
    log_bare = _run(robot, bare, q0)
    n = len(log_sup)
    assert calls.calls["step_sensor"] == n and calls.calls["step"] == 0
    assert calls.calls["telemetry_into"] == n  # the flat row, no telemetry() dicts per sample
    assert not sup.latched and np.all(log_sup.telemetry["supervisor"] == 0)
    _assert_same_log(log_sup, log_bare, keys=log_bare.telemetry)
    assert np.max(np.abs(log_bare.wrench_meas[:, :3])) > 1.0


def test_sensorless_fixture_forwards_the_flat_telemetry_and_matches_the_dict_path(robot, circle):
    q0 = _start(robot, circle)
    fast = _law(robot, circle, sensor=False)
    slow = _law(robot, circle, sensor=False)
    assert fast.observer is None
    calls = Counter(fast.inner, "telemetry_into", "telemetry")
    log_fast = _run(robot, fast, q0)
    log_slow = _run(robot, Duck(slow), q0)  # the adapter: runner-side conversion, dicts
    assert calls.calls["telemetry_into"] == len(log_fast)
    assert calls.calls["telemetry"] <= 2  # the spec and the first sample, not one per sample
    _assert_same_log(log_fast, log_slow)


def test_sensorless_fixture_with_an_observer_appends_its_keys_to_the_laws_row(robot, circle):
    q0 = _start(robot, circle)
    fx = GuidanceFixture(circle, level="soft", law="dynamic", sensor=False, observer=20.0)
    fast, slow = (
        fx.controller(robot, DT, supervisor=False),
        fx.controller(robot, DT, supervisor=False),
    )
    assert fast.observer is not None
    log_fast = _run(robot, fast, q0)
    log_slow = _run(robot, Duck(slow), q0)
    assert {"tau_ext_estimate", "wrench_estimate"} <= set(log_fast.telemetry)
    _assert_same_log(log_fast, log_slow)


class ResetCounting(ForwardingController):
    """A user's wrapper that changes only reset: the fast path is inherited."""

    resets = 0

    def reset(self, q, dq, t=0.0):
        self.resets += 1
        self._inner.reset(q, dq, t)


class StepCounting(ForwardingController):
    """A user's wrapper that changes step: the contract routes every sample through it."""

    def __init__(self, inner):
        super().__init__(inner)
        self.steps = 0

    def step(self, q, dq, wrench, t):
        self.steps += 1
        return self._inner.step(q, dq, wrench, t)


def test_a_users_forwarding_wrapper_keeps_the_fast_path_and_its_own_step(robot, circle):
    q0 = _start(robot, circle)
    bare = _law(robot, circle, law="kinematic")
    law = _law(robot, circle, law="kinematic")
    calls = Counter(law, "step", "step_sensor", "telemetry_into")
    wrapped = ResetCounting(SafetySupervisor(law, robot))  # wrappers of wrappers compose
    log_w = _run(robot, wrapped, q0)
    log_b = _run(robot, bare, q0)
    n = len(log_w)
    assert wrapped.resets == 1
    assert calls.calls == {"step": 0, "step_sensor": n, "telemetry_into": n}
    _assert_same_log(log_w, log_b, keys=log_b.telemetry)
    # a wrapper with its own step sees every sample (the default step_sensor calls it)
    law2 = _law(robot, circle, law="kinematic")
    stepping = StepCounting(law2)
    log_s = _run(robot, stepping, q0)
    assert stepping.steps == n
    # (the general sensor conversion then step: as a duck-typed law runs, bit for bit)
    log_d = _run(robot, Duck(_law(robot, circle, law="kinematic")), q0)
    _assert_same_log(log_s, log_d)


def test_the_runner_calls_only_the_contract_never_a_ducks_class_methods(robot, circle):
    q0 = _start(robot, circle)
    duck = Duck(_law(robot, circle))
    log = _run(robot, duck, q0)  # Duck's class-level fast methods would raise
    assert duck.steps == len(log)
    assert log.meta["controller"] == "Duck"
    # a contract instance's own methods are what the runner calls (not its class's)
    law = _law(robot, circle)
    calls = Counter(law, "step_sensor", "telemetry_spec", "telemetry_into")
    _run(robot, law, q0, 0.01)
    assert calls.calls["step_sensor"] == 10 and calls.calls["telemetry_into"] == 10
    assert calls.calls["telemetry_spec"] >= 1


# -------------------------------------------------------------------------- input validation


class Echo(ControllerBase):
    """Records what the contract hands the subclass."""

    command_mode = "velocity"

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.seen: list = []

    def reset(self, q, dq, t=0.0):
        self.seen.append(("reset", q, dq, t))

    def step(self, q, dq, wrench, t):
        self.seen.append(("step", q, dq, wrench, t))
        return np.zeros(6)

    def telemetry(self):
        return {}


def test_the_hot_path_hands_float64_inputs_through_without_copies(robot):
    ctl = Echo(robot)
    q, dq, w = Q0.copy(), np.zeros(6), np.ones(6)
    ctl.reset(q, dq, 0.0)
    ctl.step(q, dq, w, 0.0)  # the reset's own sample (same t) is allowed
    ctl.step(q, dq, w, 1e-3)
    _, q1, dq1, w1, t1 = ctl.seen[-1]
    assert q1 is q and dq1 is dq and w1 is w and t1 == 1e-3
    ctl.step([0.0, 0.5, 0.5, 0, 1, 0], np.zeros(6, dtype=np.int64), w.tolist(), 2)
    _, q2, dq2, w2, t2 = ctl.seen[-1]
    assert q2.dtype == dq2.dtype == w2.dtype == np.float64 and t2.__class__ is float


def _controllers(robot: Robot, circle: Circle) -> dict[str, object]:
    law = _law(robot, circle, law="kinematic")
    return {
        "kinematic PFC": law,
        "dynamic PFC": _law(robot, circle),
        "admittance": AdmittanceController(robot, dt=DT),
        "supervisor": SafetySupervisor(_law(robot, circle, law="kinematic"), robot),
        "sensorless": _law(robot, circle, sensor=False),
        "adapted duck": as_controller(Duck(_law(robot, circle, law="kinematic")), robot),
    }


@pytest.mark.parametrize(
    "bad",
    [
        "complex q",
        "q of 5",
        "dq (6, 1)",
        "wrench of 3",
        "string wrench",
        "string t",
        "NaN t",
        "inf t",
        "bool t",
        "t backwards",
    ],
)
def test_every_controller_refuses_a_malformed_sample_naming_the_value(robot, circle, bad):
    q0 = _start(robot, circle)
    dq0, w0 = np.zeros(6), np.zeros(6)
    cases = {
        "complex q": ((q0 + 1e-3j, dq0, w0, 2e-3), "q", "0.001j"),
        "q of 5": ((q0[:5], dq0, w0, 2e-3), "q", "shape (5,)"),
        "dq (6, 1)": ((q0, dq0.reshape(6, 1), w0, 2e-3), "dq", "shape (6, 1)"),
        "wrench of 3": ((q0, dq0, w0[:3], 2e-3), "wrench", "shape (3,)"),
        "string wrench": ((q0, dq0, ["1", "2", "3", "4", "5", "6"], 2e-3), "wrench", "'1'"),
        "string t": ((q0, dq0, w0, "0.017"), "t", "'0.017'"),
        "NaN t": ((q0, dq0, w0, math.nan), "t", "nan"),
        "inf t": ((q0, dq0, w0, math.inf), "t", "inf"),
        "bool t": ((q0, dq0, w0, True), "t", "True"),
        "t backwards": ((q0, dq0, w0, 0.5e-3), "t", "0.0005"),
    }
    args, name, shown = cases[bad]
    for label, ctl in _controllers(robot, circle).items():
        ctl.reset(q0, dq0, 0.0)
        ctl.step(q0, dq0, w0, 1e-3)
        for method in (ctl.step, ctl.step_sensor):
            with pytest.raises(ConfigurationError) as info:
                method(*args)
            assert info.value.name == name or info.value.name.startswith(name), (label, bad)
            assert shown in str(info.value), (label, bad, str(info.value))


@pytest.mark.parametrize(
    ("q", "t", "shown"),
    [
        (Q0.astype(complex) * (1 + 1j), 0.0, "j"),
        (Q0[:4], 0.0, "shape (4,)"),
        (Q0, "0.017", "'0.017'"),
        (Q0, math.nan, "nan"),
    ],
)
def test_reset_refuses_malformed_state_or_time(robot, circle, q, t, shown):
    for ctl in (
        _law(robot, circle, law="kinematic"),
        SafetySupervisor(Duck(_law(robot, circle)), robot),
    ):
        with pytest.raises(ConfigurationError) as info:
            ctl.reset(q, np.zeros(6), t)
        assert shown in str(info.value)


def test_reset_may_go_back_in_time_and_non_finite_values_reach_the_supervisor(robot, circle):
    q0 = _start(robot, circle)
    sup = SafetySupervisor(_law(robot, circle), robot)
    sup.reset(q0, np.zeros(6), 1.0)
    sup.step(q0, np.zeros(6), np.zeros(6), 1.0)
    sup.reset(q0, np.zeros(6), 0.0)  # a new start earlier is fine
    q_nan = q0.copy()
    q_nan[2] = np.nan
    cmd = sup.step(q_nan, np.zeros(6), np.zeros(6), 1e-3)  # a value fault, not misuse
    assert np.all(np.isfinite(cmd)) and "state_nonfinite" in sup.fault_names


def test_the_released_constructor_keywords_curve_and_surface_still_work(robot: Robot) -> None:
    # DynamicPFC(robot, curve, *, ...) / KinematicSFC(robot, surface, *, ...) shipped with these
    # names; the folded ManifoldController must not break a call that passes them by keyword
    from vfix.control import DynamicPFC, DynamicSFC, KinematicPFC, KinematicSFC
    from vfix.geometry import Circle, Plane

    circle = Circle(center=[0.83, 0, 0.9], radius=0.15, normal=[0, 0, 1])
    plane = Plane([0.83, 0, 0.9], [0, 0, 1])
    for cls, kw, manifold in (
        (DynamicPFC, "curve", circle),
        (KinematicPFC, "curve", circle),
        (DynamicSFC, "surface", plane),
        (KinematicSFC, "surface", plane),
    ):
        by_keyword = cls(robot, **{kw: manifold}, dt=2e-3)
        positional = cls(robot, manifold, dt=2e-3)
        assert by_keyword.manifold is manifold and by_keyword.dt == 2e-3
        assert type(by_keyword.coordinates) is type(positional.coordinates)
        assert by_keyword.k == positional.k == manifold.k
