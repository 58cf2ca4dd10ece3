"""The one exception tree of vfix.

Every error vfix raises on purpose derives from :class:`VfixError`. Each subclass names a
kind of misuse or a run-time condition; messages name the offending value and what is allowed.

Hierarchy::

    VfixError
    ├── ConfigurationError (also ValueError)   bad argument value / shape / type
    │   ├── InvalidGeometry                     a manifold that is not regular, bad radius, ...
    │   ├── InvalidRobotModel                   a description file that cannot be used
    │   └── ScenarioError                       a scenario file with a bad key or value
    ├── SingularityError                        Euler-angle or Jacobian singularity
    ├── OutsideFeasibleRegion                   closest point not unique / beta <= 0
    ├── ProjectionError                         the closest-point search did not converge
    ├── IKError                                 inverse kinematics did not converge
    ├── SimulationError                         the plant diverged or was misused
    ├── OutputError                             a run's output files could not be written
    ├── DriverError                             a robot driver (vfix.drivers) faulted
    │   ├── ConnectionLost                      the robot stopped answering / the link dropped
    │   ├── DeadlineMissed                      too many control periods missed in a row
    │   ├── StaleWrench                         the operator wrench reading stopped updating
    │   ├── SafetyLimit                         a hardware safety limit (joint, rate, box) hit
    │   ├── StartupCheckFailed                  a check before enabling motion failed
    │   └── MotionNotEnabled                    commanding hardware without --enable-motion
    └── MissingDependency (also ImportError)    an optional extra is not installed
"""

from __future__ import annotations

from typing import Any

MESSAGE_LIMIT = 400
"""Longest error message [characters] of a :class:`ConfigurationError`; longer ones (a 100 kB
value echoed back) are elided in the middle."""


def elide(text: str, limit: int = MESSAGE_LIMIT) -> str:
    """``text`` if at most ``limit`` characters, else its start and end around ``[...]``."""
    text = str(text)
    if len(text) <= limit:
        return text
    tail = min(80, limit // 4)
    return text[: limit - tail - 7] + " [...] " + text[-tail:]


class VfixError(Exception):
    """Root of all vfix exceptions."""


class ConfigurationError(VfixError, ValueError):
    """An argument has a bad value, shape or type.

    Attributes:
        name: the parameter's name (``"radius"``, ``"points"``, ``"gains.a_xi"``).
        value: the offending value.
    """

    def __init__(self, message: str, *, name: str | None = None, value: Any = None) -> None:
        super().__init__(elide(message))
        self.name = name
        self.value = value


class InvalidGeometry(ConfigurationError):
    """A curve or surface cannot be built: non-regular parametrization, bad radius, NaN, ..."""


class InvalidRobotModel(ConfigurationError):
    """A robot description cannot be used (not 6 DOF, missing TCP frame, ...)."""


class ScenarioError(ConfigurationError):
    """A scenario file is invalid.

    Attributes:
        file: the scenario file (or ``"<dict>"``).
        key: the dotted key path, e.g. ``"controller.gains.a_xi"``.
    """

    def __init__(
        self, message: str, *, file: str | None = None, key: str | None = None, value: Any = None
    ) -> None:
        prefix = ""
        if file is not None:
            prefix += f"{file}: "
        if key is not None:
            prefix += f"[{key}] "
        super().__init__(prefix + message, name=key, value=value)
        self.file = file
        self.key = key


class SingularityError(VfixError):
    """A representation (ZYX Euler, cos(theta) = 0) or kinematic (J, J_hat) singularity."""

    def __init__(self, message: str, *, value: Any = None) -> None:
        super().__init__(message)
        self.value = value


class NumericalError(VfixError):
    """A compiled computation produced a non-finite value (e.g. a command); ``value`` holds it."""

    def __init__(self, message: str, *, value: Any = None) -> None:
        super().__init__(message)
        self.value = value


class OutsideFeasibleRegion(VfixError):
    """The point is outside the feasible neighbourhood (6) of a manifold (beta <= 0)."""

    def __init__(self, message: str, *, beta: Any = None) -> None:
        super().__init__(message)
        self.beta = beta


class ProjectionError(VfixError):
    """The closest-point problem (4) could not be solved."""


class IKError(VfixError):
    """Inverse kinematics did not reach the target."""


class SimulationError(VfixError):
    """The simulated plant diverged or was used wrongly."""


class OutputError(VfixError):
    """A run's outputs could not be written (disk full, permissions); nothing partial is left."""


class DriverError(VfixError):
    """A robot driver of :mod:`vfix.drivers` faulted; the robot was brought to a safe stop
    (or never commanded). ``value`` holds the offending value (a count, an age, a joint)."""

    def __init__(self, message: str, *, value: Any = None) -> None:
        super().__init__(elide(message))
        self.value = value


class ConnectionLost(DriverError):
    """The robot (or the simulated plant behind the driver contract) stopped answering."""


class DeadlineMissed(DriverError):
    """More control periods than allowed were missed in a row (libfranka aborts after 20)."""


class StaleWrench(DriverError):
    """The operator wrench reading is older than the allowed age [s]."""


class SafetyLimit(DriverError):
    """A hardware safety limit on top of the fixture was reached: a joint near its limit, a
    velocity / acceleration / torque-rate limit, the workspace box."""


class StartupCheckFailed(DriverError):
    """A start-up check failed (pose far from the scenario's start, limits not readable, the
    F/T bias not zeroed): motion is not started."""


class MotionNotEnabled(DriverError):
    """A hardware robot would be commanded without the explicit ``--enable-motion``."""


class MissingDependency(VfixError, ImportError):
    """An optional dependency is missing; the message names the extra to install."""


__all__ = [
    "MESSAGE_LIMIT",
    "ConfigurationError",
    "ConnectionLost",
    "DeadlineMissed",
    "DriverError",
    "IKError",
    "InvalidGeometry",
    "InvalidRobotModel",
    "MissingDependency",
    "MotionNotEnabled",
    "NumericalError",
    "OutputError",
    "OutsideFeasibleRegion",
    "ProjectionError",
    "SafetyLimit",
    "ScenarioError",
    "SimulationError",
    "SingularityError",
    "StaleWrench",
    "StartupCheckFailed",
    "VfixError",
    "elide",
]
