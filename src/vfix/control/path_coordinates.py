"""PFC path coordinates (paper App. A, (37)–(38)): ŷ_p = [η1, ξ1, ξ3, ζ] and their Jacobians.

With r = y_t − σ(θ*), the denominator h = ‖σ'‖² − σ''ᵀr and the parallel-transport frame
(e_∥, e_⊥, e_⋔) of the curve at θ*:

    θ̇* = σ'ᵀẏ_t / h,
    η1 = s(θ*) (arc length),            η̇1 = ‖σ'‖θ̇* = β e_∥ᵀẏ_t,   β = ‖σ'‖²/h,
    ξ1 = e_⊥ᵀr,                         ξ̇1 = e_⊥ᵀẏ_t + (e_⊥'ᵀr) θ̇*,
    ξ3 = e_⋔ᵀr,                         ξ̇3 = e_⋔ᵀẏ_t + (e_⋔'ᵀr) θ̇*,

so E_p = [β e_∥ᵀ; e_⊥ᵀ + (e_⊥'ᵀr/h) σ'ᵀ; e_⋔ᵀ + (e_⋔'ᵀr/h) σ'ᵀ] (38). For an exact
parallel-transport frame e_⊥'ᵀr = e_⋔'ᵀr = 0 and E_p is the paper's [β e_∥ᵀ; e_⊥ᵀ; e_⋔ᵀ];
the frame-derivative terms are kept so that E_p is the exact Jacobian of (η1, ξ1, ξ3) for the
frame the curve provides (the generic frame is only rotation minimizing up to interpolation
error, and spreads the holonomy of closed curves). L_p = blockdiag(E_p, I3), Ĵ_p = L_p J.

J̇̂_p q̇ = L̇_p ẏ + L_p J̇q̇ is [η̈1, ξ̈1, ξ̈3] evaluated with ÿ_t := (J̇q̇)_t, i.e. the second
derivatives without the terms in q̈ (SPEC §3, needs σ''' and d²F/dθ²):

    ḣ  = (2σ'ᵀσ'' − σ'''ᵀr) θ̇ − σ''ᵀ(ẏ_t − σ'θ̇),
    θ̈  = (σ'ᵀÿ_t + σ''ᵀẏ_t θ̇ − ḣ θ̇)/h,
    η̈1 = ‖σ'‖θ̈ + (σ'ᵀσ''/‖σ'‖) θ̇²,
    ξ̈1 = (e_⊥'ᵀẏ_t)θ̇ + e_⊥ᵀÿ_t + (e_⊥''ᵀr θ̇ + e_⊥'ᵀ(ẏ_t − σ'θ̇))θ̇ + (e_⊥'ᵀr)θ̈,

and ξ̈3 likewise with e_⋔. The rotational rows pass through unchanged (ζ = y_r).
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from vfix._jit import compiled_entry
from vfix._validate import as_array, as_positive, as_vector
from vfix.control.manifold_state import ManifoldState
from vfix.errors import ConfigurationError, OutsideFeasibleRegion
from vfix.geometry import _curve_kernels as ck
from vfix.geometry.curve import Curve, KernelCurve

__all__ = ["PathCoordinates"]

logger = logging.getLogger(__name__)

_BAD_INPUT = {ck.ERR_YDOT: "ydot", ck.ERR_JDQ: "Jdot_qdot", ck.ERR_J: "J"}

_F64 = np.dtype(np.float64)
_new_tuple = tuple.__new__


def _vec(x: Any, n: int, name: str) -> np.ndarray:
    """Hot-loop fast path: a contiguous float64 (n,) array is used as is (finiteness is
    checked in the kernel); anything else goes through the validator."""
    if type(x) is np.ndarray and x.shape == (n,) and x.dtype is _F64 and x.strides[0] == 8:
        return x
    return np.ascontiguousarray(as_vector(x, name, n))


def _jac(J: Any) -> np.ndarray:
    if type(J) is np.ndarray and J.ndim == 2 and J.shape[0] == 6 and J.dtype is _F64:
        if J.flags.c_contiguous:
            return J
    return np.ascontiguousarray(as_array(J, "J", (6, None)))


_MS_FIELDS = ManifoldState._fields[:-1]  # the array fields (all but ``feasible``)


def _views(out: np.ndarray) -> tuple[np.ndarray, ...]:
    """The array fields of a :class:`ManifoldState` as views of the sample record ``out``
    ((1,) of :func:`~vfix.geometry._curve_kernels.path_sample_dtype`), by field name."""
    return tuple([out[name][0] for name in _MS_FIELDS])


class PathCoordinates:
    """Stateful PFC coordinate transformation (37)–(38) for one curve.

    Keeps the warm start θ* between samples (predicted by θ* + θ̇*·dt), unwraps θ* on closed
    curves (lap counting: θ* grows by the period per lap, η by the length) and the η offset.

    Args:
        curve: the path γ_t, a :class:`vfix.geometry.curve.Curve`.
        dt: sampling time T_s [s] > 0 (used for the warm-start prediction).
        strict: raise :class:`OutsideFeasibleRegion` (with ``beta``) whenever the point leaves
            the feasible neighbourhood; by default the state is returned with
            ``feasible=False`` and finite values (h is clamped to ±1e-9‖σ'‖² in E_p).
        predict: predict the warm start with θ̇*·dt.
        extend: continue an open curve beyond its ends along the end tangents
            (:func:`vfix.geometry._curve_kernels.extend_into`): η keeps measuring how far the
            tool went past an end (η < 0 before the start, η > L past the end, plus the η
            offset) and ξ is the distance from the straight continuation; the samples there
            are regular (feasible). Used by the end stops of the manifold laws
            (``ends=``). False: η saturates at the ends (the endpoint is the closest point).

    Raises:
        ConfigurationError: curve is not a Curve, dt not > 0.
    """

    def __init__(
        self,
        curve: Curve,
        dt: float,
        *,
        strict: bool = False,
        predict: bool = True,
        extend: bool = False,
    ) -> None:
        if not isinstance(curve, Curve):
            raise ConfigurationError(
                f"curve must be a vfix.geometry.curve.Curve, got {curve!r}",
                name="curve",
                value=curve,
            )
        self.curve = curve
        self.dt = as_positive(dt, "dt")
        self.strict = bool(strict)
        self.predict = bool(predict)
        self._extend = bool(extend)
        self._closed = curve.closed
        self._lo = float(curve.domain[0, 0])
        self._period = curve.period
        self._fused = isinstance(curve, KernelCurve)
        # the whole state in one record (the kernel updates it in place), ck.PATH_STATE
        self._st = np.zeros(1, dtype=ck.PATH_STATE)
        self._entries: dict[int, Any] = {}  # n -> ck.k_path_step's entry (see _update_into)
        self.reset()

    # ------------------------------------------------------------------ state handling
    def reset(self, theta0: float | None = None, eta0: float | None = None) -> None:
        """Forget the warm start and the η offset.

        Args:
            theta0: θ seed for the next update (warm start; on closed curves it also selects
                the lap: θ* is unwrapped to the value nearest theta0). None: global search.
            eta0: η at the next update (the offset is chosen so). None: η = arc length s(θ*).
        """
        seed = None if theta0 is None else self._finite(theta0, "theta0")
        pending = None if eta0 is None else self._finite(eta0, "eta0")
        st = self._st
        st[...] = 0
        st["dt"] = self.dt
        st["predict"] = 1.0 if self.predict else 0.0
        st["extend"] = 1.0 if self._extend else 0.0
        if seed is not None:
            st["seed"] = seed
            st["has_seed"] = 1.0
        if pending is not None:
            st["pending_eta"] = pending
            st["has_pending"] = 1.0
        self._last: np.ndarray | None = None  # sample record (1,) of the last update
        self._state: ManifoldState | None = None  # ManifoldState of it (built lazily)

    def set_eta(self, eta: float) -> None:
        """Set the current η to ``eta`` [m] (hand-over at controller switches).

        Shifts the offset so that η at the last update equals ``eta``; before the first
        update, η at the next update will equal ``eta``.
        """
        value = self._finite(eta, "eta")
        st = self._st
        if st["has_theta"][0] == 0.0:
            st["pending_eta"] = value
            st["has_pending"] = 1.0
        else:
            st["offset"] = value - st["arc"][0]

    @staticmethod
    def _finite(x: Any, name: str) -> float:
        try:
            v = float(x)
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(f"{name} must be a number, got {x!r}", name=name) from exc
        if not math.isfinite(v):
            raise ConfigurationError(f"{name} must be finite, got {x!r}", name=name, value=x)
        return v

    @property
    def theta(self) -> float | None:
        """θ* of the last update (unwrapped on closed curves), None before the first."""
        st = self._st[0]
        return float(st["theta"]) if st["has_theta"] != 0.0 else None

    @property
    def eta(self) -> float | None:
        """η of the last update [m], None before the first."""
        return None if self._last is None else float(self._last["eta"][0, 0])

    @property
    def extend(self) -> bool:
        """True if the open ends are continued along their tangents (see the class docstring)."""
        return self._extend

    @extend.setter
    def extend(self, value: bool) -> None:
        self._extend = bool(value)
        self._st["extend"] = 1.0 if self._extend else 0.0

    @property
    def margins(self) -> np.ndarray | None:
        """(2,) distances [m] along the path from the last sample to its start and its end,
        [η − η(start), η(end) − η] (negative beyond an end with ``extend``; +inf on a closed
        curve); None before the first update."""
        if self._last is None:
            return None
        return self._last["margin"][0].copy()

    @property
    def laps(self) -> int:
        """Completed laps of a closed curve, floor((θ* − θ_min)/period); 0 if open."""
        theta = self.theta
        if not self._closed or theta is None:
            return 0
        return math.floor((theta - self._lo) / self._period)

    @property
    def state(self) -> ManifoldState | None:
        """The last :class:`ManifoldState`, None before the first update."""
        if self._state is None and self._last is not None:
            # after an internal (controller) update: a snapshot, independent of later updates
            out = self._last.copy()
            self._state = _new_tuple(ManifoldState, (*_views(out), bool(out["feasible"][0] != 0.0)))
        return self._state

    # ------------------------------------------------------------------ the transformation
    def update(self, p: Any, ydot: Any, J: Any, Jdot_qdot: Any) -> ManifoldState:
        """Path coordinates of the TCP at one sample, (37)–(38) and App. A.

        Args:
            p: (3,) TCP position y_t [m].
            ydot: (6,) ẏ = J q̇: [v (3,) m/s; rotational rows (3,)].
            J: (6, n) J_g or J_a (rotational rows are passed through).
            Jdot_qdot: (6,) J̇ q̇ [m/s², rotational rows].

        Returns:
            :class:`ManifoldState` with theta (1,) (unwrapped), point, frame (e_∥, e_⊥, e_⋔),
            eta (1,) [m], xi (2,) [m], y_hat_dot (6,), E (3, 3) = E_p, J_hat (6, n),
            Jdot_hat_qdot (6,), beta (1,), feasible.

        Raises:
            ConfigurationError: wrong shapes or non-finite inputs.
            OutsideFeasibleRegion: only with ``strict=True``, when not feasible.
        """
        y = _vec(p, 3, "p")
        v = _vec(ydot, 6, "ydot")
        a = _vec(Jdot_qdot, 6, "Jdot_qdot")
        Jm = _jac(J)
        out = np.empty(1, dtype=ck.path_sample_dtype(Jm.shape[1]))  # the kernel writes it all
        feasible = self._update_into(y, v, Jm, a, out, p)
        state = _new_tuple(ManifoldState, (*_views(out), feasible))
        self._state = state
        return state

    def _update_into(
        self,
        y: np.ndarray,
        v: np.ndarray,
        J: np.ndarray,
        a: np.ndarray,
        out: np.ndarray,
        p: Any = None,
    ) -> bool:
        """One update into the sample record ``out`` ((1,) of ``ck.path_sample_dtype(n)``), no
        ManifoldState (the hot path).

        Inputs must be C-contiguous float64 arrays of the right shapes (``update`` checks them;
        the controllers pass views of their workspace, ``out`` its ``coords`` record). Returns
        ``feasible``. ``p`` is the caller's position (for messages).

        Raises:
            ConfigurationError: non-finite inputs (nothing is modified then).
            OutsideFeasibleRegion: only with ``strict=True``, when not feasible (the state is
                updated; :attr:`state` shows the infeasible sample).
        """
        if self._fused:
            c = self.curve
            # the kernel's compiled entry for these argument types (per joint count n): the
            # dispatcher would type the two records on every call (~0.5 µs)
            entry = self._entries.get(J.shape[1])
            if entry is None:
                args = (c._meta, c._data, self._st, y, v, a, J, out)
                entry = self._entries[J.shape[1]] = compiled_entry(ck.k_path_step, args)
            err = entry(c._meta, c._data, self._st, y, v, a, J, out)
            if err and err != ck.ERR_INFEASIBLE:
                self._raise_input(err, y if p is None else p)
        else:
            err = self._update_python(y, v, J, a, out, y if p is None else p)
        self._last = out
        self._state = None
        if err:  # ERR_INFEASIBLE
            if self.strict:
                self._raise_infeasible(y)
            return False
        return True

    def _update_python(
        self, y: np.ndarray, v: np.ndarray, J: np.ndarray, a: np.ndarray, out: np.ndarray, p: Any
    ) -> int:
        """:meth:`_update_into` for a curve without compiled kernels (Python projection).

        Returns ck.ERR_NONE (feasible) or ck.ERR_INFEASIBLE; raises on non-finite inputs."""
        if not np.all(np.isfinite(y)):
            self._raise_input(ck.ERR_P, p)
        err = ck.input_code(v, a, J)
        if err:
            self._raise_input(err, p)
        st = self._st[0]
        if st["has_theta"] != 0.0:
            ref: float | None = float(st["theta"])
            theta0: float | None = ref
            if self.predict:
                theta0 = float(st["theta"]) + float(st["theta_dot"]) * self.dt
        else:
            ref = float(st["seed"]) if st["has_seed"] != 0.0 else None
            theta0 = ref
        theta, status, d, F, _xi, _dist, _h = self.curve._project_jet(y, theta0)
        if self._closed and ref is not None:
            theta += round((ref - theta) / self._period) * self._period
        arc = self.curve._arc(theta)
        return int(
            ck.k_path_sample(
                self._st,
                self._closed,
                float(self.curve.length),
                float(theta),
                int(status),
                float(arc),
                np.ascontiguousarray(d, dtype=np.float64),
                np.ascontiguousarray(F, dtype=np.float64),
                y,
                v,
                a,
                J,
                out,
            )
        )

    def _raise_input(self, err: int, p: Any) -> None:
        if err == ck.ERR_P:
            raise ConfigurationError(f"p must be finite, got {p!r}", name="p", value=p)
        name = _BAD_INPUT[err]
        raise ConfigurationError(f"{name} must be finite", name=name)

    def _raise_infeasible(self, y: np.ndarray) -> None:
        out = self._last
        rec = out[0]
        beta = float(rec["beta"][0])
        status = ck.CurveStatus(int(rec["status"]))
        raise OutsideFeasibleRegion(
            f"p = {y.tolist()} is outside the feasible neighbourhood of {self.curve!r}: "
            f"beta = {beta:.6g}, denominator h = {float(rec['h']):.6g}, status = "
            f"{int(status)} ({status.name}; 0 ok, 1 endpoint minimum, 2 not converged, 3 on "
            "the axis/degenerate)",
            beta=beta,
        )

    def __repr__(self) -> str:
        return f"PathCoordinates({self.curve!r}, dt={self.dt})"
