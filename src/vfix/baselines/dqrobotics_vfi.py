"""A peer implementation in the arena: DQ Robotics' vector-field inequalities (VFI).

DQ Robotics (``dqrobotics`` on PyPI; Adorno, Marinho et al.) is a dual-quaternion robotics
library maintained by the authors of the vector-field-inequality method (Marinho, Adorno,
Harada, Mitsuishi, "Dynamic active constraints for surgical robots using vector field
inequalities", IEEE T-RO 35(5), 2019). This module does not re-implement the method: it builds
the built-in arm as the peer's ``DQ_SerialManipulatorDH`` from the same DH table
(:func:`vfix.robot.builtin.builtin_dh_table`), expresses the fixture with the peer's primitives
and distance Jacobians (``DQ_Kinematics.point_to_plane_distance_jacobian``,
``point_to_line_distance_jacobian``, ``point_to_point_distance_jacobian``) and solves the QP
with the peer's ``DQ_QuadprogSolver``:

    min_q̇   ‖J_v q̇ − v_adm‖² + ‖J_ω q̇ − ω_ref‖² + λ_d ‖q̇‖²
    s.t.    −J_d q̇ ≤ η d̃                keep out / keep in: one row per primitive
            J_π q̇ = −a_ξ d_π            guidance on a plane or a line (equalities)
            ±q̇ ≤ s q̇_max               joint velocity limits

J_v: rows 1–3 of the peer's ``translation_jacobian`` (vec4 of ṫ), J_ω = 2 [haminus4(r*)
``rotation_jacobian``]_{1–3} (ω = 2 ṙ r*); v_adm the admittance velocity of the measured force
(m v̇ + d v = f, :class:`~vfix.baselines._common.ForceAdmittance`), ω_ref = a_r log(R_d Rᵀ) the
hard-orientation hold — the same task velocity ẋ_op as :class:`~vfix.baselines.QPFixture`, so
that the two QPs differ in the constraint rows and the solver only. λ_d = 1e-3 is the peer's
default damping of ``DQ_ClassicQPController``. That controller itself is not used: its
``ControlObjective.Pose`` measures the error in vec8 coordinates, where the dual part
½(ṫ r + t ṙ) couples translation and rotation through the position t; a feed-forward velocity
the constraints forbid (the operator pushing into a hard plane) then leaks into a rotation of
the tool (measured: under a 30 N push into a hard plane with 9 N along it, 0.12 rad/s of
rotation and 54 % of the 0.1 m/s tangential velocity lost, at every damping).

The fixture as the peer's primitives (d̃ = distance − safe distance, > 0 in the safe set):

* a :class:`~vfix.geometry.Plane` patch → the dual-quaternion plane π = n + ε (nᵀo) with n
  into the feasible side; d̃ = signed point-to-plane distance (safe distance 0: the patch);
* a :class:`~vfix.geometry.Cylinder` patch → its axis as a Plücker line l; the squared
  distance D = ‖t − l‖² against D_safe = R²: keep in (D ≤ R², d̃ = R² − D) or keep out;
* a :class:`~vfix.geometry.Sphere` patch → the centre point, squared distance against R²;
* any other patch (e.g. Example 4's paraboloid dome; the peer has no curved primitive) → the
  plane through the TCP's closest point on the patch, normal to the segment between them (the
  tangent plane where the closest point is interior, the plane facing the closest edge point
  otherwise), rebuilt every sample: a first-order (supporting-plane) approximation of the
  surface, exact at the contact point of a convex forbidden region. Like the peer's own rows
  it is always present, so the approach is braked smoothly from afar.

The peer's primitives are unbounded: a patch's parameter domain (a finite cylinder's height, a
bounded floor) is ignored, so the method fits regions whose feasible side is the intersection
of the primitives' safe sides (Example 4's cylinder above the floor is). Moving patches are not
supported here (the peer would need the primitives' residual terms).

Guidance (the peer's equality and tube formulations):

* on a :class:`~vfix.geometry.Plane`: the equality J_π q̇ = −a_ξ d_π (d_π the signed distance);
* on a :class:`~vfix.geometry.Line`: ``tube_radius=None``: two plane equalities (the planes
  through the line with normals e_⊥, e_⋔); ``tube_radius = r``: the tube D ≤ r² as a VFI (the
  equality on D is degenerate on the line, J_D = 0 there); the segment's ends are two plane
  VFIs (end caps) in both cases.

What the method guarantees: with the continuous-time law ḋ̃ ≥ −η d̃ enforced at every instant,
d̃(t) ≥ d̃(0) e^{−ηt} ≥ 0 — the safe set is forward invariant, and the boundary is approached
at most exponentially (rate η, the "approach velocity" limit). With a 1 kHz sampled QP on a
velocity-servoed plant this holds for the command, up to the discretization and the servo's
tracking error.

Needs the ``peers`` extra: ``pip install 'vfix[peers]'`` (dqrobotics + quadprog).
"""

from __future__ import annotations

import logging
import math
from types import SimpleNamespace
from typing import Any, ClassVar, NamedTuple

import numpy as np

from vfix._validate import as_nonnegative, as_positive, as_vector
from vfix.baselines._common import (
    ForceAdmittance,
    ManifoldTracker,
    OrientationTarget,
    check_robot,
    constraint_kind,
    orientation_rate,
    region_patches,
    step_wrench,
)
from vfix.control.contract import ControllerBase
from vfix.control.gains import KinematicGains
from vfix.errors import ConfigurationError, MissingDependency

__all__ = [
    "DEFAULT_VFI_GAIN",
    "DQRoboticsFixture",
    "PeerRow",
    "dq_serial_manipulator",
    "import_dqrobotics",
    "unsupported_reason",
]

logger = logging.getLogger(__name__)

_INSTALL = "pip install 'vfix[peers]'"

DEFAULT_VFI_GAIN = 1.0
"""η [1/s] of the vector-field inequalities: DQ Robotics' own examples use η = 1 (the KUKA
and youBot VFI example, ``vrep_interface_move_kuka_and_youbot.py``) and 0.5 (the line-angle
VFI test). The boundary is then approached at most with d̃(t) = d̃(0) e^{−ηt}."""

DEFAULT_DAMPING = 1e-3
"""λ_d of the objective: the default damping of the peer's ``DQ_ClassicQPController``
(MATLAB version); it slows the tangential motion by about 0.4 % on the built-in arm."""


def import_dqrobotics() -> SimpleNamespace:
    """The pieces of ``dqrobotics`` this baseline uses, or :class:`MissingDependency` naming
    the extra (``pip install 'vfix[peers]'``)."""
    try:
        import dqrobotics as dq
        from dqrobotics.robot_modeling import DQ_Kinematics, DQ_SerialManipulatorDH
        from dqrobotics.solvers import DQ_QuadprogSolver
        from dqrobotics.utils import DQ_Geometry
    except ImportError as exc:
        raise MissingDependency(
            "the DQ Robotics peer baseline (vfix.baselines.DQRoboticsFixture) needs dqrobotics "
            f"and quadprog: {_INSTALL}"
        ) from exc
    return SimpleNamespace(
        dq=dq,
        DQ=dq.DQ,
        E_=dq.E_,
        k_=dq.k_,
        DQ_Kinematics=DQ_Kinematics,
        DQ_SerialManipulatorDH=DQ_SerialManipulatorDH,
        DQ_QuadprogSolver=DQ_QuadprogSolver,
        DQ_Geometry=DQ_Geometry,
    )


def dq_serial_manipulator(dh: Any = None) -> Any:
    """The arm as the peer's ``DQ_SerialManipulatorDH``, the TCP set as its effector.

    Args:
        dh: a :class:`vfix.robot.builtin.DHTable` (default: the built-in arm's,
            :func:`vfix.robot.builtin.builtin_dh_table`).

    Returns:
        ``DQ_SerialManipulatorDH`` whose ``fkm(q)`` is the TCP pose in the world (= base) frame.
    """
    from vfix.robot.builtin import builtin_dh_table

    lib = import_dqrobotics()
    dh = builtin_dh_table() if dh is None else dh
    n = len(dh.d)
    matrix = np.array(
        [dh.offset, dh.d, dh.a, dh.alpha, np.zeros(n)], dtype=np.float64
    )  # row 5: joint types, 0 = revolute
    arm = lib.DQ_SerialManipulatorDH(matrix)
    tx, ty, tz = (float(v) for v in dh.tcp_offset)
    arm.set_effector(1 + 0.5 * lib.E_ * lib.DQ([0.0, tx, ty, tz]))
    return arm


def unsupported_reason(constraint: Any) -> str | None:
    """Why the peer cannot express ``constraint`` (None if it can): it guides on a Plane or a
    Line and bounds static regions (any patch surfaces)."""
    from vfix.geometry import Line, Plane

    kind = constraint_kind(constraint)
    if kind == "region":
        moving = [
            getattr(p, "name", None) or f"patch{i}"
            for i, p in enumerate(constraint.patches)
            if getattr(p, "moving", False)
        ]
        if moving:
            return (
                f"the DQ Robotics baseline supports static patches only; patch {moving[0]!r} "
                "moves (use the QP or proximity-spring baseline for moving regions)"
            )
        return None
    if not isinstance(constraint, (Plane, Line)):
        return (
            "the DQ Robotics baseline guides on the peer's primitives only: a vfix.geometry "
            f"Plane or Line, got {type(constraint).__name__}"
        )
    return None


def _rotation_matrix(r: np.ndarray) -> np.ndarray:
    """R (3, 3) of a unit quaternion r = [w, x, y, z]."""
    w, x, y, z = r
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion [w, x, y, z] of a rotation matrix (Shepperd's method)."""
    tr = float(np.trace(R))
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + R[i, i] - R[j, j] - R[k, k], 1e-300))
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    out = np.array(q, dtype=np.float64)
    return out / np.linalg.norm(out)


class PeerRow(NamedTuple):
    """One fixture row of the last sample, in the peer's terms.

    Attributes:
        name: what it expresses (e.g. ``"plane:floor"``, ``"line:cylinder"``,
            ``"tangent-plane:dome"``, ``"equality:plane"``, ``"tube"``).
        distance: d̃ of an inequality (> 0 safe) or the signed distance of an equality [m or m²].
        equality: True for a guidance equality row.
    """

    name: str
    distance: float
    equality: bool


class _Primitive(NamedTuple):
    kind: str  # "plane", "line", "point"
    dq: Any  # the DQ primitive
    safe: float  # D_safe (squared distance for line/point, 0 for plane)
    sign: float  # +1: keep the distance above safe (outside), −1: keep it below (inside)
    name: str


class DQRoboticsFixture(ControllerBase):
    """DQ Robotics' vector-field inequalities as a virtual fixture, velocity command.

    Args:
        robot: :class:`vfix.robot.Robot` (6 DOF): its F/T-sensor frame and TCP wrench map are
            used by the simulation; the peer computes its own kinematics from ``dh``.
        constraint: a forbidden region (``patches``; static Plane/Cylinder/Sphere patches map
            to the peer's primitives, other surfaces to a tangent plane), or a guidance
            :class:`~vfix.geometry.Plane` or :class:`~vfix.geometry.Line`.
        dt: sample time [s] (default 1 ms).
        gains: :class:`~vfix.control.KinematicGains`: ``a_xi`` [1/s] is the rate of the
            guidance equality rows, ``a_r`` [1/s] the orientation gain. Default Table VI.
        eta: VFI gain η [1/s] of the inequality rows (default :data:`DEFAULT_VFI_GAIN` = 1).
        tube_radius: line guidance only: None (two plane equalities, hard) or the tube radius
            r > 0 [m] (the VFI D ≤ r²).
        mass: admittance mass m >= 0 [kg] (default 3, Table IV m_∥).
        damping: admittance damping d > 0 [N s/m] (default 90, Table IV d_∥).
        qp_damping: λ_d >= 0 of the objective (default :data:`DEFAULT_DAMPING`, the peer's).
        velocity_limit_scale: s > 0, the joint velocity rows are ±s · robot.dq_max.
        dh: :class:`vfix.robot.builtin.DHTable` of the arm (default: the built-in arm's).
            Checked against ``robot``'s forward kinematics at construction (1e-9 m / rad).
        orientation_reference: R_d as ZYX angles (3,) [rad]; None: σ_r of a guidance
            manifold, else the orientation measured at reset.

    Raises:
        MissingDependency: dqrobotics or quadprog is not installed (``vfix[peers]``).
        ConfigurationError: a constraint the peer cannot express (moving patches, a curve
            other than a Line, a surface other than a Plane), or ``dh`` does not match the
            robot.

    Attributes:
        command_mode: ``"velocity"``.
        arm: the peer's ``DQ_SerialManipulatorDH``.
        solver: the peer's ``DQ_QuadprogSolver``.
        last_rows: the :class:`PeerRow` of the last sample.
        failures: samples where quadprog found no solution (zero velocity commanded).
    """

    command_mode: ClassVar[str] = "velocity"
    name: ClassVar[str] = "dqrobotics"

    def __init__(
        self,
        robot: Any,
        constraint: Any,
        *,
        dt: float = 1e-3,
        gains: KinematicGains | None = None,
        eta: float = DEFAULT_VFI_GAIN,
        tube_radius: float | None = None,
        mass: float = 3.0,
        damping: float = 90.0,
        qp_damping: float = DEFAULT_DAMPING,
        velocity_limit_scale: float = 1.0,
        dh: Any = None,
        orientation_reference: Any = None,
    ) -> None:
        reason = unsupported_reason(constraint)
        if reason is not None:
            raise ConfigurationError(reason, name="constraint", value=constraint)
        lib = import_dqrobotics()
        self._lib = lib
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
        self.eta = as_positive(eta, "eta")
        self.tube_radius = None if tube_radius is None else as_positive(tube_radius, "tube_radius")
        self.qp_damping = as_nonnegative(qp_damping, "qp_damping")
        self.admittance = ForceAdmittance(mass, damping, self.dt)
        scale = as_positive(velocity_limit_scale, "velocity_limit_scale")
        dq_max = np.asarray(getattr(robot, "dq_max", np.full(6, np.inf)), dtype=np.float64)
        self._dq_bound = np.where(np.isfinite(dq_max), scale * dq_max, 1e6)

        self.arm = dq_serial_manipulator(dh)
        self._check_kinematics()
        self.solver = lib.DQ_QuadprogSolver()

        self._primitives: list[_Primitive] = []
        self._curved: list[Any] = []  # patches without a peer primitive
        self._curved_names: list[str] = []
        self._curved_theta: list[Any] = []
        self._tracker: ManifoldTracker | None = None
        if self.kind == "region":
            self._build_region(constraint)
        else:
            self._build_guidance(constraint)
        fixed = (
            None
            if orientation_reference is None
            else as_vector(orientation_reference, "orientation_reference", 3)
        )
        self.orientation_target = OrientationTarget(
            fixed, None if self.kind == "region" else constraint
        )
        self.mode_names: tuple[str, ...] = (self.name,)
        self.last_rows: list[PeerRow] = []
        self.failures = 0
        self._theta: Any = None
        self._cmd = np.zeros(6)
        self._v_adm = np.zeros(3)
        self._xdot = np.zeros(6)
        self._xi = np.zeros(0)
        self._dmin = math.inf
        self._ok = True
        self._is_reset = False

    # ------------------------------------------------------------------ construction
    def _check_kinematics(self) -> None:
        """The peer's fkm must be the robot's TCP pose (1e-9) at a few configurations."""
        q_home = np.asarray(getattr(self.robot, "q_home", np.zeros(6)), dtype=np.float64)
        for dq in (np.zeros(6), np.array([0.3, -0.2, 0.4, 0.5, -0.6, 0.7])):
            q = q_home + dq
            p, R = self.robot.fk(q)
            x = self.arm.fkm(q)
            err_p = float(np.max(np.abs(self._lib.dq.vec3(self._lib.dq.translation(x)) - p)))
            r = self._lib.dq.vec4(self._lib.dq.rotation(x))
            err_R = float(np.max(np.abs(_rotation_matrix(r) - R)))
            if err_p > 1e-9 or err_R > 1e-9:
                raise ConfigurationError(
                    f"the DH table does not reproduce the robot's TCP pose: error {err_p:.3g} m "
                    f"/ {err_R:.3g} at q = {q.tolist()} (allowed 1e-9); pass the robot's own "
                    "DH table as dh=DHTable(...)",
                    name="dh",
                    value=err_p,
                )

    def _plane(self, n: np.ndarray, point: np.ndarray) -> Any:
        """The peer's plane π = n + ε (nᵀ point), n unit."""
        lib = self._lib
        return lib.DQ([0.0, *n]) + lib.E_ * float(n @ point)

    def _line(self, direction: np.ndarray, point: np.ndarray) -> Any:
        """The peer's Plücker line l = l + ε (point × l), l unit."""
        lib = self._lib
        return lib.DQ([0.0, *direction]) + lib.E_ * lib.DQ([0.0, *np.cross(point, direction)])

    def _build_region(self, region: Any) -> None:
        from vfix.geometry import Cylinder, Plane, Sphere

        region_patches(region)  # validates
        curved = []
        for i, patch in enumerate(region.patches):
            label = getattr(patch, "name", None) or f"patch{i}"
            if getattr(patch, "moving", False):
                raise ConfigurationError(
                    f"the DQ Robotics baseline supports static patches only; patch {label!r} "
                    "moves (use the QP or proximity-spring baseline for moving regions)",
                    name="region",
                    value=label,
                )
            s = patch.surface
            side = float(patch.feasible_side)
            if isinstance(s, Plane):
                n = side * np.asarray(s.normal, dtype=np.float64)
                self._primitives.append(
                    _Primitive("plane", self._plane(n, s.origin), 0.0, 1.0, f"plane:{label}")
                )
            elif isinstance(s, Cylinder):
                # e_⊥ points outward: feasible_side +1 keeps the TCP outside (D >= R²)
                line = self._line(np.asarray(s.axis, dtype=np.float64), s.point)
                self._primitives.append(
                    _Primitive("line", line, s.radius**2, side, f"line:{label}")
                )
            elif isinstance(s, Sphere):
                point = self._lib.DQ([0.0, *np.asarray(s.center, dtype=np.float64)])
                self._primitives.append(
                    _Primitive("point", point, s.radius**2, side, f"point:{label}")
                )
            else:
                curved.append(patch)
                self._curved_names.append(f"tangent-plane:{label}")
        self._curved = curved
        self._curved_theta = [None] * len(curved)

    def _build_guidance(self, manifold: Any) -> None:
        from vfix.geometry import Line, Plane

        if isinstance(manifold, Plane):
            self._tracker = ManifoldTracker(manifold)
            return
        if isinstance(manifold, Line):
            self._tracker = ManifoldTracker(manifold)
            d = np.asarray(manifold.direction, dtype=np.float64)
            self._line_dq = self._line(d, manifold.start)
            # end caps: stay on the segment's side of the planes through start and end
            self._primitives.append(
                _Primitive("plane", self._plane(d, manifold.start), 0.0, 1.0, "cap:start")
            )
            self._primitives.append(
                _Primitive("plane", self._plane(-d, manifold.end), 0.0, 1.0, "cap:end")
            )
            return
        raise ConfigurationError(
            "the DQ Robotics baseline guides on the peer's primitives only: a vfix.geometry "
            f"Plane or Line, got {manifold!r}",
            name="constraint",
            value=manifold,
        )

    # ------------------------------------------------------------------ protocol
    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
        """Start the admittance at rest, latch R_d if needed, cold-start the projections."""
        q = as_vector(q, "q", 6)
        as_vector(dq, "dq", 6)
        _, R = self.robot.fk(q)
        if self._tracker is not None:
            self._tracker.reset()
        self._curved_theta = [None] * len(self._curved)
        self.admittance.reset()
        self.orientation_target.reset(R)
        self._cmd[:] = 0.0
        self.failures = 0
        self.last_rows = []
        self._is_reset = True

    def _vfi_rows(self, t_dq: Any, p: np.ndarray, Jt: np.ndarray) -> tuple[list, list]:
        """(A rows, b) of the inequalities −J_d q̇ ≤ η d̃ (sign-adjusted per primitive)."""
        K, G = self._lib.DQ_Kinematics, self._lib.DQ_Geometry
        A: list[np.ndarray] = []
        b: list[float] = []
        for prim in self._primitives:
            if prim.kind == "plane":
                Jd = K.point_to_plane_distance_jacobian(Jt, t_dq, prim.dq)
                dist = G.point_to_plane_distance(t_dq, prim.dq)
            elif prim.kind == "line":
                Jd = K.point_to_line_distance_jacobian(Jt, t_dq, prim.dq)
                dist = G.point_to_line_squared_distance(t_dq, prim.dq)
            else:
                Jd = K.point_to_point_distance_jacobian(Jt, t_dq, prim.dq)
                dist = G.point_to_point_squared_distance(t_dq, prim.dq)
            d_err = prim.sign * (float(dist) - prim.safe)  # d̃ > 0 in the safe set
            A.append(-prim.sign * np.asarray(Jd).reshape(-1))
            b.append(self.eta * d_err)
            self.last_rows.append(PeerRow(prim.name, d_err, False))
        for i, patch in enumerate(self._curved):
            n, c = self._closest(i, patch, p)
            plane = self._plane(n, c)
            Jd = K.point_to_plane_distance_jacobian(Jt, t_dq, plane)
            d_err = float(G.point_to_plane_distance(t_dq, plane))
            A.append(-np.asarray(Jd).reshape(-1))
            b.append(self.eta * d_err)
            self.last_rows.append(PeerRow(self._curved_names[i], d_err, False))
        return A, b

    def _closest(self, i: int, patch: Any, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(unit normal into the feasible side, closest point) of curved patch ``i`` at p."""
        proj = patch.surface.closest_point(p, self._curved_theta[i])
        self._curved_theta[i] = proj.theta
        c = np.asarray(proj.point, dtype=np.float64)
        interior = patch.interior(proj.theta) if hasattr(patch, "interior") else proj.feasible
        if interior:
            return float(patch.feasible_side) * np.asarray(proj.normal, dtype=np.float64), c
        r = p - c  # closest point on the patch's edge: face it
        dist = float(np.linalg.norm(r))
        if dist < 1e-12:
            return float(patch.feasible_side) * np.asarray(proj.normal, dtype=np.float64), c
        return r / dist, c

    def _guidance_rows(self, t_dq: Any, p: np.ndarray, Jt: np.ndarray) -> tuple[list, list]:
        """(Aeq rows, beq) of the guidance equalities; tube rows go to the inequalities."""
        K, G = self._lib.DQ_Kinematics, self._lib.DQ_Geometry
        assert self._tracker is not None
        prox = self._tracker.update(p)
        self._theta = prox.theta
        self._xi = prox.xi
        Aeq: list[np.ndarray] = []
        beq: list[float] = []
        if self.tube_radius is None or self._tracker.k == 2:
            for j, n in enumerate(prox.normals):
                plane = self._plane(n, prox.point)
                Jd = K.point_to_plane_distance_jacobian(Jt, t_dq, plane)
                dist = float(G.point_to_plane_distance(t_dq, plane))
                Aeq.append(np.asarray(Jd).reshape(-1))
                beq.append(-self.gains.a_xi * dist)
                self.last_rows.append(PeerRow(f"equality:{j}", dist, True))
        return Aeq, beq

    def _tube_rows(self, t_dq: Any, Jt: np.ndarray) -> tuple[list, list]:
        K, G = self._lib.DQ_Kinematics, self._lib.DQ_Geometry
        if self.tube_radius is None or self._tracker is None or self._tracker.k != 1:
            return [], []
        Jd = K.point_to_line_distance_jacobian(Jt, t_dq, self._line_dq)
        D = float(G.point_to_line_squared_distance(t_dq, self._line_dq))
        d_err = self.tube_radius**2 - D
        self.last_rows.append(PeerRow("tube", d_err, False))
        return [np.asarray(Jd).reshape(-1)], [self.eta * d_err]

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One sample: the peer's QP, q̇_ref (6,) [rad/s] (zeros if quadprog fails)."""
        wrench = step_wrench("DQRoboticsFixture", self._is_reset, wrench)
        lib = self._lib
        q = np.asarray(q, dtype=np.float64)
        x = self.arm.fkm(q)
        Jx = self.arm.pose_jacobian(q)
        t_dq = lib.dq.translation(x)
        p = lib.dq.vec3(t_dq)
        Jt = lib.DQ_Kinematics.translation_jacobian(Jx, x)
        self.last_rows = []
        A, b = self._vfi_rows(t_dq, p, Jt)
        Aeq: list[np.ndarray] = []
        beq: list[float] = []
        if self.kind != "region":
            Aeq, beq = self._guidance_rows(t_dq, p, Jt)
            At, bt = self._tube_rows(t_dq, Jt)
            A += At
            b += bt
        ineq = [r.distance for r in self.last_rows if not r.equality]
        self._dmin = min(ineq) if ineq and self.kind == "region" else math.inf
        eye = np.eye(6)
        A_all = np.vstack([*A, eye, -eye]) if A else np.vstack([eye, -eye])
        b_all = np.concatenate([np.asarray(b, dtype=np.float64), self._dq_bound, self._dq_bound])

        # the objective: the admittance velocity and the orientation hold, through the peer's
        # translation and rotation Jacobians (ω = 2 ṙ r*)
        v = self.admittance.step(wrench[:3])
        self._v_adm = v
        r = lib.dq.rotation(x)
        Jr = lib.DQ_Kinematics.rotation_jacobian(Jx)
        Jw = 2.0 * (lib.dq.haminus4(lib.dq.conj(r)) @ Jr)[1:4]
        R = _rotation_matrix(lib.dq.vec4(r))
        R_d = self.orientation_target.matrix(self._theta)
        w_ref = orientation_rate(R, R_d, self.gains.a_r)
        Jv = Jt[1:4]
        H = Jv.T @ Jv + Jw.T @ Jw + self.qp_damping * np.eye(6)
        f = -(Jv.T @ v + Jw.T @ w_ref)
        self._xdot[:3] = v
        self._xdot[3:] = w_ref
        try:
            u = self.solver.solve_quadratic_program(
                H, f, A_all, b_all, *((np.vstack(Aeq), np.asarray(beq)) if Aeq else (None, None))
            )
            u = np.asarray(u, dtype=np.float64).reshape(-1)
            ok = u.shape == (6,) and bool(np.all(np.isfinite(u)))
        except ValueError as exc:  # quadprog: "constraints are inconsistent, no solution"
            ok = False
            if self.failures == 0:
                logger.warning(
                    "DQ Robotics baseline: quadprog found no solution at t=%.4f s (%s); "
                    "commanding zero velocity",
                    t,
                    exc,
                )
        self._ok = ok
        if ok:
            self._cmd = u
        else:
            self.failures += 1
            self._cmd = np.zeros(6)
        return self._cmd.copy()

    def telemetry(self) -> dict[str, Any]:
        """``mode`` (0), ``v_adm`` (3,) [m/s], ``rows`` (fixture rows), ``qp_ok`` (bool),
        ``command`` (6,); guidance: ``xi`` (3 − k,) [m]; region: ``min_distance`` (the
        smallest d̃ [m or m²], +inf without rows)."""
        out: dict[str, Any] = {
            "mode": 0,
            "v_adm": np.array(self._v_adm, dtype=np.float64),
            "rows": len(self.last_rows),
            "qp_ok": bool(self._ok),
            "command": self._cmd.copy(),
        }
        if self.kind == "region":
            out["min_distance"] = float(self._dmin)
        else:
            out["xi"] = np.array(self._xi, dtype=np.float64)
        return out

    def __repr__(self) -> str:
        return f"DQRoboticsFixture({self.constraint!r}, eta={self.eta}, a_r={self.gains.a_r})"
