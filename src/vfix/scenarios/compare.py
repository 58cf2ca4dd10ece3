"""Side-by-side arena: the scenario's PFC/SFC fixture against the baseline fixtures.

:func:`compare` (``vfix compare <scenario>``) runs, on the *same* seeded operator trial and
plant, the scenario's own controller and every applicable baseline of :mod:`vfix.baselines`:

* guidance scenarios: (i) :class:`~vfix.baselines.ProximitySpringFixture`, (iv)
  :class:`~vfix.baselines.QPFixture`, (v) :class:`~vfix.baselines.ReferenceDirectionFixture`;
* forbidden-region scenarios: (i) and (iv);
* and the peer implementation :class:`~vfix.baselines.DQRoboticsFixture` (DQ Robotics'
  vector-field inequalities, ``vfix[peers]``) wherever the peer can express the fixture
  (static regions; guidance on a Plane or a Line).

The scenario is rebuilt for every method with the same seed, so the plant, the sensor noise and
the operator are identical; only the controller is swapped. The baselines are kinematic
(joint-velocity command): when the scenario's own law is dynamic (torque plant), the baselines
run on a velocity-servo plant built from the scenario's ``[plant]`` table (same MuJoCo model,
friction, sensor and seed), and the table says so.

Figures of merit, all from plant truth (:mod:`vfix.report.metrics`):

* guidance: max and RMS distance of the TCP from the manifold [mm]
  (:func:`vfix.report.metrics.transversal_deviation`, every sample, so it includes running past
  the ends of an open path), and the transversal error ‖ξ − Δσ(t)‖ [mm] at the samples whose
  closest point is interior (Δσ = 0 for a static fixture; for a dynamic one the error against
  the moving reference — the baselines cannot follow it);
* forbidden region: max and RMS penetration depth into the region as a set [mm] (the distance
  to the feasible region, ``region.penetration_depths``; ``face_penetration_max_mm`` in the
  JSON keeps the per-face depth max(0, −d), d = ``region.signed_distances``), the time spent
  inside [s] and the time the TCP was bounded by no patch at all (d = +inf: it left through a
  gap between patch domains);
* operator effort: ∫‖f_op‖ dt [N s] of the true operator force, and the peak normal force [N]
  (guidance: ‖N f_op‖ at the closest point, N the manifold normals; forbidden region: the push
  into the nearest boundary patch, max(0, −n·f_op), while within 2 mm of it);
* command smoothness: the peak TCP acceleration ‖Δv_tcp‖/Δt [m/s²] of the plant's true TCP
  velocity between samples (``peak_tcp_acceleration`` of
  :func:`vfix.report.metrics.peak_values`: the servo's response to the command, contacts
  included);
* time to complete [s]: the first sample after the hand target has come within 5 mm of its
  final position at which the TCP is within 5 mm of it too (the duration if never: "n/c");
* controller cost: median and 99th percentile of the wall time of ``controller.step`` [µs],
  measured by a timing proxy inside the simulation loop (so it includes cache effects of the
  loop, and the load of the machine).

Outputs: ``<out>/compare.json``, ``compare.md`` (the table) and ``compare.png`` (deviation or
penetration over time per method); default ``out/<scenario>-compare``.

This arena runs scenarios, so it lives in :mod:`vfix.scenarios` (until issue 12 it was
``vfix.baselines.compare``); the baselines themselves import nothing above the control layer.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vfix.control.contract import ControllerBase, ForwardingController
from vfix.errors import ConfigurationError, MissingDependency, VfixError

__all__ = ["MethodResult", "compare", "run_comparison"]

logger = logging.getLogger(__name__)

COMPLETION_TOL = 5e-3
"""Distance [m] within which the hand target's final waypoint counts as reached."""
CONTACT_BAND = 2e-3
"""Forbidden region: samples within this distance [m] of a patch count as contact for the peak
normal force."""

GUIDANCE_METHODS = ("fixture", "proximity_spring", "qp", "reference_direction")
REGION_METHODS = ("fixture", "proximity_spring", "qp")
PEER_METHODS = ("dqrobotics",)
"""Peer implementations: run by default where they can express the scenario's fixture."""

_LABELS = {
    "proximity_spring": "(i) proximity spring",
    "qp": "(iv) QP (qpsolvers/{solver})",
    "reference_direction": "(v) reference direction",
    "dqrobotics": "(peer) DQ Robotics VFI (quadprog)",
}


@dataclass
class MethodResult:
    """One method's run in a comparison.

    Attributes:
        key: ``"fixture"`` (the scenario's own law) or a baseline key.
        label: display name.
        plant: ``"velocity"`` or ``"torque"`` (the plant's command mode).
        status: ``"ok"``, ``"failed at t=…: …"`` or ``"skipped: …"``.
        metrics: figures of merit (floats; NaN where not applicable).
        t: (N,) sample times [s] of the error series.
        error: (N,) deviation (guidance) or penetration (region) [m] over time.
        step_us: (N,) controller step times [µs].
        note: free text (e.g. what the baseline cannot express in this scenario).
    """

    key: str
    label: str
    plant: str
    status: str = "ok"
    metrics: dict[str, Any] = field(default_factory=dict)
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    error: np.ndarray = field(default_factory=lambda: np.zeros(0))
    step_us: np.ndarray = field(default_factory=lambda: np.zeros(0))
    note: str = ""


class _TimedController(ForwardingController):
    """Controller proxy that records the wall time of every ``step`` [ns].

    Only ``step`` is timed, on the wrench converted to world axes (the contract's default
    ``step_sensor``), so every method is timed on the same work; the telemetry (flat row
    included) is forwarded.
    """

    step_sensor = ControllerBase.step_sensor
    last_wrench = ControllerBase.last_wrench

    def __init__(self, inner: Any, capacity: int) -> None:
        super().__init__(inner)
        self.times = np.zeros(max(int(capacity), 1), dtype=np.int64)
        self.count = 0
        self._step = self._inner.step
        self._clock = time.perf_counter_ns

    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
        self._inner.reset(q, dq, t)
        self.count = 0

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        clock = self._clock
        t0 = clock()
        u = self._step(q, dq, wrench, t)
        dt = clock() - t0
        k = self.count
        if k < self.times.shape[0]:
            self.times[k] = dt
        self.count = k + 1
        return u


# --------------------------------------------------------------------------- building blocks
def _kinematic_gains(built: Any) -> Any:
    from vfix.control.gains import KinematicGains

    for obj in (built.controller, built.fixture):
        g = getattr(obj, "gains", None)
        if isinstance(g, KinematicGains):
            return g
    if built.region is not None:
        return KinematicGains.paper_table7()
    return KinematicGains.paper_table6()


def _impedance(built: Any) -> Any:
    from vfix.control.gains import Impedance

    for obj in (built.controller, built.fixture):
        imp = getattr(obj, "impedance", None)
        if isinstance(imp, Impedance):
            return imp
    return Impedance.paper()


def _velocity_plant(built: Any) -> Any:
    """A velocity-servo plant from the scenario's [plant] table (same model, sensor, seed)."""
    from vfix.scenarios.factories import build_plant
    from vfix.scenarios.reader import Table

    data = built.scenario.data.get("plant", {})
    table = Table(data, str(built.scenario.file), "plant")
    plant = build_plant(table, built.robot, "velocity", built.seed)
    plant.reset(built.q0)
    return plant


def _baseline(key: str, built: Any, solver: str) -> tuple[Any, str]:
    """(controller, note) of baseline ``key`` for a built scenario."""
    from vfix.baselines.proximity_spring import ProximitySpringFixture
    from vfix.baselines.qp_fixture import QPFixture
    from vfix.baselines.reference_direction import ReferenceDirectionFixture

    dt = float(built.plant.dt)
    gains = _kinematic_gains(built)
    imp = _impedance(built)
    region = built.region is not None
    constraint = built.region if region else built.manifolds[0]
    soft = (not region) and getattr(built.fixture, "level", "hard") == "soft"
    m_t, d_t = imp.tangential.m, imp.tangential.d
    if key == "proximity_spring":
        k_n = 5000.0 if imp.normal.nonlinear else max(imp.normal.stiffness(0.0), 1.0)
        d_n = imp.normal.d
        if imp.tangential.nonlinear:
            from vfix.control.gains import Impedance

            imp = Impedance.paper()
        ctrl = ProximitySpringFixture(
            built.robot, constraint, dt=dt, stiffness=k_n, damping=d_n, impedance=imp
        )
        note = f"soft only: k_vf = {k_n:g} N/m, d_vf = {d_n:g} N s/m"
        return ctrl, note
    if key == "qp":
        ctrl = QPFixture(
            built.robot, constraint, dt=dt, gains=gains, mass=m_t, damping=d_t, solver=solver
        )
        note = f"a_xi = gamma = {gains.a_xi:g} 1/s"
        if soft:
            note += "; hard only (the scenario's fixture is soft)"
        return ctrl, note
    if key == "reference_direction":
        alpha = 0.0
        if soft and not imp.normal.nonlinear and imp.normal.stiffness(0.0) > 0.0:
            alpha = min(1.0, d_t * gains.a_xi / imp.normal.stiffness(0.0))
        ctrl = ReferenceDirectionFixture(
            built.robot,
            constraint,
            dt=dt,
            gains=gains,
            mass=m_t,
            damping=d_t,
            normal_fraction=alpha,
        )
        note = f"a_xi = {gains.a_xi:g} 1/s, normal fraction {alpha:.3g}"
        if soft:
            note += " (static compliance matched to k_perp)"
        return ctrl, note
    if key == "dqrobotics":
        from vfix.baselines.dqrobotics_vfi import DEFAULT_VFI_GAIN, DQRoboticsFixture

        ctrl = DQRoboticsFixture(built.robot, constraint, dt=dt, gains=gains, mass=m_t, damping=d_t)
        rows = ", ".join(sorted({n.split(":")[0] for n in _peer_row_names(ctrl)}))
        note = f"eta = {DEFAULT_VFI_GAIN:g} 1/s (the peer's examples); rows: {rows}"
        if not region:
            note += f"; equality rate a_xi = {gains.a_xi:g} 1/s"
        if soft:
            note += "; hard only (the scenario's fixture is soft)"
        return ctrl, note
    raise ConfigurationError(f"unknown baseline {key!r}", name="methods", value=key)


def _peer_row_names(ctrl: Any) -> list[str]:
    """The kinds of rows the peer baseline will hand to its solver (for the table note)."""
    names = [p.name for p in getattr(ctrl, "_primitives", [])]
    names += list(getattr(ctrl, "_curved_names", []))
    if ctrl.kind != "region":
        names.append("tube" if ctrl.tube_radius is not None else "equality")
    return names


def _hand_target(operator: Any) -> Any:
    stack = [operator]
    while stack:
        op = stack.pop(0)
        if op is None:
            continue
        stack.extend(getattr(op, "operators", ()) or ())
        target = getattr(op, "target", None)
        if target is not None and hasattr(target, "position"):
            return target
    return None


def _completion_time(log: Any, target: Any, duration: float) -> tuple[float, bool]:
    """(time to complete [s], completed?) — see the module docstring."""
    t = np.asarray(log.t)
    if target is None or t.size == 0:
        return math.nan, False
    t_end = getattr(target, "duration", None)
    if t_end is None or not math.isfinite(float(t_end)):
        t_end = 0.0
    t_end = float(t_end)
    p_final = np.asarray(target.position(t_end), dtype=np.float64)
    grid = t[t <= t_end]
    t_near = 0.0
    if grid.size:
        stride = max(1, grid.size // 2000)
        samples = grid[::stride]
        far = [
            s
            for s in samples
            if np.linalg.norm(np.asarray(target.position(float(s))) - p_final) > COMPLETION_TOL
        ]
        t_near = float(far[-1]) if far else 0.0
    dist = np.linalg.norm(np.asarray(log.p_tcp) - p_final, axis=1)
    idx = np.flatnonzero((t >= t_near) & (dist <= COMPLETION_TOL))
    if idx.size == 0:
        return float(duration), False
    return float(t[idx[0]]), True


def fixture_reference(built: Any) -> Any:
    """Δσ(t) of a dynamic guidance fixture (a Deviation, ``dev(t).value`` (3 − k,) [m]), or
    None for a static one (Δσ ≡ 0)."""
    dev = getattr(built.controller, "deviation", None)
    if dev is None or type(dev).__name__ == "ZeroDeviation" or not callable(dev):
        return None
    return dev


def _guidance_series(
    log: Any, manifold: Any, reference: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sample from plant truth: the transversal error ‖ξ − Δσ(t)‖ [m] at interior samples
    (NaN where the closest point is not interior, e.g. beyond the end of an open path), the
    normal force ‖N f_op‖ [N], and the interior mask."""
    from vfix.baselines import ManifoldTracker

    tracker = ManifoldTracker(manifold)
    t = np.asarray(log.t)
    p = np.asarray(log.p_tcp)
    f = np.asarray(log.wrench_true)[:, :3]
    err = np.full(len(p), math.nan)
    fn = np.empty(len(p))
    interior = np.zeros(len(p), dtype=bool)
    for i in range(len(p)):
        prox = tracker.update(np.ascontiguousarray(p[i]))
        fn[i] = float(np.linalg.norm(prox.normals @ f[i]))
        if prox.feasible:
            interior[i] = True
            xi = prox.xi
            if reference is not None:
                xi = xi - np.asarray(reference(float(t[i])).value, dtype=np.float64)
            err[i] = float(np.linalg.norm(xi))
    return err, fn, interior


def _region_series(log: Any, region: Any) -> tuple[np.ndarray, np.ndarray]:
    """(signed distance d (N,) [m], push into the nearest patch (N,) [N]) from plant truth."""
    from vfix.baselines import RegionTracker

    t = np.asarray(log.t)
    p = np.asarray(log.p_tcp)
    if hasattr(region, "signed_distances"):
        d = np.asarray(region.signed_distances(p, t), dtype=np.float64)
    else:  # pragma: no cover - a duck-typed region without the helper
        d = np.full(len(p), math.inf)
    tracker = RegionTracker(region, CONTACT_BAND)
    f = np.asarray(log.wrench_true)[:, :3]
    push = np.zeros(len(p))
    for i in range(len(p)):
        near = tracker.update(np.ascontiguousarray(p[i]), float(t[i]))
        if near:
            best = min(near, key=lambda pp: pp.distance)
            push[i] = max(0.0, -float(best.normal @ f[i]))
    return d, push


def _metrics(built: Any, log: Any, step_ns: np.ndarray, duration: float) -> dict[str, Any]:
    from vfix.report.metrics import peak_values, transversal_deviation

    dt = float(log.dt) if hasattr(log, "dt") else float(built.plant.dt)
    t = np.asarray(log.t)
    f = np.asarray(log.wrench_true)[:, :3]
    out: dict[str, Any] = {"samples": int(t.size), "simulated_s": float(t.size * dt)}
    if built.region is None:
        dm = transversal_deviation(log, built.manifolds[0])
        ref = fixture_reference(built)
        try:
            err, fn, interior = _guidance_series(log, built.manifolds[0], ref)
        except VfixError as exc:  # a Δσ that needs live controller state
            logger.warning("compare: cannot evaluate the fixture's Δσ(t) offline (%s)", exc)
            err, fn, interior = _guidance_series(log, built.manifolds[0], None)
        out["deviation_max_mm"] = 1e3 * float(dm["deviation_max"])
        out["deviation_rms_mm"] = 1e3 * float(dm["deviation_rms"])
        e = err[interior]
        out["transversal_error_max_mm"] = 1e3 * float(e.max()) if e.size else math.nan
        out["transversal_error_rms_mm"] = (
            1e3 * float(np.sqrt(np.mean(e * e))) if e.size else math.nan
        )
        out["interior_fraction"] = float(np.mean(interior)) if interior.size else math.nan
        out["reference"] = "dynamic" if ref is not None else "static"
    else:
        d, fn = _region_series(log, built.region)
        face = np.where(np.isfinite(d), np.maximum(0.0, -d), 0.0)
        if hasattr(built.region, "penetration_depths"):  # the distance into the region as a set
            t_log = np.asarray(log.t)
            err = np.asarray(
                built.region.penetration_depths(np.asarray(log.p_tcp), t_log, d), dtype=float
            )
        else:  # pragma: no cover - a duck-typed region without the helper
            err = face
        out["face_penetration_max_mm"] = 1e3 * float(face.max()) if face.size else math.nan
        out["penetration_max_mm"] = 1e3 * float(err.max()) if err.size else math.nan
        out["penetration_rms_mm"] = 1e3 * float(np.sqrt(np.mean(err * err))) if err.size else 0.0
        out["time_in_forbidden_s"] = float(np.count_nonzero(err > 0.0)) * dt
        out["time_unbounded_s"] = float(np.count_nonzero(~np.isfinite(d))) * dt
    out["tcp_accel_peak"] = float(peak_values(log)["peak_tcp_acceleration"])
    out["effort_Ns"] = float(np.sum(np.linalg.norm(f, axis=1)) * dt)
    out["peak_normal_force_N"] = float(np.max(fn)) if fn.size else math.nan
    out["peak_operator_force_N"] = float(np.max(np.linalg.norm(f, axis=1))) if f.size else math.nan
    tc, done = _completion_time(log, _hand_target(built.operator), duration)
    out["time_to_complete_s"] = tc
    out["completed"] = bool(done)
    us = step_ns[1:] / 1e3 if step_ns.size > 1 else step_ns / 1e3
    out["step_us_median"] = float(np.median(us)) if us.size else math.nan
    out["step_us_p99"] = float(np.percentile(us, 99)) if us.size else math.nan
    out["_error"] = err
    return out


# --------------------------------------------------------------------------------- running
@dataclass
class Comparison:
    """Result of :func:`run_comparison`: per-method results and the scenario context."""

    scenario: str
    kind: str
    seed: int
    duration: float
    fixture_plant: str
    methods: list[MethodResult]
    notes: list[str] = field(default_factory=list)
    level: str | None = None
    dynamic: bool = False


def _load(scenario: Any) -> Any:
    from vfix.scenarios import load_scenario
    from vfix.scenarios.scenario import Scenario

    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def _build(sc: Any, seed: int | None) -> Any:
    return sc.build(seed=seed) if seed is not None else sc.build()


def run_comparison(
    scenario: Any,
    seed: int | None = None,
    *,
    duration: float | None = None,
    methods: Sequence[str] | None = None,
    solver: str = "daqp",
) -> Comparison:
    """Run the scenario's fixture and the applicable baselines on the same trial.

    Args:
        scenario: built-in scenario name, a TOML path, or a loaded
            :class:`~vfix.scenarios.Scenario`.
        seed: random seed (default: the scenario file's).
        duration: simulated duration override [s] (default: the scenario's).
        methods: subset of ``"fixture"``, ``"proximity_spring"``, ``"qp"``,
            ``"reference_direction"``, ``"dqrobotics"`` (default: all that apply to the
            scenario's kind, the peer where it can express the fixture).
        solver: qpsolvers backend of the QP baseline.

    Returns:
        A :class:`Comparison`. A baseline whose optional dependency is missing is listed with
        status ``"skipped: …"``; a run that fails (singularity, diverged plant) keeps the
        samples completed before the failure and its status says where it failed.
    """
    from vfix.sim import run

    sc = _load(scenario)
    kind = sc.kind
    own = REGION_METHODS if kind == "forbidden_region" else GUIDANCE_METHODS
    allowed = own + PEER_METHODS
    chosen = list(own if methods is None else methods)
    for key in chosen:
        if key not in allowed:
            raise ConfigurationError(
                f"method {key!r} does not apply to a {kind} scenario; allowed: {list(allowed)}",
                name="methods",
                value=key,
            )
    if duration is not None and not float(duration) > 0.0:
        raise ConfigurationError(
            f"duration must be > 0 s, got {duration!r}", name="duration", value=duration
        )
    ref = _build(sc, seed)
    dur = float(ref.duration if duration is None else duration)
    fixture_plant = str(ref.plant.command_mode)
    notes: list[str] = []
    if methods is None:
        from vfix.baselines.dqrobotics_vfi import unsupported_reason

        constraint = ref.region if ref.region is not None else ref.manifolds[0]
        reason = unsupported_reason(constraint)
        if reason is None:
            chosen += list(PEER_METHODS)
        else:
            notes.append(f"The DQ Robotics peer does not run here: {reason}.")
    if fixture_plant != "velocity":
        notes.append(
            f"The scenario's law ({type(ref.controller).__name__}) commands joint torques; the "
            "kinematic baselines run on a velocity-servo plant built from the same [plant] "
            "table (same model, friction, sensor noise seed)."
        )
    level = getattr(ref.fixture, "level", None) if kind == "guidance" else None
    dynamic = kind == "guidance" and fixture_reference(ref) is not None
    if dynamic:
        notes.append(
            "The fixture is dynamic (Δσ(t)); the baselines cannot express that and hold the "
            "static manifold. ⊥ err. is measured against the fixture's Δσ(t) for every method."
        )
    if level == "soft":
        notes.append(
            "The fixture is soft: its deviation is the intended normal compliance. The "
            "proximity spring uses the same k_perp, the reference direction a normal fraction "
            "with the same static compliance, the QP baseline is hard."
        )
    if kind == "guidance" and getattr(ref.fixture, "orientation", "hard") == "soft":
        notes.append("The fixture's orientation is compliant; the baselines hold it (hard).")
    results: list[MethodResult] = []
    first = True
    for key in chosen:
        built = ref if first else _build(sc, seed)
        first = False
        note = ""
        try:
            if key == "fixture":
                ctrl = built.controller
                plant = built.plant
                label = f"{type(ctrl).__name__} (paper)"
            else:
                ctrl, note = _baseline(key, built, solver)
                plant = built.plant if fixture_plant == "velocity" else _velocity_plant(built)
                label = _LABELS[key].format(solver=solver)
        except MissingDependency as exc:
            results.append(
                MethodResult(
                    key, _LABELS.get(key, key).format(solver=solver), "-", f"skipped: {exc}"
                )
            )
            continue
        n = round(dur / float(plant.dt)) + 2
        timed = _TimedController(ctrl, n)
        status = "ok"
        wall = time.perf_counter()
        try:
            log = run(plant, timed, built.operator, dur, robot=built.robot, telemetry=False)
        except VfixError as exc:
            log = getattr(exc, "log", None)
            t_fail = float(log.t[-1]) if log is not None and len(log.t) else 0.0
            status = f"failed at t={t_fail:.3f} s: {exc}"
            logger.warning("compare %s: %s failed: %s", sc.name, key, exc)
            if log is None or len(log.t) == 0:
                results.append(MethodResult(key, label, str(plant.command_mode), status, note=note))
                continue
        wall = time.perf_counter() - wall
        steps = timed.times[: min(timed.count, timed.times.shape[0])].astype(np.float64)
        m = _metrics(built, log, steps, dur)
        err = m.pop("_error")
        m["wall_s"] = wall
        if hasattr(ctrl, "failures"):
            m["qp_failures"] = int(ctrl.failures)
        results.append(
            MethodResult(
                key,
                label,
                str(plant.command_mode),
                status,
                m,
                np.asarray(log.t),
                err,
                steps / 1e3,
                note,
            )
        )
        logger.info("compare %s: %s done in %.1f s wall", sc.name, key, wall)
    return Comparison(
        sc.name, kind, int(ref.seed), dur, fixture_plant, results, notes, level, dynamic
    )


# --------------------------------------------------------------------------------- reporting
def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(v):
        return "-"
    return f"{v:.{digits}g}" if abs(v) < 1e4 else f"{v:.0f}"


def _targets(cmp: Comparison) -> list[str]:
    """The two targets (step cost, accuracy) against the QP baseline, as text lines."""
    by = {r.key: r for r in cmp.methods if r.metrics}
    fix, qp = by.get("fixture"), by.get("qp")
    if fix is None or qp is None:
        return ["- not evaluated (the fixture or the QP baseline did not run)"]
    ratio = qp.metrics["step_us_median"] / fix.metrics["step_us_median"]
    lines = [
        f"- step cost: {fix.label} median {_fmt(fix.metrics['step_us_median'])} µs vs QP "
        f"{_fmt(qp.metrics['step_us_median'])} µs: QP / PFC-SFC = {ratio:.2f} "
        f"(target >= 2: {'MET' if ratio >= 2.0 else 'MISSED'})"
    ]
    if cmp.kind == "forbidden_region":
        e_fix, e_qp = fix.metrics["penetration_max_mm"], qp.metrics["penetration_max_mm"]
        lines.append(
            f"- max penetration: {fix.label} {_fmt(e_fix)} mm vs QP {_fmt(e_qp)} mm "
            f"(target <=: {'MET' if e_fix <= e_qp else 'MISSED'})"
        )
        out = [r.label for r in cmp.methods if r.metrics.get("time_unbounded_s", 0.0) > 0.0]
        if out:
            lines.append(
                "- WARNING: the TCP was outside every patch's domain (no patch bounds it, signed "
                f"distance +inf) for some time with: {', '.join(out)} — the patches do not "
                "extend beyond their intersections there, so the penetration metric cannot "
                "see an escape through that gap"
            )
    elif cmp.level == "soft":
        lines.append(
            "- accuracy: n/a — the fixture is soft, its deviation is the intended compliance "
            "(the QP baseline is hard only)"
        )
    else:
        e_fix = fix.metrics["transversal_error_max_mm"]
        e_qp = qp.metrics["transversal_error_max_mm"]
        lines.append(
            f"- max transversal error (interior samples, vs the fixture's reference): "
            f"{fix.label} {_fmt(e_fix)} mm vs QP {_fmt(e_qp)} mm "
            f"(target <=: {'MET' if e_fix <= e_qp else 'MISSED'})"
        )
    return lines


def format_table(cmp: Comparison) -> str:
    """The comparison as a Markdown table with notes and the target check."""
    region = cmp.kind == "forbidden_region"
    if region:
        err_cols = [
            ("max set penetration [mm]", "penetration_max_mm"),
            ("RMS penetration [mm]", "penetration_rms_mm"),
            ("time inside [s]", "time_in_forbidden_s"),
            ("time unbounded [s]", "time_unbounded_s"),
        ]
    else:
        err_cols = [
            ("max dev. [mm]", "deviation_max_mm"),
            ("RMS dev. [mm]", "deviation_rms_mm"),
            ("max ⊥ err. [mm]", "transversal_error_max_mm"),
            ("RMS ⊥ err. [mm]", "transversal_error_rms_mm"),
        ]
    head = [
        "method",
        "plant",
        *(h for h, _ in err_cols),
        "effort ∫‖f‖dt [N s]",
        "peak f_n [N]",
        "peak ‖a_tcp‖ [m/s²]",
        "t complete [s]",
        "step median [µs]",
        "step p99 [µs]",
        "status",
    ]
    rows = []
    for r in cmp.methods:
        m = r.metrics
        if not m:
            rows.append([r.label, r.plant, *(["-"] * (len(head) - 3)), r.status])
            continue
        tc = _fmt(m["time_to_complete_s"]) + ("" if m["completed"] else " (n/c)")
        rows.append(
            [
                r.label,
                r.plant,
                *(_fmt(m[k]) for _, k in err_cols),
                _fmt(m["effort_Ns"]),
                _fmt(m["peak_normal_force_N"]),
                _fmt(m["tcp_accel_peak"]),
                tc,
                _fmt(m["step_us_median"]),
                _fmt(m["step_us_p99"]),
                r.status if len(r.status) < 60 else r.status[:57] + "...",
            ]
        )
    lines = [
        f"## vfix compare {cmp.scenario} (seed {cmp.seed}, {cmp.duration:g} s simulated)",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "|".join("---" for _ in head) + "|",
    ]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    lines.append("")
    for r in cmp.methods:
        if r.note:
            lines.append(f"- {r.label}: {r.note}")
    lines += [f"- {n}" for n in cmp.notes]
    if region:
        lines.append(
            "- set penetration: the distance of the TCP to the feasible region "
            "(region.penetration_depths, plant truth); time "
            "unbounded: no patch's closest point interior (d = +inf)"
        )
    else:
        lines.append(
            "- dev.: distance of the TCP from the manifold (vfix.report.metrics, all samples, "
            "incl. beyond the ends of an open path); ⊥ err.: ‖ξ − Δσ(t)‖ at the samples whose "
            "closest point is interior"
        )
    lines.append(
        "- plant truth throughout; f_n: operator force normal to the constraint; a_tcp: "
        "‖Δv_tcp‖/Δt of the true TCP velocity between samples; step times are wall-clock "
        "inside the loop (machine load included); t complete: the hand target's final "
        "waypoint reached within 5 mm (n/c: never)"
    )
    lines.append("")
    lines.append("Targets:")
    lines += _targets(cmp)
    return "\n".join(lines) + "\n"


def _figure(cmp: Comparison, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    for r in cmp.methods:
        if r.t.size == 0:
            continue
        stride = max(1, r.t.size // 5000)
        ax.plot(r.t[::stride], 1e3 * r.error[::stride], lw=1.0, label=r.label)
    ax.set_xlabel("t [s]")
    if cmp.kind == "forbidden_region":
        ax.set_ylabel("set penetration (distance to the feasible region) [mm]")
        ax.set_title(f"{cmp.scenario}: plant-measured penetration per method")
    else:
        ax.set_ylabel("‖ξ − Δσ(t)‖ [mm] (interior samples)")
        ax.set_title(f"{cmp.scenario}: plant-measured transversal error per method")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def compare(
    scenario: Any,
    out: str | Path | None = None,
    seed: int | None = None,
    *,
    duration: float | None = None,
    methods: Sequence[str] | None = None,
    solver: str = "daqp",
    figures: bool = True,
) -> str:
    """Compare the scenario's PFC/SFC fixture with the baselines; write and return the table.

    Args:
        scenario: built-in scenario name or TOML path (or a loaded Scenario).
        out: output directory (default ``out/<name>-compare``).
        seed: random seed (default: the file's).
        duration: simulated duration override [s].
        methods: subset of the methods (see :func:`run_comparison`).
        solver: qpsolvers backend of the QP baseline (default DAQP).
        figures: write ``compare.png``.

    Returns:
        The Markdown table (also written to ``compare.md``; the numbers to ``compare.json``).
    """
    from vfix.report.metrics import write_metrics_json

    cmp = run_comparison(scenario, seed, duration=duration, methods=methods, solver=solver)
    out_dir = Path(out) if out is not None else Path("out") / f"{cmp.scenario}-compare"
    out_dir.mkdir(parents=True, exist_ok=True)
    table = format_table(cmp)
    (out_dir / "compare.md").write_text(table)
    doc = {
        "scenario": cmp.scenario,
        "kind": cmp.kind,
        "seed": cmp.seed,
        "duration_s": cmp.duration,
        "fixture_plant": cmp.fixture_plant,
        "fixture_level": cmp.level,
        "dynamic_fixture": cmp.dynamic,
        "notes": cmp.notes,
        "targets": _targets(cmp),
        "methods": [
            {
                "key": r.key,
                "label": r.label,
                "plant": r.plant,
                "status": r.status,
                "note": r.note,
                **r.metrics,
            }
            for r in cmp.methods
        ],
    }
    write_metrics_json(out_dir / "compare.json", doc)
    if figures:
        _figure(cmp, out_dir / "compare.png")
    return table
