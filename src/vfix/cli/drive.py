"""``vfix drive``: a scenario's fixture on a robot in real time — the simulated plant, a UR or a
Franka (:mod:`vfix.drivers`, docs/hardware.md).

    vfix drive paper-ex4 --robot sim --duration 10          # rehearse in real time
    vfix drive paper-ex4 --robot ur:192.168.1.10 --dry-run  # connect, read, never command
    vfix drive table1-static-hard-path-dynamic --robot franka:172.16.0.2 --enable-motion

Order: parse the robot → build the scenario at the robot's period (a UR at 500 Hz builds the
law with dt = 2 ms) → refuse hardware motion without ``--enable-motion`` → connect → start-up
checks (limits read from the robot, F/T bias, pose near the scenario's start) → the real-time
runner with the safety layer and the supervisor → ``OUT/log.npz`` (the ``vfix run`` format),
``OUT/realtime.json`` (period and loop-time statistics, missed deadlines, OS settings,
start-up checks, safety-layer counts, faults) and ``OUT/metrics.json``.

Exit codes: 0 ran its duration, 2 refused before any motion (bad option, a failed start-up
check, no ``--enable-motion``, a missing extra), 3 stopped by a fault (safe stop), 130
Ctrl-C, 143 SIGTERM.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError, VfixError
from vfix.report.metrics import json_ready

__all__ = ["add_parser", "drive", "parse_robot", "run"]

ROBOTS = {
    "ur": ("vfix.drivers.ur", "URAdapter", "ur"),
    "franka": ("vfix.drivers.franka", "FrankaAdapter", "franka"),
}
"""``--robot`` prefix -> (module, class, extra) of the vendor adapter (imported when named)."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``drive`` subcommand."""
    p = sub.add_parser(
        "drive",
        help="run a scenario's fixture on a robot in real time (sim, UR, Franka)",
        description=(
            "Run a scenario's fixture in real time on the simulated plant (--robot sim, paced "
            "to the wall clock) or on a robot (--robot ur:ADDRESS, franka:ADDRESS; extras "
            "vfix[ur], vfix[franka]). Hardware moves only with --enable-motion, after the "
            "start-up checks; --dry-run connects and reads without commanding. Writes "
            "OUT/log.npz, OUT/realtime.json and OUT/metrics.json. docs/hardware.md."
        ),
    )
    p.add_argument("scenario", help="built-in scenario name or path to a .toml file")
    p.add_argument("--robot", default="sim", help="sim | ur:ADDRESS | franka:ADDRESS (default sim)")
    p.add_argument("--dry-run", action="store_true", help="connect and read, never command")
    p.add_argument("--enable-motion", action="store_true", help="allow a hardware robot to move")
    p.add_argument("--duration", type=float, default=None, help="run time [s] (default: file's)")
    p.add_argument("--out", default=None, help="output directory (default out/drive-<name>)")
    p.add_argument("--force", action="store_true", help="replace a previous run in --out")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the file's)")
    p.add_argument(
        "--arm",
        default=None,
        metavar="NAME",
        help="the model's built-in arm instead of the file's (vfix6, vfix7: Franka-class)",
    )
    p.add_argument(
        "--period",
        type=float,
        default=None,
        help="sim only: the control period [s] (default: the scenario's dt; 0.002 = UR-like)",
    )
    p.add_argument("--cpu", type=int, default=None, help="pin the loop to this CPU")
    p.add_argument(
        "--fifo", type=int, default=None, metavar="PRIORITY", help="SCHED_FIFO priority 1..99"
    )
    p.add_argument(
        "--max-missed",
        type=int,
        default=None,
        help="missed periods in a row that stop the run (default: 20 ms of periods)",
    )
    p.add_argument(
        "--no-warm-up",
        action="store_true",
        help="skip the unpaced simulated run that loads every code path before the clock starts",
    )
    p.add_argument(
        "--workspace",
        type=float,
        nargs=6,
        default=None,
        metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
        help="TCP box [m], world: leaving it stops the run",
    )


def parse_robot(spec: str) -> tuple[str, str | None]:
    """``"sim"`` -> ("sim", None); ``"ur:ADDR"`` / ``"franka:ADDR"`` -> (kind, address).

    Raises:
        ConfigurationError: anything else, or a missing address.
    """
    text = str(spec).strip()
    if text == "sim":
        return "sim", None
    kind, sep, address = text.partition(":")
    if kind in ROBOTS and sep and address:
        return kind, address
    raise ConfigurationError(
        f"--robot must be sim, ur:ADDRESS or franka:ADDRESS, got {spec!r}",
        name="--robot",
        value=spec,
    )


def _vendor_adapter(kind: str, address: str, robot_model: Any) -> Any:
    import importlib

    module, cls, extra = ROBOTS[kind]
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        from vfix.errors import MissingDependency

        raise MissingDependency(
            f"--robot {kind}: the adapter {module} is not available ({exc}); install the extra: "
            f"pip install 'vfix[{extra}]'"
        ) from exc
    adapter = getattr(mod, cls)
    if kind == "franka":
        return adapter(address, model=robot_model)
    return adapter(address)


def _vendor_period(kind: str) -> float:
    """The vendor's fixed period [s] (Franka 1 kHz, UR e-Series 500 Hz)."""
    return 0.001 if kind == "franka" else 0.002


def drive(
    scenario: str,
    robot: str = "sim",
    *,
    dry_run: bool = False,
    enable_motion: bool = False,
    duration: float | None = None,
    out: str | Path | None = None,
    force: bool = False,
    seed: int | None = None,
    period: float | None = None,
    cpu: int | None = None,
    fifo: int | None = None,
    max_missed: int | None = None,
    workspace: Any = None,
    arm: str | None = None,
    warm_up: bool = True,
    printer: Any = print,
) -> tuple[Any, Path]:
    """Run ``scenario`` on ``robot`` in real time (module docstring) and write its outputs.

    Returns:
        (the :class:`vfix.drivers.runner.RealtimeResult`, the output directory).

    Raises:
        VfixError: refused before any motion (nothing moved; the output is not written), or a
            fault of the controller; KeyboardInterrupt / Terminated after the safe stop.
    """
    from vfix.drivers.contract import CommandKind, JointLimits, RobotReading
    from vfix.drivers.runner import RealtimeConfig, run_realtime
    from vfix.drivers.safety import (
        SafetyLayer,
        SafetyLimits,
        require_motion,
        startup_checks,
        supervised,
    )
    from vfix.scenarios import load_scenario
    from vfix.scenarios.outputs import OutputDir

    kind, address = parse_robot(robot)
    if period is not None and kind != "sim":
        raise ConfigurationError(
            f"--period is for --robot sim; {kind} runs at its own period "
            f"({_vendor_period(kind) * 1e3:g} ms)",
            name="--period",
            value=period,
        )
    limits = SafetyLimits(workspace=None if workspace is None else (workspace[:3], workspace[3:]))
    sc = load_scenario(scenario)
    dt = period if kind == "sim" else _vendor_period(kind)
    if dt is not None:
        if not (isinstance(dt, int | float) and 1e-4 <= dt <= 0.1):
            raise ConfigurationError(
                f"--period must be in [0.0001, 0.1] s, got {dt!r}", name="--period", value=dt
            )
        sc = copy.copy(sc)
        sc.data = copy.deepcopy(sc.data)
        sc.data.setdefault("plant", {})["dt"] = float(dt)
    built = sc.build(seed=seed, robot=arm)
    run_time = float(built.duration if duration is None else duration)
    if warm_up:
        _warm_up(sc, seed, arm, run_time, printer)
    if kind == "sim":
        from vfix.drivers.sim import SimRobot

        iface = SimRobot(built.plant, built.robot, built.operator)
    else:
        iface = _vendor_adapter(kind, str(address), built.robot)
    require_motion(iface, enable_motion, dry_run)
    controller = supervised(built)
    command = CommandKind.of(controller.command_mode)
    target = OutputDir(out if out is not None else Path("out") / f"drive-{sc.name}", force=force)
    target.prepare()
    try:
        iface.connect()
        try:
            reading = RobotReading.zeros(iface.n_joints)
            iface.wait_and_read(reading)
            merged, checks = startup_checks(
                iface,
                reading,
                q_start=built.q0,
                model_limits=JointLimits.of_robot(built.robot),
                limits=limits,
            )
            safety = SafetyLayer(limits, merged, command, iface.period, robot=built.robot)
            on_sample = None
            if dry_run:
                unit = "rad/s" if command is CommandKind.VELOCITY else "N m"

                def on_sample(k: int, r: Any, cmd: np.ndarray) -> None:
                    printer(
                        f"dry run t={r.t:8.3f} s  would command {command.value} "
                        f"[{unit}] {np.array2string(cmd, precision=4, suppress_small=True)}"
                    )

            config = RealtimeConfig(max_missed_in_a_row=max_missed, cpu=cpu, fifo_priority=fifo)
            result = run_realtime(
                iface,
                controller,
                run_time,
                robot=built.robot,
                safety=safety,
                config=config,
                dry_run=dry_run,
                on_sample=on_sample,
            )
        finally:
            iface.close()
        rt = result.realtime
        rt["startup_checks"] = checks
        rt["safety"] = safety.summary()
        rt["supervisor_events"] = list(getattr(controller, "events", []) or [])[:100]
        rt["dry_run"] = bool(dry_run)
        _write(built, result, target)
    finally:
        target.discard()
    return result, target.final


def _warm_up(sc: Any, seed: int | None, arm: str | None, run_time: float, printer: Any) -> None:
    """Simulate the scenario once, unpaced, on a copy of it: every code path the run will take
    (a law that engages at first contact, an operator's later phase) loads its compiled
    machine code now (20–70 ms each on first use), not inside a real-time period."""
    import logging

    printer(f"vfix drive: warm-up, simulating {sc.name} once unpaced ({run_time:g} s)")
    rehearsal = sc.build(seed=seed, robot=arm)
    rehearsal.duration = run_time
    logging.disable(logging.WARNING)
    try:
        rehearsal.simulate()
    except VfixError as exc:  # the rehearsal is for loading code, its outcome is not judged
        printer(f"vfix drive: warm-up stopped early ({type(exc).__name__}); continuing")
    finally:
        logging.disable(logging.NOTSET)


def _write(built: Any, result: Any, target: Any) -> None:
    from vfix.report.metrics import write_metrics_json

    stage = target.staging
    log = result.log
    log.meta["status"] = result.status
    log.meta["reason"] = result.reason
    log.save(stage)
    metrics: dict[str, Any] = {}
    if len(log):
        try:
            from vfix.report.summary import summarize

            metrics = summarize(built, log)
        except Exception as exc:  # the summary of a short or stopped run is best effort
            metrics = {"summary_error": f"{type(exc).__name__}: {exc}"}
    rt = result.realtime
    metrics.update(
        status=result.status,
        reason=result.reason,
        driver=log.meta.get("driver"),
        dry_run=bool(log.meta.get("dry_run")),
        missed_periods=rt.get("missed_periods"),
        period_p99_us=rt.get("period_us", {}).get("p99"),
        loop_p99_us=rt.get("loop_us", {}).get("p99"),
    )
    write_metrics_json(stage / "metrics.json", metrics)
    (stage / "realtime.json").write_text(
        json.dumps(json_ready(rt), indent=2, sort_keys=True, allow_nan=False) + "\n"
    )
    target.commit()


def _fmt_us(d: dict[str, Any] | None) -> str:
    if not d or d.get("p50") is None:
        return "-"
    return " / ".join(f"{d[k]:.0f}" for k in ("p50", "p99", "p99_9", "max"))


def run(args: argparse.Namespace) -> int:
    """``vfix drive``: returns the exit code (module docstring)."""
    from vfix.cli.run import EXIT_FAILED, EXIT_REFUSED, exit_code, sigterm_raises

    t0 = time.perf_counter()
    try:
        with sigterm_raises():
            result, out = drive(
                args.scenario,
                args.robot,
                dry_run=args.dry_run,
                enable_motion=args.enable_motion,
                duration=args.duration,
                out=args.out,
                force=args.force,
                seed=args.seed,
                period=args.period,
                cpu=args.cpu,
                fifo=args.fifo,
                max_missed=args.max_missed,
                workspace=args.workspace,
                arm=args.arm,
                warm_up=not args.no_warm_up,
            )
    except VfixError as exc:
        print(f"vfix drive: error: {exc}", file=sys.stderr)
        return EXIT_REFUSED if getattr(exc, "log", None) is None else EXIT_FAILED
    except BaseException as exc:
        from vfix.cli.run import Terminated

        if not isinstance(exc, KeyboardInterrupt | Terminated):
            raise
        print(f"vfix drive: interrupted ({type(exc).__name__}); robot stopped", file=sys.stderr)
        return exit_code(exc=exc)
    rt = result.realtime
    rows = [
        ("status", result.status + (f" ({result.reason})" if result.reason else "")),
        ("robot", str(rt.get("robot", {}).get("name"))),
        ("samples", str(len(result.log))),
        ("period [ms]", f"{rt['period_s'] * 1e3:g}"),
        ("period p50/p99/p99.9/max [µs]", _fmt_us(rt.get("period_us"))),
        ("loop p50/p99/p99.9/max [µs]", _fmt_us(rt.get("loop_us"))),
        ("missed periods", f"{rt['missed_periods']} (longest streak {rt['missed_max_in_a_row']})"),
        ("os", f"{rt['os'].get('cpu_pinning')}; {rt['os'].get('sched_fifo')}"),
        ("output", str(out)),
        ("wall time [s]", f"{time.perf_counter() - t0:.1f}"),
    ]
    width = max(len(k) for k, _ in rows)
    print(f"vfix drive {args.scenario} --robot {args.robot}")
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")
    return 0 if result.status == "ok" else EXIT_FAILED
