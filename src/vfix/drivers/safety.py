"""The hardware safety layer: what stands between a controller and a real robot.

On top of the fixture's own law and the safety supervisor (always on: :func:`supervised`),
a driver run has

* **explicit motion** (:func:`require_motion`): a hardware robot is commanded only with
  ``enable_motion`` (``vfix drive --enable-motion``); the simulated robot needs no flag;
* a **dry run** (``dry_run``, :func:`vfix.drivers.runner.run_realtime`): connect and read,
  compute every command, never start the control mode nor write;
* **start-up checks** (:func:`startup_checks`, before ``start``): the limits read from the
  robot (merged with the model's: the tighter of the two), the pose near the scenario's start
  (within ``pose_tolerance`` per joint), the F/T bias zeroed (the robot's own zeroing, else the
  reading at rest with the hand off below ``bias_force`` / ``bias_moment``);
* **per-period checks** (:meth:`SafetyLayer.check`, each one a fault → the runner's safe stop
  within the period): a non-finite state, a wrench older than ``wrench_max_age``, a joint
  within ``q_margin`` of its limit, a measured |q̇_i| above ``dq_max``, the TCP outside the
  ``workspace`` box;
* **command limits** (:meth:`SafetyLayer.limit`, in place, counted): velocity mode — |q̇_ref,i|
  ≤ ``dq_ratio`` q̇_max,i and |Δq̇_ref,i| ≤ q̈_max,i dt (acceleration); torque mode —
  |τ_i| ≤ ``tau_ratio`` τ_max,i and |Δτ_i| ≤ τ̇_max,i dt (torque rate; Franka's 1000 N m/s);
  the rate limits are the robot's (``JointLimits``) or set in :class:`SafetyLimits`.

docs/hardware.md has the checklist to go through before enabling motion.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vfix.drivers.contract import CommandKind, JointLimits, RobotInterface, RobotReading
from vfix.errors import ConfigurationError, MotionNotEnabled, StartupCheckFailed

__all__ = [
    "SafetyLayer",
    "SafetyLimits",
    "merge_limits",
    "require_motion",
    "startup_checks",
    "supervised",
]

_log = logging.getLogger(__name__)


@dataclass
class SafetyLimits:
    """The safety layer's settings (module docstring); SI units.

    Attributes:
        q_margin: a joint this close to (or beyond) its limit stops the run [rad].
        dq_ratio: velocity commands are clipped at this fraction of q̇_max (0, 1].
        ddq_max: acceleration limit of the velocity command [rad/s²] (None: the robot's,
            ``JointLimits.ddq_max``; none where it reports none).
        tau_ratio: torque commands are clipped at this fraction of τ_max (0, 1].
        dtau_max: torque-rate limit [N m/s] (None: the robot's, ``JointLimits.dtau_max``, e.g.
            Franka's 1000 on the command without gravity; none where it reports none). A
            rate limit the law does not know changes its closed loop: the simulated plant's
            torque includes gravity, and 1000 N m/s would clip most periods of a dynamic
            law on the built-in arm.
        workspace: the TCP box ``((x0, y0, z0), (x1, y1, z1))`` [m], world, or None.
        wrench_max_age: a wrench reading older than this stops the run [s].
        pose_tolerance: the start-up pose may differ from the scenario's start by this much
            per joint [rad].
        bias_force, bias_moment: the largest F/T reading at rest with the hand off [N], [N m]
            when the robot cannot zero its bias itself.
    """

    q_margin: float = 0.02
    dq_ratio: float = 0.9
    ddq_max: float | None = None
    tau_ratio: float = 1.0
    dtau_max: float | None = None
    workspace: tuple[Any, Any] | None = None
    wrench_max_age: float = 0.02
    pose_tolerance: float = 0.05
    bias_force: float = 5.0
    bias_moment: float = 0.5

    def __post_init__(self) -> None:
        for name in ("q_margin", "wrench_max_age", "pose_tolerance", "bias_force", "bias_moment"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ConfigurationError(
                    f"SafetyLimits.{name} must be a finite number >= 0, got {v!r}",
                    name=name,
                    value=v,
                )
        for name in ("dq_ratio", "tau_ratio"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0 < v <= 1):
                raise ConfigurationError(
                    f"SafetyLimits.{name} must be in (0, 1], got {v!r}", name=name, value=v
                )
        for name in ("ddq_max", "dtau_max"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, int | float) and v > 0):
                raise ConfigurationError(
                    f"SafetyLimits.{name} must be > 0 or None, got {v!r}", name=name, value=v
                )
        if self.workspace is not None:
            lo, hi = (np.asarray(b, dtype=np.float64).reshape(-1) for b in self.workspace)
            if lo.shape != (3,) or hi.shape != (3,) or not np.all(lo < hi):
                raise ConfigurationError(
                    f"SafetyLimits.workspace must be ((x0, y0, z0), (x1, y1, z1)) with x0 < x1, "
                    f"y0 < y1, z0 < z1, got {self.workspace!r}",
                    name="workspace",
                    value=self.workspace,
                )
            self.workspace = (lo, hi)


def merge_limits(robot_limits: JointLimits, model_limits: JointLimits) -> JointLimits:
    """The tighter of the robot's and the model's limits, per joint and kind.

    Raises:
        StartupCheckFailed: the two have different joint counts.
    """
    if robot_limits.n != model_limits.n:
        raise StartupCheckFailed(
            f"the robot reports {robot_limits.n} joints, the controller's model has "
            f"{model_limits.n}",
            value=robot_limits.n,
        )
    r, m = robot_limits, model_limits
    return JointLimits(
        q_min=np.maximum(r.q_min, m.q_min),
        q_max=np.minimum(r.q_max, m.q_max),
        dq_max=np.minimum(r.dq_max, m.dq_max),
        ddq_max=np.minimum(r.ddq_max, m.ddq_max),
        tau_max=np.minimum(r.tau_max, m.tau_max),
        dtau_max=np.minimum(r.dtau_max, m.dtau_max),
        source=f"min({r.source}, {m.source})",
    )


def require_motion(iface: RobotInterface, enable_motion: bool, dry_run: bool) -> None:
    """Refuse to command a hardware robot without the explicit flag.

    Raises:
        MotionNotEnabled: ``iface.hardware``, not ``dry_run`` and not ``enable_motion``.
    """
    if iface.hardware and not dry_run and not enable_motion:
        raise MotionNotEnabled(
            f"the robot {iface.name!r} is hardware: it moves only with --enable-motion "
            "(go through the checklist of docs/hardware.md first; --dry-run reads without "
            "commanding)",
            value=iface.name,
        )


def startup_checks(
    iface: RobotInterface,
    reading: RobotReading,
    *,
    q_start: np.ndarray | None,
    model_limits: JointLimits,
    limits: SafetyLimits,
) -> tuple[JointLimits, list[dict[str, Any]]]:
    """The checks before motion (module docstring), on a connected robot and its reading.

    Args:
        iface: the connected robot.
        reading: a fresh reading (``wait_and_read`` after ``connect``, and after the bias was
            zeroed if the robot can: this function zeroes it first and reads again).
        q_start: the scenario's start configuration (n,) [rad], or None (no pose check).
        model_limits: the controller model's limits.
        limits: the :class:`SafetyLimits`.

    Returns:
        (the merged limits, the checks as ``{"check", "ok", "message"}``).

    Raises:
        StartupCheckFailed: a check failed (its message names the values).
    """
    checks: list[dict[str, Any]] = []
    try:
        robot_limits = iface.joint_limits()
    except Exception as exc:
        raise StartupCheckFailed(
            f"the joint limits could not be read from the robot: {exc}"
        ) from exc
    merged = merge_limits(robot_limits, model_limits)
    checks.append(
        {"check": "limits", "ok": True, "message": f"limits read ({robot_limits.source})"}
    )

    zeroed = bool(iface.zero_wrench_bias())
    if zeroed:
        iface.wait_and_read(reading)
        checks.append({"check": "ft_bias", "ok": True, "message": "F/T bias zeroed by the robot"})
    else:
        w = reading.wrench_sensor if iface.sensor_wrench else reading.wrench
        f, m = float(np.linalg.norm(w[:3])), float(np.linalg.norm(w[3:]))
        if not (f <= limits.bias_force and m <= limits.bias_moment):
            raise StartupCheckFailed(
                f"the F/T reading at rest is |f| = {f:.2f} N, |m| = {m:.3f} N m (at most "
                f"{limits.bias_force} N, {limits.bias_moment} N m with the hand off): zero the "
                "sensor's bias",
                value=[f, m],
            )
        checks.append(
            {
                "check": "ft_bias",
                "ok": True,
                "message": f"reading at rest |f| = {f:.2f} N, |m| = {m:.3f} N m",
            }
        )

    q = reading.q
    if not np.all(np.isfinite(q)):
        raise StartupCheckFailed(f"the robot reports a non-finite q = {q.tolist()}", value=q)
    low = q < merged.q_min + limits.q_margin
    high = q > merged.q_max - limits.q_margin
    if np.any(low | high):
        i = int(np.flatnonzero(low | high)[0])
        raise StartupCheckFailed(
            f"joint {i + 1} starts at q = {q[i]:.4f} rad, within {limits.q_margin} rad of its "
            f"limits [{merged.q_min[i]:.4f}, {merged.q_max[i]:.4f}]",
            value=float(q[i]),
        )
    if q_start is not None:
        err = np.abs(q - np.asarray(q_start, dtype=np.float64))
        i = int(np.argmax(err))
        if err[i] > limits.pose_tolerance:
            raise StartupCheckFailed(
                f"the robot is not at the scenario's start: joint {i + 1} at {q[i]:.4f} rad, "
                f"the start is {float(q_start[i]):.4f} rad (|Δ| = {err[i]:.4f} > tolerance "
                f"{limits.pose_tolerance} rad); move it there first (q_start = "
                f"{np.round(q_start, 4).tolist()})",
                value=float(err[i]),
            )
        checks.append(
            {
                "check": "start_pose",
                "ok": True,
                "message": f"max |q − q_start| = {err[i]:.4f} rad (joint {i + 1})",
            }
        )
    return merged, checks


class SafetyLayer:
    """Per-period checks and command limits on top of the fixture (module docstring).

    Args:
        limits: the :class:`SafetyLimits`.
        joint_limits: the merged :class:`~vfix.drivers.contract.JointLimits`.
        kind: the :class:`~vfix.drivers.contract.CommandKind` commanded.
        period: the control period [s].
        robot: the controller's :class:`vfix.robot.Robot` (forward kinematics of the workspace
            box), needed only with ``limits.workspace``.

    Attributes:
        clipped: periods in which a command was limited, per kind (``"velocity"``,
            ``"acceleration"``, ``"torque"``, ``"torque_rate"``).
    """

    def __init__(
        self,
        limits: SafetyLimits,
        joint_limits: JointLimits,
        kind: CommandKind,
        period: float,
        robot: Any = None,
    ) -> None:
        self.limits = limits
        self.joint_limits = joint_limits
        self.kind = CommandKind.of(kind)
        self.period = float(period)
        self.robot = robot
        if limits.workspace is not None and robot is None:
            raise ConfigurationError(
                "the workspace box needs the robot model (forward kinematics)", name="robot"
            )
        jl = joint_limits
        self._lo = jl.q_min + limits.q_margin
        self._hi = jl.q_max - limits.q_margin
        self._dq_max = jl.dq_max.copy()
        self._v_cap = limits.dq_ratio * jl.dq_max
        ddq = limits.ddq_max
        self._a_step = (np.full(jl.n, ddq) if ddq is not None else jl.ddq_max) * self.period
        self._tau_cap = limits.tau_ratio * jl.tau_max
        dtau = limits.dtau_max
        self._r_step = (np.full(jl.n, dtau) if dtau is not None else jl.dtau_max) * self.period
        self._a_on = bool(np.isfinite(self._a_step).any())
        self._r_on = bool(np.isfinite(self._r_step).any())
        self._prev = np.zeros(jl.n)
        self._out = np.zeros(jl.n)  # the limited command: the controller's own buffer stays
        self._have_prev = False
        self._lo_box = self._hi_box = None
        if limits.workspace is not None:
            self._lo_box, self._hi_box = limits.workspace
        self.clipped = {"velocity": 0, "acceleration": 0, "torque": 0, "torque_rate": 0}

    def reset(self, reading: RobotReading) -> None:
        """Start at ``reading``: the velocity command ramps from the measured q̇ (the
        acceleration limit), the torque command's rate counts from the first command."""
        for key in self.clipped:
            self.clipped[key] = 0
        if self.kind is CommandKind.VELOCITY and np.all(np.isfinite(reading.dq)):
            self._prev[:] = reading.dq
            self._have_prev = True
        else:
            self._prev[:] = 0.0
            self._have_prev = False

    def check(self, reading: RobotReading) -> tuple[str, str] | None:
        """The per-period checks: None if all pass, else (fault kind, message)."""
        q, dq = reading.q, reading.dq
        if not (np.isfinite(q).all() and np.isfinite(dq).all()):
            return "SafetyLimit", f"non-finite state q = {q.tolist()}, dq = {dq.tolist()}"
        if reading.wrench_age > self.limits.wrench_max_age:
            return (
                "StaleWrench",
                f"the wrench reading is {reading.wrench_age * 1e3:.1f} ms old (at most "
                f"{self.limits.wrench_max_age * 1e3:g} ms)",
            )
        bad = (q < self._lo) | (q > self._hi)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            jl = self.joint_limits
            return (
                "SafetyLimit",
                f"joint {i + 1} at q = {q[i]:.4f} rad is within {self.limits.q_margin} rad of "
                f"its limits [{jl.q_min[i]:.4f}, {jl.q_max[i]:.4f}]",
            )
        fast = np.abs(dq) > self._dq_max
        if fast.any():
            i = int(np.flatnonzero(fast)[0])
            return (
                "SafetyLimit",
                f"joint {i + 1} moves at {dq[i]:.3f} rad/s, above its limit "
                f"{self._dq_max[i]:.3f} rad/s",
            )
        if self._lo_box is not None:
            p = np.asarray(self.robot.fk(q)[0], dtype=np.float64)
            if np.any(p < self._lo_box) or np.any(p > self._hi_box):
                return (
                    "SafetyLimit",
                    f"the TCP at {np.round(p, 4).tolist()} m left the workspace box "
                    f"[{self._lo_box.tolist()}, {self._hi_box.tolist()}]",
                )
        return None

    def limit(self, cmd: np.ndarray) -> np.ndarray:
        """This period's command, limited, in the layer's own buffer (n,): ``cmd`` itself (the
        controller's telemetry and state) is never written."""
        out = self._out
        out[:] = cmd
        cmd = out
        prev = self._prev
        if self.kind is CommandKind.VELOCITY:
            cap, step, k1, k2 = self._v_cap, self._a_step, "velocity", "acceleration"
            rate_on = self._a_on
        else:
            cap, step, k1, k2 = self._tau_cap, self._r_step, "torque", "torque_rate"
            rate_on = self._r_on
        if np.any(np.abs(cmd) > cap):
            np.clip(cmd, -cap, cap, out=cmd)
            self.clipped[k1] += 1
        if self._have_prev and rate_on:
            lo, hi = prev - step, prev + step
            if np.any(cmd < lo) or np.any(cmd > hi):
                np.clip(cmd, lo, hi, out=cmd)
                self.clipped[k2] += 1
        prev[:] = cmd
        self._have_prev = True
        return cmd

    def summary(self) -> dict[str, Any]:
        """JSON-ready: the limits in force and the clipped-period counts."""
        lim = self.limits
        return {
            "q_margin": lim.q_margin,
            "dq_ratio": lim.dq_ratio,
            "accel_step": _finite(self._a_step) if self.kind is CommandKind.VELOCITY else None,
            "torque_rate_step": _finite(self._r_step) if self.kind is CommandKind.TORQUE else None,
            "workspace": None
            if lim.workspace is None
            else [np.asarray(b).tolist() for b in lim.workspace],
            "wrench_max_age": lim.wrench_max_age,
            "clipped": dict(self.clipped),
            "joint_limits": self.joint_limits.to_dict(),
        }


def _finite(a: np.ndarray) -> list[float | None]:
    return [float(x) if math.isfinite(x) else None for x in a]


def supervised(built: Any) -> Any:
    """The loop controller of a built scenario with the safety supervisor always on: the
    scenario's (``[supervisor]``), or, where the file opted out (``enabled = false``), one
    with :meth:`vfix.fixtures.supervisor.SupervisorConfig.safe`."""
    if built.supervisor is not None:
        return built.supervisor
    from vfix.fixtures.supervisor import SupervisorConfig, supervise

    _log.warning(
        "the scenario disables its supervisor ([supervisor] enabled = false); a drive run "
        "supervises it anyway (SupervisorConfig.safe())"
    )
    return supervise(built.controller, built.robot, SupervisorConfig.safe())
