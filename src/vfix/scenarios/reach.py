"""Reachability of a scenario: TCP samples from its manifolds, checked for any robot in seconds.

:func:`scenario_sample_groups` turns a scenario file into sample groups
(:class:`vfix.robot.reachability.SampleGroup`) without building its controller or plant: the
start pose (``[robot] start_position`` / ``start_orientation``, or the TCP pose of ``q0``) and,
per ``[[manifold]]``, samples along the curve (evenly in θ over its domain) or over the surface
(a grid in θ, serpentine so that neighbours follow each other), each with the manifold's
orientation reference σ_r(θ) (where the manifold has none: the start orientation, else the
paper's σ_r). A parameter direction without bounds (a plane, a paraboloid) is sampled over
θ*_c ± ``extent``, θ*_c the closest point of the start position. :func:`reach_scenario` runs
:func:`vfix.robot.reachability.reach_samples` on them (``vfix reach``), on the robot that
``vfix run`` builds for the scenario (``robot_name``: another built-in arm, with the file's
``[for_robot.NAME]`` tables, its mount included) unless it is given one.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from vfix.errors import ConfigurationError, ScenarioError
from vfix.robot.reachability import PAPER_TOOL_EULER_ZYX, ReachReport, SampleGroup, reach_samples
from vfix.scenarios.reader import Table
from vfix.scenarios.scenario import Scenario, load_scenario

__all__ = [
    "reach_scenario",
    "robot_document",
    "scenario_robot",
    "scenario_sample_groups",
    "start_pose",
]

CURVE_SAMPLES = 72
"""Samples along a curve per unit of ``density``."""
SURFACE_SAMPLES = 13
"""Samples per parameter direction of a surface per unit of ``density``."""


def _as_scenario(scenario: str | Path | Scenario) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def start_pose(
    sc: Scenario, robot: Any = None, data: dict[str, Any] | None = None
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The scenario's start TCP pose: position (3,) [m] and ZYX orientation (3,) [rad].

    From ``start_position`` / ``start_orientation`` of ``[robot]``, or the forward kinematics of
    ``q0`` on ``robot`` (None where the file does not say and no robot is given). ``data``: the
    document to read instead of the file's (the one :func:`robot_document` selected).
    """
    t = (sc.data if data is None else data).get("robot", {})
    if not isinstance(t, dict):
        return None, None
    pos = t.get("start_position")
    eul = t.get("start_orientation")
    if pos is None and t.get("q0") is not None and robot is not None:
        try:
            y = robot.output(np.asarray(t["q0"], dtype=np.float64))
        except (ConfigurationError, ValueError):
            return None, None
        return y[:3].copy(), y[3:].copy()
    p = None if pos is None else np.asarray(pos, dtype=np.float64)
    e = None if eul is None else np.asarray(eul, dtype=np.float64)
    return p, e


def _axis(lo: float, hi: float, closed: bool, n: int, centre: float, extent: float) -> np.ndarray:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        lo = max(lo, centre - extent)
        hi = min(hi, centre + extent)
    return np.linspace(lo, hi, n, endpoint=not closed)


def _orient(manifold: Any, theta: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    o = getattr(manifold, "orientation", None)
    if o is None:
        return fallback
    return np.asarray(o.jet(np.atleast_1d(theta)).euler_zyx, dtype=np.float64)


def _manifold_samples(
    manifold: Any, density: int, extent: float, start: np.ndarray | None, fallback: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N, 3) [m] and orientations (N, 3) [rad] on one curve or surface."""
    dom = np.asarray(manifold.domain, dtype=np.float64)
    k = dom.shape[0]
    centre = np.zeros(k)
    if start is not None and not np.all(np.isfinite(dom)):
        try:
            centre = np.atleast_1d(np.asarray(manifold.closest_point(start).theta, dtype=float))
        except Exception:  # a failed projection only moves the window
            centre = np.zeros(k)
    closed = manifold.closed if k == 2 else (bool(manifold.closed),)
    if k == 1:
        th = _axis(*dom[0], closed[0], CURVE_SAMPLES * density, centre[0], extent)
        thetas = [np.array([t]) for t in th]
    else:
        n = SURFACE_SAMPLES * density
        a = _axis(*dom[0], closed[0], n, centre[0], extent)
        b = _axis(*dom[1], closed[1], n, centre[1], extent)
        thetas = [np.array([x, y]) for i, x in enumerate(a) for y in (b if i % 2 == 0 else b[::-1])]
    P = np.array([manifold.point_at(t if k == 2 else float(t[0])) for t in thetas])
    E = np.array([_orient(manifold, t, fallback) for t in thetas])
    return P, E


def robot_document(sc: Scenario, robot_name: str | None = None) -> dict[str, Any]:
    """The scenario's document as ``vfix run`` builds it on the built-in arm ``robot_name``
    (None: the file's own arm): :func:`vfix.scenarios.robots.select_robot`, i.e. ``[robot]``
    for that arm with the file's ``[for_robot.NAME]`` tables merged over it (the mount
    ``base_position`` / ``base_rpy``, a start of its own).

    Raises:
        ScenarioError: unknown robot name or a bad ``[for_robot]`` table.
    """
    from vfix.scenarios.robots import select_robot

    return select_robot(sc.data, robot_name, str(sc.file))


def scenario_robot(sc: Scenario, data: dict[str, Any]) -> Any:
    """The robot model of the document ``data`` (:func:`robot_document`): its ``[robot]``
    table through :func:`vfix.scenarios.factories.build_robot`, the builder of ``vfix run``
    (a mounted built-in arm included).

    Raises:
        ScenarioError: no ``[robot]`` table, or one the builder refuses.
    """
    from vfix.scenarios.factories import build_robot

    robot_table = data.get("robot")
    if not isinstance(robot_table, dict):
        raise ScenarioError("[robot] table is required", file=str(sc.file), key="robot")
    robot, _ = build_robot(Table(robot_table, str(sc.file), "robot"), sc.file)
    return robot


def scenario_sample_groups(
    scenario: str | Path | Scenario,
    robot: Any = None,
    *,
    density: int = 1,
    extent: float = 0.15,
    data: dict[str, Any] | None = None,
) -> list[SampleGroup]:
    """TCP samples of a scenario: ``start`` and one group per ``[[manifold]]``.

    Args:
        scenario: built-in name, file path or a loaded :class:`Scenario`.
        robot: robot for the start pose when the file gives ``q0`` only (None: skip it).
        density: integer >= 1 multiplying the samples (72 per curve, 13 × 13 per surface).
        extent: half-width of the window in θ for unbounded parameter directions [θ units, m for
            planes and paraboloids].
        data: the document to sample (:func:`robot_document`; None: the file's).

    Returns:
        The groups, in file order.

    Raises:
        ScenarioError: a manifold table the scenario builder would refuse.
        ConfigurationError: bad ``density`` or ``extent``.
    """
    if isinstance(density, bool) or not isinstance(density, int) or density < 1:
        raise ConfigurationError(
            f"density must be an integer >= 1, got {density!r}", name="density", value=density
        )
    if not (isinstance(extent, int | float) and math.isfinite(extent) and extent > 0):
        raise ConfigurationError(
            f"extent must be a finite number > 0, got {extent!r}", name="extent", value=extent
        )
    from vfix.scenarios.factories import build_manifold

    sc = _as_scenario(scenario)
    top = Table(sc.data if data is None else data, str(sc.file))
    p0, e0 = start_pose(sc, robot, data)
    fallback = np.asarray(e0 if e0 is not None else PAPER_TOOL_EULER_ZYX, dtype=np.float64)
    groups: list[SampleGroup] = []
    if p0 is not None:
        groups.append(SampleGroup("start", p0[None, :], fallback))
    tables = top.tables("manifold")
    if not tables:
        raise top.error("manifold", "at least one [[manifold]] table is required")
    for i, t in enumerate(tables):
        kind = str(t.data.get("type", "manifold"))
        m = build_manifold(t)
        P, E = _manifold_samples(m, density, float(extent), p0, fallback)
        groups.append(SampleGroup(f"manifold {i + 1} ({kind})", P, E))
    return groups


def reach_scenario(
    scenario: str | Path | Scenario,
    robot: Any = None,
    *,
    budget: float | None = 10.0,
    sample_budget: float | None = 0.05,
    density: int = 1,
    extent: float = 0.15,
    progress: bool | TextIO = True,
    robot_name: str | None = None,
    **kwargs: Any,
) -> ReachReport:
    """Reachability of a scenario's manifolds for ``robot`` (default: the scenario's own).

    Args:
        scenario: built-in name, file path or a loaded :class:`Scenario`.
        robot: a :class:`vfix.robot.Robot` (used as it is: no mount); None: the robot
            ``vfix run`` builds, on the built-in arm ``robot_name`` (None: the file's own),
            with the file's ``[for_robot.NAME]`` tables (its mount ``base_position`` /
            ``base_rpy``) applied (:func:`robot_document`, :func:`scenario_robot`).
        budget: overall time budget [s]; sample_budget: per sample [s]
            (:func:`vfix.robot.reachability.reach_samples`).
        density, extent: sampling (:func:`scenario_sample_groups`).
        progress: progress line on stderr (or a stream, or False).
        **kwargs: further arguments of :func:`vfix.robot.reachability.reach_samples`.

    Returns:
        :class:`vfix.robot.reachability.ReachReport`, its margin table per group.

    Raises:
        ConfigurationError: both ``robot`` and ``robot_name`` given.
        ScenarioError: unknown ``robot_name``, or a ``[robot]`` table the builder refuses.
    """
    sc = _as_scenario(scenario)
    data = None
    if robot is None:
        data = robot_document(sc, robot_name)
        robot = scenario_robot(sc, data)
    elif robot_name is not None:
        raise ConfigurationError(
            f"give robot (a Robot) or robot_name (a built-in arm), not both; got robot_name "
            f"{robot_name!r}",
            name="robot_name",
            value=robot_name,
        )
    groups = scenario_sample_groups(sc, robot, density=density, extent=extent, data=data)
    return reach_samples(
        robot,
        groups,
        budget=budget,
        sample_budget=sample_budget,
        progress=progress,
        label=f"vfix reach {sc.name}",
        **kwargs,
    )
