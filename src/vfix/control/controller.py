"""Shared base of the manifold-stabilizing control laws (dynamic/kinematic SFC and PFC).

One sample of every law is (Sec. II, App. A)::

    robot.compute(q, q̇)                      p, R, φ_e, J_g, J̇_g q̇, D, n
    coordinates.update(p, J q̇, J, J̇ q̇)      η, ξ, Ĵ = L J, J̇̂ q̇, E          (12)–(14), (37)–(38)
    references                                 impedance (23)/(25)/(42), Δσ(t) (34)/(35), σ_r(θ*)
    position law                               (19)/(41) dynamic, (31)/(45) kinematic
    orientation law                            (26) dynamic, (32) kinematic (geometric J)
                                               or Euler rows of (19)/(31) (analytic J_a)
    feedback transformation                    (17)/(39): τ_d, or (29)/(43): q̇_ref

Uniform row formulation. Both a surface (k = 2) and a path (k = 1) have three translational
manifold coordinates ``y_t^ = [η (k); ξ (3 − k)]``; row ``i`` of the inner loop has its own
impedance ``(m_i, d_i, k_i)``, gains and a *hard* flag. A hard row tracks its external reference
directly (``x^p = x^d``, e.g. ``ξ^p = Δσ(t)``); a soft row filters it through the impedance
``m ë^pd + d ė^pd + k e^pd = τ_i`` with ``e^pd = x^p − x^d`` and ``τ_i`` row ``i`` of
``Ĵ⁻ᵀ τ_ext = L⁻ᵀ f_op`` (22). Tangential rows are always soft (their desired position η^d is
anchored at the measured η on :meth:`ManifoldController.reset`).

Reference integration (explicit Euler, the paper's choice). At sample ``k`` the stored reference
``(x_k, ẋ_k)`` is used; ``ẍ_k`` is computed from it and the force measured at sample ``k``;
then ``x_{k+1} = x_k + dt ẋ_k`` and ``ẋ_{k+1} = ẋ_k + dt ẍ_k``. The integral of the position
error (Table III's ``a_0``) is ``z_{k+1} = z_k + dt e_k`` with ``z_0 = 0``. The state therefore
always holds the reference for the *next* sample; telemetry reports the values that were used.

Orientation (geometric Jacobian, Sec. II-A.6 and II-B): R_d = R(σ_r(θ*)); the compliant frame
R_p = R_d R(φ_pd) follows the impedance (25) driven by ``μ^d = Tᵀ(φ_pd) R_dᵀ m_op``; ``hard``
means φ_pd ≡ 0. Only the *relative* rotations φ_ed = ZYX(R_dᵀ R_e) and φ_ep = ZYX(R_pᵀ R_e) are
inverted, so the laws stay regular when the tool's absolute ZYX angle ϑ passes ±90°.

For a non-constant σ_r the rates use θ̇* = Υ⁻¹ η̇ (exact by (7)) and, in the dynamic law,
θ̈* = Υ⁻¹(v_η − Υ̇ θ̇*) with the tangential input v_η (exact because η̈ = v_η after (17)); the
kinematic law uses η̇ = v_η (exact after (29)). See :mod:`vfix.control.references`.

Where things are. This module holds the controller classes; the arithmetic of one sample is
in :mod:`vfix.control.law_kernels` (one kernel per equation: the feedback transformations
``nb_feedback_torque`` (17)/(39) and ``nb_feedback_velocity`` (29)/(43), the position law and
impedance of a row ``nb_row`` (19)/(31)/(23), the orientation laws ``t_dynamic_orientation``
(26) and ``t_kinematic_orientation`` (32), friction ``nb_torque_stage``), the whole-sample
kernels in :mod:`vfix.control.sample_kernels`, the workspace record types in
:mod:`vfix.control.workspace` and the telemetry rows in :mod:`vfix.control.telemetry`.

Hot path. With a :class:`vfix.robot.Robot`, the built-in ``PathCoordinates``/
``SurfaceCoordinates`` on compiled manifolds and a constant σ_r, one sample after the first is
one numba call (``sample_kernels.nb_sample`` on the robot's and the coordinates' named inputs):
the robot kernel (kinematic laws: the robot's compiled forward
kinematics, no Pinocchio call; dynamic laws: after one ``computeAllTerms``), J_a for the
analytic-Jacobian laws, the wrench (``step_sensor``: converted from sensor axes with the TCP
rotation and the constant sensor pose on the TCP's link), the coordinates' kernel and the law,
all on one persistent workspace record per controller
(:func:`~vfix.control.workspace.manifold_workspace_dtype`: the law's parameters, reference
state, telemetry and boundary law by name, the friction compensation, the robot and
coordinates blocks, the wrench). Where that does not apply (σ_r(θ*), Python manifolds,
``strict`` path coordinates, other joints) the same stages run as separate kernels on the same
workspace (the split path, :class:`FastPath`); other robots or coordinates (proxies, wrappers)
go through ``robot.compute`` and ``coordinates.update``. The values are the same, except that
on the hot path of a kinematic law the coordinates get J̇q̇ = 0 (only their J̇̂q̇ changes, which
(29)/(43) do not use) and the compiled kinematics agree with Pinocchio to round-off.
``telemetry_into`` gathers the :meth:`~ManifoldController.telemetry` values from the
workspace with one precomputed index table.
"""

from __future__ import annotations

import functools
import logging
import math
from typing import Any, ClassVar, Literal

import numpy as np

from vfix._validate import as_positive, as_vector
from vfix.control.contract import ControllerBase
from vfix.control.gains import (
    DynamicGains,
    FrictionCompensation,
    Impedance,
    ImpedanceParams,
    KinematicGains,
)
from vfix.control.hot_path import (
    CoordinateIO,
    FastPath,
    FusedPath,
    build_fast_path,
    build_fused_path,
    coordinates_dtype,
    general_law_inputs,
)
from vfix.control.law_kernels import (  # noqa: F401 - re-exported
    nb_analytic_terms,
    nb_analytic_terms_ydot,
    nb_dynamic_orientation_input,
    nb_kinematic_orientation_input,
    nb_law_step,
    nb_torque_stage,
)
from vfix.control.redundancy import NullSpace, null_space_record
from vfix.control.reference_state import ReferenceState
from vfix.control.references import Deviation, OrientationReference, ZeroDeviation, as_deviation
from vfix.control.sample_kernels import (
    nb_law_ws,
    nb_wrench_ws,  # noqa: F401 - re-exported (tests)
)
from vfix.control.square_arm import require_arm
from vfix.control.telemetry import (  # noqa: F401 - re-exported
    fill_telemetry_row,
    nb_gather,
    telemetry_offsets,
    telemetry_size,
    telemetry_spec_of,
    telemetry_spec_of_dtype,
    workspace_index_table,
    ws_index,
)
from vfix.control.workspace import (
    END_MODES,
    F_ANALYTIC,
    F_BAD_INPUT,
    F_COORDS,  # noqa: F401 - re-exported (tests)
    F_INFEASIBLE,
    FF_MEASURED,
    FF_NONE,
    FF_REFERENCE,
    LAW_STATUS_MASK,
    SHARED_TELEMETRY_KEYS,
    STATUS_BAD_WRENCH,
    STATUS_E_SINGULAR,
    STATUS_JHAT_SINGULAR,
    STATUS_NONFINITE_COMMAND,
    STATUS_OK,
    RecordViews,
    field_offset,
    field_slices,
    law_telemetry_dtype,
    manifold_workspace_dtype,
    new_workspace,
    record_view,
)
from vfix.errors import ConfigurationError, NumericalError, SingularityError
from vfix.geometry.manifold import manifold_dimension
from vfix.geometry.primitives import MIN_COS as _MIN_COS
from vfix.geometry.primitives import (  # noqa: F401 - re-exported (old import paths)
    nb_euler_from_matrix,
    nb_matrix_from_euler,
    nb_sensor_wrench,
    nb_solve,
    nb_T,
    nb_T_inv,
)
from vfix.geometry.rotations import (
    euler_rate_matrix_zyx,
    euler_zyx_from_matrix,
    matrix_from_euler_zyx,
)

__all__ = [
    "Controller",
    "DynamicManifoldController",
    "KinematicManifoldController",
    "ManifoldController",
    "OrientationJacobian",
    "OrientationMode",
    "ReferenceState",
    "TransversalMode",
]

logger = logging.getLogger(__name__)

_F64 = np.dtype(np.float64)
_SHAPE6 = (6,)
_STRIDE1 = (8,)  # a C-contiguous float64 vector
_new_tuple = tuple.__new__


TransversalMode = Literal["hard", "soft"]
OrientationMode = Literal["hard", "soft"]
OrientationJacobian = Literal["geometric", "analytic"]


# ======================================================================== Python classes ===


Controller = ControllerBase
"""The controller contract, :class:`vfix.control.contract.ControllerBase` (kept importable
under its old name)."""


@functools.cache
def law_telemetry_keys(k: int, n: int) -> np.dtype:
    """The telemetry keys of a manifold law with k tangential coordinates and n joints, as a
    dtype over its telemetry record (:func:`~vfix.control.workspace.record_view` of
    :func:`~vfix.control.workspace.law_telemetry_dtype`): rows 0..k−1 η, k..2 ξ, 3..5 the
    orientation. The names and shapes :meth:`ManifoldController.telemetry` reports are this
    dtype's fields."""
    return record_view(law_telemetry_dtype(n), (
        ("eta_ref", "x_p", 0, k),
        ("eta_dot_ref", "v_p", 0, k),
        ("eta_ddot_ref", "a_p", 0, k),
        ("eta_desired", "x_d", 0, k),
        ("xi_ref", "x_p", k, 3),
        ("xi_dot_ref", "v_p", k, 3),
        ("xi_ddot_ref", "a_p", k, 3),
        ("xi_desired", "x_d", k, 3),
        ("tau_manifold", "force", 0, 3),
        *SHARED_TELEMETRY_KEYS,
        ("error", "e", 0, None),
        ("command", "cmd", 0, None),
    ))  # fmt: skip


def _choice(value: Any, name: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ConfigurationError(
            f"{name} must be one of {allowed}, got {value!r}", name=name, value=value
        )
    return str(value)


class ManifoldController(ControllerBase):
    """Base of the four manifold laws; subclasses fix ``dynamic`` and the coordinates class.

    The arguments of all four laws (:class:`~vfix.control.sfc.DynamicSFC`,
    :class:`~vfix.control.sfc.KinematicSFC`, :class:`~vfix.control.pfc.DynamicPFC`,
    :class:`~vfix.control.pfc.KinematicPFC`; the dynamic laws add ``gains`` and
    ``friction_compensation``, the kinematic laws ``gains``).

    Args:
        robot: a :class:`vfix.robot.Robot` (``compute(q, dq) -> RobotState``), n >= 6 joints.
        manifold: the surface (k = 2) or curve (k = 1).
        coordinates: its manifold coordinates (``SurfaceCoordinates``/``PathCoordinates``), or
            None: new ones (:meth:`_coordinates_for`).
        dt: sample time T_s > 0 [s] (reference integration; default 1 ms).
        impedance: reference impedances (default Table IV; the normal impedance acts on every
            transversal row).
        transversal: ``"hard"`` (ξ^p = Δσ(t), (34)/(35)) or ``"soft"`` (ξ^d = Δσ(t) filtered
            by the normal impedance); default: the class's :attr:`default_mode` (dynamic laws
            ``"soft"``, kinematic laws ``"hard"``).
        orientation: ``"hard"`` (follow σ_r(θ*)) or ``"soft"`` (compliant, impedance (25) or
            (23c)); default as ``transversal``.
        orientation_jacobian: ``"geometric"`` (laws (26)/(32), no representation singularity)
            or ``"analytic"`` (Euler rows of (19)/(31) with J_a, singular at cos ϑ_e = 0).
        deviation: Δσ(t) for the transversal coordinates (default 0): a
            :class:`~vfix.control.references.Deviation`, a constant, or None.
        orientation_reference: σ_r override: an ``Orientation``, a constant (3,) ZYX triple
            [rad], or None (use ``manifold.orientation``; if that is None too, hold the
            orientation measured at :meth:`reset`).
        ends: behaviour at the ends of an open path / edges of a bounded surface
            (:class:`vfix.control.ends.Ends`, a mode ``"stop"``, ``"release"``,
            ``"spring"``, ``"none"``, or a mapping of Ends fields); None: ``"none"``. Needs
            vfix's ``PathCoordinates`` / ``SurfaceCoordinates`` (a path's coordinates are
            switched to ``extend=True``).
        pull_in: :class:`vfix.control.ends.PullIn` (or True for its defaults, or a mapping):
            hard transversal rows that start off the manifold pull in at a bounded speed;
            None: the position loop corrects any offset directly.
        null_space: the null-space behaviour of a redundant arm (n > 6 joints,
            :class:`vfix.control.redundancy.NullSpace`: posture impedance toward a rest posture
            and joint-limit avoidance, docs/redundancy.md); None: ``NullSpace()`` for n > 6.
            Refused for n = 6 (there is no null space; the laws are the paper's square ones).
    """

    command_mode: ClassVar[str] = ""
    dynamic: ClassVar[bool] = False
    name: ClassVar[str] = "manifold"
    manifold_k: ClassVar[int] = 0  # 1: a path law (PFC), 2: a surface law (SFC), 0: either
    default_mode: ClassVar[str] = "hard"  # transversal and orientation when not given

    @classmethod
    def _coordinates_for(cls, manifold: Any, dt: float, coordinates: Any) -> Any:
        """The manifold coordinates of a law of this class: ``coordinates`` if given, else new
        :class:`~vfix.control.path_coordinates.PathCoordinates` (k = 1, (37)–(38)) or
        :class:`~vfix.control.surface_coordinates.SurfaceCoordinates` (k = 2, (12)–(14)).

        Raises:
            ConfigurationError: the manifold's k is not the class's :attr:`manifold_k`.
        """
        k = int(getattr(manifold, "k", 0))
        want = cls.manifold_k or k
        if want not in (1, 2):
            raise ConfigurationError(
                f"manifold must have k = 1 (curve) or 2 (surface), got k = {k!r}",
                name="manifold",
                value=manifold,
            )
        if k != want:
            family, what = ("PFC", "curve") if want == 1 else ("SFC", "surface")
            raise ConfigurationError(
                f"{family} needs a {what} (k = {want}), got {manifold!r}", name=what, value=manifold
            )
        if coordinates is not None:
            return coordinates
        if k == 1:
            from vfix.control.path_coordinates import PathCoordinates

            return PathCoordinates(manifold, dt)
        from vfix.control.surface_coordinates import SurfaceCoordinates

        return SurfaceCoordinates(manifold, dt)

    def __init__(
        self,
        robot: Any,
        manifold: Any,
        coordinates: Any = None,
        *,
        dt: float = 1e-3,
        impedance: Impedance | None = None,
        transversal: TransversalMode | None = None,
        orientation: OrientationMode | None = None,
        orientation_jacobian: OrientationJacobian = "geometric",
        deviation: Deviation | float | np.ndarray | None = None,
        orientation_reference: Any = None,
        ends: Any = None,
        pull_in: Any = None,
        null_space: NullSpace | None = None,
    ) -> None:
        self.robot = robot
        self.manifold = manifold
        self.coordinates = self._coordinates_for(manifold, dt, coordinates)
        self.dt = dt
        k = manifold_dimension(manifold)
        self.k = k
        nq = require_arm(robot, type(self).__name__)  # J (6, n), n >= 6
        self.nq = nq
        self._shape_q = (nq,)
        # the workspace (vfix.control.workspace): one record the kernels read by name (its
        # ``coords`` the coordinates' record of this manifold), and its flat float64 view
        # (the telemetry gather indexes it)
        self._wsr, self._ws = new_workspace(manifold_workspace_dtype(nq, coordinates_dtype(k, nq)))
        coords_rec = self._wsr["coords"]  # until a coordinates kernel writes them:
        coords_rec["margin"] = math.inf  # no end in sight
        coords_rec["dmap"][0] = np.eye(k)  # η increments are the edge coordinates' increments
        w = RecordViews(self._ws, self._wsr.dtype)  # the fields by name, as views
        law = w["law"]
        law["dynamic"] = 1.0 if self.dynamic else 0.0
        self._P = law["P"]
        self._S = law["S"]
        self._tel = law["tel"]
        self._end = law["end"]
        self._fc = w["fc"]
        self._cmd = self._tel["cmd"]
        self._J_a = w["J_a"]
        self._jdq_a = w["Jdot_a_qdot"]
        self._ydot_a = w["y_dot_a"]
        self._wbuf = w["wrench"]
        self._fields = w
        law["dt"] = self._dt
        tel_at = field_offset(self._wsr.dtype, "law", "tel")
        self._tel_flat = self._ws[tel_at : tel_at + law_telemetry_dtype(nq).itemsize // 8]
        # telemetry() keys: the fields of law_telemetry_keys, slices of the telemetry record
        self._tel_keys = field_slices(law_telemetry_keys(k, nq))
        self.impedance = Impedance.paper() if impedance is None else impedance
        if not isinstance(self.impedance, Impedance):
            raise ConfigurationError(
                f"impedance must be an Impedance, got {impedance!r}", name="impedance"
            )
        mode = self.default_mode
        transversal = mode if transversal is None else transversal
        orientation = mode if orientation is None else orientation
        self.transversal = _choice(transversal, "transversal", ("hard", "soft"))
        self.orientation = _choice(orientation, "orientation", ("hard", "soft"))
        self.orientation_jacobian = _choice(
            orientation_jacobian, "orientation_jacobian", ("geometric", "analytic")
        )
        self.euler_mode = self.orientation_jacobian == "analytic"
        law["analytic"] = 1.0 if self.euler_mode else 0.0
        n_tr = 3 - k
        self.deviation = ZeroDeviation(n_tr) if deviation is None else as_deviation(deviation, n_tr)
        self._static_deviation = isinstance(self.deviation, ZeroDeviation)
        self.orientation_ref = OrientationReference(orientation_reference, manifold, w["ori"])
        self._constant_orientation = self.orientation_ref.constant

        self.mode_names: tuple[str, ...] = (self.name,)
        self.state = ReferenceState(k, self._wsr["law"]["S"].view(np.float64).reshape(6, 6))
        self._nonlinear_rows: list[tuple[int, ImpedanceParams]] = []
        self._fill_impedance()
        self._fill_gains()
        self._configure_ends(ends, pull_in)
        self._configure_null_space(null_space)

        self._wbuf_ro = self._wbuf.view()
        self._wbuf_ro.flags.writeable = False
        self._ms: Any = None
        self._rs: Any = None
        self._primed: tuple[float, np.ndarray, np.ndarray] | None = None
        self._is_reset = False
        self._running = False  # reset done and its primed sample consumed
        self._plain = False  # no Python-side references per sample (set by reset)
        self._sensor_local = self._load_sensor_pose()
        self._fast = self._fast_path()
        self._general_in = general_law_inputs(self)
        self._hot: FastPath | None = None  # self._fast once running (split hot path of step)
        self._fused: FusedPath | None = None  # the one-kernel sample (set by reset)
        self._hot_fused: FusedPath | None = None  # self._fused once running
        # marks a sample measured into the workspace (its law stage: nb_law_ws)
        self._fast_rs = None if self._fast is None else self._fast.robot_state
        self._tel_spec: tuple[tuple[str, tuple[int, ...], str], ...] | None = None
        self._tel_tables: tuple[Any, ...] | None = None

    # ------------------------------------------------------------------ configuration
    @property
    def dt(self) -> float:
        """Sample time T_s > 0 [s] (reference integration)."""
        return self._dt

    @dt.setter
    def dt(self, value: float) -> None:
        self._dt = as_positive(value, "dt")
        wsr = getattr(self, "_wsr", None)
        if wsr is not None:
            wsr["law"]["dt"] = self._dt

    def _fill_impedance(self) -> None:
        P, k = self._P, self.k
        self._nonlinear_rows = []
        rows: list[ImpedanceParams] = [self.impedance.tangential] * k + [self.impedance.normal] * (
            3 - k
        )
        rows += [self.impedance.rotational] * 3
        for i, par in enumerate(rows):
            P["m"][i] = par.m
            P["d"][i] = par.d
            if par.nonlinear:
                self._nonlinear_rows.append((i, par))
                P["k"][i] = 0.0
            else:
                P["k"][i] = par.stiffness(0.0)
        hard = P["hard"]
        hard[:] = 0.0
        if self.transversal == "hard":
            hard[k:3] = 1.0
        if self.orientation == "hard":
            hard[3:] = 1.0

    def _fill_gains(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _configure_null_space(self, null_space: NullSpace | None) -> None:
        """The law's null-space record ``ns`` (:mod:`vfix.control.redundancy`) for n > 6.

        Raises:
            ConfigurationError: a NullSpace for a 6-joint robot, not a NullSpace, or one that
                does not fit the robot (length, rest posture outside the limits, margin).
        """
        n = self.nq
        if null_space is not None and not isinstance(null_space, NullSpace):
            raise ConfigurationError(
                f"null_space must be a vfix.control.NullSpace or None, got {null_space!r}",
                name="null_space",
                value=null_space,
            )
        if n == 6:
            if null_space is not None:
                raise ConfigurationError(
                    f"{type(self).__name__}: null_space given for a 6-joint robot, which has no "
                    "null space (J_g (6, 6) is square): leave null_space out (None)",
                    name="null_space",
                    value=null_space,
                )
            self.null_space: NullSpace | None = None
            return
        self.null_space = NullSpace() if null_space is None else null_space
        self._ns_limits = (
            np.asarray(getattr(self.robot, "q_min", np.full(n, -np.inf)), dtype=float),
            np.asarray(getattr(self.robot, "q_max", np.full(n, np.inf)), dtype=float),
        )
        q_home = getattr(self.robot, "q_home", None)
        q0 = np.zeros(n) if q_home is None else np.asarray(q_home, dtype=float)
        self._fill_null_space(q0)  # checks the parameters against the robot now

    def _fill_null_space(self, q_reset: np.ndarray) -> None:
        ns = self._wsr["law"]["ns"]
        null_space_record(self.null_space, self.nq, *self._ns_limits, q_reset, out=ns)

    @property
    def rest_posture(self) -> np.ndarray | None:
        """The null-space rest posture q_r (n,) [rad] in use (n > 6; the configuration at
        :meth:`reset` unless :attr:`null_space` gives one); None for n = 6."""
        if self.null_space is None:
            return None
        return self._wsr["law"]["ns"]["q_rest"][0].copy()

    def _configure_ends(self, ends: Any, pull_in: Any) -> None:
        """The ``end`` record from :class:`~vfix.control.ends.Ends` and :class:`PullIn`."""
        from vfix.control.ends import as_ends, as_pull_in
        from vfix.control.path_coordinates import PathCoordinates

        self.ends = as_ends(ends)
        self.pull_in = as_pull_in(pull_in)
        e = self._end
        self._wsr["law"]["end"] = 0
        e["lo"][:] = math.inf
        e["hi"][:] = math.inf
        e["dmap"][:] = (1.0, 0.0, 0.0, 1.0)
        mode = "none" if self.ends is None else self.ends.mode
        if self.ends is not None and mode != "none":
            tan = self.impedance.tangential
            self.ends.check(self.dt, tan.m, tan.d, 0.0 if tan.nonlinear else tan.stiffness(0.0))
            e["mode"] = END_MODES[mode]
            e["rate"] = self.ends.rate
            e["a_max"] = self.ends.max_deceleration
            e["v_max"] = self.ends.return_speed
            e["k"] = self.ends.stiffness
            e["d"] = self.ends.damping
            e["hyst"] = self.ends.hysteresis
            if isinstance(self.coordinates, PathCoordinates):
                self.coordinates.extend = True
        if self.pull_in is not None:
            e["pull_v"] = self.pull_in.speed
            e["pull_rate"] = self.pull_in.rate
            e["pull_a"] = self.pull_in.acceleration
        self._ends_mode = mode
        if mode == "release":
            self.mode_names = (self.name, "released")
        self._released = False

    def _general_margins(self, margin: np.ndarray | None = None) -> None:
        """Distances to the ends for the general path (coordinates with ``margins``): into the
        law's ``end`` record and into ``margin`` (the workspace coordinates record's, which
        the law stage reads; it stays +inf for coordinates without margins)."""
        m = getattr(self.coordinates, "margins", None)
        if m is None:
            return
        m = np.asarray(m, dtype=np.float64).ravel()
        k = self.k
        if m.shape == (2 * k,):
            self._end["lo"][:k] = m[:k]
            self._end["hi"][:k] = m[k:]
            if margin is not None:
                margin[:] = m

    def _watch_ends(self, t: float) -> None:
        """Log the mode changes of a release fixture (called after each sample)."""
        released = self._end["released"] != 0.0
        if released != self._released:
            self._released = released
            k = self.k
            lo = self._end["lo"][:k].tolist()
            hi = self._end["hi"][:k].tolist()
            if released:
                logger.warning(
                    "%s: mode change at t=%.3f s: released (the TCP left the %s through its "
                    "boundary: distances to the ends %s / %s m); motion beyond is free",
                    self.name, t, "path" if k == 1 else "surface", lo, hi,
                )  # fmt: skip
            else:
                logger.warning(
                    "%s: mode change at t=%.3f s: re-captured (%s m / %s m inside); pulling "
                    "in to the manifold", self.name, t, lo, hi,
                )  # fmt: skip

    # ------------------------------------------------------------------ robot terms
    def _robot_terms(self, q: np.ndarray, dq: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]:
        """robot.compute plus the Jacobian passed to the coordinates (J_g or J_a)."""
        rs = self.robot.compute(q, dq)
        if not self.euler_mode:
            return rs, rs.J, rs.Jdot_qdot
        if not nb_analytic_terms(rs.J, rs.Jdot_qdot, dq, rs.euler_zyx, self._J_a, self._jdq_a):
            raise SingularityError(
                f"analytic Jacobian J_a (50) is singular at the tool's ZYX angle "
                f"theta = {float(rs.euler_zyx[1])!r} rad (|cos theta| < {_MIN_COS:g}); use "
                "orientation_jacobian='geometric'",
                value=float(rs.euler_zyx[1]),
            )
        return rs, self._J_a, self._jdq_a

    def _measure(self, q: np.ndarray, dq: np.ndarray) -> tuple[Any, Any]:
        rs, J, jdq = self._robot_terms(q, dq)
        ydot = J @ dq
        ms = self.coordinates.update(rs.p, ydot, J, jdq)
        return rs, ms

    def _fast_path(self) -> FastPath | None:
        """:func:`vfix.control.hot_path.build_fast_path` of this controller."""
        return build_fast_path(self)

    def _measure_fast(self, fast: FastPath, q: Any, dq: Any) -> tuple[Any, Any]:
        """:meth:`_measure` into the workspace (see :meth:`_fast_path`); same values."""
        dq = fast.pass_into(q, dq, fast.robot_block, fast.full_pass)
        rs = fast.robot_state
        if self.euler_mode:
            self._analytic_terms_fast(rs, dq, fast.arrays)
        feasible = fast.update_into(*fast.arrays)
        return rs, (fast.ms_feasible if feasible else fast.ms_infeasible)

    def _analytic_terms_fast(self, rs: Any, dq: np.ndarray, arrays: CoordinateIO) -> None:
        """J_a, J̇_a q̇ and J_a q̇ into the workspace (``arrays``: ẏ_a, J_a, J̇_a q̇)."""
        ok = nb_analytic_terms_ydot(
            rs.J, rs.Jdot_qdot, dq, rs.euler_zyx, arrays.J, arrays.Jdot_qdot, arrays.y_dot
        )
        if not ok:
            raise SingularityError(
                f"analytic Jacobian J_a (50) is singular at the tool's ZYX angle "
                f"theta = {float(rs.euler_zyx[1])!r} rad (|cos theta| < {_MIN_COS:g}); use "
                "orientation_jacobian='geometric'",
                value=float(rs.euler_zyx[1]),
            )

    def _load_sensor_pose(self) -> bool:
        """R_ts, p_ts into the workspace if the sensor frame is fixed to the TCP's link."""
        robot = self.robot
        if getattr(robot, "sensor_frame", None) is None or not hasattr(robot, "sensor_to_tcp"):
            return False
        pose = robot.sensor_to_tcp()
        if pose is None:
            return False
        R_ts, p_ts = pose
        pose = self._wsr[0]["sensor_pose"]
        pose[:9] = np.asarray(R_ts, dtype=np.float64).ravel()
        pose[9:] = np.asarray(p_ts, dtype=np.float64)
        return True

    def _fused_path(self) -> FusedPath | None:
        """:func:`vfix.control.hot_path.build_fused_path` of this controller."""
        return build_fused_path(self)

    def compile_ahead(self, q0: Any = None, part: int = 0, parts: int = 1) -> None:
        """Compile the kernels of this controller's records now, without running or resetting
        anything (``q0`` is not needed: they depend on the records' types only; one law is
        one part: ``part`` > 0 compiles nothing): the law stage
        (:func:`~vfix.control.sample_kernels.nb_law_ws`), then the whole-sample kernel (built
        at :meth:`reset`, :func:`~vfix.control.hot_path.build_fused_path`). A first run's
        compile-ahead process (:mod:`vfix.scenarios.compile_ahead`) calls it while the run's
        own process compiles the coordinates' projection."""
        if part == 0:
            from numba import typeof

            # the law stage first (nb_sample calls it last): it needs none of the coordinates'
            # kernels, which the run compiles meanwhile (its plausibility check's projections)
            vec = np.zeros(self.nq)
            nb_law_ws.compile((typeof(self._wsr), typeof(self._wbuf), typeof(False), typeof(vec)))
            self._fused_path()

    # ------------------------------------------------------------------ reset / handover
    def reset(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        t: float = 0.0,
        *,
        theta0: Any = None,
        eta0: Any = None,
        eta_dot: Any = None,
        dq_ref: Any = None,
    ) -> None:
        """Initialise all references from the measured state (Sec. V-D hand-over rule).

        θ* is cold-started (global search) unless ``theta0`` is given. η^p = η (``eta0``
        re-bases the tangential coordinate), η̇^p = the tangential rows of Ĵ q̇ (or ``eta_dot``
        [m/s], e.g. the velocity handed over by a supervisor), η^d = η (tangential spring
        anchor). Soft transversal: ξ^p = ξ, ξ̇^p = ξ̇; hard: ξ^p = Δσ(t). Soft orientation:
        φ_pd = ZYX(R_dᵀ R_e) and φ̇_pd from the measured ω (no jump); hard: φ_pd = 0. The
        error integrals are zeroed.

        Args:
            q: joint positions (6,) [rad].
            dq: joint velocities (6,) [rad/s].
            t: time [s] of this sample.
            theta0: warm start for the closest-point search, or None for a cold start.
            eta0: tangential coordinate value to start from, (k,) [m], or None.
            eta_dot: tangential reference velocity to start from, (k,) [m/s], or None.
            dq_ref: joint velocity (6,) [rad/s] the reference velocities start from (e.g. the
                q̇_ref a previous law commanded, for a bumpless hand-over), or None: the
                measured ``dq``. The reset sample is still marked by the measured (t, q, q̇),
                so the first :meth:`step` at that sample does not integrate twice; ŷ̇ at
                ``dq_ref`` is Ĵ q̇_ref.
        """
        q = as_vector(q, "q", self.nq)
        dq = as_vector(dq, "dq", self.nq)
        t = float(t)
        if self.k == 1:  # PathCoordinates take scalars
            theta0 = None if theta0 is None else float(np.reshape(theta0, -1)[0])
            eta0 = None if eta0 is None else float(np.reshape(eta0, -1)[0])
        else:
            theta0 = None if theta0 is None else as_vector(theta0, "theta0", 2)
            eta0 = None if eta0 is None else as_vector(eta0, "eta0", 2)
        self.coordinates.reset(theta0=theta0, eta0=eta0)
        rs, ms = self._measure(q, dq)
        self._rs, self._ms = rs, ms
        if dq_ref is None:
            ydh = ms.y_hat_dot
        else:
            ydh = np.asarray(ms.J_hat, dtype=np.float64) @ as_vector(dq_ref, "dq_ref", self.nq)
        k = self.k
        self.state.buffer[:] = 0.0
        S = self._S
        S["x_p"][:k] = ms.eta
        S["v_p"][:k] = ydh[:k] if eta_dot is None else as_vector(eta_dot, "eta_dot", k)
        S["x_d"][:k] = ms.eta
        dev = self.deviation(t)
        S["x_d"][k:3] = dev.value
        S["v_d"][k:3] = dev.rate
        S["a_d"][k:3] = dev.accel
        if self.transversal == "soft":
            S["x_p"][k:3] = ms.xi
            S["v_p"][k:3] = ydh[k:3]
        else:
            S["x_p"][k:3] = dev.value
            S["v_p"][k:3] = dev.rate
        self._reset_ends(ms, ydh, dev, t)
        self.orientation_ref.reset(rs.R)
        sigma, S_r, _ = self.orientation_ref.terms(ms.theta, ydh[:k])
        if self.orientation == "soft":
            self._init_soft_orientation(rs, ydh, sigma, S_r[:, :k] @ ydh[:k])
        self._wsr["law"]["tel"] = 0
        self._wbuf[:] = 0.0
        fc = self._fc
        fc["primed"] = 0.0
        for name in (
            "dq_prev",
            "n_prev",
            "u_prev",
            "D_prev",
            "dhat",
            "ff",
            "qdr",
            "chat",
            "s_prev",
        ):
            fc[name][...] = 0.0  # the observer's state (the rest are parameters)
        self._wsr["law"]["tau_adm"] = 0.0  # the null-space admittance's state (n > 6)
        if self.null_space is not None:
            self._fill_null_space(q)
        self._primed = (t, q.copy(), dq.copy())
        self._is_reset = True
        self._running = False
        self._hot = None
        self._hot_fused = None
        self._fused = self._fused_path()
        self._tel_spec = None
        self._tel_tables = None
        self._plain = (
            self._static_deviation and not self._nonlinear_rows and self._constant_orientation
        )
        logger.debug("%s reset at t=%g: eta=%s xi=%s", self.name, t, ms.eta, ms.xi)

    def _reset_ends(self, ms: Any, y_hat_dot: np.ndarray, dev: Any, t: float) -> None:
        """End state and pull-in offsets at :meth:`reset` (see :mod:`vfix.control.ends`)."""
        e, k = self._end, self.k
        e["state"] = 0.0
        e["released"] = 0.0
        e["pull_on"] = 0.0
        e["off"][:] = 0.0
        e["offd"][:] = 0.0
        self._released = False
        if self._ends_mode != "none" and self._fast is None:
            self._general_margins()
        pin = self.pull_in
        if pin is None or self.transversal != "hard":
            return
        off = np.asarray(ms.xi, dtype=np.float64) - np.asarray(dev.value, dtype=np.float64)
        dist = float(np.linalg.norm(off))
        if dist <= pin.tolerance:
            return
        e["off"][k:3] = off
        e["offd"][k:3] = np.asarray(y_hat_dot[k:3]) - np.asarray(dev.rate)
        e["pull_on"] = 1.0
        log = logger.warning if dist > pin.warn else logger.info
        log(
            "%s: hard fixture started %.2f mm off its %s at t=%.3f s (xi = %s mm): pulling in "
            "at <= %.3g m/s",
            self.name, 1e3 * dist, "path" if k == 1 else "surface", t,
            np.round(1e3 * off, 3).tolist(), pin.speed,
        )  # fmt: skip

    def _init_soft_orientation(
        self, rs: Any, y_hat_dot: np.ndarray, sigma: np.ndarray, sigma_dot: np.ndarray
    ) -> None:
        S = self._S
        if self.euler_mode:
            S["x_p"][3:] = rs.euler_zyx
            S["v_p"][3:] = y_hat_dot[3:]
            return
        R_d = matrix_from_euler_zyx(sigma)
        phi = euler_zyx_from_matrix(R_d.T @ rs.R)
        Ti = np.empty((3, 3))
        if not nb_T_inv(phi, Ti):
            raise SingularityError(
                "relative orientation of the tool to sigma_r has ZYX theta = "
                f"{float(phi[1])!r} rad; the compliant-orientation impedance (25) needs "
                "|theta_pd| < pi/2",
                value=float(phi[1]),
            )
        omega_d = euler_rate_matrix_zyx(sigma) @ sigma_dot
        S["x_p"][3:] = phi
        S["v_p"][3:] = Ti @ (R_d.T @ (y_hat_dot[3:] - omega_d))

    def set_reference_state(
        self,
        *,
        eta_ref: Any = None,
        eta_dot_ref: Any = None,
        eta_desired: Any = None,
        xi_ref: Any = None,
        xi_dot_ref: Any = None,
        phi_pd: Any = None,
        phi_pd_dot: Any = None,
    ) -> None:
        """Overwrite parts of the reference state (hand-over between laws); None = keep."""
        k = self.k
        S = self._S
        if eta_ref is not None:
            S["x_p"][:k] = as_vector(eta_ref, "eta_ref", k)
        if eta_dot_ref is not None:
            S["v_p"][:k] = as_vector(eta_dot_ref, "eta_dot_ref", k)
        if eta_desired is not None:
            S["x_d"][:k] = as_vector(eta_desired, "eta_desired", k)
        if xi_ref is not None:
            S["x_p"][k:3] = as_vector(xi_ref, "xi_ref", 3 - k)
        if xi_dot_ref is not None:
            S["v_p"][k:3] = as_vector(xi_dot_ref, "xi_dot_ref", 3 - k)
        if phi_pd is not None:
            S["x_p"][3:] = as_vector(phi_pd, "phi_pd", 3)
        if phi_pd_dot is not None:
            S["v_p"][3:] = as_vector(phi_pd_dot, "phi_pd_dot", 3)

    def set_deviation(self, deviation: Any = None) -> None:
        """Replace the transversal reference Δσ(t) (34)/(35) of a running law, e.g. a landing
        reference for a hand-over and, once it has settled, the static Δσ ≡ 0 again (None):
        the static one keeps the sample free of Python-side references. The next sample
        evaluates the new Δσ(t); a hard row then tracks it from that sample on.

        Args:
            deviation: a :class:`~vfix.control.references.Deviation`, a callable or constant
                accepted by :func:`~vfix.control.references.as_deviation` ((3 − k,) [m]), or
                None for Δσ ≡ 0.
        """
        n_tr = 3 - self.k
        self.deviation = ZeroDeviation(n_tr) if deviation is None else as_deviation(deviation, n_tr)
        self._static_deviation = isinstance(self.deviation, ZeroDeviation)
        if self._static_deviation:
            S = self._S
            S["x_d"][self.k : 3] = 0.0
            S["v_d"][self.k : 3] = 0.0
            S["a_d"][self.k : 3] = 0.0
        if self._is_reset:
            self._plain = (
                self._static_deviation and not self._nonlinear_rows and self._constant_orientation
            )

    def set_eta_desired(self, eta_desired: Any) -> None:
        """Set the tangential spring anchor η^d, (k,) [m]."""
        self.set_reference_state(eta_desired=eta_desired)

    def restore(self, state: ReferenceState) -> None:
        """Load a state saved with ``controller.state.copy()``."""
        if state.k != self.k:
            raise ConfigurationError(
                f"state has k = {state.k}, this controller k = {self.k}", name="state"
            )
        self.state.buffer[:] = state.buffer

    def coordinate_rates(self, dq: Any) -> np.ndarray:
        """ŷ̇ = Ĵ q̇ (3,) [η̇; ξ̇] that the joint velocity ``dq`` (n,) [rad/s] gives at the last
        measured pose (of :meth:`reset` or :meth:`step`), e.g. the transversal rate a
        hand-over with ``reset(..., dq_ref=dq)`` starts from."""
        if self._ms is None:
            raise ConfigurationError("coordinate_rates called before reset", name="reset")
        return np.asarray(self._ms.J_hat, dtype=np.float64) @ as_vector(dq, "dq", self.nq)

    # ------------------------------------------------------------------ one sample
    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        """One control sample. Returns the command (6,): τ_d [N m] or q̇_ref [rad/s].

        Args:
            q: joint positions (6,) [rad].
            dq: joint velocities (6,) [rad/s].
            wrench: measured operator wrench f_op = [f (3,) N; m (3,) N m] in world axes about
                the TCP.
            t: time [s] (for Δσ(t)).

        Raises:
            ConfigurationError: before :meth:`reset`; q, q̇ or the wrench not finite or not (6,).
            SingularityError: Ĵ, E or the relative orientation is singular.
        """
        cmd = self._sample(q, dq, wrench, t, False)
        if self._ends_mode == "release":
            self._watch_ends(t)
        return cmd

    def step_sensor(
        self, q: np.ndarray, dq: np.ndarray, wrench_sensor: np.ndarray, t: float
    ) -> np.ndarray:
        """:meth:`step` with the wrench as the force/torque sensor reads it.

        The same as ``step(q, dq, robot.wrench_sensor_to_world_tcp(q, wrench_sensor), t)``
        (f = R_s f_s, m = R_s m_s + (p_s − p_tcp) × f), but the conversion uses the TCP pose
        the sample computes anyway and the constant sensor pose on the TCP's link
        (:meth:`vfix.robot.Robot.sensor_to_tcp`); if the two frames are on different joints,
        it is the general conversion. A non-finite reading fails as in :meth:`step`.

        Args:
            q: joint positions (6,) [rad].
            dq: joint velocities (6,) [rad/s].
            wrench_sensor: [f_s (3,) N; m_s (3,) N m] in sensor axes, about the sensor origin.
            t: time [s].

        Returns:
            The command (6,): τ_d [N m] or q̇_ref [rad/s]. :attr:`last_wrench` holds the
            converted wrench.

        Raises:
            ConfigurationError: as :meth:`step`; the robot has no sensor frame.
            SingularityError: as :meth:`step`.
        """
        if self._sensor_local:
            cmd = self._sample(q, dq, wrench_sensor, t, True)
        else:
            cmd = self._sample(
                q, dq, self.robot.wrench_sensor_to_world_tcp(q, wrench_sensor), t, False
            )
        if self._ends_mode == "release":
            self._watch_ends(t)
        return cmd

    @property
    def last_wrench(self) -> np.ndarray:
        """The wrench [f; m] (6,) [N; N m], world axes about the TCP, that the last sample used.

        A read-only view, updated in place by every sample (copy it to keep it); zeros after
        :meth:`reset`.
        """
        return self._wbuf_ro

    @property
    def last_jacobian(self) -> np.ndarray | None:
        """J_g (6, n) of the last sample (a view of the robot state the law used), or None
        before the first :meth:`reset`."""
        rs = self._rs
        return None if rs is None else rs.J

    @property
    def last_manifold_state(self) -> Any:
        """The :class:`~vfix.control.manifold_state.ManifoldState` of the last sample (views
        of the workspace), or None before the first :meth:`reset`."""
        return self._ms

    def _sample(self, q: Any, dq: Any, w: Any, t: float, sensor: bool) -> np.ndarray:
        """One sample; ``w`` in world axes about the TCP, or in sensor axes (``sensor``)."""
        fz = self._hot_fused
        if fz is not None and fz.robot is self.robot and fz.coordinates is self.coordinates:
            path_out = fz.path_out
            if path_out is not None or fz.coordinates._warm:  # path, or a warm projection
                # the whole sample in one kernel (dynamic laws: after computeAllTerms); q, dq
                # (n,) and w (6,) are float64 arrays: the controller contract checked them
                if not self._plain:
                    self._update_references(None, t)
                if fz.full_pass:
                    fz.pin_pass(fz.model, fz.data, q, dq)
                if q.strides == _STRIDE1 and dq.strides == _STRIDE1 and w.strides == _STRIDE1:
                    code = fz.sample(q, dq, w, sensor)  # C-contiguous: the compiled entry
                else:
                    code = fz.sample_any(q, dq, w, sensor)
                if path_out is not None:  # PathCoordinates._update_into's bookkeeping
                    coords = fz.coordinates
                    coords._last = path_out
                    coords._state = None
                self._rs = fz.robot_state
                if code == 0:  # LawStatus.OK, feasible
                    self._ms = fz.ms_feasible
                    return self._cmd.copy()
                if code >= F_BAD_INPUT:
                    code = self._fused_recover(code, q, dq)
                ms = fz.ms_infeasible if code & F_INFEASIBLE else fz.ms_feasible
                self._ms = ms
                status = code & LAW_STATUS_MASK
                if status != STATUS_OK:
                    self._raise_status(status, ms)
                return self._cmd.copy()
        hot = self._hot
        if hot is not None and hot.robot is self.robot and hot.coordinates is self.coordinates:
            # the split hot path (see _fast_path): _measure_fast inlined
            dq = hot.pass_into(q, dq, hot.robot_block, hot.full_pass)
            rs = hot.robot_state
            if self.euler_mode:
                self._analytic_terms_fast(rs, dq, hot.arrays)
            feasible = hot.update_into(*hot.arrays)
            ms = hot.ms_feasible if feasible else hot.ms_infeasible
            self._rs, self._ms = rs, ms
            if not self._plain:
                self._update_references(ms, t)
            if w.__class__ is not np.ndarray or w.dtype is not _F64 or w.shape != _SHAPE6:
                w = self._as_wrench(w, "wrench_sensor" if sensor else "wrench")
            status = nb_law_ws(self._wsr, w, sensor, dq)
        else:
            rs, ms = self._measure_general(q, dq, t)
            self._update_references(ms, t)
            w = self._as_wrench(w, "wrench_sensor" if sensor else "wrench")
            if rs is self._fast_rs:  # measured into the workspace
                dq = as_vector(dq, "dq", self.nq)
                status = self._law_on_workspace(w, sensor, dq)
            else:
                status = self._law_general(rs, ms, q, dq, w, sensor)
        if status != STATUS_OK:
            self._raise_status(status, ms)
        return self._cmd.copy()

    def _law_on_workspace(self, w: np.ndarray, sensor: bool, dq: Any) -> int:
        """The wrench, the law and (dynamic laws) the friction stage on the workspace."""
        return nb_law_ws(self._wsr, w, sensor, dq)

    def _law_general(self, rs: Any, ms: Any, q: Any, dq: Any, w: np.ndarray, sensor: bool) -> int:
        """The law on robot and coordinates states that are not views of the workspace: they
        are copied into its blocks by name (the robot record's fields,
        :class:`~vfix.control.law_kernels.CoordinateTerms` of views), then the same law stage
        as on the hot path runs."""
        if sensor:
            w = self.robot.wrench_sensor_to_world_tcp(q, w)
        robot, coords, margin = self._general_in
        if self._ends_mode != "none":
            self._general_margins(margin)
        robot["J"][...] = rs.J
        robot["D"][...] = rs.D
        robot["nle"][...] = rs.n
        robot["euler_zyx"][...] = rs.euler_zyx
        robot["R"][...] = rs.R
        if self.nq > 6:  # the null-space behaviour reads q, q̇ from the robot record
            rb = self._fields["robot"]
            rb["q"][...] = q
            rb["dq"][...] = dq
        coords.J_hat[...] = ms.J_hat
        coords.Jdot_hat_qdot[...] = ms.Jdot_hat_qdot
        coords.eta[...] = ms.eta
        coords.xi[...] = ms.xi
        coords.y_hat_dot[...] = ms.y_hat_dot
        coords.E[...] = ms.E
        return nb_law_ws(self._wsr, w, False, as_vector(dq, "dq", self.nq))

    def _fused_recover(self, code: int, q: np.ndarray, dq: np.ndarray) -> int:
        """Finish a fused sample whose kernel stopped at ``code`` >= F_BAD_INPUT: raise the
        error of the split path or, for SampleFlag.COORDS_FAILED, redo the coordinates in
        Python (cold start of a lost warm projection, or its error) and run the law. Returns
        the law's LawStatus plus SampleFlag.INFEASIBLE where the coordinates are outside.
        """
        if code == F_BAD_INPUT:
            as_vector(q, "q", self.nq)  # raises with the offending value
            as_vector(dq, "dq", self.nq)
            raise ConfigurationError(f"q and dq must be finite, got {q!r}, {dq!r}", name="q")
        fast = self._fast
        if code == F_ANALYTIC:
            self._analytic_terms_fast(fast.robot_state, dq, fast.arrays)  # raises
        # COORDS_FAILED: robot block, J_a and the wrench are in the workspace
        feasible = fast.update_into(*fast.arrays)
        status = nb_law_ws(self._wsr, self._wbuf, False, dq)
        return status + (0 if feasible else F_INFEASIBLE)

    def _update_references(self, ms: Any, t: float) -> None:
        """The Python-side references of one sample: Δσ(t), nonlinear stiffnesses, σ_r(θ*)."""
        S = self._S
        if not self._static_deviation:
            k = self.k
            dev = self.deviation(t)
            S["x_d"][k:3] = dev.value
            S["v_d"][k:3] = dev.rate
            S["a_d"][k:3] = dev.accel
        if self._nonlinear_rows:
            x_p, x_d, stiffness = S["x_p"], S["x_d"], self._P["k"]
            for i, par in self._nonlinear_rows:
                stiffness[i] = par.stiffness(float(x_p[i] - x_d[i]))
        if not self._constant_orientation:
            self.orientation_ref.terms(ms.theta, ms.y_hat_dot[: self.k])

    @staticmethod
    def _as_wrench(wrench: Any, name: str = "wrench") -> np.ndarray:
        if wrench.__class__ is not np.ndarray or wrench.dtype is not _F64:
            wrench = np.asarray(wrench, dtype=np.float64)
        if wrench.shape != _SHAPE6:
            raise ConfigurationError(
                f"{name} must have shape (6,) [f; m], got shape {wrench.shape}",
                name=name,
                value=wrench,
            )
        return wrench

    def _measure_general(self, q: Any, dq: Any, t: float) -> tuple[Any, Any]:
        """Robot terms and coordinates of the first sample after :meth:`reset` (which may be
        the reset's own sample) or through ``robot.compute``/``coordinates.update``."""
        primed = self._primed
        if primed is None:
            if not self._is_reset:
                raise ConfigurationError(
                    f"{type(self).__name__}.step called before reset(q, dq, t)", name="reset"
                )
            fast = self._fast
            coords = self.coordinates
            if fast is not None and fast.robot is self.robot and fast.coordinates is coords:
                rs, ms = self._measure_fast(fast, q, dq)
            elif self.euler_mode:
                rs, J, jdq = self._robot_terms(q, dq)
                ms = self.coordinates.update(rs.p, J @ dq, J, jdq)
            else:
                rs = self.robot.compute(q, dq)
                J, jdq = rs.J, rs.Jdot_qdot
                ms = self.coordinates.update(rs.p, J @ dq, J, jdq)
            self._rs, self._ms = rs, ms
        elif primed[0] == t and np.array_equal(primed[1], q) and np.array_equal(primed[2], dq):
            rs, ms = self._rs, self._ms  # same sample as reset: do not integrate η twice
            self._primed = None
        else:
            rs, ms = self._measure(q, dq)
            self._rs, self._ms = rs, ms
            self._primed = None
        self._running = self._primed is None
        self._hot = self._fast if self._running else None
        self._hot_fused = self._fused if self._running else None
        return rs, ms

    def _raise_status(self, status: int, ms: Any) -> None:
        if status == STATUS_BAD_WRENCH:
            w = self._wbuf.copy()
            raise ConfigurationError(
                f"wrench must be finite, got {w.tolist()}", name="wrench", value=w
            )
        if status == STATUS_JHAT_SINGULAR:
            raise SingularityError(
                f"{self.name}: the manifold Jacobian Ĵ = L J is singular (feasible="
                f"{ms.feasible}, beta={np.asarray(ms.beta).tolist()}): robot singularity or "
                "outside the feasible neighbourhood (6)",
                value=np.asarray(ms.beta).tolist(),
            )
        if status == STATUS_E_SINGULAR:
            raise SingularityError(
                f"{self.name}: E (manifold coordinate map) is singular, beta="
                f"{np.asarray(ms.beta).tolist()}: outside the feasible neighbourhood (6)",
                value=np.asarray(ms.beta).tolist(),
            )
        if status == STATUS_NONFINITE_COMMAND:
            cmd = self._cmd.copy()
            raise NumericalError(
                f"{self.name}: the command came out non-finite, {cmd.tolist()} (wrench "
                f"{self._wbuf.tolist()}, v = {self._tel['v'].tolist()})",
                value=cmd,
            )
        raise SingularityError(
            f"{self.name}: the tool's orientation relative to sigma_r reached ZYX "
            f"theta_ed = ±pi/2 (phi_ed = {self._tel['phi_ed'].tolist()}); "
            "the relative rotation must stay below 90 deg",
            value=self._tel["phi_ed"].tolist(),
        )

    # ------------------------------------------------------------------ telemetry
    def telemetry(self) -> dict[str, Any]:
        """Signals of the last sample (copies). Keys and shapes (k tangential, 3 − k transversal):

        ``mode`` int (0), ``theta`` (k,), ``eta``/``eta_ref``/``eta_desired`` (k,) [m],
        ``eta_dot``/``eta_dot_ref``/``eta_ddot_ref`` (k,), ``xi``/``xi_ref``/``xi_desired``
        (3 − k,) [m], ``xi_dot``/``xi_dot_ref`` (3 − k,), ``tau_manifold`` (3,) projected operator
        forces [τ_∥; τ_⊥ (τ_⋔)] (22) [N], ``mu`` (3,) projected torques (μ^d of (25) or τ_r)
        [N m], ``phi_ed``/``phi_pd``/``phi_pd_dot``/``phi_ep`` (3,) [rad], ``omega_d`` (3,),
        ``v`` (6,) the linearized system's input, ``error`` (6,), ``command`` (6,), ``beta``,
        ``feasible`` bool, ``point`` (3,) σ_t(θ*), ``frame`` (3, 3) the manifold frame at θ*
        (columns: surface (t1, t2, e_⊥), path (e_∥, e_⊥, e_⋔)).
        """
        return dict(self._telemetry_items(self._tel_flat.copy(), self._ms, True))

    def _telemetry_items(self, tel: np.ndarray, ms: Any, copy: bool) -> list[tuple[str, Any]]:
        """(key, value) pairs of :meth:`telemetry` in order; ``tel`` the flat telemetry record
        (a copy, or the workspace's for the index tables); ``copy``: copy the state's arrays.
        For n > 6 the null space's ``posture_error`` (1,) ‖q_r − q‖ [rad] and
        ``null_task`` (n,) the secondary task before projection (τ0 [N m] or q̇0 [rad/s]) come
        last."""
        items = self._telemetry_items_base(tel, ms, copy)
        if self.null_space is not None:
            ns = self._fields["law"]["ns"]
            e, x0 = ns["e_norm"].reshape(1), ns["x0"]
            items += [
                ("posture_error", e.copy() if copy else e),
                ("null_task", x0.copy() if copy else x0),
            ]
        return items

    def _telemetry_items_base(self, tel: np.ndarray, ms: Any, copy: bool) -> list[tuple[str, Any]]:
        k = self.k
        items: list[tuple[str, Any]] = [("mode", 0)]
        items += [(key, tel[at]) for key, at in self._tel_keys]
        if self._ends_mode == "release":
            rel = self._end["released"]
            items[0] = ("mode", int(rel) if copy else rel)
        if self._ends_mode != "none" or self.pull_in is not None:
            state = self._end["state"].reshape(1)
            lo, hi = self._end["lo"][:k], self._end["hi"][:k]
            items += [
                ("end_state", state.copy() if copy else state),
                ("end_margin_lo", lo.copy() if copy else lo),
                ("end_margin_hi", hi.copy() if copy else hi),
            ]
        if self.dynamic:  # the friction feedforward τ_ff and the disturbance estimate d̂
            ff, dh = self._fc["ff"], self._fc["dhat"]
            items += [
                ("tau_friction", ff.copy() if copy else ff),
                ("tau_disturbance", dh.copy() if copy else dh),
            ]
        if ms is None:
            return items
        if not copy:
            ydh = ms.y_hat_dot
            items += [
                ("theta", ms.theta),
                ("eta", ms.eta),
                ("eta_dot", ydh[:k]),
                ("xi", ms.xi),
                ("xi_dot", ydh[k:3]),
                ("beta", ms.beta),
                ("feasible", bool(ms.feasible)),
                ("point", ms.point),
                ("frame", ms.frame),
            ]
            return items
        ydh = np.array(ms.y_hat_dot, dtype=float)
        items += [
            ("theta", np.array(ms.theta, dtype=float, ndmin=1)),
            ("eta", np.array(ms.eta, dtype=float)),
            ("eta_dot", ydh[:k]),
            ("xi", np.array(ms.xi, dtype=float)),
            ("xi_dot", ydh[k:3]),
            ("beta", np.array(ms.beta, dtype=float)),
            ("feasible", bool(ms.feasible)),
            ("point", np.array(ms.point, dtype=float)),
            ("frame", np.array(ms.frame, dtype=float)),
        ]
        return items

    def telemetry_dtype(self) -> np.dtype:
        """The fields of one telemetry row, in order: the keys of :meth:`telemetry` with their
        shapes; ``mode`` int64, ``feasible`` bool, every other field float64. Fixed from
        :meth:`reset` to the next reset.

        The law's keys are the fields of :func:`law_telemetry_keys` (views of its telemetry
        record), then the boundary law's (``end_state`` (1,), ``end_margin_lo``/``_hi`` (k,),
        with ends or pull-in), the friction compensation's (``tau_friction``,
        ``tau_disturbance`` (n,), dynamic laws) and the coordinates' (``theta``, ``eta``,
        ``eta_dot`` (k,), ``xi``, ``xi_dot`` (3 − k,), ``beta``, ``feasible``, ``point`` (3,),
        ``frame`` (3, 3); the shapes of ``beta`` and of foreign coordinates' values as
        measured at :meth:`reset`).

        Raises:
            ConfigurationError: before :meth:`reset`.
        """
        if not self._is_reset:
            raise ConfigurationError(
                f"{type(self).__name__}.telemetry_spec called before reset(q, dq, t)",
                name="reset",
            )
        k, n, f8 = self.k, self.nq, np.float64
        keys = law_telemetry_keys(k, n)
        fields: list[tuple[Any, ...]] = [("mode", np.int64)]
        fields += [(name, f8, keys.fields[name][0].shape) for name in keys.names]
        if self._ends_mode != "none" or self.pull_in is not None:
            fields += [("end_state", f8, (1,)), ("end_margin_lo", f8, (k,))]
            fields += [("end_margin_hi", f8, (k,))]
        if self.dynamic:
            fields += [("tau_friction", f8, (n,)), ("tau_disturbance", f8, (n,))]
        ms = self._ms
        if ms is not None:
            fields += [
                ("theta", f8, np.shape(np.array(ms.theta, ndmin=1))),
                ("eta", f8, np.shape(ms.eta)),
                ("eta_dot", f8, (k,)),
                ("xi", f8, np.shape(ms.xi)),
                ("xi_dot", f8, (3 - k,)),
                ("beta", f8, np.shape(ms.beta)),
                ("feasible", np.bool_),
                ("point", f8, np.shape(ms.point)),
                ("frame", f8, np.shape(ms.frame)),
            ]
        if self.null_space is not None:
            fields += [("posture_error", f8, (1,)), ("null_task", f8, (n,))]
        return np.dtype(fields)

    def telemetry_spec(self) -> tuple[tuple[str, tuple[int, ...], str], ...]:
        """The layout of :meth:`telemetry_into`: ``(key, shape, kind)`` per field of
        :meth:`telemetry_dtype`, in order; kind ``'f'`` float, ``'i'`` int (``mode``), ``'b'``
        bool (``feasible``). Fixed from :meth:`reset` to the next reset.

        Raises:
            ConfigurationError: before :meth:`reset`.
        """
        spec = self._tel_spec
        if spec is None:
            spec = telemetry_spec_of_dtype(self.telemetry_dtype())
            self._tel_spec = spec
            self._tel_tables = self._telemetry_tables(spec)
        return spec

    def _telemetry_tables(self, spec: tuple[tuple[str, tuple[int, ...], str], ...]) -> tuple:
        """``(ms_ok, idx_ok, ms_bad, idx_bad)``: gather indices into the workspace for the
        samples measured into it (feasible or not); ``(None,) * 4`` without a fast path."""
        fast = self._fast
        if fast is None:
            return (None, None, None, None)
        out: list[Any] = []
        for ms in (fast.ms_feasible, fast.ms_infeasible):
            items = self._telemetry_items(self._tel_flat, ms, False)
            idx = workspace_index_table(
                self._ws,
                items,
                spec,
                zero=field_offset(self._wsr.dtype, "zero"),
                one=field_offset(self._wsr.dtype, "one"),
            )
            out += [ms, idx]
        return tuple(out)

    def telemetry_into(self, out: np.ndarray) -> None:
        """Write the last sample's :meth:`telemetry` values into ``out``, flattened (C order)
        in :meth:`telemetry_spec` order (ints and bools as 0/1 floats).

        On the hot path one compiled gather from the workspace (about a microsecond);
        otherwise (the first sample after :meth:`reset`, other robots or coordinates) it is
        filled from :meth:`telemetry`.

        Args:
            out: float64 (N,) with N = Σ prod(shape) over the spec (e.g. one row of a log).

        Raises:
            ConfigurationError: before :meth:`reset`, or ``out`` not a float64 (N,) array.
        """
        tables = self._tel_tables
        if tables is None:
            self.telemetry_spec()
            tables = self._tel_tables
        ms = self._ms
        if ms is tables[0]:
            idx = tables[1]
        elif ms is tables[2]:
            idx = tables[3]
        else:
            idx = None
        if idx is not None and out.__class__ is np.ndarray and out.dtype is _F64:
            if out.ndim == 1 and nb_gather(self._ws, idx, out):
                return
        fill_telemetry_row(self.telemetry(), self.telemetry_spec(), out)


class DynamicManifoldController(ManifoldController):
    """Dynamic SFC/PFC: torque command τ_d of (17)/(39) with position control (19)/(41).

    Soft transversal and soft orientation unless given.

    Args (``robot``, ``manifold``, ``coordinates`` and the keyword ``options`` are those of
    :class:`ManifoldController`):
        gains: :class:`DynamicGains` (default Table III; a_ξ acts on every transversal row).
        friction_compensation: :class:`FrictionCompensation` (default: friction fed forward
            at the reference joint velocity plus a disturbance observer, docs/equations.md).

    Returns of :meth:`step`: joint torques τ_d (n,) [N m].
    """

    command_mode: ClassVar[str] = "torque"
    dynamic: ClassVar[bool] = True
    default_mode: ClassVar[str] = "soft"

    def __init__(
        self,
        robot: Any,
        manifold: Any,
        coordinates: Any = None,
        *,
        gains: DynamicGains | None = None,
        friction_compensation: FrictionCompensation | None = None,
        **options: Any,
    ) -> None:
        self.gains = DynamicGains.paper() if gains is None else gains
        if not isinstance(self.gains, DynamicGains):
            raise ConfigurationError(
                f"gains must be a DynamicGains, got {gains!r}", name="gains", value=gains
            )
        fcomp = FrictionCompensation() if friction_compensation is None else friction_compensation
        if not isinstance(fcomp, FrictionCompensation):
            raise ConfigurationError(
                f"friction_compensation must be a FrictionCompensation, got {fcomp!r}",
                name="friction_compensation",
                value=fcomp,
            )
        self.friction_compensation = fcomp
        super().__init__(robot, manifold, coordinates, **options)
        self._fill_friction()

    def set_friction_compensation(self, friction_compensation: FrictionCompensation) -> None:
        """Replace :attr:`friction_compensation`; the observer restarts from d̂ = 0.

        Raises:
            ConfigurationError: not a :class:`FrictionCompensation`.
        """
        if not isinstance(friction_compensation, FrictionCompensation):
            raise ConfigurationError(
                "friction_compensation must be a FrictionCompensation, got "
                f"{friction_compensation!r}",
                name="friction_compensation",
                value=friction_compensation,
            )
        self.friction_compensation = friction_compensation
        self._fill_friction()

    def _fill_friction(self) -> None:
        """The ``fc`` record from :attr:`friction_compensation` and the robot model."""
        fc, fcomp = self._fc, self.friction_compensation
        self._wsr["fc"] = 0
        fc["alpha"] = -math.expm1(-fcomp.observer_gain * self.dt)
        fc["mode"] = {"reference": FF_REFERENCE, "measured": FF_MEASURED, "none": FF_NONE}[
            fcomp.feedforward
        ]
        fr = getattr(self.robot, "friction", None)
        if fr is not None:
            fc["visc"][:] = fr.viscous
            fc["coul"][:] = fr.coulomb
            fc["inv_vs_model"] = 1.0 / fr.v_smooth
        fc["inv_vs_ff"] = 1.0 / fcomp.v_smooth
        fc["alpha_c"] = -math.expm1(-fcomp.coulomb_gain * self.dt)
        tau_max = np.asarray(getattr(self.robot, "tau_max", np.full(self.nq, np.inf)), dtype=float)
        fc["tau_max"][:] = tau_max
        lim = fcomp.limit * tau_max
        fc["limit"][:] = np.where(np.isfinite(lim), lim, 1e300)

    def _fill_gains(self) -> None:
        P, k, g = self._P, self.k, self.gains
        a0, a1, a2 = P["a0"], P["a1"], P["a2"]
        for i in range(3):
            a0[i], a1[i], a2[i] = g.a_eta if i < k else g.a_xi
        a0[3:] = 0.0
        a1[3:] = g.a_o[0]
        a2[3:] = g.a_o[1]


class KinematicManifoldController(ManifoldController):
    """Kinematic SFC/PFC: velocity command q̇_ref of (29)/(43) with position control (31)/(45).

    Hard transversal and hard orientation unless given.

    Args (``robot``, ``manifold``, ``coordinates`` and the keyword ``options`` are those of
    :class:`ManifoldController`):
        gains: :class:`KinematicGains` (default Table VI).

    Returns of :meth:`step`: joint velocity reference q̇_ref (n,) [rad/s].
    """

    command_mode: ClassVar[str] = "velocity"
    dynamic: ClassVar[bool] = False
    default_mode: ClassVar[str] = "hard"

    def __init__(
        self,
        robot: Any,
        manifold: Any,
        coordinates: Any = None,
        *,
        gains: KinematicGains | None = None,
        **options: Any,
    ) -> None:
        self.gains = KinematicGains.paper_table6() if gains is None else gains
        if not isinstance(self.gains, KinematicGains):
            raise ConfigurationError(
                f"gains must be a KinematicGains, got {gains!r}", name="gains", value=gains
            )
        super().__init__(robot, manifold, coordinates, **options)

    def _fill_gains(self) -> None:
        P, k, g = self._P, self.k, self.gains
        P["a0"][:] = 0.0
        P["a2"][:] = 0.0
        a1 = P["a1"]
        for i in range(3):
            a1[i] = g.a_eta if i < k else g.a_xi
        a1[3:] = g.a_r
