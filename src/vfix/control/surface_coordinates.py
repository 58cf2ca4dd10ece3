"""SFC coordinates of a surface (paper Sec. II-A.3, eqs. (7)–(13)): θ*, η, ξ1, Ĵ_s, J̇̂_s q̇.

:class:`SurfaceCoordinates` holds the state that persists between samples — the warm start θ*
of the closest-point problem (4) and the integrator of the tangential coordinates η (7) — and
maps one measurement (TCP position, ẏ = J q̇, J, J̇ q̇) to a
:class:`~vfix.control.manifold_state.ManifoldState`.

Per sample k (``update``):

1. θ*_k = closest point of p_k, Newton warm-started at θ*_{k−1} (global search on the first
   sample after :meth:`SurfaceCoordinates.reset` without ``theta0``, and whenever the warm start
   fails to converge).
2. Frame at θ*: t1 = σ_θ1/‖σ_θ1‖, e_⊥ = σ_θ1 × σ_θ2/‖·‖, t2 = e_⊥ × t1.
   Υ* of (7) = [t1 t2]ᵀ Σ (Σ = [σ_θ1 σ_θ2]), ∇g = Υ* H⁻¹ Σᵀ (8), E_s = [∇g; e_⊥ᵀ],
   L_s = blockdiag(E_s, I3), Ĵ_s = L_s J (12)–(13), ŷ̇ = L_s ẏ = [η̇ (2); ξ̇1; ẏ_r (3)].
   η̇ = Υ* θ̇* is the tangential velocity of the foot point in the orthonormal basis (t1, t2).
3. ξ1 = e_⊥ᵀ(p − σ(θ*)) (9), ξ̇1 = e_⊥ᵀ ẏ_t (10).
4. J̇̂_s q̇ = L̇_s ẏ + L_s J̇ q̇ (the part of the second derivative of ŷ without q̈), using
   σ_θiθjθk: θ̈₀ = H⁻¹(Σ̇ᵀẏ − Ḣθ̇), Ḣ_ij = (σ_ikᵀσ_j + σ_iᵀσ_jk − σ_ijkᵀ r)θ̇_k − σ_ijᵀṙ,
   ṙ = ẏ − Σθ̇; η̈₀ = [ṫ1 ṫ2]ᵀΣθ̇ + [t1 t2]ᵀ(Σ̇θ̇ + Σθ̈₀); ξ̈₀ = ė_⊥ᵀ ẏ.
5. η integration, explicit Euler exactly as the paper (Sec. IV-A): the state returned at sample
   k is η_k, then η_{k+1} = η_k + dt·η̇_k is stored for the next call. So ``eta`` of a sample
   does not depend on that sample's velocity; ``reset(eta0=...)`` / ``set_eta`` set the value
   returned by the next ``update``.

``J`` may be the geometric or the analytic Jacobian: its rotational rows pass through unchanged.
For built-in surfaces everything runs in one numba kernel; surfaces given by Python callables
use their own projection and the same numba coordinate kernel.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from vfix._jit import compiled_entry
from vfix._validate import as_positive, as_vector
from vfix.control.manifold_state import ManifoldState
from vfix.errors import ConfigurationError, InvalidGeometry, ProjectionError
from vfix.geometry import _surface_kernels as kern
from vfix.geometry.surface import Surface, as_query_point

__all__ = ["SurfaceCoordinates"]

logger = logging.getLogger(__name__)

_new_tuple = tuple.__new__


_F64 = np.dtype(np.float64)


def _as_vec6(a: Any, name: str) -> np.ndarray:
    if a.__class__ is np.ndarray and a.dtype is _F64 and a.shape == (6,) and a.strides == (8,):
        return a
    return _as_f64(a, name, (6,))


def _as_f64(a: Any, name: str, shape: tuple[int, ...] | None) -> np.ndarray:
    if type(a) is not np.ndarray or a.dtype != np.float64 or not a.flags.c_contiguous:
        try:
            a = np.ascontiguousarray(a, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(
                f"{name} must be numeric, got {a!r}", name=name, value=a
            ) from exc
    if shape is not None and a.shape != shape:
        raise ConfigurationError(
            f"{name} must have shape {shape}, got shape {a.shape}", name=name, value=a
        )
    return a


_MS_FIELDS = ManifoldState._fields[:-1]  # the array fields (all but ``feasible``)


def _views(out: np.ndarray) -> tuple[np.ndarray, ...]:
    """The array fields of a :class:`ManifoldState` as views of the sample record ``out``
    ((1,) of :func:`~vfix.geometry._surface_kernels.surface_sample_dtype`), by field name."""
    return tuple([out[name][0] for name in _MS_FIELDS])


class SurfaceCoordinates:
    """Stateful SFC coordinate transformation (12)–(14) for one surface.

    Args:
        surface: the surface S_t.
        dt: sampling time T_s > 0 [s] of the η integrator.

    Attributes:
        surface: the surface.
        dt: sampling time [s].
    """

    def __init__(self, surface: Surface, dt: float) -> None:
        if not isinstance(surface, Surface):
            raise ConfigurationError(
                f"surface must be a vfix Surface, got {surface!r}", name="surface", value=surface
            )
        self.surface = surface
        self.dt = as_positive(dt, "dt")
        # θ*, η and T_s in one record (the kernel updates it in place), kern.SURFACE_STATE
        self._st = np.zeros(1, dtype=kern.SURFACE_STATE)
        self._st["dt"] = self.dt
        self._warm = False
        self._entries: dict[int, Any] = {}  # n -> kern.k_surface_step's entry (_update_into)
        self._kernel = surface._kind >= 0
        # the kernels' SURFACE_HEADER record of the surface (domain box, closed flags)
        self._hdr = kern.surface_header(surface._box, surface.closed)

    # -- state
    def reset(self, theta0: Any = None, eta0: Any = None) -> None:
        """Forget the warm start and set η.

        Args:
            theta0: warm start θ* (2,) for the next projection; None: global search next time.
            eta0: value (2,) [m] of η returned by the next :meth:`update`; None: zeros.
        """
        if theta0 is None:
            self._warm = False
        else:
            th = as_vector(theta0, "theta0", 2)
            self._st["theta"] = th
            self._warm = True
        self._st["eta"] = 0.0 if eta0 is None else as_vector(eta0, "eta0", 2)

    def set_eta(self, eta: Any) -> None:
        """Set η (2,) [m] returned by the next :meth:`update` (hand-over at a switch)."""
        self._st["eta"] = as_vector(eta, "eta", 2)

    @property
    def theta(self) -> np.ndarray | None:
        """Current warm start θ* (2,), or None before the first projection."""
        return self._st["theta"][0].copy() if self._warm else None

    @property
    def eta(self) -> np.ndarray:
        """η that the next :meth:`update` returns (2,) [m]."""
        return self._st["eta"][0].copy()

    # -- update
    def update(self, p: Any, ydot: Any, J: Any, Jdot_qdot: Any) -> ManifoldState:
        """Manifold coordinates of one sample.

        Args:
            p: TCP position y_t (3,) [m].
            ydot: ẏ = J q̇ (6,): [ẏ_t [m/s]; rotational rate].
            J: Jacobian (6, n) (geometric or analytic; rotational rows pass through).
            Jdot_qdot: J̇ q̇ (6,).

        Returns:
            :class:`ManifoldState` (θ*, σ(θ*), frame (t1, t2, e_⊥), η (2,), [ξ1], ŷ̇ = L_s ẏ,
            E_s, Ĵ_s = L_s J, J̇̂_s q̇, [β1, β2], feasible). ``feasible`` is False outside the
            feasible neighbourhood (6) or at the edge of a bounded patch; E_s and the
            derivatives are then computed from an ill-conditioned H and must not be used to
            control.

        Raises:
            ConfigurationError: wrong shapes or non-finite inputs.
            ProjectionError: the closest-point problem could not be solved.
        """
        p = as_query_point(p)
        ydot = _as_vec6(ydot, "ydot")
        Jdq = _as_vec6(Jdot_qdot, "Jdot_qdot")
        if not (
            J.__class__ is np.ndarray
            and J.dtype is _F64
            and J.ndim == 2
            and J.shape[0] == 6
            and J.strides == (8 * J.shape[1], 8)
        ):
            J = _as_f64(J, "J", None)
            if J.ndim != 2 or J.shape[0] != 6:
                raise ConfigurationError(
                    f"J must have shape (6, n), got shape {J.shape}", name="J", value=J
                )
        out = np.empty(1, dtype=kern.surface_sample_dtype(J.shape[1]))  # the kernel writes it all
        feasible = self._update_into(p, ydot, J, Jdq, out)
        return _new_tuple(ManifoldState, (*_views(out), feasible))

    def _update_into(
        self, p: np.ndarray, ydot: np.ndarray, J: np.ndarray, Jdq: np.ndarray, out: np.ndarray
    ) -> bool:
        """One update into the sample record ``out`` ((1,) of ``kern.surface_sample_dtype(n)``),
        no ManifoldState (the hot path).

        Inputs must be C-contiguous float64 arrays of the right shapes (:meth:`update` checks
        them; the controllers pass views of their workspace, ``out`` its ``coords`` record).
        Returns ``feasible`` (status kern.OK).

        Raises:
            ConfigurationError: non-finite inputs.
            ProjectionError: the closest-point problem could not be solved.
        """
        if not self._kernel:
            return self._update_python(p, ydot, J, Jdq, out) == kern.OK
        surface = self.surface
        if not self._warm:
            self._cold(p)
        # the kernel's compiled entry for these argument types (per joint count n): the
        # dispatcher would type the two records on every call (~0.5 µs)
        step = self._entries.get(J.shape[1])
        if step is None:
            args = (surface._prm, surface._kind, self._st, p, ydot, Jdq, J, out)
            step = self._entries[J.shape[1]] = compiled_entry(kern.k_surface_step, args)
        code = step(surface._prm, surface._kind, self._st, p, ydot, Jdq, J, out)
        if code == kern.NOT_CONVERGED:
            logger.debug("warm projection failed at p = %s; global search", p)
            self._cold(p)
            code = step(surface._prm, surface._kind, self._st, p, ydot, Jdq, J, out)
        if code == kern.NONFINITE:
            self._raise_nonfinite(p, ydot, Jdq, J)
        if code == kern.NOT_CONVERGED:
            raise ProjectionError(f"closest point on {surface!r} not found for p = {p}")
        return code == kern.OK

    def _cold(self, p: np.ndarray) -> None:
        if not np.all(np.isfinite(p)):
            raise ConfigurationError(f"p must be finite, got {p.tolist()}", name="p", value=p)
        proj = self.surface.closest_point(p)
        self._st["theta"] = proj.theta
        self._warm = True

    def _update_python(
        self, p: np.ndarray, ydot: np.ndarray, J: np.ndarray, Jdq: np.ndarray, out: np.ndarray
    ) -> int:
        if not (np.all(np.isfinite(ydot)) and np.all(np.isfinite(Jdq)) and np.all(np.isfinite(J))):
            self._raise_nonfinite(p, ydot, Jdq, J)
        if not np.all(np.isfinite(p)):
            raise ConfigurationError(f"p must be finite, got {p.tolist()}", name="p", value=p)
        theta0 = self._st["theta"][0].copy() if self._warm else None
        proj = self.surface.closest_point(p, theta0)
        jet = self.surface._jet_packed(proj.theta)
        if not np.all(np.isfinite(jet)):
            raise InvalidGeometry(
                f"{self.surface!r} has non-finite derivatives at theta = {proj.theta.tolist()}",
                name="theta",
                value=proj.theta,
            )
        projected = kern.OK if proj.feasible else kern.INFEASIBLE
        theta = np.ascontiguousarray(proj.theta, dtype=np.float64)
        code = kern.k_surface_sample(
            self._hdr, theta, projected, jet, p, ydot, Jdq, J, self._st, out
        )
        self._warm = True
        return int(code)

    def _raise_nonfinite(
        self, p: np.ndarray, ydot: np.ndarray, Jdq: np.ndarray, J: np.ndarray
    ) -> None:
        for name, a in (("p", p), ("ydot", ydot), ("Jdot_qdot", Jdq), ("J", J)):
            if not np.all(np.isfinite(a)):
                raise ConfigurationError(
                    f"{name} must be finite, got {a.tolist()}", name=name, value=a
                )
        raise ConfigurationError(
            f"the warm start theta = {self._st['theta'][0].tolist()} is not finite",
            name="theta0",
            value=self._st["theta"][0].copy(),
        )

    def __repr__(self) -> str:
        return f"SurfaceCoordinates({self.surface!r}, dt={self.dt})"
