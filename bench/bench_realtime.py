"""Does a Python loop hold the vendors' rates? The real-time runner against the MuJoCo plant.

Run:  python bench/bench_realtime.py [--duration 60] [--cpu 1] [--fifo 50] [--stop-on-miss]

Two cases, each the whole `vfix drive ... --robot sim` path (warm-up rehearsal, start-up
checks, safety layer, supervisor, the runner writing its log) for ``--duration`` seconds:

* 1 kHz, torque: a dynamic law (``table1-static-hard-surface-dynamic``, the built-in 6-joint
  arm), Franka-like — libfranka wants each command within the 1 ms cycle and aborts after 20
  missed cycles in a row;
* 500 Hz, velocity: a kinematic law (``table1-static-hard-surface-kinematic`` built at
  dt = 2 ms), UR-like — RTDE's 2 ms ``speedJ`` period.

Printed per case: period (between wake-ups) and loop time (wake-up to command written) as
p50 / p99 / p99.9 / max [µs], missed periods, the longest streak of misses in a row, overruns
(loop time > period), and whether the vendor's streak limit (20 ms of periods) would have
stopped the run. By default a run is not stopped on misses (the limit is lifted to measure
the whole duration); ``--stop-on-miss`` keeps the limit as ``vfix drive`` does.

``--cpu`` pins the loop to a CPU, ``--fifo`` runs it under SCHED_FIFO (both where the OS
permits; the table's "os" column says what was granted). Numbers depend on the machine and
its load (recorded): measure on a quiet machine. ``run_all.py`` runs this script with a short
``--duration``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

CASES = (
    ("1 kHz torque (dynamic SFC)", "table1-static-hard-surface-dynamic", None),
    ("500 Hz velocity (kinematic SFC)", "table1-static-hard-surface-kinematic", 0.002),
)
"""(label, scenario, period [s] or None for the scenario's 1 ms)."""


def _row(label: str, result: object, default_limit: int) -> list[str]:
    rt = result.realtime  # type: ignore[attr-defined]

    def q(d: dict) -> str:
        if not d or d.get("p50") is None:
            return "-"
        return " / ".join(f"{d[k]:.0f}" for k in ("p50", "p99", "p99_9", "max"))

    would_stop = rt["missed_max_in_a_row"] >= default_limit
    return [
        label,
        str(rt["samples"]),
        q(rt["period_us"]),
        q(rt["loop_us"]),
        str(rt["missed_periods"]),
        str(rt["missed_max_in_a_row"]),
        str(rt["overruns"]),
        f"{'yes' if would_stop else 'no'} (limit {default_limit})",
        f"{rt['os']['cpu_pinning']}; {rt['os']['sched_fifo']}",
        result.status,  # type: ignore[attr-defined]
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="seconds per case")
    ap.add_argument("--cpu", type=int, default=None, help="pin the loop to this CPU")
    ap.add_argument("--fifo", type=int, default=None, help="SCHED_FIFO priority (1..99)")
    ap.add_argument("--stop-on-miss", action="store_true", help="keep the 20 ms streak limit")
    ap.add_argument("--no-warm-up", action="store_true", help="skip the warm-up rehearsal")
    args = ap.parse_args()

    from vfix.cli.drive import drive
    from vfix.drivers.runner import default_missed_limit

    header = [
        "case",
        "samples",
        "period p50/p99/p99.9/max µs",
        "loop p50/p99/p99.9/max µs",
        "missed",
        "longest streak",
        "overruns",
        "vendor limit stops?",
        "os",
        "status",
    ]
    rows = []
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    with tempfile.TemporaryDirectory(prefix="vfix-bench-rt-") as tmp:
        for i, (label, scenario, period) in enumerate(CASES):
            dt = 0.001 if period is None else period
            result, _out = drive(
                scenario,
                "sim",
                duration=args.duration,
                out=Path(tmp) / f"case{i}",
                period=period,
                cpu=args.cpu,
                fifo=args.fifo,
                max_missed=None if args.stop_on_miss else 10**9,
                warm_up=not args.no_warm_up,
                printer=lambda *a: None,
            )
            rows.append(_row(label, result, default_missed_limit(dt)))
    widths = [max(len(r[j]) for r in [header, *rows]) for j in range(len(header))]
    print(f"bench_realtime: {args.duration:g} s per case, load average {load:.2f}, "
          f"{os.cpu_count()} CPUs")  # fmt: skip
    for r in [header, ["-" * w for w in widths], *rows]:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
    print(
        "vendor limits: libfranka 1 kHz, the command within the 1 ms cycle, 20 missed in a row "
        "abort the motion; UR e-Series RTDE 500 Hz (2 ms), speedJ each period"
    )


if __name__ == "__main__":
    main()
