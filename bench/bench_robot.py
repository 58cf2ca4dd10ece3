"""Benchmark of vfix.robot: µs per call of Robot.compute vs the raw Pinocchio floor.

The "Pinocchio floor" is the set of raw Pinocchio calls one control step needs
(``computeAllTerms`` + ``updateFramePlacement`` + ``getFrameJacobian`` +
``getFrameClassicalAcceleration``), without any numpy post-processing. ``Robot.compute`` adds
input checks, the symmetrized D, friction, Euler angles and fresh output arrays.

Run:  python bench/bench_robot.py            (timing table)
      python bench/bench_robot.py --reach    (plus the scene-reachability table)
"""

from __future__ import annotations

import argparse
import math
import timeit
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from vfix.robot import Robot
from vfix.robot.reachability import check_reachability

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def per_call_us(fn: Callable[[], object], number: int, repeat: int = 7) -> float:
    """Best-of-``repeat`` mean time per call in [µs]."""
    fn()
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def timing_table(number: int) -> list[tuple[str, float]]:
    robot = Robot.builtin()
    model = robot.model
    data = model.createData()
    fid = model.getFrameId(robot.tcp_frame)
    rng = np.random.default_rng(0)
    q = np.array(robot.q_home) + rng.uniform(-0.2, 0.2, 6)
    dq = rng.uniform(-1.0, 1.0, 6)
    zero = np.zeros(6)

    def floor() -> None:
        pin.computeAllTerms(model, data, q, dq)
        pin.updateFramePlacement(model, data, fid)
        pin.getFrameJacobian(model, data, fid, LWA)
        pin.getFrameClassicalAcceleration(model, data, fid, LWA)

    def floor_with_reads() -> None:
        pin.computeAllTerms(model, data, q, dq)
        pin.updateFramePlacement(model, data, fid).homogeneous  # noqa: B018 - timed read
        pin.getFrameJacobian(model, data, fid, LWA)
        pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector  # noqa: B018
        data.M.copy()
        data.nle.copy()

    rows = [
        ("pin.computeAllTerms", lambda: pin.computeAllTerms(model, data, q, dq)),
        ("pin.updateFramePlacement", lambda: pin.updateFramePlacement(model, data, fid)),
        ("pin.getFrameJacobian", lambda: pin.getFrameJacobian(model, data, fid, LWA)),
        (
            "pin.getFrameClassicalAcceleration",
            lambda: pin.getFrameClassicalAcceleration(model, data, fid, LWA),
        ),
        ("pin.crba", lambda: pin.crba(model, data, q)),
        ("pin.nonLinearEffects", lambda: pin.nonLinearEffects(model, data, q, dq)),
        ("pin.aba", lambda: pin.aba(model, data, q, dq, zero)),
        ("FLOOR (4 raw calls above)", floor),
        ("FLOOR + reading p,R,J,Jdq,M,nle", floor_with_reads),
        ("Robot.compute", lambda: robot.compute(q, dq)),
        ("Robot.fk", lambda: robot.fk(q)),
        ("Robot.jacobian", lambda: robot.jacobian(q)),
        ("Robot.jdot_qdot", lambda: robot.jdot_qdot(q, dq)),
        ("Robot.analytic_terms", lambda: robot.analytic_terms(q, dq)),
        ("Robot.mass_matrix", lambda: robot.mass_matrix(q)),
        ("Robot.nonlinear_effects", lambda: robot.nonlinear_effects(q, dq)),
        ("Robot.forward_dynamics", lambda: robot.forward_dynamics(q, dq, zero)),
        (
            "Robot.wrench_sensor_to_world_tcp",
            lambda: robot.wrench_sensor_to_world_tcp(q, np.ones(6)),
        ),
    ]
    out = [(name, per_call_us(fn, number)) for name, fn in rows]
    out.append(
        (
            "Robot.inverse_kinematics (no q0)",
            per_call_us(
                lambda: robot.inverse_kinematics(
                    [0.9, 0.1, 0.9], [0.0, math.pi / 4, math.pi - 0.1]
                ),
                number=20,
                repeat=3,
            ),
        )
    )
    return out


def reach_table() -> str:
    robot = Robot.builtin()
    lines = [
        "| scene | samples | reached | min σ_min(J_g) | min limit margin [rad] (deg) | joint |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in check_reachability(robot).items():
        lines.append(
            f"| {name} | {r.n_samples} | {r.n_reached} | {r.min_sigma:.3f} | "
            f"{r.min_margin:.3f} ({math.degrees(r.min_margin):.1f}) | {r.worst_joint} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=20000, help="calls per timing repeat")
    parser.add_argument("--reach", action="store_true", help="also print the reachability table")
    args = parser.parse_args()
    rows = timing_table(args.number)
    width = max(len(n) for n, _ in rows)
    print(f"{'call':<{width}}  µs/call")
    print("-" * (width + 10))
    for name, us in rows:
        print(f"{name:<{width}}  {us:8.2f}")
    if args.reach:
        print()
        print(reach_table())


if __name__ == "__main__":
    main()
