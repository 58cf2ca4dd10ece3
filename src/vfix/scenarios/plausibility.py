"""Plausibility of a built scenario, checked before the first sample (docs/safety.md).

:func:`check_scenario` runs every check on a :class:`~vfix.scenarios.scenario.BuiltScenario`
and raises :class:`vfix.errors.ScenarioError` naming the file, the key, the value, the limit
and what to do. The checks:

* **resources** (:func:`check_resources`): the log of N = duration/dt samples fits the memory
  budget (:func:`log_budget_bytes`), the MuJoCo timestep dt/substeps is at least
  :data:`MIN_TIMESTEP`, and the estimated wall time is below :data:`MAX_WALL_TIME`.
* **discrete-time stability** (:func:`check_loop_poles`): every continuous-time pole s of the
  laws' error dynamics (roots of s³ + a2 s² + a1 s + a0 and s² + a_o2 s + a_o1 of the dynamic
  law, s = −a of the kinematic law) and of the reference impedances (m s² + d s + k) must be
  realizable by the sampled loop at the plant's dt: the forward-Euler image z = 1 + s·dt of
  the pole must lie inside the unit circle with a factor-2 margin, i.e.
  |s|·dt ≤ ζ = −Re(s)/|s| (the Euler limit is 2ζ), and |s|·dt ≤ 0.5 (the pole's time constant
  spans at least two samples). Kinematic laws: a ≤ ω_c/2 of the velocity servo as well.
* **soft springs**: the normal stiffness k⊥ of a soft guidance fixture must be > 0 (k⊥ = 0 is
  no fixture across the manifold).
* **start pose vs manifold** (guidance): the TCP must start within :data:`START_TOLERANCE` of a
  hard fixture's manifold (within F/k⊥ for :data:`START_FORCE` of a soft one); a fixture that
  pulls in at a bounded speed (``[fixture] pull_in``, the default of hard fixtures) within
  :data:`MAX_PULL_IN`.
* **reach**: the start's closest point on the manifold, and for a path every point along it,
  lies within the arm's reach (:data:`REACH_MARGIN` of the farthest TCP position over the
  joint ranges, measured from the base).
* **reference within the feasible neighbourhood**: the largest deviation ‖ξ^p(t)‖ of the
  reference over the whole run (sampled every 10 ms), times the largest curvature κ of the
  manifold, is at most :data:`CURVATURE_MARGIN` (|ξ| stays below half the radius of curvature,
  where β of (6) would vanish). Paths: κ = ‖σ' × σ''‖/‖σ'‖³ along the curve; surfaces: the
  largest principal curvature |κ_1|, |κ_2| (eigenvalues of the shape operator I⁻¹ II) over the
  bounded domain, or over ±:data:`SURFACE_NEIGHBOURHOOD` in θ about the start's closest point
  of an unbounded one (where β_2 = (1 − κ_1 ξ)(1 − κ_2 ξ) of (6) must stay positive).
* **model and plant the laws can survive** (:func:`check_model_plant`): the plant's gravity
  vector within :data:`GRAVITY_RATIO` · |g| of the model's, the plant's payload the model does
  not know at most :data:`MAX_PAYLOAD_ERROR` kg (a dynamic law compensates the model's
  gravity only), the plant's torque limits at least :data:`TORQUE_MARGIN` times the gravity
  torque of the plant (model plus payload) at the start pose (otherwise the arm cannot even
  hold itself up there).
"""

from __future__ import annotations

import contextlib
import math
import os
from typing import Any

import numpy as np

from vfix.errors import ScenarioError, VfixError

__all__ = [
    "BYTES_PER_SAMPLE",
    "CURVATURE_MARGIN",
    "MAX_PULL_IN",
    "MAX_WALL_TIME",
    "MIN_TIMESTEP",
    "REACH_MARGIN",
    "START_FORCE",
    "START_TOLERANCE",
    "check_loop_poles",
    "check_model_plant",
    "check_resources",
    "check_scenario",
    "log_budget_bytes",
]

BYTES_PER_SAMPLE = 122 * 8
"""Log memory per sample [bytes]: the runner's 62 float64 columns plus ~60 of telemetry."""
MIN_TIMESTEP = 1e-6
"""Smallest MuJoCo timestep dt/substeps [s] accepted (the arm's fastest modes are ~1 ms)."""
MAX_WALL_TIME = 4 * 3600.0
"""Largest estimated wall time [s] of one run (:func:`estimated_wall_time`)."""
START_TOLERANCE = 0.005
"""Largest start distance [m] of the TCP from a hard guidance fixture's manifold."""
MAX_PULL_IN = 0.1
"""Largest start distance [m] a fixture with pull-in (``[fixture] pull_in``) may pull in from."""
START_FORCE = 25.0
"""Largest initial spring force k⊥·distance [N] of a soft guidance fixture at the start."""
REACH_MARGIN = 0.98
"""Fraction of the arm's largest TCP distance from the base that counts as reachable."""
CURVATURE_MARGIN = 0.5
"""Largest κ·‖ξ^p‖ accepted for a reference deviation (1 is the border of (6))."""
SURFACE_NEIGHBOURHOOD = 0.3
"""Half-width [parameter units, m for the built-in surfaces] of the θ box about the start's
closest point where an unbounded surface's curvature is sampled."""
GRAVITY_RATIO = 0.1
"""Largest ‖g_plant − g_model‖ / ‖g_model‖ accepted (the model compensates its own g only)."""
MAX_PAYLOAD_ERROR = 2.0
"""Largest plant payload [kg] beyond the model's (``[plant] payload_mass`` −
``[robot] model_payload_mass``): the supervisor's model residual trips at 20 N (≈ 2 kg)."""
TORQUE_MARGIN = 1.2
"""The plant's torque limits must exceed its gravity torque at the start pose by this factor."""
_SAMPLE_COST = 60e-6  # [s] controller + runner per sample (measured ~20-40 µs, margin)
_SUBSTEP_COST = 5e-6  # [s] one MuJoCo step of the six-axis arm (~2-3 µs, margin)


def log_budget_bytes() -> int:
    """Largest log a run may allocate [bytes]: 2 GiB, or half the physical memory if less."""
    budget = 2 * 2**30
    with contextlib.suppress(ValueError, OSError, AttributeError):
        phys = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        budget = min(budget, phys // 2)
    return budget


def estimated_wall_time(samples: int, substeps: int) -> float:
    """Pessimistic wall time [s] of a run: samples · (60 µs + substeps · 5 µs)."""
    return samples * (_SAMPLE_COST + substeps * _SUBSTEP_COST)


def check_resources(
    duration: Any, dt: float, substeps: int, *, file: str | None, key: str = "duration"
) -> float:
    """Validate ``duration`` [s] against dt, the memory and the time budget; returns it.

    Raises:
        ScenarioError: not a finite number > 0, shorter than dt, a log beyond
            :func:`log_budget_bytes`, a timestep below :data:`MIN_TIMESTEP`, or an estimated
            wall time beyond :data:`MAX_WALL_TIME`.
    """
    if isinstance(duration, bool) or not isinstance(duration, int | float):
        raise ScenarioError(
            f"must be a number of seconds, got {duration!r}", file=file, key=key, value=duration
        )
    d = float(duration)
    if not (math.isfinite(d) and d > 0.0):
        raise ScenarioError(
            f"must be a finite number of seconds > 0, got {duration!r}",
            file=file,
            key=key,
            value=duration,
        )
    n = round(d / dt)
    if n < 1:
        raise ScenarioError(
            f"= {d:g} s is shorter than one control period dt = {dt:g} s",
            file=file,
            key=key,
            value=duration,
        )
    h = dt / substeps
    if h < MIN_TIMESTEP:
        raise ScenarioError(
            f"= {substeps} gives a MuJoCo timestep dt/substeps = {h:.3g} s below "
            f"{MIN_TIMESTEP:g} s: use fewer substeps (the default 2 resolves the arm)",
            file=file,
            key="plant.substeps",
            value=substeps,
        )
    need = n * BYTES_PER_SAMPLE
    budget = log_budget_bytes()
    if need > budget:
        raise ScenarioError(
            f"= {d:g} s at dt = {dt:g} s is {n} samples, a log of about {need / 2**30:.1f} GiB "
            f"(limit {budget / 2**30:.1f} GiB): shorten it to at most "
            f"{budget / BYTES_PER_SAMPLE * dt:.0f} s or raise dt",
            file=file,
            key=key,
            value=duration,
        )
    wall = estimated_wall_time(n, substeps)
    if wall > MAX_WALL_TIME:
        raise ScenarioError(
            f"= {d:g} s with {substeps} substeps per period would take about {wall / 3600:.1f} h "
            f"(limit {MAX_WALL_TIME / 3600:g} h): shorten the run or use fewer substeps",
            file=file,
            key=key,
            value=duration,
        )
    return d


def _poles(coeffs: Any) -> np.ndarray:
    """Roots of the monic polynomial with (highest first) coefficients ``coeffs``."""
    return np.roots(np.asarray(coeffs, dtype=np.float64))


def pole_problem(poles: Any, dt: float) -> str | None:
    """None if every pole is realizable at dt (module docstring), else why not."""
    for s in np.atleast_1d(np.asarray(poles, dtype=np.complex128)):
        mag = abs(s)
        if not np.isfinite(mag):
            return f"pole {s:.4g} is not finite"
        if s.real >= 0.0:
            return f"pole {s:.4g} 1/s is not stable (Re s >= 0)"
        zeta = -s.real / mag
        if mag * dt > min(zeta, 0.5):
            return (
                f"pole {s:.4g} 1/s has |s| dt = {mag * dt:.3g} > {min(zeta, 0.5):.3g} "
                f"(damping ratio {zeta:.2f}): too fast for dt = {dt:g} s"
            )
    return None


def _law(controller: Any) -> Any:
    inner = getattr(controller, "inner", None)
    return inner if inner is not None and hasattr(inner, "gains") else controller


def check_loop_poles(controller: Any, dt: float, *, file: str, key: str, servo_wc: float) -> None:
    """The discrete-time stability check of the module docstring for one controller."""
    from vfix.control.gains import DynamicGains, KinematicGains

    law = _law(controller)
    gains = getattr(law, "gains", None)
    checks: list[tuple[str, Any]] = []
    if isinstance(gains, DynamicGains):
        for name in ("a_eta", "a_xi"):
            a0, a1, a2 = getattr(gains, name)
            # a0 = 0: the printed second-order law (20), no integral state (no pole at 0)
            coeffs = [1.0, a2, a1, a0] if a0 != 0.0 else [1.0, a2, a1]
            checks.append((f"gains.{name}", _poles(coeffs)))
        a1, a2 = gains.a_o
        checks.append(("gains.a_o", _poles([1.0, a2, a1])))
    elif isinstance(gains, KinematicGains):
        for name in ("a_eta", "a_xi", "a_r"):
            a = float(getattr(gains, name))
            checks.append((f"gains.{name}", np.array([-a])))
            if servo_wc > 0 and a > 0.5 * servo_wc:
                raise ScenarioError(
                    f"= {a:g} 1/s is faster than half the velocity servo's bandwidth "
                    f"ω_c = {servo_wc:.4g} rad/s: the servo cannot follow; keep a <= "
                    f"{0.5 * servo_wc:.4g} 1/s",
                    file=file,
                    key=f"{key}.gains.{name}",
                    value=a,
                )
    imp = getattr(law, "impedance", None)
    for part in ("tangential", "normal", "rotational"):
        p = getattr(imp, part, None)
        if p is None or getattr(p, "nonlinear", False):
            continue
        m, d, k = float(p.m), float(p.d), float(p.k)
        checks.append((f"impedance.{part}", _poles([1.0, d / m, k / m]) if k > 0 else [-d / m]))
    for name, poles in checks:
        why = pole_problem(poles, dt)
        if why is not None:
            raise ScenarioError(
                f"{why}; the sampled loop cannot realize it stably (bound: |s| dt <= "
                "min(zeta, 0.5), docs/safety.md): lower the gains or the stiffness, or "
                "raise the mass / damping",
                file=file,
                key=f"{key}.{name}",
            )


def _base(robot: Any) -> np.ndarray:
    """World position [m] of the robot's base: its ``base_link`` frame if it has one (a built-in
    arm mounted by ``[robot] base_position``), else the world origin."""
    try:
        return np.asarray(robot.fk(robot.q_home, frame="base_link")[0], dtype=np.float64)
    except (VfixError, AttributeError, TypeError, ValueError):
        return np.zeros(3)


def _reach(robot: Any) -> float:
    """Largest distance [m] of the TCP from the base over 400 random joint configurations."""
    cached = getattr(robot, "_vfix_reach", None)
    if cached is not None:
        return float(cached)
    rng = np.random.default_rng(0)
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -np.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, np.pi)
    base = _base(robot)
    reach = 0.0
    for q in rng.uniform(lo, hi, size=(400, robot.nq)):
        reach = max(reach, float(np.linalg.norm(np.asarray(robot.fk(q)[0]) - base)))
    with contextlib.suppress(AttributeError):
        robot._vfix_reach = reach
    return reach


def _curve_samples(curve: Any, n: int = 64) -> np.ndarray:
    dom = np.asarray(curve.domain, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(dom)) or dom[1] - dom[0] > 1e3:
        return np.zeros((0, 4, 3))
    return np.array([curve.derivatives(float(th)) for th in np.linspace(dom[0], dom[1], n)])


def check_guidance_geometry(built: Any, file: str) -> None:
    """Start pose, reach and reference checks of the module docstring (guidance fixtures)."""
    fixture = built.fixture
    manifold = built.manifolds[0]
    robot = built.robot
    p0 = np.asarray(robot.fk(built.q0)[0], dtype=np.float64)
    proj = manifold.closest_point(p0)
    dist = abs(float(proj.distance))
    level = getattr(fixture, "level", "hard")
    pull_in = getattr(fixture, "pull_in", None)
    law = _law(built.controller)
    k_n = float(getattr(getattr(getattr(law, "impedance", None), "normal", None), "k", 0.0) or 0)
    if level == "soft" and not callable(getattr(law.impedance.normal, "k", None)) and k_n <= 0:
        raise ScenarioError(
            "= 0 N/m: a soft guidance fixture without a normal spring does not guide; give "
            "k > 0 (Table IV: 5000 N/m) or use level = 'hard'",
            file=file,
            key="fixture.impedance.normal.k",
            value=k_n,
        )
    if pull_in:
        limit, how = MAX_PULL_IN, " of pull-in"
    elif level == "hard":
        limit, how = START_TOLERANCE, ""
    else:
        limit, how = max(START_TOLERANCE, START_FORCE / k_n), f" = {START_FORCE:g} N / k"
    if dist > limit:
        raise ScenarioError(
            f"the start pose is {1e3 * dist:.1f} mm from the {level} fixture's manifold "
            f"(limit {1e3 * limit:.1f} mm{how}): the fixture would pull the tool onto it on "
            f"its own; start on the manifold (closest point {np.round(proj.point, 4).tolist()})",
            file=file,
            key="robot.start_position",
        )
    reach = REACH_MARGIN * _reach(robot)
    points = [np.asarray(proj.point, dtype=np.float64)]
    samples = _curve_samples(manifold) if int(manifold.k) == 1 else np.zeros((0, 4, 3))
    points.extend(samples[:, 0, :])
    base = _base(robot)
    for p in points:
        r = float(np.linalg.norm(p - base))
        if not r <= reach:
            raise ScenarioError(
                f"the manifold passes through {np.round(p, 3).tolist()} m, {r:.3f} m from the "
                f"robot base, beyond the arm's reach {reach:.3f} m: move or shrink it",
                file=file,
                key="manifold[0]",
            )
    dev = getattr(law, "deviation", None)
    if dev is None or not callable(dev):
        return
    if int(manifold.k) == 1:
        if not samples.shape[0]:
            return
        d1, d2 = samples[:, 1, :], samples[:, 2, :]
        speed = np.linalg.norm(d1, axis=1)
        kappa = np.linalg.norm(np.cross(d1, d2), axis=1) / np.maximum(speed, 1e-12) ** 3
        k_max = float(np.max(kappa))
    else:
        k_max = _surface_curvature(manifold, np.asarray(proj.theta, dtype=np.float64))
    if not (math.isfinite(k_max) and k_max > 0.0):
        return
    t = np.arange(0.0, float(built.duration), 0.01)
    values = np.array([np.atleast_1d(np.asarray(dev(float(ti)).value, float)) for ti in t])
    if not values.size:
        return
    xi_max = float(np.max(np.linalg.norm(values, axis=1)))
    if xi_max * k_max > CURVATURE_MARGIN:
        raise ScenarioError(
            f"the reference deviation reaches |xi| = {xi_max:.4g} m, "
            f"{xi_max * k_max:.2f} of the smallest radius of curvature "
            f"{1.0 / k_max:.4g} m (limit {CURVATURE_MARGIN:g}): the reference leaves the "
            f"feasible neighbourhood (6); keep the amplitude <= {CURVATURE_MARGIN / k_max:.4g} m",
            file=file,
            key="fixture.deviation",
            value=round(xi_max, 6),
        )


def _surface_curvature(surface: Any, theta0: np.ndarray, n: int = 17) -> float:
    """Largest |principal curvature| [1/m] of ``surface`` over its bounded domain, or over
    ±:data:`SURFACE_NEIGHBOURHOOD` about ``theta0`` (2,) in unbounded directions."""
    dom = np.asarray(surface.domain, dtype=np.float64).reshape(2, 2)
    axes = []
    for i in range(2):
        lo, hi = dom[i]
        c = float(theta0[i])
        lo = lo if math.isfinite(lo) else c - SURFACE_NEIGHBOURHOOD
        hi = hi if math.isfinite(hi) else c + SURFACE_NEIGHBOURHOOD
        lo, hi = max(lo, c - 1e3), min(hi, c + 1e3)
        axes.append(np.unique(np.append(np.linspace(lo, hi, n), c)))
    k_max = 0.0
    for a in axes[0]:
        for b in axes[1]:
            try:
                jet = surface.derivatives(np.array([a, b]))
            except (VfixError, ValueError, ArithmeticError):  # outside a patch: not sampled
                continue
            d1 = np.asarray(jet.d1, dtype=np.float64)
            d2 = np.asarray(jet.d2, dtype=np.float64)
            nrm = np.cross(d1[0], d1[1])
            ln = float(np.linalg.norm(nrm))
            if not ln > 0.0:
                continue
            nrm /= ln
            first = d1 @ d1.T
            second = np.einsum("ijk,k->ij", d2, nrm)
            try:
                shape_op = np.linalg.solve(first, second)
            except np.linalg.LinAlgError:
                continue
            kap = np.abs(np.linalg.eigvals(shape_op))
            if np.all(np.isfinite(kap)):
                k_max = max(k_max, float(np.max(kap)))
    return k_max


def check_model_plant(built: Any, file: str) -> None:
    """The model/plant checks of the module docstring (:data:`GRAVITY_RATIO`,
    :data:`MAX_PAYLOAD_ERROR`, :data:`TORQUE_MARGIN`)."""
    plant = built.plant
    robot = built.robot
    g_plant = _plant_gravity(plant)
    g_model = _model_gravity(robot)
    if g_plant is not None and g_model is not None:
        gm = float(np.linalg.norm(g_model))
        if float(np.linalg.norm(g_plant - g_model)) > GRAVITY_RATIO * max(gm, 1.0):
            raise ScenarioError(
                f"= {np.round(g_plant, 3).tolist()} m/s^2: the controller's model has "
                f"g = {np.round(g_model, 3).tolist()} m/s^2 and compensates only that (limit "
                f"{100 * GRAVITY_RATIO:g} % of |g|); remove the key or give the model the same",
                file=file,
                key="plant.gravity",
                value=np.round(g_plant, 3).tolist(),
            )
    cfg = getattr(plant, "config", None)
    m_plant = float(getattr(cfg, "payload_mass", 0.0) or 0.0)
    m_model = float(getattr(robot, "payload_mass", 0.0) or 0.0)
    if m_plant - m_model > MAX_PAYLOAD_ERROR:
        raise ScenarioError(
            f"= {m_plant:g} kg, {m_plant - m_model:g} kg more than the controller's model knows "
            f"(robot.model_payload_mass = {m_model:g} kg; limit {MAX_PAYLOAD_ERROR:g} kg): the "
            "laws would not hold the arm; give robot.model_payload_mass the same mass",
            file=file,
            key="plant.payload_mass",
            value=m_plant,
        )
    tau_max = np.asarray(getattr(plant, "tau_max", np.full(6, np.inf)), dtype=np.float64)
    q0 = np.asarray(built.q0, dtype=np.float64)
    try:
        g_tau = np.abs(np.asarray(robot.gravity(q0), dtype=np.float64))
        if m_plant > m_model:
            heavier = robot.with_payload(
                m_plant - m_model, com=np.asarray(getattr(cfg, "payload_com", np.zeros(3)))
            )
            g_tau = np.maximum(g_tau, np.abs(np.asarray(heavier.gravity(q0), dtype=np.float64)))
    except (VfixError, ValueError, ArithmeticError):  # the model cannot say: nothing to compare
        return
    short = np.flatnonzero(tau_max < TORQUE_MARGIN * g_tau)
    if short.size:
        i = int(short[0])
        raise ScenarioError(
            f"[{i}] = {tau_max[i]:.4g} N m is below {TORQUE_MARGIN:g} x the gravity torque "
            f"{g_tau[i]:.4g} N m of joint {i} at the start pose: the arm cannot hold itself "
            f"there; raise it to at least {TORQUE_MARGIN * g_tau[i]:.4g} N m",
            file=file,
            key="plant.torque_limits",
            value=float(tau_max[i]),
        )


def _model_gravity(robot: Any) -> np.ndarray | None:
    """The controller model's gravity vector (3,) [m/s²] (Pinocchio's), or None."""
    try:
        return np.asarray(robot.model.gravity.linear, dtype=np.float64).reshape(3).copy()
    except (AttributeError, ValueError):
        return None


def _plant_gravity(plant: Any) -> np.ndarray | None:
    """The plant's gravity vector (3,) [m/s²] (its MuJoCo model's), or None."""
    model = getattr(plant, "model", None)
    opt = getattr(model, "opt", None)
    g = getattr(opt, "gravity", None)
    if g is None:
        return None
    return np.asarray(g, dtype=np.float64).reshape(3).copy()


def check_scenario(built: Any) -> None:
    """Every plausibility check of the module docstring on a built scenario."""
    file = str(built.scenario.file)
    plant = built.plant
    dt = float(plant.dt)
    check_resources(built.duration, dt, int(plant.config.substeps), file=file)
    kind = getattr(built.scenario, "kind", "guidance")
    key = "fixture" if kind == "guidance" else "region"
    wc = 2.0 * math.pi * float(getattr(plant.config, "servo_bandwidth_hz", 0.0))
    wc = wc if plant.command_mode == "velocity" else 0.0
    check_loop_poles(built.controller, dt, file=file, key=key, servo_wc=wc)
    check_model_plant(built, file)
    if kind == "guidance" and built.fixture is not None:
        check_guidance_geometry(built, file)
