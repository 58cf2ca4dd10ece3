"""Measure the end stops from the plant log: a hard helix pushed 40 N along its tangent at an
open end, and a bounded plane pushed out over an edge (issue 10, item 1).

Run from the repository root: ``python tools/measure_ends.py [--duration 2.0]``. Prints, per law
and end behaviour, how far the TCP went past the end (the end plane along the end tangent /
the edge) and its largest distance from the manifold itself (closest point, ends included),
both from the logged TCP position.
"""

from __future__ import annotations

import argparse
import logging
import math

import numpy as np

import vfix
from vfix.geometry import Plane
from vfix.scenarios.setups import helix_end, pushed_run

ORI = [0.0, math.pi / 4, math.pi - 0.1]


def _run(robot, manifold, law, ends, start, direction, duration, force):
    return pushed_run(
        robot, manifold, law, start, direction, duration=duration, force=force, ends=ends
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0, help="simulated time [s]")
    ap.add_argument("--force", type=float, default=40.0, help="push [N]")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    robot = vfix.Robot.builtin()
    helix, p_end, out = helix_end("end")
    start = helix.point_at(float(helix.closest_point(p_end - 0.015 * out).theta))
    print(f"hard helix, {args.force:g} N along the end tangent from 15 mm before the end:")
    for law in ("kinematic", "dynamic"):
        for ends in ("stop", "none"):
            log = _run(robot, helix, law, ends, start, out, args.duration, args.force)
            past = float(np.max((log.p_tcp - p_end) @ out))
            dist = max(float(np.linalg.norm(p - helix.closest_point(p).point)) for p in log.p_tcp)
            print(
                f"  {law:9s} PFC, ends={ends:4s}: {1e3 * past:9.3f} mm past the end, "
                f"max distance from the helix {1e3 * dist:9.3f} mm"
            )
    patch = Plane(
        [0.83, 0.0, 0.85], [0.0, 0.0, 1.0], bounds=[[-0.1, 0.1], [-0.08, 0.08]], u_axis=[1, 0, 0],
        orientation=ORI,
    )  # fmt: skip
    print(f"bounded plane 0.2 x 0.16 m, {args.force:g} N out over the +x edge from 12 mm inside:")
    for law in ("kinematic", "dynamic"):
        log = _run(
            robot, patch, law, "stop", patch.point_at([0.088, 0.0]), [1, 0, 0], args.duration,
            args.force,
        )  # fmt: skip
        over = float(np.max(log.p_tcp[:, 0] - 0.93))
        print(f"  {law:9s} SFC, ends=stop: {1e3 * over:9.3f} mm over the edge")


if __name__ == "__main__":
    main()
