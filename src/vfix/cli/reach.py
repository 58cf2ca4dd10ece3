"""``vfix reach``: can a robot reach a scenario's manifolds? Margins per manifold, in seconds."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["add_parser", "load_robot", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``reach`` subcommand."""
    p = sub.add_parser(
        "reach",
        help="check that a robot reaches a scenario's manifolds (IK margins, on a time budget)",
        description=(
            "Sample the scenario's start pose and its manifolds (along each curve, over each "
            "surface, with the manifold's orientation reference), solve the inverse kinematics "
            "of ROBOT at every sample within the time budget and print the margins per "
            "manifold: smallest σ_min(J), joint-limit margin and reach margin. A progress line "
            "goes to stderr. Exit status 0 if every sample was reached, 1 if some were "
            "unreachable or not tried (budget spent). A built-in --robot is mounted as "
            "`vfix run --robot` mounts it (the scenario's [for_robot.NAME] tables: "
            "base_position, base_rpy). docs/robot.md, 'Reachability'."
        ),
    )
    p.add_argument("scenario", help="built-in scenario name or path to a .toml file")
    p.add_argument(
        "--robot",
        default=None,
        help="a built-in arm (vfix6, vfix7; with the scenario's [for_robot.NAME] mount, as "
        "vfix run --robot) or a URDF/MJCF file (default: the scenario's robot)",
    )
    p.add_argument("--tcp-frame", default="tcp", help="TCP frame of a --robot file (default tcp)")
    p.add_argument(
        "--budget", type=float, default=10.0, help="overall time budget [s] (default 10)"
    )
    p.add_argument(
        "--sample-budget",
        type=float,
        default=0.05,
        help="time budget per sample [s] (default 0.05)",
    )
    p.add_argument(
        "--density", type=int, default=1, help="sample multiplier (72 per curve, 13x13 per surface)"
    )
    p.add_argument(
        "--extent",
        type=float,
        default=0.15,
        help="half-width in θ of the window on unbounded surfaces (default 0.15)",
    )
    p.add_argument("--json", type=Path, default=None, help="also write the table as JSON here")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def load_robot(spec: str, tcp_frame: str = "tcp") -> Any:
    """A :class:`vfix.robot.Robot` from a built-in arm name (unmounted: ``vfix reach`` mounts a
    built-in arm through the scenario, :func:`vfix.scenarios.reach.robot_document`) or a URDF
    (``.urdf``) / MJCF file."""
    from vfix.errors import ConfigurationError
    from vfix.robot import Robot
    from vfix.robot.builtin import BUILTIN_ARMS, builtin_arm

    if spec in BUILTIN_ARMS:
        arm = builtin_arm(spec)
        return Robot.from_urdf(
            arm.description_path,
            tcp_frame=arm.tcp_frame,
            sensor_frame=arm.sensor_frame,
            q_home=arm.q_home,
        )
    path = Path(spec)
    if not path.is_file():
        raise ConfigurationError(
            f"--robot {spec!r} is neither a built-in arm ({', '.join(BUILTIN_ARMS)}) nor a file",
            name="robot",
            value=spec,
        )
    load = Robot.from_urdf if path.suffix.lower() == ".urdf" else Robot.from_mjcf
    return load(path, tcp_frame=tcp_frame)


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def run(args: argparse.Namespace) -> int:
    """Run ``vfix reach``; returns the exit code."""
    from vfix.robot.builtin import BUILTIN_ARMS
    from vfix.scenarios.reach import reach_scenario, robot_document
    from vfix.scenarios.scenario import load_scenario

    sc = load_scenario(args.scenario)
    mount: dict[str, Any] = {}
    if args.robot is None or args.robot in BUILTIN_ARMS:
        # the robot `vfix run [--robot NAME]` builds: the scenario's mount for that arm
        robot, name = None, args.robot
        table = robot_document(sc, name).get("robot", {})
        for key in ("base_position", "base_rpy"):
            if isinstance(table, dict) and table.get(key) is not None:
                mount[key] = [float(v) for v in table[key]]
    else:
        robot, name = load_robot(args.robot, args.tcp_frame), None
    report = reach_scenario(
        sc,
        robot,
        budget=args.budget,
        sample_budget=args.sample_budget,
        density=args.density,
        extent=args.extent,
        progress=not args.quiet,
        robot_name=name,
    )
    who = args.robot or "the scenario's robot"
    where = "".join(f", {key} = {value}" for key, value in mount.items())
    print(f"vfix reach {sc.name} ({who}{where})")
    print(report.table())
    if args.json is not None:
        rows = [
            {k: (_finite(v) if isinstance(v, float) else v) for k, v in g._asdict().items()}
            for g in report.groups
        ]
        doc = {
            "scenario": sc.name,
            "robot": who,
            "base_position": mount.get("base_position"),
            "base_rpy": mount.get("base_rpy"),
            "elapsed_s": report.elapsed,
            "budget_s": _finite(report.budget),
            "complete": report.complete,
            "reach_radius_m": report.reach_radius,
            "reach_bound_m": report.reach_bound,
            "groups": rows,
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(doc, indent=2) + "\n")
    if len(report.unreachable) or not report.complete:
        print(
            f"vfix reach: {len(report.unreachable)} sample(s) unreachable, "
            f"{len(report.not_tried)} not tried",
            file=sys.stderr,
        )
        return 1
    return 0
