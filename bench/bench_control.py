"""Benchmark: one control sample of every law (median / p99 in µs), next to its parts.

Run: ``python bench/bench_control.py [--samples N] [--rounds R]``

Each law is reset on its manifold and then stepped along a slow joint-space wiggle (so the
warm-started projections do real work) with a constant operator wrench. ``step`` includes the
robot pass and the coordinate update. The parts are timed on the same samples:

* ``robot``: the robot pass the law's hot path makes (``Robot._pass_into``: the full
  ``computeAllTerms`` pass for the dynamic laws, the compiled forward kinematics for the
  kinematic laws and the admittance law), into the same kind of persistent buffer;
* ``coords``: the coordinates' internal update (``_update_into``) on the law's own inputs;
* ``law+glue`` = step − robot − coords: references, position/orientation law, feedback, the
  law kernel and the Python around the calls (the fused laws make all of it one kernel call,
  so the split is indicative only).

Per-sample I/O of the same laws (own rows, same rounds): ``sensor`` = ``step_sensor`` on a twin
controller (the sensor-frame wrench converted inside the sample) against ``conv+step`` =
``Robot.wrench_sensor_to_world_tcp`` then ``step`` (the reference row ``wrench conversion`` is
the conversion alone); ``tel()`` = the ``telemetry()`` dict, ``tel_into`` = ``telemetry_into``
into a preallocated row.

The machine's speed drifts (other jobs, frequency scaling), so all rows are measured
interleaved: ``R`` rounds, each timing every row for N/R samples. Medians and p99 are over all
samples; ``best`` is the lowest per-round median (the figure of a quiet machine). The reference
rows at the top are the public ``Robot.compute`` / ``compute_kinematics`` and the raw Pinocchio
calls they stand on ("floor"), measured in the same rounds.

7 joints (issue 13): the four manifold laws' ``step`` on the built-in 7-joint arm ``vfix7``,
mounted where the paper scenarios mount it for ``--robot vfix7`` (so the same paraboloid and
circle, the same σ_r), next to the Pinocchio floor of the same arm, in the same rounds
(``--no-arm7`` leaves them out). The last table gives every law's step / floor ratio (the
dynamic laws over the full-pass floor, the kinematic ones over the kinematics floor) for 6 and
for 7 joints, and their quotient ``7/6`` (issue 13's target: 1). Two more rows split the
dynamic law's cost by its friction stage (:data:`FRICTION_VARIANTS`): on 7 joints the default
stage adds two null-space resolutions per sample (q̇_r, and the observer's self-motion
admittance) that a 6-joint arm, which has no null space, does not make.
"""

from __future__ import annotations

import argparse
import gc
import math
import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from vfix.control import (
    AdmittanceController,
    DynamicPFC,
    DynamicSFC,
    FrictionCompensation,
    KinematicPFC,
    KinematicSFC,
)
from vfix.geometry import Circle, Paraboloid
from vfix.robot import Robot

SIG = np.array([0.0, math.pi / 4, math.pi - 0.1])
DT = 1e-3
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
WARMUP = 200


def _time_block(fn: Callable[[int], object], start: int, n: int) -> np.ndarray:
    ts = np.empty(n)
    clock = time.perf_counter_ns
    gc.disable()
    try:
        for j in range(n):
            i = start + j
            t0 = clock()
            fn(i)
            ts[j] = clock() - t0
    finally:
        gc.enable()
    return ts / 1e3


class Row:
    """One timed callable with its samples of all rounds."""

    def __init__(self, name: str, fn: Callable[[int], object]) -> None:
        self.name = name
        self.fn = fn
        self.samples: list[np.ndarray] = []

    def run(self, start: int, n: int) -> None:
        self.samples.append(_time_block(self.fn, start, n))

    @property
    def all(self) -> np.ndarray:
        return np.concatenate(self.samples)

    def median(self) -> float:
        return float(np.median(self.all))

    def p99(self) -> float:
        return float(np.percentile(self.all, 99))

    def best(self) -> float:
        return float(min(np.median(s) for s in self.samples))


def _unique_floors(arm7: list) -> list:
    out: list = []
    for _n, _s, floor in arm7:
        if all(floor is not f for f in out):
            out.append(floor)
    return out


def _trajectory(q0: np.ndarray, wiggle: np.ndarray, total: int) -> list:
    """(q, q̇) per sample [rad, rad/s]: a 0.5 Hz joint wiggle about ``q0`` for the warm-up and
    ``total`` timed samples (one more for the last sample's successor)."""
    out = []
    for i in range(WARMUP + total + 1):
        s = 2 * math.pi * 0.5 * i * DT
        out.append((q0 + wiggle * math.sin(s), wiggle * math.pi * math.cos(s)))
    return out


def _floor_passes(robot: Robot, traj: list) -> tuple:
    """The Pinocchio floor of a law step on ``robot``: (full pass for the dynamic laws —
    computeAllTerms, TCP placement, J, classical acceleration; kinematic pass — J only), each
    ``f(i)`` on sample i of ``traj``."""
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.tcp_frame)

    def floor_full(i: int) -> None:
        q, dq = traj[i]
        pin.computeAllTerms(model, data, q, dq)
        pin.updateFramePlacement(model, data, fid)
        pin.getFrameJacobian(model, data, fid, LWA)
        pin.getFrameClassicalAcceleration(model, data, fid, LWA)

    def floor_kin(i: int) -> None:
        pin.computeJointJacobians(model, data, traj[i][0])
        pin.updateFramePlacement(model, data, fid)
        pin.getFrameJacobian(model, data, fid, LWA)

    return floor_full, floor_kin


#: The dynamic law's friction stage in three settings (docs/equations.md, "Friction"), for the
#: rows that split its cost: the default (feedforward at the reference q̇_r, the observer on),
#: without the observer (no adapted level; on 7 joints no self-motion admittance), and the
#: printed law (model friction at the measured q̇ inside n: no q̇_r, no observer).
FRICTION_VARIANTS = (
    ("dynamic SFC, no observer", FrictionCompensation(observer_gain=0.0, coulomb_gain=0.0)),
    ("dynamic SFC, printed friction", FrictionCompensation.paper()),
)


def _arm7_rows(surface: Paraboloid, circle: Circle, w: np.ndarray, total: int) -> list:
    """(law name, step row, floor row) of the four manifold laws on the mounted vfix7."""
    from vfix.scenarios.robots import mounted_description

    path = mounted_description("vfix7", [1.274, -0.424, 0.5], [0.0, 0.0, 3 * math.pi / 4])
    arm = Robot.builtin(name="vfix7")  # frames and ready posture of the unmounted arm
    robot = Robot.from_urdf(
        path, tcp_frame=arm.tcp_frame, sensor_frame=arm.sensor_frame, q_home=arm.q_home
    )
    q_s = robot.inverse_kinematics(surface.point_at(np.array([0.02, -0.01])), SIG, q0=arm.q_home)
    q_p = robot.inverse_kinematics(circle.point_at(0.4), SIG, q0=arm.q_home)
    wiggle = 0.002 * np.array([1.0, -0.7, 0.5, 0.3, -0.4, 0.6, -0.5])

    traj_s, traj_p = _trajectory(q_s, wiggle, total), _trajectory(q_p, wiggle, total)
    floor_full, floor_kin = _floor_passes(robot, traj_p)
    full = Row("Pinocchio floor, full pass (7 joints)", floor_full)
    kin = Row("Pinocchio floor, kinematics (7 joints)", floor_kin)
    makers = [
        ("dynamic SFC (soft/soft)", DynamicSFC, surface, traj_s, full),
        ("kinematic SFC (hard/hard)", KinematicSFC, surface, traj_s, kin),
        ("dynamic PFC (soft/soft)", DynamicPFC, circle, traj_p, full),
        ("kinematic PFC (hard/hard)", KinematicPFC, circle, traj_p, kin),
    ]
    makers += [(name, DynamicSFC, surface, traj_s, full) for name, _fc in FRICTION_VARIANTS]
    friction = dict(FRICTION_VARIANTS)
    rows = []
    for name, cls, manifold, traj, floor in makers:
        options = {"friction_compensation": friction[name]} if name in friction else {}
        ctl = cls(robot, manifold, **options)
        ctl.reset(*traj[0], 0.0)
        step = Row(
            f"{name}, 7 joints", lambda i, c=ctl, st=traj: c.step(st[i][0], st[i][1], w, i * DT)
        )
        rows.append((name, step, floor))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=6000, help="samples per row")
    parser.add_argument("--rounds", type=int, default=12, help="interleaved rounds")
    parser.add_argument("--no-arm7", action="store_true", help="leave out the 7-joint rows")
    args = parser.parse_args()
    rounds = max(1, args.rounds)
    per = max(1, args.samples // rounds)
    total = per * rounds

    robot = Robot.builtin()
    surface = Paraboloid.paper()
    circle = Circle([0.83, 0.0, 0.9], 0.15, orientation=SIG)
    q_s = robot.inverse_kinematics(surface.point_at(np.array([0.02, -0.01])), SIG)
    q_p = robot.inverse_kinematics(circle.point_at(0.4), SIG)
    w = np.array([3.0, -2.0, 5.0, 0.1, -0.2, 0.05])
    wiggle = 0.002 * np.array([1.0, -0.7, 0.5, 0.3, -0.4, 0.6])

    traj_s, traj_p = _trajectory(q_s, wiggle, total), _trajectory(q_p, wiggle, total)

    # ---- reference rows: public Robot calls and the raw Pinocchio floor
    floor_full, floor_kin = _floor_passes(robot, traj_p)

    w_sensor = robot.wrench_world_tcp_to_sensor(traj_p[0][0], w)
    refs = [
        Row("Pinocchio floor, full pass", floor_full),
        Row("Pinocchio floor, kinematics", floor_kin),
        Row("Robot.compute", lambda i, st=traj_p: robot.compute(*st[i])),
        Row("Robot.compute_kinematics", lambda i, st=traj_p: robot.compute_kinematics(st[i][0])),
        Row(
            "wrench conversion",
            lambda i, st=traj_p: robot.wrench_sensor_to_world_tcp(st[i][0], w_sensor),
        ),
    ]

    # ---- the laws, each with its parts
    makers = [
        ("dynamic SFC (soft/soft)", lambda: DynamicSFC(robot, surface), traj_s),
        ("kinematic SFC (hard/hard)", lambda: KinematicSFC(robot, surface), traj_s),
        ("dynamic PFC (soft/soft)", lambda: DynamicPFC(robot, circle), traj_p),
        ("kinematic PFC (hard/hard)", lambda: KinematicPFC(robot, circle), traj_p),
        (
            "kinematic PFC, analytic J_a",
            lambda: KinematicPFC(robot, circle, orientation_jacobian="analytic"),
            traj_p,
        ),
        ("admittance", lambda: AdmittanceController(robot), traj_p),
    ]
    makers += [
        (name, lambda fc=fc: DynamicSFC(robot, surface, friction_compensation=fc), traj_s)
        for name, fc in FRICTION_VARIANTS
    ]
    laws: list[tuple[Row, Row, Row | None]] = []
    io_rows: list[tuple[str, Row, Row, Row, Row]] = []
    for name, make, traj in makers:
        ctl, twin, conv = make(), make(), make()
        for c in (ctl, twin, conv):
            c.reset(*traj[0], 0.0)
        step = Row(name, lambda i, c=ctl, st=traj: c.step(st[i][0], st[i][1], w, i * DT))
        sensor = Row(
            "sensor",
            lambda i, c=twin, st=traj: c.step_sensor(st[i][0], st[i][1], w_sensor, i * DT),
        )
        conv_step = Row(
            "conv+step",
            lambda i, c=conv, st=traj: c.step(
                st[i][0], st[i][1], robot.wrench_sensor_to_world_tcp(st[i][0], w_sensor), i * DT
            ),
        )
        row = np.empty(sum(math.prod(shape) for _k, shape, _c in ctl.telemetry_spec()))
        tel = Row("tel()", lambda i, c=ctl: c.telemetry())
        tel_into = Row("tel_into", lambda i, c=ctl, r=row: c.telemetry_into(r))
        io_rows.append((name, sensor, conv_step, tel, tel_into))
        full = bool(getattr(ctl, "dynamic", False))  # admittance: kinematic pass
        buf = np.empty(1, dtype=robot.state_dtype)
        rob = Row("robot", lambda i, b=buf, f=full, st=traj: robot._pass_into(*st[i], b, f))
        coords = getattr(ctl, "coordinates", None)
        crow = None
        if coords is not None and ctl._fast is not None:
            # the law's own inputs, recorded once (a copy of the coordinates keeps the law's
            # warm start untouched)
            import copy

            cc = copy.deepcopy(coords)
            ins = []
            for qq, dd in traj:
                rs = robot.compute(qq, dd)
                ins.append((rs.p.copy(), rs.J @ dd, rs.J.copy(), rs.Jdot_qdot.copy()))
            cbuf = ctl._wsr["coords"].copy()  # a coordinates record (1,) like the law's own
            crow = Row(
                "coords", lambda i, c=cc, a=ins, b=cbuf: c._update_into(*a[i], b)
            )  # fmt: skip
        laws.append((step, rob, crow))

    arm7 = [] if args.no_arm7 else _arm7_rows(surface, circle, w, total)
    rows = refs + [r for trio in laws for r in trio if r is not None]
    rows += [r for five in io_rows for r in five[1:]]
    rows += [r for _n, step7, floor7 in arm7 for r in (step7,)] + _unique_floors(arm7)
    for r in rows:  # warm-up: numba dispatch, caches
        _time_block(r.fn, 0, WARMUP)
    for k in range(rounds):
        for r in rows:
            r.run(WARMUP + k * per, per)

    print(
        f"one control sample: {total} samples per row in {rounds} interleaved rounds (µs; "
        "best = lowest round median)"
    )
    hdr = (
        f"{'row':30s} {'median':>7s} {'p99':>7s} {'p99/med':>8s} {'best':>6s} "
        f"{'robot':>6s} {'coords':>7s} {'law+glue':>9s}"
    )
    print(hdr)
    print("-" * len(hdr))
    for r in refs:
        print(
            f"{r.name:30s} {r.median():7.1f} {r.p99():7.1f} {r.p99() / r.median():8.2f} "
            f"{r.best():6.1f}"
        )
    print("-" * len(hdr))
    for step, rob, crow in laws:
        med, p99 = step.median(), step.p99()
        c_med = crow.median() if crow is not None else 0.0
        print(
            f"{step.name:30s} {med:7.1f} {p99:7.1f} {p99 / med:8.2f} {step.best():6.1f} "
            f"{rob.median():6.1f} {c_med:7.1f} {med - rob.median() - c_med:9.1f}"
        )
    print()
    print("per-sample I/O (µs, median / p99)")
    hdr = f"{'row':30s} {'sensor':>13s} {'conv+step':>13s} {'tel()':>13s} {'tel_into':>13s}"
    print(hdr)
    print("-" * len(hdr))
    for name, *cols in io_rows:
        cells = " ".join(f"{c.median():6.1f}/{c.p99():6.1f}" for c in cols)
        print(f"{name:30s} {cells}")
    if arm7:
        floors6 = {"full": refs[0], "kin": refs[1]}
        steps6 = {step.name: step for step, _r, _c in laws}
        print()
        print(
            "law step / Pinocchio floor of the same arm (median µs; 6 joints vfix6, 7 joints vfix7)"
        )
        hdr = (
            f"{'law':28s} {'step6':>7s} {'floor6':>7s} {'ratio6':>7s} "
            f"{'step7':>7s} {'floor7':>7s} {'ratio7':>7s} {'7/6':>6s}"
        )
        print(hdr)
        print("-" * len(hdr))
        for name, step7, floor7 in arm7:
            s6 = steps6[name]
            f6 = floors6["full" if name.startswith("dynamic") else "kin"]
            r6 = s6.median() / f6.median()
            r7 = step7.median() / floor7.median()
            print(
                f"{name:28s} {s6.median():7.1f} {f6.median():7.1f} {r6:7.2f} "
                f"{step7.median():7.1f} {floor7.median():7.1f} {r7:7.2f} {r7 / r6:6.2f}"
            )


if __name__ == "__main__":
    main()
