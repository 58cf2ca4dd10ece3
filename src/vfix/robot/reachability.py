"""Reachability of TCP samples for any robot, in seconds: IK on a time budget, margins per group.

:func:`reach_samples` is the tool: it takes groups of TCP poses (:class:`SampleGroup`, e.g. the
samples of a scenario's manifold from :func:`vfix.scenarios.reach.scenario_sample_groups`, or the
paper's scenes from :func:`paper_scene_groups`) and, for each sample,

1. rejects it without IK if it lies farther from the joint-1 origin o₁ than the arm reaches:
   r_max, the largest ‖p_tcp(q) − o₁‖ over the postures inside the limits (a numerical maximum,
   multi-start; 1 mm + 0.1 % of tolerance), capped by the reach bound (the sum of the distances
   between consecutive joint origins and the TCP: by the triangle inequality no posture reaches
   farther);
2. else runs the damped-least-squares IK (:func:`vfix.robot.ik.solve_ik`) from the previous
   reached sample of the group (warm start), then from ``q_home`` turned towards the target,
   ``q_home`` and seeded random postures, until one converges inside the limits or the sample's
   time budget is spent;
3. stops trying new samples when the overall budget is spent (they are reported "not tried").

It returns a :class:`ReachReport`: the per-sample status, posture and margins and a table of
margins per group (:class:`GroupMargins`: smallest σ_min(J_g), smallest joint-limit margin,
smallest reach margin). A progress line goes to stderr. Example::

    from vfix.robot import Robot
    from vfix.robot.reachability import paper_scene_groups, reach_samples
    report = reach_samples(Robot.from_urdf("my_arm.urdf", "tool0"), paper_scene_groups(), budget=5)
    print(report.table())

:func:`check_reachability` (the paper's scenes, one orientation, a dict of :class:`SceneReach`)
is kept as the paper-scenes mode and runs on the same core.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple, TextIO

import numpy as np
import pinocchio as pin

from vfix._validate import as_vector
from vfix.errors import ConfigurationError
from vfix.geometry.rotations import matrix_from_euler_zyx

if TYPE_CHECKING:
    from vfix.robot.robot import Robot

__all__ = [
    "NOT_TRIED",
    "OUT_OF_REACH",
    "PAPER_TOOL_EULER_ZYX",
    "REACHED",
    "UNREACHABLE",
    "GroupMargins",
    "ReachReport",
    "SampleGroup",
    "SceneReach",
    "check_reachability",
    "paper_scene_groups",
    "reach_bound",
    "reach_samples",
    "scene_samples",
]

PAPER_TOOL_EULER_ZYX: tuple[float, float, float] = (0.0, math.pi / 4, math.pi - 0.1)
"""Tool orientation σ_r of the paper's experiments, ZYX Euler angles [rad]."""

REACHED = 0
"""Sample status: the IK converged inside the joint limits."""
UNREACHABLE = 1
"""Sample status: no IK run converged inside the limits within the sample's time budget."""
OUT_OF_REACH = 2
"""Sample status: farther from the joint-1 origin than the arm reaches (no IK needed)."""
NOT_TRIED = 3
"""Sample status: the overall time budget was spent before this sample."""

STATUS_NAMES: dict[int, str] = {
    REACHED: "reached",
    UNREACHABLE: "unreachable",
    OUT_OF_REACH: "out of reach",
    NOT_TRIED: "not tried",
}


class SampleGroup(NamedTuple):
    """TCP poses that belong together (one manifold, one scene).

    Attributes:
        name: group name (a row of the margin table).
        positions: TCP positions (N, 3) [m], world frame, in an order where neighbours are
            close (warm starts follow it).
        euler_zyx: TCP orientations (N, 3) ZYX Euler angles [rad], or (3,) for all samples.
    """

    name: str
    positions: np.ndarray
    euler_zyx: np.ndarray


class GroupMargins(NamedTuple):
    """One row of the margin table: the margins of a group's reached samples.

    Attributes:
        name: group name.
        n_samples: samples in the group.
        n_reached: reached samples.
        n_unreachable: samples no IK run reached (``UNREACHABLE`` + ``OUT_OF_REACH``).
        n_not_tried: samples left when the overall budget was spent.
        min_sigma: smallest singular value of J_g (6, n) over the reached samples (nan if none).
        min_limit_margin: smallest distance of any joint to its limit [rad] (nan if none).
        worst_joint: the joint (1-based) with that margin (0 if none).
        min_reach_margin: smallest reach margin r_max − ‖p − o₁‖ [m] over the reached samples
            (over all samples if none was reached: negative = beyond the arm's reach).
        max_residual: largest IK residual ‖Δp‖ + ‖log(R_d Rᵀ)‖ [m + rad] of the reached samples.
    """

    name: str
    n_samples: int
    n_reached: int
    n_unreachable: int
    n_not_tried: int
    min_sigma: float
    min_limit_margin: float
    worst_joint: int
    min_reach_margin: float
    max_residual: float


class ReachReport(NamedTuple):
    """Result of :func:`reach_samples`.

    Attributes:
        groups: the margin table, one :class:`GroupMargins` per group.
        group: group index of each sample (N,).
        positions: target TCP positions (N, 3) [m].
        status: per-sample status (N,): ``REACHED``, ``UNREACHABLE``, ``OUT_OF_REACH``,
            ``NOT_TRIED``.
        q: IK posture (N, n) [rad] (nan rows where not reached).
        sigma_min: σ_min(J_g) at q (N,) (nan where not reached).
        limit_margin: smallest joint-limit distance at q (N,) [rad] (nan where not reached).
        reach_margin: r_max − ‖p − o₁‖ (N,) [m] for every sample.
        residual: IK residual (N,) [m + rad] (best run for unreachable samples, nan if none ran).
        ik_runs: IK runs per sample (N,).
        ik_iterations: damped-least-squares iterations per sample, all runs (N,).
        elapsed: wall time spent [s] (by the report's clock).
        budget: the overall budget [s] (inf: none).
        reach_radius: r_max, the largest TCP distance from the joint-1 origin over the postures
            inside the limits [m] (a numerical maximum, from below).
        reach_bound: the sum of link lengths from the joint-1 origin to the TCP [m] (no posture
            reaches farther).
    """

    groups: tuple[GroupMargins, ...]
    group: np.ndarray
    positions: np.ndarray
    status: np.ndarray
    q: np.ndarray
    sigma_min: np.ndarray
    limit_margin: np.ndarray
    reach_margin: np.ndarray
    residual: np.ndarray
    ik_runs: np.ndarray
    ik_iterations: np.ndarray
    elapsed: float
    budget: float
    reach_radius: float
    reach_bound: float

    @property
    def complete(self) -> bool:
        """True if every sample was tried (the budget did not cut the run short)."""
        return not bool(np.any(self.status == NOT_TRIED))

    @property
    def not_tried(self) -> np.ndarray:
        """Indices of the samples the budget left untried."""
        return np.flatnonzero(self.status == NOT_TRIED)

    @property
    def unreachable(self) -> np.ndarray:
        """Indices of the samples no IK run reached (``UNREACHABLE`` or ``OUT_OF_REACH``)."""
        return np.flatnonzero((self.status == UNREACHABLE) | (self.status == OUT_OF_REACH))

    def table(self) -> str:
        """The margin table as text (one row per group)."""
        head = (
            f"{'group':<28} {'samples':>7} {'reached':>7} {'unreach.':>8} {'not tried':>9} "
            f"{'min σ_min(J)':>12} {'min limit margin [rad]':>22} {'min reach margin [m]':>20}"
        )
        lines = [head, "-" * len(head)]
        for g in self.groups:
            lim = (
                "-"
                if not math.isfinite(g.min_limit_margin)
                else f"{g.min_limit_margin:.3f} (joint {g.worst_joint})"
            )
            sig = "-" if not math.isfinite(g.min_sigma) else f"{g.min_sigma:.3f}"
            rm = "-" if not math.isfinite(g.min_reach_margin) else f"{g.min_reach_margin:+.3f}"
            lines.append(
                f"{g.name[:28]:<28} {g.n_samples:>7} {g.n_reached:>7} {g.n_unreachable:>8} "
                f"{g.n_not_tried:>9} {sig:>12} {lim:>22} {rm:>20}"
            )
        budget = "no budget" if not math.isfinite(self.budget) else f"budget {self.budget:g} s"
        lines.append(
            f"{self.elapsed:.2f} s ({budget}); reach r_max ≈ {self.reach_radius:.3f} m "
            f"(bound {self.reach_bound:.3f} m) from the joint-1 origin"
        )
        return "\n".join(lines)


# ----------------------------------------------------------------------------- reach of the arm
def _tcp_frame_id(robot: Robot) -> int:
    return int(robot.model.getFrameId(robot.tcp_frame))


def reach_bound(robot: Robot) -> tuple[np.ndarray, float]:
    """Joint-1 origin o₁ (3,) [m] (world) and the reach bound [m]: Σ of the distances between
    consecutive joint origins and from the last joint to the TCP. By the triangle inequality no
    posture puts the TCP farther than the bound from o₁ (o₁ lies on joint 1's axis, fixed)."""
    model = robot.model
    data = model.createData()
    q = np.clip(np.zeros(model.nq), robot.q_min, robot.q_max)
    pin.forwardKinematics(model, data, q)
    o1 = np.array(data.oMi[1].translation)
    bound = sum(
        float(np.linalg.norm(model.jointPlacements[j].translation)) for j in range(2, model.njoints)
    )
    frame = model.frames[_tcp_frame_id(robot)]
    bound += float(np.linalg.norm(frame.placement.translation))
    return o1, bound


def _reach_radius(robot: Robot, o1: np.ndarray, n: int = 1024, seed: int = 0) -> float:
    """The arm's reach r_max [m]: the largest ‖p_tcp(q) − o₁‖ over postures inside the limits,
    from ``n`` seeded random postures, the best 8 of them then pushed outwards by damped least
    squares on the position (each step accepted only if the distance grows, kept in the limits).
    A numerical maximum: from below, within a few mm of the true reach for serial arms."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -math.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, math.pi)
    model = robot.model
    data = model.createData()
    fid = _tcp_frame_id(robot)

    def dist(q: np.ndarray) -> float:
        pin.forwardKinematics(model, data, q)
        return float(np.linalg.norm(pin.updateFramePlacement(model, data, fid).translation - o1))

    Qs = rng.uniform(lo, hi, size=(n, robot.nq))
    d = np.array([dist(q) for q in Qs])
    best = float(d.max())
    for q in Qs[np.argsort(d)[-8:]]:
        cur = dist(q)
        step = 0.3
        for _ in range(60):
            p, _ = robot.fk(q)
            u = (p - o1) / max(np.linalg.norm(p - o1), 1e-12)
            Jv = robot.jacobian(q)[:3]
            g = Jv.T @ u  # d‖p − o₁‖/dq
            if np.linalg.norm(g) < 1e-10:
                break
            q_new = np.clip(q + step * g / np.linalg.norm(g), lo, hi)
            new = dist(q_new)
            if new > cur:
                q, cur = q_new, new
                step = min(step * 1.5, 0.5)
            else:
                step *= 0.5
                if step < 1e-6:
                    break
        best = max(best, cur)
    return best


# ----------------------------------------------------------------------------- progress line
class _Progress:
    """``reach: k/N samples, u unreachable, t/B s`` on stderr: redrawn on a terminal (≤ 4 Hz),
    else one line per tenth of the samples."""

    def __init__(self, total: int, label: str, stream: TextIO | None) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = -1e9
        self._tenth = -1

    def __call__(self, done: int, unreachable: int, elapsed: float, budget: float) -> None:
        now = time.perf_counter()
        b = "" if not math.isfinite(budget) else f"/{budget:g}"
        text = (
            f"{self.label}: {done}/{self.total} samples, {unreachable} unreachable, "
            f"{elapsed:.1f}{b} s"
        )
        if self.tty:
            if now - self._last >= 0.25 or done >= self.total:
                self._last = now
                self.stream.write("\r" + text)
                self.stream.flush()
        else:
            tenth = (10 * done) // self.total
            if tenth > self._tenth:
                self._tenth = tenth
                self.stream.write(text + "\n")
                self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


# ----------------------------------------------------------------------------- the core
def _as_groups(groups: Sequence[SampleGroup]) -> list[SampleGroup]:
    out = []
    for g in groups:
        pts = np.atleast_2d(np.asarray(g.positions, dtype=np.float64))
        if pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
            raise ConfigurationError(
                f"positions of group {g.name!r} must be a finite (N, 3) array, got shape "
                f"{np.shape(g.positions)}",
                name="positions",
                value=g.name,
            )
        eul = np.asarray(g.euler_zyx, dtype=np.float64)
        if eul.shape == (3,):
            eul = np.broadcast_to(eul, pts.shape)
        if eul.shape != pts.shape or not np.all(np.isfinite(eul)):
            raise ConfigurationError(
                f"euler_zyx of group {g.name!r} must be finite, (3,) or (N, 3) with N = "
                f"{len(pts)}, got shape {np.shape(g.euler_zyx)}",
                name="euler_zyx",
                value=g.name,
            )
        out.append(SampleGroup(str(g.name), pts, eul))
    return out


def _check_budget(value: float | None, name: str) -> float:
    if value is None:
        return math.inf
    v = float(value)
    if not v > 0.0:
        raise ConfigurationError(
            f"{name} must be > 0 s (or None), got {value!r}", name=name, value=value
        )
    return v


def _group_row(
    robot: Robot,
    name: str,
    sel: np.ndarray,
    status: np.ndarray,
    Q: np.ndarray,
    sigma: np.ndarray,
    lmargin: np.ndarray,
    rmargin: np.ndarray,
    residual: np.ndarray,
) -> GroupMargins:
    """The margin-table row of the samples ``sel`` (N,) bool."""
    st = status[sel]
    ok = st == REACHED
    n_unreach = int(np.sum((st == UNREACHABLE) | (st == OUT_OF_REACH)))
    n_left = int(np.sum(st == NOT_TRIED))
    if not ok.any():
        r_all = float(np.min(rmargin[sel])) if sel.any() else math.nan
        return GroupMargins(
            name, int(sel.sum()), 0, n_unreach, n_left, math.nan, math.nan, 0, r_all, math.nan
        )
    lm = lmargin[sel][ok]
    j = int(np.argmin(lm))
    worst_joint = int(np.argmin(robot.limit_margin(Q[sel][ok][j]))) + 1
    return GroupMargins(
        name,
        int(sel.sum()),
        int(ok.sum()),
        n_unreach,
        n_left,
        float(np.min(sigma[sel][ok])),
        float(lm[j]),
        worst_joint,
        float(np.min(rmargin[sel][ok])),
        float(np.max(residual[sel][ok])),
    )


def reach_samples(
    robot: Robot,
    groups: Sequence[SampleGroup],
    *,
    budget: float | None = 10.0,
    sample_budget: float | None = 0.05,
    warm_start: bool = True,
    n_random_seeds: int = 24,
    tol_position: float = 1e-9,
    tol_rotation: float = 1e-9,
    max_iterations: int = 100,
    seed: int = 0,
    progress: bool | TextIO = True,
    label: str = "reach",
    clock: Callable[[], float] = time.perf_counter,
) -> ReachReport:
    """IK at every sample of ``groups`` on a time budget; margins per sample and per group.

    Args:
        robot: the :class:`vfix.robot.Robot` (any number of joints the IK takes).
        groups: the samples, :class:`SampleGroup` each (positions (N, 3) [m], orientations).
        budget: overall time budget [s]; samples not started when it is spent are ``NOT_TRIED``
            (an IK run under way finishes: the overrun is at most one run, a few ms). None: none.
        sample_budget: time budget per sample [s]: no new IK run starts after it (the warm start
            and the aimed ``q_home`` always run). None: all seeds.
        warm_start: start from the previous reached sample of the group first.
        n_random_seeds: seeded random postures tried after the preferred starts.
        tol_position: IK position tolerance [m]; tol_rotation: rotation tolerance [rad].
        max_iterations: iterations per IK run.
        seed: seed of the random postures (results are deterministic for a given budget outcome).
        progress: True: a progress line on stderr; a text stream: there; False: none.
        label: the progress line's prefix.
        clock: time source [s] (``time.perf_counter``; tests pass a fake one).

    Returns:
        :class:`ReachReport`.

    Raises:
        ConfigurationError: bad shapes, budgets <= 0.
    """
    from vfix.robot.ik import _aimed_home, _random_seeds, solve_ik

    budget_s = _check_budget(budget, "budget")
    sample_s = _check_budget(sample_budget, "sample_budget")
    gs = _as_groups(groups)
    t0 = clock()
    o1, bound = reach_bound(robot)
    r_max = min(_reach_radius(robot, o1), bound)
    # beyond the reach r_max (+ 1 mm and 0.1 % for the numerical maximum): no IK
    reject = min(bound, r_max * 1.001 + 1e-3) + 1e-9
    n = robot.nq
    N = sum(len(g.positions) for g in gs)
    group_idx = (
        np.concatenate([np.full(len(g.positions), i) for i, g in enumerate(gs)])
        if gs
        else np.zeros(0, int)
    )
    P = np.concatenate([g.positions for g in gs]) if gs else np.zeros((0, 3))
    status = np.full(N, NOT_TRIED, dtype=np.int64)
    Q = np.full((N, n), np.nan)
    sigma = np.full(N, np.nan)
    lmargin = np.full(N, np.nan)
    residual = np.full(N, np.nan)
    runs = np.zeros(N, dtype=np.int64)
    iters = np.zeros(N, dtype=np.int64)
    dist = np.linalg.norm(P - o1, axis=1) if N else np.zeros(0)
    rmargin = r_max - dist
    opts = dict(
        tol_position=float(tol_position),
        tol_rotation=float(tol_rotation),
        max_iterations=int(max_iterations),
    )
    seeds = _random_seeds(robot, int(n_random_seeds), int(seed))
    show = progress is not False
    bar = _Progress(N, label, None if progress is True else progress) if show else None  # type: ignore[arg-type]
    k = 0
    n_unreach = 0
    for g in gs:
        q_prev: np.ndarray | None = None
        for p, eul in zip(g.positions, g.euler_zyx, strict=True):
            if clock() - t0 >= budget_s:
                break
            if dist[k] > reject:
                status[k] = OUT_OF_REACH
                n_unreach += 1
                k += 1
                continue
            R_d = matrix_from_euler_zyx(eul)
            t_s = clock()
            starts: list[np.ndarray] = []
            if warm_start and q_prev is not None:
                starts.append(q_prev)
            aimed = _aimed_home(robot, p)
            starts.extend([s for s in (aimed, robot.q_home) if s is not None])
            n_preferred = len(starts)
            found = None
            best = math.inf
            for i, s in enumerate([*starts, *seeds]):
                if i >= n_preferred and (clock() - t_s >= sample_s or clock() - t0 >= budget_s):
                    break
                res = solve_ik(robot, p, R_d, s, **opts)
                runs[k] += 1
                iters[k] += res.iterations
                err = res.position_error + res.rotation_error
                best = min(best, err)
                if res.converged:
                    found = res
                    break
            if found is None:
                status[k] = UNREACHABLE
                residual[k] = best
                n_unreach += 1
                q_prev = None
            else:
                q = found.q
                status[k] = REACHED
                Q[k] = q
                residual[k] = found.position_error + found.rotation_error
                sigma[k] = float(np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1])
                lmargin[k] = float(np.min(robot.limit_margin(q)))
                q_prev = q
            k += 1
            if bar is not None:
                bar(k, n_unreach, clock() - t0, budget_s)
        else:
            continue
        break
    if bar is not None:
        bar(k, n_unreach, clock() - t0, budget_s)
        bar.close()
    rows = [
        _group_row(robot, g.name, group_idx == i, status, Q, sigma, lmargin, rmargin, residual)
        for i, g in enumerate(gs)
    ]
    return ReachReport(
        groups=tuple(rows),
        group=group_idx,
        positions=P,
        status=status,
        q=Q,
        sigma_min=sigma,
        limit_margin=lmargin,
        reach_margin=rmargin,
        residual=residual,
        ik_runs=runs,
        ik_iterations=iters,
        elapsed=float(clock() - t0),
        budget=budget_s,
        reach_radius=float(r_max),
        reach_bound=float(bound),
    )


# ----------------------------------------------------------------------------- the paper's scenes
class SceneReach(NamedTuple):
    """Reachability of one scene (:func:`check_reachability`).

    Attributes:
        name: scene name.
        n_samples: number of sampled TCP positions.
        n_reached: how many IK reached (residual within tolerance, inside the limits).
        min_sigma: smallest singular value of J_g over the reached samples [m/rad mixed units].
        min_margin: smallest distance of any joint to its limit [rad].
        worst_joint: joint (1-based) with that smallest margin.
        worst_point: TCP position (3,) [m] with that smallest margin.
        max_residual: largest IK residual (position [m] + rotation [rad]) over reached samples.
    """

    name: str
    n_samples: int
    n_reached: int
    min_sigma: float
    min_margin: float
    worst_joint: int
    worst_point: np.ndarray
    max_residual: float


def _ring(center: np.ndarray, radius: float, n: int, z: float) -> np.ndarray:
    ph = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack(
        (center[0] + radius * np.cos(ph), center[1] + radius * np.sin(ph), np.full(n, z))
    )


def scene_samples(density: int = 1) -> dict[str, np.ndarray]:
    """TCP-position samples of the SPEC §7 scenes, each (N, 3) [m].

    Scenes: ``start`` ([1.094, 0.02, 1.077], Example 4's start), ``circle`` (Examples 1 and 3:
    centre [0.83, 0, 0.9], horizontal, radii 0.13 / 0.15 / 0.17 m, heights 0.9 ± 0.05 m),
    ``paraboloid`` (36) (σ_t = [θ1 + 0.83, θ2, 12.5 (θ1² + θ2²) + 0.6], |θi| <= 0.12),
    ``cylinder`` (Example 4: wall r 0.2 m about x = 0.9, y = 0, z 0.7–1.1 m, the floor disc
    z = 0.7 m, the dome h 0.2 m, r 0.076 m about x = 0.95, y = 0), ``spline_box`` (Example 2's
    path region x 0.7–1.0, |y| <= 0.2, z 0.8–1.0 m).

    Args:
        density: integer >= 1 multiplying the number of samples per direction.
    """
    if not isinstance(density, int) or density < 1:
        raise ConfigurationError(
            f"density must be an integer >= 1, got {density!r}", name="density", value=density
        )
    k = density
    out: dict[str, np.ndarray] = {"start": np.array([[1.094, 0.02, 1.077]])}
    c = np.array([0.83, 0.0, 0.9])
    out["circle"] = np.concatenate(
        [_ring(c, r, 72 * k, z) for r in (0.13, 0.15, 0.17) for z in (0.85, 0.9, 0.95)]
    )
    t = np.linspace(-0.12, 0.12, 12 * k + 1)
    t1, t2 = (a.ravel() for a in np.meshgrid(t, t))
    out["paraboloid"] = np.column_stack((t1 + 0.83, t2, 12.5 * (t1**2 + t2**2) + 0.6))
    axis = np.array([0.9, 0.0, 0.0])
    wall = [_ring(axis, 0.2, 36 * k, z) for z in np.linspace(0.7, 1.1, 8 * k + 1)]
    floor = [_ring(axis, r, 36 * k, 0.7) for r in np.linspace(0.04, 0.2, 4 * k + 1)]
    dome_axis = np.array([0.95, 0.0, 0.0])
    dome = [
        _ring(dome_axis, r, 36 * k, 0.7 + 0.2 * (1.0 - (r / 0.076) ** 2))
        for r in np.linspace(0.019, 0.076, 3 * k + 1)
    ]
    centre_points = np.array([[0.9, 0.0, 0.7], [0.95, 0.0, 0.9]])
    out["cylinder"] = np.concatenate([*wall, *floor, *dome, centre_points])
    g = np.linspace(0.0, 1.0, 5 * k + 1)
    gx, gy, gz = (a.ravel() for a in np.meshgrid(g, g, g, indexing="ij"))
    out["spline_box"] = np.column_stack((0.7 + 0.3 * gx, -0.2 + 0.4 * gy, 0.8 + 0.2 * gz))
    return out


def paper_scene_groups(
    density: int = 1, euler_zyx: Any = PAPER_TOOL_EULER_ZYX
) -> list[SampleGroup]:
    """The paper's scenes (:func:`scene_samples`) as :class:`SampleGroup` s, one orientation
    ``euler_zyx`` (3,) [rad] (default σ_r of the paper) at every sample."""
    euler = as_vector(euler_zyx, "euler_zyx", 3)
    return [SampleGroup(name, pts, euler) for name, pts in scene_samples(density).items()]


def check_reachability(
    robot: Robot,
    samples: dict[str, np.ndarray] | None = None,
    euler_zyx: Any = PAPER_TOOL_EULER_ZYX,
    *,
    warm_start: bool = False,
    budget: float | None = 60.0,
    sample_budget: float | None = 0.5,
    progress: bool | TextIO = False,
    **ik_kwargs: Any,
) -> dict[str, SceneReach]:
    """The paper-scenes mode: IK at every sample, singularity and joint-limit margins per scene.

    Runs :func:`reach_samples` on ``samples`` (default :func:`scene_samples`) with one tool
    orientation; see there for the budgets.

    Args:
        robot: the robot.
        samples: ``{name: (N, 3) positions}``; default :func:`scene_samples`.
        euler_zyx: tool orientation (3,) [rad] used at every sample.
        warm_start: start each IK from the previous sample's solution first.
        budget: overall time budget [s] (None: none); sample_budget: per sample [s].
        progress: progress line on stderr (or a stream).
        **ik_kwargs: ``tol_position``, ``tol_rotation``, ``max_iterations``, ``n_random_seeds``,
            ``seed`` of :func:`reach_samples`.

    Returns:
        ``{name: SceneReach}``; samples not reached (or not tried) count in ``n_samples`` only.
    """
    euler = as_vector(euler_zyx, "euler_zyx", 3)
    samples = scene_samples() if samples is None else samples
    groups = [SampleGroup(name, np.atleast_2d(pts), euler) for name, pts in samples.items()]
    ik_kwargs.setdefault("tol_position", 1e-11)
    ik_kwargs.setdefault("tol_rotation", 1e-11)
    ik_kwargs.setdefault("max_iterations", 200)
    rep = reach_samples(
        robot,
        groups,
        budget=budget,
        sample_budget=sample_budget,
        warm_start=warm_start,
        progress=progress,
        **ik_kwargs,
    )
    out: dict[str, SceneReach] = {}
    for i, (g, row) in enumerate(zip(groups, rep.groups, strict=True)):
        sel = np.flatnonzero((rep.group == i) & (rep.status == REACHED))
        if len(sel):
            j = sel[int(np.argmin(rep.limit_margin[sel]))]
            worst_point = rep.positions[j].copy()
        else:
            worst_point = np.full(3, np.nan)
        out[g.name] = SceneReach(
            g.name,
            row.n_samples,
            row.n_reached,
            row.min_sigma if row.n_reached else math.inf,
            row.min_limit_margin if row.n_reached else math.inf,
            row.worst_joint,
            worst_point,
            row.max_residual if row.n_reached else 0.0,
        )
    return out
