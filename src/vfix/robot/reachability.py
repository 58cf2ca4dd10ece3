"""Reachability of the paper's scenes (SPEC §6–7): samples, IK, singularity and limit margins.

:func:`scene_samples` returns dense TCP-position samples of every experiment's geometry;
:func:`check_reachability` solves the inverse kinematics at each (tool orientation
σ_r = [0, π/4, π − 0.1] rad by default) and reports, per scene, the smallest singular value of
J_g and the smallest joint-limit margin. Use it to vet your own robot description::

    from vfix.robot import Robot
    from vfix.robot.reachability import check_reachability, scene_samples
    print(check_reachability(Robot.from_urdf("my_arm.urdf", "tool0"), scene_samples()))
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin

from vfix._validate import as_vector
from vfix.errors import ConfigurationError, IKError
from vfix.geometry.rotations import matrix_from_euler_zyx

if TYPE_CHECKING:
    from vfix.robot.robot import Robot

__all__ = ["PAPER_TOOL_EULER_ZYX", "SceneReach", "check_reachability", "scene_samples"]

PAPER_TOOL_EULER_ZYX: tuple[float, float, float] = (0.0, math.pi / 4, math.pi - 0.1)
"""Tool orientation σ_r of the paper's experiments, ZYX Euler angles [rad]."""


class SceneReach(NamedTuple):
    """Reachability of one scene.

    Attributes:
        name: scene name.
        n_samples: number of sampled TCP positions.
        n_reached: how many IK reached (residual within tolerance, inside the limits).
        min_sigma: smallest singular value of J_g over the reached samples [m/rad mixed units].
        min_margin: smallest distance of any joint to its limit [rad].
        worst_joint: joint (1-based) with that smallest margin.
        worst_point: TCP position (3,) [m] with that smallest margin.
        max_residual: largest IK residual (position [m] + rotation [rad]) over reached samples.
    """

    name: str
    n_samples: int
    n_reached: int
    min_sigma: float
    min_margin: float
    worst_joint: int
    worst_point: np.ndarray
    max_residual: float


def _ring(center: np.ndarray, radius: float, n: int, z: float) -> np.ndarray:
    ph = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack(
        (center[0] + radius * np.cos(ph), center[1] + radius * np.sin(ph), np.full(n, z))
    )


def scene_samples(density: int = 1) -> dict[str, np.ndarray]:
    """TCP-position samples of the SPEC §7 scenes, each (N, 3) [m].

    Scenes: ``start`` ([1.094, 0.02, 1.077], Example 4's start), ``circle`` (Examples 1 and 3:
    centre [0.83, 0, 0.9], horizontal, radii 0.13 / 0.15 / 0.17 m, heights 0.9 ± 0.05 m),
    ``paraboloid`` (36) (σ_t = [θ1 + 0.83, θ2, 12.5 (θ1² + θ2²) + 0.6], |θi| <= 0.12),
    ``cylinder`` (Example 4: wall r 0.2 m about x = 0.9, y = 0, z 0.7–1.1 m, the floor disc
    z = 0.7 m, the dome h 0.2 m, r 0.076 m about x = 0.95, y = 0), ``spline_box`` (Example 2's
    path region x 0.7–1.0, |y| <= 0.2, z 0.8–1.0 m).

    Args:
        density: integer >= 1 multiplying the number of samples per direction.
    """
    if not isinstance(density, int) or density < 1:
        raise ConfigurationError(
            f"density must be an integer >= 1, got {density!r}", name="density", value=density
        )
    k = density
    out: dict[str, np.ndarray] = {"start": np.array([[1.094, 0.02, 1.077]])}
    c = np.array([0.83, 0.0, 0.9])
    out["circle"] = np.concatenate(
        [_ring(c, r, 72 * k, z) for r in (0.13, 0.15, 0.17) for z in (0.85, 0.9, 0.95)]
    )
    t = np.linspace(-0.12, 0.12, 12 * k + 1)
    t1, t2 = (a.ravel() for a in np.meshgrid(t, t))
    out["paraboloid"] = np.column_stack((t1 + 0.83, t2, 12.5 * (t1**2 + t2**2) + 0.6))
    axis = np.array([0.9, 0.0, 0.0])
    wall = [_ring(axis, 0.2, 36 * k, z) for z in np.linspace(0.7, 1.1, 8 * k + 1)]
    floor = [_ring(axis, r, 36 * k, 0.7) for r in np.linspace(0.04, 0.2, 4 * k + 1)]
    dome_axis = np.array([0.95, 0.0, 0.0])
    dome = [
        _ring(dome_axis, r, 36 * k, 0.7 + 0.2 * (1.0 - (r / 0.076) ** 2))
        for r in np.linspace(0.019, 0.076, 3 * k + 1)
    ]
    centre_points = np.array([[0.9, 0.0, 0.7], [0.95, 0.0, 0.9]])
    out["cylinder"] = np.concatenate([*wall, *floor, *dome, centre_points])
    g = np.linspace(0.0, 1.0, 5 * k + 1)
    gx, gy, gz = (a.ravel() for a in np.meshgrid(g, g, g, indexing="ij"))
    out["spline_box"] = np.column_stack((0.7 + 0.3 * gx, -0.2 + 0.4 * gy, 0.8 + 0.2 * gz))
    return out


def check_reachability(
    robot: Robot,
    samples: dict[str, np.ndarray] | None = None,
    euler_zyx: Any = PAPER_TOOL_EULER_ZYX,
    *,
    warm_start: bool = False,
    **ik_kwargs: Any,
) -> dict[str, SceneReach]:
    """Solve the IK at every sample and report singularity and joint-limit margins per scene.

    Args:
        robot: the robot.
        samples: ``{name: (N, 3) positions}``; default :func:`scene_samples`.
        euler_zyx: tool orientation (3,) [rad] used at every sample.
        warm_start: start each IK from the previous sample's solution (faster; the branch then
            follows the first sample) instead of the default multi-seed search.
        **ik_kwargs: passed to :func:`vfix.robot.ik.inverse_kinematics`.

    Returns:
        ``{name: SceneReach}``; samples the IK cannot reach count in ``n_samples`` only.
    """
    from vfix.robot.ik import inverse_kinematics

    euler = as_vector(euler_zyx, "euler_zyx", 3)
    R_d = matrix_from_euler_zyx(euler)
    samples = scene_samples() if samples is None else samples
    report: dict[str, SceneReach] = {}
    for name, pts in samples.items():
        pts_arr = np.atleast_2d(np.asarray(pts, dtype=np.float64))
        reached = 0
        min_sigma = math.inf
        min_margin = math.inf
        worst_joint = 0
        worst_point = np.full(3, np.nan)
        max_res = 0.0
        q_prev = None
        for p in pts_arr:
            try:
                q = inverse_kinematics(robot, p, euler, q0=q_prev, **ik_kwargs)
            except IKError:
                q_prev = None
                continue
            if warm_start:
                q_prev = q
            p_reached, R_reached = robot.fk(q)
            rot_err = float(np.linalg.norm(pin.log3(R_d @ R_reached.T)))
            max_res = max(max_res, float(np.linalg.norm(p_reached - p)) + rot_err)
            sigma = float(np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1])
            margins = robot.limit_margin(q)
            reached += 1
            min_sigma = min(min_sigma, sigma)
            if margins.min() < min_margin:
                min_margin = float(margins.min())
                worst_joint = int(np.argmin(margins)) + 1
                worst_point = p.copy()
        report[name] = SceneReach(
            name, len(pts_arr), reached, min_sigma, min_margin, worst_joint, worst_point, max_res
        )
    return report
