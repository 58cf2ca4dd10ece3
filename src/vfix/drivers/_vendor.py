"""What the vendor adapters (:mod:`vfix.drivers.ur`, :mod:`vfix.drivers.franka`) share.

- :func:`import_backend`: the vendor package, imported when a robot is connected (not when vfix
  is), with a :class:`~vfix.errors.MissingDependency` naming the extra;
- :func:`base_rotation`: the rotation R_wb (3, 3) of the robot's base in vfix's world;
- :class:`VendorWrench`: a vendor's TCP wrench → vfix's operator wrench (world axes, about
  vfix's TCP point, the force the operator applies), the sensor ↔ TCP transform of
  :func:`vfix.geometry.primitives.nb_wrench_sensor_to_world` with the vendor's base axes as the
  "sensor" axes;
- :class:`WrenchFreshness`: the age of a wrench reading that stopped updating;
- :class:`ExternalFT`: an external F/T sensor given as a callable (the raw reading goes to
  the controller's ``step_sensor``: ``sensor_wrench = True``).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError, MissingDependency
from vfix.geometry.primitives import nb_wrench_sensor_to_world

__all__ = ["ExternalFT", "VendorWrench", "WrenchFreshness", "base_rotation", "import_backend"]


def import_backend(names: tuple[str, ...], extra: str, what: str) -> tuple[Any, ...]:
    """Import the vendor modules ``names`` (e.g. ``("rtde_control", "rtde_receive")``).

    Raises:
        MissingDependency: one is not installed; the message names ``pip install 'vfix[extra]'``.
    """
    mods = []
    for name in names:
        try:
            mods.append(importlib.import_module(name))
        except ImportError as exc:
            raise MissingDependency(
                f"{what} needs the Python package {name!r} (not importable: {exc}); install it "
                f"with: pip install 'vfix[{extra}]'"
            ) from exc
    return tuple(mods)


def base_rotation(base_pose: Any) -> np.ndarray:
    """R_wb (3, 3): the robot base's axes in vfix's world.

    Args:
        base_pose: None (the base is the world), a rotation (3, 3) or a homogeneous
            placement (4, 4) of the base in the world [m] (only its rotation matters for a
            wrench: the TCP point is the same point in both frames).

    Raises:
        ConfigurationError: another shape, or not a rotation (RᵀR ≠ I or det ≠ 1).
    """
    if base_pose is None:
        return np.eye(3)
    a = np.array(base_pose, dtype=np.float64)
    if a.shape == (4, 4):
        a = a[:3, :3]
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise ConfigurationError(
            f"base_pose must be a rotation (3, 3) or a placement (4, 4), got shape {a.shape}",
            name="base_pose",
            value=a,
        )
    if not (np.allclose(a.T @ a, np.eye(3), atol=1e-6) and abs(np.linalg.det(a) - 1.0) < 1e-6):
        raise ConfigurationError(
            f"base_pose's rotation is not a rotation matrix (RᵀR ≠ I or det ≠ 1): {a.tolist()}",
            name="base_pose",
            value=a,
        )
    return np.ascontiguousarray(a)


def _offset(tcp_offset: Any) -> np.ndarray:
    r = np.array(tcp_offset, dtype=np.float64).reshape(-1)
    if r.shape != (3,) or not np.all(np.isfinite(r)):
        raise ConfigurationError(
            f"tcp_offset must be 3 finite numbers [m], got {tcp_offset!r}",
            name="tcp_offset",
            value=tcp_offset,
        )
    return r


class VendorWrench:
    """A vendor's TCP wrench → vfix's operator wrench, preallocated.

    The vendor reports w_v = [f_v; m_v] (6,) [N; N m] in its base axes, about its own
    reference point (UR: the TCP configured on the controller; Franka: the stiffness frame K),
    with a sign ``sign`` (+1: the force applied to the tool, UR; −1: the force the robot
    applies to the environment, Franka). vfix's TCP is ``tcp_offset`` r (3,) [m] from that
    point, in the point's own axes R_p (the vendor's TCP / K orientation in the base). Then,
    with R_wb the base's axes in the world (:func:`base_rotation`),

        f = s R_wb f_v,   m = s R_wb m_v + (p_v − p_t) × f,   p_t − p_v = R_wb R_p r,

    i.e. :func:`vfix.geometry.primitives.nb_wrench_sensor_to_world` with R_s = R_wb.
    """

    def __init__(self, sign: float, base_pose: Any = None, tcp_offset: Any = (0.0, 0.0, 0.0)):
        if sign not in (1.0, -1.0):
            raise ConfigurationError(
                f"wrench sign must be +1 or -1, got {sign!r}", name="wrench_sign", value=sign
            )
        self.sign = float(sign)
        self.R_wb = base_rotation(base_pose)
        self.offset = _offset(tcp_offset)
        self.has_offset = bool(np.any(self.offset != 0.0))
        self._w = np.zeros(6)
        self._zero = np.zeros(3)
        self._d = np.zeros(3)

    def convert(self, w_vendor: Any, R_point: np.ndarray | None, out: np.ndarray) -> None:
        """Write vfix's operator wrench (6,) [N; N m] into ``out``.

        Args:
            w_vendor: the vendor's 6 numbers (a list or an array).
            R_point: the vendor reference point's axes in the base (3, 3), needed only with a
                non-zero ``tcp_offset`` (None otherwise).
        """
        w = self._w
        w[:] = w_vendor
        if self.sign < 0.0:
            np.negative(w, out=w)
        if self.has_offset:
            self._d[:] = self.R_wb @ (R_point @ self.offset)
        nb_wrench_sensor_to_world(self.R_wb, self._zero, self._d, w, out)


class WrenchFreshness:
    """The age [s] of the operator wrench: 0 while it updates, growing while it does not.

    A reading is not fresh when the robot's sample counter did not advance (the same data
    package twice) or when it is exactly zero in all six components (Franka sets
    ``O_F_ext_hat_K`` to zero near a singularity; a live F/T stream never repeats exact
    zeros). The runner's safety layer decides what an age means (:attr:`RobotReading.wrench_age`).
    """

    def __init__(self, clock: Callable[[], float], zero_is_stale: bool = True) -> None:
        self.clock = clock
        self.zero_is_stale = zero_is_stale
        self.t_fresh = clock()

    def age(self, w: np.ndarray, advanced: bool) -> float:
        """The age after a reading ``w`` (6,); ``advanced``: the sample counter moved."""
        now = self.clock()
        fresh = advanced and not (self.zero_is_stale and not np.any(w))
        if fresh:
            self.t_fresh = now
            return 0.0
        return max(now - self.t_fresh, 0.0)

    def reset(self) -> None:
        """Count from now (after a reconnect or a bias zeroing)."""
        self.t_fresh = self.clock()


class ExternalFT:
    """An external F/T sensor: ``read(out) -> stamp`` fills the raw wrench (6,) [N; N m] in
    the sensor's axes about its origin and returns the reading's time stamp [s] on the
    adapter's clock. The adapter then declares ``sensor_wrench = True`` (the driver contract):
    it fills :attr:`RobotReading.wrench_sensor` with the reading minus the bias, and the
    controller's ``step_sensor`` maps it through the vfix model's sensor frame to world axes
    about the TCP inside its compiled sample (as ``vfix run`` does with the simulated sensor).
    The bias is the reading with the hand off the tool (:meth:`zero_bias`), in sensor axes.
    """

    def __init__(self, read: Callable[[np.ndarray], float]) -> None:
        if not callable(read):
            raise ConfigurationError(
                f"ft_sensor must be a callable read(out) -> stamp, got {read!r}",
                name="ft_sensor",
                value=read,
            )
        self.read = read
        self.raw = np.zeros(6)
        self.bias = np.zeros(6)
        self.stamp = -math.inf

    def sample(self, out: np.ndarray) -> bool:
        """Read the sensor, write reading − bias (6,) into ``out``; True if its stamp moved."""
        stamp = float(self.read(self.raw))
        advanced = stamp > self.stamp
        self.stamp = stamp
        np.subtract(self.raw, self.bias, out=out)
        return advanced

    def zero_bias(self) -> bool:
        """Take the current reading as the bias (hand off the tool); True."""
        self.read(self.raw)
        self.bias[:] = self.raw
        return True
