"""Constrained joint-velocity optimization fixture (paper Sec. I, method (iv)).

One quadratic program per sample (Funda et al.; Li & Taylor; the vector-field inequalities of
DQ Robotics / sawConstraintController):

    min_q̇   ‖J_g q̇ − ẋ_op‖²_W + λ ‖q̇‖²
    s.t.    n_iᵀ J_t q̇ = −a_ξ ξ_i              guidance: every normal n_i of the path/surface
            n_iᵀ J_t q̇ ≥ −γ d_i + n_iᵀ ḋ_i      forbidden region: every nearby patch i
            −s q̇_max ≤ q̇ ≤ s q̇_max             joint velocity limits

with ẋ_op = [v_adm; ω_ref]: v_adm the admittance velocity of the operator force (m v̇ + d v =
f_op, as a force filter, :class:`~vfix.baselines._common.ForceAdmittance`), ω_ref = a_r log(R_d
Rᵀ) the hard-orientation hold; J_t the translational rows of J_g; ξ_i = n_iᵀ(p − σ_t(θ*)) and
d_i the signed distance to patch i (> 0 on its feasible side, n_i pointing there; ḋ_i the
velocity of a moving patch, 0 if static);
W = diag(w_t I₃, w_r I₃). The QP is solved by :mod:`qpsolvers` (``pip install 'vfix[qp]'``;
DAQP by default, any installed qpsolvers backend by name, e.g. ``"osqp"`` or ``"proxqp"``).

What it can express: hard guidance on a path or surface (the equality rows) and hard forbidden
regions of any number of patches, edges and corners included (several inequality rows active at
once, no state machine), together with joint velocity limits (and any further linear
constraint). What it cannot: the constraints hold for the linearization at the sample instants
only — between samples, and for the curvature the linearization misses, the tool drifts
(second order in the step), so the sample time must be short against the speed; the
constraint is on the commanded velocity, the velocity servo's tracking error is not seen; no
impedance normal to the constraint (soft constraints need slack variables with a weight, not
a spring), no dynamic fixtures here; the per-sample cost is that of a QP solve; when the
constraints are infeasible (velocity limits against the pull-back) the solver fails and the
fixture commands zero velocity for that sample.
"""

from __future__ import annotations

import logging
import math
from typing import Any, ClassVar, NamedTuple

import numpy as np

from vfix._validate import as_nonnegative, as_positive, as_vector
from vfix.baselines._common import (
    ForceAdmittance,
    ManifoldTracker,
    OrientationTarget,
    RegionTracker,
    check_robot,
    constraint_kind,
    nb_orientation_rate,
    nb_qp_terms,
    step_wrench,
)
from vfix.control.contract import ControllerBase
from vfix.control.gains import KinematicGains
from vfix.errors import ConfigurationError, MissingDependency

__all__ = ["QPConstraints", "QPFixture", "import_qpsolvers"]

logger = logging.getLogger(__name__)

_INSTALL = "pip install 'vfix[qp]'"


def import_qpsolvers() -> Any:
    """Import :mod:`qpsolvers` or raise :class:`MissingDependency` naming the extra."""
    try:
        import qpsolvers
    except ImportError as exc:
        raise MissingDependency(
            "the QP baseline (vfix.baselines.QPFixture) needs qpsolvers and a QP backend: "
            f"{_INSTALL}"
        ) from exc
    return qpsolvers


class QPConstraints(NamedTuple):
    """The linearized constraints of one sample, in the "≥ / =" form of the module docstring.

    Attributes:
        A_eq: (m_eq, 6) equality rows n_iᵀ J_t (guidance), m_eq = 3 − k or 0.
        b_eq: (m_eq,) right-hand sides −a_ξ ξ_i [m/s].
        G_ge: (m_in, 6) inequality rows n_iᵀ J_t (forbidden region, nearby patches).
        h_ge: (m_in,) lower bounds −γ d_i + n_iᵀ ḋ_i [m/s].
        lb, ub: (6,) joint velocity bounds [rad/s] (±inf where unlimited).
    """

    A_eq: np.ndarray
    b_eq: np.ndarray
    G_ge: np.ndarray
    h_ge: np.ndarray
    lb: np.ndarray
    ub: np.ndarray


class QPFixture(ControllerBase):
    """Constrained joint-velocity optimization fixture (method (iv)), velocity command.

    Args:
        robot: :class:`vfix.robot.Robot` (6 DOF).
        constraint: a guidance Curve/Surface (equality rows), or a forbidden region with
            ``patches`` (:class:`vfix.fixtures.ForbiddenRegion`; inequality rows).
        dt: sample time [s] (default 1 ms).
        gains: :class:`~vfix.control.KinematicGains`: ``a_xi`` [1/s] is the pull-back gain of
            the guidance rows (and the default γ), ``a_r`` [1/s] the orientation gain;
            ``a_eta`` is not used. Default Table VI (a_ξ = 15, a_r = 12).
        gamma: γ [1/s] of the forbidden-region rows n_iᵀ J_t q̇ ≥ −γ d_i (default a_ξ).
        activation_distance: a patch gets a row when d_i < this [m] (default 0.05).
        mass: admittance mass m >= 0 [kg] (default 3, Table IV m_∥).
        damping: admittance damping d > 0 [N s/m] (default 90, Table IV d_∥).
        weights: (w_t [1], w_r [m²/rad²]) of W (default (1, 1)).
        regularization: λ >= 0 [m²] of λ‖q̇‖² (default 1e-6: keeps P positive definite).
        velocity_limit_scale: s > 0, the bounds are s · robot.dq_max (default 1).
        solver: qpsolvers backend name (default ``"daqp"``).
        solver_options: keyword arguments for the backend (default for DAQP:
            ``primal_tol=1e-10``).
        orientation_reference: R_d as ZYX angles (3,) [rad]; None: σ_r(θ*) of a guidance
            manifold, else the orientation measured at reset.

    Raises:
        MissingDependency: qpsolvers or the chosen backend is not installed.

    Attributes:
        command_mode: ``"velocity"``.
        last_constraints: :class:`QPConstraints` of the last sample.
        last_solution: q̇ of the last QP (6,) [rad/s], or None if the solver failed.
    """

    command_mode: ClassVar[str] = "velocity"
    name: ClassVar[str] = "qp"

    def __init__(
        self,
        robot: Any,
        constraint: Any,
        *,
        dt: float = 1e-3,
        gains: KinematicGains | None = None,
        gamma: float | None = None,
        activation_distance: float = 0.05,
        mass: float = 3.0,
        damping: float = 90.0,
        weights: tuple[float, float] = (1.0, 1.0),
        regularization: float = 1e-6,
        velocity_limit_scale: float = 1.0,
        solver: str = "daqp",
        solver_options: dict[str, Any] | None = None,
        orientation_reference: Any = None,
    ) -> None:
        qpsolvers = import_qpsolvers()
        if not isinstance(solver, str) or solver not in qpsolvers.available_solvers:
            raise MissingDependency(
                f"QP backend {solver!r} is not available (installed: "
                f"{sorted(qpsolvers.available_solvers)}); install it with "
                f"pip install 'qpsolvers[{solver}]' (the default backend, daqp, comes with "
                f"{_INSTALL})"
            )
        self._solve_qp = qpsolvers.solve_qp
        self.solver = solver
        if solver_options is None:
            solver_options = {"primal_tol": 1e-10} if solver == "daqp" else {}
        if not isinstance(solver_options, dict):
            raise ConfigurationError(
                f"solver_options must be a dict, got {solver_options!r}",
                name="solver_options",
                value=solver_options,
            )
        self.solver_options = dict(solver_options)
        self._sparse = solver in ("osqp", "scs", "clarabel", "ecos", "piqp", "highs", "mosek")

        self.robot = check_robot(robot)
        self.constraint = constraint
        self.kind = constraint_kind(constraint)
        self.dt = as_positive(dt, "dt")
        self.gains = KinematicGains.paper_table6() if gains is None else gains
        if not isinstance(self.gains, KinematicGains):
            raise ConfigurationError(
                f"gains must be a KinematicGains (a_xi, a_r used), got {gains!r}",
                name="gains",
                value=gains,
            )
        self.gamma = self.gains.a_xi if gamma is None else as_positive(gamma, "gamma")
        if self.kind == "region":
            self._tracker: Any = RegionTracker(constraint, activation_distance)
        else:
            self._tracker = ManifoldTracker(constraint)
        self.admittance = ForceAdmittance(mass, damping, self.dt)
        try:
            w_t, w_r = weights
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"weights must be a pair (w_t, w_r), got {weights!r}", name="weights", value=weights
            ) from None
        self.weights = (as_positive(w_t, "weights[0]"), as_positive(w_r, "weights[1]"))
        self.regularization = as_nonnegative(regularization, "regularization")
        scale = as_positive(velocity_limit_scale, "velocity_limit_scale")
        dq_max = np.asarray(getattr(robot, "dq_max", np.full(6, np.inf)), dtype=np.float64)
        self._ub = scale * dq_max
        self._lb = -self._ub
        self._bounded = bool(np.all(np.isfinite(self._ub)))
        if not self._bounded and np.any(np.isfinite(self._ub)):
            big = 1e6
            self._ub = np.where(np.isfinite(self._ub), self._ub, big)
            self._lb = -self._ub
            self._bounded = True
        fixed = (
            None
            if orientation_reference is None
            else as_vector(orientation_reference, "orientation_reference", 3)
        )
        self.orientation_target = OrientationTarget(
            fixed, None if self.kind == "region" else constraint
        )
        self._W = np.array([self.weights[0]] * 3 + [self.weights[1]] * 3)
        self._P = np.zeros((6, 6))
        self._c = np.zeros(6)
        self.mode_names: tuple[str, ...] = (self.name,)
        self.last_constraints: QPConstraints | None = None
        self.last_solution: np.ndarray | None = None
        self.failures = 0
        self._theta: Any = None
        self._cmd = np.zeros(6)
        self._xdot = np.zeros(6)
        self._xi = np.zeros(0 if self.kind == "region" else 3 - self._tracker.k)
        self._dmin = math.inf
        self._rows = 0
        self._ok = True
        self._is_reset = False

    # ------------------------------------------------------------------ protocol
    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
        """Cold-start the projections, start the admittance at rest, latch R_d if needed."""
        q = as_vector(q, "q", 6)
        dq = as_vector(dq, "dq", 6)
        rs = self.robot.compute(q, dq)
        self._tracker.reset()
        self.admittance.reset()
        self.orientation_target.reset(rs.R)
        self._cmd[:] = 0.0
        self.failures = 0
        self.last_constraints = None
        self.last_solution = None
        self._is_reset = True

    def constraints(self, p: np.ndarray, J: np.ndarray, t: float = 0.0) -> QPConstraints:
        """The linearized fixture constraints at TCP position ``p`` [m] with J_g ``J`` (6, 6)
        at time ``t`` [s] (moving patches).

        Returns the :class:`QPConstraints` of this sample; updates the projection warm starts
        (and θ*, used for a θ-dependent σ_r).
        """
        Jt = J[:3]
        empty = np.zeros((0, 6))
        if self.kind == "region":
            patches = self._tracker.update(p, t)
            self._rows = len(patches)
            if patches:
                n = np.array([pp.normal for pp in patches])
                d = np.array([pp.distance for pp in patches])
                h_ge = -self.gamma * d + np.einsum("ij,ij->i", n, [pp.velocity for pp in patches])
                G_ge = n @ Jt
                self._dmin = float(d.min())
            else:
                G_ge, h_ge = empty, np.zeros(0)
                self._dmin = math.inf
            return QPConstraints(empty, np.zeros(0), G_ge, h_ge, self._lb, self._ub)
        prox = self._tracker.update(p)
        self._xi = prox.xi
        self._theta = prox.theta
        self._rows = prox.normals.shape[0]
        return QPConstraints(
            prox.normals @ Jt, -self.gains.a_xi * prox.xi, empty, np.zeros(0), self._lb, self._ub
        )

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One sample: solve the QP, return q̇_ref (6,) [rad/s] (zeros if it is infeasible)."""
        wrench = step_wrench("QPFixture", self._is_reset, wrench)
        rs = self.robot.compute(q, dq)
        J = rs.J
        cons = self.constraints(rs.p, J, t)
        R_d = self.orientation_target.matrix(self._theta)
        xdot = self._xdot
        xdot[:3] = self.admittance.step(wrench[:3])
        nb_orientation_rate(rs.R, R_d, self.gains.a_r, xdot, 3)
        nb_qp_terms(J, self._W, self.regularization, xdot, self._P, self._c)
        x = self._solve(self._P.copy(), self._c.copy(), cons)
        self.last_constraints = cons
        self.last_solution = x
        if x is None:
            self.failures += 1
            self._ok = False
            if self.failures == 1:
                logger.warning(
                    "QP baseline: %s found no solution at t=%.4f s (constraints infeasible?); "
                    "commanding zero velocity",
                    self.solver,
                    t,
                )
            self._cmd = np.zeros(6)
        else:
            self._ok = True
            self._cmd = np.array(x, dtype=np.float64)
        return self._cmd.copy()

    def _solve(self, P: np.ndarray, c: np.ndarray, cons: QPConstraints) -> np.ndarray | None:
        G = h = A = b = None
        if cons.G_ge.shape[0]:
            G, h = -cons.G_ge, -cons.h_ge
        if cons.A_eq.shape[0]:
            A, b = cons.A_eq, cons.b_eq
        lb, ub = (cons.lb, cons.ub) if self._bounded else (None, None)
        if self._sparse:
            from scipy import sparse

            P = sparse.csc_matrix(P)
            G = None if G is None else sparse.csc_matrix(G)
            A = None if A is None else sparse.csc_matrix(A)
        x = self._solve_qp(P, c, G, h, A, b, lb, ub, solver=self.solver, **self.solver_options)
        if x is None or not np.all(np.isfinite(x)):
            return None
        return x

    def telemetry(self) -> dict[str, Any]:
        """``mode`` (0), ``xdot_op`` (6,) the objective's task velocity [m/s, rad/s],
        ``rows`` (number of fixture rows), ``qp_ok`` (bool), ``command`` (6,); guidance:
        ``xi`` (3 − k,) [m]; region: ``min_distance`` [m] (+inf without nearby patch)."""
        out: dict[str, Any] = {
            "mode": 0,
            "xdot_op": self._xdot.copy(),
            "rows": int(self._rows),
            "qp_ok": bool(self._ok),
            "command": self._cmd.copy(),
        }
        if self.kind == "region":
            out["min_distance"] = float(self._dmin)
        else:
            out["xi"] = np.array(self._xi, dtype=np.float64)
        return out

    def __repr__(self) -> str:
        return f"QPFixture({self.constraint!r}, solver={self.solver!r}, a_xi={self.gains.a_xi})"
