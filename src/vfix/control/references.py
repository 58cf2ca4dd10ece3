"""External references of the manifold laws: transversal deviations Δσ(t) and σ_r(θ*).

Transversal deviation (Sec. III-C, (34)/(35)). A *dynamic* virtual fixture keeps the manifold
fixed and moves the transversal reference: hard constraints set ``ξ^p = Δσ(t)`` (with its first
two time derivatives as ξ̇^p, ξ̈^p), soft constraints set ``ξ^d = Δσ(t)`` and filter it through
the normal impedance. A :class:`Deviation` returns ``(value, d/dt, d²/dt²)`` at ``t`` as arrays of
the transversal dimension ``dim`` (1 for a surface: [ξ1]; 2 for a path: [ξ1, ξ3]). Example 3 of
the paper is ``SinusoidalDeviation([0.02, 0.0], 0.5)`` on a circle (e_⊥ outward radial).

Orientation reference (Sec. II-A.6). ``σ_r(θ*)`` gives R_d; its rates need θ̇* and θ̈*, which we
take from the tangential coordinates: (7) defines ``η̇ = Υ* θ̇*`` (path: ``η̇ = ‖σ'‖ θ̇*``), so
``θ̇* = Υ⁻¹ η̇`` exactly and ``θ̈* = Υ⁻¹ (η̈ − Υ̇ θ̇*)``. :meth:`OrientationReference.terms`
returns σ_r, ``S_r = σ_r' Υ⁻¹`` (σ̇_r = S_r η̇) and ``c_r = σ_r'' θ̇* θ̇* − S_r Υ̇ θ̇*``
(σ̈_r = S_r η̈ + c_r); the control laws insert η̇, η̈ (see :mod:`vfix.control.controller`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from vfix._validate import as_finite_float, as_vector
from vfix.control.workspace import ORIENTATION_REFERENCE, RecordViews
from vfix.errors import ConfigurationError, InvalidGeometry
from vfix.geometry.orientation import ConstantOrientation, Orientation
from vfix.geometry.rotations import euler_zyx_from_matrix

__all__ = [
    "ConstantDeviation",
    "Deviation",
    "DeviationSample",
    "FunctionDeviation",
    "OrientationReference",
    "SinusoidalDeviation",
    "ZeroDeviation",
    "as_deviation",
    "upsilon_curve",
    "upsilon_surface",
]

logger = logging.getLogger(__name__)


class DeviationSample(NamedTuple):
    """Δσ and its time derivatives at one instant, each (dim,) [m], [m/s], [m/s²]."""

    value: np.ndarray
    rate: np.ndarray
    accel: np.ndarray


class Deviation:
    """Base class of transversal deviations Δσ(t) ∈ C² (34)/(35).

    Attributes:
        dim: transversal dimension (1 for a surface, 2 for a path).
    """

    dim: int

    def __call__(self, t: float) -> DeviationSample:  # pragma: no cover - interface
        raise NotImplementedError


class ZeroDeviation(Deviation):
    """Δσ ≡ 0: a static fixture (the default)."""

    def __init__(self, dim: int) -> None:
        self.dim = _dim(dim)
        z = np.zeros(self.dim)
        z.setflags(write=False)
        self._sample = DeviationSample(z, z, z)

    def __call__(self, t: float) -> DeviationSample:
        return self._sample

    def __repr__(self) -> str:
        return f"ZeroDeviation(dim={self.dim})"


class ConstantDeviation(Deviation):
    """Δσ ≡ value, (dim,) [m] (a fixture offset from the manifold)."""

    def __init__(self, value: Any) -> None:
        v = np.atleast_1d(np.asarray(value, dtype=np.float64))
        if v.ndim != 1:
            raise ConfigurationError(
                f"a constant deviation must be a scalar or a (dim,) vector, got shape {v.shape}",
                name="deviation",
                value=value,
            )
        self.dim = _dim(v.shape[0])
        self.value = as_vector(v, "deviation", self.dim)
        z = np.zeros(self.dim)
        self.value.setflags(write=False)
        z.setflags(write=False)
        self._sample = DeviationSample(self.value, z, z)

    def __call__(self, t: float) -> DeviationSample:
        return self._sample

    def __repr__(self) -> str:
        return f"ConstantDeviation({self.value.tolist()})"


class SinusoidalDeviation(Deviation):
    """Δσ(t) = offset + amplitude · sin(2π f t + phase), per transversal component.

    Args:
        amplitude: (dim,) or scalar (dim = 1) [m].
        frequency: f > 0 [Hz].
        phase: [rad].
        offset: (dim,) or scalar [m].
    """

    def __init__(
        self, amplitude: Any, frequency: float, phase: float = 0.0, offset: Any = 0.0
    ) -> None:
        a = np.atleast_1d(np.asarray(amplitude, dtype=np.float64))
        if a.ndim != 1:
            raise ConfigurationError(
                f"amplitude must be a scalar or a (dim,) vector, got shape {a.shape}",
                name="amplitude",
                value=amplitude,
            )
        self.dim = _dim(a.shape[0])
        self.amplitude = as_vector(a, "amplitude", self.dim)
        self.frequency = as_finite_float(frequency, "frequency")
        if self.frequency <= 0.0:
            raise ConfigurationError(
                f"frequency must be > 0 Hz, got {frequency!r}", name="frequency", value=frequency
            )
        self.phase = as_finite_float(phase, "phase")
        off = np.broadcast_to(np.asarray(offset, dtype=np.float64), (self.dim,))
        self.offset = as_vector(off, "offset", self.dim)
        self._w = 2.0 * math.pi * self.frequency

    def __call__(self, t: float) -> DeviationSample:
        arg = self._w * t + self.phase
        s, c = math.sin(arg), math.cos(arg)
        a = self.amplitude
        return DeviationSample(self.offset + a * s, a * (self._w * c), a * (-self._w * self._w * s))

    def __repr__(self) -> str:
        return (
            f"SinusoidalDeviation(amplitude={self.amplitude.tolist()}, "
            f"frequency={self.frequency!r}, phase={self.phase!r}, offset={self.offset.tolist()})"
        )


class FunctionDeviation(Deviation):
    """Δσ(t) from a user function ``fn(t) -> (value, rate, accel)`` (each scalar or (dim,))."""

    def __init__(self, fn: Callable[[float], tuple[Any, Any, Any]], dim: int) -> None:
        if not callable(fn):
            raise ConfigurationError(f"fn must be callable, got {fn!r}", name="fn", value=fn)
        self.fn = fn
        self.dim = _dim(dim)

    def __call__(self, t: float) -> DeviationSample:
        v, d, dd = self.fn(t)
        n = self.dim
        return DeviationSample(
            as_vector(np.reshape(v, -1), "deviation value", n),
            as_vector(np.reshape(d, -1), "deviation rate", n),
            as_vector(np.reshape(dd, -1), "deviation accel", n),
        )


def _dim(dim: Any) -> int:
    d = int(dim)
    if d not in (1, 2):
        raise ConfigurationError(
            f"a transversal deviation has dim 1 (surface) or 2 (path), got {dim!r}",
            name="dim",
            value=dim,
        )
    return d


def as_deviation(value: Any, dim: int) -> Deviation:
    """A :class:`Deviation` of dimension ``dim`` from a Deviation, a constant, or None (zero)."""
    if value is None:
        return ZeroDeviation(dim)
    dev = value if isinstance(value, Deviation) else ConstantDeviation(value)
    if dev.dim != dim:
        raise ConfigurationError(
            f"deviation has dim {dev.dim}, but this manifold has {dim} transversal "
            f"coordinate(s) ({'[xi1]' if dim == 1 else '[xi1, xi3]'})",
            name="deviation",
            value=value,
        )
    return dev


# ------------------------------------------------------------------------- Υ and derivatives


def upsilon_surface(d1: np.ndarray, d2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Υ of (7) and its θ-derivatives from the surface jet.

    Υ = [[√E, F/√E], [0, √(EG − F²)/√E]] with E, F, G the first fundamental form.

    Args:
        d1: σ_θi, (2, 3).
        d2: σ_θiθj, (2, 2, 3).

    Returns:
        ``(U, dU)``: Υ (2, 2) and ``dU[:, :, j] = ∂Υ/∂θ_j`` (2, 2, 2).
    """
    s1, s2 = d1[0], d1[1]
    E = float(s1 @ s1)
    F = float(s1 @ s2)
    G = float(s2 @ s2)
    W = E * G - F * F
    if E <= 0.0 or W <= 0.0:
        raise InvalidGeometry(
            f"surface parametrization is not regular here (E = {E!r}, EG − F² = {W!r})",
            name="surface",
            value=(E, W),
        )
    rE = math.sqrt(E)
    u22 = math.sqrt(W / E)
    U = np.array([[rE, F / rE], [0.0, u22]])
    dU = np.zeros((2, 2, 2))
    for j in range(2):
        Ej = 2.0 * float(s1 @ d2[0, j])
        Fj = float(d2[0, j] @ s2 + s1 @ d2[1, j])
        Gj = 2.0 * float(s2 @ d2[1, j])
        Wj = Ej * G + E * Gj - 2.0 * F * Fj
        dU[0, 0, j] = Ej / (2.0 * rE)
        dU[0, 1, j] = Fj / rE - F * Ej / (2.0 * E * rE)
        dU[1, 1, j] = (Wj / E - W * Ej / (E * E)) / (2.0 * u22)
    return U, dU


def upsilon_curve(d1: np.ndarray, d2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Path analogue of Υ: η̇ = ‖σ'‖ θ̇*. Returns Υ (1, 1) and ∂Υ/∂θ (1, 1, 1).

    Args:
        d1: σ', (3,).
        d2: σ'', (3,).
    """
    n = float(np.linalg.norm(d1))
    if n <= 0.0:
        raise InvalidGeometry(
            f"curve parametrization is not regular here (|sigma'| = {n!r})", name="curve"
        )
    return np.array([[n]]), np.array([[[float(d1 @ d2) / n]]])


class OrientationReference:
    """σ_r(θ*) for the orientation laws, with the rate terms of the module docstring.

    Args:
        spec: an :class:`~vfix.geometry.orientation.Orientation`, a constant ZYX triple (3,)
            [rad], or None: use ``manifold.orientation``; if that is None as well, hold the
            orientation measured at :meth:`reset`.
        manifold: the surface or curve (for Υ when σ_r is not constant).
        record: where σ_r, S_r, c_r live: the :class:`~vfix.control.workspace.RecordViews` of
            an :data:`~vfix.control.workspace.ORIENTATION_REFERENCE` record (a controller's
            workspace field ``ori``, which its kernels read), or None: its own.
    """

    def __init__(self, spec: Any, manifold: Any, record: Any = None) -> None:
        self.manifold = manifold
        self.k = int(getattr(manifold, "k", 2))
        if spec is None:
            spec = getattr(manifold, "orientation", None)
        self.hold_measured = spec is None
        self.orientation: Orientation | None
        if spec is None:
            self.orientation = None
        elif isinstance(spec, Orientation):
            self.orientation = spec
        else:
            self.orientation = ConstantOrientation(
                as_vector(spec, "orientation_reference", 3), self.k
            )
        self.constant = self.orientation is None or self.orientation.is_constant
        if record is None:
            size = ORIENTATION_REFERENCE.itemsize // 8
            record = RecordViews(np.zeros(size), ORIENTATION_REFERENCE)
        self.record = record
        self._sigma = record["sigma_r"]
        self._S_r = record["S_r"]
        self._c_r = record["c_r"]
        if self.orientation is not None and self.constant:
            self._sigma[:] = self.orientation.jet(np.zeros(self.k)).euler_zyx

    def reset(self, R_measured: np.ndarray) -> None:
        """Latch the measured orientation if σ_r is 'hold the orientation at reset'."""
        if self.hold_measured:
            self._sigma[:] = euler_zyx_from_matrix(np.asarray(R_measured, dtype=np.float64))

    @property
    def sigma(self) -> np.ndarray:
        """The constant σ_r (3,) [rad] (for non-constant σ_r: the last evaluated value)."""
        return self._sigma

    def terms(
        self, theta: np.ndarray, eta_dot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """σ_r(θ*) (3,) [rad], S_r (3, 3) (columns ≥ k zero) and c_r (3,) [rad/s²].

        The three are views of :attr:`record`, updated in place.

        Args:
            theta: θ* (k,).
            eta_dot: measured η̇ (k,) [m/s] (gives θ̇* = Υ⁻¹ η̇).
        """
        orientation = self.orientation
        if self.constant or orientation is None:
            return self._sigma, self._S_r, self._c_r
        theta = np.atleast_1d(np.asarray(theta, dtype=np.float64))
        jet = orientation.jet(theta)
        if self.k == 2:
            sj = self.manifold.derivatives(theta)
            U, dU = upsilon_surface(np.asarray(sj.d1), np.asarray(sj.d2))
        else:
            der = np.asarray(self.manifold.derivatives(float(theta[0])))
            U, dU = upsilon_curve(der[1], der[2])
        Ui = np.linalg.inv(U)
        theta_dot = Ui @ np.asarray(eta_dot, dtype=np.float64)
        Ud = dU @ theta_dot
        d1 = np.asarray(jet.d1, dtype=np.float64).reshape(3, self.k)
        d2 = np.asarray(jet.d2, dtype=np.float64).reshape(3, self.k, self.k)
        S = d1 @ Ui
        self._sigma[:] = jet.euler_zyx
        self._S_r[:, : self.k] = S
        self._c_r[:] = np.einsum("ijk,j,k->i", d2, theta_dot, theta_dot) - S @ (Ud @ theta_dot)
        return self._sigma, self._S_r, self._c_r
