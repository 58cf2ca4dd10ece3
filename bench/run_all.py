"""The whole vfix benchmark suite in one run (< 5 min): one table, one JSON file.

Run:  python bench/run_all.py [--samples N] [--script-timeout S] [--no-scripts]

1. In-process measurements (this file), each as median and 99th percentile of the wall time of
   single calls [µs] (``time.perf_counter_ns`` around every call, GC off, after a warm-up):

   * the Pinocchio floor: the raw calls one control step needs (``computeAllTerms`` +
     ``updateFramePlacements`` + ``getFrameJacobian`` + ``getFrameClassicalAcceleration``),
     next to ``Robot.compute`` (which uses the single-frame ``updateFramePlacement``);
   * closest-point projection per geometry, warm (from the previous sample's θ*, along a
     path 5–10 mm off the manifold) and cold (global search);
   * one ``step`` of every control law (dynamic/kinematic SFC/PFC, admittance) and of the
     baselines (proximity spring, reference direction, QP with qpsolvers/DAQP, plus the raw
     ``daqp.solve`` call alone), all along the same slow joint wiggle;
   * the forbidden-region controller step for M = 1, 3, 10, 50, 200 patches (tiles of a floor),
     in free motion 0.15 m above it and in contact (kinematic SFC on one tile);
   * ``vfix run`` throughput: simulated seconds per wall second of a 10 s run of each paper
     scenario (paper-ex2 also as the whole command)
     (the loop alone, and the whole command with building and writing outputs).

2. The ``bench/bench_*.py`` scripts of the other modules, each as a subprocess with a time
   limit; their printed tables are reproduced verbatim.

The results go to ``bench/results/<timestamp>.json`` (git-ignored). Numbers depend on the
machine and its load (the 1-minute load average is recorded): compare runs on the same host.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
SIG = np.array([0.0, math.pi / 4, math.pi - 0.1])
DT = 1e-3
BUDGET_S = 290.0  # the whole suite, in-process part included
PATCH_COUNTS = (1, 3, 10, 50, 200)

Row = dict[str, Any]


def timed(fn: Callable[[int], object], n: int, warmup: int = 200) -> tuple[float, float]:
    """(median, p99) [µs] of ``fn(i)`` over n calls after ``warmup`` calls."""
    for i in range(warmup):
        fn(i)
    ts = np.empty(n)
    gc.disable()
    try:
        for i in range(n):
            t0 = time.perf_counter_ns()
            fn(warmup + i)
            ts[i] = time.perf_counter_ns() - t0
    finally:
        gc.enable()
    return float(np.median(ts)) / 1e3, float(np.percentile(ts, 99)) / 1e3


def row(section: str, item: str, med: float, p99: float, note: str = "") -> Row:
    return {"section": section, "item": item, "median_us": med, "p99_us": p99, "note": note}


# ------------------------------------------------------------------------------- pinocchio
def bench_floor(n: int) -> list[Row]:
    import pinocchio as pin

    from vfix.robot import Robot

    robot = Robot.builtin()
    model = robot.model
    data = model.createData()
    fid = model.getFrameId(robot.tcp_frame)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    rng = np.random.default_rng(0)
    q = np.array(robot.q_home) + rng.uniform(-0.2, 0.2, 6)
    dq = rng.uniform(-1.0, 1.0, 6)

    def floor(_: int) -> None:
        pin.computeAllTerms(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        pin.getFrameJacobian(model, data, fid, lwa)
        pin.getFrameClassicalAcceleration(model, data, fid, lwa)

    def floor_one(_: int) -> None:
        pin.computeAllTerms(model, data, q, dq)
        pin.updateFramePlacement(model, data, fid)
        pin.getFrameJacobian(model, data, fid, lwa)
        pin.getFrameClassicalAcceleration(model, data, fid, lwa)

    return [
        row(
            "pinocchio", "floor: computeAllTerms + updateFramePlacements + J + a", *timed(floor, n)
        ),
        row("pinocchio", "floor with updateFramePlacement (TCP only)", *timed(floor_one, n)),
        row(
            "pinocchio",
            "computeAllTerms alone",
            *timed(lambda _: pin.computeAllTerms(model, data, q, dq), n),
        ),
        row(
            "pinocchio",
            "Robot.compute (floor + D, n, Euler, copies)",
            *timed(lambda _: robot.compute(q, dq), n),
        ),
    ]


# ------------------------------------------------------------------------------ projection
def _geometries() -> dict[str, Any]:
    from vfix import geometry as g

    spline = np.array(
        [[0.70, -0.20, 0.90], [0.78, -0.10, 0.95], [0.86, 0.00, 0.88], [0.94, 0.08, 0.93],
         [1.00, 0.18, 0.86]]
    )  # fmt: skip
    P = np.zeros((8, 8, 3))
    for i in range(8):
        for j in range(8):
            P[i, j] = [0.7 + 0.05 * i, -0.2 + 0.05 * j, 0.9 + 0.03 * math.sin(i) * math.cos(j)]
    P12 = np.zeros((12, 12, 3))
    for i in range(12):
        for j in range(12):
            P12[i, j] = [0.7 + 0.035 * i, -0.2 + 0.035 * j, 0.9 + 0.03 * math.sin(i) * math.cos(j)]
    zs = np.linspace(0.0, 0.4, 12)
    out: dict[str, Callable[[], Any]] = {
        "Line": lambda: g.Line([0.8, -0.1, 0.9], [1.1, 0.2, 1.0]),
        "Circle": lambda: g.Circle([0.83, 0.0, 0.9], 0.15),
        "Helix": lambda: g.Helix([0.9, 0.0, 0.8], 0.12, 0.05, 2.5),
        "CubicSplineCurve (ex2)": lambda: g.CubicSplineCurve(spline),
        "Plane": lambda: g.Plane([0.9, 0.0, 0.7], [0.1, 0.0, 1.0]),
        "Sphere": lambda: g.Sphere([0.9, 0.0, 1.0], 0.3),
        "Cylinder (ex4)": lambda: g.Cylinder([0.9, 0.0, 0.7], [0.0, 0.0, 1.0], 0.2, 0.4),
        "Paraboloid.paper (36)": lambda: g.Paraboloid.paper(),
        "GraphSurface.paper_paraboloid": lambda: g.GraphSurface.paper_paraboloid(),
        "RevolutionSurface (spline)": lambda: g.RevolutionSurface(
            np.column_stack([zs, 0.2 + 0.04 * np.sin(6 * zs)]), [0.9, 0.0, 0.7], [0, 0, 1]
        ),
        "BSplineSurface 8x8": lambda: g.BSplineSurface(P),
        "BSplineSurface 12x12": lambda: g.BSplineSurface(P12),
    }
    built = {}
    for name, make in out.items():
        try:
            built[name] = make()
        except Exception as exc:  # a geometry that cannot be built here
            built[name] = exc
    return built


def _path_off(m: Any, n: int) -> np.ndarray:
    """n points 5–10 mm off the manifold, along 10–90 % of its (finite) domain."""
    dom = np.array(m.domain, dtype=float)
    dom = np.where(np.isfinite(dom), dom, np.sign(dom) * 0.1)
    s = np.linspace(0.1, 0.9, n)
    pts = np.empty((n, 3))
    for i, si in enumerate(s):
        if m.k == 1:
            th = float(dom[0, 0] + si * (dom[0, 1] - dom[0, 0]))
            F = np.asarray(m.frame_jet(th))[0]
            pts[i] = m.point_at(th) + F[:, 1] * 0.008 + F[:, 2] * 0.005
        else:
            th = dom[:, 0] + np.array([si, 0.3 + 0.4 * si]) * (dom[:, 1] - dom[:, 0])
            pts[i] = m.point_at(th) + 0.007 * m.normal_at(th)
    return pts


def bench_projection(n: int) -> list[Row]:
    rows = []
    for name, m in _geometries().items():
        if isinstance(m, Exception):
            rows.append(row("projection", name, math.nan, math.nan, f"n/a: {m}"))
            continue
        pts = _path_off(m, n + 200)
        theta = [m.closest_point(pts[0]).theta]

        def warm(i: int, m: Any = m, pts: np.ndarray = pts, theta: list = theta) -> None:
            theta[0] = m.closest_point(pts[i], theta[0]).theta

        med, p99 = timed(warm, n)
        rows.append(row("projection", f"{name} warm", med, p99))
        nc = max(50, n // 20)
        med, p99 = timed(lambda i, m=m, pts=pts: m.closest_point(pts[(37 * i) % len(pts)]), nc, 5)
        rows.append(row("projection", f"{name} cold", med, p99, f"{nc} calls"))
    return rows


# ---------------------------------------------------------------------------- control laws
def _wiggle(q0: np.ndarray, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    amp = 0.002 * np.array([1.0, -0.7, 0.5, 0.3, -0.4, 0.6])
    out = []
    for i in range(n):
        s = 2 * math.pi * 0.5 * i * DT
        out.append((q0 + amp * math.sin(s), amp * math.pi * math.cos(s)))
    return out


def bench_laws(n: int) -> list[Row]:
    from vfix.baselines import ProximitySpringFixture, ReferenceDirectionFixture
    from vfix.control import (
        AdmittanceController,
        DynamicPFC,
        DynamicSFC,
        KinematicPFC,
        KinematicSFC,
    )
    from vfix.geometry import Circle, Paraboloid
    from vfix.robot import Robot

    robot = Robot.builtin()
    surface = Paraboloid.paper()
    circle = Circle([0.83, 0.0, 0.9], 0.15, orientation=SIG)
    q_s = np.asarray(robot.inverse_kinematics(surface.point_at(np.array([0.02, -0.01])), SIG))
    q_p = np.asarray(robot.inverse_kinematics(circle.point_at(0.4), SIG))
    w = np.array([3.0, -2.0, 5.0, 0.1, -0.2, 0.05])
    cases: list[tuple[str, Callable[[], Any], np.ndarray]] = [
        ("dynamic SFC (soft)", lambda: DynamicSFC(robot, surface), q_s),
        ("kinematic SFC (hard)", lambda: KinematicSFC(robot, surface), q_s),
        ("dynamic PFC (soft)", lambda: DynamicPFC(robot, circle), q_p),
        ("kinematic PFC (hard)", lambda: KinematicPFC(robot, circle), q_p),
        ("admittance", lambda: AdmittanceController(robot), q_p),
        ("baseline (i) proximity spring", lambda: ProximitySpringFixture(robot, circle), q_p),
        ("baseline (v) reference direction", lambda: ReferenceDirectionFixture(robot, circle), q_p),
    ]  # fmt: skip
    try:
        from vfix.baselines.qp_fixture import QPFixture

        cases.append(
            ("baseline (iv) QP qpsolvers/daqp, circle", lambda: QPFixture(robot, circle), q_p)
        )
        cases.append(
            ("baseline (iv) QP qpsolvers/daqp, surface", lambda: QPFixture(robot, surface), q_s)
        )
    except ImportError as exc:  # pragma: no cover - the qp extra is missing
        print(f"QP baseline skipped: {exc}")
    rows = []
    qp_ctrl = None
    for name, make, q0 in cases:
        try:
            ctl = make()
        except Exception as exc:  # report and continue
            rows.append(row("control step", name, math.nan, math.nan, f"n/a: {exc}"))
            continue
        states = _wiggle(q0, n + 200)
        ctl.reset(*states[0], 0.0)
        med, p99 = timed(lambda i, c=ctl, st=states: c.step(st[i][0], st[i][1], w, i * DT), n)
        rows.append(row("control step", name, med, p99))
        if "QP" in name and "circle" in name:
            qp_ctrl = ctl
    if qp_ctrl is not None and qp_ctrl.last_constraints is not None:
        rows.append(_raw_daqp(qp_ctrl, n))
    return rows


def _raw_daqp(ctrl: Any, n: int) -> Row:
    """The DAQP call alone on the last QP of ``ctrl`` (no qpsolvers dispatch)."""
    try:
        import daqp
    except ImportError:  # pragma: no cover
        return row("control step", "raw daqp.solve (QP of the circle)", math.nan, math.nan, "n/a")
    cons = ctrl.last_constraints
    P = ctrl._P.copy()
    c = ctrl._c.copy()
    A = np.vstack((cons.A_eq,)) if cons.A_eq.size else np.zeros((0, 6))
    bu = np.concatenate((cons.ub, cons.b_eq))
    bl = np.concatenate((cons.lb, cons.b_eq))
    sense = np.zeros(6 + A.shape[0], dtype=np.intc)
    sense[6:] = 5

    def solve(_: int) -> None:
        daqp.solve(P, c, A, bu, bl, sense)

    return row("control step", "raw daqp.solve alone (same QP, no qpsolvers)", *timed(solve, n))


# -------------------------------------------------------------------------- forbidden region
def _tiles(m: int, z: float, center: np.ndarray) -> list[Any]:
    from vfix.fixtures.region import Patch
    from vfix.geometry import Plane

    if m == 1:
        return [Patch(Plane([center[0], center[1], z], [0.0, 0.0, 1.0]), feasible_side=1)]
    side = math.ceil(math.sqrt(m))
    size = 0.6 / side
    patches = []
    for k in range(m):
        i, j = divmod(k, side)
        cx = center[0] - 0.3 + (i + 0.5) * size
        cy = center[1] - 0.3 + (j + 0.5) * size
        h = 0.5 * size
        patches.append(
            Patch(
                Plane([cx, cy, z], [0.0, 0.0, 1.0], bounds=[[-h, h], [-h, h]], u_axis=[1, 0, 0]),
                feasible_side=1,
            )
        )
    return patches


def bench_region(n: int) -> list[Row]:
    from vfix.fixtures import ForbiddenRegion, ForbiddenRegionController
    from vfix.robot import Robot

    robot = Robot.builtin()
    z_floor = 0.75
    # the TCP is over the middle of a tile for every M (tile centres never sit on x = 0.85 ± 0)
    center = np.array([0.85, 0.0])
    rows = []
    for m in PATCH_COUNTS:
        t0 = time.perf_counter()
        try:
            patches = _tiles(m, z_floor, center)
            tile = patches[len(patches) // 2].surface if m > 1 else patches[0].surface
            region = ForbiddenRegion(patches, edges=[], vertices=[])
            ctl = ForbiddenRegionController(robot, region)
        except Exception as exc:  # report and continue
            rows.append(row("forbidden region", f"M = {m}", math.nan, math.nan, f"n/a: {exc}"))
            continue
        build = time.perf_counter() - t0
        xy = np.asarray(tile.point_at(np.zeros(2)))[:2]
        q_free = np.asarray(robot.inverse_kinematics([xy[0], xy[1], z_floor + 0.15], SIG))
        q_touch = np.asarray(robot.inverse_kinematics([xy[0], xy[1], z_floor + 2e-4], SIG))
        for label, q0, wrench in (
            ("free", q_free, np.array([2.0, -1.0, 1.0, 0.0, 0.0, 0.0])),
            ("contact", q_touch, np.array([2.0, -1.0, -20.0, 0.0, 0.0, 0.0])),
        ):
            states = _wiggle(q0, n + 200)
            ctl.reset(*states[0], 0.0)
            med, p99 = timed(
                lambda i, c=ctl, st=states, w=wrench: c.step(st[i][0], st[i][1], w, i * DT), n
            )
            mode = ctl.telemetry().get("mode", "?")
            names = getattr(ctl, "mode_names", ())
            mode_name = names[mode] if isinstance(mode, int) and mode < len(names) else mode
            rows.append(
                row(
                    "forbidden region",
                    f"M = {m:3d} {label}",
                    med,
                    p99,
                    f"mode {mode_name}; region built in {build:.2f} s",
                )
            )
    try:
        from vfix.baselines.qp_fixture import QPFixture

        for m in (3, 50):
            region = ForbiddenRegion(_tiles(m, z_floor, center), edges=[], vertices=[])
            tile = region.patches[len(region.patches) // 2].surface
            xy = np.asarray(tile.point_at(np.zeros(2)))[:2]
            q0 = np.asarray(robot.inverse_kinematics([xy[0], xy[1], z_floor + 2e-4], SIG))
            qp = QPFixture(robot, region)
            states = _wiggle(q0, n + 200)
            qp.reset(*states[0], 0.0)
            wrench = np.array([2.0, -1.0, -20.0, 0.0, 0.0, 0.0])
            med, p99 = timed(
                lambda i, c=qp, st=states, w=wrench: c.step(st[i][0], st[i][1], w, i * DT), n
            )
            rows.append(row("forbidden region", f"M = {m:3d} contact, QP baseline", med, p99))
    except ImportError:  # pragma: no cover
        pass
    return rows


# ------------------------------------------------------------------------------- vfix run
def bench_run() -> list[Row]:
    """``vfix run`` of every paper scenario (10 s): the loop, cold and warm, and the command.

    The first run of a scenario in a process pays the one-time loading of its compiled kernels
    from numba's on-disk cache (~0.1-0.3 s, on the first calls); the second run of the same
    scenario in the same process shows the steady per-sample cost.
    """
    from vfix.scenarios.run import run_scenario

    rows: list[Row] = []
    for name in ("paper-ex2", "paper-sec4", "paper-ex1", "paper-ex3", "paper-ex4"):
        loops = []
        for _ in range(2):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                metrics = run_scenario(
                    name, Path(tmp), duration=10.0, figures=False, progress=False
                )
                total = time.perf_counter() - t0
            loops.append((float(metrics.get("wall_time_s", math.nan)), total))
        (cold, total), (warm, _) = loops
        rows.append(
            {
                "section": "vfix run",
                "item": f"{name}, 10 s simulated: loop, warm",
                "median_us": 1e6 * warm / 10000.0,
                "p99_us": math.nan,
                "note": f"{10.0 / warm:.2f} simulated s per wall s (µs column: per 1 ms sample)",
            }
        )
        rows.append(
            {
                "section": "vfix run",
                "item": f"{name}, 10 s simulated: loop, cold",
                "median_us": 1e6 * cold / 10000.0,
                "p99_us": math.nan,
                "note": f"{10.0 / cold:.2f} simulated s per wall s, incl. loading the kernels",
            }
        )
        if name == "paper-ex2":
            rows.append(
                {
                    "section": "vfix run",
                    "item": f"{name}, 10 s simulated: whole command",
                    "median_us": 1e6 * total / 10000.0,
                    "p99_us": math.nan,
                    "note": f"{10.0 / total:.2f} simulated s per wall s incl. build + outputs "
                    f"({total:.1f} s)",
                }
            )
    return rows


# -------------------------------------------------------------------------------- scripts
SCRIPT_ARGS = {"bench_realtime.py": ["--duration", "3"]}
"""Arguments of scripts whose defaults outlast the per-script limit (bench_realtime: 60 s per
case by default; the suite's short run shows the table, not the measurement)."""


def run_scripts(timeout: float, deadline: float) -> list[dict[str, Any]]:
    out = []
    for path in sorted(HERE.glob("bench_*.py")):
        left = deadline - time.perf_counter()
        if left < 5.0:
            out.append({"script": path.name, "status": "skipped (suite budget)", "wall_s": 0.0,
                        "stdout": ""})  # fmt: skip
            continue
        limit = min(timeout, left)
        t0 = time.perf_counter()
        try:
            res = subprocess.run(
                [sys.executable, str(path), *SCRIPT_ARGS.get(path.name, [])],
                cwd=HERE.parent,
                capture_output=True,
                text=True,
                timeout=limit,
            )
            status = "ok" if res.returncode == 0 else f"exit {res.returncode}"
            text = res.stdout + (f"\n[stderr]\n{res.stderr[-2000:]}" if res.returncode else "")
        except subprocess.TimeoutExpired as exc:
            status = f"timeout after {limit:.0f} s"
            text = (
                (exc.stdout or b"").decode()
                if isinstance(exc.stdout, bytes)
                else (exc.stdout or "")
            )
        out.append(
            {
                "script": path.name,
                "status": status,
                "wall_s": time.perf_counter() - t0,
                "stdout": text,
            }
        )
    return out


# ---------------------------------------------------------------------------------- output
def _fmt(x: float) -> str:
    return "-" if not math.isfinite(x) else (f"{x:.1f}" if x < 1e4 else f"{x:.0f}")


def print_table(rows: list[Row], scripts: list[dict[str, Any]]) -> None:
    for s in scripts:
        print(f"==== {s['script']} ({s['status']}, {s['wall_s']:.1f} s) ====")
        print(s["stdout"].rstrip())
        print()
    w = max(len(r["item"]) for r in rows) if rows else 20
    hdr = f"{'section':17s} {'item':{w}s} {'median µs':>10s} {'p99 µs':>10s}  note"
    print("==== vfix benchmark suite (in-process) ====")
    print(hdr)
    print("-" * len(hdr))
    last = None
    for r in rows:
        sec = r["section"] if r["section"] != last else ""
        last = r["section"]
        print(
            f"{sec:17s} {r['item']:{w}s} {_fmt(r['median_us']):>10s} "
            f"{_fmt(r['p99_us']):>10s}  {r['note']}"
        )
    for s in scripts:
        print(
            f"{'scripts':17s} {s['script']:{w}s} {'':>10s} {'':>10s}  "
            f"{s['status']}, {s['wall_s']:.1f} s"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=3000, help="timed calls per row")
    parser.add_argument("--script-timeout", type=float, default=60.0, help="per script [s]")
    parser.add_argument("--no-scripts", action="store_true", help="skip bench/bench_*.py")
    args = parser.parse_args()
    start = time.perf_counter()
    deadline = start + BUDGET_S
    n = args.samples
    rows: list[Row] = []
    for part in (bench_floor, bench_projection, bench_laws, bench_region):
        t0 = time.perf_counter()
        rows += part(n)
        print(f"[{part.__name__}: {time.perf_counter() - t0:.1f} s]", file=sys.stderr)
    t0 = time.perf_counter()
    rows += bench_run()
    print(f"[bench_run: {time.perf_counter() - t0:.1f} s]", file=sys.stderr)
    scripts = [] if args.no_scripts else run_scripts(args.script_timeout, deadline)
    total = time.perf_counter() - start
    print_table(rows, scripts)
    print(
        f"\nsuite wall time {total:.1f} s (budget {BUDGET_S:.0f} s); "
        f"load average {os.getloadavg()[0]:.2f}"
    )
    stamp = time.strftime("%Y%m%d-%H%M%S")
    results = HERE / "results"
    results.mkdir(exist_ok=True)
    doc = {
        "timestamp": stamp,
        "host": platform.node(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
        "samples_per_row": n,
        "suite_wall_s": total,
        "rows": [
            {
                k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in r.items()
            }
            for r in rows
        ],
        "scripts": scripts,
    }
    path = results / f"{stamp}.json"
    path.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"saved {path.relative_to(HERE.parent)}")


if __name__ == "__main__":
    main()
