"""Closed-loop set-ups built in code (not from a scenario file), shared by the tests and tools.

The measurements of issue 10 are made twice: once as a test with a bound
(``tests/test_dynamic_friction.py``, ``tests/test_ends.py``) and once as a tool that prints the
whole matrix (``tools/friction_matrix.py``, ``tools/measure_ends.py``). Both build the same
plant, operator and fixture through this module, so that the test asserts on the set-up the
tool reports.

* :func:`friction_plant` and :func:`hand_and_push`: a hard fixture with a dynamic (torque) law
  hand-guided on the MuJoCo plant whose friction is the model's times a scale;
* :func:`closed_spline`, :func:`bspline_patch`: the curved manifolds of those runs;
* :func:`pushed_run`: a fixture pushed by a constant force along a direction (the end stops of
  an open path, the edges of a bounded surface), and :func:`helix`, :func:`helix_end`;
* :func:`distances`: the plant's TCP distance from the manifold, by independent geometry.

Orientation σ_r of all of them: the paper's (:data:`vfix.fixtures.table.PAPER_ORIENTATION`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from vfix.fixtures import GuidanceFixture
from vfix.fixtures.table import PAPER_ORIENTATION
from vfix.geometry import BSplineSurface, CubicSplineCurve, Helix
from vfix.scenarios.factories import ManifoldWaypoints
from vfix.sim import (
    CompositeOperator,
    ForceTorqueSensor,
    HandOperator,
    MujocoPlant,
    PlantConfig,
    ScriptedPush,
    run,
)

__all__ = [
    "CENTER",
    "bspline_patch",
    "closed_spline",
    "distances",
    "friction_plant",
    "hand_and_push",
    "helix",
    "helix_end",
    "pushed_run",
]

CENTER = np.array([0.83, 0.0, 0.9])
"""Centre [m] of the circle and the closed spline of the friction runs (world frame)."""


def closed_spline(center: Any = CENTER) -> CubicSplineCurve:
    """A closed planar cubic spline through 8 points at radius 0.15 ± 0.02 m around ``center``
    (3,) [m], in the horizontal plane."""
    phi = np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False)
    r = 0.15 + 0.02 * np.cos(3.0 * phi)
    pts = np.asarray(center) + np.stack(
        [r * np.cos(phi), r * np.sin(phi), np.zeros_like(phi)], axis=1
    )
    return CubicSplineCurve(pts, closed=True, orientation=PAPER_ORIENTATION)


def bspline_patch() -> BSplineSurface:
    """A 5 × 5 bicubic B-spline patch, gently curved, ~0.3 m × 0.4 m in front of the robot."""
    u, v = np.meshgrid(np.linspace(0.0, 0.3, 5), np.linspace(-0.2, 0.2, 5), indexing="ij")
    P = np.stack([0.72 + u, v, 0.85 + 0.3 * u * u - 0.5 * v * v + 0.1 * u * v], axis=-1)
    return BSplineSurface(P, orientation=PAPER_ORIENTATION)


def friction_plant(robot: Any, scale: float, *, seed: int = 1) -> MujocoPlant:
    """A torque-mode MuJoCo plant whose joint friction is the model's times ``scale``.

    Args:
        robot: the :class:`~vfix.robot.Robot` (its ``friction`` is the controller's model).
        scale: factor on the model's viscous and Coulomb coefficients (>= 0; 0: the plant's
            friction off, ``PlantConfig(friction=False)``).
        seed: seed of the F/T sensor's noise (0.3 N, 0.01 N m std).
    """
    fr = robot.friction
    if scale == 0.0:
        cfg = PlantConfig(command_mode="torque", friction=False)
    else:
        cfg = PlantConfig(
            command_mode="torque", viscous=fr.viscous * scale, coulomb=fr.coulomb * scale
        )
    sensor = ForceTorqueSensor(noise_std_force=0.3, noise_std_torque=0.01, seed=seed)
    return MujocoPlant.from_robot(robot, cfg, sensor=sensor)


def hand_and_push(
    manifold: Any,
    theta: Sequence[Any],
    durations: Sequence[float],
    *,
    normalized: bool = False,
    push: tuple[float, float] = (1.5, 1.5),
    start_time: float = 0.2,
) -> tuple[CompositeOperator, ManifoldWaypoints]:
    """The operator of the friction runs and the hand's target on the manifold.

    A hand spring-damper (K_h = 400 N/m, D_h = 25 N s/m, ‖f‖ <= 60 N) pulling the tool through
    the waypoints ``theta`` (manifold parameters) in ``durations`` [s] from ``start_time`` [s]
    on, plus a 40 N push along the manifold normal e_⊥ during ``push = (start, length)`` [s]
    (0.2 s ramps).

    Returns:
        (operator, target): the sum of hand and push, and the hand's
        :class:`~vfix.scenarios.factories.ManifoldWaypoints` (its ``evaluate(0.0)[0]`` is the
        start position).
    """
    traj = ManifoldWaypoints(
        manifold, theta, durations, start_time=start_time, normalized=normalized
    )
    hand = HandOperator(400.0, 25.0, traj, max_force=60.0)
    kick = ScriptedPush(
        push[0], push[1], "normal", 40.0, frame="manifold", ramp=0.2, manifold=manifold
    )
    return CompositeOperator([hand, kick]), traj


def helix() -> Helix:
    """The open half-turn helix of the end-stop runs (r = 0.15 m, pitch 0.1 m)."""
    return Helix(
        center=[0.83, 0.0, 0.85], radius=0.15, pitch=0.1, turns=0.5, orientation=PAPER_ORIENTATION
    )


def helix_end(which: str = "end") -> tuple[Helix, np.ndarray, np.ndarray]:
    """(helix, end point (3,) [m], outward unit tangent (3,)) at its ``"start"`` or ``"end"``."""
    h = helix()
    th = h.domain[0, 1] if which == "end" else h.domain[0, 0]
    d = h.derivatives(th)
    out = d[1] / np.linalg.norm(d[1])
    return h, d[0], -out if which == "start" else out


def pushed_run(
    robot: Any,
    manifold: Any,
    law: str,
    start: Any,
    direction: Any,
    *,
    duration: float = 1.2,
    force: float = 40.0,
    supervisor: Any = True,
    **fixture: Any,
) -> Any:
    """A guidance fixture pushed by the operator along a world direction, on the MuJoCo plant.

    The plant (torque mode for the dynamic law, velocity servo for the kinematic) starts at the
    inverse kinematics of ``start`` (3,) [m] with the paper's orientation; a
    :class:`~vfix.sim.ScriptedPush` of ``force`` [N] along ``direction`` (3,) acts from 0.1 s to
    ``duration`` [s] with 0.15 s ramps.

    Args:
        supervisor: :meth:`~vfix.fixtures.GuidanceFixture.controller`'s (True: supervised,
            False: the bare law).
        fixture: :class:`~vfix.fixtures.GuidanceFixture` keywords (``level`` default
            ``"hard"``, ``ends``, ``pull_in``, ...).

    Returns:
        The run's :class:`~vfix.sim.log.SimLog`.
    """
    fx = GuidanceFixture(manifold, level=fixture.pop("level", "hard"), law=law, **fixture)
    ctl = fx.controller(robot, supervisor=supervisor)
    plant = MujocoPlant(
        robot.description_path,
        PlantConfig(command_mode="torque" if law == "dynamic" else "velocity"),
    )
    plant.reset(robot.inverse_kinematics(start, PAPER_ORIENTATION))
    op = ScriptedPush(
        start=0.1, duration=duration - 0.1, direction=direction, magnitude=force, ramp=0.15
    )
    return run(plant, ctl, op, duration, robot=robot)


def distances(manifold: Any, points: Any) -> np.ndarray:
    """‖p − σ(θ*)‖ [m] of every row of ``points`` (N, 3) from the manifold's closest point
    (warm-started at the previous row's θ*)."""
    out, th = [], None
    for p in np.asarray(points):
        pr = manifold.closest_point(p, th)
        th = pr.theta
        out.append(float(np.linalg.norm(p - pr.point)))
    return np.asarray(out)
