"""A scripted wrench on a named link (body) of the plant, not on the tool: a push on the elbow.

The operators of this package exert their wrench on the tool (at the TCP, where the F/T sensor
sees it). A hand or an obstacle touching the arm elsewhere — the elbow of a redundant arm —
acts on another body, upstream of the sensor: the controller does not measure it, and a virtual
fixture must keep the TCP on the manifold while the null space yields to it (issue 13).

:class:`LinkPush` applies F(t) = w(t) · F and M(t) = w(t) · M (world axes) to one MuJoCo body
over a window w(t) with cosine ramps (:func:`vfix.sim.operators.push.smooth_window`), the force
acting at a point fixed in the body (default: its centre of mass). The generalized force on
the joints is τ = J_pᵀ F + J_ωᵀ M (J_p the Jacobian of that point, J_ω the body's rotational
one), which MuJoCo adds through ``mjData.xfrc_applied`` of that body (MuJoCo takes the wrench
about the body's centre of mass, so a force at another point adds (p − c) × F to M).

As an :class:`~vfix.sim.operators.base.Operator` it adds nothing to the tool wrench
(``add_wrench`` leaves ``acc`` unchanged): it writes the body's ``xfrc_applied`` row at each
control sample, which the plant then holds over the period, and clears it at :meth:`reset` and
outside the window. It is therefore bound to one plant (``plant``). The last applied world
force and torque are :attr:`applied` (6,) [N, N m], the window's peak :attr:`peak_force`;
:meth:`applied_series` gives the wrench applied at each sample time of a run (the run log's
``link_wrench_<body>`` under ``vfix run``, scenario operator ``type = "link_push"``).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from vfix._validate import as_finite_float, as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError
from vfix.sim.operators.base import Operator, Vec
from vfix.sim.operators.push import smooth_window

__all__ = ["LinkPush", "body_names", "link_pushes", "log_link_pushes"]


def body_names(model: mujoco.MjModel) -> list[str]:
    """The names of the bodies of a MuJoCo model, in id order (the world body first)."""
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) or "" for i in range(model.nbody)]


class LinkPush(Operator):
    """A force [N] (and optional torque [N m]) on a named body of the plant over a time window.

    Args:
        plant: the :class:`vfix.sim.MujocoPlant` (its ``model`` and ``data``) whose body is
            pushed.
        body: MuJoCo body name (for the built-in arms the URDF link name, e.g. ``"link4"``,
            the Panda-class arm's elbow link).
        force: F (3,) [N], world axes (the plateau value).
        torque: M (3,) [N m], world axes, applied besides the force (default none).
        start: window start [s]; duration: window length [s] (> 0), ramps inside it.
        ramp: length of each cosine ramp [s] (0: a step), at most half the duration.
        point: where the force acts, (3,) [m] in the body's frame; None: the body's centre
            of mass.

    Raises:
        ConfigurationError: an unknown body (the message lists the plant's bodies), the
            world body, or a bad number.
    """

    def __init__(
        self,
        plant: Any,
        body: str,
        force: Any,
        torque: Any = None,
        *,
        start: float = 0.0,
        duration: float = 1.0,
        ramp: float = 0.1,
        point: Any = None,
    ) -> None:
        model = getattr(plant, "model", None)
        data = getattr(plant, "data", None)
        if not isinstance(model, mujoco.MjModel) or not isinstance(data, mujoco.MjData):
            raise ConfigurationError(
                f"plant must be a MujocoPlant (with model and data), got {plant!r}",
                name="plant",
                value=plant,
            )
        names = body_names(model)
        bid = (
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
            if isinstance(body, str)
            else -1
        )
        if bid <= 0:
            known = ", ".join(n for n in names[1:] if n)
            raise ConfigurationError(
                f"body {body!r} is not a movable body of the plant; its bodies are: {known}",
                name="body",
                value=body,
            )
        self.plant = plant
        self.body = body
        self.body_id = int(bid)
        self.force = as_vector(force, "force", 3)
        self.torque = np.zeros(3) if torque is None else as_vector(torque, "torque", 3)
        self.start = as_finite_float(start, "start")
        self.duration = as_positive(duration, "duration")
        self.ramp = as_nonnegative(ramp, "ramp")
        if self.ramp > 0.5 * self.duration:
            raise ConfigurationError(
                f"ramp must be at most half the duration ({0.5 * self.duration:g} s), got "
                f"{self.ramp!r}",
                name="ramp",
                value=ramp,
            )
        self.point = None if point is None else as_vector(point, "point", 3)
        self.peak_force = float(np.linalg.norm(self.force))
        self.applied = np.zeros(6)
        self._row = data.xfrc_applied[self.body_id]
        self._data = data
        self._times: list[float] = []  # sample times inside the window since the reset [s]
        self._wrenches: list[np.ndarray] = []  # the wrench applied at each of them (6,)

    def window(self, t: float) -> float:
        """w(t) in [0, 1] (:func:`vfix.sim.operators.push.smooth_window`)."""
        return smooth_window(t, self.start, self.duration, self.ramp)

    def wrench_on_body(self, t: float) -> np.ndarray:
        """[F; M] (6,) [N, N m] applied at time t (world axes; M without the lever of ``point``)."""
        w = self.window(t)
        return np.concatenate([w * self.force, w * self.torque])

    def reset(self) -> None:
        """Clear the body's applied wrench and the record of :meth:`applied_series`."""
        self._row[:] = 0.0
        self.applied[:] = 0.0
        self._times.clear()
        self._wrenches.clear()

    def applied_series(self, t: Any) -> np.ndarray:
        """The wrench [F; M] (N, 6) [N, N m] (world axes, M about the body's centre of mass, the
        lever of ``point`` included) this push applied at each sample time ``t`` (N,) [s] of the
        run since the last :meth:`reset` (zero rows where it applied none: outside the window,
        or a time it was not called at)."""
        times = np.asarray(t, dtype=np.float64).reshape(-1)
        out = np.zeros((times.shape[0], 6))
        index = {tk: j for j, tk in enumerate(self._times)}
        for k, tk in enumerate(times.tolist()):
            j = index.get(tk)
            if j is not None:
                out[k] = self._wrenches[j]
        return out

    def add_wrench(self, t: float, p: Vec, R: Vec, v: Vec, omega: Vec, acc: Vec) -> None:
        """Write the body's wrench at time t into the plant (``acc``, the tool wrench, is left
        unchanged: this push does not act on the tool)."""
        w = self.window(t)
        if w == 0.0:
            if self.applied.any():  # the window ended: clear the body's row (keep the record)
                self._row[:] = 0.0
                self.applied[:] = 0.0
            return
        f = w * self.force
        m = w * self.torque
        if self.point is not None:
            d = self._data
            origin = d.xpos[self.body_id]
            rot = d.xmat[self.body_id].reshape(3, 3)
            lever = origin + rot @ self.point - d.xipos[self.body_id]
            m = m + np.cross(lever, f)
        self._row[:3] = f
        self._row[3:] = m
        self.applied[:3] = f
        self.applied[3:] = m
        self._times.append(t)
        self._wrenches.append(self.applied.copy())

    def __repr__(self) -> str:
        return (
            f"LinkPush(body={self.body!r}, force={self.force.tolist()}, start={self.start:g}, "
            f"duration={self.duration:g}, ramp={self.ramp:g})"
        )


LOG_KEY = "link_wrench_"
"""Prefix of the run log's key of a link push: ``link_wrench_<body>`` (N, 6) [N, N m]."""


def link_pushes(operator: Any) -> list[LinkPush]:
    """The :class:`LinkPush` operators in ``operator`` (itself, or the members of a
    :class:`~vfix.sim.operators.base.CompositeOperator`), in order."""
    members = getattr(operator, "operators", [operator])
    return [op for op in members if isinstance(op, LinkPush)]


def log_link_pushes(operator: Any, log: Any) -> None:
    """Add each link push's applied wrench to a run's :class:`~vfix.sim.log.SimLog`: the array
    ``link_wrench_<body>`` (N, 6) [F N; M N m] (world axes, M about the body's centre of mass;
    zero outside the window) in ``log.telemetry`` (saved as ``tm_link_wrench_<body>``), and
    ``log.meta["link_pushes"]``: per push its body, force, torque and window."""
    pushes = link_pushes(operator)
    if not pushes:
        return
    for op in pushes:
        log.telemetry[LOG_KEY + op.body] = op.applied_series(log.t)
    log.meta["link_pushes"] = [
        {
            "body": op.body,
            "force": op.force.tolist(),
            "torque": op.torque.tolist(),
            "start": op.start,
            "duration": op.duration,
            "ramp": op.ramp,
            "key": LOG_KEY + op.body,
        }
        for op in pushes
    ]
