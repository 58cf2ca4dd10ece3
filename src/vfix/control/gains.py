"""Controller gains and impedance parameters as validated, immutable dataclasses.

Paper defaults: Table III (dynamic SFC/PFC position control (19)/(41) and orientation law (26)),
Table IV (impedance (23)/(25)/(42)), Tables VI and VII (kinematic PFC/SFC (31)/(45)).

All gains are in SI units; a gain ``a_{i,j}`` multiplies the ``j``-th time derivative of the
error in the error dynamics, e.g. (20): ``ë + a_2 ė + a_1 e (+ a_0 ∫e) = 0``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from vfix._validate import as_finite_float, as_nonnegative, as_positive
from vfix.errors import ConfigurationError

__all__ = [
    "AdmittanceGains",
    "DynamicGains",
    "FrictionCompensation",
    "Impedance",
    "ImpedanceParams",
    "KinematicGains",
    "triple_pole_gains",
]

logger = logging.getLogger(__name__)

Stiffness = float | Callable[[float], float]
"""A stiffness: a constant [N/m] / [Nm/rad], or a function ``k(e)`` of the reference deviation
``e = x^p − x^d`` returning the stiffness at ``e`` (nonlinear springs, Sec. III-B)."""


def triple_pole_gains(pole: float) -> tuple[float, float, float]:
    """Gains ``(a0, a1, a2)`` placing a triple pole at ``s = −pole`` [1/s].

    ``(s + λ)³ = s³ + 3λ s² + 3λ² s + λ³``, so ``a0 = λ³``, ``a1 = 3λ²``, ``a2 = 3λ``. Table III's
    a_η = (4913, 867, 51) is λ = 17 s⁻¹ and a_ξ = (17576, 2028, 78) is λ = 26 s⁻¹.
    """
    lam = as_positive(pole, "pole")
    return (lam**3, 3.0 * lam**2, 3.0 * lam)


def _third_order(value: Any, name: str) -> tuple[float, float, float]:
    """Validate ``(a0, a1, a2)`` of ``e''' + a2 e'' + a1 e' + a0 e = 0`` (a0 may be 0)."""
    try:
        items = tuple(value)
    except TypeError:
        raise ConfigurationError(
            f"{name} must be a sequence (a0, a1, a2), got {value!r}", name=name, value=value
        ) from None
    if len(items) != 3:
        raise ConfigurationError(
            f"{name} must have 3 entries (a0 [1/s³], a1 [1/s²], a2 [1/s]), got {value!r}",
            name=name,
            value=value,
        )
    a0 = as_nonnegative(items[0], f"{name}[0]")
    a1 = as_positive(items[1], f"{name}[1]")
    a2 = as_positive(items[2], f"{name}[2]")
    if a0 > 0.0 and a1 * a2 <= a0:
        raise ConfigurationError(
            f"{name} = {value!r} is not Hurwitz: s³ + a2 s² + a1 s + a0 needs a1·a2 > a0 "
            f"(got a1·a2 = {a1 * a2:g} <= a0 = {a0:g})",
            name=name,
            value=value,
        )
    return (a0, a1, a2)


def _second_order(value: Any, name: str) -> tuple[float, float]:
    """Validate ``(a1, a2)`` of ``e'' + a2 e' + a1 e = 0``."""
    try:
        items = tuple(value)
    except TypeError:
        raise ConfigurationError(
            f"{name} must be a sequence (a1, a2), got {value!r}", name=name, value=value
        ) from None
    if len(items) != 2:
        raise ConfigurationError(
            f"{name} must have 2 entries (a1 [1/s²], a2 [1/s]), got {value!r}",
            name=name,
            value=value,
        )
    return (as_positive(items[0], f"{name}[0]"), as_positive(items[1], f"{name}[1]"))


@dataclass(frozen=True)
class DynamicGains:
    """Gains of the dynamic position control (19)/(41) and orientation law (26).

    The error dynamics of each translational manifold coordinate are
    ``e''' + a2 e'' + a1 e' + a0 e = 0`` in terms of the integrated error (``a0 = 0`` gives the
    paper's printed second-order law (20); Table III adds the integral term).

    Attributes:
        a_eta: tangential gains ``(a_η,0 [1/s³], a_η,1 [1/s²], a_η,2 [1/s])``.
        a_xi: transversal gains ``(a_ξ,0 [1/s³], a_ξ,1 [1/s²], a_ξ,2 [1/s])``.
        a_o: orientation gains ``(a_o,1 [1/s²], a_o,2 [1/s])`` of (26)/(27); also used for the
            Euler-angle rows of (19) when the analytic Jacobian is selected.
    """

    a_eta: tuple[float, float, float]
    a_xi: tuple[float, float, float]
    a_o: tuple[float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "a_eta", _third_order(self.a_eta, "a_eta"))
        object.__setattr__(self, "a_xi", _third_order(self.a_xi, "a_xi"))
        object.__setattr__(self, "a_o", _second_order(self.a_o, "a_o"))

    @classmethod
    def paper(cls) -> DynamicGains:
        """Table III: a_η = (4913, 867, 51), a_ξ = (17576, 2028, 78), a_o = (2700, 90)."""
        return cls(a_eta=(4913.0, 867.0, 51.0), a_xi=(17576.0, 2028.0, 78.0), a_o=(2700.0, 90.0))

    def without_integral(self) -> DynamicGains:
        """The same gains with ``a_η,0 = a_ξ,0 = 0`` (the printed second-order law (19))."""
        return DynamicGains(
            a_eta=(0.0, self.a_eta[1], self.a_eta[2]),
            a_xi=(0.0, self.a_xi[1], self.a_xi[2]),
            a_o=self.a_o,
        )


FEEDFORWARD_MODES = ("reference", "measured", "none")


@dataclass(frozen=True)
class FrictionCompensation:
    """How the dynamic laws (17)/(39) handle joint friction (docs/equations.md, "Friction").

    The torque is ``τ_d = n_rb + τ_ff + b̂ + ĉ ⊙ s − τ_ext + D Ĵ⁻¹ (v − J̇̂ q̇)``: n_rb the
    rigid-body part of n (Coriolis, centrifugal, gravity), τ_ff = τ_f(q̇_r) the model's
    friction at the law's reference joint velocity q̇_r = Ĵ⁻¹ ŷ̇^p, s = tanh(q̇_r / v_smooth),
    and (b̂, ĉ) the estimate of a generalized-momentum observer of the joint torque the model
    does not explain, d ≈ b + c ⊙ s: b̂ the direction-free part (payload/model error, sensor
    bias, the part of the friction error not aligned with s), ĉ the error of the Coulomb level
    (it flips with the direction of motion, so a friction error learnt moving one way is not
    kept as a bias when the joint reverses). The observer's model contains the measured
    operator torque τ_ext = J_gᵀ f_op, so the operator's force is never estimated as a
    disturbance.

    Attributes:
        observer_gain: K_O [1/s] >= 0, bandwidth of b̂ (the unexplained torque low-passed with
            time constant 1/K_O); 0: no observer (and no ĉ).
        feedforward: ``"reference"`` (default): τ_ff = τ_f(q̇_r), a feedforward that does not
            depend on the measured q̇ and so cannot inject negative damping; ``"measured"``:
            the paper's τ_f(q̇) inside n (with the model's narrow tanh this is up to τ_c/v_s of
            negative damping where the plant has less friction than the model: unstable);
            ``"none"``.
        v_smooth: smoothing velocity [rad/s] > 0 of the reference feedforward's Coulomb term
            and of the regressor s.
        limit: bound on |b̂_i| and on ĉ_i as a fraction (0, 1] of the joint's torque limit
            τ_max,i (the observer's input is the torque after the drive's saturation, so it
            does not wind up); ĉ_i >= −τ_c,i keeps the Coulomb level τ_c + ĉ >= 0.
        coulomb_gain: K_C [1/s] >= 0, adaptation rate of ĉ (LMS on the regressor s; only with
            ``feedforward="reference"`` and an observer); 0: b̂ alone.

    Defaults (K_O = 600 s⁻¹, K_C = 1500 s⁻¹, v_smooth = 0.005 rad/s) were chosen on the
    friction matrix of ``tools/friction_matrix.py`` (plant friction ×0 … ×2 of the model);
    :meth:`paper` is the printed law.
    """

    observer_gain: float = 600.0
    feedforward: str = "reference"
    v_smooth: float = 0.005
    limit: float = 0.1
    coulomb_gain: float = 1500.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "observer_gain", as_nonnegative(self.observer_gain, "observer_gain")
        )
        if self.feedforward not in FEEDFORWARD_MODES:
            raise ConfigurationError(
                f"feedforward must be one of {FEEDFORWARD_MODES}, got {self.feedforward!r}",
                name="feedforward",
                value=self.feedforward,
            )
        object.__setattr__(self, "v_smooth", as_positive(self.v_smooth, "v_smooth"))
        object.__setattr__(self, "coulomb_gain", as_nonnegative(self.coulomb_gain, "coulomb_gain"))
        lim = as_positive(self.limit, "limit")
        if lim > 1.0:
            raise ConfigurationError(
                f"limit is a fraction of the torque limit in (0, 1], got {lim!r}",
                name="limit",
                value=lim,
            )
        object.__setattr__(self, "limit", lim)

    @classmethod
    def paper(cls) -> FrictionCompensation:
        """The paper's law as printed: τ_f(q̇) of the model inside n, no observer."""
        return cls(observer_gain=0.0, feedforward="measured")


@dataclass(frozen=True)
class KinematicGains:
    """Gains of the kinematic position control (31)/(45): ``ė + a e = 0`` per coordinate.

    Attributes:
        a_eta: tangential gain a_η [1/s].
        a_xi: transversal gain a_ξ [1/s].
        a_r: orientation gain a_r [1/s] of (32)/(33) (and of the Euler rows of (31)/(45)).
    """

    a_eta: float
    a_xi: float
    a_r: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "a_eta", as_positive(self.a_eta, "a_eta"))
        object.__setattr__(self, "a_xi", as_positive(self.a_xi, "a_xi"))
        object.__setattr__(self, "a_r", as_positive(self.a_r, "a_r"))

    @classmethod
    def paper_table6(cls) -> KinematicGains:
        """Table VI (kinematic PFC, Examples 2–3): a_η = 10, a_ξ = 15, a_r = 12 s⁻¹."""
        return cls(a_eta=10.0, a_xi=15.0, a_r=12.0)

    @classmethod
    def paper_table7(cls) -> KinematicGains:
        """Table VII (kinematic PFC/SFC, Example 4): a_η = 5, a_ξ = 5, a_r = 12 s⁻¹."""
        return cls(a_eta=5.0, a_xi=5.0, a_r=12.0)


@dataclass(frozen=True)
class AdmittanceGains:
    """Gains of the Cartesian admittance controller's inner velocity loop.

    ``q̇_ref = J_g⁻¹ [ẋ^p − a_t (p − x^p); ω_p − B_p a_r φ_ep]`` (Sec. V-D with (32)).

    Attributes:
        a_t: translational gain [1/s].
        a_r: orientation gain [1/s].
    """

    a_t: float
    a_r: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "a_t", as_positive(self.a_t, "a_t"))
        object.__setattr__(self, "a_r", as_positive(self.a_r, "a_r"))

    @classmethod
    def paper(cls) -> AdmittanceGains:
        """Not given in the paper; we use Table VII's a_η = 5 s⁻¹ and a_r = 12 s⁻¹."""
        return cls(a_t=5.0, a_r=12.0)


@dataclass(frozen=True)
class ImpedanceParams:
    """One direction of the reference impedance ``m ë + d ė + k(e) e = τ`` (23)/(25)/(42).

    Attributes:
        m: virtual mass, > 0, [kg] (translation) or [kg m²] (rotation).
        d: virtual damping, > 0, [N s/m] or [N m s/rad].
        k: virtual stiffness, >= 0, [N/m] or [N m/rad]; or a callable ``k(e) -> float``
            evaluated at the current reference deviation ``e = x^p − x^d`` (a nonlinear spring
            with force ``k(e)·e``, Sec. III-B); it must return a finite value >= 0.
    """

    m: float
    d: float
    k: Stiffness = 0.0
    _k_const: float = field(init=False, repr=False, compare=False, default=0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "m", as_positive(self.m, "m"))
        object.__setattr__(self, "d", as_positive(self.d, "d"))
        if callable(self.k):
            object.__setattr__(self, "_k_const", float("nan"))
        else:
            k = as_nonnegative(self.k, "k")
            object.__setattr__(self, "k", k)
            object.__setattr__(self, "_k_const", k)

    @property
    def nonlinear(self) -> bool:
        """True if the stiffness is a function of the deviation."""
        return callable(self.k)

    def stiffness(self, e: float) -> float:
        """Stiffness at reference deviation ``e`` [m or rad]; validated >= 0 and finite."""
        if not callable(self.k):
            return self._k_const
        value = as_finite_float(self.k(e), "k(e)")
        if value < 0.0:
            raise ConfigurationError(
                f"stiffness function returned k({e!r}) = {value!r}; it must be >= 0",
                name="k",
                value=value,
            )
        return value


@dataclass(frozen=True)
class Impedance:
    """Reference impedances along, normal to and about the manifold (Table IV).

    Attributes:
        tangential: ``m_∥, d_∥, k_∥`` for every tangential coordinate η.
        normal: ``m_⊥, d_⊥, k_⊥`` for every transversal coordinate ξ (soft constraints).
        rotational: ``m_r, d_r, k_r`` of the orientation impedance (25) / (23c).
    """

    tangential: ImpedanceParams
    normal: ImpedanceParams
    rotational: ImpedanceParams

    def __post_init__(self) -> None:
        for name in ("tangential", "normal", "rotational"):
            if not isinstance(getattr(self, name), ImpedanceParams):
                raise ConfigurationError(
                    f"{name} must be an ImpedanceParams, got {getattr(self, name)!r}",
                    name=name,
                    value=getattr(self, name),
                )

    @classmethod
    def paper(cls) -> Impedance:
        """Table IV: m_∥ 3 kg, d_∥ 90 Ns/m, k_∥ 1.5 N/m; m_⊥ 3 kg, d_⊥ 150 Ns/m,
        k_⊥ 5000 N/m; m_r 0.2 kg m², d_r 24.6 Nms/rad, k_r 34.4 Nm/rad."""
        return cls(
            tangential=ImpedanceParams(m=3.0, d=90.0, k=1.5),
            normal=ImpedanceParams(m=3.0, d=150.0, k=5000.0),
            rotational=ImpedanceParams(m=0.2, d=24.6, k=34.4),
        )
