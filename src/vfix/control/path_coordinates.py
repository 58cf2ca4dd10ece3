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

from vfix._validate import as_array, as_positive, as_vector
from vfix.control.manifold_state import ManifoldState
from vfix.errors import ConfigurationError, OutsideFeasibleRegion
from vfix.geometry import _curve_kernels as ck
from vfix.geometry.curve import Curve, KernelCurve

__all__ = ["PathCoordinates"]

logger = logging.getLogger(__name__)

_BAD_INPUT = {1: "ydot", 2: "Jdot_qdot", 3: "J"}


_F64 = np.dtype(np.float64)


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

    Raises:
        ConfigurationError: curve is not a Curve, dt not > 0.
    """

    def __init__(
        self, curve: Curve, dt: float, *, strict: bool = False, predict: bool = True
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
        self._closed = curve.closed
        self._lo = float(curve.domain[0, 0])
        self._period = curve.period
        self._fused = isinstance(curve, KernelCurve)
        self.reset()

    # ------------------------------------------------------------------ state handling
    def reset(self, theta0: float | None = None, eta0: float | None = None) -> None:
        """Forget the warm start and the η offset.

        Args:
            theta0: θ seed for the next update (warm start; on closed curves it also selects
                the lap: θ* is unwrapped to the value nearest theta0). None: global search.
            eta0: η at the next update (the offset is chosen so). None: η = arc length s(θ*).
        """
        self._seed = None if theta0 is None else self._finite(theta0, "theta0")
        self._pending_eta = None if eta0 is None else self._finite(eta0, "eta0")
        self._offset = 0.0
        self._theta: float | None = None
        self._theta_dot = 0.0
        self._arc: float | None = None
        self._state: ManifoldState | None = None

    def set_eta(self, eta: float) -> None:
        """Set the current η to ``eta`` [m] (hand-over at controller switches).

        Shifts the offset so that η at the last update equals ``eta``; before the first
        update, η at the next update will equal ``eta``.
        """
        value = self._finite(eta, "eta")
        if self._arc is None:
            self._pending_eta = value
        else:
            self._offset = value - self._arc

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
        return self._theta

    @property
    def eta(self) -> float | None:
        """η of the last update [m], None before the first."""
        return None if self._state is None else float(self._state.eta[0])

    @property
    def laps(self) -> int:
        """Completed laps of a closed curve, floor((θ* − θ_min)/period); 0 if open."""
        if not self._closed or self._theta is None:
            return 0
        return math.floor((self._theta - self._lo) / self._period)

    @property
    def state(self) -> ManifoldState | None:
        """The last :class:`ManifoldState`, None before the first update."""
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
        if self._theta is not None:
            theta0: float | None = self._theta
            if self.predict:
                theta0 = self._theta + self._theta_dot * self.dt
        else:
            theta0 = self._seed
        ref = self._theta if self._theta is not None else self._seed
        if self._fused:
            point = np.empty(3)
            frame = np.empty((3, 3))
            xi = np.empty(2)
            E = np.empty((3, 3))
            yhd = np.empty(6)
            jdh = np.empty(6)
            Jh = np.empty((6, Jm.shape[1]))
            c = self.curve
            theta, status, arc, h, th_d, sp2, code = ck.k_path_update(
                c._meta, c._data, y, 0.0 if theta0 is None else theta0, theta0 is not None,
                0.0 if ref is None else ref, ref is not None, v, a, Jm,
                point, frame, xi, E, yhd, jdh, Jh,
            )  # fmt: skip
        else:
            theta, status, d, F, _xi, _dist, _h = self.curve._project_jet(y, theta0)
            if self._closed and ref is not None and status != ck.STATUS_NONFINITE:
                theta += round((ref - theta) / self._period) * self._period
            arc = self.curve._arc(theta) if status != ck.STATUS_NONFINITE else 0.0
            E, yhd, jdh, Jh, xi, h, th_d, code = ck.path_coordinates(d, F, y, v, a, Jm)
            sp2 = float(d[1] @ d[1])
            point, frame = d[0], F[0]
        if status == ck.STATUS_NONFINITE:
            raise ConfigurationError(f"p must be finite, got {p!r}", name="p", value=p)
        if code:
            name = _BAD_INPUT[code]
            raise ConfigurationError(f"{name} must be finite", name=name)
        hmin = ck.H_TOL * sp2
        feasible = status == ck.STATUS_OK and h > hmin
        hs = h if abs(h) >= hmin else math.copysign(hmin, h)
        beta = sp2 / hs
        if self._pending_eta is not None:
            self._offset = self._pending_eta - arc
            self._pending_eta = None
        self._arc = arc
        self._theta = theta
        self._theta_dot = th_d if feasible else 0.0
        state = ManifoldState(
            np.array([theta]), point, frame, np.array([arc + self._offset]), xi, yhd, E, Jh,
            jdh, np.array([beta]), feasible,
        )  # fmt: skip
        self._state = state
        if not feasible and self.strict:
            raise OutsideFeasibleRegion(
                f"p = {y.tolist()} is outside the feasible neighbourhood of {self.curve!r}: "
                f"beta = {beta:.6g}, denominator h = {h:.6g}, status = {status} "
                "(0 ok, 1 endpoint minimum, 2 not converged, 3 on the axis/degenerate)",
                beta=beta,
            )
        return state

    def __repr__(self) -> str:
        return f"PathCoordinates({self.curve!r}, dt={self.dt})"
