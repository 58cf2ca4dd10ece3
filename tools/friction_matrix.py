"""Hard fixtures with the dynamic (torque) laws under plant friction ×0 … ×2 of the model's.

Issue 10, item 2. Each case is a hand-guided run on the MuJoCo plant (real stiction: MuJoCo's
friction loss) with the controller's own smooth friction model unchanged; the plant's viscous
and Coulomb coefficients are the model's times ``scale`` (``scale = 0``: ``[plant] friction =
false``). Measured from the plant log with independent geometry (``closest_point`` of the
manifold on ``p_tcp``): the maximum distance of the TCP from the manifold and, for hard
orientation, the maximum angle between the TCP orientation and σ_r.

Cases (operator: a hand spring-damper K_h = 400 N/m, D_h = 25 N s/m, ‖f‖ <= 60 N, pulling the
tool through waypoints on the manifold at <= 0.2 m/s, plus a 40 N push along the normal):

* ``circle``: hard circle r = 0.15 m, dynamic PFC, a ¾ turn (7 s), push 1.5–3.0 s;
* ``spline``: a hard closed cubic spline (r = 0.15 ± 0.02 m, 8 points), dynamic PFC, ¾ turn;
* ``surface``: a hard 5 × 5 bicubic B-spline patch, dynamic SFC, a loop of waypoints.

Usage::

    python tools/friction_matrix.py              # all cases × scales 0, 0.5, 1, 2
    python tools/friction_matrix.py --cases circle --scales 1 2
    python tools/friction_matrix.py --paper      # the printed law, for comparison
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from vfix.control import FrictionCompensation
from vfix.fixtures import GuidanceFixture
from vfix.geometry import Circle
from vfix.geometry.rotations import matrix_from_euler_zyx
from vfix.robot import Robot
from vfix.scenarios.setups import (
    CENTER,
    bspline_patch,
    closed_spline,
    distances,
    friction_plant,
    hand_and_push,
)
from vfix.sim import run

E = np.array([0.0, math.pi / 4, math.pi - 0.1])


def build_case(name: str, duration_scale: float = 1.0):  # type: ignore[no-untyped-def]
    """(manifold, waypoints θ (N, k), segment durations [s], normalized, push window)."""
    s = duration_scale
    if name == "circle":
        m = Circle(CENTER, 0.15, orientation=E)
        return m, [[0.0], [1.5 * math.pi]], [7.0 * s], False, (1.5 * s, 1.5 * s)
    if name == "spline":
        m = closed_spline(CENTER)
        return m, [[0.0], [0.75]], [7.0 * s], True, (1.5 * s, 1.5 * s)
    if name == "surface":
        m = bspline_patch()
        th = [[0.5, 0.5], [0.8, 0.5], [0.8, 0.8], [0.3, 0.7], [0.5, 0.5]]
        return m, th, [1.4 * s, 1.4 * s, 2.2 * s, 1.3 * s], False, (1.5 * s, 1.5 * s)
    raise SystemExit(f"unknown case {name!r} (circle, spline, surface)")


def run_case(name: str, scale: float, duration_scale: float = 1.0, **fixture_kw):  # type: ignore[no-untyped-def]
    """One run; returns a dict of plant-measured figures."""
    robot = Robot.builtin()
    m, theta, durs, normalized, (push_t0, push_len) = build_case(name, duration_scale)
    fx = GuidanceFixture(m, level="hard", law="dynamic", orientation="hard", **fixture_kw)
    ctrl = fx.controller(robot, supervisor=False)  # the bare law under friction mismatch
    plant = friction_plant(robot, scale, seed=1)
    operator, traj = hand_and_push(m, theta, durs, normalized=normalized, push=(push_t0, push_len))
    plant.reset(robot.inverse_kinematics(traj.evaluate(0.0)[0], E))
    T = 0.2 + float(np.sum(durs)) + 0.3
    t0 = time.perf_counter()
    try:
        log = run(plant, ctrl, operator, T, robot=robot)
        status = "ok"
    except Exception as exc:  # a diverged run is a result here, not a crash of the tool
        log = getattr(exc, "log", None)
        status = f"failed: {type(exc).__name__}: {str(exc)[:80]}"
    wall = time.perf_counter() - t0
    if log is None or len(log.t) == 0:
        return {"case": name, "scale": scale, "status": status}
    R_d = matrix_from_euler_zyx(E)
    cos = [(np.trace(R_d.T @ R) - 1.0) / 2.0 for R in log.R_tcp]
    dist_a = distances(m, log.p_tcp)
    ang_a = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    speed = np.linalg.norm(log.v_tcp, axis=1)
    if status == "ok" and not (np.all(np.isfinite(dist_a)) and dist_a.max() < 0.05):
        status = "diverged"
    return {
        "case": name,
        "scale": scale,
        "status": status,
        "max_dist_mm": 1e3 * float(np.nanmax(dist_a)),
        "max_angle_deg": float(np.nanmax(ang_a)),
        "max_speed": float(speed.max()),
        "max_force": float(np.linalg.norm(log.wrench_true[:, :3], axis=1).max()),
        "peak_tau": float(np.abs(log.tau).max()),
        "travel_m": float(np.sum(np.linalg.norm(np.diff(log.p_tcp, axis=0), axis=1))),
        "wall_s": wall,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", default=["circle", "spline", "surface"])
    ap.add_argument("--scales", nargs="+", type=float, default=[0.0, 0.5, 1.0, 2.0])
    ap.add_argument(
        "--paper",
        action="store_true",
        help="the printed law (FrictionCompensation.paper(): model friction at the measured "
        "joint velocity, no observer) instead of the default friction handling",
    )
    args = ap.parse_args(argv)
    kw = {"friction_compensation": FrictionCompensation.paper()} if args.paper else {}
    hdr = (
        f"{'case':8s} {'friction':>8s} {'max dist':>10s} {'max angle':>10s} {'v max':>7s} "
        f"{'|f| max':>7s} {'|tau| max':>9s} {'travel':>7s}  status"
    )
    print(hdr)
    print("-" * len(hdr))
    worst = 0.0
    for c in args.cases:
        for s in args.scales:
            r = run_case(c, s, **kw)
            if "max_dist_mm" not in r:
                print(f"{c:8s} {s:8.1f} {'-':>10s}  {r['status']}")
                continue
            worst = max(worst, r["max_dist_mm"]) if r["status"] == "ok" else math.inf
            print(
                f"{c:8s} {'off' if s == 0 else f'x{s:g}':>8s} {r['max_dist_mm']:8.4f}mm "
                f"{r['max_angle_deg']:8.4f}° {r['max_speed']:6.3f} {r['max_force']:7.1f} "
                f"{r['peak_tau']:9.1f} {r['travel_m']:6.3f}m  {r['status']}"
            )
            sys.stdout.flush()
    print(f"worst max distance: {worst:.4f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
