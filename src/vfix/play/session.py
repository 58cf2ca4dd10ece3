"""The playground's state: a scenario's plant and fixture driven by a hand you move.

:class:`PlaySession` holds everything ``vfix play`` shows, without a browser (the viser UI in
:mod:`vfix.play.app` only calls it):

* the scenario, loaded and built as ``vfix run`` does (:func:`vfix.scenarios.load_scenario`),
  with optional overrides of its TOML data (hard/soft, dynamic/kinematic, impedance, gains:
  :func:`fixture_overrides`);
* the operator: the scenario's scripted operators are replaced by the simulated hand of
  :class:`vfix.sim.HandOperator` — a spring-damper f = K_h (p_d − p) − D_h v pulling the TCP
  towards the hand target p_d, which the user drags — plus, on request, a
  :class:`vfix.sim.ScriptedPush` along the manifold frame (normal, binormal, tangent);
* :meth:`PlaySession.advance` runs n control periods through :func:`vfix.sim.run` (continuing
  the run: ``reset=False`` after the first chunk), keeps a few seconds of history for the
  plots and, while recording, the chunks for :meth:`PlaySession.stop_recording`, which writes
  ``log.npz`` and ``metrics.json`` exactly as ``vfix run`` does;
* :meth:`PlaySession.readout`: the displayed numbers, from PLANT truth (the logged TCP pose
  and the applied operator wrench): the transversal deviation ξ from the fixture's manifold
  (path: [ξ1, ξ3] = [e_⊥ᵀ r, e_⋔ᵀ r]; surface: ξ1 = e_⊥ᵀ r of (9); forbidden region: the
  signed distance to the region boundary, positive inside), the operator force split along
  and across the manifold, the controller mode, and the fixture's bound for ξ.

The bound shown next to ξ: a soft guidance fixture yields to the transversal force τ_⊥ with its
normal impedance, so in steady state ξ = τ_⊥ / k_⊥ (eq. (23b) at rest, :attr:`Readout.predicted`);
τ_⊥ is the whole operator force across the manifold — with the hand still holding the tool, a
push F is partly taken by the hand's spring K_h, τ_⊥ ≈ F − K_h ξ, so ξ ≈ F / (k_⊥ + K_h).

A hard fixture holds ξ ≡ 0; its bound is the paper's measured
deviation under a push, 0.4 mm (Example 2, Fig. 11: :data:`HARD_BOUND`); a forbidden region's
is its penetration in Example 4, 0.2 mm (:data:`REGION_BOUND`).
"""

from __future__ import annotations

import copy
import math
import threading
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from vfix.errors import ConfigurationError
from vfix.scenarios import load_scenario
from vfix.scenarios.scenario import BuiltScenario, Scenario

__all__ = [
    "HARD_BOUND",
    "PUSH_DIRECTIONS",
    "REGION_BOUND",
    "FixtureSettings",
    "History",
    "PlaySession",
    "Readout",
    "fixture_overrides",
]

HARD_BOUND = 4e-4
"""Display bound [m] of |ξ| for a hard guidance fixture: the paper's Example 2 (< 0.4 mm)."""

REGION_BOUND = 2e-4
"""Display bound [m] of the penetration of a hard forbidden region: the paper's Example 4."""

PUSH_DIRECTIONS = ("normal", "binormal", "tangent")
"""Push directions of the manifold frame (a surface's "binormal" is its second tangent t2)."""

_SURFACE_AXES = {"normal": "normal", "binormal": "tangent2", "tangent": "tangent1"}

DEFAULT_HAND = {
    "stiffness": 300.0,
    "damping": 25.0,
    "rot_stiffness": 1.5,
    "rot_damping": 0.1,
    "max_force": 60.0,
}
"""The hand of Examples 1–4 (K_h [N/m], D_h [N s/m], rotational [N m/rad, N m s/rad], ‖f‖ max
[N]); a scenario's own ``[[operator]] type = "hand"`` entry replaces these values."""

HISTORY_RATE = 50.0
"""Samples per second kept for the live plots [Hz]."""


# ----------------------------------------------------------------------------- settings
@dataclass
class FixtureSettings:
    """What the playground's controls change in a scenario (None: keep the file's value).

    Attributes:
        level: ``"hard"`` or ``"soft"`` (guidance fixtures).
        law: ``"dynamic"`` or ``"kinematic"`` (guidance fixtures).
        normal_stiffness: k_⊥ [N/m] of a soft fixture (Table IV: 5000).
        normal_damping: d_⊥ [N s/m] (Table IV: 150).
        tangential_damping: d_∥ [N s/m] (Table IV: 90).
        tangential_mass: m_∥ [kg] (Table IV: 3).
        bandwidth_eta, bandwidth_xi: closed-loop bandwidths ω [rad/s] of the tangential and
            transversal position loops. Dynamic law: a triple pole at −ω, (s + ω)³, i.e.
            a = (ω³, 3ω², 3ω) (Table III is ω_η = 17, ω_ξ = 26); kinematic law: a = ω
            (Tables VI, VII: 5–15 s⁻¹).
    """

    level: str | None = None
    law: str | None = None
    normal_stiffness: float | None = None
    normal_damping: float | None = None
    tangential_damping: float | None = None
    tangential_mass: float | None = None
    bandwidth_eta: float | None = None
    bandwidth_xi: float | None = None


def _deep_merge(base: dict[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def fixture_overrides(data: Mapping[str, Any], settings: FixtureSettings) -> dict[str, Any]:
    """The scenario data (a parsed TOML document) with ``settings`` applied.

    Guidance scenarios change ``[fixture]``; forbidden-region scenarios ``[region]`` (its
    controller takes the same impedance table and kinematic gains). Invalid values are left to
    the scenario builder, whose :class:`~vfix.errors.ScenarioError` names the key.
    """
    data = copy.deepcopy(dict(data))
    kind = data.get("kind", "guidance")
    section = "fixture" if kind == "guidance" else "region"
    table: dict[str, Any] = dict(data.get(section, {}))
    if kind == "guidance":
        if settings.level is not None:
            table["level"] = settings.level
        if settings.law is not None:
            table["law"] = settings.law
    law = table.get("law", "dynamic") if kind == "guidance" else "kinematic"
    imp: dict[str, Any] = {}
    if settings.normal_damping is not None:
        imp.setdefault("normal", {})["d"] = float(settings.normal_damping)
    if settings.tangential_damping is not None:
        imp.setdefault("tangential", {})["d"] = float(settings.tangential_damping)
    if settings.tangential_mass is not None:
        imp.setdefault("tangential", {})["m"] = float(settings.tangential_mass)
    if imp:
        table["impedance"] = _deep_merge(table.get("impedance", {}), imp)
    if settings.normal_stiffness is not None and table.get("level", "hard") == "soft":
        table["normal_stiffness"] = float(settings.normal_stiffness)
    if settings.level == "hard" or law != table.get("law", law):
        table.pop("normal_stiffness", None)
    if settings.law is not None or settings.level is not None:
        # a gains preset of one law does not fit the other
        gains = table.get("gains")
        if isinstance(gains, dict) and "preset" in gains and settings.law is not None:
            table.pop("gains")
    if settings.bandwidth_eta is not None or settings.bandwidth_xi is not None:
        w_eta = settings.bandwidth_eta or (17.0 if law == "dynamic" else 5.0)
        w_xi = settings.bandwidth_xi or (26.0 if law == "dynamic" else 5.0)
        if law == "dynamic":
            table["gains"] = {
                "a_eta": [w_eta**3, 3.0 * w_eta**2, 3.0 * w_eta],
                "a_xi": [w_xi**3, 3.0 * w_xi**2, 3.0 * w_xi],
                "a_o": [2700.0, 90.0],
            }
        else:
            table["gains"] = {"a_eta": float(w_eta), "a_xi": float(w_xi), "a_r": 12.0}
    data[section] = table
    if kind == "guidance" and table.get("level") == "hard":
        table.pop("normal_stiffness", None)
    return data


# ----------------------------------------------------------------------------- readout
class Readout(NamedTuple):
    """The numbers the playground shows for the latest sample (plant truth).

    Attributes:
        t: simulated time [s].
        p_tcp: (3,) TCP position [m].
        xi: transversal coordinates [m]: path (2,) [ξ1, ξ3], surface (1,) ξ1, forbidden region
            (1,) the signed distance to the boundary (positive feasible). A moving fixture
            (a deviation Δσ(t), eqs. (34)/(35)) is drawn at its nominal pose and ξ is shown
            relative to its reference: ξ − ξ^p(t) with ξ^p = Δσ(t) from the controller.
        deviation: the displayed deviation [m]: ‖ξ‖ (path), ξ1 (surface), signed distance
            (region).
        force: (3,) operator force [N], world.
        force_along: ‖tangential part‖ of the operator force [N].
        force_across: transversal part [N] (path ‖[e_⊥, e_⋔]ᵀ f‖, surface / region e_⊥ᵀ f).
        predicted: the soft fixture's steady-state |ξ| for the current transversal force,
            |f_⊥| / k_⊥ [m] (NaN for hard fixtures and regions).
        bound: the display bound of |ξ| (hard: :data:`HARD_BOUND`), of the penetration
            (region: :data:`REGION_BOUND`), or NaN (soft: see ``predicted``).
        mode: controller mode index; ``mode_name`` its name.
        pushing: a scripted push is in progress.
    """

    t: float
    p_tcp: np.ndarray
    xi: np.ndarray
    deviation: float
    force: np.ndarray
    force_along: float
    force_across: float
    predicted: float
    bound: float
    mode: int
    mode_name: str
    pushing: bool


@dataclass
class History:
    """The last seconds of decimated samples for the live plots (:data:`HISTORY_RATE`).

    Attributes:
        seconds: kept length [s].
        t, eta, xi, force_along, force_across, mode: deques of floats (``eta``/``xi`` hold
            the first coordinate η1, ξ1 of the controller telemetry / plant truth).
    """

    seconds: float = 6.0
    t: deque = field(default_factory=deque)
    eta: deque = field(default_factory=deque)
    xi: deque = field(default_factory=deque)
    force_along: deque = field(default_factory=deque)
    force_across: deque = field(default_factory=deque)
    mode: deque = field(default_factory=deque)

    def append(self, t: float, eta: float, xi: float, along: float, across: float, mode: int):
        """Add one sample and drop those older than ``seconds``."""
        for d, x in zip(
            (self.t, self.eta, self.xi, self.force_along, self.force_across, self.mode),
            (t, eta, xi, along, across, mode),
            strict=True,
        ):
            d.append(float(x))
        while self.t and self.t[-1] - self.t[0] > self.seconds:
            for d in (self.t, self.eta, self.xi, self.force_along, self.force_across, self.mode):
                d.popleft()

    def arrays(self) -> dict[str, np.ndarray]:
        """The history as arrays (n,) keyed ``t, eta, xi, force_along, force_across, mode``."""
        return {
            k: np.fromiter(getattr(self, k), dtype=float)
            for k in ("t", "eta", "xi", "force_along", "force_across", "mode")
        }

    def clear(self) -> None:
        """Forget all samples."""
        for d in (self.t, self.eta, self.xi, self.force_along, self.force_across, self.mode):
            d.clear()


# ----------------------------------------------------------------------------- session
class PlaySession:
    """A live closed loop: scenario plant + controller, a draggable hand, scripted pushes.

    Thread safety: the UI thread calls :meth:`set_hand_target`, :meth:`push`,
    :meth:`start_recording` etc. while the loop thread calls :meth:`advance`; every method
    takes the session's lock.

    Args:
        scenario: a built-in scenario name, a scenario file path, or a loaded
            :class:`~vfix.scenarios.scenario.Scenario`.
        settings: overrides of the fixture (:class:`FixtureSettings`).
        seed: the scenario's random seed (sensor noise) override.
        hand: hand parameters replacing :data:`DEFAULT_HAND` / the scenario's hand
            (keys ``stiffness``, ``damping``, ``rot_stiffness``, ``rot_damping``,
            ``max_force``).
        history_seconds: length of the plot history [s].

    Raises:
        ScenarioError: the scenario does not exist or is invalid (the loader's message).
    """

    def __init__(
        self,
        scenario: str | Path | Scenario,
        settings: FixtureSettings | None = None,
        *,
        seed: int | None = None,
        hand: Mapping[str, float] | None = None,
        history_seconds: float = 6.0,
    ) -> None:
        self._lock = threading.RLock()
        base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self.source = base
        self.settings = settings or FixtureSettings()
        self.seed = seed
        self._hand_override = dict(hand or {})
        self.history = History(seconds=history_seconds)
        self._build()

    # ------------------------------------------------------------------ building
    def _build(self) -> None:
        from vfix.sim import HandOperator

        base = self.source
        data = fixture_overrides(base.data, self.settings)
        self.scenario = Scenario(name=base.name, file=base.file, data=data)
        built: BuiltScenario = self.scenario.build(seed=self.seed)
        self.built = built
        self.robot = built.robot
        self.plant = built.plant
        # the supervised loop of `vfix run` ([supervisor], on by default); the bare law's
        # gains and impedance are read from bare_controller
        self.controller = built.loop_controller
        self.bare_controller = built.controller
        self.dt = float(self.plant.dt)
        self.kind = self.scenario.kind
        self.manifold = built.manifolds[0] if self.kind == "guidance" else None
        self.moving = bool(getattr(built.fixture, "dynamic_manifold", False))
        self.region = built.region
        params = dict(DEFAULT_HAND)
        for op in data.get("operator", []) or []:
            if isinstance(op, dict) and op.get("type") == "hand":
                params.update({k: float(op[k]) for k in DEFAULT_HAND if k in op})
                break
        params.update(self._hand_override)
        self.hand_params = params
        p0, _R0 = self.robot.fk(built.q0)
        self.hand = HandOperator(
            params["stiffness"],
            params["damping"],
            np.asarray(p0, dtype=float),
            rot_stiffness=params["rot_stiffness"],
            rot_damping=params["rot_damping"],
            max_force=params["max_force"],
            noise_dt=self.dt,
        )
        self.hand_target = np.asarray(p0, dtype=float).copy()
        self._pending_target: np.ndarray | None = None
        self.gripping = True
        self._push: Any = None
        self._push_info: tuple[str, float, float] | None = None
        self._operator: Any = self.hand
        self._started = False
        self._recording: list[Any] | None = None
        self._last_log: Any = None
        self._theta: Any = None
        self._patch_theta: list[Any] = [None] * (len(built.region.patches) if built.region else 0)
        self._described: dict[str, Any] = {}
        self.history.clear()
        self.built.operator = self._operator
        self._decimate = max(1, round(1.0 / (HISTORY_RATE * self.dt)))
        self._readout, _ = self._measure_readout(0.0, np.asarray(p0, dtype=float), np.zeros(3), 0)

    @property
    def fixture_stiffness(self) -> float:
        """k_⊥ [N/m] of a soft guidance fixture (NaN for hard fixtures and regions)."""
        fx = self.built.fixture
        if fx is None or getattr(fx, "level", "hard") != "soft":
            return math.nan
        k = fx.normal_stiffness if fx.normal_stiffness is not None else fx.impedance.normal.k
        return float(k) if not callable(k) else math.nan

    @property
    def level(self) -> str:
        """``"hard"`` or ``"soft"`` (a forbidden region is hard)."""
        fx = self.built.fixture
        return str(getattr(fx, "level", "hard")) if fx is not None else "hard"

    @property
    def law(self) -> str:
        """``"dynamic"`` or ``"kinematic"`` (a forbidden region runs kinematic laws)."""
        fx = self.built.fixture
        return str(getattr(fx, "law", "kinematic")) if fx is not None else "kinematic"

    @property
    def mode_names(self) -> list[str]:
        """Names of the controller modes (index = mode value)."""
        return [str(s) for s in getattr(self.controller, "mode_names", None) or []]

    def configure(self, settings: FixtureSettings) -> None:
        """Rebuild the scenario with new fixture settings (back to its start pose).

        Raises:
            ScenarioError: an invalid value (the builder's message names the key); the
                session keeps its previous scenario then.
        """
        with self._lock:
            old = self.settings
            self.settings = settings
            try:
                self._build()
            except Exception:
                self.settings = old
                self._build()
                raise

    def reset(self) -> None:
        """Back to the scenario's start: plant, controller, hand, history (recording stops)."""
        with self._lock:
            self._build()

    # ------------------------------------------------------------------ inputs
    @property
    def t(self) -> float:
        """Simulated time of the next sample [s]."""
        return float(self.plant.t)

    def set_hand_target(self, p: Any) -> None:
        """Move the hand target p_d (3,) [m] (applied before the next chunk)."""
        target = np.asarray(p, dtype=float).reshape(3)
        if not np.all(np.isfinite(target)):
            raise ConfigurationError(
                f"hand target must be finite (3,) [m], got {p!r}", name="target", value=p
            )
        with self._lock:
            self._pending_target = target.copy()

    def set_gripping(self, on: bool) -> None:
        """Hold the tool with the hand (True) or let go (False: no hand force)."""
        with self._lock:
            self.gripping = bool(on)
            self._update_operator()

    def push(
        self, direction: str, magnitude: float, duration: float = 1.5, ramp: float = 0.2
    ) -> None:
        """Start a scripted push now: ``magnitude`` [N] along the manifold frame's
        ``direction`` (:data:`PUSH_DIRECTIONS`) at the TCP's closest point, for ``duration``
        [s] with cosine ramps of ``ramp`` [s] (:class:`vfix.sim.ScriptedPush`).

        For a forbidden region the frame is that of the nearest patch at the moment of the
        push (held fixed in the world during it); its normal points into the forbidden side.

        Raises:
            ConfigurationError: an unknown direction or a bad duration/ramp.
        """
        from vfix.sim import ScriptedPush

        if direction not in PUSH_DIRECTIONS:
            raise ConfigurationError(
                f"push direction must be one of {list(PUSH_DIRECTIONS)}, got {direction!r}",
                name="direction",
                value=direction,
            )
        with self._lock:
            t0 = self.t
            if self.manifold is not None:
                name = direction if self.manifold.k == 1 else _SURFACE_AXES[direction]
                push = ScriptedPush(
                    t0, duration, name, magnitude, frame="manifold", ramp=ramp,
                    manifold=self.manifold,
                )  # fmt: skip
            else:
                frame = self._region_frame(self._readout.p_tcp)
                axis = {"tangent": 0, "binormal": 1, "normal": 2}[direction]
                push = ScriptedPush(t0, duration, frame[:, axis], magnitude, ramp=ramp)
            push.reset()
            self._push = push
            self._push_info = (direction, float(magnitude), t0 + float(duration))
            self._update_operator()

    def _update_operator(self) -> None:
        from vfix.sim import CompositeOperator, ZeroOperator

        ops = [op for op in (self.hand if self.gripping else None, self._push) if op is not None]
        if not ops:
            self._operator = ZeroOperator()
        elif len(ops) == 1:
            self._operator = ops[0]
        else:
            self._operator = CompositeOperator(ops)
        self.built.operator = self._operator

    def _region_frame(self, p: np.ndarray) -> np.ndarray:
        """Columns (t1, t2, n) at the nearest patch's closest point; n into the forbidden side."""
        return self._region_query(p, self.t)[1]

    def _region_query(self, p: np.ndarray, t: float) -> tuple[float, np.ndarray]:
        """Signed distance to the region (:meth:`ForbiddenRegion.signed_distance`: the least
        s_fr ξ1 over the patches whose closest point is interior; +inf if none) and the frame
        (t1, t2, n) at the nearest patch (n into the forbidden side; identity if none), with
        every patch's projection warm-started from the previous query."""
        best = None
        for i, patch in enumerate(self.region.patches):
            pr = patch.project(p, t, self._patch_theta[i])
            self._patch_theta[i] = pr.theta
            if not patch.interior(pr.theta):
                continue
            d = patch.feasible_side * float(pr.distance)
            if best is None or d < best[0]:
                best = (d, patch, pr)
        if best is None:
            return math.inf, np.eye(3)
        d, patch, pr = best
        n = -patch.feasible_side * np.asarray(pr.normal, dtype=float)
        a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        t1 = a - (a @ n) * n
        t1 /= np.linalg.norm(t1)
        return d, np.column_stack([t1, np.cross(n, t1), n])

    # ------------------------------------------------------------------ loop
    def advance(self, n: int) -> Any:
        """Simulate n control periods (wall-clock pacing is the caller's,
        :class:`~vfix.play.pacing.RealTimePacer`). Returns the chunk's
        :class:`~vfix.sim.log.SimLog`."""
        from vfix.sim import run

        if int(n) < 1:
            raise ConfigurationError(f"n must be >= 1, got {n!r}", name="n", value=n)
        with self._lock:
            if self._pending_target is not None:
                self.hand_target = self._pending_target
                self.hand.target = self._pending_target
                self._pending_target = None
            if self._push_info is not None and self.t >= self._push_info[2]:
                self._push = None
                self._push_info = None
                self._update_operator()
            first = not self._started
            log = run(
                self.plant, self.controller, self._operator, int(n) * self.dt,
                robot=self.robot, reset=first, describe=first,
            )  # fmt: skip
            if first:
                self._described = {k: log.meta[k] for k in ("plant", "robot_description")}
            self._started = True
            self._last_log = log
            if self._recording is not None:
                self._recording.append(log)
            self._ingest(log)
            return log

    def _ingest(self, log: Any) -> None:
        """History (and the displayed readout) from the samples k ≡ 0 mod the decimation."""
        eta = log.telemetry.get("eta")
        k0 = round(float(log.t[0]) / self.dt) if len(log) else 0
        first = (-k0) % self._decimate
        last = None
        for i in range(first, len(log), self._decimate):
            last, xi_plot = self._sample_readout(log, i)
            eta_i = float(eta[i].reshape(-1)[0]) if eta is not None else math.nan
            self.history.append(last.t, eta_i, xi_plot, last.force_along, last.force_across,
                                last.mode)  # fmt: skip
        if last is not None:
            self._readout = last

    def _sample_readout(self, log: Any, i: int) -> tuple[Readout, float]:
        ref = log.telemetry.get("xi_ref") if self.moving else None
        return self._measure_readout(
            float(log.t[i]), log.p_tcp[i], log.wrench_true[i, :3], int(log.mode[i]),
            None if ref is None else np.asarray(ref[i], dtype=float).reshape(-1),
        )  # fmt: skip

    def readout_of(self, log: Any, i: int) -> Readout:
        """The :class:`Readout` of sample i of a log of this scenario (replay)."""
        return self._sample_readout(log, i)[0]

    def series(self, log: Any) -> dict[str, np.ndarray]:
        """The plot series of a whole log (replay), at :data:`HISTORY_RATE`: arrays (n,)
        ``t, eta, xi, force_along, force_across, mode`` as :meth:`History.arrays`."""
        step = max(1, round(1.0 / (HISTORY_RATE * float(log.dt))))
        h = History(seconds=math.inf)
        eta = log.telemetry.get("eta")
        for i in range(0, len(log), step):
            r, xi_plot = self._sample_readout(log, i)
            eta_i = float(eta[i].reshape(-1)[0]) if eta is not None else math.nan
            h.append(r.t, eta_i, xi_plot, r.force_along, r.force_across, r.mode)
        return h.arrays()

    def _measure_readout(
        self, t: float, p: np.ndarray, f: np.ndarray, mode: int, xi_ref: Any = None
    ) -> tuple[Readout, float]:
        """The readout of one sample and the ξ value plotted for it (ξ1 or the distance);
        ``xi_ref``: a moving fixture's reference ξ^p = Δσ(t) at that sample."""
        p = np.asarray(p, dtype=float).copy()
        f = np.asarray(f, dtype=float).copy()
        predicted = bound = math.nan
        if self.manifold is not None:
            pr = self.manifold.closest_point(p, self._theta)
            self._theta = pr.theta
            if self.manifold.k == 1:
                xi = np.asarray(pr.xi, dtype=float)
                if xi_ref is not None:
                    xi = xi - xi_ref[:2]
                frame = np.asarray(pr.frame, dtype=float)
                along = abs(float(frame[:, 0] @ f))
                across = float(np.hypot(frame[:, 1] @ f, frame[:, 2] @ f))
                deviation = float(np.linalg.norm(xi))
                xi_plot = float(xi[0])
            else:
                normal = np.asarray(pr.normal, dtype=float)
                xi = np.array([float(pr.distance)])
                if xi_ref is not None:
                    xi = xi - xi_ref[:1]
                across = float(normal @ f)
                along = float(np.linalg.norm(f - across * normal))
                deviation = float(xi[0])
                xi_plot = deviation
            if self.level == "soft":
                k = self.fixture_stiffness
                predicted = abs(across) / k if k > 0 else math.nan
            else:
                bound = HARD_BOUND
        else:
            d, frame = self._region_query(p, t)
            xi = np.array([d])
            deviation = d
            xi_plot = d if math.isfinite(d) else math.nan
            across = float(frame[:, 2] @ f)
            along = float(np.linalg.norm(f - across * frame[:, 2]))
            bound = REGION_BOUND
        names = self.mode_names
        readout = Readout(
            t=t, p_tcp=p, xi=xi, deviation=deviation, force=f, force_along=along,
            force_across=across, predicted=predicted, bound=bound, mode=mode,
            mode_name=names[mode] if 0 <= mode < len(names) else str(mode),
            pushing=self._push_info is not None and t < self._push_info[2],
        )  # fmt: skip
        return readout, xi_plot

    def readout(self) -> Readout:
        """The numbers of the latest history sample (:data:`HISTORY_RATE`; see
        :class:`Readout`)."""
        with self._lock:
            return self._readout

    def joint_positions(self) -> np.ndarray:
        """q (6,) [rad] of the latest logged sample (the start pose before the first)."""
        with self._lock:
            if self._last_log is None or len(self._last_log) == 0:
                return np.asarray(self.built.q0, dtype=float).copy()
            return np.asarray(self._last_log.q[-1], dtype=float).copy()

    # ------------------------------------------------------------------ recording
    @property
    def recording(self) -> bool:
        """True between :meth:`start_recording` and :meth:`stop_recording`."""
        return self._recording is not None

    def start_recording(self) -> None:
        """Keep every simulated sample from now on (until :meth:`stop_recording`)."""
        with self._lock:
            self._recording = []

    def stop_recording(self, out_dir: str | Path, *, figures: bool = False) -> Path:
        """Write the recorded samples as ``vfix run`` does: ``out_dir/log.npz`` and
        ``out_dir/metrics.json`` (and the scenario's figures if ``figures``).

        Returns:
            The path of ``log.npz``.

        Raises:
            ConfigurationError: not recording, or nothing recorded yet.
        """
        from vfix.report.summary import summarize, write_outputs
        from vfix.sim.log import SimLog

        with self._lock:
            chunks = self._recording
            self._recording = None
            if not chunks:
                raise ConfigurationError(
                    "nothing recorded: start recording and let the simulation run first",
                    name="recording",
                    value=0 if chunks is not None else None,
                )
            meta = dict(chunks[-1].meta)  # the plant's counters are cumulative
            meta.update(self._described)
            meta.pop("wall_time_s", None)
            meta.pop("realtime_factor", None)
            meta["scenario"] = self.scenario.name
            meta["scenario_file"] = str(self.scenario.file)
            meta["recorded_by"] = "vfix play"
            log = SimLog.concatenate(chunks, meta=meta)
            metrics = summarize(self.built, log)
            out = Path(out_dir)
            write_outputs(self.built, log, metrics, out, figures=figures)
            return out / "log.npz"
