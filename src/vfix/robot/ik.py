"""Inverse kinematics: damped least squares (Levenberg–Marquardt) with joint-limit handling.

The pose error of the TCP is e = [p_d − p(q); log(R_d R(q)ᵀ)] (position [m], rotation vector
[rad], both in world axes), which J_g (48) maps from q̇ to first order. Each iteration solves

    Δq = J_Fᵀ (J_F J_Fᵀ + λ² I)⁻¹ e,      λ² = μ ‖e‖² + λ_min²

(λ ∝ ‖e‖ gives quadratic convergence near a regular solution, Sugihara 2011), where J_F has the
columns of joints blocked at a limit zeroed (active set: a joint whose step would leave
[q_min, q_max] is clamped to the limit and removed from the step). Steps that do not decrease
‖e‖ are rejected and μ is increased.

Without a start value the solver first tries the robot's ready posture ``q_home`` turned about
joint 1 towards the target (when joint 1 is a vertical axis through the origin) and ``q_home``
itself — for the built-in arm these give the elbow-up, wrist-not-flipped branch — and only if
both fail, further seeds (seeded random postures inside the limits), returning the solution
nearest to ``q_home`` (range-normalized).
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from vfix._validate import as_nonnegative, as_positive, as_vector
from vfix.errors import ConfigurationError, IKError
from vfix.geometry.rotations import matrix_from_euler_zyx

if TYPE_CHECKING:
    from vfix.robot.robot import Robot

__all__ = ["IKResult", "inverse_kinematics", "solve_ik"]

logger = logging.getLogger(__name__)


class IKResult:
    """Outcome of one damped-least-squares run (:func:`solve_ik`).

    Attributes:
        q: final joint positions (6,) [rad].
        position_error: ‖p_d − p(q)‖ [m].
        rotation_error: ‖log(R_d R(q)ᵀ)‖ [rad].
        iterations: iterations used.
        converged: both errors below their tolerances.
    """

    __slots__ = ("converged", "iterations", "position_error", "q", "rotation_error")

    def __init__(
        self, q: np.ndarray, position_error: float, rotation_error: float, iterations: int, ok: bool
    ) -> None:
        self.q = q
        self.position_error = position_error
        self.rotation_error = rotation_error
        self.iterations = iterations
        self.converged = ok

    def __repr__(self) -> str:
        return (
            f"IKResult(converged={self.converged}, position_error={self.position_error:.3g}, "
            f"rotation_error={self.rotation_error:.3g}, iterations={self.iterations})"
        )


def _pose_error(robot: Robot, q: np.ndarray, p_d: np.ndarray, R_d: np.ndarray) -> np.ndarray:
    p, R = robot.fk(q)
    return np.concatenate((p_d - p, pin.log3(R_d @ R.T)))


def solve_ik(
    robot: Robot,
    p: np.ndarray,
    R: np.ndarray,
    q_start: np.ndarray,
    *,
    tol_position: float = 1e-11,
    tol_rotation: float = 1e-11,
    max_iterations: int = 200,
    max_step: float = 0.5,
) -> IKResult:
    """One damped-least-squares run from ``q_start`` towards the pose (p, R). Never raises IKError.

    Args:
        robot: the robot.
        p: target TCP position (3,) [m]; R: target rotation (3, 3).
        q_start: start posture (6,) [rad]; clipped into the limits.
        tol_position: position tolerance [m]; tol_rotation: rotation tolerance [rad].
        max_iterations: iteration limit.
        max_step: largest ‖Δq‖_∞ per iteration [rad].

    Returns:
        :class:`IKResult`; the iterate never leaves [q_min, q_max].
    """
    q_min, q_max = robot.q_min, robot.q_max
    q = np.clip(np.array(q_start, dtype=np.float64), q_min, q_max)
    e = _pose_error(robot, q, p, R)
    err = float(e @ e)
    mu = 1e-2
    lam_min2 = 1e-12
    eye = np.eye(6)
    iterations = 0

    def done() -> bool:
        return math.sqrt(e[:3] @ e[:3]) <= tol_position and math.sqrt(e[3:] @ e[3:]) <= tol_rotation

    while not done() and iterations < max_iterations:
        iterations += 1
        J = robot.jacobian(q)
        free = np.ones(robot.nq, dtype=bool)
        accepted = False
        for _ in range(12):  # LM retries with growing mu
            lam2 = mu * err + lam_min2
            for _ in range(6):  # active set on the joint limits
                Jf = J * free
                dq = Jf.T @ np.linalg.solve(Jf @ Jf.T + lam2 * eye, e)
                scale = np.max(np.abs(dq))
                if scale > max_step:
                    dq *= max_step / scale
                q_new = q + dq
                blocked = free & (((q_new < q_min) & (dq < 0)) | ((q_new > q_max) & (dq > 0)))
                if not blocked.any():
                    break
                free &= ~blocked
            q_new = np.clip(q_new, q_min, q_max)
            e_new = _pose_error(robot, q_new, p, R)
            err_new = float(e_new @ e_new)
            if err_new < err:
                q, e, err = q_new, e_new, err_new
                mu = max(mu * 0.3, 1e-8)
                accepted = True
                break
            mu *= 10.0
        if not accepted:
            break  # stuck: local minimum of the error or blocked by the limits
    pos = math.sqrt(e[:3] @ e[:3])
    rot = math.sqrt(e[3:] @ e[3:])
    return IKResult(q, pos, rot, iterations, pos <= tol_position and rot <= tol_rotation)


def _aimed_home(robot: Robot, p: np.ndarray) -> np.ndarray | None:
    """q_home with joint 1 turned so the TCP azimuth matches the target (vertical joint-1 only)."""
    model = robot.model
    if model.joints[1].shortname() != "JointModelRZ":
        return None
    data = model.createData()
    pin.forwardKinematics(model, data, robot.q_home)
    oM1 = data.oMi[1]
    axis_z = float(oM1.rotation[2, 2])  # world z-component of joint 1's axis
    if abs(abs(axis_z) - 1.0) > 1e-9 or math.hypot(*oM1.translation[:2]) > 1e-9:
        return None
    p_home, _ = robot.fk(robot.q_home)
    if math.hypot(p[0], p[1]) < 1e-6 or math.hypot(p_home[0], p_home[1]) < 1e-6:
        return None
    turn = math.atan2(p[1], p[0]) - math.atan2(p_home[1], p_home[0])
    q = np.array(robot.q_home)
    q[0] += math.copysign(1.0, axis_z) * math.remainder(turn, 2.0 * math.pi)
    if not (robot.q_min[0] <= q[0] <= robot.q_max[0]):
        return None
    return q


def _random_seeds(robot: Robot, n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -math.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, math.pi)
    lo, hi = np.maximum(lo, -2 * math.pi), np.minimum(hi, 2 * math.pi)
    return [rng.uniform(lo, hi) for _ in range(n)]


def inverse_kinematics(
    robot: Robot,
    p: Any,
    euler_zyx: Any,
    q0: Any = None,
    *,
    tol_position: float = 1e-11,
    tol_rotation: float = 1e-11,
    max_iterations: int = 200,
    min_limit_margin: float = 0.0,
    n_random_seeds: int = 24,
    seed: int = 0,
) -> np.ndarray:
    """Joint positions that put the TCP at ``p`` with orientation ``euler_zyx``.

    Args:
        robot: the :class:`vfix.robot.Robot`.
        p: TCP position (3,) [m], world frame.
        euler_zyx: ZYX Euler angles [φ, ϑ, ψ] (3,) [rad], R = Rz(φ) Ry(ϑ) Rx(ψ).
        q0: start posture (6,) [rad]: a single run from it (no other seeds). None: preferred
            seeds around ``robot.q_home`` first, then ``n_random_seeds`` random ones.
        tol_position: position tolerance [m]; tol_rotation: orientation tolerance [rad].
        max_iterations: iteration limit per run.
        min_limit_margin: solutions closer than this to a joint limit [rad] are rejected.
        n_random_seeds: random seeds tried when the preferred ones fail (q0 None).
        seed: seed of those random postures (results are deterministic).

    Returns:
        q (6,) [rad] inside [q_min + margin, q_max − margin].

    Raises:
        IKError: no run converged inside the limits; the message gives the best residual.
        ConfigurationError: bad shapes or tolerances.
    """
    p_d = as_vector(p, "p", 3)
    R_d = matrix_from_euler_zyx(as_vector(euler_zyx, "euler_zyx", 3))
    tol_position = as_positive(tol_position, "tol_position")
    tol_rotation = as_positive(tol_rotation, "tol_rotation")
    margin = as_nonnegative(min_limit_margin, "min_limit_margin")
    if int(max_iterations) < 1:
        raise ConfigurationError(
            f"max_iterations must be >= 1, got {max_iterations!r}",
            name="max_iterations",
            value=max_iterations,
        )
    opts = dict(
        tol_position=tol_position, tol_rotation=tol_rotation, max_iterations=int(max_iterations)
    )

    def acceptable(res: IKResult) -> bool:
        return res.converged and bool(np.all(robot.limit_margin(res.q) >= margin))

    best: IKResult | None = None

    def track(res: IKResult) -> None:
        nonlocal best
        if best is None or (res.position_error + res.rotation_error) < (
            best.position_error + best.rotation_error
        ):
            best = res

    if q0 is not None:
        res = solve_ik(robot, p_d, R_d, as_vector(q0, "q0", robot.nq), **opts)
        if acceptable(res):
            return res.q
        track(res)
        tried = 1
    else:
        preferred = [robot.q_home]
        aimed = _aimed_home(robot, p_d)
        if aimed is not None:
            preferred.insert(0, aimed)
        for s in preferred:
            res = solve_ik(robot, p_d, R_d, s, **opts)
            if acceptable(res):
                return res.q
            track(res)
        span = np.where(np.isfinite(robot.q_max - robot.q_min), robot.q_max - robot.q_min, 1.0)
        found: list[np.ndarray] = []
        seeds = _random_seeds(robot, int(n_random_seeds), seed)
        for s in seeds:
            res = solve_ik(robot, p_d, R_d, s, **opts)
            if acceptable(res):
                found.append(res.q)
            else:
                track(res)
        tried = len(preferred) + len(seeds)
        if found:
            cost = [float(np.sum(((q - robot.q_home) / span) ** 2)) for q in found]
            return found[int(np.argmin(cost))]
    if best is None:  # only possible with n_random_seeds = 0 and converged-but-too-close runs
        raise IKError(f"inverse kinematics found no posture for p = {p_d.tolist()} m")
    raise IKError(
        f"inverse kinematics failed for p = {p_d.tolist()} m, euler_zyx = "
        f"{np.asarray(euler_zyx, dtype=float).tolist()} rad after {tried} start posture(s): best "
        f"residual {best.position_error:.3g} m / {best.rotation_error:.3g} rad at q = "
        f"{best.q.tolist()} (tolerances {tol_position:g} m / {tol_rotation:g} rad, "
        f"limit margin >= {margin:g} rad)"
    )
