"""A stand-in of ``pylibfranka`` (NOT a Franka robot).

``module(arm)`` returns a module-like namespace with the names vfix's Franka adapter uses
(``Robot``, ``Torques``, ``RealtimeConfig``, the exception types) bound to one
:class:`FakeFranka`: a 7-joint arm with unit joint inertia and viscous damping whose gravity
is compensated by "the robot" (as libfranka's is), integrating the commanded torque on a
virtual 1 kHz clock. Faults are switched on with the arm's attributes.
"""

from __future__ import annotations

import types

import numpy as np


class NetworkException(RuntimeError):
    pass


class ControlException(RuntimeError):
    pass


class CommandException(RuntimeError):
    pass


class RealtimeException(RuntimeError):
    pass


class InvalidOperationException(RuntimeError):
    pass


class FrankaException(Exception):
    pass


class Duration:
    def __init__(self, seconds: float) -> None:
        self._s = seconds

    def to_sec(self) -> float:
        return self._s


class Torques:
    def __init__(self, tau_J) -> None:
        tau = [float(x) for x in tau_J]
        if len(tau) != 7:
            raise TypeError("Torques(): incompatible constructor arguments (FixedSize(7))")
        self.tau_J = tau
        self.motion_finished = False


class RealtimeConfig:
    kEnforce = 0
    kIgnore = 1


def gravity_fr3_like(q: np.ndarray) -> np.ndarray:
    """A smooth stand-in gravity vector g(q) (7,) [N m] (not Franka's model)."""
    q = np.asarray(q, dtype=np.float64)
    s, c = np.sin(q), np.cos(q)
    return np.array([0.0, -20.0 * s[1], 1.5 * s[2], 9.0 * s[3], 0.5, 1.2 * c[5], 0.0])


def frame(R: np.ndarray, p) -> list[float]:
    """A column-major 4×4 (16,) like libfranka's O_T_EE."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T.T.reshape(-1).tolist()


class State:
    """The RobotState fields the adapter reads (values are copies, like pylibfranka's)."""

    def __init__(self, arm: FakeFranka) -> None:
        self.q = arm.q.copy()
        self.dq = arm.dq.copy()
        self.tau_J = arm.tau_meas.copy()
        self.O_F_ext_hat_K = arm.wrench_O.copy()
        self.O_T_EE = np.array(arm.O_T_EE)
        self.EE_T_K = np.array(arm.EE_T_K)
        self.time = Duration(arm.time)
        self.robot_mode = arm.mode


class FakeFranka:
    """The shared state behind the stand-in ``Robot``.

    Attributes (set them to inject faults):
        refuse_connect: ``Robot(address)`` raises NetworkException (like libfranka's refusal).
        drop: the next readOnce raises NetworkException.
        late: the next readOnce reports this many periods since the previous one (> 1: missed).
        abort_after_late: with ``late`` >= it, readOnce raises libfranka's
            communication_constraints_violation ControlException.
        reflex: the next readOnce raises a reflex ControlException (mode "Reflex").
        wrench_O: O_F_ext_hat_K (base axes, about K, the robot's force on the environment).
        gravity: the robot's own g(q) (``Model.gravity``).
        realtime_kernel: False → start_torque_control raises RealtimeException under
            ``RealtimeConfig.kEnforce`` (libfranka cannot set real-time scheduling).
    """

    def __init__(self, q0=None) -> None:
        self.q = np.array(q0 if q0 is not None else [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
        self.dq = np.zeros(7)
        self.tau_meas = np.zeros(7)
        self.wrench_O = np.zeros(6)
        self.O_T_EE = frame(np.eye(3), [0.3, 0.0, 0.5])
        self.EE_T_K = frame(np.eye(3), [0.0, 0.0, 0.0])
        self.time = 0.0
        self.mode = "Idle"
        self.gravity = gravity_fr3_like
        self.refuse_connect = False
        self.drop = False
        self.late = 1
        self.abort_after_late = 20
        self.reflex = False
        self.realtime_kernel = True
        self.collision: tuple | None = None
        self.realtime_config = None
        self.torques: list[list[float]] = []
        self.finished = False
        self.recoveries = 0
        self.stops = 0
        self.double_writes = 0
        self.read_since_write = False
        self.controlling = False

    def step(self, tau: np.ndarray, periods: int) -> None:
        dt = 0.001 * periods
        ddq = tau - 2.0 * self.dq  # unit inertia, viscous damping; gravity compensated
        self.dq += ddq * dt
        self.q += self.dq * dt
        self.tau_meas = tau + self.gravity(self.q)


def module(arm: FakeFranka) -> types.SimpleNamespace:
    """A ``pylibfranka`` stand-in bound to ``arm``."""

    class ActiveControl:
        def __init__(self) -> None:
            self._last = np.zeros(7)

        def readOnce(self):
            if arm.drop:
                raise NetworkException("libfranka: UDP receive: Timeout (stand-in)")
            if not arm.controlling:
                raise ControlException("libfranka: no active motion (stand-in)")
            periods = arm.late
            arm.late = 1
            if periods >= arm.abort_after_late:
                arm.controlling = False
                arm.mode = "Reflex"
                raise ControlException(
                    "libfranka: Move command aborted: motion aborted by reflex! "
                    '["communication_constraints_violation"]'
                )
            if arm.reflex:
                arm.reflex = False
                arm.controlling = False
                arm.mode = "Reflex"
                raise ControlException(
                    "libfranka: Move command aborted: motion aborted by reflex! "
                    '["cartesian_reflex"]'
                )
            arm.step(self._last, periods)
            arm.time += 0.001 * periods
            arm.read_since_write = True
            return State(arm), Duration(0.001 * periods)

        def writeOnce(self, command: Torques) -> None:
            if not isinstance(command, Torques):
                raise TypeError("writeOnce(): incompatible function arguments")
            if not arm.read_since_write:
                arm.double_writes += 1
            arm.read_since_write = False
            arm.torques.append(list(command.tau_J))
            self._last = np.array(command.tau_J)
            if command.motion_finished:
                arm.finished = True
                arm.controlling = False
                arm.mode = "Idle"

    class Model:
        def gravity(self, state: State) -> list[float]:
            return arm.gravity(state.q).tolist()

    class Robot:
        def __init__(self, robot_ip_address: str, realtime_config=RealtimeConfig.kEnforce):
            if arm.refuse_connect:
                raise NetworkException(
                    "libfranka: Connection to FCI refused. Please install FCI feature or "
                    "enable FCI mode in Desk."
                )
            arm.realtime_config = realtime_config

        def set_collision_behavior(
            self,
            lower_torque_thresholds,
            upper_torque_thresholds,
            lower_force_thresholds,
            upper_force_thresholds,
        ) -> None:
            v = (
                list(lower_torque_thresholds),
                list(upper_torque_thresholds),
                list(lower_force_thresholds),
                list(upper_force_thresholds),
            )
            if tuple(len(x) for x in v) != (7, 7, 6, 6):
                raise TypeError("set_collision_behavior(): incompatible function arguments")
            arm.collision = v

        def read_once(self) -> State:
            if arm.drop:
                raise NetworkException("libfranka: UDP receive: Timeout (stand-in)")
            arm.time += 0.001
            return State(arm)

        def load_model(self) -> Model:
            return Model()

        def start_torque_control(self) -> ActiveControl:
            if not arm.realtime_kernel and arm.realtime_config == RealtimeConfig.kEnforce:
                raise RealtimeException("libfranka: unable to set realtime scheduling (stand-in)")
            if arm.mode == "Reflex":
                raise ControlException("libfranka: robot in Reflex mode (stand-in)")
            arm.controlling = True
            arm.mode = "Move"
            arm.finished = False
            arm.read_since_write = False
            return ActiveControl()

        def automatic_error_recovery(self) -> None:
            arm.recoveries += 1
            arm.mode = "Idle"

        def stop(self) -> None:
            arm.stops += 1
            arm.controlling = False

    return types.SimpleNamespace(
        Robot=Robot,
        Torques=Torques,
        Duration=Duration,
        RealtimeConfig=RealtimeConfig,
        NetworkException=NetworkException,
        ControlException=ControlException,
        CommandException=CommandException,
        RealtimeException=RealtimeException,
        InvalidOperationException=InvalidOperationException,
        FrankaException=FrankaException,
    )
